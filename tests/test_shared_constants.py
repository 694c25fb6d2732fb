"""The tables that every program gets as defines besides the bindings: the G-buffer layout
(fsgl/passes/gbuffer_layout.py) and the constants Python and GLSL share
(fsgl/shared_constants.py). Each number is written once, in Python; no GLSL file repeats it."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FREE
from fsgl.gl.shaders import TABLES
from fsgl import shared_constants
from fsgl.passes import gbuffer_layout

from test_bindings import REPO, SHADER_FILES

# The literals GLSL once wrote for these (now defines), as a GLSL file might write them again.
_UINT_LITERALS = {name: value for name, value in shared_constants.UINTS.items() if value > 16}
_FLOAT_LITERALS = ("0.99999994", "2.3283064e-10", "16777216.0", "5.9604645e-08")


def _code(path: Path) -> str:
    """The file without its comments."""
    text = re.sub(r"/\*.*?\*/", "", path.read_text(), flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def test_no_name_is_in_two_tables():
    names = [name for table in TABLES.values() for name in table]
    assert len(names) == len(set(names))


def test_the_gbuffer_layout_is_one_table():
    assert [target.location for target in gbuffer_layout.LAYOUT] == list(range(len(gbuffer_layout.LAYOUT)))
    assert gbuffer_layout.BYTES_PER_PIXEL == len(gbuffer_layout.TARGETS) * 16 + 4
    from fsgl.passes.gbuffer import TARGETS
    assert TARGETS == gbuffer_layout.TARGETS
    frag = (REPO / "glsl" / "gbuffer" / "gbuffer.frag").read_text()
    outs = re.findall(r"layout\(location = (\w+)\) out vec4 out_(\w+);", frag)
    assert outs == [(f"GBUFFER_LOCATION_{name.upper()}", name) for name in gbuffer_layout.TARGETS]
    surface = (REPO / "glsl" / "lighting" / "surface.glsl").read_text()
    assert re.findall(r"uniform sampler2D gbuffer_(\w+);", surface) == list(gbuffer_layout.TARGETS)


def test_the_w_channels_by_name():
    reads = {name: np.full((1, 2, 4), k, np.float32) for k, name in enumerate(gbuffer_layout.TARGETS)}
    for name, target in gbuffer_layout.BY_NAME.items():
        reads[name][..., 3] = 10 + target.location
    assert gbuffer_layout.coverage(reads).tolist() == [[10, 10]]
    assert gbuffer_layout.view_depth(reads).tolist() == [[11, 11]]
    assert gbuffer_layout.object_index(reads).tolist() == [[13, 13]]


@pytest.mark.parametrize("path", SHADER_FILES, ids=lambda path: str(path.relative_to(REPO)))
def test_glsl_writes_no_shared_constant(path: Path):
    code = _code(path)
    assert not re.search(r"\blocation\s*=\s*\d", code) or "gbuffer" not in path.parts, \
        "a literal G-buffer location; name it in fsgl/passes/gbuffer_layout.py"
    for name, value in _UINT_LITERALS.items():
        assert not re.search(rf"\b({value}u?|{value:#x}u?)\b", code, flags=re.I), \
            f"{value}: the define {name} (fsgl/shared_constants.py)"
    for literal in _FLOAT_LITERALS:
        assert literal not in code, f"{literal}: a define of fsgl/shared_constants.py"
    for name in (*shared_constants.GLSL_DEFINES, *gbuffer_layout.GLSL_DEFINES):
        assert not re.search(rf"\b(const\s+\w+\s+{name}\b|#\s*define\s+{name}\b)", code), \
            f"{name} is defined for every program by the loader"


def test_python_takes_them_from_the_table():
    from fsgl.envmap import BELOW_ONE
    from fsgl.sampling import random
    from fsgl.shading_normal import MIN_COS
    assert int(random.PCG_MULTIPLIER) == shared_constants.PCG_MULTIPLIER
    assert random.STREAM_SHADOW_RAYS == shared_constants.STREAM_SHADOW_RAYS
    assert BELOW_ONE == np.nextafter(np.float32(1), np.float32(0))
    assert MIN_COS == np.float32(shared_constants.SHADING_NORMAL_MIN_COS)
    assert np.float32(shared_constants.INV_2_24) == np.float32(2.0 ** -24)


def test_every_program_gets_them_and_callers_cannot_redefine_them(tmp_path, gl_ctx):
    uints, floats = list(shared_constants.UINTS), list(shared_constants.FLOATS)
    (tmp_path / "a.comp").write_text(
        "#version 430\nlayout(local_size_x = 1) in;\n"
        "layout(std430, binding = BINDING_FREE_0) buffer U { uint u[]; };\n"
        "layout(std430, binding = BINDING_FREE_1) buffer F { float f[]; };\n"
        "void main() {\n"
        + "".join(f"    u[{k}] = {name};\n" for k, name in enumerate(uints))
        + f"    u[{len(uints)}] = uint(GBUFFER_LOCATION_GEOMETRIC);\n"
        + "".join(f"    f[{k}] = {name};\n" for k, name in enumerate(floats))
        + "}\n")
    loader = ShaderLoader(gl_ctx, tmp_path)
    program = loader.compute("a.comp")
    u_buffer = gl_ctx.buffer(reserve=4 * (len(uints) + 1))
    f_buffer = gl_ctx.buffer(reserve=4 * len(floats))
    u_buffer.bind_to_storage_buffer(BINDING_FREE)
    f_buffer.bind_to_storage_buffer(BINDING_FREE + 1)
    program.run(1)
    words = np.frombuffer(u_buffer.read(), np.uint32).tolist()
    assert words == [*shared_constants.UINTS.values(), gbuffer_layout.BY_NAME["geometric"].location]
    values = np.frombuffer(f_buffer.read(), np.float32)
    assert values.tobytes() == np.float32(list(shared_constants.FLOATS.values())).tobytes()
    for obj in (u_buffer, f_buffer):
        obj.release()
    with pytest.raises(FsglError, match="STREAM_ENV: defined by fsgl/shared_constants.py"):
        loader.compute("a.comp", {"STREAM_ENV": 3})
    with pytest.raises(FsglError, match="GBUFFER_LOCATION_NORMAL: defined by fsgl/passes/gbuffer_layout.py"):
        loader.compute("a.comp", {"GBUFFER_LOCATION_NORMAL": 1})
