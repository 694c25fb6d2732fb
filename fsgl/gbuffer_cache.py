"""G-buffers kept across a Renderer's renders.

A G-buffer depends only on the scene's geometry and materials (fixed for a Renderer), the
camera, the sub-pixel jitter and the objects drawn (all, or all but the backdrops), so renders of one view -- other seeds, samplers, maps,
M -- can shade the same G-buffers again: at 64x48 with anti-aliasing that is four
G-buffer passes (mostly vertex work) and the edge mask's read-back saved per render.

The cache holds at most ``max_bytes`` of G-buffers that no render is using, dropping the
least recently used first; 0 keeps none (every render draws its own, as before). What a
render is using is never dropped under it: a render ``acquire``s its G-buffers and
``release``s each when done.
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Callable

import numpy as np

from fsgl.passes.gbuffer import GBuffer
from fsgl.passes.gbuffer_layout import BYTES_PER_PIXEL
from fsgl.scene import Camera

Jitter = tuple[float, float]
Drawn = tuple[int, ...] | None  # the indices of the objects drawn; None: all
DEFAULT_CACHE_BYTES = 64 << 20


def camera_key(camera: Camera) -> tuple:
    """What of a camera decides its G-buffer, as a hashable key (fields may be lists)."""
    return (tuple(map(float, camera.eye)), tuple(map(float, camera.target)), tuple(map(float, camera.up)),
            float(camera.fov_y), camera.width, camera.height, camera.projection, float(camera.ortho_height))


class GBufferCache:
    """G-buffers by (camera, jitter, objects drawn) and edge masks by (camera, jitters,
    objects drawn), for one Renderer."""

    def __init__(self, draw: Callable[[Camera, Jitter, Drawn, float], GBuffer],
                 max_bytes: int = DEFAULT_CACHE_BYTES) -> None:
        self._draw = draw
        self.max_bytes = max_bytes
        self._idle: OrderedDict[tuple, GBuffer] = OrderedDict()  # least recently used first
        self._in_use: dict[int, tuple[tuple, GBuffer, int]] = {}  # id -> (key, G-buffer, users)
        self._edges: OrderedDict[tuple, np.ndarray] = OrderedDict()

    def acquire(self, camera: Camera, jitter: Jitter, drawn: Drawn = None, footprint_scale: float = 1.0) -> GBuffer:
        """The G-buffer at ``jitter`` of the objects ``drawn``, its texture lookups over
        ``footprint_scale`` of the pixel: drawn now, or kept from an earlier render. Hand it
        back with ``release``."""
        key = (camera_key(camera), (float(jitter[0]), float(jitter[1])), drawn, float(footprint_scale))
        for ident, (used_key, gbuffer, users) in self._in_use.items():
            if used_key == key:
                self._in_use[ident] = (key, gbuffer, users + 1)
                return gbuffer
        gbuffer = self._idle.pop(key) if key in self._idle else self._draw(camera, jitter, drawn, footprint_scale)
        self._in_use[id(gbuffer)] = (key, gbuffer, 1)
        return gbuffer

    def release(self, gbuffer: GBuffer) -> None:
        """A render is done with ``gbuffer``: keep it while it fits, else free it."""
        key, _, users = self._in_use.pop(id(gbuffer))
        if users > 1:
            self._in_use[id(gbuffer)] = (key, gbuffer, users - 1)
            return
        self._idle[key] = gbuffer
        self._trim()

    def edges(self, camera: Camera, jitters: tuple[Jitter, ...], compute: Callable[[], np.ndarray],
              drawn: Drawn = None) -> np.ndarray:
        """The edge mask of the G-buffers at ``jitters``: ``compute()``'s, kept for the
        MAX_EDGE_MASKS views used last (it is a function of the view, as they are)."""
        key = (camera_key(camera), tuple((float(x), float(y)) for x, y in jitters), drawn)
        if key in self._edges:
            self._edges.move_to_end(key)
            return self._edges[key]
        mask = compute()
        mask.flags.writeable = False
        if self.max_bytes > 0:
            self._edges[key] = mask
            while len(self._edges) > MAX_EDGE_MASKS:
                self._edges.popitem(last=False)
        return mask

    @property
    def kept(self) -> int:
        """How many G-buffers are kept for later renders (not in use)."""
        return len(self._idle)

    def clear(self) -> None:
        """Free every kept G-buffer (those in use stay with their render)."""
        while self._idle:
            self._idle.popitem(last=False)[1].release()
        self._edges.clear()

    def _trim(self) -> None:
        kept = sum(_bytes(g) for g in self._idle.values())
        while self._idle and kept > self.max_bytes:
            gbuffer = self._idle.popitem(last=False)[1]
            kept -= _bytes(gbuffer)
            gbuffer.release()


MAX_EDGE_MASKS = 16  # views whose edge masks are kept (a bool per pixel each)


def _bytes(gbuffer: GBuffer) -> int:
    width, height = gbuffer.size
    return width * height * BYTES_PER_PIXEL
