"""What a glTF's own JSON says of its materials that trimesh's reader drops.

trimesh (5.2.5) reads a glTF's materials into PBRMaterial but keeps no texture sampler
(wrapS/wrapT), no ``normalTexture.scale`` and the base colour factor only to 8 bits.
fsgl/model.py reads the JSON again here (a .gltf's text, a .glb's JSON chunk) and refines
the Pbr it builds from trimesh's material with these values. It is a refinement only:
trimesh has parsed the file already, so anything here that cannot be read or matched
gives None, and the material stays as trimesh gave it (docs/guide/models.md).
"""

from __future__ import annotations

import json
import math
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from fsgl.errors import FsglError

# glTF's sampler wrapS / wrapT: the GL enums (glTF 2.0, 5.26); absent is repeat.
GL_WRAP_MODES = {10497: "repeat", 33071: "clamp_to_edge", 33648: "mirrored_repeat"}
GLB_MAGIC = b"glTF"
EMISSIVE_STRENGTH = "KHR_materials_emissive_strength"
# The extensions fsgl reads (docs/conventions.md, "glTF features"); a file that requires
# another is refused, one that only uses another is rendered with a warning naming it.
TEXTURE_TRANSFORM = "KHR_texture_transform"
UNLIT = "KHR_materials_unlit"
LIGHTS_PUNCTUAL = "KHR_lights_punctual"  # fsgl.gltf_lights
SPECULAR_GLOSSINESS = "KHR_materials_pbrSpecularGlossiness"  # fsgl.materials.SpecularGlossiness
READ_EXTENSIONS = (EMISSIVE_STRENGTH, TEXTURE_TRANSFORM, UNLIT, LIGHTS_PUNCTUAL, SPECULAR_GLOSSINESS)
# Decoded by trimesh's reader where a package it needs is there (read_extensions): Draco
# meshes by DracoPy (a dependency of fsgl), WebP images by Pillow built with WebP.
DRACO = "KHR_draco_mesh_compression"
WEBP = "EXT_texture_webp"
# Where for_trimesh puts a specular-glossiness material's values for trimesh to read them.
AS_METALLIC_ROUGHNESS = {"diffuseFactor": "baseColorFactor", "diffuseTexture": "baseColorTexture",
                         "specularGlossinessTexture": "metallicRoughnessTexture"}
# A specular-glossiness material's name in the JSON trimesh reads (for_trimesh), then its index.
SPECULAR_GLOSSINESS_MARKER = "\x00fsgl specular-glossiness "
GLB_JSON_CHUNK = 0x4E4F534A  # "JSON"
FIRST_UV_SET, SECOND_UV_SET = "TEXCOORD_0", "TEXCOORD_1"
# What for_trimesh renames them (set 0 only on a primitive without a material).
KEPT_FIRST_UV_SET, KEPT_SECOND_UV_SET = "_TEXCOORD_0", "_TEXCOORD_1"
# Pbr's texture fields and where a glTF material keeps each texture's info.
TEXTURE_INFOS = {"base_color_texture": ("pbrMetallicRoughness", "baseColorTexture"),
                 "metallic_roughness_texture": ("pbrMetallicRoughness", "metallicRoughnessTexture"),
                 "normal_texture": (None, "normalTexture"),
                 "emissive_texture": (None, "emissiveTexture")}


# The attribute of trimesh's PBRMaterial (and pyrender's MetallicRoughnessMaterial) that keeps
# each Pbr texture field (TEXTURE_INFOS' keys).
TRIMESH_TEXTURES = {"base_color_texture": "baseColorTexture", "metallic_roughness_texture": "metallicRoughnessTexture",
                    "normal_texture": "normalTexture", "emissive_texture": "emissiveTexture"}


