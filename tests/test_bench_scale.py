"""tools/bench_scale.py: its power-law fit, the knot at small counts, and a tiny run end to end."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import load_scene

TOOLS = Path(__file__).resolve().parents[1] / "tools"
sys.path.insert(0, str(TOOLS))
import bench_scale  # noqa: E402
from bench_visibility import dense_knot_scene  # noqa: E402


def test_the_exponent_is_the_power_of_a_power_law():
    x = [1e3, 1e4, 1e5, 1e6]
    assert bench_scale.power_law_exponent(x, [2.0 * v ** 0.5 for v in x]) == pytest.approx(0.5)
    assert bench_scale.power_law_exponent(x, [3.0, 3.0, float("nan"), 3.0]) == pytest.approx(0.0, abs=1e-12)
    assert np.isnan(bench_scale.power_law_exponent(x[:1], [1.0]))


def test_a_sweep_prints_as_a_markdown_table_with_its_exponents():
    sweep = bench_scale.Sweep("M", "samples per pixel")
    sweep.add("8", 8, {"mis": 1.0})
    sweep.add("16", 16, {"mis": 2.0, "fs-mis": 4.0})  # a sampler may join late: NaN before
    assert sweep.table().splitlines() == [
        "| M | samples per pixel | mis s | fs-mis s |", "|---|---:|---:|---:|",
        "| 8 | 8 | 1.000 |  |", "| 16 | 16 | 2.000 | 4.000 |", "| exponent | | 1.00 | nan |"]


@pytest.mark.parametrize("triangles", [1_000, 10_000])
def test_the_dense_knot_reaches_small_counts(triangles: int):
    scene = dense_knot_scene(load_scene(DEFAULT_SCENE), triangles)
    knot = next(o for o in scene.objects if o.name == "knot")
    assert abs(len(knot.mesh.faces) - triangles) <= 0.05 * triangles


def test_a_tiny_run_prints_every_table_and_writes_the_plot(tmp_path: Path):
    plot = tmp_path / "scale.png"
    run = subprocess.run([sys.executable, str(TOOLS / "bench_scale.py"), "--sizes", "16x12,32x24", "--spp", "2,4",
                          "--grids", "8x32,16x64", "--triangles", "1000,2000", "--triangle-size", "16x12",
                          "--repeats", "1", "--plot", str(plot)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    for title in ("image (", "M (", "grid (", "knot triangles ("):
        assert f"\n{title}" in run.stdout
    assert run.stdout.count("| exponent |") == 4
    assert Image.open(plot).size[0] > 1000
