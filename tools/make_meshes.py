"""Generate the meshes of the default scene into assets/meshes/ (binary PLY with normals).

    python tools/make_meshes.py [--out assets/meshes]

Deterministic. Every mesh is built with numpy and carries exact analytic vertex normals:

- ground.ply       an 8×8 square at y = 0 centred at the origin, normal +Y (2 triangles)
- sphere.ply       unit sphere, an icosphere subdivided 4 times (5120 triangles)
- rounded_box.ply  unit cube [−½, ½]³ with edges and corners rounded (radius 0.12)
- torus_knot.ply   (2, 3) torus knot (trefoil), a tube around the knot curve, scaled to
                   fit the unit sphere: non-convex, it shadows itself (30720 triangles)
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from fsgl.mesh import load_mesh  # noqa: E402

GROUND_HALF_SIZE = 4.0
SPHERE_SUBDIVISIONS = 4
BOX_CORNER_RADIUS = 0.12
BOX_ARC_SEGMENTS = 6       # per 45° of each rounded edge (two faces meet in the middle)
BOX_FLAT_SEGMENTS = 6      # across the flat part of a face
KNOT_PQ = (2, 3)
KNOT_TUBE_RADIUS = 0.4     # in units of the knot curve (major radius 2, minor radius 1)
KNOT_SEGMENTS = (640, 24)  # along the curve, around the tube


def orient_outward(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Flip triangles whose winding disagrees with their vertices' normals."""
    tri = vertices[faces]
    geometric = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    flip = np.einsum("ij,ij->i", geometric, normals[faces].sum(axis=1)) < 0
    faces = faces.copy()
    faces[flip] = faces[flip][:, ::-1]
    return faces