@dataclass(frozen=True)
class GltfMaterial:
    """One glTF material as its JSON says it; a factor is None where the file gives none.

    ``wraps``: the (s, t) wrap modes of each texture it has, by Pbr texture field."""

    name: str | None
    base_color: tuple[float, ...] | None
    metallic: float | None
    roughness: float | None
    emissive: tuple[float, float, float] | None
    normal_scale: float
    wraps: dict[str, tuple[str, str]]
    emissive_strength: float = 1.0  # KHR_materials_emissive_strength
    double_sided: bool = False      # glTF's default: back faces culled
    # KHR_texture_transform of each texture that has one, by Pbr texture field (Texture.transform).
    transforms: dict[str, tuple[float, float, float, float, float]] = field(default_factory=dict)
    unlit: bool = False  # KHR_materials_unlit
    # KHR_materials_pbrSpecularGlossiness' (specular factor, glossiness factor); its diffuse
    # factor is base_color, its textures those of base_color_texture (diffuseTexture) and
    # metallic_roughness_texture (specularGlossinessTexture). None: metallic-roughness.
    specular_glossiness: tuple[tuple[float, float, float], float] | None = None
    # The texture coordinate set (texCoord: 0 or 1) of each texture it has, by Pbr texture field.
    uv_sets: dict[str, int] = field(default_factory=dict)

    def agrees_with(self, material: Any) -> bool:
        """Whether trimesh's PBRMaterial holds this material's factors (the base colour as
        trimesh rounds it): a guard that the match is this material and that no extension
        (specular-glossiness, say) made trimesh's values from other fields."""
        from trimesh.visual.color import to_rgba  # trimesh has read the file: already imported
        try:
            base = None if self.base_color is None else to_rgba(np.asarray(self.base_color, np.float64))
            return (_same(material.baseColorFactor, base) and _same(material.metallicFactor, self.metallic)
                    and _same(material.roughnessFactor, self.roughness)
                    and _same(material.emissiveFactor, self.emissive))
        except Exception:  # a shape or type trimesh and numpy disagree on: no match
            return False

    def has_textures_of(self, material: Any) -> bool:
        """Whether it has a texture in exactly the slots where trimesh's PBRMaterial has one:
        telling apart materials of equal factors by their maps."""
        return all((key in self.wraps) == (getattr(material, attribute, None) is not None)
                   for key, attribute in TRIMESH_TEXTURES.items())


@dataclass(frozen=True)
class GltfMaterials:
    """A file's materials in order: each one's name, and its values (None where unreadable)."""

    names: tuple[str | None, ...]
    materials: tuple[GltfMaterial | None, ...]

    def matching(self, material: Any) -> GltfMaterial | None:
        """The glTF material trimesh's PBRMaterial ``material`` was read from, and only where
        the factors agree: the file's only material, else the one material of its name, else
        (unnamed materials, a shared name: trimesh keeps no material index) the one whose
        factors and textures trimesh's hold -- or several that are all the same. None where
        that is still ambiguous or unreadable."""
        name = getattr(material, "name", None)
        if isinstance(name, str) and name.startswith(SPECULAR_GLOSSINESS_MARKER):  # for_trimesh named it
            index = int(name[len(SPECULAR_GLOSSINESS_MARKER):])
            return self.materials[index] if index < len(self.materials) else None
        named = [m for m, n in zip(self.materials, self.names) if name is not None and n == name]
        if len(self.materials) == 1 or len(named) == 1:
            found = self.materials[0] if len(self.materials) == 1 else named[0]
            return found if found is not None and found.agrees_with(material) else None
        candidates = [m for m in self.materials if m is not None and m.agrees_with(material)
                      and m.has_textures_of(material)]
        return candidates[0] if candidates and all(m == candidates[0] for m in candidates) else None


def read_materials(path: str | Path) -> GltfMaterials | None:
    """The materials of the .gltf or .glb ``path``; None where its JSON cannot be read. Its
    extensions are checked first (check_extensions)."""
    header = read_json(path)
    check_extensions(header, str(path))
    if header is None or not isinstance(header.get("materials", []), list):
        return None
    raw = header.get("materials", [])
    names = tuple(m.get("name") if isinstance(m, dict) and isinstance(m.get("name"), str) else None for m in raw)
    return GltfMaterials(names, tuple(_material(m, header) for m in raw))


def check_extensions(header: dict | None, what: str) -> None:
    """A one-line FsglError for an extension in ``extensionsRequired`` that fsgl does not
    read, a warning naming those only in ``extensionsUsed``."""
    if header is None:
        return
    known = read_extensions()
    required = [e for e in header.get("extensionsRequired", []) if e not in known]
    if required:
        missing = {DRACO: "DracoPy", WEBP: "Pillow with WebP"}
        hints = [f"{e} needs {missing[e]}" for e in required if e in missing]
        raise FsglError(f"{what}: the file requires {', '.join(map(str, required))}, which fsgl does not read "
                        f"(it reads {', '.join(known)}" + (f"; {', '.join(hints)}" if hints else "") + ")")
    unread = [e for e in header.get("extensionsUsed", []) if e not in known]
    if unread:
        warnings.warn(f"{what}: uses {', '.join(map(str, unread))}, which fsgl does not read; rendered without",
                      stacklevel=3)


@dataclass(frozen=True)
class RenamedGltf:
    """A glTF file with its JSON changed, for trimesh to read from memory (file_type, and
    the folder its external buffers and images are resolved from)."""

    data: bytes
    file_type: str  # "glb" or "gltf"
    folder: Path


