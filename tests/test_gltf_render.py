"""The glTF (and OBJ/MTL) material path end to end through the renderer: files written by
tests/gltf_files.py, read by fsgl.model, drawn by the G-buffer pass (texture decoding, sRGB,
uv orientation, the metallic-roughness channels, emission, normal maps) and lit.

The scene is the unit quad of gltf_files (z = 0, facing +z, glTF uv (0, 0) at its top-left
corner (0, 1, 0)) seen straight on, filling most of a small square image. What a pixel
should hold is worked out from the texture coordinate the file gives its point of the quad
(u = x, v = 1 - y: QUAD_UVS), read back from the `position` AOV, and from the images' bytes;
each scenario also writes /tmp/gltf_<name>.png to look at.

Textures are magnified (a texel covers several pixels) and filtered bilinearly, so values
are compared where a pixel's texel neighbourhood is uniform: a block image (``blocks``)
whose cells are several texels wide is flat away from the cells' borders (``inside``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fsgl.image_io import write_image
from fsgl.materials import Diffuse, Pbr
from fsgl.model import model_objects
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject
from fsgl.shared_constants import GGX_ALPHA_MIN
from gltf_files import QUAD_POSITIONS, QUAD_UVS, quad_gltf, quad_obj, quads_gltf

SIZE = 64
# Straight on at the quad's centre: it spans 0.5 / (1.6 tan 19 deg) = 91% of the frame.
CAMERA = Camera(eye=(0.5, 0.5, 1.6), target=(0.5, 0.5, 0.0), up=(0.0, 1.0, 0.0), fov_y=38.0,
                width=SIZE, height=SIZE)
BLACK, WHITE = Environment(constant=(0.0, 0.0, 0.0)), Environment(constant=(1.0, 1.0, 1.0))
TEXELS_PER_CELL = 4

# A 4x4 checkerboard of two sRGB colours whose linear values differ from their codes (so a
# missing or a double decoding shows), its top-left cell red: where uv (0, 0) lands.
CHECK_A, CHECK_B, CORNER = (230, 180, 40), (20, 90, 160), (255, 0, 0)
CHECKER_CELLS = np.array([[CHECK_A if (i + j) % 2 == 0 else CHECK_B for j in range(4)] for i in range(4)],
                         np.uint8)
CHECKER_CELLS[0, 0] = CORNER
# Metallic-roughness (B metallic, G roughness): left half a rough dielectric, right half a
# smoother metal; the factors multiply them.
MR_CELLS = np.array([[[0, 255, 0], [0, 64, 255]]], np.uint8)
METALLIC_FACTOR, ROUGHNESS_FACTOR = 0.9, 0.8
# Emission: black but one cell of a 4x4 grid (row 1, column 2), times the emissive factor.
PATCH_CELL, PATCH_CODE, EMISSIVE_FACTOR = (1, 2), (255, 128, 64), (1.0, 0.5, 0.25)
TILT_DEG = 30.0


def srgb_decode(codes: np.ndarray) -> np.ndarray:
    """8-bit sRGB codes to linear values (IEC 61966-2-1), as the G-buffer pass's sRGB
    textures decode them."""
    c = np.asarray(codes, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def blocks(cells: np.ndarray, texels: int = TEXELS_PER_CELL) -> np.ndarray:
    """An image of ``cells`` (rows, columns, channels), each cell ``texels`` texels square."""
    return np.ascontiguousarray(np.repeat(np.repeat(cells, texels, axis=0), texels, axis=1))


def constant_image(code: tuple[int, int, int]) -> np.ndarray:
    return np.full((2, 2, 3), code, np.uint8)


def encoded_normal(direction: tuple[float, float, float]) -> tuple[int, int, int]:
    """A tangent-space unit normal as a normal map's 8-bit codes (glTF: (n + 1) / 2)."""
    n = np.asarray(direction, np.float64) / np.linalg.norm(direction)
    return tuple(int(c) for c in np.round((n + 1.0) / 2.0 * 255.0))


