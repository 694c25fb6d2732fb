"""The binding table (fsgl/gl/bindings.py): one number per thing, and the only source of them."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader, bindings
from fsgl.passes.gbuffer import TARGETS
from fsgl.resources import GLSL_DIR

from conftest import KERNELS

REPO = Path(__file__).resolve().parent.parent
SHADER_FILES = sorted(path for folder in (GLSL_DIR, KERNELS) for path in folder.rglob("*")
                      if path.suffix in (".glsl", ".comp", ".vert", ".frag"))


def repeated(table: dict[str, int]) -> dict[int, list[str]]:
    counts = Counter(table.values())
    return {n: [name for name, m in table.items() if m == n] for n, c in counts.items() if c > 1}


def test_no_two_storage_buffers_or_texture_units_share_a_number():
    assert bindings.STORAGE_BUFFERS and bindings.TEXTURE_UNITS
    assert repeated(bindings.STORAGE_BUFFERS) == {}
    assert repeated(bindings.TEXTURE_UNITS) == {}
    assert bindings.BINDING_FREE > max(bindings.STORAGE_BUFFERS.values())


def test_every_gbuffer_target_has_its_unit():
    # LightingPass.render binds G-buffer target <name> to UNIT_GBUFFER_<NAME>.
    assert {f"UNIT_GBUFFER_{name.upper()}" for name in TARGETS} == {
        name for name in bindings.TEXTURE_UNITS if name.startswith("UNIT_GBUFFER_")}


def test_the_table_fits_the_driver(gl_ctx):
    last = bindings.BINDING_FREE + bindings.FREE_BINDINGS - 1
    assert last < int(gl_ctx.info["GL_MAX_SHADER_STORAGE_BUFFER_BINDINGS"])
    assert max(bindings.TEXTURE_UNITS.values()) < int(gl_ctx.info["GL_MAX_COMBINED_TEXTURE_IMAGE_UNITS"])


@pytest.mark.parametrize("path", SHADER_FILES, ids=lambda path: str(path.relative_to(REPO)))
def test_glsl_takes_its_bindings_from_the_table(path: Path):
    text = path.read_text()
    assert not re.search(r"\bbinding\s*=\s*\d", text), "a literal binding number; name it in fsgl/gl/bindings.py"
    for name in re.findall(r"\bbinding\s*=\s*(\w+)", text):
        assert name in bindings.GLSL_DEFINES, name


def test_python_binds_by_the_table():
    literal = re.compile(r"bind_to_storage_buffer\(\s*\d")
    offenders = [f"{path.relative_to(REPO)}:{number}" for folder in ("fsgl", "tests", "tools")
                 for path in sorted((REPO / folder).rglob("*.py"))
                 for number, line in enumerate(path.read_text().splitlines(), 1) if literal.search(line)]
    assert offenders == []


def test_every_program_gets_the_table_and_callers_cannot_redefine_it(tmp_path, gl_ctx):
    (tmp_path / "a.comp").write_text("#version 430\nlayout(local_size_x = 1) in;\n"
                                     "layout(std430, binding = BINDING_FREE_1) buffer B { uint b[]; };\n"
                                     "void main() { b[0] = uint(BINDING_CUBE_OBJECTS + UNIT_CUBE_ATLAS); }\n")
    loader = ShaderLoader(gl_ctx, tmp_path)
    loader.compute("a.comp")
    with pytest.raises(FsglError, match="BINDING_FREE: defined by fsgl/gl/bindings.py"):
        loader.compute("a.comp", {"BINDING_FREE": 3})
