"""Setting uniforms on programs whose compiler may have removed them."""

from __future__ import annotations

import moderngl


def set_uniform(program: moderngl.Program | moderngl.ComputeShader, name: str, value: object) -> None:
    """``program[name] = value``, where the program has ``name``: uniforms the compiler
    optimised away are absent, and that is fine (e.g. for an estimator that reads none)."""
    if name in program:
        program[name].value = value
