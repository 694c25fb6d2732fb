"""What a caller of Renderer.render hears of a render, and how its draws are cut: nothing
here changes the image (fsgl.settings.RenderSettings does)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from fsgl.errors import FsglError
from fsgl.pass_timer import PassTimer

ProgressCallback = Callable[[int, int], None]  # (passes done, passes in all)


@dataclass(frozen=True)
class RenderHooks:
    """
    Attributes:
        progress: called as ``progress(done, total)`` after each lighting pass.
        rows_per_draw: image rows per lighting draw (None: the whole image); the image is
            the same, bit for bit.
        between_draws: called after each draw (each band, or each pass), once the GPU has
            finished it: a caller that must stay responsive (``fsgl view``) can abandon the
            render there by raising, since a single draw cannot be interrupted.
        pass_timer: adds the seconds of the G-buffer and lighting passes (GPU timer
            queries) and of the image's read-back to the host (fsgl.pass_timer).
    """

    progress: ProgressCallback | None = None
    rows_per_draw: int | None = None
    between_draws: Callable[[], None] | None = None
    pass_timer: PassTimer | None = None

    def __post_init__(self) -> None:
        rows = self.rows_per_draw
        if rows is not None and (isinstance(rows, bool) or not isinstance(rows, int) or rows < 1):
            raise FsglError(f"rows_per_draw must be a whole number >= 1, got {rows!r}")
