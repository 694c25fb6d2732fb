"""The two-sided shading normal (glsl/gbuffer/shading_normal.glsl, fsgl/shading_normal.py).

The side is chosen once from the geometric normal and the shading normal is brought into
its hemisphere. Before, both were flipped toward the eye independently: at silhouettes
ns·ng < 0 and a smooth-shaded mesh showed black pixels in a white furnace.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from fsgl.gl import ShaderLoader
from fsgl.gl.bindings import BINDING_FREE
from fsgl.mesh import from_trimesh_geometry
from fsgl.renderer import Renderer
from fsgl.scene import Camera, Environment, Scene, SceneObject
from fsgl.shading_normal import MIN_COS, facing_geometric, shading_normal
from conftest import KERNELS


def unit(v):
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def twin_cases(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, ng, to_eye): random ones, and the adversarial ones: n opposite ng, n ⟂ ng, n just
    inside and outside the MIN_COS band, n = 0, tiny, NaN, Inf, a degenerate ng."""
    count = 512
    n = rng.normal(size=(count, 3)) * rng.uniform(0.2, 3.0, (count, 1))
    ng = unit(rng.normal(size=(count, 3)))
    to_eye = rng.normal(size=(count, 3)) * 4
    g = unit(rng.normal(size=(16, 3)))
    t = unit(np.cross(g, unit(rng.normal(size=(16, 3)))))
    eye = g * 3 + t
    special = [
        -g, -2 * g, t, -t, t * 1e-3 + g * 1e-9,                     # opposite, ⟂, nearly ⟂
        t + g * 0.5 * float(MIN_COS), t - g * 0.5 * float(MIN_COS),  # inside the band, both sides
        t + g * 0.1, t - g * 0.1,                                    # outside it
        np.zeros_like(g), g * 1e-8, np.full_like(g, np.nan),         # zero, tiny, NaN
        np.where(np.arange(3) == 0, np.inf, 0.0) + 0 * g, g,
    ]
    ns = [n] + special + [rng.normal(size=(16, 3)), rng.normal(size=(16, 3)), np.zeros_like(g)]
    ngs = [ng] + [g] * len(special) + [np.zeros_like(g), np.zeros_like(g), np.zeros_like(g)]  # degenerate last
    eyes = [to_eye] + [eye] * len(special) + [eye, -eye, eye]
    ngs[1] = -g  # the geometric normal given facing away from the eye: flipped first
    return tuple(np.concatenate(a).astype(np.float32) for a in (ns, ngs, eyes))


