"""`cube` visibility: per-object layered distance cube maps searched as distance impostors.

After L. Szirmay-Kalos, B. Aszódi, I. Lazányi and M. Premecz, "Approximate ray-tracing on
the GPU with distance impostors" (Eurographics 2005): an object is replaced by the
distances from a reference point c to its surfaces, stored per direction in a cube map;
a ray p(t) = o + t w crosses the impostor surface where f(t) = |p(t) − c| − d(p(t) − c)
changes sign.

Build (once per scene, glsl/visibility/cube/):

- every object with a non-degenerate face gets a reference point: the centre of its
  bounding box, or, for a flat object (thinnest principal extent below ``FLAT_RATIO`` of
  its widest: a ground plane, a wall), a point ``h`` off its plane on its principal
  axis, with the cube turned so that the whole object lies in one face. From there a
  flat object is a height field: every ray that passes through it changes the sign of f
  once per surface, however thin it is, so one step of the march cannot jump over it;
- six 90° faces of ``face_size`` texels plus a one-texel guard band (rendered with the
  same projection, so bilinear lookups never need a neighbouring face) go into one
  atlas, object k's 3 × 2 tiles in a block; each texel holds |x − c| of the nearest
  surface, or ``NO_SURFACE`` (a cut-out surface counts where it covers: face.frag tests
  its coverage with the exact mode's tables, fsgl/visibility/bvh_alpha.py);
- depth peeling gives the first ``LAYERS`` = 4 surfaces along each direction from c,
  one per channel of an RGBA32F atlas (layer ℓ keeps the nearest fragment farther than
  layer ℓ − 1's), so one texture fetch serves four impostor surfaces: objects that are
  not star-shaped from c (the torus knot) keep the surfaces the first layer hides.

Search (glsl/visibility/cube.glsl): for each object whose bounding box the ray
crosses, the chord in the box (grown by ``BOX_MARGIN``) and in the shell r_min <= |x − c|
<= r_max that holds all its surfaces is marched in steps of at most 2 r_max /
``MARCH_STEPS``, offset per ray by a hashed fraction of a step; a sign change of f in a
layer is bisected to a quarter texel, and it is a hit only if the 2 × 2 texels under both
ends of the final bracket hold that layer's surface at distances within ``SPREAD`` ·
2/face_size of each other, relative: a silhouette (as seen from c) is a jump between
neighbouring texels, which bilinear filtering turns into a false, steep surface.

What is approximate: surfaces beyond the fourth along a ray from c are missed; two
crossings of the same layer within one step cancel (a ray clipping a thin part of a
non-flat object, such as the knot's tube, sideways as seen from c); within a texel of a
silhouette seen from c real hits are rejected (light leaks), and the impostor is
bilinear between texel centres. All of these lose occlusion; false shadows are rare.

Measured on the default scene (llvmpipe, 2 shared cores; against ``exact`` with the same
sampler and seed, so only visibility differs; "> 5%" is the fraction of pixels whose
luminance differs by more than 5%):

    256x192 reference M=256:  MARCH_STEPS 32: relMSE 1.4e-2, > 5% 1.4%;  64: 9.2e-3, 0.82%
    256x192 mis M=32:         MARCH_STEPS 64: relMSE 1.4e-2, > 5% 0.67%
    96x72 reference M=256:    MARCH_STEPS 32: relMSE 1.4e-2, > 5% 1.35%; 64: 8.2e-3, 0.71%
    sun shadow rays, one per pixel at 256x192 (2215 in shadow): leaks at MARCH_STEPS
    32 / 48 / 64 / 96 / 512: 58 / 36 / 34 / 24 / 14; face 512 at 64 steps: 28

Nearly all of the error is the sun leaking past the knot's tube (a pixel that sees the
sun is ~10x brighter); the mean over object pixels is within 0.2%. Random cosine rays
from every pixel (90k): 0.15% of them are exact hits that the cube misses, no false
hits. Cost (CPU seconds of a mis M=32 frame at 256x192, the best of 3; the build once):
exact 0.85, cube 3.1 at 64 steps (2.7 at 32, 3.5 at 96), build 0.3-0.5 s. The steps are
the smaller part (2.5 s at one step); per object crossed, the box and shell tests and
the bisections of sign changes (also of rejected silhouettes) cost more, the knot most
(+1.4 s, the ground +0.5 s, the sphere and box +0.2-0.3 s each).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import _moderngl  # moderngl marks released objects with its InvalidObject
import moderngl
import numpy as np

from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_CUBE_OBJECTS, CUBE_LAYER_UNITS, UNIT_CUBE_ATLAS
from fsgl.gl.uniforms import set_uniform
from fsgl.materials import cut_out_texture
from fsgl.mesh import vertex_alphas
from fsgl.visibility.bvh_alpha import CoverageTables
from fsgl.visibility.interface import DEFAULT_CUBE_FACE_SIZE, VisibilityOptions

RECORD_VEC4S = 6          # glsl/visibility/cube.glsl: CUBE_RECORD, vec4s per object
LAYERS = 4                # RGBA: one surface layer per channel
NO_SURFACE = 1e30         # glsl/visibility/cube.glsl: CUBE_NO_SURFACE, "no surface this way"
GUARD = 1                 # texels around each face, so bilinear lookups stay in the tile

# Chosen by measurement on the default scene (the module docstring's figures): 64 steps
# cut the sun leaks of 32 from 58 to 34 for 15% more time; larger faces (than
# DEFAULT_CUBE_FACE_SIZE) help less.
MARCH_STEPS = 64
REFINE_STEPS = 24        # at most; bisection stops at a quarter texel (log2(N / K) + 3 or so)
# A continuous surface seen at angle θ from c changes distance by about d · tan θ · 2/N
# between neighbouring texels; SPREAD is the largest tan θ accepted (about 84°), and
# steeper steps count as silhouettes.
SPREAD = 10.0
FLAT_RATIO = 0.05         # thinnest / widest principal extent below which an object is flat
BOX_MARGIN = 1e-2         # the march box grows by this fraction of the object's diagonal
MIN_FACE_SIZE = 8
MAX_ATLAS_BYTES = 256 * 2**20  # of the RGBA32F atlas; larger scenes get smaller faces


def build(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
          options: VisibilityOptions) -> DistanceCube:
    """The mode's structure (fsgl.visibility): the scene's distance cubes on ``ctx``."""
    return DistanceCube.build(ctx, loader, geometry, options.cube_face_size)


@dataclass(frozen=True)
class CubePlacement:
    """Where one object's cube map sits: its reference point, frame and march box."""

    centre: np.ndarray    # (3,) reference point c, world space
    rotation: np.ndarray  # (3, 3) world → cube frame (rows are the cube's axes)
    box: np.ndarray       # (2, 3) the vertices' bounds in the cube frame, relative to c
    margin: float         # the search marches through the box grown by this
    far: float            # beyond every point of the grown box, seen from c
    flat: bool

    @staticmethod
    def of(vertices: np.ndarray) -> "CubePlacement":
        """The placement for an object's world-space vertices (the module docstring)."""
        v = np.asarray(vertices, np.float64)
        lo, hi = v.min(axis=0), v.max(axis=0)
        diagonal = max(float(np.linalg.norm(hi - lo)), 1e-12)
        mid = 0.5 * (lo + hi)
        # Principal axes of the vertices; a flat object is thin along the last one.
        centred = v - v.mean(axis=0)
        _, vectors = np.linalg.eigh(centred.T @ centred)  # ascending eigenvalues
        axes = vectors[:, ::-1].T  # rows: widest axis first
        local = (v - mid) @ axes.T
        half = 0.5 * (local.max(axis=0) - local.min(axis=0))
        flat = bool(half[2] <= FLAT_RATIO * half[0])
        if flat:
            centre_local = 0.5 * (local.max(axis=0) + local.min(axis=0))
            centre_mid = mid + centre_local @ axes
            # So far off the plane that the object fills at most the cube's +y face
            # (|u|, |v| <= 1 there), plus a little so its rim stays off the face's edge.
            h = 1.05 * max(half[0], half[1]) + 2.0 * half[2] + 1e-6 * diagonal
            normal = axes[2]
            centre = centre_mid - normal * h
            rotation = np.stack([axes[0], normal, np.cross(axes[0], normal)])
        else:
            centre, rotation = mid, np.eye(3)
        local = (v - centre) @ rotation.T
        box = np.stack([local.min(axis=0), local.max(axis=0)])
        margin = BOX_MARGIN * diagonal
        corners = np.array([[box[i, 0], box[j, 1], box[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        far = float(np.linalg.norm(corners, axis=1).max() + math.sqrt(3.0) * margin) * 1.01
        return CubePlacement(centre, rotation, box, margin, far, flat)

    def face_projection(self, face: int, face_size: int) -> np.ndarray:
        """4x4 matrix from cube-frame positions (relative to c) to clip space of ``face``
        (axis face // 2, sign + for even faces), guard band included; depth is written
        by the fragment shader, the matrix's z only clips behind c."""
        axis, sign = face // 2, (1.0 if face % 2 == 0 else -1.0)
        b, c = (axis + 1) % 3, (axis + 2) % 3  # glsl/visibility/cube.glsl: cube_texel
        scale = face_size / (face_size + 2 * GUARD)
        near, far = self.far * 1e-7, self.far
        m = np.zeros((4, 4))
        m[0, b] = scale
        m[1, c] = scale
        m[3, axis] = sign
        m[2, axis] = sign * (far + near) / (far - near)
        m[2, 3] = -2.0 * far * near / (far - near)
        return m


@dataclass(frozen=True)
class AtlasLayout:
    face_size: int                 # N: texels along a face, guard band excluded
    blocks: tuple[int, int]        # blocks per row, rows
    size: tuple[int, int]          # atlas width, height in texels

    @property
    def tile(self) -> int:
        return self.face_size + 2 * GUARD

    def block_origin(self, k: int) -> tuple[int, int]:
        return (k % self.blocks[0]) * 3 * self.tile, (k // self.blocks[0]) * 2 * self.tile

    @staticmethod
    def fit(count: int, face_size: int, max_side: int) -> "AtlasLayout":
        """The layout for ``count`` objects at ``face_size``, halved (with a warning) until
        the atlas fits the driver's texture size and MAX_ATLAS_BYTES; an FsglError if even
        MIN_FACE_SIZE does not."""
        if isinstance(face_size, bool) or not isinstance(face_size, int) or not MIN_FACE_SIZE <= face_size <= 8192:
            raise FsglError(f"the cube face size must be a whole number from {MIN_FACE_SIZE} to 8192, "
                            f"got {face_size!r}")
        size = face_size
        while size >= MIN_FACE_SIZE:
            layout = AtlasLayout._at(count, size, max_side)
            if layout is not None and layout.size[0] * layout.size[1] * 4 * LAYERS <= MAX_ATLAS_BYTES:
                if size != face_size:
                    warnings.warn(f"{count} objects' distance cubes of {face_size} texels do not fit one "
                                  f"{max_side}-texel, {MAX_ATLAS_BYTES // 2**20} MiB atlas; using {size} texels "
                                  f"a face (coarser cube shadows)")
                return layout
            size //= 2
        raise FsglError(f"{count} objects are too many for the cube visibility mode's atlas "
                        f"(even {MIN_FACE_SIZE}-texel faces exceed {max_side} texels or "
                        f"{MAX_ATLAS_BYTES // 2**20} MiB); use --visibility exact or voxel")

    @staticmethod
    def _at(count: int, face_size: int, max_side: int) -> "AtlasLayout | None":
        tile = face_size + 2 * GUARD
        per_row = max_side // (3 * tile)
        if per_row == 0:
            return None
        per_row = min(per_row, max(count, 1))
        rows = max(1, math.ceil(count / per_row))
        if rows * 2 * tile > max_side:
            return None
        return AtlasLayout(face_size, (per_row, rows), (per_row * 3 * tile, rows * 2 * tile))


class DistanceCube:
    """The atlas (texture unit UNIT_CUBE_ATLAS) and the per-object records (storage
    buffer BINDING_CUBE_OBJECTS) that glsl/visibility/cube.glsl searches."""

    def __init__(self, atlas: moderngl.Texture, records: moderngl.Buffer, count: int,
                 layout: AtlasLayout, placements: tuple[CubePlacement, ...],
                 steps: int = MARCH_STEPS, refine_steps: int = REFINE_STEPS, spread: float = SPREAD) -> None:
        self.atlas = atlas
        self.records = records
        self.count = count
        self.layout = layout
        self.placements = placements
        self.steps = steps
        self.refine_steps = refine_steps
        self.spread = spread

    @staticmethod
    def build(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
              face_size: int = DEFAULT_CUBE_FACE_SIZE, steps: int = MARCH_STEPS,
              refine_steps: int = REFINE_STEPS, spread: float = SPREAD) -> "DistanceCube":
        for name, value, low in (("march steps", steps, 1), ("refine steps", refine_steps, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= 4096:
                raise FsglError(f"the cube {name} must be a whole number from {low} to 4096, got {value!r}")
        if not (isinstance(spread, (int, float)) and math.isfinite(spread) and spread > 0):
            raise FsglError(f"the cube spread must be a positive number, got {spread!r}")
        objects = _occluding_objects(geometry)
        max_side = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        max_side = min(max_side, *(int(d) for d in ctx.info["GL_MAX_VIEWPORT_DIMS"]))
        layout = AtlasLayout.fit(len(objects), face_size, max_side)
        placements = tuple(CubePlacement.of(geometry.mesh.vertices[np.unique(geometry.mesh.faces[s])])
                           for s in objects)
        records = np.zeros((max(1, len(objects)), RECORD_VEC4S, 4), np.float32)
        for k, p in enumerate(placements):
            records[k, 0, :3] = p.centre
            records[k, 1:4, :3] = p.rotation
            records[k, 4, :3], records[k, 5, :3] = p.box
            records[k, 4, 3] = p.margin
            records[k, 0, 3], records[k, 1, 3] = layout.block_origin(k)
        if objects:
            atlas = _render_atlas(ctx, loader, geometry, objects, placements, layout)
            records[:len(objects), 2:4, 3] = _shells(atlas, geometry, objects, placements, layout)
        else:  # nothing occludes; the shader never reads the 1x1 stand-in
            atlas = ctx.texture((1, 1), 4, np.full(4, NO_SURFACE, np.float32).tobytes(), dtype="f4")
        atlas.filter = (moderngl.LINEAR, moderngl.LINEAR)
        atlas.repeat_x = atlas.repeat_y = False
        return DistanceCube(atlas, ctx.buffer(records.tobytes()), len(objects), layout, placements,
                            steps, refine_steps, float(spread))

    uses_shadow_offset = True  # rays start off the surface (glsl/visibility/cube.glsl)

    @property
    def defines(self) -> dict[str, int]:
        return {}  # read through uniforms only

    def bind(self, program: moderngl.Program) -> None:
        self.atlas.use(UNIT_CUBE_ATLAS)
        self.records.bind_to_storage_buffer(BINDING_CUBE_OBJECTS)
        set_uniform(program, "cube_atlas", UNIT_CUBE_ATLAS)
        set_uniform(program, "cube_object_count", self.count)
        set_uniform(program, "cube_face_size", float(self.layout.face_size))
        set_uniform(program, "cube_steps", self.steps)
        set_uniform(program, "cube_refine_steps", self.refine_steps)
        set_uniform(program, "cube_spread", self.spread * 2.0 / self.layout.face_size)
        set_uniform(program, "cube_texel_size", tuple(1.0 / x for x in self.atlas.size))

    def layers(self) -> np.ndarray:
        """(H, W, LAYERS) float32 atlas, row 0 at the bottom (for tests and tools)."""
        w, h = self.atlas.size
        return np.frombuffer(self.atlas.read(), np.float32).reshape(h, w, LAYERS).copy()

    def release(self) -> None:
        self.atlas.release()
        self.records.release()


def _occluding_objects(geometry: SceneGeometry) -> list[slice]:
    """The objects' face ranges, less those whose every face is degenerate (no area:
    they block nothing, and their placement would be undefined)."""
    normals = geometry.face_normals
    return [s for s in geometry.object_faces if s.stop > s.start and np.any(normals[s] != 0.0)]


def _shells(atlas: moderngl.Texture, geometry: SceneGeometry, objects: list[slice],
            placements: tuple[CubePlacement, ...], layout: AtlasLayout) -> np.ndarray:
    """(K, 2) radii r_min, r_max around each object's c between which all its surfaces
    lie, so that the search marches only there. r_max: the farthest vertex (exact for
    triangles). r_min: the nearest texel of the first layer, less what the texel grid can
    miss of a surface at the accepted slope SPREAD (the nearest point may fall between
    texel centres)."""
    w, h = atlas.size
    first = np.frombuffer(atlas.read(), np.float32).reshape(h, w, LAYERS)[..., 0]
    shells = np.zeros((len(objects), 2), np.float32)
    for k, (faces, placement) in enumerate(zip(objects, placements)):
        x0, y0 = layout.block_origin(k)
        nearest = float(first[y0:y0 + 2 * layout.tile, x0:x0 + 3 * layout.tile].min())
        vertices = geometry.mesh.vertices[np.unique(geometry.mesh.faces[faces])].astype(np.float64)
        farthest = float(np.linalg.norm(vertices - placement.centre, axis=1).max())
        shells[k] = (max(0.0, nearest * (1.0 - SPREAD * 2.0 / layout.face_size)),
                     farthest * (1.0 + 1e-4) + 1e-7 * placement.far)
    return shells


def _render_atlas(ctx: moderngl.Context, loader: ShaderLoader, geometry: SceneGeometry,
                  objects: list[slice], placements: tuple[CubePlacement, ...],
                  layout: AtlasLayout) -> moderngl.Texture:
    """Depth-peel LAYERS distance layers of every object's six faces, then pack them
    into one RGBA32F texture. Restores the framebuffer, viewport and depth test."""
    coverage = CoverageTables.for_context(ctx, geometry)
    faces_program = loader.program("visibility/cube/face.vert", "visibility/cube/face.frag",
                                   {"CUBE_ALPHA": int(coverage is not None)})
    pack_program = loader.program("lighting/fullscreen.vert", "visibility/cube/pack.frag")
    mesh = geometry.mesh
    uvs = geometry.texture_uvs(cut_out_texture)  # what cut-outs test (cut_out.glsl)
    vbo = ctx.buffer(np.column_stack([mesh.vertices, uvs, vertex_alphas(mesh)]).astype(np.float32).tobytes())
    ibo = ctx.buffer(mesh.faces.astype(np.uint32).tobytes())
    attributes = ("in_position", "in_uv", "in_alpha") if coverage is not None else ("in_position",)
    vao = ctx.vertex_array(faces_program, [(vbo, "3f 2f 1f" if coverage is not None else "3f 12x", *attributes)],
                           index_buffer=ibo)
    tables = coverage.upload(ctx) if coverage is not None else None
    # Each object's cut-out material record (-1: opaque), for its draws.
    cut_out = [-1 if coverage is None else coverage.object_materials[geometry.object_faces.index(faces)]
               for faces in objects]
    pack_vao = ctx.vertex_array(pack_program, [])
    layers = [ctx.texture(layout.size, 1, dtype="f4") for _ in range(LAYERS)]
    depth = ctx.depth_renderbuffer(layout.size)
    framebuffers = [ctx.framebuffer([layer], depth) for layer in layers]
    atlas = ctx.texture(layout.size, 4, dtype="f4")
    pack_target = ctx.framebuffer([atlas])
    previous_fbo, previous_viewport = ctx.fbo, ctx.viewport
    try:
        for layer, framebuffer in enumerate(framebuffers):
            layer_texture = layers[layer]
            layer_texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
            framebuffer.use()
            framebuffer.viewport = (0, 0, *layout.size)
            framebuffer.clear(NO_SURFACE, 0.0, 0.0, 0.0, depth=1.0)
            if layer > 0:  # each layer has a texture unit of its own
                layers[layer - 1].use(CUBE_LAYER_UNITS[layer - 1])
                set_uniform(faces_program, "previous_layer", CUBE_LAYER_UNITS[layer - 1])
            set_uniform(faces_program, "peel", layer > 0)
            ctx.enable_only(moderngl.DEPTH_TEST)  # and no blending or culling: surfaces are two-sided
            if tables is not None:
                tables.bind()
            for k, (faces, placement) in enumerate(zip(objects, placements)):
                set_uniform(faces_program, "cut_out_material", cut_out[k], optional=coverage is None)
                faces_program["cube_centre"].value = tuple(float(x) for x in placement.centre)
                faces_program["cube_rotation"].write(placement.rotation.T.astype("f4").tobytes())
                faces_program["depth_scale"].value = 1.0 / placement.far
                x0, y0 = layout.block_origin(k)
                for face in range(6):
                    projection = placement.face_projection(face, layout.face_size)
                    faces_program["face_projection"].write(projection.T.astype("f4").tobytes())
                    framebuffer.viewport = (x0 + (face % 3) * layout.tile, y0 + (face // 3) * layout.tile,
                                            layout.tile, layout.tile)
                    vao.render(moderngl.TRIANGLES, vertices=3 * (faces.stop - faces.start), first=3 * faces.start)
        ctx.enable_only(moderngl.NOTHING)
        pack_target.use()
        pack_target.viewport = (0, 0, *layout.size)
        for layer, (texture, unit) in enumerate(zip(layers, CUBE_LAYER_UNITS)):
            texture.use(unit)
            pack_program[f"layer{layer}"].value = unit
        pack_vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.finish()
    except BaseException:
        atlas.release()
        raise
    finally:
        # Between passes the renderer leaves every capability off (each pass sets its
        # own). The previous framebuffer may be released already (a finished render's
        # G-buffer); then the default one is bound, as on a fresh context.
        ctx.enable_only(moderngl.NOTHING)
        alive = previous_fbo is not None and not isinstance(previous_fbo.mglo, _moderngl.InvalidObject)
        (previous_fbo if alive else ctx.detect_framebuffer(0)).use()
        ctx.viewport = previous_viewport
        for obj in (pack_target, *framebuffers, depth, *layers, pack_vao, vao, ibo, vbo):  # programs: the context's
            obj.release()
        if tables is not None:
            tables.release()
    return atlas