def decoded_normal(code: tuple[int, int, int]) -> np.ndarray:
    """What the shader reads back from ``code`` (texel * 2 - 1), as a unit vector."""
    n = np.asarray(code, np.float64) / 255.0 * 2.0 - 1.0
    return n / np.linalg.norm(n)


def tilted(degrees: float, axis: int) -> tuple[float, float, float]:
    """The unit normal turned from +z by ``degrees`` toward +x (axis 0) or +y (axis 1)."""
    n = [0.0, 0.0, np.cos(np.radians(degrees))]
    n[axis] = np.sin(np.radians(degrees))
    return tuple(n)


def quad_scene(folder: Path, material: dict, images: list[np.ndarray], environment: Environment) -> Scene:
    """The quad of glTF ``material`` (its textures' index i is images[i]) seen by CAMERA."""
    objects = model_objects(quad_gltf(folder / "quad.gltf", material, images))
    return Scene(CAMERA, environment, objects)


def pbr(**fields: object) -> dict:
    """A glTF material: metallic 0, roughness 1 unless ``fields`` (pbrMetallicRoughness's
    keys, or the material's own: normalTexture, emissive*) say otherwise."""
    own = {key: fields.pop(key) for key in list(fields) if key.startswith(("normal", "emissive"))}
    return {"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 1.0, **fields}, **own}


def pixel_uvs(renderer: Renderer) -> tuple[np.ndarray, np.ndarray]:
    """The texture coordinate the file gives each pixel's point of the quad, (H, W, 2), and
    where the quad covers the pixel: the quad's uv is affine in (x, y) (QUAD_UVS)."""
    aovs = renderer.aovs(["position", "object"])
    xy1 = np.concatenate([aovs["position"][..., :2].astype(np.float64), np.ones((SIZE, SIZE, 1))], axis=-1)
    # Solve QUAD_UVS = [x, y, 1] @ A for the affine map (exact: the quad is a rectangle).
    affine, *_ = np.linalg.lstsq(np.c_[QUAD_POSITIONS[:, :2], np.ones(4)], QUAD_UVS, rcond=None)
    return xy1 @ affine, aovs["object"] == 0


def inside(uv: np.ndarray, shape: tuple[int, int], texels: int = TEXELS_PER_CELL,
           margin: float = 0.75) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For a block image of ``shape`` (rows, columns) cells of ``texels`` texels: each uv's
    cell (row, column) and whether filtering sees that cell alone there: uv at least half a
    texel (bilinear) and ``margin`` pixels (the pixel's own footprint) from its borders."""
    cells = np.array(shape[::-1], np.float64)  # (columns, rows): along u, v
    texels_per_pixel = cells * texels / (SIZE * 0.9)  # the quad spans ~90% of the image
    edge = (0.5 + margin * texels_per_pixel) / texels  # in cells, along u and v
    at = uv * cells
    index = np.floor(at).astype(int)
    clear = ((at - index > edge) & (index + 1 - at > edge) & (index >= 0) & (index < cells)).all(axis=-1)
    index = np.clip(index, 0, cells.astype(int) - 1)
    return index[..., 1], index[..., 0], clear


def gbuffer_target(renderer: Renderer, name: str) -> np.ndarray:
    gbuffer = renderer.gbuffer()
    try:
        return gbuffer.read(name)
    finally:
        gbuffer.release()


def save(name: str, image: np.ndarray) -> None:
    """/tmp/gltf_<name>.png, to look at."""
    write_image(Path(f"/tmp/gltf_{name}.png"), np.asarray(image, np.float32))


@pytest.fixture
def renderer_of(gl_ctx):
    """renderer_of(scene): a Renderer on the shared context, released after the test."""
    made: list[Renderer] = []

    def make(scene: Scene) -> Renderer:
        made.append(Renderer(scene, gl_ctx))
        return made[-1]

    yield make
    for renderer in made:
        renderer.release()


def checked_albedo(renderer: Renderer, cells: np.ndarray, name: str, factor: tuple[float, float, float]) -> None:
    """The albedo AOV holds ``factor`` x each cell's sRGB-decoded colour wherever filtering
    sees that cell alone (every cell seen), and cells[0, 0] (uv (0, 0)) is the image's top-left."""
    albedo = renderer.aovs(["albedo"])["albedo"].astype(np.float64)
    save(name, albedo)
    uv, covered = pixel_uvs(renderer)
    row, col, clear = inside(uv, cells.shape[:2])
    clear &= covered
    expected = np.asarray(factor) * srgb_decode(cells)[row, col]
    error = np.abs(albedo - expected).max(axis=-1)
    assert error[clear].max() < 1e-2, f"albedo off by {error[clear].max():.4f}"
    seen = np.zeros(cells.shape[:2], bool)
    seen[row[clear], col[clear]] = True
    assert seen.all()
    # The corner's colour in the image itself: its top-left quarter, nowhere else.
    corner = np.abs(albedo - np.asarray(factor) * srgb_decode(cells[0, 0])).max(axis=-1) < 1e-2
    ys, xs = np.nonzero(corner)
    assert corner.sum() > 20 and ys.max() < SIZE // 2 and xs.max() < SIZE // 2


# -- program variants ---------------------------------------------------------------------

def test_each_object_is_drawn_by_the_variant_that_reads_its_own_textures(tmp_path, renderer_of):
    """The G-buffer pass compiles a program per set of texture slots (MATERIAL_TEXTURES):
    a quad with a base colour texture is drawn by one that reads that slot alone, a quad
    without textures by one that reads none (the lookup compiled out, not skipped by a
    uniform, which llvmpipe would run anyway), and the untextured quad's albedo is its
    factor exactly, as the white texture that stood in for the slot gave it."""
    factor = (0.25, 0.5, 0.75)
    objects = model_objects(quads_gltf(tmp_path / "quads.gltf", [
        pbr(baseColorTexture={"index": 0}), pbr(baseColorFactor=[*factor, 1.0])], [blocks(CHECKER_CELLS)]))
    (plain,) = [obj for obj in objects if obj.material.base_color_texture is None]
    gbuffer_pass = renderer_of(Scene(CAMERA, WHITE, objects)).gbuffer_pass
    colour_slot = 1 << 0  # TEXTURE_SLOTS: colour, metallic_roughness, normal, emission
    assert gbuffer_pass.variants == [0 if obj is plain else colour_slot for obj in objects]
    programs = {variant: vao.program for variant, vao in gbuffer_pass.vaos.items()}
    assert "material_color_texture" in programs[colour_slot] and "material_color_texture" not in programs[0]
    assert "material_emission_texture" not in programs[colour_slot]
    alone = renderer_of(Scene(CAMERA, WHITE, (plain,)))
    albedo = alone.aovs(["albedo"])["albedo"]
    covered = alone.aovs(["object"])["object"] == 0
    assert covered.mean() > 0.5
    np.testing.assert_array_equal(albedo[covered], np.broadcast_to(np.float32(factor), albedo[covered].shape))


# -- base colour --------------------------------------------------------------------------

def test_base_colour_texture_reaches_the_albedo_decoded_from_srgb_and_upright(tmp_path, renderer_of):
    """baseColorFactor x the sRGB-decoded texture (the factor as trimesh keeps it: 8 bits)."""
    factor = (1.0, 0.5, 0.8)
    material = pbr(baseColorFactor=[*factor, 1.0], baseColorTexture={"index": 0})
    scene = quad_scene(tmp_path, material, [blocks(CHECKER_CELLS)], WHITE)
    checked_albedo(renderer_of(scene), CHECKER_CELLS, "base_colour", factor)


def test_obj_map_kd_reaches_the_albedo_decoded_from_srgb_and_upright(tmp_path, renderer_of):
    """Kd x the sRGB-decoded map_Kd. OBJ's vt has v up from the image's bottom: fsgl flips
    it, so the image stands upright here too."""
    path = quad_obj(tmp_path, "newmtl m\nKd 0.9 1 0.7\nmap_Kd tex.png\n", blocks(CHECKER_CELLS))
    objects = model_objects(path)
    assert isinstance(objects[0].material, Diffuse) and objects[0].material.albedo_texture is not None
    checked_albedo(renderer_of(Scene(CAMERA, WHITE, objects)), CHECKER_CELLS, "obj_map_kd", (0.9, 1.0, 0.7))


# -- metallic-roughness --------------------------------------------------------------------

def test_metallic_roughness_texture_reaches_the_material_target(tmp_path, renderer_of):
    """The material target's x is metallicFactor * B, y the GGX alpha (roughnessFactor * G)²,
    z the pbr kind, per half of the quad."""
    material = pbr(metallicFactor=METALLIC_FACTOR, roughnessFactor=ROUGHNESS_FACTOR,
                   metallicRoughnessTexture={"index": 0})
    scene = quad_scene(tmp_path, material, [blocks(MR_CELLS, 8)], WHITE)
    (obj,) = scene.objects
    assert isinstance(obj.material, Pbr) and obj.material.metallic_roughness_texture is not None
    renderer = renderer_of(scene)
    target = gbuffer_target(renderer, "material").astype(np.float64)
    uv, covered = pixel_uvs(renderer)
    _, col, clear = inside(uv, MR_CELLS.shape[:2], texels=8)
    clear &= covered
    metallic = METALLIC_FACTOR * MR_CELLS[0, :, 2] / 255.0
    alpha = np.maximum(GGX_ALPHA_MIN, (ROUGHNESS_FACTOR * MR_CELLS[0, :, 1] / 255.0) ** 2)
    save("metallic_roughness", target[..., :3] / [1.0, 1.0, float(Pbr().gpu().kind)])
    for half in (0, 1):
        here = clear & (col == half)
        assert here.sum() > 200
        np.testing.assert_allclose(target[here, 0], metallic[half], atol=1e-2)
        np.testing.assert_allclose(target[here, 1], alpha[half], atol=1e-2)
    np.testing.assert_array_equal(target[covered, 2], Pbr().gpu().kind)


# -- emission ------------------------------------------------------------------------------

@pytest.mark.filterwarnings("ignore:environment.constant. the environment is black")
def test_emissive_patch_is_the_only_light_under_a_black_sky(tmp_path, renderer_of):
    """Under a black environment a pixel is its emission: emissiveFactor x the sRGB-decoded
    patch inside it, 0 on the rest of the quad and the background."""
    cells = np.zeros((4, 4, 3), np.uint8)
    cells[PATCH_CELL] = PATCH_CODE
    material = pbr(baseColorFactor=[0.8, 0.8, 0.8, 1.0], emissiveTexture={"index": 0},
                   emissiveFactor=list(EMISSIVE_FACTOR))
    scene = quad_scene(tmp_path, material, [blocks(cells)], BLACK)
    renderer = renderer_of(scene)
    image = renderer.render("reference", spp=64, pixel_filter="center", aa=1).astype(np.float64)
    uv, covered = pixel_uvs(renderer)
    save("emission", image)
    row, col, clear = inside(uv, cells.shape[:2])
    patch = clear & covered & (row == PATCH_CELL[0]) & (col == PATCH_CELL[1])
    expected = np.asarray(EMISSIVE_FACTOR) * srgb_decode(PATCH_CODE)
    assert patch.sum() > 30
    np.testing.assert_allclose(image[patch], np.broadcast_to(expected, image[patch].shape), atol=1e-2)
    # Away from the patch (filtering blends a texel's width around it): nothing.
    near = np.abs(uv - (np.array(PATCH_CELL[::-1]) + 0.5) / 4).max(axis=-1) < 0.125 + 1.5 / 16
    assert (image[~near] == 0.0).all()


# -- normal map ----------------------------------------------------------------------------

def about_centre(linear: np.ndarray) -> np.ndarray:
    """The 4x4 object matrix applying the 3x3 ``linear`` about the quad's centre, which
    keeps it in CAMERA's view."""
    centre = np.array([0.5, 0.5, 0.0])
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = linear, centre - linear @ centre
    return matrix


# Placements keeping the quad facing +z: a quarter turn about z (+u becomes +y, the image's
# top -x) and a mirror in x (+u becomes -x, the top stays +y: the tangents' w flips).
PLACEMENTS = {"as written": np.eye(3), "turned": np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]),
              "mirrored": np.diag([-1.0, 1.0, 1.0])}