def weld(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray,
         decimals: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge vertices at the same position (patch seams), so the surface is watertight."""
    _, first, inverse = np.unique(np.round(vertices, decimals), axis=0, return_index=True,
                                  return_inverse=True)
    return vertices[first], inverse.reshape(-1)[faces], normals[first]


def grid_faces(rows: int, cols: int, closed_cols: bool = False) -> np.ndarray:
    """Two triangles per cell of a rows×cols vertex grid (row-major indices)."""
    c_end = cols if closed_cols else cols - 1
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(c_end), indexing="ij")
    a = r * cols + c
    b = r * cols + (c + 1) % cols
    d, e = a + cols, b + cols
    return np.concatenate([np.stack([a, d, b], -1).reshape(-1, 3),
                           np.stack([b, d, e], -1).reshape(-1, 3)])


# -- shapes ---------------------------------------------------------------------------------
def ground() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    h = GROUND_HALF_SIZE
    vertices = np.array([[-h, 0, -h], [h, 0, -h], [h, 0, h], [-h, 0, h]], dtype=np.float64)
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    return vertices, np.array([[0, 2, 1], [0, 3, 2]]), normals


def sphere() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ico = trimesh.creation.icosphere(subdivisions=SPHERE_SUBDIVISIONS, radius=1.0)
    vertices = np.asarray(ico.vertices, dtype=np.float64)
    normals = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    return normals.copy(), np.asarray(ico.faces), normals


def rounded_box() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each point p of a subdivided cube is moved to q + r·(p − q)/|p − q|, q = p clamped
    to the inner box [−(½−r), ½−r]³; the grid is spaced so the arcs get equal angles."""
    h, r = 0.5, BOX_CORNER_RADIUS
    inner = h - r
    arc = inner + r * np.tan(np.linspace(0, math.pi / 4, BOX_ARC_SEGMENTS + 1)[1:])
    coords = np.concatenate([-arc[::-1], np.linspace(-inner, inner, BOX_FLAT_SEGMENTS + 1), arc])
    a, b = np.meshgrid(coords, coords, indexing="ij")
    n = len(coords)
    parts_v, parts_f = [], []
    for axis in range(3):
        for side in (-h, h):
            p = np.empty((n * n, 3))
            p[:, axis] = side
            p[:, (axis + 1) % 3], p[:, (axis + 2) % 3] = a.ravel(), b.ravel()
            parts_f.append(grid_faces(n, n) + sum(len(v) for v in parts_v))
            parts_v.append(p)
    p = np.concatenate(parts_v)
    q = np.clip(p, -inner, inner)
    normals = (p - q) / np.linalg.norm(p - q, axis=1, keepdims=True)
    vertices = q + r * normals
    faces = np.concatenate(parts_f)
    return weld(vertices, orient_outward(vertices, faces, normals), normals)


def knot_curve(t: np.ndarray) -> np.ndarray:
    p, q = KNOT_PQ
    rho = 2.0 + np.cos(q * t)
    return np.stack([rho * np.cos(p * t), rho * np.sin(p * t), -np.sin(q * t)], axis=-1)


def parallel_transport_frames(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(normal, binormal) along a closed polyline, free of the Frenet frame's flips; the
    twist that transport accumulates around the loop is spread evenly so the tube closes."""
    tangent = np.roll(points, -1, axis=0) - np.roll(points, 1, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    normal = np.empty_like(points)
    seed = np.cross(tangent[0], [0.0, 0.0, 1.0])
    normal[0] = seed / np.linalg.norm(seed)
    for i in range(1, len(points)):
        n = normal[i - 1] - tangent[i] * (normal[i - 1] @ tangent[i])
        normal[i] = n / np.linalg.norm(n)
    # Angle from the transported frame at the end back to the start frame.
    end = normal[-1] - tangent[0] * (normal[-1] @ tangent[0])
    end /= np.linalg.norm(end)
    twist = math.atan2(np.cross(end, normal[0]) @ tangent[0], end @ normal[0])
    angle = twist * np.arange(len(points)) / len(points)
    binormal = np.cross(tangent, normal)
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return c * normal + s * binormal, c * binormal - s * normal


def torus_knot() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    along, around = KNOT_SEGMENTS
    t = np.arange(along) / along * 2 * math.pi
    centre = knot_curve(t)
    check_tube_clearance(centre)
    normal, binormal = parallel_transport_frames(centre)
    psi = np.arange(around) / around * 2 * math.pi
    # Rows of the grid run along the curve (closed), columns around the tube (closed).
    radial = (np.cos(psi)[None, :, None] * normal[:, None] + np.sin(psi)[None, :, None] * binormal[:, None])
    normals = radial.reshape(-1, 3)
    vertices = (centre[:, None] + KNOT_TUBE_RADIUS * radial).reshape(-1, 3)
    rows = grid_faces(along + 1, around, closed_cols=True)
    faces = np.where(rows >= along * around, rows - along * around, rows)  # close the loop
    faces = orient_outward(vertices, faces, normals)
    scale = 1.0 / np.linalg.norm(vertices, axis=1).max()
    return vertices * scale, faces, normals


def check_tube_clearance(centre: np.ndarray) -> None:
    """The tube must not intersect itself: strands stay more than a diameter apart."""
    n = len(centre)
    index = np.arange(n)
    closest = np.inf
    for start in range(0, n, 256):  # rows of the n x n distances at a time: 20k points need no 9 GB
        rows = slice(start, start + 256)
        dist = np.linalg.norm(centre[rows, None] - centre[None], axis=-1)
        gap = np.abs(index[rows, None] - index[None])
        far_along = np.minimum(gap, n - gap) > n // 8  # points of different strands
        closest = min(closest, float(dist[far_along].min()))
    if closest < 2.2 * KNOT_TUBE_RADIUS:
        raise SystemExit(f"torus knot tube intersects itself: strands {closest:.3f} apart")


SHAPES = {"ground": ground, "sphere": sphere, "rounded_box": rounded_box, "torus_knot": torus_knot}


def write_ply(path: Path, vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray) -> None:
    mesh = trimesh.Trimesh(vertices=vertices.astype(np.float32), faces=faces.astype(np.int32),
                           vertex_normals=normals.astype(np.float32), process=False)
    path.write_bytes(mesh.export(file_type="ply", encoding="binary", vertex_normal=True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).resolve().parents[1] / "assets" / "meshes")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, make in SHAPES.items():
        path = args.out / f"{name}.ply"
        write_ply(path, *make())
        mesh = load_mesh(path)  # read back as fsgl will
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        print(f"{path}: {len(mesh.faces)} triangles, {len(mesh.vertices)} vertices, "
              f"{path.stat().st_size / 1024:.0f} KiB, watertight={tm.is_watertight}")


if __name__ == "__main__":
    main()
