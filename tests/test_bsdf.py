"""The numpy BSDF twin (fsgl/materials/bsdf.py, ggx.py) and the directional albedo
(fsgl/materials/albedo.py), checked against what does not share their code:

- the conductor against Mitsuba 3's twosided(roughconductor(ggx)), eval and pdf;
- ``sample`` against ``pdf`` by a chi-square test on bins of the half-vector domain whose
  expected counts are integrated independently (Jacobian written out here), and the pdf's
  integral against the share of samples above the horizon;
- sample weights, reciprocity, and the albedo quadrature against Monte Carlo and itself at
  a finer resolution.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from fsgl.hemisphere import hemisphere_directions, orthonormal_frame
from fsgl.materials import Conductor, Diffuse, Pbr, SpecularGlossiness
from fsgl.materials.albedo import directional_albedo
from fsgl.materials.bsdf import Bsdf, primary_preimages
from fsgl.materials.material import Material

NORMAL = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])  # not +z: the frame matters
VIEWS = (1.0, 0.5, 0.05)  # cos_o, grazing included


def view(cos_o: float, normal: np.ndarray = NORMAL, azimuth: float = 0.7) -> np.ndarray:
    t, b = orthonormal_frame(normal)
    sin_o = np.sqrt(max(0.0, 1.0 - cos_o * cos_o))
    return sin_o * (np.cos(azimuth) * t + np.sin(azimuth) * b) + cos_o * normal


def bsdf_of(material: Material, cos_o: float, normal: np.ndarray = NORMAL) -> Bsdf:
    return Bsdf.at(material.gpu(), normal, view(cos_o, normal))


def upper_directions(rng: np.random.Generator, count: int, min_cos: float = 0.02) -> np.ndarray:
    """Local directions, uniform on the hemisphere above cos = min_cos."""
    z = rng.uniform(min_cos, 1.0, count)
    phi = rng.uniform(0.0, 2.0 * np.pi, count)
    r = np.sqrt(1.0 - z * z)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


# -- the conductor is Mitsuba 3's roughconductor ----------------------------------------------
@pytest.fixture(scope="module")
def mi():
    mitsuba = pytest.importorskip("mitsuba")
    mitsuba.set_variant("scalar_rgb")
    return mitsuba


def mitsuba_conductor(mi, alpha: float, specular: tuple[float, float, float]):
    return mi.load_dict({"type": "twosided", "material": {
        "type": "roughconductor", "distribution": "ggx", "alpha": alpha, "material": "none",
        "specular_reflectance": {"type": "rgb", "value": list(specular)}, "sample_visible": True}})


def mitsuba_eval_pdf(mi, bsdf, wo_local: np.ndarray, wi_local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's eval (f·cos_i, its si.wi is fsgl's wo) and pdf, one pair at a time."""
    ctx = mi.BSDFContext()
    values, pdfs = [], []
    for wo, wi in zip(wo_local, wi_local):
        si = mi.SurfaceInteraction3f()
        si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
        si.wi = mi.Vector3f(*map(float, wo))
        values.append(np.array(bsdf.eval(ctx, si, mi.Vector3f(*map(float, wi)))))
        pdfs.append(float(bsdf.pdf(ctx, si, mi.Vector3f(*map(float, wi)))))
    return np.array(values), np.array(pdfs)


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.6])
def test_conductor_eval_and_pdf_equal_mitsuba(mi, alpha: float) -> None:
    rng = np.random.default_rng(int(alpha * 100))
    specular = (0.9, 0.6, 0.3)
    reference = mitsuba_conductor(mi, alpha, specular)
    count = 300
    wo_local = upper_directions(rng, count)
    # Half the wi near the mirror direction, where the lobe is, half anywhere above.
    mirror = wo_local * np.array([-1.0, -1.0, 1.0])
    near = mirror[: count // 2] + rng.normal(scale=2 * alpha, size=(count // 2, 3))
    near[:, 2] = np.abs(near[:, 2]) + 0.02
    wi_local = np.concatenate([near / np.linalg.norm(near, axis=1, keepdims=True),
                               upper_directions(rng, count - count // 2)])
    value_mi, pdf_mi = mitsuba_eval_pdf(mi, reference, wo_local, wi_local)
    material = Conductor(alpha, specular)
    value, pdf = np.empty((count, 3)), np.empty(count)
    for k in range(count):
        b = Bsdf.at(material.gpu(), NORMAL, Bsdf(material.gpu(), NORMAL, NORMAL).world(wo_local[k]))
        value[k] = b.eval(b.world(wi_local[k]))[0]
        pdf[k] = b.pdf(b.world(wi_local[k]))[0]
    assert (value_mi > 0).all() and value_mi.max() > 0.3  # Mitsuba saw real directions, lobe peaks among them
    # Mitsuba computes in float32: D's denominator near its peak loses ~eps/alpha².
    np.testing.assert_allclose(value, value_mi, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(pdf, pdf_mi, rtol=1e-4, atol=1e-7)


# -- sample draws what pdf says ---------------------------------------------------------------
CASES = [(Diffuse((0.7, 0.5, 0.3)), 1.0)] + \
        [(Conductor(a, (0.9, 0.9, 0.9)), a) for a in (0.05, 0.3, 0.8)] + \
        [(Pbr((0.8, 0.6, 0.4), m, 0.5), 0.5) for m in (0.0, 0.5, 1.0)] + \
        [(SpecularGlossiness((0.8, 0.6, 0.4), (0.5, 0.3, 0.1), 0.3), 0.7)]
# The second number: the alpha of the GGX distribution whose (ξ, η) coordinates bin the
# half vectors (for the pbr mixture √alpha, between its lobes' scales).
CASE_IDS = ["diffuse"] + [f"conductor{a}" for a in (0.05, 0.3, 0.8)] + [f"pbr_m{m}" for m in (0.0, 0.5, 1.0)] + \
    ["specular_glossiness"]
BINS, SUBDIVISIONS, SAMPLES = 24, 8, 400_000
SIGNIFICANCE = 0.01 / (len(CASES) * len(VIEWS))  # over all cases together


def half_vector_coordinates(b: Bsdf, wi: np.ndarray, alpha_b: float) -> np.ndarray:
    """(K, 2) (ξ, η) of wi's half vector: the inverse of GGX(alpha_b)'s NDF sampling map."""
    lo, li = b.local(b.wo), b.local(wi)
    h = lo + li
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    s2 = 1.0 - h[:, 2] ** 2
    xi = s2 / (alpha_b ** 2 * h[:, 2] ** 2 + s2)
    eta = np.mod(np.arctan2(h[:, 1], h[:, 0]) / (2.0 * np.pi), 1.0)
    return np.stack([xi, eta], axis=1)


def bin_probabilities(b: Bsdf, alpha_b: float) -> np.ndarray:
    """(BINS, BINS) ∫ pdf dω_i over each (ξ, η) bin, by Gauss-Legendre inside each bin.

    h(ξ, η): tan²θ = a² ξ / (1 − ξ), φ = 2πη, so dω_h = π a² cos³θ / (1 − ξ)² dξ dη, and
    dω_i = 4 (wo·h) dω_h. The reflection of wo about h is above the horizon (then wo·h > 0
    too) where 2 (wo·h) cos θ > cos_o, that is c + R cos(2θ − δ) > c with tan δ = A / c,
    A = sin θ_o cos(φ − φ_o), c = cos_o: θ < δ/2 + π/4. Each column of nodes stops there,
    so the pdf's jump at the horizon falls on an integration boundary, not inside it."""
    x, w = np.polynomial.legendre.leggauss(SUBDIVISIONS)
    k, edges = SUBDIVISIONS, np.arange(BINS + 1) / BINS
    eta = (edges[:-1, None] + (x[None, :] + 1.0) / (2 * BINS)).ravel()  # (BINS·k,)
    w_eta = np.tile(w / (2 * BINS), BINS)
    lo = b.local(b.wo)
    phi = 2.0 * np.pi * eta
    theta_max = 0.5 * np.arctan2(lo[0] * np.cos(phi) + lo[1] * np.sin(phi), lo[2]) + 0.25 * np.pi
    tan2_max = np.tan(theta_max) ** 2
    xi_max = tan2_max / (alpha_b ** 2 + tan2_max)
    # (BINS_ξ, k, BINS_η·k): each ξ bin cut at xi_max of each η node.
    start = edges[:-1, None, None]
    stop = np.clip(xi_max[None, None, :], edges[:-1, None, None], edges[1:, None, None])
    # Nodes in t = √(1 − ξ): at grazing views the density grows as 1/√(1 − ξ) (h reaches
    # the horizon, where dω_h/dξ does), which t makes bounded.
    t_low, t_high = np.sqrt(1.0 - stop), np.sqrt(1.0 - start)
    t = t_low + (t_high - t_low) * (x[None, :, None] + 1.0) / 2.0
    w_xi = (t_high - t_low) * w[None, :, None] * t  # dξ = 2t dt
    xi, one_minus_xi = 1.0 - t * t, t * t
    tan2 = alpha_b ** 2 * xi / one_minus_xi
    cos_t = 1.0 / np.sqrt(1.0 + tan2)
    sin_t = np.sqrt(tan2) * cos_t
    phi_b = np.broadcast_to(phi, xi.shape)
    h = np.stack([sin_t * np.cos(phi_b), sin_t * np.sin(phi_b), cos_t], -1).reshape(-1, 3)
    wo_h = h @ lo
    wi = b.world(2.0 * wo_h[:, None] * h - lo)
    jacobian = 4.0 * wo_h * np.pi * alpha_b ** 2 * cos_t.ravel() ** 3 / one_minus_xi.ravel() ** 2
    density = (b.pdf(wi) * jacobian).reshape(xi.shape) * w_xi * w_eta[None, None, :]
    return density.sum(axis=1).reshape(BINS, BINS, k).sum(axis=2)


@pytest.mark.parametrize("cos_o", VIEWS)
@pytest.mark.parametrize("material, alpha_b", CASES, ids=CASE_IDS)
def test_sample_histogram_matches_pdf(material: Material, alpha_b: float, cos_o: float) -> None:
    b = bsdf_of(material, cos_o)
    alpha_b = np.sqrt(b.params.alpha) if isinstance(material, Pbr) else alpha_b
    rng = np.random.default_rng(12345)
    wi, _, pdf = b.sample(rng.random((SAMPLES, 2)))
    above = (wi @ b.normal > 0.0) & (pdf > 0.0)
    coords = half_vector_coordinates(b, wi[above], alpha_b)
    observed, _, _ = np.histogram2d(coords[:, 0], coords[:, 1], bins=BINS, range=[[0, 1], [0, 1]])
    probability = bin_probabilities(b, alpha_b)

    # The pdf integrates to the share of samples that land above the horizon.
    share = above.mean()
    tolerance = 4.0 * np.sqrt(max(share * (1 - share), 1e-12) / SAMPLES) + 2e-4
    assert abs(probability.sum() - share) < tolerance, (probability.sum(), share)

    expected = probability.ravel() * SAMPLES
    observed = observed.ravel()
    # Pool the bins expecting fewer than 5 samples into one (as Mitsuba's chi2 test does).
    small = expected < 5.0
    expected_pooled = np.append(expected[~small], expected[small].sum())
    observed_pooled = np.append(observed[~small], observed[small].sum())
    keep = expected_pooled > 0.0
    assert observed_pooled[~keep].sum() == 0  # nothing lands where the pdf is 0
    chi2 = float(((observed_pooled[keep] - expected_pooled[keep]) ** 2 / expected_pooled[keep]).sum())
    dof = int(keep.sum()) - 1
    p_value = float(stats.chi2.sf(chi2, dof))
    assert p_value > SIGNIFICANCE, f"chi² {chi2:.1f} for {dof} degrees of freedom, p = {p_value:.2e}"


# -- sample weights ---------------------------------------------------------------------------
@pytest.mark.parametrize("material", [Conductor(0.2, (0.9, 0.5, 0.3)), Pbr((0.8, 0.6, 0.4), 0.5, 0.4),
                                      SpecularGlossiness((0.8, 0.6, 0.4), (0.5, 0.3, 0.1), 0.6)],
                         ids=["conductor", "pbr", "specular_glossiness"])
@pytest.mark.parametrize("cos_o", VIEWS)
def test_sample_weight_is_eval_over_pdf(material: Material, cos_o: float) -> None:
    b = bsdf_of(material, cos_o)
    wi, weight, pdf = b.sample(np.random.default_rng(3).random((4096, 2)))
    ok = pdf > 0.0
    np.testing.assert_allclose(weight[ok], b.eval(wi[ok]) / pdf[ok, None], rtol=1e-12)
    assert (weight[~ok] == 0.0).all()
    if isinstance(material, Conductor):
        # Visible-normal sampling: f·cos / pdf = specular · G1(wi), at most the specular.
        cos_i = wi[ok] @ b.normal
        a2 = material.alpha ** 2
        g1 = 2.0 * cos_i / (cos_i + np.sqrt(a2 + (1.0 - a2) * cos_i ** 2))
        np.testing.assert_allclose(weight[ok], g1[:, None] * np.array(material.specular), rtol=1e-9)


@pytest.mark.parametrize("material", [Conductor(0.05), Conductor(0.5), Pbr((0.8, 0.6, 0.4), 0.3, 0.4)],
                         ids=["conductor-0.05", "conductor-0.5", "pbr"])
@pytest.mark.parametrize("cos_o", VIEWS)
def test_preimages_invert_sample(material: Material, cos_o: float) -> None:
    """primary_preimages (fs-mis's grid density on glossy pixels) undoes sample: the drawing
    lobe's preimage is the primary sample itself, and the lobes' densities sum to the pdf."""
    b = bsdf_of(material, cos_o)
    u = np.random.default_rng(5).random((4096, 2))
    wi, _, pdf = b.sample(u)
    pre = primary_preimages(b, wi)
    own = np.where((u[:, 0] < b.diffuse_probability)[:, None], pre.diffuse, pre.glossy)
    ok = pdf > 0.0
    difference = np.abs(own - u)[ok]
    difference[:, 1] = np.minimum(difference[:, 1], 1.0 - difference[:, 1])  # u2 wraps around
    assert difference.max() < 1e-9
    np.testing.assert_allclose((pre.diffuse_density + pre.glossy_density)[ok], pdf[ok], rtol=1e-12)


def test_diffuse_sample_is_the_cosine_warp_with_weight_the_albedo() -> None:
    albedo = (0.7, 0.5, 0.3)
    b = bsdf_of(Diffuse(albedo), 0.4)
    u = np.random.default_rng(4).random((2048, 2))
    wi, weight, pdf = b.sample(u)
    assert (weight == np.array(albedo)).all()
    np.testing.assert_allclose(wi, hemisphere_directions(NORMAL, u), rtol=0, atol=1e-15)
    np.testing.assert_allclose(pdf, (wi @ NORMAL) / np.pi, rtol=1e-14)


# -- reciprocity ------------------------------------------------------------------------------
@pytest.mark.parametrize("material", [Diffuse((0.7, 0.5, 0.3)), Conductor(0.05, (0.9, 0.5, 0.3)),
                                      Conductor(0.6, (0.9, 0.5, 0.3)), Pbr((0.8, 0.6, 0.4), 0.3, 0.4),
                                      SpecularGlossiness((0.8, 0.6, 0.4), (0.5, 0.3, 0.1), 0.6)],
                         ids=["diffuse", "conductor0.05", "conductor0.6", "pbr", "specular_glossiness"])
def test_reciprocity(material: Material) -> None:
    """f(wo, wi) = f(wi, wo): eval / cos_i one way equals eval / cos_o the other. (pbr too:
    its Fresnel and diffuse weight depend on wo·h = wi·h only.)"""
    rng = np.random.default_rng(5)
    base = Bsdf(material.gpu(), NORMAL, NORMAL)
    a, c = base.world(upper_directions(rng, 200)), base.world(upper_directions(rng, 200))
    forward = np.array([Bsdf.at(material.gpu(), NORMAL, x).eval(y[None])[0] / (y @ NORMAL) for x, y in zip(a, c)])
    backward = np.array([Bsdf.at(material.gpu(), NORMAL, y).eval(x[None])[0] / (x @ NORMAL) for x, y in zip(a, c)])
    assert forward.max() > 0
    np.testing.assert_allclose(forward, backward, rtol=1e-10)


# -- directional albedo -----------------------------------------------------------------------
def test_albedo_of_diffuse_is_the_albedo() -> None:
    for cos_o in VIEWS:
        np.testing.assert_allclose(directional_albedo(bsdf_of(Diffuse((0.7, 0.5, 0.3)), cos_o)),
                                   (0.7, 0.5, 0.3), rtol=1e-12)  # to rounding


@pytest.mark.parametrize("material, cos_o", [
    (Conductor(0.05, (1, 1, 1)), 1.0), (Conductor(0.05, (1, 1, 1)), 0.05), (Conductor(0.001, (1, 1, 1)), 0.3),
    (Conductor(1.0, (1, 1, 1)), 0.3), (Pbr((1, 1, 1), 0.0, np.sqrt(0.05)), 0.001), (Pbr((0.8, 0.6, 0.4), 0.5, 0.1), 1.0)],
    ids=["conductor0.05-1", "conductor0.05-0.05", "conductor0.001", "conductor1", "pbr_alpha0.05-grazing", "pbr"])
def test_albedo_quadrature_converged(material: Material, cos_o: float) -> None:
    """The default resolution agrees with twice as fine to 1e-4 (the error falls as
    1/resolution²; the sharpest lobes and grazing views are the hardest)."""
    b = bsdf_of(material, cos_o)
    np.testing.assert_allclose(directional_albedo(b), directional_albedo(b, resolution=512), rtol=0, atol=1e-4)


@pytest.mark.parametrize("alpha", [0.05, 0.3, 0.8])
@pytest.mark.parametrize("cos_o", (1.0, 0.5, 0.05))
def test_conductor_albedo_at_most_one_and_equal_to_monte_carlo(alpha: float, cos_o: float) -> None:
    b = bsdf_of(Conductor(alpha, (1, 1, 1)), cos_o)
    albedo = directional_albedo(b)
    assert (albedo <= 1.0).all() and (albedo > 0.3).all()
    _, weight, _ = b.sample(np.random.default_rng(6).random((400_000, 2)))
    estimate, error = weight[:, 0].mean(), weight[:, 0].std() / np.sqrt(len(weight))
    assert abs(albedo[0] - estimate) < 4.0 * error + 1e-5, (albedo[0], estimate, error)


PBR_ALBEDO_MAX = 1.7978  # metallic 0, roughness 0, cos_o 0.001: see the test below


def test_pbr_albedo_sweep() -> None:
    """Base colour 1: glTF's BRDF conserves energy only where it is a conductor or seen head on.

    metallic 1 (F0 = 1: a conductor) and normal incidence stay ≤ 1; a dielectric part seen
    at grazing angles reflects more than it receives -- the (1 − F(VdotH)) weight of its
    Lambertian lobe ignores the energy the specular lobe took (glTF 2.0 Appendix B, not a
    bug of the twin): up to 1.80 at cos_o 0.001 and 1.001 already at cos_o 0.7."""
    albedo = {}
    for metallic in (0.0, 0.5, 1.0):
        for roughness in (0.0, 0.1, 0.3, 0.6, 1.0):
            for cos_o in (1.0, 0.7, 0.3, 0.05, 0.001):
                b = bsdf_of(Pbr((1, 1, 1), float(metallic), roughness), cos_o)
                albedo[metallic, roughness, cos_o] = directional_albedo(b, resolution=128)
    for (metallic, _, cos_o), value in albedo.items():
        assert (value >= 0.0).all()
        if metallic == 1.0 or cos_o == 1.0:
            assert (value <= 1.0 + 1e-4).all()
    worst = max(albedo, key=lambda key: albedo[key][0])
    assert worst == (0.0, 0.0, 0.001)
    np.testing.assert_allclose(albedo[worst], PBR_ALBEDO_MAX, atol=2e-4)
