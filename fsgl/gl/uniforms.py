"""Setting uniforms on programs whose compiler may have removed them.

The GLSL compiler removes the uniforms a program variant does not read (a sampler that
reads no product tables, a visibility mode compiled away), so a program may lack a
uniform the host sets. ``set_uniform`` requires the uniform: a misspelt name is an
internal error, not a silent no-op. ``optional=True`` is for a uniform that some
variants of the program legitimately lack; say at the call which ones.
"""

from __future__ import annotations

import moderngl

from fsgl.errors import FsglError


def set_uniform(program: moderngl.Program | moderngl.ComputeShader, name: str, value: object,
                optional: bool = False) -> None:
    """``program[name] = value``.

    Raises:
        FsglError: the program has no uniform ``name`` (an internal error) and not ``optional``.
    """
    if name in program:
        program[name].value = value
    elif not optional:
        raise FsglError(f"internal error: program {program_label(program)} has no uniform {name}")


def program_label(program: moderngl.Program | moderngl.ComputeShader) -> str:
    """The program's shader files, as fsgl.gl.ShaderLoader labels it (``extra``), else its GL name."""
    label = getattr(program, "extra", None)
    return label if isinstance(label, str) else f"#{program.glo}"
