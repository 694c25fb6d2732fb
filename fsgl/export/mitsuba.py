"""Export a Scene to Mitsuba 3: an XML scene file, or a dict for ``mitsuba.load_dict``.

The exported scene computes what fsgl computes (docs/conventions.md section 6): direct lighting from
the environment on two-sided surfaces, with the `direct` integrator (Mitsuba's
defaults: one emitter and one BSDF sample per camera sample, combined by MIS with the power
heuristic; fsgl's `mis` sampler is a different estimator of the same integral). Both forms
come from one description (``_describe``) and differ only in how meshes and the map travel:

- ``export_mitsuba`` writes OUT.xml (format version 3.0.0) and a folder OUT_files/ beside
  it with one binary PLY per object (world-space positions and normals, the object matrix
  applied) and environment.exr, the radiance fsgl renders with (validated: NaN, Inf and
  negative texels zeroed, alpha dropped; a constant environment becomes a small uniform
  map). ``scale`` and ``rotation_deg`` stay parameters of the emitter.
- ``mitsuba_scene_dict`` passes the meshes as ``mi.Mesh`` and the map as ``mi.Bitmap``.
  Rendered with the same seed, the two forms agree to ~5e-6 (float rounding).
- ``mitsuba_scene_fingerprint`` hashes the description: equal fingerprints give Mitsuba
  equal scenes (a key for keeping its renders).

Conventions, verified empirically with mitsuba 3.9 (scalar_rgb) by
tests/test_mitsuba_export.py:

(a) Image orientation: the film's row 0 is the top of the image and its column 0 the
    viewer's left, as in docs/conventions.md section 4. An object put to the right of and above the
    target appears where fsgl's view and projection matrices put it: right half, upper half,
    its centroid within 0.05 px of the projected centre.
(b) Background: with no objects, Mitsuba's pixels equal
    ``EnvironmentMap.load(env).lookup(camera.ray_directions())`` up to the averaging over
    the pixel footprint (Mitsuba jitters samples inside the pixel; the box filter averages
    them), for rotation_deg 0 and 90: the perspective sensor with fov_axis="y" and
    to_world = look_at(eye, target, up) is fsgl's camera, and the envmap's u, v and
    bilinear lookup are fsgl.envmap's (on a smooth 64×32 test map of values 0.1–0.9 the
    largest difference at 16 spp is 0.0033; half a texel of offset would give 0.022).
(c) Rotation: to_world = rotate(axis=[0, 1, 0], angle=rotation_deg) is fsgl's rotation_deg:
    a positive angle turns the map counter-clockwise seen from above (right-hand rule about
    +Y), so what the unrotated map shows towards −Z appears towards −X after +90°. The
    opposite sign fails check (b).
(d) Texture coordinates: PLY ``u, v`` reach Mitsuba unchanged and its ``bitmap`` puts v = 0
    at the image's top row, as glTF does: neither the UVs nor the images are flipped.
(e) Normal maps: Mitsuba's ``normalmap`` reads the map in the shading frame (s, t, n) with
    s along dp/du and t = n × s, which is the image's up for an unmirrored UV layout: glTF's
    +Y-up convention. Mirrored UV islands (glTF tangent w = −1) bend the wrong way in
    Mitsuba, whose t is always n × s.

Materials (``SceneObject.bsdf``), one entry of ``_SURFACES`` each, inside ``twosided``:

- diffuse: ``diffuse`` of the albedo (its texture as an sRGB ``bitmap``).
- conductor: ``roughconductor`` (ggx, alpha, material "none" = Fresnel 1,
  specular_reflectance, sample_visible): the same BSDF as fsgl/materials/bsdf.py
  (tests/test_bsdf.py compares their eval and pdf).
- pbr: ``principled`` (base_color, metallic, roughness, specular 0.5 = F0 0.04), an
  approximation: its diffuse lobe is Disney's (retro-reflection), not glTF's Lambertian
  one. Textures become PNG files with the factors baked in (Mitsuba cannot multiply a
  bitmap): base colour sRGB, metallic (B) and roughness (G) as separate grey images, the
  normal map (normal_scale applied) raw under a ``normalmap`` wrapper. A wrap mode is
  Mitsuba's one per texture: glTF's s mode. Emission becomes an ``area`` emitter of the
  emissive radiance (× the emissive texture, as a linear EXR); Mitsuba's area lights emit
  on the front side only. A cut-out pbr (alpha mode "mask" or "blend") is wrapped in a
  ``mask`` of its coverage (``_opacity``).
- specular-glossiness: as the pbr nearest its factors (specular_glossiness_as_pbr), with a
  warning: exact only where its specular is 0.04 or its diffuse black.

Lights (fsgl.lights) become ``directional``, ``point`` and ``spot`` emitters of the same
irradiance or intensity (``_light``); a black environment is left out.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Union

import numpy as np

from fsgl.atomic import write_atomically
from fsgl.envmap import EnvironmentMap
from fsgl.errors import FsglError
from fsgl.image_io import srgb_decode, write_image
from fsgl.lights import Light
from fsgl.materials import Conductor, Diffuse, Pbr, SpecularGlossiness, Texture, Unlit, coverage_texture, is_cut_out
from fsgl.materials.material import IDENTITY_TRANSFORM
from fsgl.mesh import Mesh
from fsgl.scene import Camera, Scene, SceneObject
from fsgl.shared_constants import DIELECTRIC_F0

XML_VERSION = "3.0.0"
DEFAULT_SPP = 1024


# -- a neutral description of the scene, shared by the XML and the dict forms --------------
@dataclass(frozen=True)
class _Rgb:
    value: tuple[float, float, float]


@dataclass(frozen=True)
class _LookAt:
    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]


@dataclass(frozen=True)
class _ScaledLookAt:
    """look_at(origin, target, up) after a scale by ``scale`` across the view: Mitsuba's
    orthographic sensor spans x in [-1, 1] of its camera space (y: ±1/aspect)."""

    origin: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    scale: float


@dataclass(frozen=True)
class _Vector:
    """A point (``tag`` "point") or direction ("vector") in world space."""

    value: tuple[float, float, float]
    tag: str


@dataclass(frozen=True)
class _RotateY:
    angle_deg: float


@dataclass(frozen=True)
class _Radiance:
    """An environment map's pixels: a file in the XML form, a Bitmap in the dict form."""

    pixels: np.ndarray


