"""Work in progress (issue 4)."""

from __future__ import annotations

from fsgl.errors import FsglError


class VoxelGrid:
    @staticmethod
    def build(ctx, loader, geometry) -> "VoxelGrid":
        raise FsglError("visibility mode voxels is not implemented yet")
