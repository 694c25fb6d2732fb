"""A Scene from a model file: its meshes, a camera framed on it, a ground and the default sky.

`fsgl render | view | compare | export` and ``fsgl.load_scene`` take a scene file or a
model file alike; ``load_scene`` here tells them apart by the suffix. The framing rule is
fsgl.scene.framing_camera (docs/conventions.md 4, "Framing"); docs/guide/models.md says what
is read from each format. A model whose up axis is not +Y (``up``, `--up`) is turned to
stand on +Y first (UP_ROTATIONS, docs/conventions.md 5).
"""

from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_cameras import pick_camera
from fsgl.gltf_json import GltfMaterials, read_materials
from fsgl.gltf_lights import gltf_lights
from fsgl.mesh import Mesh, from_trimesh_geometry, load_mesh, load_plain_ply, read_geometry, scene_parts
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.trimesh_materials import surface_of
from fsgl.scene import (SCENE_SUFFIX, Camera, Environment, Scene, SceneObject,
                        framing_camera, load_environment, load_scene as load_scene_file, object_matrix)


MODEL_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf")
GLTF_SUFFIXES = (".glb", ".gltf")
GROUND_MESH = ASSETS_DIR / "meshes" / "ground.ply"
GROUND_ALBEDO = (0.6, 0.6, 0.6)  # the default scene's ground
# The ground's side, in bounding radii of the model (half its box diagonal): the default
# scene's ground is about 30 of its objects', and reaches close to the horizon.
GROUND_SIDE = 40.0
# Just below the model's lowest point, so that a face lying on the ground does not
# fight it for the depth test.
GROUND_DROP = 1e-3
DEFAULT_UP = "+y"  # glTF's convention, and fsgl's world (docs/conventions.md 2)
# The proper rotation (det +1) that takes each up axis to +Y, as rows of new (x, y, z) in
# the model's (x, y, z): +-z and -y turn about X (x stays right; +z as Blender's glTF
# exporter, (x, y, z) -> (x, z, -y), so that a Z-up model's front, -Y, faces +Z), +-x
# turn about Z (z stays the front). Entries 0 and +-1 only: applied in float64 they
# permute and negate coordinates exactly, and fsgl.scene.object_matrix rebuilds them
# exactly from the quarter turns that --save-scene writes.
UP_ROTATIONS: dict[str, tuple[tuple[int, int, int], ...]] = {
    "+y": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "-y": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),
    "+z": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "-z": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "+x": ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    "-x": ((0, 1, 0), (-1, 0, 0), (0, 0, 1)),
}


def is_model_file(source: str | Path | Mapping[str, Any] | None) -> bool:
    """Whether ``source`` names a model file (by its suffix), which load_scene makes a scene."""
    return source is not None and not isinstance(source, Mapping) and Path(source).suffix.lower() in MODEL_SUFFIXES


def load_scene(source: str | Path | Mapping[str, Any], base_dir: Path | None = None, *,
               ground: bool = True, width: int | None = None, height: int | None = None,
               up: str = DEFAULT_UP, camera: int | str | None = None) -> Scene:
    """A scene from a .toml scene file, a dict of the same structure (fsgl.scene.load_scene)
    or a model file (MODEL_SUFFIXES: scene_from_model, ``ground`` under it, ``up`` its up axis).

    ``width`` and ``height`` replace the camera's image size; a model is framed for them.
    ``camera``: a glTF model's own camera (its index or name) instead of the framing.
    """
    if isinstance(source, Mapping) or Path(source).suffix.lower() == SCENE_SUFFIX:
        if not ground:
            raise FsglError("no ground (--no-ground) is for a model file: a scene file lists its own objects")
        if camera is not None:
            raise FsglError("a camera (--camera) picks one of a glTF model's cameras: a scene file has its [camera]")
        if up_rotation(up) != UP_ROTATIONS[DEFAULT_UP]:
            raise FsglError(f"up {up} (--up) is for a model file: a scene file places its own objects (rotate_deg)")
        return load_scene_file(source, base_dir).with_overrides(width=width, height=height)
    path = Path(source)
    if is_model_file(path):
        return scene_from_model(path, ground=ground, width=width, height=height, up=up, camera=camera)
    raise FsglError(f"{path}: neither a scene file ({SCENE_SUFFIX}) nor a model "
                    f"({' '.join(MODEL_SUFFIXES)})")