@dataclass(frozen=True)
class _Image:
    """A texture's linear values (H, W, C) as Mitsuba should read them: a file ``name`` in
    the XML form (``encoding`` "srgb" or "raw" PNG, or "exr"), a Bitmap in the dict form."""

    name: str
    pixels: np.ndarray
    encoding: str


@dataclass(frozen=True)
class _Plugin:
    category: str  # the XML tag: integrator, sensor, film, emitter, shape, bsdf, ...
    type: str
    props: dict[str, "_Value"] = field(default_factory=dict)


@dataclass(frozen=True)
class _Geometry:
    """A world-space triangle mesh: a PLY file in the XML form, an mi.Mesh in the dict."""

    mesh: Mesh
    bsdf: _Plugin
    emitter: _Plugin | None = None


_Value = Union[bool, int, float, str, _Rgb, _Vector, _LookAt, _ScaledLookAt, _RotateY, _Radiance, _Image, _Plugin]


def _describe(scene: Scene, spp: int) -> dict[str, _Plugin | _Geometry]:
    if isinstance(spp, bool) or not isinstance(spp, int) or spp < 1:
        raise FsglError(f"samples per pixel must be a positive integer, got {spp!r}")
    cam, env = scene.camera, scene.environment
    # The file holds unscaled radiance; scale and rotation stay emitter parameters.
    radiance = EnvironmentMap.load(replace(env, scale=1.0)).radiance
    film = _Plugin("film", "hdrfilm", {
        "width": cam.width, "height": cam.height, "pixel_format": "rgb",
        "component_format": "float32",  # half floats would clip the sun
        "rfilter": _Plugin("rfilter", "box")})
    tree: dict[str, _Plugin | _Geometry] = {
        "integrator": _Plugin("integrator", "direct"),
        "sensor": _sensor(cam, film, spp),
    }
    # A black sky (a night scene lit by its lamps) is left out: Mitsuba would spend half its
    # emitter samples on it.
    if env.scale > 0 and radiance.max() > 0:
        tree["environment"] = _Plugin("emitter", "envmap", {
            "radiance": _Radiance(radiance), "scale": float(env.scale),
            "to_world": _RotateY(float(env.rotation_deg))})
    for i, obj in enumerate(scene.objects):
        if obj.mesh.colors is not None:
            warnings.warn(f"{obj.name}: its vertex colours are not exported to Mitsuba (the material's own "
                          f"colour is)", stacklevel=3)
        slug = re.sub(r"[^A-Za-z0-9_-]+", "_", obj.name).strip("_") or "object"
        key = f"object{i:02d}_{slug}"
        material = obj.bsdf
        surface = _SURFACES.get(material.kind)
        if surface is None:
            raise FsglError(f"{obj.name}: Mitsuba export knows no material kind {material.kind!r}")
        bsdf, emitter = surface(material, key)
        # Two-sided, as fsgl's surfaces are (docs/conventions.md section 5).
        if not obj.double_sided:  # Mitsuba's one-sided BSDFs are black from behind, not culled
            warnings.warn(f"{obj.name}: exported two-sided; fsgl's camera sees its front faces only",
                          stacklevel=3)
        surface_bsdf = _Plugin("bsdf", "twosided", {"material": bsdf})
        if is_cut_out(material):
            surface_bsdf = _Plugin("bsdf", "mask", {"opacity": _opacity(material, key), "bsdf": surface_bsdf})
        tree[key] = _Geometry(_mesh_of_its_textures(obj), surface_bsdf, emitter)
    for i, light in enumerate(scene.lights):
        tree[f"light{i:02d}"] = _light(light)
    return tree


