"""Texture footprints (glsl/gbuffer/footprint.glsl) and gutters (fsgl.materials.gutters,
fsgl/passes/uv_islands.py): what keeps dark gutter texels out of seams and silhouettes.

The footprint of a pixel is where the camera rays through it and its neighbours meet the
triangle's plane, in texture coordinates: worked out here in float64 by intersecting the
rays (the definition) and compared with the shader's, at grazing angles too, where the
quad derivatives (one value per 2x2 pixels) are up to 1.8x off.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np
import pytest

from fsgl.gl import ShaderLoader
from fsgl.materials import Diffuse, Pbr, Texture
from fsgl.materials.gutters import GutterFill, island_mask, wrapped_triangles
from fsgl.mesh import Mesh
from fsgl.passes.camera_uniforms import pixel_steps, set_camera_uniforms
from fsgl.passes.uv_islands import island_texels
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject
from conftest import KERNELS

SIZE = 48
# A triangle on the ground plane y = 0, with texture coordinates that shear and stretch.
GROUND = np.array([[-3.0, 0.0, 1.0], [3.0, 0.0, 1.0], [0.0, 0.0, -12.0]])
GROUND_UVS = np.array([[0.0, 1.0], [1.0, 0.8], [0.3, 0.0]])


def camera_at(height: float, projection: str = "perspective") -> Camera:
    return Camera(eye=(0.0, height, 2.0), target=(0.0, 0.0, -2.0), up=(0.0, 1.0, 0.0), fov_y=40.0,
                  width=SIZE, height=SIZE, projection=projection, ortho_height=2.0)


def ray_footprints(camera: Camera, corners: np.ndarray, uvs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel (row 0 = the image's bottom, as GL's): the uv where its centre's ray meets
    the triangle's plane, and the uv steps to where the rays one pixel right and one up do
    (NaN where the centre's ray misses the plane)."""
    origins, directions = camera.ray_origins()[::-1], camera.ray_directions()[::-1]  # GL rows
    step_x, step_y = pixel_steps(camera)
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    # uv = J p + c on the plane: solve it from the three corners.
    affine = np.linalg.lstsq(np.hstack([corners, np.ones((3, 1))]), uvs, rcond=None)[0]

    def uv_along(origin: np.ndarray, direction: np.ndarray) -> np.ndarray:
        distance = ((corners[0] - origin) @ normal) / (direction @ normal)
        points = origin + distance[..., None] * direction
        return np.where((distance > 0)[..., None], points @ affine[:3] + affine[3], np.nan)

    centre = uv_along(origins, directions)
    if camera.orthographic:  # the neighbouring rays start a pixel over, parallel
        steps = [uv_along(origins + step, directions) for step in (step_x, step_y)]
    else:  # from the eye, turned by a pixel: directions at unit forward component, stepped
        d = directions / (directions @ camera.basis()[2])[..., None]
        steps = [uv_along(origins, d + step) for step in (step_x, step_y)]
    return centre, np.stack([step - centre for step in steps], axis=-2)


