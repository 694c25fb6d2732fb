"""Scene as data: Camera, Environment, objects; the TOML loader and trimesh/pyrender interop.

Conventions are those of docs/conventions.md: +Y up, right-handed; an object's matrix is
M = T(translate) · Rz · Ry · Rx · S(scale); the camera is a pinhole with vertical fov.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from fsgl.errors import FsglError
from fsgl.materials import MATERIALS, Diffuse, Material, Pbr, Texture
from fsgl.materials.material import IDENTITY_TRANSFORM, UV_SETS, WRAP_MODES
from fsgl.image_io import srgb_decode
from fsgl.lights import LIGHT_KINDS, Light
from fsgl.materials.textures import read_texture, texture_from_pil, without_unusable_textures
from fsgl.mesh import Mesh, from_trimesh_geometry, load_mesh, scene_parts
from fsgl.gltf_json import TRIMESH_TEXTURES
from fsgl.trimesh_materials import surface_of

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

MAX_IMAGE_SIDE = 16384
PROJECTIONS = ("perspective", "orthographic")
# Positions (camera, world-space vertices) beyond this lose float32 precision entirely, and
# ray-triangle products of them (~coordinate³) would overflow float32 in the shaders.
MAX_COORDINATE = 1e9
DEFAULT_ALBEDO = (0.8, 0.8, 0.8)
SCENE_SUFFIX = ".toml"  # a scene file's; fsgl.model tells them from model files by it


@dataclass(frozen=True)
class Camera:
    """A pinhole camera with a vertical field of view, or an orthographic one of a given
    height (docs/conventions.md 4).

    Attributes:
        eye: where the camera is, world space (orthographic: the centre of its image plane).
        target: the point it looks at.
        up: the direction that is up in the image (any vector across the view direction).
        fov_y: the vertical field of view, degrees, in (0.01, 179); perspective only.
        width: the image's width in pixels, 1 to 16384.
        height: the image's height in pixels, 1 to 16384.
        projection: "perspective" (rays from the eye) or "orthographic" (rays parallel to
            the view direction, from the image plane through the eye).
        ortho_height: the orthographic image's height in world units (glTF's 2·ymag); its
            width follows the pixels' aspect ratio.
    """

    eye: tuple[float, float, float] = (0.0, 1.6, 3.6)
    target: tuple[float, float, float] = (0.0, 0.35, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = 38.0
    width: int = 512
    height: int = 384
    projection: str = "perspective"
    ortho_height: float = 2.0

    def __post_init__(self) -> None:
        for name in ("eye", "target", "up"):
            value = np.asarray(getattr(self, name), dtype=np.float64)
            if value.shape != (3,) or not np.isfinite(value).all():
                raise FsglError(f"camera.{name} must be three finite numbers")
            if np.abs(value).max() > MAX_COORDINATE:
                raise FsglError(f"camera.{name} must lie within ±{MAX_COORDINATE:g}, got {list(value)}")
        forward = np.subtract(self.target, self.eye)
        if np.linalg.norm(forward) < 1e-9:
            raise FsglError("camera.eye equals camera.target: the view direction is undefined")
        up_length = float(np.linalg.norm(self.up))
        if up_length < 1e-9:
            raise FsglError("camera.up is zero: give the direction that is up in the image")
        if np.linalg.norm(np.cross(forward / np.linalg.norm(forward), np.divide(self.up, up_length))) < 1e-6:
            raise FsglError("camera.up is parallel to the view direction: give one across it, e.g. [0, 1, 0]")
        if not (0.01 < self.fov_y < 179.0):
            raise FsglError(f"camera.fov_y must be between 0.01 and 179 degrees, got {self.fov_y}")
        if self.projection not in PROJECTIONS:
            raise FsglError(f"camera.projection must be one of {', '.join(PROJECTIONS)}, got {self.projection!r}")
        if not (isinstance(self.ortho_height, (int, float)) and math.isfinite(self.ortho_height)
                and 0.0 < self.ortho_height <= MAX_COORDINATE):
            raise FsglError(f"camera.ortho_height must be a positive number of world units, got {self.ortho_height!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if not (1 <= value <= MAX_IMAGE_SIDE):
                raise FsglError(f"image {name} must be 1 to {MAX_IMAGE_SIDE} pixels, got {value}")

    @property
    def aspect(self) -> float:
        return self.width / self.height

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit (right, up, forward) vectors in world space."""
        forward = np.subtract(self.target, self.eye).astype(np.float64)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward

    def view_matrix(self) -> np.ndarray:
        right, up, forward = self.basis()
        view = np.eye(4)
        view[0, :3], view[1, :3], view[2, :3] = right, up, -forward
        view[:3, 3] = -view[:3, :3] @ np.asarray(self.eye, dtype=np.float64)
        return view

    def as_dict(self) -> dict[str, Any]:
        """The camera as plain values, ``Camera(**d)`` again: a batch job's and the viewer's
        records (the orthographic keys only where it is one, so older records still match)."""
        d: dict[str, Any] = {"eye": list(self.eye), "target": list(self.target), "up": list(self.up),
                             "fov_y": self.fov_y, "width": self.width, "height": self.height}
        if self.orthographic:
            d.update(projection=self.projection, ortho_height=self.ortho_height)
        return d

    @property
    def orthographic(self) -> bool:
        return self.projection == "orthographic"

    @property
    def ortho_size(self) -> tuple[float, float]:
        """(width, height) of an orthographic image in world units."""
        return self.ortho_height * self.aspect, self.ortho_height

    def projection_matrix(self, near: float, far: float,
                          jitter: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """OpenGL projection; ``jitter`` moves each pixel's sample point by (dx right, dy
        down) pixels, so the rasteriser samples the image plane off the pixel centres."""
        proj = np.zeros((4, 4))
        shift = (2.0 * jitter[0] / self.width, -2.0 * jitter[1] / self.height)  # in NDC
        if self.orthographic:
            width, height = self.ortho_size
            proj[0, 0], proj[1, 1] = 2.0 / width, 2.0 / height
            proj[0, 3], proj[1, 3] = shift
            proj[2, 2], proj[2, 3] = 2.0 / (near - far), (far + near) / (near - far)
            proj[3, 3] = 1.0
            return proj
        f = 1.0 / math.tan(math.radians(self.fov_y) / 2.0)
        proj[0, 0], proj[1, 1] = f / self.aspect, f
        proj[0, 2], proj[1, 2] = shift
        proj[2, 2] = (far + near) / (near - far)
        proj[2, 3] = 2.0 * far * near / (near - far)
        proj[3, 2] = -1.0
        return proj

    def image_plane(self, jitter: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
        """(x (W,), y (H,)): pixel centres (moved by ``jitter`` = (dx right, dy down) pixels)
        in [-1, 1], x to the right, y up (row 0 the top)."""
        x = (np.arange(self.width) + 0.5 + jitter[0]) / self.width * 2.0 - 1.0
        y = 1.0 - (np.arange(self.height) + 0.5 + jitter[1]) / self.height * 2.0
        return x, y

    def ray_directions(self, jitter: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """(H, W, 3) unit world directions of the camera rays through pixel centres (row 0 =
        top), or through the centres moved by ``jitter`` = (dx right, dy down) pixels;
        orthographic: the view direction everywhere."""
        right, up, forward = self.basis()
        if self.orthographic:
            return np.broadcast_to(forward, (self.height, self.width, 3)).copy()
        t = math.tan(math.radians(self.fov_y) / 2.0)
        x, y = self.image_plane(jitter)
        d = forward + x[None, :, None] * t * self.aspect * right + y[:, None, None] * t * up
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def ray_origins(self, jitter: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """(H, W, 3) where those rays start: the eye, or (orthographic) the pixel's point on
        the image plane through the eye."""
        eye = np.asarray(self.eye, np.float64)
        if not self.orthographic:
            return np.broadcast_to(eye, (self.height, self.width, 3)).copy()
        right, up, _ = self.basis()
        (width, height), (x, y) = self.ortho_size, self.image_plane(jitter)
        return eye + x[None, :, None] * (width / 2) * right + y[:, None, None] * (height / 2) * up


@dataclass(frozen=True)
class Environment:
    """An equirect HDR map (``path``) or, for tests and furnaces, a constant radiance.

        Environment(path="assets/env/overcast.exr", rotation_deg=90, scale=0.5)
        Environment(constant=(1, 1, 1))          # a white furnace

    Attributes:
        path: an .exr or .hdr, linear Rec.709 (other EXR primaries are converted on load).
        constant: a uniform radiance, RGB; exactly one of ``path`` and ``constant``.
        rotation_deg: the map turned about +Y, degrees (Mitsuba's convention).
        scale: a factor on the radiance, >= 0.
    """

    path: Path | None = None
    constant: tuple[float, float, float] | None = None
    rotation_deg: float = 0.0
    scale: float = 1.0

    def __post_init__(self) -> None:
        if (self.path is None) == (self.constant is None):
            raise FsglError("environment needs exactly one of 'path' or 'constant'")
        if not math.isfinite(self.rotation_deg) or not math.isfinite(self.scale) or self.scale < 0:
            raise FsglError("environment.rotation_deg must be finite and scale finite and >= 0")
        if self.constant is not None:
            c = np.asarray(self.constant, dtype=np.float64)
            if c.shape != (3,) or not np.isfinite(c).all() or (c < 0).any():
                raise FsglError(f"environment.constant must be three finite numbers >= 0, got {self.constant}")


@dataclass(frozen=True)
class SceneObject:
    """A mesh placed in the scene, with its material.

    Attributes:
        mesh: the triangles (fsgl.mesh.Mesh), in the object's own space.
        matrix: the 4x4 object-to-world matrix (M = T·Rz·Ry·Rx·S from a scene file).
        albedo: the diffuse reflectance, RGB in [0, 1], where ``material`` is None.
        material: a fsgl.materials Diffuse, Conductor or Pbr; None: Diffuse(albedo).
        name: the object's name (scene files, errors, AOV ``object`` ids are in file order).
        source: the file that holds exactly this mesh, whole, if any.
        backdrop: part of the background (a model's ground): not drawn for the camera when
            the background is transparent, a shadow caster all the same.
        double_sided: False: the camera sees only its front faces (counter-clockwise seen
            from outside; glTF's ``doubleSided: false``); shadows are cast by both sides.
    """

    mesh: Mesh
    matrix: np.ndarray = field(default_factory=lambda: np.eye(4))
    albedo: tuple[float, float, float] = DEFAULT_ALBEDO
    name: str = "object"
    # The file that holds exactly this mesh, whole (a scene file refers to it); None for a
    # mesh made in memory or one part of a file (fsgl.scene_writer writes it out).
    source: Path | None = None
    material: Material | None = None
    backdrop: bool = False
    double_sided: bool = True

    @property
    def bsdf(self) -> Material:
        """What the surface is made of: ``material``, or a Diffuse of ``albedo``."""
        return self.material if self.material is not None else Diffuse(self.albedo)

    def __post_init__(self) -> None:
        a = np.asarray(self.albedo, dtype=np.float64)
        if a.shape != (3,) or not np.isfinite(a).all() or (a < 0).any() or (a > 1).any():
            raise FsglError(f"{_quoted(self.name)}: albedo must be three numbers in [0, 1]")
        m = np.asarray(self.matrix, dtype=np.float64)
        if m.shape != (4, 4) or not np.isfinite(m).all() or abs(np.linalg.det(m[:3, :3])) < 1e-300:
            raise FsglError(f"{_quoted(self.name)}: the object matrix must be finite and invertible (4x4)")
        normal_map = getattr(self.material, "normal_texture", None)
        if normal_map is not None and normal_map.uv_set != 0:  # its tangent frame is that set's
            object.__setattr__(self, "mesh", self.mesh.with_tangents_of(normal_map.uv_set))
        # The world-space box of the mesh bounds every world-space vertex (affine map).
        lo, hi = self.mesh.bounds.astype(np.float64)
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        reach = float(np.abs(corners @ m[:3, :3].T + m[:3, 3]).max())
        if reach > MAX_COORDINATE:
            raise FsglError(f"{_quoted(self.name)}: placed, the mesh reaches {reach:.3g}, beyond "
                            f"±{MAX_COORDINATE:g}; scale or translate it less")

    def world_mesh(self) -> Mesh:
        """The mesh placed by ``matrix``, in world space."""
        return self.mesh.transformed(self.matrix)


@dataclass(frozen=True)
class Scene:
    """What fsgl renders: a camera, the environment that lights everything, objects and lights.

    Make one with fsgl.load_scene (a scene file, a dict, a model file), fsgl.scene_from_model,
    Scene.from_trimesh or Scene.from_pyrender, or directly; fsgl.save_scene writes it.

    Attributes:
        camera: the view and the image size.
        environment: the HDR map (or constant radiance) that lights the scene.
        objects: the placed meshes.
        lights: punctual lights (fsgl.lights.Light), added to the environment's light.
    """

    camera: Camera
    environment: Environment
    objects: tuple[SceneObject, ...] = ()
    lights: tuple[Light, ...] = ()

    def with_overrides(self, *, width: int | None = None, height: int | None = None,
                       environment: Environment | None = None) -> "Scene":
        """The same scene at another image size and/or under another environment."""
        camera = replace(self.camera, width=width or self.camera.width,
                         height=height or self.camera.height)
        return replace(self, camera=camera, environment=environment or self.environment)

    # -- interop --------------------------------------------------------------------------
    @staticmethod
    def from_trimesh(geometry: Any, environment: Environment, camera: Camera | None = None,
                     albedo: Sequence[float] = DEFAULT_ALBEDO) -> "Scene":
        """A Scene from a trimesh.Trimesh or trimesh.Scene (one object per mesh node, placed
        by its transform), lit by ``environment``: each mesh's material as a model file's
        (PBRMaterial as Pbr, SimpleMaterial as Diffuse, with their textures; vertex colours),
        ``albedo`` where a mesh has none. Default camera: the framing rule's."""
        import trimesh
        if isinstance(geometry, trimesh.Scene):
            placed = [(part.node, part.mesh, part.geometry, part.transform)
                      for part in scene_parts(geometry, "trimesh scene")]
        else:
            placed = [("trimesh", from_trimesh_geometry(geometry, source="trimesh geometry"), geometry, np.eye(4))]
        objects = []
        for name, mesh, part, transform in placed:
            surface = surface_of(mesh, part, f"trimesh {name}", Path.cwd())
            if "material" not in surface and mesh.colors is None:
                surface["albedo"] = tuple(float(a) for a in albedo)
            objects.append(SceneObject(mesh, np.asarray(transform, np.float64), name=name, **surface))
        vertices = np.concatenate([obj.world_mesh().vertices for obj in objects])
        return Scene(camera or framing_camera(vertices), environment, tuple(objects))

    @staticmethod
    def from_pyrender(scene: Any, environment: Environment, width: int = 512,
                      height: int = 384) -> "Scene":
        """A Scene from a pyrender.Scene: its meshes with their MetallicRoughnessMaterial
        (factors, textures, doubleSided, alphaMode and alphaCutoff) and vertex colours, its
        lights (pyrender_light) and its main camera (else the framing rule's)."""
        objects = []
        for node in scene.mesh_nodes:
            pose = np.asarray(scene.get_pose(node), dtype=np.float64)
            for k, prim in enumerate(node.mesh.primitives):
                if prim.mode not in (None, 4):
                    continue  # only triangle lists carry surfaces
                name = node.name or f"pyrender{k}"
                indices = prim.indices if prim.indices is not None else np.arange(len(prim.positions)).reshape(-1, 3)
                # pyrender's texture coordinates are OpenGL's (v up from the image's bottom row).
                uvs = None if prim.texcoord_0 is None else np.column_stack(
                    [prim.texcoord_0[:, 0], 1.0 - np.asarray(prim.texcoord_0[:, 1], np.float64)])
                colors = None if prim.color_0 is None else pyrender_colors(prim.color_0)
                mesh = Mesh.create(prim.positions, indices, prim.normals, source=f"pyrender mesh {name}",
                                   uvs=uvs, colors=colors)
                material = pyrender_material(prim.material, f"pyrender mesh {name}")
                if material is not None:
                    material = without_unusable_textures(material, mesh.uv_sets, f"pyrender mesh {name}")
                objects.append(SceneObject(mesh, pose, material.gpu().color if material else DEFAULT_ALBEDO,
                                           name=name, material=material,
                                           double_sided=bool(getattr(prim.material, "doubleSided", True))))
        if not objects:
            raise FsglError("pyrender scene has no triangle meshes")
        if scene.main_camera_node is not None:
            pose = scene.get_pose(scene.main_camera_node)
            camera = pyrender_camera(scene.main_camera_node.camera, pose, width, height)
        else:
            camera = framing_camera(np.concatenate([o.world_mesh().vertices for o in objects]),
                                    width, height)
        lights = tuple(pyrender_light(node.light, np.asarray(scene.get_pose(node), np.float64),
                                      node.name or f"light{k + 1}")
                       for k, node in enumerate(scene.light_nodes))
        return Scene(camera, environment, tuple(objects), lights)


def pyrender_camera(camera: Any, pose: np.ndarray, width: int, height: int) -> Camera:
    """A pyrender camera (PerspectiveCamera's yfov, OrthographicCamera's half sizes xmag and
    ymag, glTF's) at its node's ``pose``, looking along its -Z with +Y up."""
    eye = pose[:3, 3]
    view = (tuple(eye), tuple(eye - pose[:3, 2]), tuple(pose[:3, 1]))
    if hasattr(camera, "ymag"):
        return Camera(*view, width=width, height=height, projection="orthographic", ortho_height=2.0 * float(camera.ymag))
    return Camera(*view, math.degrees(camera.yfov), width, height)


# pyrender's light classes by name (their intensities are glTF's: lux, candela).
PYRENDER_LIGHT_KINDS = {"DirectionalLight": "directional", "PointLight": "point", "SpotLight": "spot"}


def pyrender_light(light: Any, pose: np.ndarray, name: str) -> Light:
    """A pyrender light at ``pose`` (its node's world matrix): at the pose's origin, shining
    along its -Z, as glTF's."""
    kind = PYRENDER_LIGHT_KINDS.get(type(light).__name__)
    if kind is None:
        raise FsglError(f"pyrender light {name}: fsgl knows no {type(light).__name__}")
    cones = {"inner_cone_deg": math.degrees(light.innerConeAngle),
             "outer_cone_deg": math.degrees(light.outerConeAngle)} if kind == "spot" else {}
    return Light(kind, intensity=float(light.intensity), color=tuple(float(c) for c in np.ravel(light.color)[:3]),
                 position=tuple(float(v) for v in pose[:3, 3]), direction=tuple(float(v) for v in -pose[:3, 2]),
                 range=None if getattr(light, "range", None) is None else float(light.range), name=name, **cones)


def pyrender_colors(colors: np.ndarray) -> np.ndarray:
    """pyrender's COLOR_0 as linear RGBA: floats (what pyrender keeps) as glTF's, linear;
    whole numbers as a PLY's, sRGB bytes."""
    values = np.asarray(colors)
    if values.dtype.kind in "ui":
        linear = values.astype(np.float64) / np.iinfo(values.dtype).max
        linear[:, :3] = srgb_decode(linear[:, :3])
        return linear
    return values.astype(np.float64)


def pyrender_material(material: Any, what: str) -> Pbr | None:
    """A pyrender MetallicRoughnessMaterial as Pbr: its factors (pyrender's defaults, glTF's,
    where None) and textures (each image's rows top first, as fsgl's)."""
    if material is None or not hasattr(material, "metallicFactor"):
        return None
    textures = {}
    for field_name, attribute in TRIMESH_TEXTURES.items():
        texture = getattr(material, attribute, None)
        source = getattr(texture, "source", None)
        if source is not None:
            textures[field_name] = texture_from_pil(source, f"{what}: {attribute}") if hasattr(source, "mode") \
                else Texture(np.ascontiguousarray(np.asarray(source)))
    base = np.ravel(material.baseColorFactor if material.baseColorFactor is not None else (1.0, 1.0, 1.0, 1.0))
    emissive = material.emissiveFactor if material.emissiveFactor is not None else (0.0, 0.0, 0.0)
    return Pbr(base_color=tuple(float(np.clip(c, 0, 1)) for c in base[:3]),
               base_alpha=float(np.clip(base[3], 0, 1)) if len(base) == 4 else 1.0,
               alpha_mode=str(getattr(material, "alphaMode", None) or "OPAQUE").lower(),
               alpha_cutoff=0.5 if getattr(material, "alphaCutoff", None) is None
               else float(np.clip(material.alphaCutoff, 0, 1)),
               metallic=float(np.clip(1.0 if material.metallicFactor is None else material.metallicFactor, 0, 1)),
               roughness=float(np.clip(1.0 if material.roughnessFactor is None else material.roughnessFactor, 0, 1)),
               emissive=tuple(float(max(e, 0.0)) for e in np.ravel(emissive)[:3]), **textures)


# The framing rule (docs/conventions.md 4, "Framing"): a three-quarter view from above.
FRAMING_AZIMUTH_DEG = 35.0    # the eye's bearing from the front (+Z) towards +X
FRAMING_ELEVATION_DEG = 25.0  # the eye's height above the horizon, seen from the target
FRAMING_FOV_Y = 38.0          # the default camera's
FRAMING_MARGIN = 0.08         # of the frame's width and height, kept clear on each side
FRAMING_CENTRING_STEPS = 4    # pans that centre the points' image in the frame


def framing_camera(points: np.ndarray, width: int = 512, height: int = 384) -> Camera:
    """The camera of the framing rule for ``points`` (N, 3), world space.

    It looks at them along a fixed three-quarter direction from above and stands exactly
    as far back as the tightest point needs: every point projects inside the frame with
    FRAMING_MARGIN to spare on every side, and one at least lies on that margin. The
    target starts at the points' box centre and is panned until their image is centred.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(p) == 0 or not np.isfinite(p).all():
        raise FsglError("a camera can only frame a finite, non-empty set of points")
    lo, hi = p.min(axis=0), p.max(axis=0)
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    azimuth, elevation = math.radians(FRAMING_AZIMUTH_DEG), math.radians(FRAMING_ELEVATION_DEG)
    to_eye = np.array([math.sin(azimuth) * math.cos(elevation), math.sin(elevation),
                       math.cos(azimuth) * math.cos(elevation)])
    up = np.array([0.0, 1.0, 0.0])
    right = np.cross(-to_eye, up)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, -to_eye)
    # tan of the half-angles the margin leaves: a point at depth d projects inside iff
    # |x| <= half_x * d and |y| <= half_y * d (x, y along right and true_up).
    half_y = math.tan(math.radians(FRAMING_FOV_Y) / 2.0) * (1.0 - 2.0 * FRAMING_MARGIN)
    half_x = half_y * width / height

    def distance_and_image(target: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        q = p - target
        x, y, z = q @ right, q @ true_up, q @ -to_eye  # z: depth in front of the target
        needed = float(np.max(np.maximum(np.abs(x) / half_x, np.abs(y) / half_y) - z))
        # Every point at least a tenth of the model's radius in front of the eye (a
        # model lying along the view axis needs no distance for the margin).
        distance = max(needed, 0.1 * radius - float(z.min()), 1e-6)
        depth = distance + z
        return distance, x / (depth * half_x), y / (depth * half_y)

    target = (lo + hi) / 2.0
    for _ in range(FRAMING_CENTRING_STEPS):
        distance, sx, sy = distance_and_image(target)
        target = target + distance * (right * half_x * (sx.max() + sx.min()) / 2.0
                                      + true_up * half_y * (sy.max() + sy.min()) / 2.0)
    distance, _, _ = distance_and_image(target)
    return Camera(tuple(float(v) for v in target + distance * to_eye), tuple(float(v) for v in target),
                  (0.0, 1.0, 0.0), FRAMING_FOV_Y, width, height)


def object_matrix(translate: Sequence[float], rotate_deg: Sequence[float],
                  scale: float | Sequence[float]) -> np.ndarray:
    """M = T · Rz · Ry · Rx · S (column vectors: scale first)."""
    (cx, sx), (cy, sy), (cz, sz) = (_cos_sin(a) for a in rotate_deg)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    s = np.broadcast_to(np.asarray(scale, dtype=np.float64), (3,))
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx @ np.diag(s)
    m[:3, 3] = translate
    return m


def _cos_sin(degrees: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at whole quarter turns: math.cos(π/2) is
    6e-17, which would turn a saved `--up` rotation (a quarter turn) into a matrix that
    moves vertices off the exact zeros of the model's own."""
    quarters = float(degrees) / 90.0
    if quarters.is_integer():
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(quarters) % 4]
    radians = math.radians(degrees)
    return math.cos(radians), math.sin(radians)


# -- TOML ------------------------------------------------------------------------------------
# Each material kind's keys in an [[object]]: the fields of its class (fsgl/materials).
MATERIAL_KEYS: dict[str, tuple[str, ...]] = {
    name: tuple(f.name for f in fields(kind) if f.init) for name, kind in MATERIALS.items()}
DEFAULT_MATERIAL = "diffuse"
# A material field's TOML type, by its annotation (the classes' own words for them).
_MATERIAL_FIELD_TYPES: dict[str, type | tuple[type, ...]] = {
    "RGB": list, "float": (int, float), "str": str, "Texture | None": (str, dict)}
_MATERIAL_SCHEMA: dict[str, type | tuple[type, ...]] = {
    f.name: _MATERIAL_FIELD_TYPES[str(f.type)] for kind in MATERIALS.values() for f in fields(kind) if f.init}

_SCHEMA: dict[str, dict[str, type | tuple[type, ...]]] = {
    "camera": {"eye": list, "target": list, "up": list, "fov_y": (int, float),
               "width": int, "height": int, "projection": str, "ortho_height": (int, float)},
    "environment": {"path": str, "constant": list, "rotation_deg": (int, float),
                    "scale": (int, float)},
    "object": {"mesh": str, "translate": list, "rotate_deg": list, "scale": (int, float, list),
               "name": str, "material": str, "backdrop": bool, "vertex_colors": bool,
               "double_sided": bool, **_MATERIAL_SCHEMA},  # the material kinds' keys (MATERIAL_KEYS)
    "light": {"type": str, "name": str, "color": list, "intensity": (int, float), "position": list,
              "direction": list, "range": (int, float), "inner_cone_deg": (int, float),
              "outer_cone_deg": (int, float)},
}


def _quoted(name: Any) -> str:
    """A key or name for a one-line message: as it is if plainly printable, else repr."""
    plain = isinstance(name, str) and name != "" and name.isprintable() and name.strip() == name
    return name if plain else repr(name)


def _check_table(table: Any, section: str) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise FsglError(f"[{section}] must be a table")
    schema = _SCHEMA[section]
    unknown = sorted(_quoted(k) for k in set(table) - set(schema))
    if unknown:
        raise FsglError(f"[{section}]: unknown key{'s' if len(unknown) > 1 else ''} "
                        f"{', '.join(unknown)} (known: {', '.join(schema)})")
    for key, value in table.items():
        expected = schema[key]
        if (isinstance(value, bool) and expected is not bool) or not isinstance(value, expected):
            names = "/".join(t.__name__ for t in (expected if isinstance(expected, tuple) else (expected,)))
            raise FsglError(f"[{section}] {key}: expected {names}, got {type(value).__name__}")
    return table


def _float(value: Any, key: str, section: str) -> float:
    """A TOML number as a finite float (a dict may hold ints too large for a float)."""
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise FsglError(f"[{section}] {key}: expected a finite number, got {value!r}")
    return number


def _vec3(table: dict[str, Any], key: str, section: str, default: Sequence[float]) -> tuple[float, float, float]:
    value = table.get(key, default)
    if (not isinstance(value, (list, tuple)) or len(value) != 3
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise FsglError(f"[{section}] {key}: expected three numbers, got {value!r}")
    x, y, z = (_float(v, key, section) for v in value)
    return (x, y, z)


def _scene_path(base: Path, text: str, key: str, section: str) -> Path:
    """A file named in the scene, relative to the scene file's folder."""
    if not text.strip() or not text.isprintable():
        raise FsglError(f"[{section}] {key}: {text!r} is not a file name")
    return base / text


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The tables of the TOML file ``path`` (a ``what``, for the messages), or a one-line FsglError."""
    if not path.is_file():
        raise FsglError(f"{what} not found: {path}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise FsglError(f"{path}: TOML syntax error: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FsglError(f"cannot read {what} {path}: {exc}") from None


def _environment(data: Mapping[str, Any], base: Path, where: str) -> Environment:
    env = _check_table(data.get("environment", {}), "environment")
    if "path" not in env and "constant" not in env:
        raise FsglError(f"{where}: [environment] needs 'path' (an .exr/.hdr map) or 'constant'")
    return Environment(
        path=_scene_path(base, env["path"], "path", "environment") if "path" in env else None,
        constant=_vec3(env, "constant", "environment", (1, 1, 1)) if "constant" in env else None,
        rotation_deg=_float(env.get("rotation_deg", 0.0), "rotation_deg", "environment"),
        scale=_float(env.get("scale", 1.0), "scale", "environment"))


def load_environment(path: Path) -> Environment:
    """The [environment] of the scene file ``path``; its other sections are not read."""
    path = Path(path)
    return _environment(read_toml(path, "scene file"), path.resolve().parent, str(path))


def load_scene(source: str | Path | Mapping[str, Any], base_dir: Path | None = None) -> Scene:
    """Load a scene from a TOML file or from the same structure as a dict.

    Relative paths resolve against the scene file's folder (or ``base_dir`` for a dict).
    ``fsgl.load_scene`` (fsgl.model) also takes model files.
    """
    if isinstance(source, Mapping):
        data, base = dict(source), Path(base_dir or Path.cwd())
        where = "scene"
    else:
        path = Path(source)
        data, base, where = read_toml(path, "scene file"), path.resolve().parent, str(path)
    unknown = sorted(_quoted(k) for k in set(data) - set(_SCHEMA))
    if unknown:
        raise FsglError(f"{where}: unknown section{'s' if len(unknown) > 1 else ''} "
                        f"{', '.join(unknown)} (known: {', '.join(_SCHEMA)})")

    cam = _check_table(data.get("camera", {}), "camera")
    defaults = Camera()
    camera = Camera(_vec3(cam, "eye", "camera", defaults.eye),
                    _vec3(cam, "target", "camera", defaults.target),
                    _vec3(cam, "up", "camera", defaults.up),
                    _float(cam.get("fov_y", defaults.fov_y), "fov_y", "camera"),
                    int(cam.get("width", defaults.width)), int(cam.get("height", defaults.height)),
                    cam.get("projection", defaults.projection),
                    _float(cam.get("ortho_height", defaults.ortho_height), "ortho_height", "camera"))

    environment = _environment(data, base, where)

    tables = data.get("object", [])
    if not isinstance(tables, list):
        raise FsglError(f"{where}: objects are written [[object]] (an array of tables)")
    objects = []
    textures: dict[tuple[Path, tuple[str, str]], Texture] = {}
    for i, table in enumerate(tables):
        table = _check_table(table, "object")
        if "mesh" not in table:
            raise FsglError(f"{where}: object {i + 1} has no 'mesh'")
        scale = table.get("scale", 1.0)
        scale = (_vec3(table, "scale", "object", (1, 1, 1)) if isinstance(scale, list)
                 else _float(scale, "scale", "object"))
        if np.any(np.asarray(scale) == 0):
            raise FsglError(f"{where}: object {i + 1}: scale must be non-zero")
        matrix = object_matrix(_vec3(table, "translate", "object", (0, 0, 0)),
                               _vec3(table, "rotate_deg", "object", (0, 0, 0)), scale)
        mesh_path = _scene_path(base, table["mesh"], "mesh", "object")
        name = table.get("name", mesh_path.stem)
        mesh = load_mesh(mesh_path)
        if not table.get("vertex_colors", True):
            mesh = replace(mesh, colors=None)
        material = _material(table, base, textures, f"{where}: object {_quoted(name)}")
        if material is None:  # vertex colours alone are the albedo, as a model file's
            albedo = _vec3(table, "albedo", "object", DEFAULT_ALBEDO if mesh.colors is None else (1.0, 1.0, 1.0))
        else:
            material = without_unusable_textures(material, mesh.uv_sets, f"{where}: object {_quoted(name)}")
            albedo = material.gpu().color  # the surface's colour, for the code that reads only it
        objects.append(SceneObject(mesh, matrix, albedo, name=name, source=mesh_path, material=material,
                                   backdrop=table.get("backdrop", False),
                                   double_sided=table.get("double_sided", True)))
    return Scene(camera, environment, tuple(objects), _lights(data.get("light", []), where))


def _lights(tables: Any, where: str) -> tuple[Light, ...]:
    """The [[light]] tables as Lights (fsgl.lights: what each key means)."""
    if not isinstance(tables, list):
        raise FsglError(f"{where}: lights are written [[light]] (an array of tables)")
    lights = []
    for i, table in enumerate(tables):
        table = _check_table(table, "light")
        kind = table.get("type")
        if kind not in LIGHT_KINDS:
            raise FsglError(f"{where}: light {i + 1} needs type = one of {', '.join(LIGHT_KINDS)}, got {kind!r}")
        defaults = Light(kind)
        values: dict[str, Any] = {"name": table.get("name", f"light{i + 1}")}
        for key in ("color", "position", "direction"):
            if key in table:
                values[key] = _vec3(table, key, "light", getattr(defaults, key))
        for key in ("intensity", "range", "inner_cone_deg", "outer_cone_deg"):
            if key in table:
                values[key] = _float(table[key], key, "light")
        lights.append(Light(kind, **values))
    return tuple(lights)


def _material(table: dict[str, Any], base: Path, textures: dict[tuple[Path, tuple[str, str]], Texture],
              what: str) -> Material | None:
    """The material an [[object]] table gives (MATERIAL_KEYS), or None where it names none
    (``albedo`` alone, as scene files did before materials: Diffuse(albedo)). ``textures``:
    those read so far, so that objects sharing an image share one Texture."""
    kind = table.get("material")
    if kind is not None and kind not in MATERIALS:
        raise FsglError(f"{what}: unknown material {_quoted(kind)} (known: {', '.join(MATERIALS)})")
    keys = MATERIAL_KEYS[kind or DEFAULT_MATERIAL]
    others = sorted(set(table) & set().union(*MATERIAL_KEYS.values()) - set(keys))
    if others:
        named = f'material "{kind}"' if kind else f'material "{DEFAULT_MATERIAL}" (the default)'
        raise FsglError(f"{what}: {', '.join(others)} {'is not a key' if len(others) == 1 else 'are not keys'} "
                        f"of {named}; its keys: {', '.join(keys)}")
    if kind is None and not any(key.endswith("_texture") for key in table):
        return None
    values: dict[str, Any] = {}
    for key in keys:
        if key not in table:
            continue
        value = table[key]
        if key.endswith("_texture"):
            values[key] = _texture(value, key, base, textures)
        elif isinstance(value, str):  # a choice (alpha_mode): the material checks it
            values[key] = value
        elif isinstance(value, list):
            values[key] = _vec3(table, key, "object", (0, 0, 0))
        else:
            values[key] = _float(value, key, "object")
    try:
        return MATERIALS[kind or DEFAULT_MATERIAL](**values)
    except FsglError as exc:
        raise FsglError(f"{what}: {exc}") from None


_TEXTURE_KEYS = ("path", "wrap", "transform", "uv_set")
_TRANSFORM_KEYS = ("offset", "rotation", "scale")  # KHR_texture_transform's, rotation in radians


def _texture(value: str | dict[str, Any], key: str, base: Path,
             textures: dict[tuple[Path, tuple[str, str]], Texture]) -> Texture:
    """A texture key: a file name (relative to the scene file, wrap repeat, set 0) or a table
    {path = "...", wrap = [s, t], transform = {...}, uv_set = 0 | 1}."""
    if isinstance(value, dict):
        unknown = sorted(_quoted(k) for k in set(value) - set(_TEXTURE_KEYS))
        if unknown or not isinstance(value.get("path"), str):
            raise FsglError(f"[object] {key}: expected a file name or {{path = \"...\", wrap = [s, t]}}"
                            + (f"; unknown key {', '.join(unknown)}" if unknown else "; it has no path"))
        wrap = value.get("wrap", ["repeat", "repeat"])
        if (not isinstance(wrap, list) or len(wrap) != 2
                or not all(isinstance(mode, str) and mode in WRAP_MODES for mode in wrap)):
            raise FsglError(f"[object] {key}: wrap must be two of {', '.join(WRAP_MODES)}, got {wrap!r}")
        path_text, wrap_modes = value["path"], (wrap[0], wrap[1])
        transform = _texture_transform(value.get("transform", {}), key)
        uv_set = value.get("uv_set", 0)
        if isinstance(uv_set, bool) or uv_set not in UV_SETS:
            raise FsglError(f"[object] {key}: uv_set must be 0 or 1 (the mesh's texture coordinate set), "
                            f"got {uv_set!r}")
    else:
        path_text, wrap_modes, transform, uv_set = value, ("repeat", "repeat"), IDENTITY_TRANSFORM, 0
    path = _scene_path(base, path_text, key, "object")
    if (path, wrap_modes) not in textures:
        textures[(path, wrap_modes)] = read_texture(path, wrap_modes)
    texture = textures[(path, wrap_modes)]
    if (transform, uv_set) == (IDENTITY_TRANSFORM, 0):
        return texture
    return replace(texture, transform=transform, uv_set=uv_set)


def _texture_transform(table: Any, key: str) -> tuple[float, float, float, float, float]:
    """A texture's ``transform = {offset = [u, v], rotation = radians, scale = [u, v]}``."""
    if not isinstance(table, dict) or set(table) - set(_TRANSFORM_KEYS):
        raise FsglError(f"[object] {key}: transform must be a table of {', '.join(_TRANSFORM_KEYS)}, got {table!r}")
    pairs = {}
    for name, default in (("offset", (0.0, 0.0)), ("scale", (1.0, 1.0))):
        value = table.get(name, list(default))
        if not isinstance(value, list) or len(value) != 2:
            raise FsglError(f"[object] {key}: transform {name} must be two numbers, got {value!r}")
        pairs[name] = [_float(v, f"transform {name}", "object") for v in value]
    rotation = _float(table.get("rotation", 0.0), "transform rotation", "object")
    return (pairs["offset"][0], pairs["offset"][1], rotation, pairs["scale"][0], pairs["scale"][1])