def _mesh_of_its_textures(obj: SceneObject) -> Mesh:
    """The object's world mesh with the texture coordinates its textures read: a Mitsuba
    mesh has one set, so an object whose textures all read set 1 gets that one as its set;
    one whose textures read both keeps set 0, with a warning."""
    mesh = obj.world_mesh()
    sets = {texture.uv_set for texture in obj.bsdf.gpu_textures().values()}
    if 1 not in sets:
        return mesh
    if 0 in sets:
        warnings.warn(f"{obj.name}: its textures read two texture coordinate sets; Mitsuba's mesh has one, "
                      f"set 0 is exported (the textures of set 1 are misplaced)", stacklevel=4)
        return mesh
    return replace(mesh, uvs=mesh.uvs1, uvs1=None)


def _sensor(camera: Camera, film: _Plugin, spp: int) -> _Plugin:
    """Mitsuba's ``perspective`` of fov_y (fov_axis "y"), or ``orthographic`` scaled to the
    camera's width in world units; both placed by look_at(eye, target, up)."""
    common = {"film": film, "sampler": _Plugin("sampler", "independent", {"sample_count": spp})}
    if camera.orthographic:
        half_width = camera.ortho_size[0] / 2.0
        return _Plugin("sensor", "orthographic", {
            "to_world": _ScaledLookAt(camera.eye, camera.target, camera.up, half_width), **common})
    return _Plugin("sensor", "perspective", {
        "fov_axis": "y", "fov": float(camera.fov_y), "to_world": _LookAt(camera.eye, camera.target, camera.up), **common})


def _light(light: Light) -> _Plugin:
    """A punctual light as Mitsuba's emitter of the same irradiance or intensity (fsgl.lights)."""
    radiant = _Rgb(tuple(float(v) for v in light.radiant))  # type: ignore[arg-type]
    if light.range is not None and light.kind != "directional":
        warnings.warn(f"light {light.name!r}: its range is not exported (Mitsuba's lights reach everywhere)",
                      stacklevel=4)
    if light.kind == "directional":
        return _Plugin("emitter", "directional", {"direction": _Vector(light.direction, "vector"),
                                                  "irradiance": radiant})
    if light.kind == "point":
        return _Plugin("emitter", "point", {"position": _Vector(light.position, "point"), "intensity": radiant})
    warnings.warn(f"light {light.name!r}: Mitsuba's spot falls off linearly in angle between the cones, "
                  f"glTF's (fsgl's) as the square of a ramp in cos", stacklevel=4)
    target = tuple(float(p + d) for p, d in zip(light.position, light.unit_direction))
    up = (1.0, 0.0, 0.0) if abs(light.unit_direction[1]) > 0.9 else (0.0, 1.0, 0.0)
    return _Plugin("emitter", "spot", {
        "to_world": _LookAt(light.position, target, up), "intensity": radiant,  # type: ignore[arg-type]
        # Mitsuba divides by cutoff - beam width: a hard edge (equal cones) is kept a hair apart.
        "cutoff_angle": float(light.outer_cone_deg),
        "beam_width": float(min(light.inner_cone_deg, light.outer_cone_deg * (1.0 - 1e-6)))})