def shader_footprints(gl_ctx, camera: Camera) -> np.ndarray:
    """(SIZE, SIZE, 2, 2) the footprint axes footprint.glsl gives each pixel of GROUND, row
    0 the bottom; NaN where the triangle does not cover the pixel."""
    loader = ShaderLoader(gl_ctx)
    program = loader.program("gbuffer/gbuffer.vert", str(KERNELS / "footprint.frag"))
    target = gl_ctx.texture((SIZE, SIZE), 4, dtype="f4")
    framebuffer = gl_ctx.framebuffer([target])
    vbo = gl_ctx.buffer(np.hstack([GROUND, GROUND_UVS]).astype(np.float32).tobytes())
    vao = gl_ctx.vertex_array(program, [(vbo, "3f 2f", "in_position", "in_uv")])
    try:
        view = camera.view_matrix()
        program["view_projection"].write((camera.projection_matrix(0.1, 100.0) @ view).T.astype("f4").tobytes())
        set_camera_uniforms(program, camera)
        program["footprint_scale"].value = 1.0
        normal = np.cross(GROUND[1] - GROUND[0], GROUND[2] - GROUND[0])
        program["triangle_normal"].value = tuple(normal / np.linalg.norm(normal))
        framebuffer.use()
        framebuffer.clear(np.nan, np.nan, np.nan, np.nan)
        gl_ctx.enable_only(moderngl.NOTHING)
        vao.render(moderngl.TRIANGLES)
        return np.frombuffer(framebuffer.read(components=4, dtype="f4"), np.float32).reshape(SIZE, SIZE, 2, 2)
    finally:
        for obj in (vao, vbo, framebuffer, target):
            obj.release()


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
@pytest.mark.parametrize("height", [1.5, 0.3])  # looking down; grazing
def test_the_footprint_is_where_the_neighbouring_rays_meet_the_triangle(gl_ctx, height, projection):
    camera = camera_at(height, projection)
    shader = shader_footprints(gl_ctx, camera)
    _, rays = ray_footprints(camera, GROUND, GROUND_UVS)
    covered = np.isfinite(shader).all(axis=(-1, -2)) & np.isfinite(rays).all(axis=(-1, -2))
    assert covered.sum() > SIZE * SIZE / 4
    size = np.linalg.norm(rays[covered], axis=-1)  # each axis's length
    error = np.linalg.norm(shader[covered] - rays[covered], axis=-1)
    assert (error <= 2e-3 * size + 1e-7).all(), f"worst relative error {np.max(error / size):.2e}"
    # The footprint changes from row to row of a perspective view: not one value per 2x2
    # quad (parallel rays meet a plane in equal footprints everywhere).
    if projection == "perspective":
        assert np.ptp(size[..., 1]) > 0.1 * size[..., 1].max()


def test_filled_gutters_keep_every_island_texel_and_take_their_nearest(rng):
    islands = np.zeros((37, 50), bool)
    islands[3:12, 4:20] = islands[20:33, 30:47] = True
    fill = GutterFill.of(islands)
    for dtype, top in ((np.uint8, 255), (np.uint16, 65535), (np.float32, 8.0)):
        pixels = (rng.uniform(0.2, 1.0, (37, 50, 4)) * top).astype(dtype)
        pixels[~islands] = 0  # black gutters
        filled = fill.apply(pixels)
        assert filled.dtype == dtype
        np.testing.assert_array_equal(filled[islands], pixels[islands])
        rows, columns = np.nonzero(~islands)
        for k in rng.choice(len(rows), 50):  # a gutter texel takes a nearest island texel's value
            r, c = rows[k], columns[k]
            distances = np.maximum(np.abs(np.arange(37)[:, None] - r), np.abs(np.arange(50)[None, :] - c))
            distances[~islands] = 10**6
            assert any((filled[r, c] == pixels[i, j]).all() for i, j in np.argwhere(distances == distances.min()))
    assert GutterFill.of(np.ones((4, 4), bool)) is None and GutterFill.of(np.zeros((4, 4), bool)) is None


@pytest.mark.parametrize("size", [(37, 23), (64, 64), (5, 300)])
def test_gpu_islands_are_their_numpy_twins(gl_ctx, rng, size):
    triangles = rng.uniform(0.0, 0.3, (20, 3, 2)) + rng.uniform(0.0, 0.7, (20, 1, 2))
    slivers = np.array([[[0.5, 0.5], [0.5004, 0.6], [0.5008, 0.5]], [[0.1, 0.9], [0.9, 0.9002], [0.5, 0.9001]]])
    triangles = np.concatenate([triangles, slivers])
    gpu = island_texels(gl_ctx, ShaderLoader(gl_ctx), size, triangles)
    # Equal but where a texel's square just touches a triangle (float32 on the GPU): within
    # 1e-4 texel of the boundary either answer is right.
    surely, maybe = island_mask(size, triangles, 1.0 - 1e-4), island_mask(size, triangles, 1.0 + 1e-4)
    assert (gpu >= surely).all() and (gpu <= maybe).all()
    assert 0 < gpu.sum() < gpu.size


def test_islands_cover_every_texel_a_bilinear_lookup_inside_a_triangle_reads(rng):
    size = (29, 31)
    triangle = np.array([[[0.21, 0.13], [0.74, 0.37], [0.33, 0.81]]])
    mask = island_mask(size, triangle)
    weights = rng.dirichlet(np.ones(3), 5000)
    for u, v in (weights @ triangle[0]) * size:  # points inside, in texels
        x0, y0 = int(math.floor(u - 0.5)), int(math.floor(v - 0.5))  # the 2x2 texels read
        assert mask[y0:y0 + 2, x0:x0 + 2].all()


