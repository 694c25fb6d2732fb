"""Fuzzing the loaders: any scene file or map gives a valid result or an FsglError, nothing else.

Scene files are random TOML built from the schema's keys (plus unknown ones) with values
of every TOML type, random edits of a valid file, and random dicts; maps are random
arrays (NaN, Inf, negative, huge, odd shapes and dtypes) and random damage to files.
"""

from __future__ import annotations

import functools
import json
import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from fsgl.envmap import MAX_RADIANCE, EnvironmentMap, validate_radiance
from fsgl.errors import FsglError
from fsgl.image_io import write_image
from fsgl.scene import Environment, Scene, load_scene

FUZZ = settings(max_examples=150, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def folder() -> Path:
    """A folder with a mesh and a map that fuzzed scene files may name."""
    with tempfile.TemporaryDirectory() as name:
        path = Path(name)
        trimesh.creation.box().export(path / "m.ply")
        write_image(path / "sky.exr", np.ones((4, 8, 3), np.float32))
        yield path


# -- TOML text from values -----------------------------------------------------------------------
def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(value)


def toml_text(sections: dict[str, dict[str, Any]], objects: list[dict[str, Any]]) -> str:
    lines: list[str] = []
    for name, table in sections.items():
        lines.append(f"[{name}]")
        lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in table.items()]
    for table in objects:
        lines.append("[[object]]")
        lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


numbers = st.one_of(st.integers(-2**63, 2**63 - 1), st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, 16384, 16385, 1e9, 1e10]))
scalars = st.one_of(numbers, st.booleans(), st.text(max_size=8),
                    st.sampled_from(["m.ply", "sky.exr", "missing.ply", "", "..", "m.ply\x00"]))
values = st.one_of(scalars, st.lists(numbers, max_size=4), st.lists(scalars, max_size=4))
KEYS = {"camera": ["eye", "target", "up", "fov_y", "width", "height"],
        "environment": ["path", "constant", "rotation_deg", "scale"],
        "object": ["mesh", "translate", "rotate_deg", "scale", "albedo", "name"]}


def table(section: str) -> st.SearchStrategy[dict[str, Any]]:
    keys = st.one_of(st.sampled_from(KEYS[section]), st.text(min_size=1, max_size=6))
    return st.dictionaries(keys, values, max_size=6)


scene_texts = st.builds(
    toml_text,
    st.fixed_dictionaries({}, optional={"camera": table("camera"), "environment": table("environment"),
                                        "extra": table("camera")}),
    st.lists(table("object"), max_size=3))


def loads_or_fails_cleanly(source: Any, base_dir: Path | None = None) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # repairs announce themselves; not what is tested here
        try:
            scene = load_scene(source, base_dir=base_dir)
        except FsglError as exc:
            assert str(exc) and "\n" not in str(exc)
            return
    assert isinstance(scene, Scene)
    for obj in scene.objects:  # what the renderer would use is valid
        mesh = obj.world_mesh()
        assert np.isfinite(mesh.vertices).all() and np.isfinite(mesh.normals).all()


@FUZZ
@given(text=scene_texts)
def test_random_scene_files(folder, text):
    path = folder / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    loads_or_fails_cleanly(path)


VALID = """[camera]
eye = [0.0, 1.6, 3.6]
target = [0.0, 0.35, 0.0]
fov_y = 38.0
width = 32
height = 24

[environment]
path = "sky.exr"
rotation_deg = 10.0
scale = 1.0

[[object]]
mesh = "m.ply"
translate = [0.0, 0.0, 0.0]
rotate_deg = [0.0, 45.0, 0.0]
scale = [1.0, 2.0, 1.0]
albedo = [0.8, 0.8, 0.8]
"""


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(0, len(VALID)), st.integers(0, 3),
                                st.sampled_from(list("[]=\"'.,#\n 0123456789e-+abcnifx") + ["\x00", "\u00e9"])),
                      min_size=1, max_size=6))
def test_randomly_edited_scene_files(folder, edits):
    text = VALID
    for position, removed, inserted in edits:
        text = text[:position] + inserted + text[position + removed:]
    path = folder / "edited.toml"
    path.write_text(text, encoding="utf-8")
    loads_or_fails_cleanly(path)


anything = st.recursive(st.one_of(st.none(), scalars), lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.one_of(st.text(max_size=6), st.integers()), inner, max_size=4)),
    max_leaves=12)


