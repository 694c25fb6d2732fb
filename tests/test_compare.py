"""`fsgl compare`: metrics against the reference, the figure, JSON, table, convergence, CLI."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

# Under pytest-xdist (the README's test command) one worker runs this whole module:
# its tests share one comparison of every sampler and map.
pytestmark = pytest.mark.xdist_group("test_compare")

pytest.importorskip("flip_evaluator")  # the optional `compare` dependencies
pytest.importorskip("matplotlib")

from fsgl.arguments import Parser, parse_spp_list
from fsgl.compare import (DEFAULT_ENVIRONMENTS, ComparisonResult, add_compare_parser, cmd_compare,
                          compare, convergence, default_samplers, format_table, parse_sampler_list,
                          plot_convergence, write_figure, write_json)
from fsgl.errors import FsglError
from fsgl.metrics import flip, flip_parameters, relative_squared_error
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import load_scene

WIDTH, HEIGHT = 48, 36
SPP = 16
GRID = (8, 16)          # small: the grid samplers' shaders compile faster
REFERENCE_SPP = 256
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def scene():
    return load_scene(DEFAULT_SCENE).with_overrides(width=WIDTH, height=HEIGHT)


@pytest.fixture(scope="module")
def result(scene, gl_ctx) -> ComparisonResult:
    """Every registered sampler except the reference, under both default maps."""
    return compare(scene, default_samplers(), DEFAULT_ENVIRONMENTS, spp=SPP, grid=GRID,
                   reference_spp=REFERENCE_SPP, seed=3, ctx=gl_ctx)


def _no_renderer(*args, **kwargs):
    raise AssertionError("rendered although the arguments were invalid")


def _is_png(path) -> bool:
    return path.stat().st_size > len(PNG_SIGNATURE) and path.read_bytes()[:8] == PNG_SIGNATURE


def test_compare_gives_finite_metrics_for_every_sampler_and_map(result):
    assert "brdf" in result.settings.samplers and "reference" not in result.settings.samplers
    assert [m.environment for m in result.maps] == list(DEFAULT_ENVIRONMENTS)
    for m in result.maps:
        assert m.reference.shape == (HEIGHT, WIDTH, 3) and m.reference_seconds > 0
        assert m.object_mask.shape == (HEIGHT, WIDTH) and 0 < m.object_mask.mean() < 1  # sky at the top
        assert list(m.samplers) == list(result.settings.samplers)
        for s in m.samplers.values():
            assert s.image.shape == (HEIGHT, WIDTH, 3) and s.flip_map.shape == (HEIGHT, WIDTH)
            assert s.measurement.spp == SPP and s.seconds > 0
            values = vars(s.metrics)
            assert all(math.isfinite(v) and v >= 0 for v in values.values()), (m.name, s.measurement.sampler, values)
            assert s.metrics.flip <= 1 and s.metrics.flip == pytest.approx(float(s.flip_map.mean()), rel=1e-4)
            # The per-pixel error image of the figure averages to the reported number.
            assert relative_squared_error(s.image, m.reference).mean() == pytest.approx(s.metrics.rel_mse)


def test_more_samples_give_a_lower_error(scene, result, gl_ctx, tmp_path):
    overcast = DEFAULT_ENVIRONMENTS[0]
    curves = convergence(scene, ["brdf"], [overcast], [64, 4], grid=GRID, reference_spp=REFERENCE_SPP,
                         seed=3, ctx=gl_ctx, references=result.references(), warmup=False)
    assert curves.spp_values == (4, 64)
    (m,) = curves.maps
    assert m.reference_seconds is None  # given, not rendered again
    few, many = (point.metrics for point in m.curves["brdf"])
    assert many.rel_mse < 0.5 * few.rel_mse and many.rmse < few.rmse and many.flip < few.flip

    png, js = tmp_path / "convergence.png", tmp_path / "convergence.json"
    plot_convergence(curves, png)
    write_json(curves, js)
    assert _is_png(png)
    data = json.loads(js.read_text())
    assert data["settings"]["spp_values"] == [4, 64]
    assert [p["spp"] for p in data["maps"][0]["samplers"]["brdf"]] == [4, 64]


def test_figure_json_and_table_are_written(result, tmp_path):
    figure, figure_flip, js = tmp_path / "compare.png", tmp_path / "flip.png", tmp_path / "compare.json"
    write_figure(result, figure, exposure=0.5)
    write_figure(result, figure_flip, error="flip")
    write_json(result, js)
    assert _is_png(figure) and _is_png(figure_flip)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["compare.json", "compare.png", "flip.png"]  # no temp files

    data = json.loads(js.read_text())
    settings = data["settings"]
    assert (settings["spp"], settings["grid"], settings["reference_spp"], settings["seed"]) == (SPP, list(GRID), REFERENCE_SPP, 3)
    assert (settings["width"], settings["height"]) == (WIDTH, HEIGHT) and settings["fsgl_version"]
    samplers = list(result.settings.samplers)
    for m, m_json in zip(result.maps, data["maps"]):
        assert m_json["reference_seconds"] == m.reference_seconds
        assert [s["sampler"] for s in m_json["samplers"]] == samplers
        assert m_json["samplers"][0]["rel_mse"] == m.samplers[samplers[0]].metrics.rel_mse

    table = format_table(result).splitlines()
    assert len(table) == 2 + len(result.maps) * (1 + len(samplers))  # header, rule, rows
    assert all(name in "\n".join(table) for name in samplers)


def test_flip_survives_a_constant_reference():
    # FLIP's own exposure choice exits the process for a constant reference.
    reference = np.full((8, 8, 3), 0.5, np.float32)
    params = flip_parameters(reference)
    assert params["startExposure"] == params["stopExposure"] == pytest.approx(1.0)
    error_map, mean = flip(reference * 1.5, reference, params)
    assert error_map.shape == (8, 8) and 0 < mean <= 1
    assert flip_parameters(np.random.default_rng(0).random((8, 8, 3))) == {}


@pytest.mark.parametrize("samplers, message", [
    (["brdf", "nope"], "unknown sampler 'nope'"),
    (["brdf", "brdf"], "more than once"),
    ([], "no samplers"),
])
def test_bad_sampler_lists_raise_before_rendering(scene, samplers, message):
    with pytest.raises(FsglError, match=message):
        compare(scene, samplers, DEFAULT_ENVIRONMENTS, renderer_factory=_no_renderer)
    with pytest.raises(FsglError, match=message):
        parse_sampler_list(",".join(samplers))


def test_missing_environment_map_raises_before_rendering(scene, tmp_path):
    with pytest.raises(FsglError, match="environment map not found"):
        compare(scene, ["brdf"], [tmp_path / "none.exr"], renderer_factory=_no_renderer)


def test_spp_list_parsing():
    assert parse_spp_list("32,8, 16,8") == (8, 16, 32)
    for bad in ("8,x", "0,8", ""):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_spp_list(bad)


def _parse(*argv: str) -> argparse.Namespace:
    parser = Parser(prog="fsgl")  # fsgl's parser class: its subcommands take ``examples``
    add_compare_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["compare", *argv])


def test_output_folder_that_cannot_be_created_raises(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(FsglError, match="cannot create output folder"):
        cmd_compare(_parse("--out-dir", str(blocker / "sub"), "--samplers", "brdf"))


def test_unknown_sampler_on_the_command_line_raises(tmp_path):
    with pytest.raises(FsglError, match="unknown sampler 'nope'"):
        cmd_compare(_parse("--out-dir", str(tmp_path), "--samplers", "brdf,nope"))
    assert list(tmp_path.iterdir()) == []


def test_command_writes_figure_json_table_and_convergence(tmp_path, capsys):
    out = tmp_path / "new" / "compare"  # created, parents too
    args = _parse("--samplers", "brdf", "--env", str(DEFAULT_ENVIRONMENTS[0]), "--width", "24",
                  "--height", "18", "--spp", "4", "--reference-spp", "64", "--out-dir", str(out),
                  "--convergence", "2,4", "--quiet", "--no-warmup")
    assert args.grid == (16, 64) and args.exposure == 0.0 and args.seed == 0
    assert cmd_compare(args) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["compare.json", "compare.png", "convergence.json", "convergence.png"]
    assert all((out / name).stat().st_size > 0 for name in names)
    printed = capsys.readouterr()
    assert "relMSE" in printed.out and "overcast" in printed.out and printed.err == ""
    data = json.loads((out / "compare.json").read_text())
    assert (data["settings"]["width"], data["settings"]["height"], data["settings"]["spp"]) == (24, 18, 4)


def test_visibility_mode_applies_to_samplers_and_reference(scene, gl_ctx, tmp_path):
    small = scene.with_overrides(width=24, height=18)
    runs = {mode: compare(small, ["brdf"], DEFAULT_ENVIRONMENTS[:1], spp=4, reference_spp=64, ctx=gl_ctx,
                          visibility=mode, warmup=False) for mode in ("exact", "voxel")}
    exact, voxel = (runs[m].maps[0] for m in ("exact", "voxel"))
    assert not np.array_equal(exact.reference, voxel.reference)
    assert not np.array_equal(exact.samplers["brdf"].image, voxel.samplers["brdf"].image)
    write_json(runs["voxel"], tmp_path / "compare.json")
    assert json.loads((tmp_path / "compare.json").read_text())["settings"]["visibility"] == "voxel"
    with pytest.raises(FsglError, match="unknown visibility mode 'rays'"):
        compare(small, ["brdf"], DEFAULT_ENVIRONMENTS[:1], visibility="rays", renderer_factory=_no_renderer)
