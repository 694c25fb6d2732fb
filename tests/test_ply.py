"""fsgl.ply reads plain binary PLY into the arrays trimesh's reader gives, and leaves every
other file to trimesh; loading the default scene or a PLY model does not import trimesh."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fsgl.mesh import from_trimesh_geometry, load_mesh, read_geometry
from fsgl.ply import read_ply_triangles
from fsgl.resources import ASSETS_DIR

ASSET_MESHES = sorted((ASSETS_DIR / "meshes").glob("*.ply"))


def write_ply(path: Path, vertex_props: list[tuple[str, str]], vertices: np.ndarray,
              faces: np.ndarray, count_type: str = "uchar", index_type: str = "int",
              endian: str = "<", counts: np.ndarray | None = None, tail: bytes = b"") -> Path:
    """A binary PLY of the given vertex properties (PLY type, name) and triangle faces."""
    codes = {"float": "f4", "double": "f8", "uchar": "u1", "ushort": "u2", "int": "i4", "uint": "u4"}
    header = ["ply", f"format binary_{'little' if endian == '<' else 'big'}_endian 1.0",
              "comment written by tests/test_ply.py", f"element vertex {len(vertices)}"]
    header += [f"property {kind} {name}" for kind, name in vertex_props]
    header += [f"element face {len(faces)}", f"property list {count_type} {index_type} vertex_indices",
               "end_header"]
    vertex_type = np.dtype([(name, endian + codes[kind]) for kind, name in vertex_props])
    records = np.zeros(len(vertices), vertex_type)
    for column, (_, name) in enumerate(vertex_props):
        records[name] = vertices[:, column]
    face_type = np.dtype([("n", endian + codes[count_type]), ("i", endian + codes[index_type], (3,))])
    face_records = np.zeros(len(faces), face_type)
    face_records["n"] = 3 if counts is None else counts
    face_records["i"] = faces
    path.write_bytes("\n".join(header).encode() + b"\n" + records.tobytes() + face_records.tobytes() + tail)
    return path


def trimesh_arrays(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    geometry = trimesh.load(str(path), process=False)
    normals = geometry._cache["vertex_normals"] if "vertex_normals" in geometry._cache else None
    return np.asarray(geometry.vertices), np.asarray(geometry.faces), normals


def assert_same_as_trimesh(path: Path) -> None:
    ply = read_ply_triangles(path)
    assert ply is not None, f"{path.name}: the plain reader declined it"
    vertices, faces, normals = trimesh_arrays(path)
    assert ply.vertices.dtype == vertices.dtype and np.array_equal(ply.vertices, vertices)
    assert ply.faces.dtype == faces.dtype and np.array_equal(ply.faces, faces)
    if normals is None:
        assert ply.normals is None
    else:
        assert ply.normals is not None and np.array_equal(ply.normals, normals)


@pytest.mark.parametrize("path", ASSET_MESHES, ids=lambda p: p.name)
def test_the_assets_read_as_trimesh_reads_them(path):
    assert_same_as_trimesh(path)
    # And as fsgl meshes: the loader's path through fsgl.ply and through trimesh agree bit for bit.
    fast, slow = load_mesh(path), from_trimesh_geometry(read_geometry(path), source=str(path))
    for name in ("vertices", "normals", "faces"):
        assert np.array_equal(getattr(fast, name), getattr(slow, name)), name
    assert fast.uvs is None and slow.uvs is None


@pytest.fixture
def mesh_arrays():
    rng = np.random.default_rng(7)
    vertices = rng.normal(size=(40, 3)) * 3.0
    normals = rng.normal(size=(40, 3))  # not unit length: both readers keep the file's values
    faces = rng.integers(0, 40, size=(60, 3))
    return vertices, normals, faces


XYZ = [("float", "x"), ("float", "y"), ("float", "z")]
NXYZ = [("float", "nx"), ("float", "ny"), ("float", "nz")]


@pytest.mark.parametrize("props, count_type, index_type, endian", [
    (XYZ + NXYZ, "uchar", "int", "<"),
    (XYZ, "uchar", "uint", "<"),
    ([("double", "x"), ("double", "y"), ("double", "z")] + NXYZ, "ushort", "int", ">"),
    (NXYZ[::-1] + XYZ[::-1], "int", "uint", ">"),  # properties in another order
], ids=["normals", "positions-only", "double-big-endian", "reordered"])
def test_plain_files_read_as_trimesh_reads_them(tmp_path, mesh_arrays, props, count_type, index_type, endian):
    vertices, normals, faces = mesh_arrays
    columns = {"x": vertices[:, 0], "y": vertices[:, 1], "z": vertices[:, 2],
               "nx": normals[:, 0], "ny": normals[:, 1], "nz": normals[:, 2]}
    data = np.column_stack([columns[name] for _, name in props])
    assert_same_as_trimesh(write_ply(tmp_path / "m.ply", props, data, faces, count_type, index_type, endian))


def test_other_files_are_left_to_trimesh(tmp_path, mesh_arrays):
    vertices, normals, faces = mesh_arrays
    uv = np.column_stack([vertices, vertices[:, :2]])
    declined = {
        "uvs": write_ply(tmp_path / "uv.ply", XYZ + [("float", "s"), ("float", "t")], uv, faces),
        "colours": write_ply(tmp_path / "rgb.ply", XYZ + [("uchar", "red"), ("uchar", "green"), ("uchar", "blue")],
                             np.column_stack([vertices, np.full((40, 3), 200)]), faces),
        "two-normal-axes": write_ply(tmp_path / "n2.ply", XYZ + NXYZ[:2], np.column_stack([vertices, normals[:, :2]]),
                                     faces),
        "a-quad-count": write_ply(tmp_path / "q.ply", XYZ, vertices, faces, counts=np.r_[4, np.full(59, 3)]),
        "trailing-bytes": write_ply(tmp_path / "tail.ply", XYZ, vertices, faces, tail=b"\0"),
        "truncated": tmp_path / "cut.ply",
        "ascii": tmp_path / "ascii.ply",
        "not-ply": tmp_path / "text.ply",
    }
    full = write_ply(tmp_path / "full.ply", XYZ, vertices, faces).read_bytes()
    declined["truncated"].write_bytes(full[:-5])
    trimesh.Trimesh(vertices, faces, process=False).export(str(declined["ascii"]), encoding="ascii")
    declined["not-ply"].write_text("hello\n")
    for name, path in declined.items():
        assert read_ply_triangles(path) is None, name
    # What trimesh makes of them is what load_mesh gives (here: the uvs survive).
    assert load_mesh(declined["uvs"]).uvs is not None


def test_the_default_scene_and_a_ply_model_load_without_importing_trimesh():
    script = ("import sys; from fsgl.model import load_scene; from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE; "
              "load_scene(DEFAULT_SCENE); load_scene(ASSETS_DIR / 'meshes' / 'torus_knot.ply'); import fsgl.cli; "
              "print(sorted(m for m in ('trimesh', 'scipy', 'networkx') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("path", ASSET_MESHES[:2], ids=lambda p: p.name)
def test_a_plain_ply_model_is_the_object_trimesh_would_make(path, monkeypatch):
    from fsgl import model

    fast = model.model_objects(path)
    monkeypatch.setattr(model, "load_plain_ply", lambda _: None)
    slow = model.model_objects(path)
    assert len(fast) == len(slow) == 1
    a, b = fast[0], slow[0]
    assert (a.name, a.source, a.material, a.albedo) == (b.name, b.source, b.material, b.albedo)
    assert np.array_equal(a.matrix, b.matrix)
    for name in ("vertices", "normals", "faces"):
        assert np.array_equal(getattr(a.mesh, name), getattr(b.mesh, name)), name