def mapped_normals(folder: Path, renderer_of, code: tuple[int, int, int], linear: np.ndarray,
                   name: str) -> tuple[np.ndarray, np.ndarray]:
    """The `normal` AOV on the quad (placed by ``linear`` about its centre) under a constant
    normal map ``code``, one row per covered pixel, and the normal glTF's tangent frame
    gives: T the world direction of +u, B of the image's top (-v), N the face's, +z."""
    scene = quad_scene(folder, pbr(normalTexture={"index": 0}), [constant_image(code)], WHITE)
    scene = Scene(scene.camera, scene.environment,
                  tuple(SceneObject(o.mesh, about_centre(linear), o.albedo, o.name, o.source, o.material)
                        for o in scene.objects))
    renderer = renderer_of(scene)
    normal = renderer.aovs(["normal"])["normal"].astype(np.float64)
    save(name, normal * 0.5 + 0.5)
    _, covered = pixel_uvs(renderer)
    m = decoded_normal(code)
    expected = m[0] * (linear @ [1.0, 0.0, 0.0]) + m[1] * (linear @ [0.0, 1.0, 0.0]) + m[2] * np.array([0, 0, 1.0])
    return normal[covered], expected / np.linalg.norm(expected)


def angles_deg(normals: np.ndarray, direction: np.ndarray) -> np.ndarray:
    cosines = normals @ direction / np.linalg.norm(normals, axis=1) / np.linalg.norm(direction)
    return np.degrees(np.arccos(np.clip(cosines, -1.0, 1.0)))


