"""Bad input and broken environments: one-line errors, announced repairs, nothing lost.

One test (or one parameter) per item of docs/guide/checks.md, "What fsgl checks and repairs". Renders
are 32x24 on the session's headless context; the CLI runs in-process where it can.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import OpenImageIO as oiio
import pytest
import trimesh

import fsgl.renderer as renderer_module
from fsgl.cli import main
from fsgl.envmap import MAX_RADIANCE, EnvironmentMap, MapLimits, read_radiance, validate_radiance
from fsgl.errors import FsglError
from fsgl.geometry import SceneGeometry
from fsgl.gl import ShaderLoader
from fsgl.gl.context import check_version, create_headless_context
from fsgl.image_io import write_image
from fsgl.mesh import Mesh, from_trimesh_geometry, load_mesh
from fsgl.passes.gbuffer import FACE_NORMAL_BYTES
from fsgl.passes.lighting import EnvironmentTextures
from fsgl.renderer import Renderer
from fsgl.sampling import SAMPLERS
from fsgl.scene import Camera, Environment, Scene, SceneObject, load_scene
from fsgl.visibility import bvh as bvh_module
from fsgl.visibility.bvh import TRIANGLE_BYTES as BVH_TRIANGLE_BYTES, build_bvh
from fsgl.visibility.voxel import TRIANGLE_BYTES as VOXEL_TRIANGLE_BYTES, VoxelGrid

from conftest import open_terminal, read_terminal

SMALL = ["--width", "32", "--height", "24", "--quiet"]
CAMERA = Camera(eye=(0.4, 1.2, 3.0), target=(0.0, 0.0, 0.0), fov_y=40.0, width=32, height=24)
# Every sampler with the same M and grid in every test, so each shader compiles once.
GRID = (8, 16)
SPP = {name: 128 if name == "reference" else 8 for name in SAMPLERS}  # reference: 2 passes


# -- helpers ------------------------------------------------------------------------------------
def write_oiio(path: Path, pixels: np.ndarray, fmt: str = "float", tiles: int = 0,
               compression: str | None = None, chromaticities: tuple[float, ...] | None = None) -> Path:
    """Any channel count, pixel type, layout and primaries (write_image writes RGB only);
    ``chromaticities`` of any length, as a float[n] attribute."""
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    if chromaticities is not None:
        spec.attribute("chromaticities", oiio.TypeDesc(f"float[{len(chromaticities)}]"), tuple(chromaticities))
    if tiles:
        spec.tile_width = spec.tile_height = tiles
    if compression:
        spec.attribute("compression", compression)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(pixels), oiio.geterror()
    out.close()
    return path


def sky(h: int = 16, w: int = 32) -> np.ndarray:
    rows = np.linspace(2.0, 0.5, h, dtype=np.float32)[:, None, None]
    return np.broadcast_to(rows * np.array([0.6, 0.8, 1.0], np.float32), (h, w, 3)).copy()


def load_map(path: Path) -> np.ndarray:
    return EnvironmentMap.load(Environment(path=path)).radiance


def one_line(message: str) -> None:
    assert message and "\n" not in message and "Traceback" not in message


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """(exit status, stderr) of an in-process `fsgl ...`; argparse errors exit via SystemExit."""
    try:
        code = main(list(args))
    except SystemExit as exc:
        code = int(exc.code or 0)
    err = capsys.readouterr().err
    return code, err


def scene_of(mesh: trimesh.Trimesh | Mesh, env: Environment | None = None) -> Scene:
    mesh = mesh if isinstance(mesh, Mesh) else from_trimesh_geometry(mesh)
    return Scene(CAMERA, env or Environment(constant=(1.0, 0.9, 0.8)), (SceneObject(mesh, name="m"),))


def render(ctx: moderngl.Context, scene: Scene, sampler: str = "brdf", spp: int = 4) -> np.ndarray:
    renderer = Renderer(scene, ctx)
    try:
        return renderer.render(sampler, spp, seed=1)
    finally:
        renderer.release()


class LimitedContext:
    """The real context, reporting other driver limits (``ctx.info`` overrides)."""

    def __init__(self, ctx: moderngl.Context, **limits: Any) -> None:
        self._ctx, self.info = ctx, {**ctx.info, **limits}

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ctx, name)


# -- environment maps -----------------------------------------------------------------------
@pytest.mark.parametrize("suffix, tiles", [(".exr", 0), (".exr", 8), (".hdr", 0)])
def test_truncated_maps_are_errors(tmp_path, suffix, tiles):
    whole = tmp_path / f"whole{suffix}"
    if suffix == ".hdr":
        write_image(whole, sky(64, 128) * 10)
    else:
        write_oiio(whole, sky(64, 128) * 10, tiles=tiles, compression="zip")
    data = whole.read_bytes()
    for fraction in (0.3, 0.9):
        cut = tmp_path / f"cut{suffix}"
        cut.write_bytes(data[:int(len(data) * fraction)])
        with pytest.raises(FsglError, match="truncated or corrupt") as info:
            load_map(cut)
        one_line(str(info.value))


def test_corrupt_maps_are_errors(tmp_path):
    path = write_oiio(tmp_path / "m.exr", sky(), compression="none")
    data = bytearray(path.read_bytes())
    header = tmp_path / "header.exr"
    header.write_bytes(b"v/1\x01" + bytes(64) + data[68:])  # magic number kept, header zeroed
    with pytest.raises(FsglError, match="cannot read image"):
        load_map(header)
    # Uncompressed pixels have no checksum: garbage reads as (huge) numbers, refused by range.
    data[-256:] = b"\x7b" * 256  # inside the last scanline's 384 bytes; float32 0x7b7b7b7b = 1.3e36
    garbage = tmp_path / "garbage.exr"
    garbage.write_bytes(bytes(data))
    with pytest.raises(FsglError, match=r"radiance reaches 1\.31e\+36.*corrupt"):
        load_map(garbage)


@pytest.mark.parametrize("name, content, message", [
    ("missing.exr", None, "image file not found"),
    ("text.exr", b"not an image at all\n", "cannot read image"),
    ("empty.hdr", b"", "cannot read image"),
    ("folder.exr", "folder", "image file not found"),
])
def test_unreadable_maps_are_errors(tmp_path, name, content, message):
    path = tmp_path / name
    if content == "folder":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    with pytest.raises(FsglError, match=message) as info:
        load_map(path)
    one_line(str(info.value))


def test_display_referred_images_are_not_radiance(tmp_path):
    png = tmp_path / "photo.png"
    write_image(png, sky() / 2)
    with pytest.raises(FsglError, match="display values, not radiance; use an .exr or .hdr"):
        load_map(png)


@pytest.mark.parametrize("shape", [(16, 16), (16, 33), (1, 2)])
def test_wrong_aspect_ratio_is_an_error(tmp_path, shape):
    path = write_oiio(tmp_path / "m.exr", np.ones(shape + (3,), np.float32))
    with pytest.raises(FsglError, match="twice as wide|at least 2x2") as info:
        load_map(path)
    one_line(str(info.value))


@pytest.mark.parametrize("channels", [1, 2, 4, 5])
def test_gray_and_alpha_channels(tmp_path, channels):
    pixels = np.random.default_rng(channels).random((8, 16, channels)).astype(np.float32)
    radiance = load_map(write_oiio(tmp_path / "m.exr", pixels, fmt="half"))
    expected = pixels[..., :1].repeat(3, axis=2) if channels <= 2 else pixels[..., :3]
    assert radiance.shape == (8, 16, 3)
    np.testing.assert_allclose(radiance, expected, rtol=1e-3)  # half precision


def test_nan_inf_and_negative_texels_are_repaired_with_warnings(tmp_path):
    pixels = sky()
    pixels[0, 0] = np.nan
    pixels[1, 2, 1] = np.inf
    pixels[2, 3, 0] = -np.inf
    pixels[3, 4:7, 2] = -0.25
    path = write_oiio(tmp_path / "m.exr", pixels)
    with pytest.warns(UserWarning) as record:
        radiance = load_map(path)
    messages = [str(w.message) for w in record]
    assert any("3 texels are NaN or Inf; set to 0" in m for m in messages), messages
    assert any("3 texels are negative; clamped to 0 (most negative -0.25)" in m for m in messages), messages
    assert np.isfinite(radiance).all() and radiance.min() == 0.0
    assert radiance[0, 0].tolist() == [0, 0, 0] and radiance[3, 5, 2] == 0


def test_radiance_beyond_the_limit_and_bad_scales_are_errors():
    with pytest.raises(FsglError, match="after scale 1e\\+30"):
        validate_radiance(np.ones((2, 4, 3)), "m.exr", scale=1e30)
    with pytest.raises(FsglError, match="more than the 1e\\+18"):
        validate_radiance(np.full((2, 4, 3), 10 * MAX_RADIANCE), "m.exr")
    with pytest.raises(FsglError, match="constant must be three finite numbers >= 0"):
        Environment(constant=(1.0, float("nan"), 1.0))


def test_black_map_warns_and_renders_zero_for_every_sampler(tmp_path, gl_ctx):
    path = write_oiio(tmp_path / "black.exr", np.zeros((16, 32, 3), np.float32))
    scene = scene_of(trimesh.creation.icosphere(subdivisions=1), Environment(path=path))
    with pytest.warns(UserWarning, match="black.exr: the environment is black"):
        renderer = Renderer(scene, gl_ctx)
    try:
        for sampler in SAMPLERS:  # b = 0 everywhere: black, never NaN (docs/conventions.md 6)
            image = renderer.render(sampler, SPP[sampler], grid=GRID)
            assert np.array_equal(image, np.zeros_like(image)), sampler
    finally:
        renderer.release()


def test_map_too_big_for_the_driver_is_averaged_down(tmp_path):
    pixels = np.random.default_rng(3).random((64, 128, 3)).astype(np.float32)
    pixels[5, 7] = 5000.0  # a sun keeps its power when averaged
    path = write_oiio(tmp_path / "m.exr", pixels)
    limits = MapLimits(max_width=32, max_block_bytes=1 << 30)
    with pytest.warns(UserWarning, match=r"128x64 map exceeds .* averaged down to 32x16"):
        small = read_radiance(path, limits)
    assert small.shape == (16, 32, 3)
    np.testing.assert_allclose(small, pixels.reshape(16, 4, 32, 4, 3).mean(axis=(1, 3)), rtol=1e-5)
    # The storage block of the conditional CDF, H x (W + 1) float32, limits too; a height
    # that halves unevenly gets blocks of unequal size, each averaged.
    assert MapLimits(1 << 14, 128 << 20).fitting_height(4096) == 2048  # 8192x4096 misses by 16 KiB
    # The map's buffer texture of W x H texels within the driver's limit (16384 x 8192 = 2^27).
    assert MapLimits(1 << 16, 1 << 40, 1 << 27).fits(8192)
    assert MapLimits(1 << 16, 1 << 40, (1 << 27) - 1).fitting_height(8192) == 4096
    odd = write_oiio(tmp_path / "odd.exr", np.ones((10, 20, 3), np.float32))
    with pytest.warns(UserWarning, match="averaged down to 10x5"):
        np.testing.assert_allclose(read_radiance(odd, MapLimits(10, 1 << 30)), 1.0)


def test_16k_by_8k_map_loads_within_the_drivers_limits(tmp_path_factory, gl_ctx):
    """A 16384x8192 .hdr, written and read in bands (~100 MiB of memory, not 1.5 GiB)."""
    h, w, band = 8192, 16384, 512
    # tmp_path_factory, not config.cache: CI runs pytest with -p no:cacheprovider.
    path = tmp_path_factory.mktemp("fsgl-robustness") / "16k-v1.hdr"  # 8 MB
    if not path.is_file():
        out = oiio.ImageOutput.create(str(path) + ".tmp.hdr")
        assert out.open(str(path) + ".tmp.hdr", oiio.ImageSpec(w, h, 3, "float"))
        for y in range(0, h, band):
            rows = np.broadcast_to(np.float32(1 + y // band), (band, w, 3))  # RGBE-exact values
            assert out.write_scanlines(y, y + band, 0, np.ascontiguousarray(rows))
        out.close()
        os.replace(str(path) + ".tmp.hdr", path)
    limits = MapLimits.of(gl_ctx)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        envmap = EnvironmentMap.load(Environment(path=path), limits)
    assert limits.fits(envmap.height) and envmap.width == 2 * envmap.height
    if envmap.height < h:
        assert any("averaged down" in str(r.message) for r in record)
    assert float(envmap.radiance.mean(dtype=np.float64)) == pytest.approx(np.mean(np.arange(1, h // band + 1)))
    textures = EnvironmentTextures(gl_ctx, envmap)  # the upload works at that size
    textures.release()


# -- meshes -----------------------------------------------------------------------------------
PLY_HEADER = ("ply\nformat ascii 1.0\nelement vertex {v}\nproperty float x\nproperty float y\n"
              "property float z\n{normals}element face {f}\nproperty list uchar int vertex_indices\nend_header\n")


@pytest.mark.parametrize("name, content, message", [
    ("missing.ply", None, "mesh file not found"),
    ("empty.ply", "", "the file is empty"),
    ("junk.ply", "ply\nformat binary_little_endian 1.0\nelement vertex 9\nproperty float x\nend_header\n\x01",
     "cannot read mesh"),
    # trimesh 5.2 reads junk as an OBJ of nothing; older versions raised.
    ("junk.obj", b"\xff\xfe\x00garbage\x89", "cannot read mesh|holds no triangle meshes"),
    ("points.ply", PLY_HEADER.format(v=3, normals="", f=0) + "0 0 0\n1 0 0\n0 1 0\n", "no triangles"),
    ("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "NaN or Inf"),
    ("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "cannot read mesh"),
])
def test_bad_meshes_are_one_line_errors(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(FsglError, match=message) as info:
        load_mesh(path)
    one_line(str(info.value))


def test_degenerate_triangles_change_nothing(gl_ctx):
    box = trimesh.creation.box()
    inside = np.array([[0.1, 0.1, 0.1], [0.2, 0.1, 0.1], [0.3, 0.1, 0.1]])  # collinear
    vertices = np.vstack([box.vertices, inside])
    n = len(box.vertices)
    degenerate = [[n, n + 1, n + 2], [n, n, n], [0, 0, 1], [2, 3, 2]]  # zero area, repeated corners
    with_degenerate = trimesh.Trimesh(vertices, np.vstack([box.faces, degenerate]), process=False)
    for sampler in ("brdf", "fs"):
        clean = render(gl_ctx, scene_of(Mesh.create(box.vertices, box.faces)), sampler)
        dirty = render(gl_ctx, scene_of(from_trimesh_geometry(with_degenerate)), sampler)
        np.testing.assert_allclose(dirty, clean, rtol=1e-6, atol=1e-7)


def test_nan_and_zero_normals_are_replaced_with_a_warning(tmp_path, gl_ctx):
    path = tmp_path / "n.ply"
    path.write_text(PLY_HEADER.format(v=3, f=1, normals="property float nx\nproperty float ny\nproperty float nz\n")
                    + "0 0 0 nan nan nan\n1 0 0 0 0 0\n0 1 0 0 0 2\n3 0 1 2\n")
    with pytest.warns(UserWarning, match="2 vertex normals are zero, NaN or Inf; replaced"):
        mesh = load_mesh(path)
    np.testing.assert_allclose(mesh.normals, [[0, 0, 1]] * 3, atol=1e-6)
    assert np.isfinite(render(gl_ctx, scene_of(mesh))).all()


def test_inside_out_and_non_manifold_meshes_render(gl_ctx):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    outward = render(gl_ctx, scene_of(Mesh.create(sphere.vertices, sphere.faces)))
    inward = render(gl_ctx, scene_of(Mesh.create(sphere.vertices, sphere.faces[:, ::-1])))
    np.testing.assert_allclose(inward, outward, rtol=1e-5, atol=1e-6)  # two-sided surfaces
    # Non-manifold: two boxes sharing an edge, and a fin of three triangles on one edge.
    a, b = trimesh.creation.box(), trimesh.creation.box()
    b.apply_translation([1.0, 1.0, 0.0])
    fin = trimesh.Trimesh([[0.5, 0.5, -0.5], [0.5, 0.5, 0.5], [1.5, 0.5, 0], [0.5, 1.5, 0], [-0.5, 1.5, 0]],
                          [[0, 1, 2], [0, 1, 3], [0, 1, 4]])
    mesh = trimesh.util.concatenate([a, b, fin])
    assert not mesh.is_watertight
    image = render(gl_ctx, scene_of(Mesh.create(mesh.vertices, mesh.faces)), "mis")
    assert np.isfinite(image).all() and image.max() > 0


def test_bvh_bytes_per_triangle_match_the_renderers_check():
    triangle = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], np.float32)
    assert build_bvh(triangle).triangles.nbytes == BVH_TRIANGLE_BYTES


def test_too_many_triangles_for_the_driver_fail_before_the_bvh_is_built(gl_ctx, monkeypatch):
    # The 50M-triangle case at small scale: the limit is llvmpipe's 2^27 buffer texels in
    # reality (44M triangles; tools/bench_big_mesh.py measures 5M, which fit). Lowered for
    # the BVH alone: a driver's lower limit would stop the face normals first.
    sphere = trimesh.creation.icosphere(subdivisions=2)  # 320 triangles
    monkeypatch.setattr(bvh_module, "TEXELS_CAP", 768)  # 3 texels a triangle: 256 triangles

    def no_build(triangles: np.ndarray) -> None:
        raise AssertionError("the BVH was built before the size check")
    monkeypatch.setattr(bvh_module, "build_bvh", no_build)
    with pytest.raises(FsglError, match="has 320 triangles; .* textures of 768 texels hold the BVH of at most 256 "
                                        "triangles; use fewer") as info:
        Renderer(scene_of(sphere), gl_ctx)
    one_line(str(info.value))


def test_too_many_face_normals_for_the_driver_fail_before_the_bvh_is_built(gl_ctx, monkeypatch):
    # The G-buffer reads a 16-byte face normal per triangle from one storage block
    # (llvmpipe: 8.4M triangles), fewer than the BVH's 4 blocks of 48-byte triangles hold.
    sphere = trimesh.creation.icosphere(subdivisions=2)  # 320 triangles
    ctx = LimitedContext(gl_ctx, GL_MAX_SHADER_STORAGE_BLOCK_SIZE=300 * FACE_NORMAL_BYTES)

    def no_build(triangles: np.ndarray) -> None:
        raise AssertionError("the BVH was built before the size check")
    monkeypatch.setattr(bvh_module, "build_bvh", no_build)
    with pytest.raises(FsglError, match="has 320 triangles; .* hold the face normals of at most 300; use fewer"):
        Renderer(scene_of(sphere), ctx)  # type: ignore[arg-type]


def test_the_voxeliser_marks_the_same_voxels_in_batches_of_one_storage_block(gl_ctx):
    geometry = SceneGeometry.from_scene(scene_of(trimesh.creation.icosphere(subdivisions=3)))  # 1280 triangles
    whole = VoxelGrid.build(gl_ctx, ShaderLoader(gl_ctx), geometry, resolution=24)
    # 100 triangles (and 600 jobs) a batch: 13 batches; the 26^3 bits still fit a block.
    small = LimitedContext(gl_ctx, GL_MAX_SHADER_STORAGE_BLOCK_SIZE=100 * VOXEL_TRIANGLE_BYTES)
    batched = VoxelGrid.build(small, ShaderLoader(small), geometry, resolution=24)  # type: ignore[arg-type]
    try:
        assert whole.occupancy().any()
        for level in range(whole.layout.levels):
            np.testing.assert_array_equal(batched.occupancy(level), whole.occupancy(level))
    finally:
        whole.release()
        batched.release()


# -- scene files --------------------------------------------------------------------------------
def test_environment_path_resolves_against_the_scene_file(tmp_path, monkeypatch):
    (tmp_path / "env").mkdir()
    write_image(tmp_path / "env" / "sky.exr", sky())
    (tmp_path / "s.toml").write_text('[environment]\npath = "env/sky.exr"\n')
    monkeypatch.chdir("/")
    scene = load_scene(tmp_path / "s.toml")
    assert scene.environment.path == tmp_path / "env" / "sky.exr"
    assert EnvironmentMap.load(scene.environment).radiance.shape == (16, 32, 3)


@pytest.mark.parametrize("body, message", [
    ('[environment]\nconstant = [nan, 1, 1]\n', "constant: expected a finite number, got nan"),
    ('[environment]\nconstant = [1, 1, 1]\nrotation_deg = inf\n', "rotation_deg: expected a finite number"),
    ('[environment]\npath = ""\n', "is not a file name"),
    ('[environment]\npath = "a\\u0000b.exr"\n', "is not a file name"),
    ('[camera]\neye = [1e300, 0, 0]\n[environment]\nconstant = [1, 1, 1]\n', "must lie within"),
    ('[camera]\nup = [0, 0, 0]\n[environment]\nconstant = [1, 1, 1]\n', "camera.up is zero"),
    ('[camera]\nfov_y = 0\n[environment]\nconstant = [1, 1, 1]\n', "fov_y must be between"),
    ('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "m.ply"\ntranslate = [1e12, 0, 0]\n',
     "beyond ±1e\\+09"),
    ('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "m.ply"\nrotate_deg = [nan, 0, 0]\n',
     "rotate_deg: expected a finite number"),
    ('[environment]\nconstant = [1, 1, 1]\n[[object]]\nmesh = "m.ply"\nscale = [1, 0, 1]\n', "non-zero"),
])
def test_scene_values_are_checked(tmp_path, body, message):
    trimesh.creation.box().export(tmp_path / "m.ply")
    (tmp_path / "s.toml").write_text(body)
    with pytest.raises(FsglError, match=message) as info:
        load_scene(tmp_path / "s.toml")
    one_line(str(info.value))


# -- options ------------------------------------------------------------------------------------
@pytest.mark.parametrize("args, message", [
    (["--sampler", "fs", "--spp", "2000"], "more than the 1024 cells of the 16x64 grid"),
    (["--sampler", "dither", "--spp", "33", "--grid", "4x8"], "use --spp 32 or less"),
    (["--sampler", "resample", "--spp", "300000", "--grid", "64x128"], "the shaders' integer range"),
    (["--spp", str(2**31)], "--spp must be a whole number from 1 to"),
    (["--grid", "0x64"], "at least 2 cells"),
    (["--exposure", "nan"], "expected a finite number"),
    (["--width", "0"], "must be at least 1"),
    (["--height", "20000"], "image height must be 1 to 16384"),
])
def test_bad_options_fail_before_rendering(tmp_path, capsys, args, message):
    code, err = cli(capsys, "render", *SMALL, *args, "--out", str(tmp_path / "x.exr"))
    assert code != 0 and message in err, err
    assert err.startswith("fsgl: ") and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_output_folder_without_permission(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    if os.geteuid() == 0:  # root may write anywhere: let os.access answer as for a user
        real_access = os.access
        monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == folder and mode & os.W_OK
                            else real_access(p, mode))
    try:
        code, err = cli(capsys, "render", *SMALL, "--out", str(folder / "x.png"))
    finally:
        folder.chmod(0o755)
    assert code == 1 and f"no permission to write in {folder}" in err and err.count("\n") == 1


# -- GL -----------------------------------------------------------------------------------------
class OldContext:
    version_code, info, released = 330, {"GL_RENDERER": "OldGPU"}, False

    def release(self) -> None:
        self.released = True


def test_context_below_gl_43_is_refused():
    old = OldContext()
    with pytest.raises(FsglError, match=r"OpenGL 3\.3 from OldGPU is too old: fsgl needs 4\.3 or newer"):
        check_version(old)  # type: ignore[arg-type]
    assert old.released
    with pytest.raises(FsglError, match=r"is too old: fsgl needs 9\.9") as info:
        create_headless_context(require=990)  # EGL refuses it: the message names the version there is
    one_line(str(info.value))


def test_cli_on_an_old_driver(tmp_path):
    # Mesa's override makes llvmpipe an OpenGL 3.3 driver.
    result = subprocess.run([sys.executable, "-m", "fsgl", "render", *SMALL, "--out", str(tmp_path / "x.png")],
                            capture_output=True, text=True, timeout=120,
                            env={**os.environ, "MESA_GL_VERSION_OVERRIDE": "3.3"})
    if "Mesa" not in result.stderr and result.returncode == 0:
        pytest.skip("not a Mesa driver")
    assert result.returncode == 1 and "OpenGL 3.3" in result.stderr and "too old" in result.stderr
    assert result.stderr.count("\n") == 1 and not (tmp_path / "x.png").exists()


def test_image_larger_than_the_driver_renders(gl_ctx):
    ctx = LimitedContext(gl_ctx, GL_MAX_TEXTURE_SIZE=16, GL_MAX_VIEWPORT_DIMS=(16, 16))
    renderer = Renderer(scene_of(trimesh.creation.box()), ctx)  # type: ignore[arg-type]
    try:
        with pytest.raises(FsglError, match="a 32x24 image is larger than this OpenGL driver renders"):
            renderer.render("brdf", 1)
    finally:
        renderer.release()


def test_image_that_does_not_fit_in_memory(gl_ctx, monkeypatch):
    monkeypatch.setattr(renderer_module, "available_memory", lambda: 10_000)
    renderer = Renderer(scene_of(trimesh.creation.box()), gl_ctx)
    try:
        with pytest.raises(FsglError, match=r"a 32x24 image needs about 0\.0 GiB of memory and 0\.0 GiB"):
            renderer.render("brdf", 1)
    finally:
        renderer.release()


def test_driver_out_of_memory_is_an_error(gl_ctx, monkeypatch):
    if "llvmpipe" not in gl_ctx.info["GL_RENDERER"]:
        pytest.skip("llvmpipe refuses textures of 2 GiB; a GPU may render this")
    monkeypatch.setattr(renderer_module, "available_memory", lambda: None)
    scene = scene_of(trimesh.creation.box()).with_overrides(width=16384, height=8192)
    renderer = Renderer(scene, gl_ctx)
    try:
        with pytest.raises(FsglError, match="out of graphics memory for a 16384x8192 image"):
            renderer.render("brdf", 1)
        assert renderer.render("brdf", 1, camera=CAMERA).shape == (24, 32, 3)  # still usable
    finally:
        renderer.release()


# -- outputs ------------------------------------------------------------------------------------
def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    out = tmp_path / "x.exr"
    write_image(out, sky())
    before = out.read_bytes()

    def interrupted(src: object, dst: object) -> None:
        raise KeyboardInterrupt
    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_image(out, sky() * 2)
    assert out.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["x.exr"]


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interrupted_render_exits_mid_render_and_writes_nothing(tmp_path, signum, code):
    """A render of 2e9 samples (31 million passes) cannot end by itself within the test's
    timeout on any machine: that it exits at all shows the interrupt, not the last pass,
    ended it. The timeout only guards against a hang."""
    out = tmp_path / "x.exr"
    controller, terminal = open_terminal()  # on a terminal the progress bar shows the render under way
    process = subprocess.Popen([sys.executable, "-m", "fsgl", "render", "--sampler", "reference",
                                "--spp", "2000000000", "--width", "32", "--height", "24", "--out", str(out)],
                               stderr=terminal, stdout=subprocess.DEVNULL)
    os.close(terminal)
    try:
        seen = read_terminal(controller, until=b"pass/s")
        assert b"pass/s" in seen, seen
        process.send_signal(signum)
        process.wait(timeout=120)
        rest = read_terminal(controller).decode()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        os.close(controller)
    assert process.returncode == code
    assert rest.rstrip().endswith("fsgl: interrupted") and "Traceback" not in rest
    assert list(tmp_path.iterdir()) == []


def test_same_inputs_and_seed_give_identical_exr_bytes_for_every_sampler(tmp_path, gl_ctx):
    from fsgl.resources import DEFAULT_SCENE
    scene = load_scene(DEFAULT_SCENE).with_overrides(width=32, height=24)
    first, second = Renderer(scene, gl_ctx), Renderer(scene, gl_ctx)
    try:
        for sampler in SAMPLERS:
            paths = [tmp_path / f"{sampler}-{k}.exr" for k in (0, 1)]
            for renderer, path in zip((first, second), paths):
                write_image(path, renderer.render(sampler, SPP[sampler], grid=GRID, seed=5))
            assert paths[0].read_bytes() == paths[1].read_bytes(), sampler
    finally:
        first.release()
        second.release()