def for_trimesh(path: str | Path) -> RenamedGltf | None:
    """The file as trimesh's reader should see it, where it drops what fsgl reads; None
    where nothing needs changing or the file is not readable as glTF (trimesh reads it as
    it is):

    - each primitive's TEXCOORD_1 renamed KEPT_SECOND_UV_SET (and the TEXCOORD_0 of one
      without a material KEPT_FIRST_UV_SET): trimesh drops them but keeps
      application-specific attributes ("_" names), in the order of the primitive's vertices
      (fsgl.mesh reads them as Mesh.uvs1 and Mesh.uvs);
    - each KHR_materials_pbrSpecularGlossiness material made a plain one whose base colour
      factor and texture are its diffuse ones and whose metallic-roughness texture is its
      specular-glossiness texture, named SPECULAR_GLOSSINESS_MARKER + its index: trimesh
      would convert it to metallic-roughness (approximately, through 8-bit images); so it
      keeps the images as they are, and fsgl.trimesh_materials makes the material of them.
    """
    header = read_json(path)
    if header is None:
        return None
    changed = False
    for mesh in _list(header.get("meshes")):
        for primitive in _list(mesh.get("primitives") if isinstance(mesh, dict) else None):
            attributes = primitive.get("attributes") if isinstance(primitive, dict) else None
            if not isinstance(attributes, dict):
                continue
            # trimesh keeps a primitive's TEXCOORD_0 only where it has a material (a scene
            # file may give it a textured one), and never a TEXCOORD_1.
            kept = [(SECOND_UV_SET, KEPT_SECOND_UV_SET)] + ([] if "material" in primitive else [(FIRST_UV_SET, KEPT_FIRST_UV_SET)])
            for name, new_name in kept:
                if name in attributes:
                    attributes[new_name] = attributes.pop(name)
                    draco = primitive.get("extensions", {}).get(DRACO, {}).get("attributes", {})
                    if name in draco:  # a compressed primitive names it there too
                        draco[new_name] = draco.pop(name)
                    changed = True
    for index, material in enumerate(_list(header.get("materials"))):
        extension = material.get("extensions", {}).get(SPECULAR_GLOSSINESS) if isinstance(material, dict) else None
        if isinstance(extension, dict):
            material["pbrMetallicRoughness"] = _as_metallic_roughness(extension)
            del material["extensions"][SPECULAR_GLOSSINESS]
            material["name"] = f"{SPECULAR_GLOSSINESS_MARKER}{index}"
            changed = True
    if not changed:
        return None
    for key in ("extensionsUsed", "extensionsRequired"):
        if isinstance(header.get(key), list):
            header[key] = [e for e in header[key] if e != SPECULAR_GLOSSINESS]
    text = json.dumps(header).encode("utf-8")
    path = Path(path)
    raw = path.read_bytes()
    if raw[:4] != GLB_MAGIC:
        return RenamedGltf(text, "gltf", path.parent)
    length = struct.unpack("<I", raw[12:16])[0]
    text += b" " * ((4 - len(text) % 4) % 4)  # chunks are 4-byte aligned, JSON padded with spaces
    rest = raw[20 + length:]  # the BIN chunk and any others, as they were
    body = struct.pack("<II", len(text), GLB_JSON_CHUNK) + text + rest
    return RenamedGltf(raw[:8] + struct.pack("<I", 12 + len(body)) + body, "glb", path.parent)


def _as_metallic_roughness(extension: dict) -> dict:
    """A specular-glossiness extension's diffuse factor and textures under the keys of a
    pbrMetallicRoughness object (AS_METALLIC_ROUGHNESS)."""
    return {plain: extension[key] for key, plain in AS_METALLIC_ROUGHNESS.items() if key in extension}


def _list(value: Any) -> list:
    return value if isinstance(value, list) else []


def read_extensions() -> tuple[str, ...]:
    """The extensions fsgl reads: its own (READ_EXTENSIONS), and Draco and WebP where the
    package that decodes them for trimesh is installed."""
    from importlib.util import find_spec

    from PIL import features
    decoded = [DRACO] if find_spec("DracoPy") is not None else []
    return (*READ_EXTENSIONS, *decoded, *([WEBP] if features.check("webp") else []))


def read_json(path: str | Path) -> dict | None:
    """A glTF's JSON: a .gltf's text, or a .glb's first chunk (12-byte header, then the
    chunk's length and type, u32 little-endian); None where it is not readable as such."""
    try:
        with open(path, "rb") as file:
            head = file.read(20)
            if head[:4] == GLB_MAGIC:
                if len(head) < 20:
                    return None
                length, kind = struct.unpack("<II", head[12:20])
                if kind != GLB_JSON_CHUNK:
                    return None
                text = file.read(length)
                if len(text) != length:
                    return None
            else:
                text = head + file.read()
        header = json.loads(text.decode("utf-8-sig"))
    except (OSError, ValueError, RecursionError):  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        return None
    return header if isinstance(header, dict) else None