@pytest.mark.parametrize("axis, world", [(0, (1.0, 0.0, 0.0)), (1, (0.0, 1.0, 0.0))], ids=["red +u", "green up"])
def test_normal_map_tilts_the_normal_toward_its_tangent_axis(tmp_path, renderer_of, axis, world):
    """A constant map tilted TILT_DEG toward +x (red) turns the normal toward increasing u
    (+x on the quad); toward +y (green) toward the image's top (+y): glTF's green up."""
    code = encoded_normal(tilted(TILT_DEG, axis))
    normals, expected = mapped_normals(tmp_path, renderer_of, code, PLACEMENTS["as written"], f"normal_{'xy'[axis]}")
    assert len(normals) > 0.7 * SIZE * SIZE
    assert angles_deg(normals, expected).max() < 2.0
    # By the encoded angle, from +z toward the world axis.
    assert (np.abs(90.0 - angles_deg(normals, np.asarray(world)) - TILT_DEG) < 2.0).all()


@pytest.mark.parametrize("placement", ["turned", "mirrored"])
def test_a_placed_quads_normal_map_turns_with_it(tmp_path, renderer_of, placement):
    """The object matrix moves the tangent frame: a map tilted toward +u and the image's top
    tilts the normal toward where they went (a mirror flips the bitangent's handedness)."""
    linear = PLACEMENTS[placement]
    code = encoded_normal((0.4, 0.25, 0.88))
    normals, expected = mapped_normals(tmp_path, renderer_of, code, linear, f"normal_{placement}")
    assert len(normals) > 0.7 * SIZE * SIZE
    assert angles_deg(normals, expected).max() < 2.0