# -- materials: kind -> (the BSDF plugin, an area emitter or None) --------------------------
_Surface = tuple[_Plugin, Union[_Plugin, None]]
WRAP_MODES = {"repeat": "repeat", "clamp_to_edge": "clamp", "mirrored_repeat": "mirror"}


def _diffuse(material: Diffuse, key: str) -> _Surface:
    reflectance = (_Rgb(material.albedo) if material.albedo_texture is None else
                   _bitmap(material.albedo_texture, f"{key}_albedo", _srgb_decode(material.albedo_texture)
                           * np.asarray(material.albedo, np.float32), "srgb"))
    return _Plugin("bsdf", "diffuse", {"reflectance": reflectance}), None


def _conductor(material: Conductor, key: str) -> _Surface:
    return _Plugin("bsdf", "roughconductor", {
        "distribution": "ggx", "alpha": float(material.alpha), "material": "none",
        "specular_reflectance": _Rgb(material.specular), "sample_visible": True}), None


def _pbr(material: Pbr, key: str) -> _Surface:
    props: dict[str, _Value] = {"base_color": _Rgb(material.base_color), "metallic": float(material.metallic),
                                "roughness": float(material.roughness), "specular": 0.5}
    if material.base_color_texture is not None:
        linear = _srgb_decode(material.base_color_texture) * np.asarray(material.base_color, np.float32)
        props["base_color"] = _bitmap(material.base_color_texture, f"{key}_base_color", linear, "srgb")
    texture = material.metallic_roughness_texture
    if texture is not None:  # glTF: B metallic, G roughness; Mitsuba reads no single channel
        values = texture.linear(srgb=False)
        props["metallic"] = _bitmap(texture, f"{key}_metallic", values[..., 2:3] * material.metallic, "raw")
        props["roughness"] = _bitmap(texture, f"{key}_roughness", values[..., 1:2] * material.roughness, "raw")
    bsdf = _Plugin("bsdf", "principled", props)
    if material.normal_texture is not None:
        bsdf = _Plugin("bsdf", "normalmap", {"normalmap": _bitmap(
            material.normal_texture, f"{key}_normal", _scaled_normals(material), "raw"), "bsdf": bsdf})
    emitter = None
    if max(material.emissive) > 0.0:
        radiance: _Value = _Rgb(material.emissive)
        if material.emissive_texture is not None:  # HDR (the factor may exceed 1): an EXR
            linear = _srgb_decode(material.emissive_texture) * np.asarray(material.emissive, np.float32)
            radiance = _bitmap(material.emissive_texture, f"{key}_emission", linear, "exr")
        emitter = _Plugin("emitter", "area", {"radiance": radiance})
    return bsdf, emitter


def _opacity(material: Pbr | Unlit, key: str) -> _Value:
    """Mitsuba's ``mask`` opacity of a cut-out material: "blend" its coverage (base_alpha ×
    the base colour texture's alpha), "mask" that coverage against the cutoff, 0 or 1 per
    texel (Mitsuba filters the texels, fsgl the coverage before its cutoff: edges differ
    within a texel). Vertex alphas are not exported. Mitsuba's `direct` integrator ends a
    camera ray in a mask's hole (black there) rather than continuing it: render such an
    export with `path`."""
    texture = coverage_texture(material)
    if texture is None or not texture.has_alpha:
        coverage = material.base_alpha
        return float(coverage >= material.alpha_cutoff) if material.alpha_mode == "mask" else float(coverage)
    coverage_map = texture.linear(srgb=False)[..., 3:4] * material.base_alpha
    if material.alpha_mode == "mask":
        coverage_map = (coverage_map >= material.alpha_cutoff).astype(np.float32)
    return _bitmap(texture, f"{key}_opacity", coverage_map, "raw")


