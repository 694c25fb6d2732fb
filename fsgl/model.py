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
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_cameras import pick_camera
from fsgl.gltf_json import GltfMaterials, read_materials
from fsgl.materials import Diffuse, Material, Pbr, Texture, Unlit
from fsgl.materials.material import IDENTITY_TRANSFORM
from fsgl.materials.textures import read_texture, texture_from_pil, without_unusable_textures
from fsgl.mesh import Mesh, from_trimesh_geometry, load_mesh, load_plain_ply, read_geometry, scene_parts
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.scene import (DEFAULT_ALBEDO, SCENE_SUFFIX, Camera, Environment, Scene, SceneObject,
                        framing_camera, load_environment, load_scene as load_scene_file, object_matrix)

if TYPE_CHECKING:  # trimesh is imported where a model file is read: it takes a second
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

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
    the default camera's size), a ground under it unless ``ground`` is False, and
    ``environment`` (default: the default scene's). ``camera``: the file's own camera of that
    index or name (a glTF's; fsgl.gltf_cameras) instead of the framing rule's, its image as
    wide as its aspect ratio says where ``width`` is not given.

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
    return Scene(view, environment or load_environment(DEFAULT_SCENE), objects)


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
    what = f"{path}: {fields['name']}"
    material = model_material(geometry, what, path.parent, gltf)
    if material is None:  # vertex colours without a material are the albedo (PLY, OFF: photogrammetry)
        return SceneObject(mesh, albedo=(1.0, 1.0, 1.0) if mesh.colors is not None else DEFAULT_ALBEDO, **fields)
    material = without_unusable_textures(material, mesh.uvs is not None, what)
    own = gltf.matching(getattr(geometry.visual, "material", None)) if gltf is not None else None
    # A material not matched for sure stays two-sided: culling a face the file meant to show is worse.
    sided = {"double_sided": own.double_sided} if own is not None else {}
    # albedo stays the surface's colour for the code that reads only it.
    return SceneObject(mesh, albedo=material.gpu().color, material=material, **sided, **fields)


def model_material(geometry: Any, what: str, folder: Path, gltf: GltfMaterials | None = None) -> Material | None:
    """The material trimesh read with ``geometry`` (docs/guide/models.md): a glTF's
    metallic-roughness material as Pbr, an OBJ's MTL (Kd, map_Kd) as Diffuse; None (the
    default Diffuse) where the file gives none. ``folder``: where an MTL's images lie;
    ``gltf``: the glTF's own materials (fsgl.gltf_json), which refine trimesh's where
    one matches it."""
    from trimesh.visual.material import PBRMaterial, SimpleMaterial
    material = getattr(getattr(geometry, "visual", None), "material", None)
    if isinstance(material, PBRMaterial):
        return _pbr(material, what, gltf)
    if isinstance(material, SimpleMaterial):
        return _diffuse(material, what, folder)
    return None


def _pbr(material: PBRMaterial, what: str, gltf: GltfMaterials | None = None) -> Pbr | Unlit:
    """glTF's defaults where a factor is absent (trimesh gives None): base colour 1,
    metallic 1, roughness 1, emissive 0. Where the glTF's own material matches trimesh's
    (GltfMaterials.matching), its factors are the file's floats and its textures keep
    their samplers' wrap modes and the normal scale; elsewhere the base colour is
    trimesh's 8-bit one (1/255), wraps repeat and the normal scale 1."""
    own = gltf.matching(material) if gltf is not None else None
    base = material.baseColorFactor
    if own is not None and own.base_color is not None:
        base_color = _clipped_rgb(np.asarray(own.base_color, np.float64)[:3])
    else:
        base_color = (1.0, 1.0, 1.0) if base is None else _clipped_rgb(np.asarray(base, np.float64)[:3] / 255.0)
    emissive = np.zeros(3) if material.emissiveFactor is None else np.maximum(np.ravel(material.emissiveFactor)[:3], 0.0)
    if own is not None:
        emissive = emissive * own.emissive_strength
    # One Texture per image, wrap and transform: a glTF's textures may share an image, and
    # textures that share one with the same sampler and transform share one on the GPU.
    textures: dict[str, Texture] = {}
    decoded: dict[int, Texture] = {}
    placed: dict[tuple[int, tuple[str, str], tuple[float, ...]], Texture] = {}
    for key, attribute in _GLTF_TEXTURES.items():
        image = getattr(material, attribute, None)
        if image is not None:
            wrap = own.wraps.get(key, REPEAT) if own is not None else REPEAT
            transform = own.transforms.get(key, IDENTITY_TRANSFORM) if own is not None else IDENTITY_TRANSFORM
            if id(image) not in decoded:
                decoded[id(image)] = texture_from_pil(image, f"{what}: {attribute}")
            if (id(image), wrap, transform) not in placed:
                texture = decoded[id(image)]
                same = texture.wrap == wrap and texture.transform == transform
                placed[(id(image), wrap, transform)] = texture if same else replace(texture, wrap=wrap,
                                                                                    transform=transform)
            textures[key] = placed[(id(image), wrap, transform)]
    if own is not None and own.unlit:  # the base colour, shown as it is (KHR_materials_unlit)
        return Unlit(base_color, textures.get("base_color_texture"))
    return Pbr(base_color=base_color,
               metallic=1.0 if material.metallicFactor is None else float(np.clip(material.metallicFactor, 0, 1)),
               roughness=1.0 if material.roughnessFactor is None else float(np.clip(material.roughnessFactor, 0, 1)),
               emissive=tuple(float(e) for e in emissive),
               normal_scale=own.normal_scale if own is not None else 1.0,
               **textures)


REPEAT = ("repeat", "repeat")  # glTF's wrap where no sampler says otherwise
# Pbr's texture fields and the PBRMaterial attributes trimesh reads them into.
_GLTF_TEXTURES = {"base_color_texture": "baseColorTexture", "metallic_roughness_texture": "metallicRoughnessTexture",
                  "normal_texture": "normalTexture", "emissive_texture": "emissiveTexture"}


def _diffuse(material: SimpleMaterial, what: str, folder: Path) -> Diffuse | None:
    """An MTL's Kd (the exact numbers: trimesh keeps them beside its 8-bit colour) and
    map_Kd. The image is read again from its file where it can be, so that the texture
    has a source (--save-scene refers to it) and the pixels a scene file's reader gives."""
    kd = material.kwargs.get("kd") if isinstance(material.kwargs, dict) else None
    image = material.image
    if kd is None and (image is None or _is_placeholder(image)):
        return None
    kd = np.asarray(kd if kd is not None else DEFAULT_ALBEDO, np.float64).ravel()
    albedo = _clipped_rgb(np.resize(kd, 3)) if len(kd) in (1, 3) else DEFAULT_ALBEDO  # "Kd 0.5": grey
    texture = None
    if image is not None:
        file_path = getattr(image, "info", {}).get("file_path")
        candidate = folder / file_path if isinstance(file_path, str) else None
        try:
            texture = read_texture(candidate) if candidate is not None and candidate.is_file() else None
        except FsglError:
            texture = None  # PIL read it, OpenImageIO cannot: keep PIL's pixels
        texture = texture or texture_from_pil(image, f"{what}: map_Kd")
    return Diffuse(albedo, texture)


def _is_placeholder(image: Any) -> bool:
    """Whether ``image`` is the one-colour image trimesh gives uvs that come without a
    material (an OBJ's vt without an MTL): no texture of the file's."""
    from trimesh.visual.material import color_image
    placeholder = color_image()
    return image.size == placeholder.size and np.array_equal(np.asarray(image), np.asarray(placeholder))


def _clipped_rgb(rgb: np.ndarray) -> tuple[float, float, float]:
    c = np.clip(np.nan_to_num(rgb, nan=0.0), 0.0, 1.0)
    return (float(c[0]), float(c[1]), float(c[2]))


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
