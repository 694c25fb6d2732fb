"""set_uniform: a uniform the program must have is an error when absent; an optional one is skipped."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import fsgl
from fsgl.errors import FsglError
from fsgl.gl import ShaderLoader, create_headless_context
from fsgl.gl.bindings import BINDING_FREE
from fsgl.gl.shaders import programs_of
from fsgl.gl.uniforms import set_uniform
from fsgl.renderer import Renderer
from fsgl.resources import DEFAULT_SCENE
from fsgl.sampling.registry import SAMPLERS
from fsgl.visibility import MODES

KERNEL = """#version 430
layout(local_size_x = 1) in;
layout(std430, binding = BINDING_FREE_0) buffer Out { float result; };
uniform float scale;
uniform float unused;  // read by nothing: the compiler removes it
void main() { result = 2.0 * scale; }
"""


@pytest.fixture(scope="module")
def kernel(gl_ctx, tmp_path_factory):
    folder = tmp_path_factory.mktemp("uniforms")
    (folder / "scale.comp").write_text(KERNEL)
    return ShaderLoader(gl_ctx, folder).compute("scale.comp")


def test_a_misspelt_required_uniform_is_an_internal_error(kernel):
    assert "unused" not in kernel  # the premise: compiled away
    with pytest.raises(FsglError, match=r"^internal error: program scale\.comp has no uniform scael$"):
        set_uniform(kernel, "scael", 1.0)
    with pytest.raises(FsglError, match="has no uniform unused"):
        set_uniform(kernel, "unused", 1.0)  # absent is absent, however it came about


def test_a_present_uniform_is_set_and_an_absent_optional_one_skipped(gl_ctx, kernel):
    set_uniform(kernel, "scale", 1.5)
    set_uniform(kernel, "unused", 3.0, optional=True)
    set_uniform(kernel, "scale_typo", 3.0, optional=True)  # optional: the caller's word for it
    out = gl_ctx.buffer(reserve=4)
    try:
        out.bind_to_storage_buffer(BINDING_FREE)
        kernel.run(1)
        assert np.frombuffer(out.read(), np.float32)[0] == 3.0
    finally:
        out.release()


@pytest.fixture(scope="module")
def tiny_renderer(gl_ctx):
    scene = fsgl.load_scene(DEFAULT_SCENE)
    scene = replace(scene, camera=replace(scene.camera, width=32, height=24))
    renderer = Renderer(scene, ctx=gl_ctx)
    yield renderer
    renderer.release()


@pytest.mark.parametrize("mode", list(MODES))
def test_every_variant_has_its_required_uniforms(tiny_renderer, mode):
    """Every sampler's unmasked lighting program (aa=1) for ``mode``, and the mode's build
    passes: a required uniform missing would raise. The masked variants (aa=4's edge
    passes) are the regression suite's, which renders every sampler x mode with them
    (tests/test_regression.py): compiling them twice would cost the suite ~25 s."""
    for sampler in SAMPLERS:
        image = tiny_renderer.render(sampler, spp=4, visibility=mode, aa=1)
        assert image.shape == (24, 32, 3)


@pytest.fixture(scope="module")
def counting_renderer():
    """tiny_renderer's scene on a context of its own: the tests that count the programs a
    render compiles cannot see what other tests compiled on the shared one."""
    ctx = create_headless_context()
    scene = fsgl.load_scene(DEFAULT_SCENE)
    renderer = Renderer(replace(scene, camera=replace(scene.camera, width=32, height=24)), ctx=ctx)
    yield renderer
    renderer.release()
    ctx.release()


def test_m_is_a_uniform_except_where_it_sizes_arrays(counting_renderer):
    """One program serves every M of a sampler that reads M from the uniform pass_spp
    (glsl/sampling/pass_spp.glsl), the centre and the edge passes of an anti-aliased
    render among them; fs-mis and fs-product size arrays by M (Sampler.compiles_spp) and
    compile one program per M: M = 61 and 47, and their edge passes' 16 and 12."""
    assert {name for name, s in SAMPLERS.items() if s.compiles_spp} == {"fs-mis", "fs-product"}
    cache = programs_of(counting_renderer.ctx)
    for sampler in SAMPLERS:
        counting_renderer.render(sampler, spp=5, aa=4)
    before = len(cache)
    for sampler in SAMPLERS:
        for spp in (61, 47):
            counting_renderer.render(sampler, spp=spp, aa=4)
        assert len(cache) == before + (4 if SAMPLERS[sampler].compiles_spp else 0), sampler
        before = len(cache)


def test_a_sampler_that_reads_no_grid_has_one_program_for_every_grid(counting_renderer):
    """The grid's resolution is compiled only into the programs that read it
    (Sampler.reads_grid); a 12 x 40 grid compiles those anew."""
    cache = programs_of(counting_renderer.ctx)
    for sampler in SAMPLERS:
        counting_renderer.render(sampler, spp=4, aa=1)
    before = len(cache)
    for sampler in SAMPLERS:
        counting_renderer.render(sampler, spp=4, grid=(12, 40), aa=1)
        assert len(cache) == before + (1 if SAMPLERS[sampler].reads_grid else 0), sampler
        before = len(cache)


def test_the_tools_shadowless_variants_have_theirs(tiny_renderer):
    """tools/bench_speed.py and bench_visibility.py compile out the shadow test
    (Renderer.shadow_test = False: fsgl.visibility.none): such a program reads no structure
    and no shadow offset."""
    tiny_renderer.shadow_test = False
    try:
        for mode in MODES:
            for sampler in ("brdf", "fs"):  # random without a grid; a grid, not random
                tiny_renderer.render(sampler, spp=4, visibility=mode)
    finally:
        tiny_renderer.shadow_test = True