def _unlit(material: Unlit, key: str) -> _Surface:
    """A black diffuse surface emitting its colour (fsgl's unlit: on the GPU just that)."""
    radiance: _Value = _Rgb(material.color)
    if material.color_texture is not None:
        linear = _srgb_decode(material.color_texture) * np.asarray(material.color, np.float32)
        radiance = _bitmap(material.color_texture, f"{key}_color", linear, "exr")
    return (_Plugin("bsdf", "diffuse", {"reflectance": _Rgb((0.0, 0.0, 0.0))}),
            _Plugin("emitter", "area", {"radiance": radiance}))


def _specular_glossiness(material: SpecularGlossiness, key: str) -> _Surface:
    """Mitsuba has no specular-glossiness BSDF: exported as the ``principled`` of the
    metallic-roughness material nearest its factors (specular_glossiness_as_pbr), with a
    warning; its specular-glossiness texture is left out."""
    warnings.warn(f"{key}: a specular-glossiness material is exported approximately, as metallic-roughness "
                  f"of its factors" + (" (its specular-glossiness texture left out)"
                                       if material.specular_glossiness_texture is not None else ""), stacklevel=4)
    return _pbr(specular_glossiness_as_pbr(material), key)


def specular_glossiness_as_pbr(material: SpecularGlossiness) -> Pbr:
    """The Pbr nearest ``material``'s factors, exact where the specular colour is the
    dielectric 0.04 or the diffuse colour is black: metallic m solves, for the factors'
    perceived brightness (C of c_diff, S of the specular), S = 0.04 (1 - m) + m base and
    C = (1 - m) base, i.e. 0.04 m² + (C + S - 0.08) m + 0.04 - S = 0 (the glTF sample
    converter's equation, for fsgl's pbr, whose diffuse has no extra 0.96); the base colour
    blends the diffuse and specular readings of it by m² (as that converter does)."""
    c_diff = np.asarray(material.gpu().color, np.float64)
    specular = np.asarray(material.specular, np.float64)
    brightness = lambda rgb: float(np.sqrt(rgb ** 2 @ np.array([0.299, 0.587, 0.114])))  # noqa: E731
    c, s = brightness(c_diff), brightness(specular)
    if s <= DIELECTRIC_F0:
        metallic = 0.0
    else:
        b = c + s - 2.0 * DIELECTRIC_F0
        metallic = float(np.clip((-b + np.sqrt(b * b - 4.0 * DIELECTRIC_F0 * (DIELECTRIC_F0 - s))) / (2.0 * DIELECTRIC_F0),
                                 0.0, 1.0))
    from_diffuse = c_diff / max(1.0 - metallic, 1e-6)
    from_specular = (specular - DIELECTRIC_F0 * (1.0 - metallic)) / max(metallic, 1e-6)
    base = np.clip(from_diffuse + (from_specular - from_diffuse) * metallic ** 2, 0.0, 1.0)
    return Pbr(base_color=tuple(float(v) for v in base), metallic=metallic,  # type: ignore[arg-type]
               roughness=1.0 - material.glossiness, emissive=material.emissive,
               base_color_texture=material.diffuse_texture, normal_texture=material.normal_texture,
               emissive_texture=material.emissive_texture, normal_scale=material.normal_scale,
               alpha_mode=material.alpha_mode, alpha_cutoff=material.alpha_cutoff, base_alpha=material.base_alpha)


_SURFACES: dict[str, Callable[[Any, str], _Surface]] = {"diffuse": _diffuse, "conductor": _conductor, "pbr": _pbr,
                                                        "unlit": _unlit, "specular_glossiness": _specular_glossiness}


def _bitmap(texture: Texture, name: str, linear: np.ndarray, encoding: str) -> _Plugin:
    if texture.transform != IDENTITY_TRANSFORM:
        warnings.warn(f"{name}: its texture transform (KHR_texture_transform) is not exported to Mitsuba",
                      stacklevel=4)
    return _Plugin("texture", "bitmap", {
        "filename": _Image(name, np.ascontiguousarray(linear, np.float32), encoding),
        "raw": encoding != "srgb", "wrap_mode": WRAP_MODES[texture.wrap[0]]})