def test_wrapped_triangles_come_into_the_image_as_their_wrap_modes_read_them():
    inside = np.array([[[0.1, 0.1], [0.4, 0.1], [0.1, 0.4]]])
    np.testing.assert_allclose(wrapped_triangles(inside, ("clamp_to_edge", "clamp_to_edge")), inside)
    tiled = wrapped_triangles(inside + (2.0, -1.0), ("repeat", "repeat"))
    np.testing.assert_allclose(tiled, inside)
    across = wrapped_triangles(np.array([[[0.9, 0.2], [1.2, 0.2], [0.9, 0.5]]]), ("repeat", "repeat"))
    np.testing.assert_allclose(across, [[[0.9, 0.2], [1.2, 0.2], [0.9, 0.5]], [[-0.1, 0.2], [0.2, 0.2], [-0.1, 0.5]]])
    assert wrapped_triangles(np.array([[[0.0, 0.0], [1.5, 0.0], [0.0, 0.5]]]), ("repeat", "repeat")) is None
    assert wrapped_triangles(inside + (0.8, 0.0), ("clamp_to_edge", "repeat")) is None
    assert wrapped_triangles(inside + (0.0, 0.8), ("repeat", "mirrored_repeat")) is None


# Two UV islands of a black atlas, one per half of a long ground strip: a seam down its
# middle, silhouettes along its sides, minified and seen at grazing angles toward its far end.
ATLAS = 256
ISLAND_CODES = ((150, 150, 150), (200, 170, 120))
ISLAND_UVS = (((0.07, 0.05), (0.43, 0.95)), ((0.57, 0.05), (0.93, 0.95)))  # (u, v) lo, hi per half


def seam_strip() -> SceneObject:
    atlas = np.zeros((ATLAS, ATLAS, 3), np.uint8)
    vertices, uvs, faces = [], [], []
    for half, ((u0, v0), (u1, v1)) in enumerate(ISLAND_UVS):
        # The island's texels: every one its triangles' bilinear lookups read, and no more.
        columns = slice(int(math.floor(u0 * ATLAS - 0.5)), int(math.ceil(u1 * ATLAS + 0.5)))
        rows = slice(int(math.floor(v0 * ATLAS - 0.5)), int(math.ceil(v1 * ATLAS + 0.5)))
        atlas[rows, columns] = ISLAND_CODES[half]
        x0, x1 = 0.5 * half, 0.5 * half + 0.5
        base = len(vertices)
        for x, z, uv in ((x0, 0.0, (u0, v0)), (x1, 0.0, (u1, v0)), (x1, -8.0, (u1, v1)), (x0, -8.0, (u0, v1))):
            vertices.append((x, 0.0, z))
            uvs.append(uv)
        faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    mesh = Mesh.create(np.array(vertices, np.float32), np.array(faces, np.int32), uvs=np.array(uvs, np.float32))
    return SceneObject(mesh, material=Pbr(base_color=(1.0, 1.0, 1.0), base_color_texture=Texture(atlas)),
                       name="strip")


def test_no_pixel_of_a_seamed_strip_is_darker_than_its_islands(gl_ctx):
    camera = Camera(eye=(0.5, 0.15, 0.6), target=(0.5, 0.0, -3.0), up=(0.0, 1.0, 0.0), fov_y=30.0,
                    width=64, height=64)
    scene = Scene(objects=(seam_strip(),), camera=camera, environment=Environment(constant=(1.0, 1.0, 1.0)))
    renderer = Renderer(scene, ctx=gl_ctx)
    try:
        _, aovs = renderer.render_with_aovs("albedo,coverage", "brdf", 1, aa=1)
    finally:
        renderer.release()
    covered = aovs["coverage"] > 0.999
    assert covered.sum() > 1000
    codes = np.array(ISLAND_CODES) / 255.0
    darkest = (((codes + 0.055) / 1.055) ** 2.4).min(axis=0)  # per channel, sRGB-decoded
    albedo = aovs["albedo"][covered]
    assert (albedo >= darkest * (1.0 - 1e-3)).all(), \
        f"{int((albedo < darkest * (1.0 - 1e-3)).any(axis=-1).sum())} pixels darker than the islands"


