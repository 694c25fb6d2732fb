"""No shadow test at all: not a mode (nothing to build, nothing a user asks for), the
structure that tools/bench_speed.py and tools/bench_visibility.py time the lighting pass
with, so that the difference to a mode is that mode's visibility work
(Renderer.shadow_test = False)."""

from __future__ import annotations

import moderngl

VISIBILITY_NONE = 3  # the VISIBILITY define's value (glsl/visibility/visibility.glsl)


class NoVisibility:
    """Every direction is visible; binds nothing, reads no shadow offset."""

    uses_shadow_offset = False

    @property
    def defines(self) -> dict[str, int]:
        return {"VISIBILITY": VISIBILITY_NONE}  # after the mode's own: this program tests nothing

    def bind(self, program: moderngl.Program) -> None:
        pass

    def release(self) -> None:
        pass


NO_VISIBILITY = NoVisibility()
