"""What a surface is made of: the materials of docs/conventions.md 5, as data.

Five kinds, each a frozen dataclass with the same small interface (``kind``, ``gpu``): the
lighting pass and the numpy twins see only the BSDF parameters that ``gpu`` reduces a material
to (:class:`BsdfParams`), never the kind's own fields, and fsgl/materials/bsdf.py (numpy) and
glsl/materials/bsdf.glsl evaluate and sample them.

- :class:`Diffuse`: Lambertian, ``albedo``.
- :class:`Conductor`: a GGX (Trowbridge-Reitz) microfacet conductor with Fresnel 1:
  ``specular`` reflectance and GGX ``alpha`` (Mitsuba 3's ``roughconductor``).
- :class:`Pbr`: glTF 2.0 metallic-roughness (the specification's Appendix B BRDF) with
  its textures.
- :class:`Unlit`: glTF's KHR_materials_unlit, its colour emitted.
- :class:`SpecularGlossiness`: glTF's KHR_materials_pbrSpecularGlossiness, diffuse and RGB
  specular F0 with glossiness.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Union

import numpy as np

from fsgl.errors import FsglError
from fsgl.image_io import srgb_decode
from fsgl.shared_constants import (GGX_ALPHA_MIN, MATERIAL_CONDUCTOR, MATERIAL_DIFFUSE, MATERIAL_PBR,
                                   MATERIAL_SPECULAR_GLOSSINESS)

RGB = tuple[float, float, float]

# The kinds' codes in the G-buffer (MATERIAL_<KIND> in GLSL).
DIFFUSE, CONDUCTOR, PBR, SPECULAR_GLOSSINESS = (MATERIAL_DIFFUSE, MATERIAL_CONDUCTOR, MATERIAL_PBR,
                                                MATERIAL_SPECULAR_GLOSSINESS)
ALPHA_MIN, ALPHA_MAX = GGX_ALPHA_MIN, 1.0  # GGX alpha
DEFAULT_ALBEDO: RGB = (0.8, 0.8, 0.8)
DEFAULT_CONDUCTOR_ALPHA = 0.2
DEFAULT_SPECULAR: RGB = (0.9, 0.9, 0.9)
WRAP_MODES = ("repeat", "clamp_to_edge", "mirrored_repeat")  # glTF's sampler wrapS/wrapT
HALF_MAX = 65504.0  # the largest float16: a float texture beyond it is uploaded as float32
IDENTITY_TRANSFORM = (0.0, 0.0, 0.0, 1.0, 1.0)  # Texture.transform: offset, rotation, scale
UV_SETS = (0, 1)  # Texture.uv_set: the texture coordinate sets a mesh may have (glTF's TEXCOORD_0, _1)


def _rgb(value: object, what: str, low: float = 0.0, high: float | None = 1.0) -> RGB:
    a = np.asarray(value, dtype=np.float64) if not isinstance(value, str) else np.zeros(0)
    if a.shape != (3,) or not np.isfinite(a).all() or (a < low).any() or (high is not None and (a > high).any()):
        span = f"in [{low:g}, {high:g}]" if high is not None else f">= {low:g}"
        raise FsglError(f"{what} must be three finite numbers {span}, got {value!r}")
    return (float(a[0]), float(a[1]), float(a[2]))


def _unit(value: object, what: str, low: float = 0.0, high: float = 1.0) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise FsglError(f"{what} must be a number in [{low:g}, {high:g}], got {value!r}") from None
    if not (low <= x <= high):
        raise FsglError(f"{what} must be a number in [{low:g}, {high:g}], got {value!r}")
    return x


@dataclass(frozen=True)
class BsdfParams:
    """A material reduced to what the lighting pass evaluates (the G-buffer's material
    channels): the kind's code, a colour, metallic, GGX alpha and emitted radiance.

    - diffuse: ``color`` the albedo; metallic, alpha unused.
    - conductor: ``color`` the specular reflectance, Fresnel 1; ``alpha``.
    - pbr: ``color`` the base colour, ``metallic``, ``alpha`` = roughness².
    - specular-glossiness: ``color`` c_diff, ``specular`` F0, ``alpha`` = (1 − glossiness)².
    """

    kind: int
    color: RGB
    metallic: float = 0.0
    alpha: float = 1.0
    emission: RGB = (0.0, 0.0, 0.0)
    specular: RGB = (0.0, 0.0, 0.0)  # specular-glossiness: F0 (the G-buffer's specular target)


@dataclass(frozen=True, eq=False)
class Texture:
    """An image a material samples with one of a mesh's texture coordinate sets (glTF: u
    right, v down from the image's top row).

    Attributes:
        pixels: (H, W, C) uint8, uint16 or float32 (linear), C of 1 to 4, row 0 the image's top.
        source: the file it was read from, if any (``--save-scene`` copies or writes it).
        wrap: the (s, t) wrap modes, each one of WRAP_MODES.
        transform: (offset u, offset v, rotation (radians), scale u, scale v) applied to the
            texture coordinates before the lookup, glTF's KHR_texture_transform (uv_matrix).
        uv_set: which texture coordinates it reads: 0 (Mesh.uvs) or 1 (Mesh.uvs1), glTF's
            ``texCoord`` (fsgl.mesh.texture_uvs).
    """

    pixels: np.ndarray
    source: Path | None = None
    wrap: tuple[str, str] = ("repeat", "repeat")
    transform: tuple[float, float, float, float, float] = IDENTITY_TRANSFORM
    uv_set: int = 0

    def __post_init__(self) -> None:
        p = self.pixels
        if p.ndim == 2:
            object.__setattr__(self, "pixels", p[..., None])
            p = self.pixels
        if p.ndim != 3 or not (1 <= p.shape[2] <= 4) or p.shape[0] < 1 or p.shape[1] < 1:
            raise FsglError(f"texture {self.source or ''}: expected an (H, W, 1-4) image, got shape {p.shape}".replace(" :", ":"))
        if p.dtype.kind == "f" and not np.isfinite(p).all():
            raise FsglError(f"texture {self.source or ''}: it holds NaN or Inf".replace("  ", " "))
        for mode in self.wrap:
            if mode not in WRAP_MODES:
                raise FsglError(f"texture wrap mode {mode!r}: expected one of {', '.join(WRAP_MODES)}")
        transform = tuple(float(v) for v in self.transform)
        if len(transform) != 5 or not np.isfinite(transform).all():
            raise FsglError(f"texture {self.source or ''}: its transform must be 5 finite numbers, "
                            f"got {self.transform!r}".replace(" :", ":"))
        object.__setattr__(self, "transform", transform)
        if isinstance(self.uv_set, bool) or self.uv_set not in UV_SETS:
            raise FsglError(f"texture {self.source or ''}: uv_set must be 0 or 1, got {self.uv_set!r}".replace(" :", ":"))

    def uv_matrix(self) -> np.ndarray:
        """3x3, for (u, v, 1) columns: T(offset) · R(rotation) · S(scale), as KHR_texture_transform
        defines it (R = [[cos, sin], [-sin, cos]] in glTF's coordinates, v down)."""
        offset_u, offset_v, rotation, scale_u, scale_v = self.transform
        c, s = np.cos(rotation), np.sin(rotation)
        return (np.array([[1.0, 0.0, offset_u], [0.0, 1.0, offset_v], [0.0, 0.0, 1.0]])
                @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
                @ np.diag([scale_u, scale_v, 1.0]))

    @property
    def has_alpha(self) -> bool:
        """Whether the image has an alpha channel (grey + alpha, or RGBA): else alpha is 1."""
        return self.pixels.shape[2] in (2, 4)

    @property
    def nbytes(self) -> int:
        """Its size on the GPU, a full mip chain included (4/3 of the base level): RGBA8 for
        8-bit images, 16 bits a channel for 16-bit and float ones, 32 past half's range."""
        return int(self.pixels.shape[0] * self.pixels.shape[1] * 4 * self.channel_bytes * 4 // 3)

    @property
    def channel_bytes(self) -> int:
        p = self.pixels
        if p.dtype == np.uint8:
            return 1
        return 4 if p.dtype.kind == "f" and np.abs(p).max() > HALF_MAX else 2

    def rgba(self) -> np.ndarray:
        """(H, W, 4) in the image's own type, row 0 the image's top: grey to RGB, alpha the
        type's one (255, 65535, 1.0) where absent."""
        p = self.pixels
        one = np.iinfo(p.dtype).max if p.dtype.kind in "ui" else 1.0
        channels = p.shape[2]
        rgb = np.repeat(p[..., :1], 3, axis=2) if channels in (1, 2) else p[..., :3]
        alpha = p[..., channels - 1:] if self.has_alpha else np.full_like(p[..., :1], one)
        return np.ascontiguousarray(np.concatenate([rgb, alpha], axis=2))

    def rgba8(self) -> np.ndarray:
        """(H, W, 4) uint8, row 0 the image's top: grey to RGB, alpha 255 where absent."""
        p = self.pixels
        if p.dtype == np.uint8:
            values = p
        elif p.dtype.kind in "ui":
            values = np.round(p.astype(np.float64) * (255.0 / np.iinfo(p.dtype).max)).astype(np.uint8)
        else:
            values = np.round(np.clip(p.astype(np.float64), 0.0, 1.0) * 255.0).astype(np.uint8)
        return Texture(values).rgba()

    def linear(self, srgb: bool) -> np.ndarray:
        """(H, W, 4) float32: the values the G-buffer samples. A whole-number image's texels
        as fractions of their maximum, its colour sRGB-decoded where ``srgb`` (a colour or
        emission slot); a float image's (EXR, HDR) as they are, linear by definition."""
        rgba = self.rgba()
        if rgba.dtype.kind == "f":
            return rgba.astype(np.float32)
        values = rgba.astype(np.float32) / np.float32(np.iinfo(rgba.dtype).max)
        if srgb:
            values[..., :3] = srgb_decode(values[..., :3])
        return values


@dataclass(frozen=True)
class Diffuse:
    """Lambertian reflection, f = albedo / pi; ``albedo_texture`` (sRGB) multiplies the
    albedo (an OBJ's ``map_Kd``)."""

    albedo: RGB = DEFAULT_ALBEDO
    albedo_texture: Texture | None = None
    kind: str = field(default="diffuse", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "albedo", _rgb(self.albedo, "albedo"))

    def gpu(self) -> BsdfParams:
        return BsdfParams(DIFFUSE, self.albedo)

    def gpu_textures(self) -> dict[str, Texture]:
        return {} if self.albedo_texture is None else {"color": self.albedo_texture}


@dataclass(frozen=True)
class Conductor:
    """A GGX microfacet conductor, Fresnel 1, Smith shadowing (separable), two-sided:
    f = specular · D(h) G1(wo) G1(wi) / (4 cos_o cos_i)."""

    alpha: float = DEFAULT_CONDUCTOR_ALPHA
    specular: RGB = DEFAULT_SPECULAR
    kind: str = field(default="conductor", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "alpha", _unit(self.alpha, "alpha", ALPHA_MIN, ALPHA_MAX))
        object.__setattr__(self, "specular", _rgb(self.specular, "specular"))

    def gpu(self) -> BsdfParams:
        return BsdfParams(CONDUCTOR, self.specular, 1.0, self.alpha)

    def gpu_textures(self) -> dict[str, Texture]:
        return {}


ALPHA_MODES = ("opaque", "mask", "blend")  # glTF's alphaMode, lower case; ALPHA_<MODE> its index


def _check_surface(material: "Pbr | SpecularGlossiness") -> None:
    """Check (and make floats of) the fields a pbr and a specular-glossiness material share:
    alpha mode and coverage, emission, normal scale."""
    _check_alpha(material)
    object.__setattr__(material, "emissive", _rgb(material.emissive, "emissive", high=None))
    scale = float(material.normal_scale)
    if not np.isfinite(scale):
        raise FsglError(f"normal_scale must be a finite number, got {material.normal_scale!r}")
    object.__setattr__(material, "normal_scale", scale)


def _check_alpha(material: "Pbr | SpecularGlossiness | Unlit") -> None:
    """Check (and make floats of) a material's alpha_mode, alpha_cutoff and base_alpha."""
    if material.alpha_mode not in ALPHA_MODES:
        raise FsglError(f"alpha_mode must be one of {', '.join(ALPHA_MODES)}, got {material.alpha_mode!r}")
    object.__setattr__(material, "alpha_cutoff", _unit(material.alpha_cutoff, "alpha_cutoff"))
    object.__setattr__(material, "base_alpha", _unit(material.base_alpha, "base_alpha"))


@dataclass(frozen=True)
class Pbr:
    """glTF 2.0 metallic-roughness (its specification's Appendix B): a Lambertian base
    under a dielectric GGX layer (F0 0.04), mixed by ``metallic`` with a GGX conductor of
    Schlick Fresnel F0 = base colour; alpha = roughness².

    Textures multiply their factors as glTF says: ``base_color_texture`` and
    ``emissive_texture`` sRGB-encoded, ``metallic_roughness_texture`` linear (B metallic,
    G roughness), ``normal_texture`` a tangent-space normal map (linear).

    Coverage, glTF's alpha (docs/conventions.md 5, "Alpha"): a = ``base_alpha`` × the base
    colour texture's alpha × the vertex colour's alpha; ``alpha_mode`` "opaque" ignores it,
    "mask" keeps the surface where a >= ``alpha_cutoff`` and leaves a hole elsewhere, and
    "blend" covers the fraction a of what lies behind, for the camera and for shadow rays.
    """

    base_color: RGB = DEFAULT_ALBEDO
    metallic: float = 0.0
    roughness: float = 0.5
    emissive: RGB = (0.0, 0.0, 0.0)
    base_color_texture: Texture | None = None
    metallic_roughness_texture: Texture | None = None
    normal_texture: Texture | None = None
    emissive_texture: Texture | None = None
    normal_scale: float = 1.0
    alpha_mode: str = "opaque"
    alpha_cutoff: float = 0.5
    base_alpha: float = 1.0
    kind: str = field(default="pbr", init=False)

    def __post_init__(self) -> None:
        _check_surface(self)
        object.__setattr__(self, "base_color", _rgb(self.base_color, "base_color"))
        object.__setattr__(self, "metallic", _unit(self.metallic, "metallic"))
        object.__setattr__(self, "roughness", _unit(self.roughness, "roughness"))

    @property
    def alpha(self) -> float:
        """The GGX alpha (not coverage: that is ``alpha_mode``'s)."""
        return max(ALPHA_MIN, self.roughness * self.roughness)


    def gpu(self) -> BsdfParams:
        return BsdfParams(PBR, self.base_color, self.metallic, self.alpha, self.emissive)

    def gpu_textures(self) -> dict[str, Texture]:
        """The textures it has, by G-buffer slot (TEXTURE_SLOTS)."""
        slots = {"color": self.base_color_texture, "metallic_roughness": self.metallic_roughness_texture,
                 "normal": self.normal_texture, "emission": self.emissive_texture}
        return {slot: texture for slot, texture in slots.items() if texture is not None}


@dataclass(frozen=True)
class Unlit:
    """glTF's KHR_materials_unlit: the surface shows its ``color`` (times ``color_texture``,
    sRGB, and its vertex colours) as emitted radiance, reflects nothing, and still casts
    shadows. On the GPU a black diffuse surface that emits its colour. Its coverage is a
    pbr's (``alpha_mode``, ``alpha_cutoff``, ``base_alpha``, the texture's alpha)."""

    color: RGB = DEFAULT_ALBEDO
    color_texture: Texture | None = None
    alpha_mode: str = "opaque"
    alpha_cutoff: float = 0.5
    base_alpha: float = 1.0
    kind: str = field(default="unlit", init=False)

    def __post_init__(self) -> None:
        _check_alpha(self)
        object.__setattr__(self, "color", _rgb(self.color, "color"))

    def gpu(self) -> BsdfParams:
        return BsdfParams(DIFFUSE, (0.0, 0.0, 0.0), emission=self.color)

    def gpu_textures(self) -> dict[str, Texture]:
        # The colour slot too, for its alpha (glsl/gbuffer/coverage.glsl reads it there): its
        # albedo is 0 whatever the texture, so it shows only as the emission.
        return {} if self.color_texture is None else {"emission": self.color_texture, "color": self.color_texture}


@dataclass(frozen=True)
class SpecularGlossiness:
    """glTF's KHR_materials_pbrSpecularGlossiness as its own model: a Lambertian lobe of
    colour c_diff = ``diffuse`` × (1 − max(specular)), weighted by 1 − F, under a GGX lobe
    of Schlick Fresnel F (RGB F0 = ``specular``); GGX alpha = (1 − ``glossiness``)².

    Textures multiply their factors as the extension says: ``diffuse_texture`` sRGB (its
    alpha the coverage, as a pbr's base colour texture's), ``specular_glossiness_texture``
    RGB the specular colour (sRGB) and A the glossiness (linear), ``emissive_texture`` sRGB,
    ``normal_texture`` a tangent-space normal map. Emission, normal map and coverage as
    :class:`Pbr`'s (``base_alpha``: the diffuse factor's alpha). Where the specular colour
    is the dielectric 0.04 or the diffuse colour is black, it is exactly a Pbr (base colour
    0.96·diffuse, metallic 0; or base colour the specular, metallic 1).
    """

    diffuse: RGB = (1.0, 1.0, 1.0)
    specular: RGB = (1.0, 1.0, 1.0)
    glossiness: float = 1.0
    emissive: RGB = (0.0, 0.0, 0.0)
    diffuse_texture: Texture | None = None
    specular_glossiness_texture: Texture | None = None
    normal_texture: Texture | None = None
    emissive_texture: Texture | None = None
    normal_scale: float = 1.0
    alpha_mode: str = "opaque"
    alpha_cutoff: float = 0.5
    base_alpha: float = 1.0
    kind: str = field(default="specular_glossiness", init=False)

    def __post_init__(self) -> None:
        _check_surface(self)
        object.__setattr__(self, "diffuse", _rgb(self.diffuse, "diffuse"))
        object.__setattr__(self, "specular", _rgb(self.specular, "specular"))
        object.__setattr__(self, "glossiness", _unit(self.glossiness, "glossiness"))

    @property
    def alpha(self) -> float:
        """The GGX alpha (not coverage: that is ``alpha_mode``'s)."""
        return max(ALPHA_MIN, (1.0 - self.glossiness) ** 2)

    def gpu(self) -> BsdfParams:
        # c_diff: the diffuse colour less what the specular layer takes (the extension's).
        c_diff = tuple(d * (1.0 - max(self.specular)) for d in self.diffuse)
        return BsdfParams(SPECULAR_GLOSSINESS, c_diff, 0.0, self.alpha, self.emissive, self.specular)  # type: ignore[arg-type]

    def gpu_textures(self) -> dict[str, Texture]:
        """By G-buffer slot: the specular-glossiness texture in the metallic-roughness slot
        (sRGB there: slot_is_srgb)."""
        slots = {"color": self.diffuse_texture, "metallic_roughness": self.specular_glossiness_texture,
                 "normal": self.normal_texture, "emission": self.emissive_texture}
        return {slot: texture for slot, texture in slots.items() if texture is not None}


Material = Union[Diffuse, Conductor, Pbr, Unlit, SpecularGlossiness]
# The kinds that have pbr's emission, normal map and coverage fields (emissive, alpha_mode, ...).
PBR_LIKE = (Pbr, SpecularGlossiness)


def lights_others(material: Material) -> bool:
    """Whether the material's emission lights other surfaces (fsgl/emitters.py): a pbr's (or
    specular-glossiness') non-zero emissive factor. An unlit surface is shown as it is and
    lights nothing."""
    return isinstance(material, PBR_LIKE) and max(material.emissive) > 0.0


def is_cut_out(material: Material) -> bool:
    """Whether the material's coverage matters (a Pbr, SpecularGlossiness or Unlit of alpha
    mode "mask" or "blend"): the G-buffer and the shadow rays then test it."""
    return isinstance(material, (*PBR_LIKE, Unlit)) and material.alpha_mode != "opaque"


def coverage_texture(material: "Pbr | SpecularGlossiness | Unlit") -> Texture | None:
    """The texture whose alpha is the material's coverage: the base colour's, the diffuse
    one's, an unlit colour's."""
    if isinstance(material, SpecularGlossiness):
        return material.diffuse_texture
    return material.base_color_texture if isinstance(material, Pbr) else material.color_texture


def slot_is_srgb(material: Material, slot: str) -> bool:
    """Whether ``material``'s texture in G-buffer ``slot`` is sRGB-encoded: the slot's own
    encoding (TEXTURE_SLOTS), and the specular-glossiness texture's RGB in the
    metallic-roughness slot (GL decodes an sRGB texture's RGB and keeps its alpha linear)."""
    return TEXTURE_SLOTS[slot] or (slot == "metallic_roughness" and isinstance(material, SpecularGlossiness))


def cut_out_texture(material: Material) -> Texture | None:
    """The coverage texture of a cut-out material (is_cut_out), which shadow rays test; None
    for any other."""
    return coverage_texture(material) if is_cut_out(material) else None  # type: ignore[arg-type]


MATERIALS: dict[str, type] = {"diffuse": Diffuse, "conductor": Conductor, "pbr": Pbr, "unlit": Unlit,
                              "specular_glossiness": SpecularGlossiness}
# The G-buffer pass's texture slots (glsl/gbuffer/material.glsl) and whether each is
# sRGB-encoded (glTF 2.0, section 3.9): colour multiplies the albedo / base colour,
# metallic_roughness (B metallic, G roughness) their factors, emission the emissive factor;
# normal is a tangent-space normal map. Every material's ``gpu_textures()`` is keyed by them.
TEXTURE_SLOTS: dict[str, bool] = {"color": True, "metallic_roughness": False, "normal": False, "emission": True}
# Each slot's index, the G-buffer program's TEXTURE_SLOT_<NAME> (its bits in material_mirrored).
TEXTURE_SLOT_DEFINES: dict[str, int] = {**{f"TEXTURE_SLOT_{slot.upper()}": k for k, slot in enumerate(TEXTURE_SLOTS)},
                                         "TEXTURE_SLOT_COUNT": len(TEXTURE_SLOTS)}