def _srgb_decode(texture: Texture) -> np.ndarray:
    """(H, W, 3) linear float32 of a colour texture, as the G-buffer samples it."""
    return texture.linear(srgb=True)[..., :3]


def _scaled_normals(material: Pbr) -> np.ndarray:
    """The normal map with glTF's normal_scale applied to x and y, re-encoded in [0, 1]."""
    assert material.normal_texture is not None
    n = material.normal_texture.linear(srgb=False)[..., :3] * 2.0 - 1.0
    n[..., :2] *= material.normal_scale
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    return 0.5 * (n + 1.0)


# -- the XML form ---------------------------------------------------------------------------
def export_mitsuba(scene: Scene, out_xml: Path | str, spp: int = DEFAULT_SPP) -> None:
    """Write ``out_xml`` (Mitsuba 3 scene) and its meshes and map into ``<stem>_files/``."""
    out_xml = Path(out_xml)
    folder = out_xml.parent if str(out_xml.parent) else Path(".")
    if out_xml.suffix.lower() != ".xml":
        raise FsglError(f"{out_xml}: a Mitsuba scene file ends in .xml")
    if not folder.is_dir():
        raise FsglError(f"cannot write {out_xml}: folder {folder} does not exist")
    if out_xml.is_dir():
        raise FsglError(f"cannot write {out_xml}: it is a folder")
    if not os.access(folder, os.W_OK):
        raise FsglError(f"cannot write {out_xml}: no permission to write in {folder}")
    tree = _describe(scene, spp)
    files = folder / f"{out_xml.stem}_files"
    try:
        files.mkdir(exist_ok=True)
    except OSError as exc:
        raise FsglError(f"cannot create {files}: {exc.strerror or exc}") from None
    written = {f"{key}.ply" for key, node in tree.items() if isinstance(node, _Geometry)}
    written |= {_image_file(image) for image in _images(tree)}
    for stale in files.glob("object*"):  # left by an earlier export of more objects or textures
        if stale.suffix in (".ply", ".png", ".exr") and stale.name not in written:
            stale.unlink()
    root = ET.Element("scene", version=XML_VERSION)
    for key, node in tree.items():
        if isinstance(node, _Geometry):
            ply = files / f"{key}.ply"
            _write_ply(ply, node.mesh)
            shape = ET.SubElement(root, "shape", type="ply", id=key)
            _xml_property(shape, "filename", ply.relative_to(folder).as_posix(), files)
            _xml_plugin(shape, node.bsdf, files)
            if node.emitter is not None:
                _xml_plugin(shape, node.emitter, files)
        else:
            _xml_plugin(root, node, files, plugin_id=key)
    ET.indent(root)
    _write_text_atomic(out_xml, ET.tostring(root, encoding="unicode") + "\n")


def _xml_plugin(parent: ET.Element, plugin: _Plugin, files: Path,
                plugin_id: str | None = None) -> None:
    element = ET.SubElement(parent, plugin.category, type=plugin.type)
    if plugin_id is not None:
        element.set("id", plugin_id)
    for name, value in plugin.props.items():
        _xml_property(element, name, value, files)