def stripes_quad(period: int) -> Scene:
    """A diffuse quad straight ahead, 512 x 512 texels across 48 pixels (about 10 a pixel),
    of vertical black and white stripes ``period`` texels wide each."""
    columns = (np.arange(512) // period) % 2 * 255
    texture = np.repeat(np.broadcast_to(columns.astype(np.uint8), (512, 512))[..., None], 3, axis=-1)
    quad = Mesh.create(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32),
                       np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                       uvs=np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32))
    camera = Camera(eye=(0.5, 0.5, 1.5), target=(0.5, 0.5, 0.0), up=(0.0, 1.0, 0.0), fov_y=36.0, width=SIZE, height=SIZE)
    return Scene(camera, Environment(constant=(1.0, 1.0, 1.0)),
                 (SceneObject(quad, material=Diffuse((1.0, 1.0, 1.0), Texture(texture)), name="stripes"),))


def test_lookups_filter_their_share_of_the_pixel(gl_ctx):
    """A pixel's footprint spans two 4-texel stripes: filtered over the whole pixel the quad
    is an even grey; over a quarter of it (a box reference of 16 positions) the stripes show;
    and a box reference's G-buffers take that quarter."""
    from fsgl.pass_plan import PassPlan
    from fsgl.settings import RenderSettings

    renderer = Renderer(stripes_quad(4), gl_ctx)
    try:
        spread = {}
        for scale in (1.0, 0.25):
            gbuffer = renderer.gbuffer_pass.render(renderer.scene.camera, footprint_scale=scale)
            albedo, covered = gbuffer.read("albedo")[..., 0], gbuffer.read("position")[..., 3] > 0
            gbuffer.release()
            spread[scale] = np.ptp(albedo[covered])
    finally:
        renderer.release()
    assert spread[1.0] < 0.05 and spread[0.25] > 0.3, spread
    assert PassPlan.of(RenderSettings("reference", 1024).checked()).footprint_scale == 0.25
    assert PassPlan.of(RenderSettings("reference", 64).checked()).footprint_scale == 1.0   # one position
    assert PassPlan.of(RenderSettings("mis", 32).checked()).footprint_scale == 1.0
    assert PassPlan.of(RenderSettings("reference", 65536).checked()).footprint_scale == 0.125


def test_a_grazing_footprint_is_filtered_along_its_major_axis_only(gl_ctx):
    """Stripes that run away from a low camera on a ground strip: the footprint is narrow
    across them and long along them, so an anisotropic filter keeps them; a filter at the
    long axis's level of detail (isotropic) would blur them to grey."""
    stripes = np.repeat(((np.arange(256) // 8) % 2 * 255).astype(np.uint8)[None, :, None], 256, axis=0)
    ground = Mesh.create(np.array([[0, 0, 0], [1, 0, 0], [1, 0, -8], [0, 0, -8]], np.float32),
                         np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                         uvs=np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float32))
    camera = Camera(eye=(0.5, 0.12, 0.5), target=(0.5, 0.0, -3.0), up=(0.0, 1.0, 0.0), fov_y=20.0,
                    width=SIZE, height=SIZE)
    scene = Scene(camera, Environment(constant=(1.0, 1.0, 1.0)),
                  (SceneObject(ground, material=Diffuse((1.0, 1.0, 1.0), Texture(np.repeat(stripes, 3, axis=-1))),
                               name="ground"),))
    renderer = Renderer(scene, gl_ctx)
    try:
        gbuffer = renderer.gbuffer_pass.render(camera)
        albedo, covered = gbuffer.read("albedo")[..., 0], gbuffer.read("position")[..., 3] > 0
        gbuffer.release()
    finally:
        renderer.release()
    rows = [r for r in range(SIZE) if covered[r].sum() > 0.8 * SIZE]  # across the whole strip
    assert len(rows) > 10
    far = rows[0]  # the farthest: the footprint many times as long as wide (isotropic: grey)
    assert np.ptp(albedo[far][covered[far]]) > 0.5, np.ptp(albedo[far][covered[far]])