@FUZZ
@given(data=st.dictionaries(st.one_of(st.sampled_from(["camera", "environment", "object"]), st.text(max_size=6),
                                      st.integers()), anything, max_size=4))
def test_random_scene_dicts(folder, data):
    loads_or_fails_cleanly(data, base_dir=folder)


# -- maps ----------------------------------------------------------------------------------------
# Edge values of a map: signed zeros, a small negative, a subnormal, radiances past the
# limit. Each is rounded to the array's dtype first: hypothesis refuses an element that the
# dtype cannot hold exactly (-1e-3 is no float32).
EDGE_TEXELS = (0.0, -0.0, -1e-3, 1e-40, 1e18, 1e19, 3e38)


def texels(dtype: type[np.floating]) -> st.SearchStrategy[float]:
    """Any float of ``dtype``'s width, NaN and infinities included, or an edge value."""
    width = np.finfo(dtype).bits
    return st.one_of(st.floats(allow_nan=True, allow_infinity=True, width=width),
                     st.sampled_from([float(dtype(v)) for v in EDGE_TEXELS]))


shapes = st.tuples(st.integers(0, 6), st.integers(0, 12), st.integers(0, 5))


def valid_or_fails_cleanly(make: Any) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            radiance = make()
        except FsglError as exc:
            assert str(exc) and "\n" not in str(exc)
            return
    assert radiance.dtype == np.float32 and radiance.ndim == 3 and radiance.shape[2] == 3
    assert radiance.shape[1] == 2 * radiance.shape[0] >= 4
    assert np.isfinite(radiance).all() and radiance.min() >= 0 and radiance.max() <= MAX_RADIANCE


@FUZZ
@given(pixels=hnp.arrays(np.float64, shapes, elements=texels(np.float64)),
       dtype=st.sampled_from([np.float16, np.float32, np.float64]),
       scale=st.one_of(st.just(1.0), st.floats(0, 1e30)))
def test_random_radiance_arrays(pixels, dtype, scale):
    with np.errstate(over="ignore"):  # half precision overflows to Inf: one more case
        pixels = pixels.astype(dtype)
    valid_or_fails_cleanly(lambda: validate_radiance(pixels, "fuzz", scale))


@FUZZ
@given(pixels=hnp.arrays(st.sampled_from([np.int32, np.uint8, np.bool_, np.complex64]), st.just((2, 4, 3))))
def test_radiance_arrays_of_other_types(pixels):
    valid_or_fails_cleanly(lambda: validate_radiance(pixels, "fuzz"))


@FUZZ
@given(h=st.integers(1, 6), channels=st.integers(1, 4), fmt=st.sampled_from(["half", "float"]),
       data=st.data())
def test_random_map_files(folder, h, channels, fmt, data):
    w = data.draw(st.sampled_from([2 * h, 2 * h + 1, h]))
    pixels = data.draw(hnp.arrays(np.float32, (h, w, channels), elements=texels(np.float32)))
    # Any primaries, also malformed ones: converted, or a one-line error (fsgl/colour.py).
    chromaticities = data.draw(st.none() | st.lists(st.floats(width=32), min_size=1, max_size=9)
                               | st.lists(st.floats(-1, 2, width=32), min_size=8, max_size=8))
    path = folder / "fuzz.exr"
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(w, h, channels, fmt)
    if chromaticities is not None:
        spec.attribute("chromaticities", oiio.TypeDesc(f"float[{len(chromaticities)}]"), tuple(chromaticities))
    assert out.open(str(path), spec)
    out.write_image(pixels)
    out.close()
    valid_or_fails_cleanly(lambda: EnvironmentMap.load(Environment(path=path)).radiance)


@functools.cache
def map_bytes() -> bytes:
    with tempfile.TemporaryDirectory() as name:
        path = Path(name) / "m.exr"
        write_image(path, np.random.default_rng(0).random((16, 32, 3)).astype(np.float32) * 4)
        return path.read_bytes()


@FUZZ
@given(cut=st.integers(0, 100), damage=st.lists(st.tuples(st.floats(0, 1), st.integers(0, 255)), max_size=8))
def test_damaged_map_files(folder, cut, damage):
    whole = map_bytes()
    data = bytearray(whole[:max(1, len(whole) * (100 - cut) // 100)])
    for where, byte in damage:
        data[min(len(data) - 1, int(where * len(data)))] = byte
    path = folder / "damaged.exr"
    path.write_bytes(bytes(data))
    valid_or_fails_cleanly(lambda: EnvironmentMap.load(Environment(path=path)).radiance)