def _xml_property(parent: ET.Element, name: str, value: _Value, files: Path) -> None:
    def vec(v: tuple[float, ...]) -> str:
        return ", ".join(repr(float(x)) for x in v)

    if isinstance(value, _Plugin):
        _xml_plugin(parent, value, files)
        if value.category == "texture":  # a texture is a named parameter of its parent
            parent[-1].set("name", name)
    elif isinstance(value, bool):  # before int: bool is an int
        ET.SubElement(parent, "boolean", name=name, value=str(value).lower())
    elif isinstance(value, int):
        ET.SubElement(parent, "integer", name=name, value=str(value))
    elif isinstance(value, float):
        ET.SubElement(parent, "float", name=name, value=repr(value))
    elif isinstance(value, str):
        ET.SubElement(parent, "string", name=name, value=value)
    elif isinstance(value, _Rgb):
        ET.SubElement(parent, "rgb", name=name, value=vec(value.value))
    elif isinstance(value, _Vector):
        ET.SubElement(parent, value.tag, name=name, value=vec(value.value))
    elif isinstance(value, _LookAt):
        transform = ET.SubElement(parent, "transform", name=name)
        ET.SubElement(transform, "lookat", origin=vec(value.origin), target=vec(value.target),
                      up=vec(value.up))
    elif isinstance(value, _ScaledLookAt):  # XML applies a transform's children in order
        transform = ET.SubElement(parent, "transform", name=name)
        ET.SubElement(transform, "scale", x=repr(value.scale), y=repr(value.scale), z="1")
        ET.SubElement(transform, "lookat", origin=vec(value.origin), target=vec(value.target),
                      up=vec(value.up))
    elif isinstance(value, _RotateY):
        transform = ET.SubElement(parent, "transform", name=name)
        ET.SubElement(transform, "rotate", y="1", angle=repr(value.angle_deg))
    elif isinstance(value, _Radiance):
        exr = files / "environment.exr"
        write_image(exr, value.pixels)  # float32, lossless
        ET.SubElement(parent, "string", name="filename",
                      value=exr.relative_to(files.parent).as_posix())
    elif isinstance(value, _Image):
        path = files / _image_file(value)
        # write_image sRGB-encodes PNGs: raw values are decoded first, so they come back.
        pixels = np.repeat(value.pixels, 3, axis=2) if value.pixels.shape[2] == 1 else value.pixels
        write_image(path, srgb_decode(pixels) if value.encoding == "raw" else pixels)
        ET.SubElement(parent, "string", name=name, value=path.relative_to(files.parent).as_posix())
    else:  # pragma: no cover - _describe builds only the types above
        raise TypeError(f"cannot write {type(value).__name__} to Mitsuba XML")


def _image_file(image: _Image) -> str:
    return f"{image.name}.{'exr' if image.encoding == 'exr' else 'png'}"


def _images(tree: dict[str, _Plugin | _Geometry]) -> list[_Image]:
    """Every _Image under the tree's plugins."""
    found: list[_Image] = []

    def walk(value: object) -> None:
        if isinstance(value, _Image):
            found.append(value)
        elif isinstance(value, _Plugin):
            for v in value.props.values():
                walk(v)
        elif isinstance(value, _Geometry):
            walk(value.bsdf)
            walk(value.emitter)

    for node in tree.values():
        walk(node)
    return found


def _write_ply(path: Path, mesh: Mesh) -> None:
    """Binary PLY: positions, normals and, where the mesh has them, texture coordinates
    ``u, v`` in glTF's convention, which is Mitsuba's (docstring, (d))."""
    uvs = getattr(mesh, "uvs", None)
    columns = [mesh.vertices, mesh.normals] + ([] if uvs is None else [uvs])
    names = ["x", "y", "z", "nx", "ny", "nz"] + ([] if uvs is None else ["u", "v"])
    vertices = np.ascontiguousarray(np.concatenate([np.asarray(c, "<f4").reshape(len(mesh.vertices), -1)
                                                    for c in columns], axis=1))
    faces = np.zeros(len(mesh.faces), dtype=[("count", "u1"), ("index", "<i4", (3,))])
    faces["count"], faces["index"] = 3, mesh.faces
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertices)}",
              *(f"property float {name}" for name in names), f"element face {len(faces)}",
              "property list uchar int vertex_indices", "end_header", ""]
    try:
        path.write_bytes("\n".join(header).encode("ascii") + vertices.tobytes() + faces.tobytes())
    except OSError as exc:
        raise FsglError(f"cannot write {path}: {exc.strerror or exc}") from None


