"""A Renderer's G-buffers kept across its renders (fsgl.gbuffer_cache): the images are
those of G-buffers drawn anew, bit for bit, and the cache keeps no more than its budget."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fsgl.gbuffer_cache import GBufferCache
from fsgl.passes.gbuffer_layout import BYTES_PER_PIXEL
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.scene import load_scene


@pytest.fixture(scope="module")
def renderer(gl_ctx):
    renderer = Renderer(load_scene(DEFAULT_SCENE).with_overrides(width=40, height=30), gl_ctx)
    yield renderer
    renderer.release()


class CountedDraws:
    """The renderer's G-buffer pass, counting its draws."""

    def __init__(self, renderer: Renderer) -> None:
        self.draw, self.count = renderer.gbuffer_pass.render, 0

    def __call__(self, *args):
        self.count += 1
        return self.draw(*args)


def fresh_cache(renderer: Renderer, max_bytes: int) -> CountedDraws:
    renderer.gbuffer_cache.clear()
    draws = CountedDraws(renderer)
    renderer.gbuffer_cache = GBufferCache(draws, max_bytes)
    return draws


@pytest.mark.parametrize("sampler, options", [
    ("fs-product", {"aa": 4}), ("brdf", {"aa": 1}), ("reference", {"pixel_filter": "box", "aa": 1}),
])
def test_a_view_rendered_again_shades_the_kept_g_buffers_to_the_same_image(renderer, sampler, options):
    uncached = fresh_cache(renderer, 0)
    first = renderer.render(sampler, 20, seed=1, **options)
    again = renderer.render(sampler, 20, seed=1, **options)
    assert np.array_equal(first, again)
    drawn_per_render = uncached.count // 2
    assert drawn_per_render >= 1

    cached = fresh_cache(renderer, 64 << 20)
    images = [renderer.render(sampler, 20, seed=1, **options) for _ in range(3)]
    assert all(np.array_equal(image, first) for image in images)
    assert cached.count == drawn_per_render  # the second and third renders drew none
    # Another seed and M: the same view, the same G-buffers.
    renderer.render(sampler, 10, seed=5, **options)
    assert cached.count == drawn_per_render


def test_another_view_draws_its_own(renderer):
    draws = fresh_cache(renderer, 64 << 20)
    camera = renderer.scene.camera
    renderer.render("brdf", 4, aa=1)
    moved = replace(camera, eye=(camera.eye[0] + 0.5, camera.eye[1], camera.eye[2]))
    image = renderer.render("brdf", 4, aa=1, camera=moved)
    assert draws.count == 2
    fresh_cache(renderer, 0)
    assert np.array_equal(image, renderer.render("brdf", 4, aa=1, camera=moved))


def test_the_cache_keeps_no_more_than_its_budget(renderer):
    one = 40 * 30 * BYTES_PER_PIXEL
    draws = fresh_cache(renderer, 2 * one)  # two G-buffers of this size
    renderer.render("fs-product", 10, aa=4)  # four positions: two kept afterwards
    assert draws.count == 4
    assert renderer.gbuffer_cache.kept == 2
    renderer.render("fs-product", 10, aa=4)
    assert renderer.gbuffer_cache.kept == 2
    # A box filter's passes each have their own jitter: never more than the budget kept.
    renderer.render("reference", 64, pixel_filter="box", aa=1)
    assert renderer.gbuffer_cache.kept <= 2
    fresh_cache(renderer, 64 << 20)
