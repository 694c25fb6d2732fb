"""Work in progress (issue 4)."""

from __future__ import annotations

from fsgl.errors import FsglError


class DistanceCube:
    @staticmethod
    def build(ctx, loader, geometry) -> "DistanceCube":
        raise FsglError("visibility mode cube is not implemented yet")
