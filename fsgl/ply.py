"""A reader for the plain binary PLY that fsgl and most tools write: positions, optional
vertex normals, a face element of triangles. Anything more (texture coordinates, colours,
other elements, quads, ASCII) returns None, and the caller reads the file with trimesh.

Why not trimesh for these too: importing trimesh costs more than a second (scipy,
networkx), the most of what ``fsgl render`` of the default scene spends before it
renders. The arrays returned are the ones trimesh's reader gives for such a file (the
file's numbers and order, float64 positions and normals, int64 faces), so a mesh is the
same whichever reader read it (tests/test_ply.py compares them).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SCALARS = {  # PLY's scalar type names, both spellings, as numpy type codes
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
ENDIAN = {"binary_little_endian": "<", "binary_big_endian": ">"}
POSITION, NORMAL = ("x", "y", "z"), ("nx", "ny", "nz")
FACE_INDICES = ("vertex_indices", "vertex_index")  # the names exporters use
MAX_HEADER_BYTES = 1 << 16
END_HEADER = re.compile(rb"\nend_header[ \t]*\r?\n")


@dataclass(frozen=True)
class PlyTriangles:
    vertices: np.ndarray        # (V, 3) float64
    faces: np.ndarray           # (F, 3) int64
    normals: np.ndarray | None  # (V, 3) float64, as the file has them (not normalised)


@dataclass
class _Element:
    name: str
    count: int
    scalars: list[tuple[str, str]]                   # (property name, numpy code)
    lists: list[tuple[str, str, str]]                # (property name, count code, index code)


def read_ply_triangles(path: Path) -> PlyTriangles | None:
    """The triangles of a binary PLY of positions (and normals) and triangles, or None
    where the file has anything else or is not such a file (trimesh then reads it, and
    says what is wrong)."""
    with open(path, "rb") as file:
        # The header decides first: a file this reader declines is read once, by trimesh.
        head = file.read(MAX_HEADER_BYTES)
        parsed = _header(head)
        if parsed is None or not _plain_triangles(parsed[1]):
            return None
        file.seek(0)
        data = file.read()
    endian, elements, body = parsed
    vertex, face = elements
    has_normals = NORMAL[0] in dict(vertex.scalars)
    _, count_code, index_code = face.lists[0]
    vertex_type = np.dtype([(name, endian + code) for name, code in vertex.scalars])
    # Every face a triangle: a record of fixed size. The corner counts are checked below;
    # the file's size must be exactly what the header promises.
    face_type = np.dtype([("count", endian + count_code), ("indices", endian + index_code, (3,))])
    if len(data) - body != vertex.count * vertex_type.itemsize + face.count * face_type.itemsize:
        return None
    vertex_data = np.frombuffer(data, vertex_type, vertex.count, body)
    face_data = np.frombuffer(data, face_type, face.count, body + vertex.count * vertex_type.itemsize)
    if not np.all(face_data["count"] == 3):
        return None
    vertices = np.column_stack([vertex_data[axis] for axis in POSITION]).astype(np.float64)
    normals = (np.column_stack([vertex_data[axis] for axis in NORMAL]).astype(np.float64)
               if has_normals else None)
    return PlyTriangles(vertices, face_data["indices"].astype(np.int64), normals)


def _plain_triangles(elements: list[_Element]) -> bool:
    """Whether the elements are what this reader reads: vertices of positions and
    (all three or none of) normals, and faces of one list of vertex indices."""
    if [e.name for e in elements] != ["vertex", "face"]:
        return False
    vertex, face = elements
    names = [name for name, _ in vertex.scalars]
    if vertex.lists or len(set(names)) != len(names) or vertex.count == 0:
        return False
    if set(names) not in (set(POSITION), set(POSITION + NORMAL)):
        return False
    if face.scalars or len(face.lists) != 1 or face.count == 0:
        return False
    name, count_code, index_code = face.lists[0]
    return name in FACE_INDICES and count_code[0] in "iu" and index_code[0] in "iu"


def _header(data: bytes) -> tuple[str, list[_Element], int] | None:
    """(endianness, the elements, the body's offset) of a binary PLY's header, or None."""
    match = END_HEADER.search(data, 0, MAX_HEADER_BYTES)
    if not data.startswith(b"ply") or match is None:
        return None
    try:
        lines = data[:match.start()].decode("ascii").splitlines()
    except UnicodeDecodeError:
        return None
    endian, elements = None, []
    for line in lines[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3 and words[1] in ENDIAN:
            endian = ENDIAN[words[1]]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append(_Element(words[1], int(words[2]), [], []))
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in SCALARS:
            elements[-1].scalars.append((words[2], SCALARS[words[1]]))
        elif (words[0] == "property" and elements and len(words) == 5 and words[1] == "list"
              and words[2] in SCALARS and words[3] in SCALARS):
            elements[-1].lists.append((words[4], SCALARS[words[2]], SCALARS[words[3]]))
        else:
            return None  # ASCII, or a line this reader does not know
    if endian is None:
        return None
    return endian, elements, match.end()
