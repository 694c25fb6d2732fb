"""Anti-aliasing (Renderer.render(aa=N)): aa=1 is centre shading, the default box-filters edge pixels only."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.edges import EDGE_TARGETS, edge_mask
from fsgl.errors import FsglError
from fsgl.gl.context import make_current
from fsgl.metrics import relative_mse
from fsgl.model import load_scene
from fsgl.pass_plan import PassPlan, aa_positions
from fsgl.passes.pixel_mask import TILE, PixelMask, tile_corners
from fsgl.renderer import Renderer
from fsgl.resources import ASSETS_DIR, DEFAULT_SCENE
from fsgl.materials import Diffuse, Texture
from fsgl.mesh import Mesh
from fsgl.scene import Camera, Environment, Scene, SceneObject
from fsgl.settings import RenderSettings


@pytest.fixture(scope="module")
def renderer():
    renderer = Renderer(load_scene(DEFAULT_SCENE, width=48, height=36))
    yield renderer
    renderer.release()


def _mask(renderer: Renderer, aa: int) -> np.ndarray:
    samples = []
    for jitter in aa_positions(aa):
        gbuffer = renderer.gbuffer_pass.render(renderer.scene.camera, jitter)
        samples.append({target: gbuffer.read(target) for target in EDGE_TARGETS})
        gbuffer.release()
    return edge_mask(samples)


def test_mask_flags_silhouettes_not_a_flat_interior(renderer):
    edges = _mask(renderer, 4)
    objects = renderer.aovs(["object"])["object"]
    assert 0 < edges.mean() < 0.3
    # Silhouettes: where neighbouring centres see different objects, one side or the other is flagged.
    change = objects[:, 1:] != objects[:, :-1]
    assert change.any()
    assert (edges[:, 1:] | edges[:, :-1])[change].mean() > 0.9
    assert not _mask(renderer, 1).any()


def glossy_scene() -> Scene:
    return load_scene(ASSETS_DIR / "scenes" / "glossy.toml", width=64, height=48)


@pytest.mark.parametrize("make_scene, shading", [
    (None, True), (None, False), (glossy_scene, True), (glossy_scene, False),
    # No geometric edge inside the quad: shading alone, across a column and across a row.
    # (Lambdas: boundary_scene is defined further down this module.)
    (lambda: boundary_scene(), True), (lambda: boundary_scene(up=(1.0, 0.1, 0.0)), True),
], ids=["default", "default-geometry", "glossy", "glossy-geometry", "texture-column", "texture-row"])
def test_gpu_edge_pass_is_the_numpy_mask(renderer, gl_ctx, make_scene, shading):
    # EdgePass (glsl/edges/edges.frag) against its twin fsgl.edges.edge_mask, pixel for pixel:
    # silhouettes, creases, metal beside plastic, a texture's colour boundary inside a surface.
    r = renderer if make_scene is None else Renderer(make_scene(), gl_ctx)
    make_current(r.ctx)  # the passes draw on the current context (a Renderer's methods make theirs so)
    gbuffers = [r.gbuffer_pass.render(r.scene.camera, jitter) for jitter in aa_positions(4)]
    try:
        expected = edge_mask([{target: g.read(target) for target in EDGE_TARGETS} for g in gbuffers], shading)
        got = r.edge_pass.mask(gbuffers, shading)
        assert not r.edge_pass.mask(gbuffers[:1]).any()
    finally:
        for g in gbuffers:
            g.release()
        if r is not renderer:
            r.release()
    assert expected.any() and not expected.all()
    assert np.array_equal(got, expected), f"{int((got != expected).sum())} of {int(expected.sum())} edge pixels differ"


def _covered_by_tiles(corners: np.ndarray, height: int, width: int) -> np.ndarray:
    """(H, W) bool, row 0 = top: the pixel centres inside the triangles of ``corners``."""
    covered = np.zeros((height, width), bool)
    window = (corners.astype(np.float64) + 1.0) / 2.0 * np.array([width, height])
    for quad in window.reshape(-1, 6, 2):  # two triangles a tile: its box
        (x0, y0), (x1, y1) = quad.min(axis=0), quad.max(axis=0)
        columns = (np.arange(width) + 0.5 > x0) & (np.arange(width) + 0.5 < x1)
        gl_rows = (np.arange(height) + 0.5 > y0) & (np.arange(height) + 0.5 < y1)
        covered |= gl_rows[::-1, None] & columns[None, :]
    return covered


@pytest.mark.parametrize("height, width", [(31, 45), (16, 16)])
def test_the_tiles_of_a_pixel_mask_hold_its_pixels_and_no_empty_tile(height, width):
    rows, columns = np.mgrid[:height, :width]
    pixels = ((rows * 7 + columns * 3) % 29 == 0) | ((rows == height - 1) & (columns == width - 1))
    corners = tile_corners(pixels)
    covered = _covered_by_tiles(corners, height, width)
    assert covered[pixels].all()
    tiles = -(-height // TILE) * -(-width // TILE)
    assert len(corners) // 6 < tiles  # some tiles are left out...
    for quad in corners.reshape(-1, 6, 2):  # ...and each drawn one holds a masked pixel
        assert (_covered_by_tiles(quad, height, width) & pixels).any()
    assert len(tile_corners(np.zeros((height, width), bool))) == 0


def test_a_masked_pass_shades_exactly_its_pixels_as_the_whole_pass_does(renderer):
    # The edge passes draw the mask's tiles alone (fsgl/passes/pixel_mask.py): every masked
    # pixel is shaded, as the unmasked pass shades it, and no other pixel is written.
    r, camera = renderer, renderer.scene.camera
    make_current(r.ctx)
    settings = RenderSettings(aa=1)
    lighting = PassPlan.of(settings).centre[0]
    structure = r.visibility_structure(settings.visibility)
    rows, columns = np.mgrid[:camera.height, :camera.width]
    pixels = ((rows * 5 + columns * 3) % 17 == 0) | ((rows == camera.height - 1) & (columns == camera.width - 1))
    gbuffer = r.gbuffer_pass.render(camera, lighting.jitter)
    mask = PixelMask.of(r.ctx, pixels)
    texture = r.ctx.texture((camera.width, camera.height), 4, dtype="f4")
    target = r.ctx.framebuffer([texture])
    try:
        images = []
        for used in (None, mask):
            target.clear(0.0, 0.0, 0.0, 0.0)
            r.lighting.render(gbuffer, camera, settings, lighting, structure, target, mask=used)
            images.append(np.frombuffer(texture.read(), np.float32).reshape(camera.height, camera.width, 4)[::-1])
    finally:
        for thing in (gbuffer, mask, target, texture):
            thing.release()
    whole, masked = images
    assert np.array_equal(masked[pixels], whole[pixels]) and (masked[pixels][:, 3] == 1.0).all()
    assert not masked[~pixels].any()


def test_interior_pixels_equal_aa1_and_edges_converge(renderer):
    centre = renderer.render("mis", 32, aa=1)
    default = renderer.render("mis", 32, aa=4)
    edges = _mask(renderer, 4)
    assert np.array_equal(default[~edges], centre[~edges])
    reference = renderer.render("reference", 512, pixel_filter="box", aa=1)
    assert relative_mse(default, reference, edges) < 0.6 * relative_mse(centre, reference, edges)


@pytest.mark.parametrize("aa", [0, 65, 2.0, True, "4"])
def test_aa_validation(renderer, aa):
    with pytest.raises(FsglError, match="--aa must be a whole number from 1 to 64"):
        renderer.render("mis", 4, aa=aa)


def test_an_edge_pixel_is_the_mean_of_what_its_positions_see_in_a_furnace(gl_ctx):
    """Under a constant sky a convex object's pixels are rho*L exactly with `brdf`, the sky's
    L: so with aa = 4 each pixel is exactly the mean over its four positions of rho*L where
    the object covers that position and L where not (the box filter, with its 1/4 weights)."""
    from conftest import flat_shaded
    from test_gl_render import furnace_scene
    import trimesh

    scene = furnace_scene(flat_shaded(trimesh.creation.icosphere(subdivisions=2)))
    renderer = Renderer(scene, gl_ctx)
    try:
        image = renderer.render("brdf", 8, aa=4)
        covered = np.stack([renderer.aovs(["object"], point=p)["object"] >= 0 for p in aa_positions(4)])
    finally:
        renderer.release()
    sky = np.array([1.0, 0.5, 2.0])
    expected = np.where(covered[..., None], sky * np.array([0.7, 0.5, 0.3]), sky).mean(axis=0)
    mixed = covered.any(axis=0) & ~covered.all(axis=0)
    assert mixed.sum() > 50  # the silhouette's pixels, whose positions disagree
    # A grazing sample at the very silhouette can graze the sphere itself (measured: 1 of
    # the ~60 mixed pixels); every other pixel is the box mean to the furnace's 1e-3.
    close = np.isclose(image, expected, rtol=1e-3).all(axis=2)
    assert close[mixed].mean() > 0.95, (int((~close[mixed]).sum()), int(mixed.sum()))
    assert close[~mixed].mean() > 0.999


# Shading detail (fsgl/edges.py): G-buffer reads of one flat, covered surface of one object,
# facing the camera, that the tests then vary at chosen pixels.
def flat_reads(height: int = 6, width: int = 8, alpha: float = 0.5) -> dict[str, np.ndarray]:
    reads = {name: np.zeros((height, width, 4), np.float32) for name in EDGE_TARGETS}
    reads["position"][..., 3] = 1.0                 # covered
    reads["normal"][..., 2], reads["normal"][..., 3] = 1.0, 3.0  # facing, at depth 3
    reads["geometric"][..., 2] = 1.0                # object 0
    reads["albedo"][...] = (0.5, 0.4, 0.3, 1.0)
    reads["material"][..., 1] = alpha               # metallic 0, this GGX alpha, diffuse
    return reads


def varied(reads: dict[str, np.ndarray], pixel: tuple[int, int], target: str, value) -> dict[str, np.ndarray]:
    out = {name: a.copy() for name, a in reads.items()}
    out[target][pixel] = value
    return out


@pytest.mark.parametrize("target, value", [
    ("albedo", (0.5, 0.4, 0.1, 1.0)),        # a texture's colour changes in one channel
    ("emission", (2.0, 0.0, 0.0, 0.0)),      # an emissive texel
    ("material", (0.9, 0.5, 0.0, 0.0)),      # metallic
    ("material", (0.0, 0.9, 0.0, 0.0)),      # roughness
])
def test_shading_that_varies_inside_a_pixel_makes_it_an_edge(target, value):
    first = flat_reads()
    edges = edge_mask([first, varied(first, (2, 3), target, value)])
    assert edges[2, 3]
    # A neighbour of the same object: both pixels of its centre samples' difference.
    neighbours = edge_mask([varied(first, (2, 3), target, value), varied(first, (2, 3), target, value)])
    assert neighbours[2, 3] and neighbours[1, 3] and neighbours[3, 3] and neighbours[2, 2] and neighbours[2, 4]
    assert neighbours.sum() == 5
    assert not edge_mask([first, varied(first, (2, 3), target, value)], shading=False).any()


def test_small_changes_and_other_objects_are_not_shading_edges():
    first = flat_reads()
    assert not edge_mask([first, varied(first, (2, 3), "albedo", (0.52, 0.41, 0.3, 1.0))]).any()  # 4%
    assert not edge_mask([first, varied(first, (2, 3), "albedo", (0.5, 0.4, 0.3, 1.0))]).any()
    # Two objects side by side with different colours: their boundary is geometry (the
    # positions that straddle it), not a shading edge between the neighbouring centres.
    two = {name: a.copy() for name, a in first.items()}
    two["geometric"][:, 4:, 3] = 1.0
    two["albedo"][:, 4:] = (0.1, 0.9, 0.1, 1.0)
    assert not edge_mask([two, two]).any()


def test_a_normal_maps_bump_is_an_edge_on_a_glossy_surface_only():
    bump = (np.sin(np.radians(8.0)), 0.0, np.cos(np.radians(8.0)), 3.0)  # 8 degrees: under EDGE_NORMAL_DEGREES
    glossy, rough = flat_reads(alpha=0.05), flat_reads(alpha=0.5)
    assert edge_mask([glossy, varied(glossy, (1, 1), "normal", bump)])[1, 1]
    assert not edge_mask([rough, varied(rough, (1, 1), "normal", bump)]).any()


def boundary_scene(up: tuple[float, float, float] = (0.1, 1.0, 0.0)) -> Scene:
    """A diffuse quad, straight ahead, whose texture changes colour sharply down a line that
    crosses a column of pixels off their centres (a row, with ``up`` along +x), under a
    constant white sky."""
    texture = np.zeros((4, 270, 3), np.uint8)  # ten texels a pixel: a sharp boundary
    texture[:, :100] = (240, 200, 60)
    texture[:, 100:] = (30, 60, 200)  # at u = 10/27
    quad = Mesh.create(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], np.float32),
                       np.array([[0, 1, 2], [0, 2, 3]], np.int32),
                       uvs=np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32))
    camera = Camera(eye=(0.5, 0.5, 1.2), target=(0.5, 0.5, 0.0), up=up, fov_y=40.0, width=40, height=40)
    return Scene(camera, Environment(constant=(1.0, 1.0, 1.0)),
                 (SceneObject(quad, material=Diffuse((1.0, 1.0, 1.0), Texture(texture)), name="quad"),))


def test_a_textures_colour_boundary_inside_a_surface_is_box_filtered(gl_ctx):
    """A diffuse quad under a constant sky is albedo x L at every sample (`brdf`), so a pixel
    the texture's colour boundary crosses is, with aa = 4, the mean over its positions of
    what they see -- not its centre's colour, as before the edge test looked at shading."""
    renderer = Renderer(boundary_scene(), gl_ctx)
    try:
        image = renderer.render("brdf", 8, aa=4)
        centre = renderer.render("brdf", 8, aa=1)
        positions = np.stack([renderer.aovs(["albedo"], jitters=(p,))["albedo"] for p in aa_positions(4)])
        covered = np.stack([renderer.aovs(["coverage"], jitters=(p,))["coverage"] for p in aa_positions(4)]).all(axis=0)
    finally:
        renderer.release()
    crossed = covered & (np.ptp(positions, axis=0).max(axis=-1) > 0.3)
    assert crossed.sum() >= 20  # the boundary's pixels, a column of them
    np.testing.assert_allclose(image[crossed], positions.mean(axis=0)[crossed], rtol=2e-3)
    assert (np.abs(centre[crossed] - positions.mean(axis=0)[crossed]).max(axis=-1) > 0.05).mean() > 0.5