def test_a_normal_map_never_makes_a_black_pixel_in_a_white_furnace(tmp_path, renderer_of):
    """Random tangent-space normals, some grazing and some pointing into the surface: the
    shading normal stays in the geometric one's hemisphere, so every pixel of a white
    dielectric sees at least about half the sky."""
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(8, 8, 3))
    directions[..., 2] = np.abs(directions[..., 2]) * np.where(rng.random((8, 8)) < 0.2, -1.0, 1.0)
    directions[0, :4] = [(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0)]  # at the horizon
    codes = np.array([[encoded_normal(d) for d in row] for row in directions], np.uint8)
    material = pbr(baseColorFactor=[1.0, 1.0, 1.0, 1.0], normalTexture={"index": 0})
    renderer = renderer_of(quad_scene(tmp_path, material, [blocks(codes, 2)], WHITE))
    image = renderer.render("reference", spp=64, pixel_filter="center", aa=1)
    save("normal_furnace", image)
    _, covered = pixel_uvs(renderer)
    assert covered.sum() > 0.7 * SIZE * SIZE
    assert image[covered].min() > 0.1


def test_a_textured_dielectric_reflects_at_most_the_white_furnace(tmp_path, renderer_of):
    """Under a constant sky of 1 with nothing to shadow it, glTF's metallic-0 BRDF (base
    colour ≤ 1) reflects at most 1 everywhere, textures and normal map included; its white
    cell, rough and unmapped, close to 1 (a single-scattering GGX layer loses a little)."""
    white_checker = CHECKER_CELLS.copy()
    white_checker[0, 0] = 255  # base colour 1 reflects the most
    # Quadrants (2x2 checker cells each): flat (the white cell), tilted 40 deg, -20 deg, 70 deg.
    normal = [[encoded_normal((0.0, 0.0, 1.0)), encoded_normal(tilted(40.0, 0))],
              [encoded_normal(tilted(-20.0, 1)), encoded_normal(tilted(70.0, 1))]]
    rough_and_smooth = np.array([[[0, 255, 0], [0, 20, 0]]], np.uint8)  # roughness 1 | 0.08
    material = pbr(baseColorTexture={"index": 0}, metallicRoughnessTexture={"index": 1}, normalTexture={"index": 2})
    images = [blocks(white_checker), blocks(rough_and_smooth, 8), blocks(np.array(normal, np.uint8), 8)]
    renderer = renderer_of(quad_scene(tmp_path, material, images, WHITE))
    image = renderer.render("reference", spp=256, pixel_filter="center", aa=1).astype(np.float64)
    save("furnace", image)
    uv, covered = pixel_uvs(renderer)
    row, col, clear = inside(uv, white_checker.shape[:2])
    assert covered.sum() > 0.7 * SIZE * SIZE
    # 256 samples: a pixel's mean is within a few per cent of its expectation.
    assert image[covered].max() <= 1.03
    white = image[clear & covered & (row == 0) & (col == 0)]
    assert len(white) > 30 and white.min() > 0.85


