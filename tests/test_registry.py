"""Every registered sampler has every part (fsgl/sampling/registry.py, CONTRIBUTING.md):
its numpy twin, its GLSL twin with the one signature of its kind, each naming the other,
flags that match what the twins do, and its row in the docs' sampler table (docs/guide/samplers.md) and the viewer's keys.
The GLSL twins are run against the numpy ones in tests/test_samplers_gl.py (every
sampler, whole pixels) and tests/test_sampling_glsl.py (every grid sampler, cell by cell),
both parametrised by the registry.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fsgl.envmap import EnvironmentMap
from fsgl.resources import GLSL_DIR
from fsgl.sampling import GRID_SAMPLERS, SAMPLERS, sample_many
from fsgl.sampling.pixel import PixelEstimator, ShadingPoint
from fsgl.scene import Environment
from fsgl.viewer.keys import BINDINGS

ROOT = Path(__file__).resolve().parents[1]
PIXEL_SIGNATURE = re.compile(r"^vec3 estimate\(Surface s, uvec2 pixel\) \{", re.MULTILINE)
GRID_SIGNATURE = re.compile(r"^void select_cells\(inout uint rng\) \{", re.MULTILINE)


@pytest.mark.parametrize("name", SAMPLERS)
def test_every_sampler_has_a_numpy_and_a_glsl_twin_that_name_each_other(name):
    spec = SAMPLERS[name]
    numpy_file = ROOT / "fsgl" / "sampling" / f"{spec.module}.py"
    glsl_file = GLSL_DIR / spec.glsl
    assert spec.twin.__file__ == str(numpy_file)
    assert glsl_file.is_file(), f"{name}: no {glsl_file}"
    glsl = glsl_file.read_text()
    assert callable(getattr(spec.twin, "select" if spec.uses_grid else "estimate", None))
    signature = GRID_SIGNATURE if spec.uses_grid else PIXEL_SIGNATURE
    assert len(signature.findall(glsl)) == 1, f"{glsl_file} must define {signature.pattern[1:-3]} once"
    assert f"fsgl/sampling/{spec.module}.py" in glsl, f"{glsl_file} does not name its numpy twin"
    assert f"glsl/sampling/{spec.module}.glsl" in (spec.twin.__doc__ or ""), f"{numpy_file} does not name its GLSL twin"
    assert f"`{name}`" in glsl and f"`{name}`" in spec.twin.__doc__


def test_the_docs_sampler_table_is_the_registry():
    page = (ROOT / "docs" / "guide" / "samplers.md").read_text()
    from fsgl.sampling.registry import readme_table
    assert readme_table() in page, "docs/guide/samplers.md's sampler table differs from fsgl/sampling/registry.py readme_table()"


def test_the_viewer_has_a_key_for_each_of_the_first_ten_samplers():
    keyed = [b.argument for b in BINDINGS if b.action == "set_sampler"]
    assert keyed == list(SAMPLERS)[:10]


@pytest.fixture(scope="module")
def twin() -> PixelEstimator:
    return PixelEstimator(EnvironmentMap.load(Environment(path=ROOT / "assets" / "env" / "clear_sky.exr")))


@pytest.mark.parametrize("name", SAMPLERS)
def test_random_flag_says_whether_the_seed_changes_the_estimate(twin, name):
    point = ShadingPoint(np.array([0.3, 0.9, 0.3]) / np.linalg.norm([0.3, 0.9, 0.3]), np.array([0.5, 0.5, 0.5]), (3, 4))
    a, b = (twin.estimate(name, point, 8, (8, 16), seed=seed) for seed in (1, 2))
    assert (not np.array_equal(a, b)) == SAMPLERS[name].random


@pytest.mark.parametrize("name", GRID_SAMPLERS)
def test_at_most_once_per_cell_flag_matches_the_selections(name, rng):
    grids = rng.gamma(0.3, size=(64, 4, 8)).astype(np.float32) + 1e-3
    grids[:, 0, 0] = 50.0  # one cell worth several samples
    batch = sample_many(name, grids, 24, rng.integers(0, 2**32, 64, dtype=np.uint32), grid_ndim=2)
    repeats = any(len(set(batch[g].cells.tolist())) < batch[g].count for g in range(len(grids)))
    assert repeats != SAMPLERS[name].at_most_once_per_cell