def scene_from_model(path: str | Path, ground: bool = True, width: int | None = None,
                     height: int | None = None, environment: Environment | None = None,
                     up: str = DEFAULT_UP, camera: int | str | None = None) -> Scene:
    """The model in ``path`` as a scene: each of its meshes an object (a glTF's nodes with
    their transforms and materials), turned so that its axis ``up`` (UP_ROTATIONS) points
    along +Y, the camera of the framing rule for a ``width`` x ``height`` image (default:
    the default camera's size), a ground under it unless ``ground`` is False,
    ``environment`` (default: the default scene's) and a glTF's own lights
    (fsgl.gltf_lights). ``camera``: the file's own camera of that index or name (a glTF's;
    fsgl.gltf_cameras) instead of the framing rule's, its image as wide as its aspect ratio
    says where ``width`` is not given.

    The turn comes first, so that the framing and the ground see the model standing."""
    rotation = np.eye(4)
    rotation[:3, :3] = up_rotation(up)
    path = Path(path)
    if not is_model_file(path):
        raise FsglError(f"{path}: not a model file ({' '.join(MODEL_SUFFIXES)})")
    if camera is not None and path.suffix.lower() not in GLTF_SUFFIXES:
        raise FsglError(f"{path}: a camera (--camera) is one of a glTF file's (.gltf, .glb); this is not one")
    objects = tuple(replace(obj, matrix=rotation @ obj.matrix) for obj in model_objects(path))
    vertices = np.concatenate([obj.world_mesh().vertices for obj in objects])
    if camera is None:
        defaults = Camera()
        view = framing_camera(vertices, width or defaults.width, height or defaults.height)
    else:
        view = pick_camera(path, rotation[:3, :3], camera).camera(width, height)
    if ground:
        objects += (ground_under(vertices),)
    lights = gltf_lights(path, rotation[:3, :3]) if path.suffix.lower() in GLTF_SUFFIXES else ()
    return Scene(view, environment or load_environment(DEFAULT_SCENE), objects, lights)


def up_rotation(up: str) -> tuple[tuple[int, int, int], ...]:
    """The rows of the rotation that takes the axis ``up`` ("+z", ...) to +Y; one-line
    FsglError for any other name."""
    try:
        return UP_ROTATIONS[up.strip().lower() if isinstance(up, str) else up]
    except (KeyError, TypeError):
        raise FsglError(f"unknown up axis {up!r}: expected one of {', '.join(UP_ROTATIONS)}") from None


def model_objects(path: Path) -> tuple[SceneObject, ...]:
    """The objects of a model file: one per mesh it places, each with its material
    (model_material)."""
    plain = load_plain_ply(path)  # one mesh and no material: what trimesh would make of it
    if plain is not None:
        return (SceneObject(plain, name=path.stem, source=Path(os.path.abspath(path))),)
    import trimesh
    geometry = read_geometry(path)
    # What trimesh's glTF reader drops (wrap modes, normal scale, exact factors).
    gltf = read_materials(path) if path.suffix.lower() in GLTF_SUFFIXES else None
    if isinstance(geometry, trimesh.Scene):
        parts = scene_parts(geometry, str(path))
        if len(parts) > 1:
            return tuple(_object(part.mesh, part.geometry, path, gltf, name=part.node, matrix=part.transform)
                         for part in parts)
        geometry_with_material = parts[0].geometry
    else:
        geometry_with_material = geometry
    # One mesh: the file itself is the object (placed as the file places it, as a scene
    # file's `mesh` would be), so that a saved scene refers to the file.
    mesh = from_trimesh_geometry(geometry, source=str(path))
    return (_object(mesh, geometry_with_material, path, gltf, name=path.stem,
                    source=Path(os.path.abspath(path))),)


def _object(mesh: Mesh, geometry: Any, path: Path, gltf: GltfMaterials | None, **fields: Any) -> SceneObject:
    return SceneObject(mesh, **surface_of(mesh, geometry, f"{path}: {fields['name']}", path.parent, gltf), **fields)


def ground_under(vertices: np.ndarray) -> SceneObject:
    """The ground plane: GROUND_SIDE bounding radii square, centred under the points, just
    below the lowest."""
    lo, hi = vertices.min(axis=0).astype(np.float64), vertices.max(axis=0).astype(np.float64)
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-6)
    mesh = load_mesh(GROUND_MESH)
    side = float(np.ptp(mesh.vertices[:, [0, 2]], axis=0).max())
    center = (lo + hi) / 2.0
    matrix = object_matrix((center[0], lo[1] - GROUND_DROP * radius, center[2]), (0.0, 0.0, 0.0),
                           GROUND_SIDE * radius / side)
    return SceneObject(mesh, matrix, GROUND_ALBEDO, name="ground", source=GROUND_MESH, backdrop=True)