# -- float and 16-bit textures ---------------------------------------------------------------

def quad_with(material) -> Scene:
    from fsgl.mesh import Mesh

    quad = Mesh.create(QUAD_POSITIONS.astype(np.float64), np.array([[0, 1, 2], [0, 2, 3]]),
                       uvs=QUAD_UVS.astype(np.float64), source="quad")
    return Scene(CAMERA, WHITE, (SceneObject(quad, material=material),))


def covered_pixels(renderer: Renderer, image: np.ndarray) -> np.ndarray:
    return image[renderer.aovs(["object"])["object"] == 0]


def test_an_exr_albedo_of_a_quarter_renders_a_quarter_in_the_furnace(tmp_path, renderer_of):
    """A float texture is linear (an EXR is by definition): not sRGB-decoded, not cut to 8 bits."""
    from fsgl.materials.textures import read_texture

    write_image(tmp_path / "quarter.exr", np.full((4, 4, 3), 0.25, np.float32))
    material = Diffuse((1.0, 1.0, 1.0), read_texture(tmp_path / "quarter.exr"))
    renderer = renderer_of(quad_with(material))
    pixels = covered_pixels(renderer, renderer.render("brdf", 4, aa=1))
    assert len(pixels) > 1000
    np.testing.assert_allclose(pixels, 0.25, rtol=1e-6)  # radiance = albedo x L, exactly