def gpu_shading_normals(ctx, n, ng, to_eye) -> tuple[np.ndarray, np.ndarray]:
    program = ShaderLoader(ctx).compute(str(KERNELS / "shading_normal.comp"))
    cases = np.zeros((len(n), 3, 4), np.float32)
    cases[:, 0, :3], cases[:, 1, :3], cases[:, 2, :3] = n, ng, to_eye
    inputs, results = ctx.buffer(cases.tobytes()), ctx.buffer(reserve=32 * len(n))
    try:
        inputs.bind_to_storage_buffer(BINDING_FREE)
        results.bind_to_storage_buffer(BINDING_FREE + 1)
        program["case_count"].value = len(n)
        program.run(group_x=(len(n) + 63) // 64)
        out = np.frombuffer(results.read(), np.float32).reshape(len(n), 2, 4)[..., :3]
        return out[:, 0], out[:, 1]
    finally:
        for obj in (inputs, results):
            obj.release()


def test_glsl_and_numpy_twins_agree(gl_ctx, rng):
    n, ng, to_eye = twin_cases(rng)
    gpu_ng, gpu_ns = gpu_shading_normals(gl_ctx, n, ng, to_eye)
    ng_facing = facing_geometric(ng, to_eye)
    ns = shading_normal(n, ng_facing, to_eye)
    np.testing.assert_array_equal(gpu_ng, ng_facing)
    # n ⟂ ng within rounding: the sign of n·ng, which picks n or -n, is float32 noise (fused
    # multiply-adds on the GPU); either side, bent into ng's hemisphere, is right there.
    with np.errstate(invalid="ignore"):
        tied = np.abs((unit(n) * ng_facing).sum(-1)) < 1e-6
    mirror = -ns + 2 * (ns * ng_facing).sum(-1, keepdims=True) * ng_facing
    assert 0 < tied.sum() <= 80  # the exactly perpendicular cases, few random ones
    np.testing.assert_allclose(gpu_ns[~tied], ns[~tied], atol=2e-6, rtol=0)
    close = lambda a, b: (np.abs(a - b) <= 2e-6).all(-1)
    assert (close(gpu_ns, ns) | close(gpu_ns, mirror))[tied].all()
    assert np.isfinite(ns).all()
    np.testing.assert_allclose(np.linalg.norm(ns, axis=-1), 1.0, atol=1e-6)
    given = (ng_facing != 0).any(-1)
    cos = (ns * ng_facing).sum(-1)[given]
    assert cos.min() >= MIN_COS * (1 - 1e-3)
    # Where n already lies well inside ng's hemisphere it is only normalised (or negated).
    keep = given & (np.abs((unit(n) * ng_facing).sum(-1)) > 2 * MIN_COS) & np.isfinite(n).all(-1)
    ff = np.sign((n * ng_facing).sum(-1, keepdims=True)) * unit(n)
    np.testing.assert_allclose(ns[keep], ff[keep], atol=2e-6)
    # Unusable normals fall back to ng; a degenerate ng leaves n alone toward the eye.
    bad = given & ~(np.isfinite(n).all(-1) & ((n * n).sum(-1) > 1e-12))
    assert bad.sum() >= 4
    np.testing.assert_array_equal(ns[bad], ng_facing[bad])
    degenerate = ~given
    assert ((ns[degenerate] * to_eye[degenerate]).sum(-1) >= 0).all()


def smooth_furnace(mesh: trimesh.Trimesh, albedo: float = 0.8, size=(160, 120)) -> Scene:
    camera = Camera(eye=(0.3, 1.0, 3.0), target=(0, 0, 0), fov_y=45.0, width=size[0], height=size[1])
    obj = SceneObject(from_trimesh_geometry(mesh), albedo=(albedo,) * 3, name="smooth")
    return Scene(camera, Environment(constant=(1.0, 1.0, 1.0)), (obj,))


# Smooth (averaged) vertex normals on coarse convex meshes: before this fix 86 and 73 pixels
# of 160×120 were black (< 0.1) under the white sky, at the silhouettes and the box's edges.
SMOOTH_CONVEX = {"icosphere-0": lambda: trimesh.creation.icosphere(subdivisions=0),
                 "box-averaged-normals": trimesh.creation.box}


@pytest.mark.parametrize("shape", list(SMOOTH_CONVEX))
def test_smooth_convex_furnace_has_no_black_pixels(gl_ctx, shape):
    """A convex mesh in a white furnace sees the sky in every direction above its geometric
    surface, so a pixel is ρ · P(ω·n_g > 0) for ω cosine-distributed about n: exactly
    ρ (1 + n·n_g) / 2 (not ρ: directions below n_g count as occluded, docs/conventions.md 6).
    With n in n_g's hemisphere that is at least ρ/2 everywhere."""
    albedo, spp = 0.8, 256
    renderer = Renderer(smooth_furnace(SMOOTH_CONVEX[shape]()), gl_ctx)
    gbuffer = renderer.gbuffer()
    covered = gbuffer.read("position")[..., 3] > 0
    ns, ng = gbuffer.read("normal")[covered][:, :3], gbuffer.read("geometric")[covered][:, :3]
    image = renderer.render("brdf", spp=spp, seed=3, aa=1)[covered]  # the centres the G-buffer read
    renderer.release()
    assert covered.sum() > 2000
    cos = (ns * ng).sum(-1)
    assert cos.min() >= MIN_COS * (1 - 1e-3)
    assert (cos < 0.999).sum() > 1000  # the shading normals do differ from the geometric ones
    p = (1 + cos) / 2
    sigma = albedo * np.sqrt(p * (1 - p) / spp)  # each brdf sample is ρ or 0
    # 6σ, and two samples more: near p = 1 the binomial tail is not Gaussian.
    outside = np.abs(image - (albedo * p)[:, None]).max(-1) > 6 * sigma + 2 * albedo / spp
    assert outside.sum() == 0, f"{outside.sum()} pixels off ρ(1 + n·n_g)/2"
    assert (image.mean(-1) < 0.1).sum() == 0
    assert image.min() > 0.3 * albedo