def _write_text_atomic(path: Path, text: str) -> None:
    write_atomically(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


# -- the dict form --------------------------------------------------------------------------
def mitsuba_scene_dict(scene: Scene, spp: int = DEFAULT_SPP) -> dict[str, Any]:
    """The scene as a dict for ``mi.load_dict``, meshes and map held in memory.

    Uses the active Mitsuba variant; selects ``scalar_rgb`` if none is set.
    """
    mi = _mitsuba()
    result: dict[str, Any] = {"type": "scene"}
    for key, node in _describe(scene, spp).items():
        result[key] = _mi_mesh(mi, key, node) if isinstance(node, _Geometry) else _dict_plugin(mi, node)
    return result


def mitsuba_scene_fingerprint(scene: Scene, spp: int = DEFAULT_SPP) -> str:
    """SHA-256 (hex) of everything the export gives Mitsuba for ``scene`` at ``spp``: the
    plugins, their parameters and the arrays (geometry, map, textures) bit for bit."""
    digest = hashlib.sha256()
    _feed(digest, _describe(scene, spp))
    return digest.hexdigest()


def _feed(digest: Any, value: Any) -> None:
    """``value`` into ``digest`` with its type and structure, so that different values
    cannot give the same bytes."""
    if isinstance(value, np.ndarray):
        array = np.ascontiguousarray(value)
        digest.update(f"array {array.dtype.str} {array.shape};".encode())
        digest.update(array.tobytes())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        digest.update(f"{type(value).__name__}{{".encode())
        for item in dataclasses.fields(value):
            digest.update(f"{item.name}=".encode())
            _feed(digest, getattr(value, item.name))
        digest.update(b"}")
    elif isinstance(value, dict):
        digest.update(f"dict {len(value)}{{".encode())
        for key in sorted(value):
            _feed(digest, key)
            _feed(digest, value[key])
        digest.update(b"}")
    elif isinstance(value, (list, tuple)):
        digest.update(f"seq {len(value)}[".encode())
        for item in value:
            _feed(digest, item)
        digest.update(b"]")
    elif isinstance(value, np.generic):
        _feed(digest, value.item())
    elif value is None or isinstance(value, (bool, int, float, str, Path)):
        digest.update(f"{type(value).__name__} {value!r};".encode())
    else:
        raise TypeError(f"no fingerprint for a {type(value).__name__}")


def _mitsuba() -> Any:
    try:
        import mitsuba as mi
    except ImportError:
        raise FsglError("Mitsuba 3 is not installed (pip install mitsuba)") from None
    if not mi.variant():
        mi.set_variant("scalar_rgb")
    return mi


def _dict_plugin(mi: Any, plugin: _Plugin) -> dict[str, Any]:
    result: dict[str, Any] = {"type": plugin.type}
    for name, value in plugin.props.items():
        if isinstance(value, (_Radiance, _Image)):  # float32: Mitsuba takes it as linear
            result["bitmap"] = mi.Bitmap(np.ascontiguousarray(value.pixels, dtype=np.float32))
        else:
            result[name] = _dict_value(mi, value)
    return result


def _dict_value(mi: Any, value: _Value) -> Any:
    if isinstance(value, _Plugin):
        return _dict_plugin(mi, value)
    if isinstance(value, _Rgb):
        return {"type": "rgb", "value": list(value.value)}
    if isinstance(value, _Vector):
        return list(value.value)
    if isinstance(value, _LookAt):
        return mi.ScalarTransform4f().look_at(origin=list(value.origin),
                                              target=list(value.target), up=list(value.up))
    if isinstance(value, _ScaledLookAt):
        look_at = mi.ScalarTransform4f().look_at(origin=list(value.origin), target=list(value.target), up=list(value.up))
        return look_at @ mi.ScalarTransform4f().scale([value.scale, value.scale, 1.0])
    if isinstance(value, _RotateY):
        return mi.ScalarTransform4f().rotate(axis=[0, 1, 0], angle=value.angle_deg)
    return value


def _mi_mesh(mi: Any, name: str, geometry: _Geometry) -> Any:
    mesh = geometry.mesh
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(_dict_plugin(mi, geometry.bsdf))
    if geometry.emitter is not None:
        props["emitter"] = mi.load_dict(_dict_plugin(mi, geometry.emitter))
    uvs = getattr(mesh, "uvs", None)
    shape = mi.Mesh(name, len(mesh.vertices), len(mesh.faces), props=props,
                    has_vertex_normals=True, has_vertex_texcoords=uvs is not None)
    params = mi.traverse(shape)
    buffers = [("vertex_positions", mesh.vertices), ("vertex_normals", mesh.normals),
               ("faces", mesh.faces.astype(np.uint32))] + ([] if uvs is None else [("vertex_texcoords", uvs)])
    # The buffer types depend on the variant (a dynamic array in scalar modes).
    for key, data in buffers:
        params[key] = type(params[key])(np.ascontiguousarray(data, dtype=np.float32 if key != "faces" else None).ravel())
    params.update()
    return shape