@pytest.mark.filterwarnings("ignore:environment.constant. the environment is black")
def test_an_emissive_exr_of_8_renders_8_under_a_black_sky(tmp_path, renderer_of):
    from fsgl.materials import Texture

    material = Pbr(base_color=(0.0, 0.0, 0.0), emissive=(1.0, 1.0, 1.0),
                   emissive_texture=Texture(np.full((4, 4, 3), 8.0, np.float32)))
    scene = quad_with(material)
    renderer = renderer_of(Scene(scene.camera, Environment(constant=(0.0, 0.0, 0.0)), scene.objects))
    np.testing.assert_array_equal(covered_pixels(renderer, renderer.render("brdf", 4, aa=1)), 8.0)


def test_a_16_bit_colour_texture_keeps_its_precision(renderer_of):
    """A dark 16-bit value, sRGB-decoded at its precision (RGBA16F): 8 bits would be 2.7% off."""
    from fsgl.materials import Texture

    code = 1000  # of 65535: sRGB 0.01526, linear 0.00118; 8 bits: 4/255, linear 0.00121
    expected = (code / 65535) / 12.92
    renderer = renderer_of(quad_with(Diffuse((1.0, 1.0, 1.0), Texture(np.full((4, 4, 3), code, np.uint16)))))
    pixels = covered_pixels(renderer, renderer.render("brdf", 4, aa=1))
    assert np.abs(pixels / expected - 1).max() < 2e-3
    assert abs(round(code / 65535 * 255) / 255 / 12.92 / expected - 1) > 0.02  # what 8 bits gave


# -- extensions and sidedness ----------------------------------------------------------------

def test_required_extensions_fsgl_does_not_read_are_refused_and_used_ones_named(tmp_path):
    from fsgl.errors import FsglError

    path = quad_gltf(tmp_path / "q.gltf", pbr())
    header = json.loads(path.read_text())
    path.write_text(json.dumps({**header, "extensionsUsed": ["KHR_materials_clearcoat", "KHR_materials_emissive_strength"],
                                "extensionsRequired": ["KHR_texture_basisu"]}))
    with pytest.raises(FsglError, match=r"requires KHR_texture_basisu, which fsgl does not read") as caught:
        model_objects(path)
    assert "\n" not in str(caught.value)
    path.write_text(json.dumps({**header, "extensionsUsed": ["KHR_materials_clearcoat",
                                                             "KHR_materials_emissive_strength"]}))
    with pytest.warns(UserWarning, match=r"uses KHR_materials_clearcoat, which fsgl does not read"):
        model_objects(path)


def test_emissive_strength_multiplies_the_emissive_factor(tmp_path):
    material = {**pbr(), "emissiveFactor": [1.0, 0.5, 0.25],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 6.0}}}
    (obj,) = model_objects(quad_gltf(tmp_path / "bright.gltf", material))
    assert obj.material.emissive == (6.0, 3.0, 1.5)


