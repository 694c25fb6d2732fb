"""The GLSL loader: includes, defines, and errors that name the original file and line."""

from __future__ import annotations

from pathlib import Path

import pytest

from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader
from fsgl.materials import TEXTURE_SLOT_DEFINES


def write(folder: Path, name: str, text: str) -> None:
    (folder / name).parent.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text)


def test_include_and_defines_expand(tmp_path, gl_ctx):
    write(tmp_path, "main.comp", '#version 430\nlayout(local_size_x = 1) in;\n#include "lib/a.glsl"\n'
                                 '#include "lib/a.glsl"\nvoid main() { float x = twice(VALUE); }\n')
    write(tmp_path, "lib/a.glsl", "float twice(float x) { return 2.0 * x * SCALE; }\n")
    loader = ShaderLoader(gl_ctx, tmp_path)
    source = loader.source("main.comp", {"VALUE": 1.5, "SCALE": 2, "FLAG": True})
    assert source.text.startswith("#version 430\n#define VALUE 1.5\n#define SCALE 2\n#define FLAG 1\n")
    assert source.text.count("float twice") == 1  # each file once per stage
    loader.compute("main.comp", {"VALUE": 1.5, "SCALE": 2})  # compiles


def test_compile_error_names_included_file_and_line(tmp_path, gl_ctx):
    write(tmp_path, "main.comp", '#version 430\nlayout(local_size_x = 1) in;\n#include "b.glsl"\n'
                                 "void main() { float x = f(); }\n")
    write(tmp_path, "b.glsl", "// a comment\n\nfloat f() { return not_declared; }\n")
    with pytest.raises(FsglError, match=r"b\.glsl:3: .*not_declared"):
        ShaderLoader(gl_ctx, tmp_path).compute("main.comp")


def test_error_after_include_points_back_into_parent(tmp_path, gl_ctx):
    write(tmp_path, "main.comp", '#version 430\nlayout(local_size_x = 1) in;\n#include "b.glsl"\n'
                                 "void main() { float x = f() + oops; }\n")
    write(tmp_path, "b.glsl", "float f() { return 1.0; }\n")
    with pytest.raises(FsglError, match=r"main\.comp:4: .*oops"):
        ShaderLoader(gl_ctx, tmp_path).compute("main.comp")


def test_the_error_is_named_not_a_warning_before_it(tmp_path, gl_ctx):
    write(tmp_path, "main.comp", "#version 430\nlayout(local_size_x = 1) in;\n"
                                 "float unset; float g() { float y; return y + unset; }\n"
                                 "void main() { float x = g() + oops; }\n")
    with pytest.raises(FsglError, match=r"main\.comp:4: .*oops"):
        ShaderLoader(gl_ctx, tmp_path).compute("main.comp")


def test_missing_include_and_version(tmp_path, gl_ctx):
    write(tmp_path, "a.comp", '#version 430\n#include "nowhere.glsl"\n')
    write(tmp_path, "b.comp", "void main() {}\n")
    loader = ShaderLoader(gl_ctx, tmp_path)
    with pytest.raises(FsglError, match=r"a\.comp:2: shader file not found: nowhere\.glsl"):
        loader.source("a.comp")
    with pytest.raises(FsglError, match="must start with #version"):
        loader.source("b.comp")


def test_include_cycle_is_bounded(tmp_path, gl_ctx):
    write(tmp_path, "a.comp", '#version 430\n#include "x.glsl"\n')
    write(tmp_path, "x.glsl", '#include "y.glsl"\n')
    write(tmp_path, "y.glsl", '#include "x.glsl"\n')
    # Each file is included once, so a cycle terminates instead of recursing forever.
    assert ShaderLoader(gl_ctx, tmp_path).source("a.comp").text.count("#line") >= 2


def test_shipped_programs_compile(gl_ctx):
    loader = ShaderLoader(gl_ctx)
    every_slot = (1 << TEXTURE_SLOT_DEFINES["TEXTURE_SLOT_COUNT"]) - 1
    for slots in (0, every_slot):  # the G-buffer variants that read no texture and every one
        loader.program("gbuffer/gbuffer.vert", "gbuffer/gbuffer.frag",
                       {**TEXTURE_SLOT_DEFINES, "MATERIAL_TEXTURES": slots})


def test_a_program_is_built_once_per_context_and_source(tmp_path, gl_ctx):
    write(tmp_path, "main.comp", "#version 430\nlayout(local_size_x = 1) in;\n"
                                 "layout(std430, binding = BINDING_FREE) buffer Out { float v; };\n"
                                 "void main() { v = VALUE; }\n")
    first = ShaderLoader(gl_ctx, tmp_path).compute("main.comp", {"VALUE": 1.5})
    assert ShaderLoader(gl_ctx, tmp_path).compute("main.comp", {"VALUE": 1.5}) is first  # another loader, one cache
    other = ShaderLoader(gl_ctx, tmp_path).compute("main.comp", {"VALUE": 2.5})
    assert other is not first  # other defines, another program
    write(tmp_path, "main.comp", "#version 430\nlayout(local_size_x = 1) in;\n"
                                 "layout(std430, binding = BINDING_FREE) buffer Out { float v; };\n"
                                 "void main() { v = VALUE + 1.0; }\n")
    assert ShaderLoader(gl_ctx, tmp_path).compute("main.comp", {"VALUE": 1.5}) is not first  # an edited file


def test_another_context_builds_its_own(gl_ctx):
    class OtherContext:  # another context object, which compiles on gl_ctx (one GL context stays current)
        def __getattr__(self, name: str):
            return getattr(gl_ctx, name)

    program = ShaderLoader(gl_ctx).program("viewer/fullscreen.vert", "viewer/display.frag")
    other = ShaderLoader(OtherContext()).program("viewer/fullscreen.vert", "viewer/display.frag")  # type: ignore[arg-type]
    assert other is not program
    assert ShaderLoader(gl_ctx).program("viewer/fullscreen.vert", "viewer/display.frag") is program