def test_reference_integrates_every_pixels_box_by_default(gl_ctx):
    """`reference` moves each pass over the pixel (pixel_filter="box" unless told otherwise):
    a pixel the texture's boundary crosses is the mean of what its passes' positions see."""
    from fsgl.pass_plan import PassPlan, pass_jitter
    from fsgl.settings import RenderSettings

    renderer = Renderer(boundary_scene(), gl_ctx)
    try:
        reference = renderer.render("reference", 512)  # 8 passes
        assert np.array_equal(reference, renderer.render("reference", 512, pixel_filter="box"))
        scale = PassPlan.of(RenderSettings("reference", 512).checked()).footprint_scale  # 1/sqrt(8)
        positions, covered = [], []
        for jitter in (pass_jitter("box", i) for i in range(8)):
            gbuffer = renderer.gbuffer_pass.render(renderer.scene.camera, jitter, footprint_scale=scale)
            positions.append(gbuffer.read("albedo")[..., :3])
            covered.append(gbuffer.read("position")[..., 3] > 0)
            gbuffer.release()
        positions, covered = np.stack(positions), np.stack(covered).all(axis=0)
    finally:
        renderer.release()
    crossed = covered & (np.ptp(positions, axis=0).max(axis=-1) > 0.3)
    assert crossed.sum() >= 20
    np.testing.assert_allclose(reference[crossed], positions.mean(axis=0)[crossed], rtol=0.03)
    assert RenderSettings("reference").checked().pixel_filter == "box"
    assert RenderSettings("mis").checked().pixel_filter == "center"