def test_unnamed_materials_are_refined_by_what_they_hold(tmp_path):
    """Two unnamed materials (trimesh's own exports name none, nor do many tools): each
    quad's glTF-only values -- emissive strength, doubleSided -- reach its own material,
    matched by factors and textures since no name can tell them apart."""
    strong = {**pbr(), "emissiveFactor": [1.0, 0.5, 0.25], "doubleSided": True,
              "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 6.0}}}
    weak = {**pbr(), "emissiveFactor": [0.2, 0.2, 0.2],
            "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}}}
    path = quads_gltf(tmp_path / "two.gltf", [strong, weak])
    header = json.loads(path.read_text())
    header["extensionsUsed"] = ["KHR_materials_emissive_strength"]
    path.write_text(json.dumps(header))
    by_name = {obj.name: obj for obj in model_objects(path)}
    assert by_name["quad0"].material.emissive == (6.0, 3.0, 1.5) and by_name["quad0"].double_sided
    assert by_name["quad1"].material.emissive == pytest.approx((0.4, 0.4, 0.4)) and not by_name["quad1"].double_sided


@pytest.mark.parametrize("double_sided", [True, False])
def test_a_single_sided_material_is_culled_from_behind_for_the_camera(tmp_path, renderer_of, double_sided):
    (obj,) = model_objects(quad_gltf(tmp_path / "q.gltf", {**pbr(), "doubleSided": double_sided}))
    assert obj.double_sided is double_sided
    behind = Camera(eye=(0.5, 0.5, -1.6), target=(0.5, 0.5, 0.0), fov_y=38.0, width=SIZE, height=SIZE)
    front = renderer_of(Scene(CAMERA, WHITE, (obj,))).aovs(["object"])["object"]
    back = renderer_of(Scene(behind, WHITE, (obj,))).aovs(["object"])["object"]
    assert (front == 0).sum() > 1000  # seen from the front either way
    assert bool((back == 0).sum() > 1000) == double_sided


def test_a_texture_transform_moves_the_lookup_as_khr_texture_transform_says(tmp_path, renderer_of):
    """offset (0.5, 0.25) on the 4x4 checker, repeating: uv (u, v) reads (u + 0.5, v + 0.25),
    two cells right and one down; --save-scene keeps the transform."""
    from fsgl.scene_writer import save_scene

    transform = {"KHR_texture_transform": {"offset": [0.5, 0.25]}}
    material = pbr(baseColorTexture={"index": 0, "extensions": transform})
    cells = CHECKER_CELLS.copy()
    cells[0, 0], cells[1, 2] = CHECK_A, CORNER  # the one red cell where the quad's uv (0, 0) now reads
    scene = quad_scene(tmp_path, material, [blocks(cells)], WHITE)
    assert scene.objects[0].material.base_color_texture.transform == (0.5, 0.25, 0.0, 1.0, 1.0)
    checked_albedo(renderer_of(scene), np.roll(cells, (-1, -2), axis=(0, 1)), "texture_transform", (1, 1, 1))
    save_scene(scene, tmp_path / "saved.toml")
    from fsgl.model import load_scene

    (obj,) = load_scene(tmp_path / "saved.toml").objects
    assert obj.material.base_color_texture.transform == (0.5, 0.25, 0.0, 1.0, 1.0)


def test_the_transform_matrix_is_translation_rotation_scale():
    from fsgl.materials import Texture

    texture = Texture(np.zeros((1, 1, 3), np.uint8), transform=(0.1, 0.2, np.pi / 2, 2.0, 3.0))
    u, v, _ = texture.uv_matrix() @ np.array([1.0, 0.0, 1.0])
    # S: (2, 0); R(90 deg) = [[0, 1], [-1, 0]]: (0, -2); T: (0.1, -1.8).
    assert np.allclose((u, v), (0.1, -1.8))


@pytest.mark.filterwarnings("ignore:environment.constant. the environment is black")
def test_an_unlit_material_shows_its_colour_and_reflects_nothing(tmp_path, renderer_of):
    """KHR_materials_unlit under a black sky and under a white one: the base colour x its
    texture (sRGB-decoded), whatever the light."""
    from fsgl.materials import Unlit

    material = {**pbr(baseColorFactor=[0.8, 0.6, 1.0, 1.0], baseColorTexture={"index": 0}),
                "extensions": {"KHR_materials_unlit": {}}}
    scene = quad_scene(tmp_path, material, [constant_image(CHECK_A)], WHITE)
    (obj,) = scene.objects
    assert isinstance(obj.material, Unlit)
    expected = np.array([0.8, 0.6, 1.0]) * srgb_decode(np.array(CHECK_A))
    for sky in (WHITE, BLACK):
        renderer = renderer_of(Scene(CAMERA, sky, scene.objects))
        image, aovs = renderer.render_with_aovs(["object"], "fs-product", 8, aa=1)
        seen = image[aovs["object"] == 0]
        assert len(seen) > 1000
        np.testing.assert_allclose(seen, np.broadcast_to(expected, seen.shape), rtol=2e-2)  # the driver's sRGB table