def _material(material: Any, header: dict) -> GltfMaterial | None:
    """One material's values; None where any of them is malformed (a refinement must not
    guess)."""
    try:
        extension = material.get("extensions", {}).get(SPECULAR_GLOSSINESS)
        # A specular-glossiness material's diffuse factor and textures stand where a
        # metallic-roughness one keeps its base colour and metallic-roughness ones.
        pbr = _as_metallic_roughness(extension) if extension is not None else material.get("pbrMetallicRoughness", {})
        wraps, transforms, uv_sets = {}, {}, {}
        for key, (parent, info_key) in TEXTURE_INFOS.items():
            info = (material if parent is None else pbr).get(info_key)
            if info is not None:
                wraps[key] = _wrap(header, info["index"])
                transform = info.get("extensions", {}).get(TEXTURE_TRANSFORM)
                if transform is not None:
                    transforms[key] = _transform(transform)
                # KHR_texture_transform's texCoord, where it has one, overrides the texture's.
                uv_set = _index((transform or {}).get("texCoord", info.get("texCoord", 0)))
                if uv_set > 1:
                    warnings.warn(f"{material.get('name', 'a material')}: {info_key} uses texture coordinate "
                                  f"set {uv_set}; fsgl reads sets 0 and 1, set 0 is used", stacklevel=4)
                uv_sets[key] = uv_set if uv_set <= 1 else 0
        normal = material.get("normalTexture") or {}
        strength = material.get("extensions", {}).get(EMISSIVE_STRENGTH, {}).get("emissiveStrength", 1.0)
        double_sided = material.get("doubleSided", False)
        if not isinstance(double_sided, bool) or _number(strength) < 0:
            raise ValueError(double_sided)
        return GltfMaterial(
            name=material.get("name") if isinstance(material.get("name"), str) else None,
            base_color=_numbers(pbr.get("baseColorFactor"), (3, 4)),
            metallic=_number(pbr.get("metallicFactor")),
            roughness=_number(pbr.get("roughnessFactor")),
            emissive=_numbers(material.get("emissiveFactor"), (3,)),
            normal_scale=1.0 if normal.get("scale") is None else _number(normal["scale"]),
            wraps=wraps, emissive_strength=float(strength), double_sided=double_sided, transforms=transforms,
            unlit=UNLIT in material.get("extensions", {}), uv_sets=uv_sets,
            specular_glossiness=None if extension is None else _specular_glossiness(extension))
    except (AttributeError, KeyError, IndexError, TypeError, ValueError):
        return None


def _specular_glossiness(extension: dict) -> tuple[tuple[float, float, float], float]:
    """KHR_materials_pbrSpecularGlossiness' specular and glossiness factors (its defaults 1)."""
    specular = _numbers(extension.get("specularFactor"), (3,)) or (1.0, 1.0, 1.0)
    glossiness = _number(extension.get("glossinessFactor"))
    return (specular[0], specular[1], specular[2]), 1.0 if glossiness is None else glossiness


def _transform(extension: Any) -> tuple[float, float, float, float, float]:
    """KHR_texture_transform's offset, rotation and scale (its defaults where absent)."""
    offset = _numbers(extension.get("offset"), (2,)) or (0.0, 0.0)
    scale = _numbers(extension.get("scale"), (2,)) or (1.0, 1.0)
    rotation = _number(extension.get("rotation")) or 0.0
    return (offset[0], offset[1], rotation, scale[0], scale[1])


def _wrap(header: dict, texture_index: Any) -> tuple[str, str]:
    texture = header["textures"][_index(texture_index)]
    sampler_index = texture.get("sampler")
    if sampler_index is None:
        return ("repeat", "repeat")  # glTF: no sampler is repeat with automatic filtering
    sampler = header["samplers"][_index(sampler_index)]
    return (GL_WRAP_MODES[sampler.get("wrapS", 10497)], GL_WRAP_MODES[sampler.get("wrapT", 10497)])


def _index(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(value)
    return value


def _number(value: Any) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(value)
    return float(value)


def _numbers(value: Any, lengths: Sequence[int]) -> tuple[float, ...] | None:
    if value is None:
        return None
    if not isinstance(value, list) or len(value) not in lengths:
        raise ValueError(value)
    return tuple(_number(v) for v in value)  # type: ignore[misc]


def _same(trimesh_value: Any, value: Any) -> bool:
    if trimesh_value is None or value is None:
        return trimesh_value is None and value is None
    a, b = np.asarray(trimesh_value), np.asarray(value)
    return a.shape == b.shape and bool(np.array_equal(a, b))
