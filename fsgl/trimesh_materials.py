"""What trimesh read as a mesh's surface, as fsgl's: its material, albedo and sidedness.

Model files (fsgl/model.py) and trimesh objects handed to the API (Scene.from_trimesh) go
through here alike: a glTF's metallic-roughness material as Pbr (or Unlit), refined by the
file's own JSON where it matches (fsgl/gltf_json.py); an OBJ's MTL as Diffuse; vertex
colours without a material as the albedo (docs/guide/models.md).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fsgl.errors import FsglError
from fsgl.gltf_json import TRIMESH_TEXTURES, GltfMaterials
from fsgl.materials import Diffuse, Material, Pbr, SpecularGlossiness, Texture, Unlit
from fsgl.materials.material import DEFAULT_ALBEDO, IDENTITY_TRANSFORM
from fsgl.materials.textures import read_texture, texture_from_pil, without_unusable_textures
from fsgl.mesh import Mesh

if TYPE_CHECKING:  # trimesh is imported where a model file is read: it takes a second
    from trimesh.visual.material import PBRMaterial, SimpleMaterial


def surface_of(mesh: Mesh, geometry: Any, what: str, folder: Path,
               gltf: GltfMaterials | None = None) -> dict[str, Any]:
    """SceneObject's ``albedo``, ``material`` and ``double_sided`` for ``mesh``, which trimesh
    read as ``geometry``: its material (model_material), or vertex colours as the albedo
    (PLY, OFF: photogrammetry), else the default albedo."""
    material = model_material(geometry, what, folder, gltf)
    if material is None:
        return {"albedo": (1.0, 1.0, 1.0) if mesh.colors is not None else DEFAULT_ALBEDO}
    material = without_unusable_textures(material, mesh.uv_sets, what)
    own = gltf.matching(getattr(geometry.visual, "material", None)) if gltf is not None else None
    # A material not matched for sure stays two-sided: culling a face the file meant to show is worse.
    sided = {"double_sided": own.double_sided} if own is not None else {}
    # albedo stays the surface's colour for the code that reads only it.
    return {"albedo": material.gpu().color, "material": material, **sided}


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


def _pbr(material: PBRMaterial, what: str, gltf: GltfMaterials | None = None) -> Pbr | Unlit | SpecularGlossiness:
    """glTF's defaults where a factor is absent (trimesh gives None): base colour 1,
    metallic 1, roughness 1, emissive 0, alpha mode opaque, cutoff 0.5. Where the glTF's
    own material matches trimesh's (GltfMaterials.matching), its factors are the file's
    floats and its textures keep their samplers' wrap modes and the normal scale;
    elsewhere the base colour (and its alpha) is trimesh's 8-bit one (1/255), wraps repeat
    and the normal scale 1."""
    own = gltf.matching(material) if gltf is not None else None
    base = material.baseColorFactor
    if own is not None and own.base_color is not None:
        base_color = _clipped_rgb(np.asarray(own.base_color, np.float64)[:3])
        base_alpha = float(np.clip(own.base_color[3], 0.0, 1.0)) if len(own.base_color) == 4 else 1.0
    else:
        base_color = (1.0, 1.0, 1.0) if base is None else _clipped_rgb(np.asarray(base, np.float64)[:3] / 255.0)
        rgba = np.ravel(base) if base is not None else ()
        base_alpha = float(np.clip(rgba[3] / 255.0, 0.0, 1.0)) if len(rgba) == 4 else 1.0
    emissive = np.zeros(3) if material.emissiveFactor is None else np.maximum(np.ravel(material.emissiveFactor)[:3], 0.0)
    if own is not None:
        emissive = emissive * own.emissive_strength
    # One Texture per image, wrap and transform: a glTF's textures may share an image, and
    # textures that share one with the same sampler and transform share one on the GPU.
    textures: dict[str, Texture] = {}
    decoded: dict[int, Texture] = {}
    placed: dict[tuple[int, tuple[str, str], tuple[float, ...], int], Texture] = {}
    for key, attribute in TRIMESH_TEXTURES.items():
        image = getattr(material, attribute, None)
        if image is not None:
            wrap = own.wraps.get(key, REPEAT) if own is not None else REPEAT
            transform = own.transforms.get(key, IDENTITY_TRANSFORM) if own is not None else IDENTITY_TRANSFORM
            uv_set = own.uv_sets.get(key, 0) if own is not None else 0
            if id(image) not in decoded:
                decoded[id(image)] = texture_from_pil(image, f"{what}: {attribute}")
            how = (id(image), wrap, transform, uv_set)
            if how not in placed:
                texture = decoded[id(image)]
                same = (texture.wrap, texture.transform, texture.uv_set) == how[1:]
                placed[how] = texture if same else replace(texture, wrap=wrap, transform=transform, uv_set=uv_set)
            textures[key] = placed[how]
    alpha = {"alpha_mode": (material.alphaMode or "OPAQUE").lower(), "base_alpha": base_alpha,
             "alpha_cutoff": 0.5 if material.alphaCutoff is None else float(np.clip(material.alphaCutoff, 0, 1))}
    if own is not None and own.unlit:  # the base colour, shown as it is (KHR_materials_unlit)
        return Unlit(base_color, textures.get("base_color_texture"), **alpha)
    if own is not None and own.specular_glossiness is not None:  # fsgl.gltf_json.for_trimesh's
        specular, glossiness = own.specular_glossiness
        return SpecularGlossiness(
            diffuse=base_color, specular=_clipped_rgb(np.asarray(specular, np.float64)),
            glossiness=float(np.clip(glossiness, 0.0, 1.0)), emissive=tuple(float(e) for e in emissive),
            diffuse_texture=textures.get("base_color_texture"),
            specular_glossiness_texture=textures.get("metallic_roughness_texture"),
            normal_texture=textures.get("normal_texture"), emissive_texture=textures.get("emissive_texture"),
            normal_scale=own.normal_scale, **alpha)
    return Pbr(base_color=base_color,
               metallic=1.0 if material.metallicFactor is None else float(np.clip(material.metallicFactor, 0, 1)),
               roughness=1.0 if material.roughnessFactor is None else float(np.clip(material.roughnessFactor, 0, 1)),
               emissive=tuple(float(e) for e in emissive),
               normal_scale=own.normal_scale if own is not None else 1.0, **alpha, **textures)


REPEAT = ("repeat", "repeat")  # glTF's wrap where no sampler says otherwise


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


