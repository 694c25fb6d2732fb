"""Anti-aliasing (Renderer.render(aa=N)): aa=1 is centre shading, the default box-filters edge pixels only."""

from __future__ import annotations

import numpy as np
import pytest

from fsgl.edges import EDGE_TARGETS, edge_mask
from fsgl.errors import FsglError
from fsgl.metrics import relative_mse
from fsgl.model import load_scene
from fsgl.pass_plan import aa_positions
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE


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
