"""Plant real bugs, one at a time, in a copy of the tree and check that the tests named for
each one fail: the suite's own guard against a speed-up that stops a test from testing.

    python tools/planted_bugs.py              # every plant (a few minutes)
    python tools/planted_bugs.py --only aa    # the plants whose name contains "aa"

First the named tests run on the unplanted copy (they must pass: a "catch" of a failing
test would prove nothing), then each plant's tests on its planted copy (they must fail).
Prints one line per plant and exits 1 if a test passed that should have failed.
docs/guide/testing.md lists the plants and the tests that catch them.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Plant:
    name: str
    path: str          # the file the bug goes into, relative to the root
    old: str           # text that must occur exactly once there
    new: str
    tests: tuple[str, ...]  # pytest node ids or files that must fail


PLANTS = (
    Plant("luminance-green-weight", "fsgl/shared_constants.py", "LUMINANCE_G = 0.7152", "LUMINANCE_G = 0.7",
          ("tests/test_regression.py::test_tight[exact-clear_sky-fs-product]",)),
    Plant("luminance-glsl-only", "glsl/common/constants.glsl",
          "vec3(LUMINANCE_R, LUMINANCE_G, LUMINANCE_B)", "vec3(LUMINANCE_R, LUMINANCE_R, LUMINANCE_B)",
          ("tests/test_samplers_gl.py::test_pixels_match_their_numpy_twin",)),
    Plant("fs-product-fixed-start", "glsl/sampling/fs_product.glsl",
          "precise float threshold = (float(m) + start) / float(pass_spp);",
          "precise float threshold = (float(m) + 0.5) / float(pass_spp);",
          ("tests/test_samplers_gl.py::test_pixels_match_their_numpy_twin",)),
    Plant("systematic-half-start", "glsl/sampling/systematic.glsl",
          "precise float threshold = (float(m) + start) * total;",
          "precise float threshold = (float(m) + 0.5 * start) * total;",
          ("tests/test_samplers_gl.py::test_pixels_match_their_numpy_twin",
           "tests/test_materials_gl.py::test_light_block_samples_match_their_numpy_twin")),
    Plant("light-block-density-dropped", "glsl/sampling/fs_mis_light_blocks.glsl",
          "    if (fs_mis_lights == 0 || !(fs_mis_light_total > 0.0)) return 0.0;",
          "    return 0.0;",
          ("tests/test_materials_gl.py::test_light_block_samples_match_their_numpy_twin",)),
    Plant("fs-mis-floor-changed", "fsgl/shared_constants.py", "FS_MIS_GLOSSY_FLOOR = 0.5", "FS_MIS_GLOSSY_FLOOR = 0.25",
          ("tests/test_regression.py::test_tight[glossy-exact-overcast-fs-mis]",)),
    Plant("emitter-vertex-alpha-ignored", "glsl/lighting/emitters.glsl",
          "float a = coverage.z * dot(vec3(1.0 - b.x - b.y, b.x, b.y), corner_alpha) *",
          "float a = coverage.z *",
          ("tests/test_emitters.py::test_a_cut_out_emitter_takes_its_vertex_alphas_as_the_camera_does",)),
    Plant("voxels-of-cut-out-texels", "glsl/visibility/voxel/voxelize.comp",
          "            if (record >= 0 && !voxel_covers(record, v0, v1 - v0, v2 - v0, centre)) continue;",
          "",
          ("tests/test_alpha.py::test_approximate_shadows_have_the_masks_holes",)),
    Plant("cube-faces-of-cut-out-texels", "glsl/visibility/cube/face.frag",
          "    if (cut_out_material >= 0 && !cut_out_covers(cut_out_of(cut_out_material, v_alpha, v_uv))) discard;",
          "",
          ("tests/test_alpha.py::test_approximate_shadows_have_the_masks_holes",)),
    Plant("unnamed-materials-unmatched", "fsgl/gltf_json.py",
          "        return candidates[0] if candidates and all(m == candidates[0] for m in candidates) else None",
          "        return None",
          ("tests/test_gltf_render.py::test_unnamed_materials_are_refined_by_what_they_hold",)),
    Plant("cube-shadow-offset-zero", "fsgl/passes/lighting.py",
          'set_uniform(program, "shadow_offset", self.cube_shadow_offset,',
          'set_uniform(program, "shadow_offset", 0.0,',
          ("tests/test_visibility.py::test_an_unoccluded_point_sees_everything",)),
    Plant("exact-shadow-offset-zero", "glsl/gbuffer/gbuffer.frag",
          "float(material_kind), face_offsets[primitive_base + gl_PrimitiveID]);",
          "float(material_kind), 0.0);",
          ("tests/test_visibility.py::test_an_unoccluded_point_sees_everything",
           "tests/test_shadow_offset.py::test_a_surface_far_from_the_origin_does_not_shadow_itself")),
    Plant("shadow-offset-of-the-scene", "fsgl/geometry.py",
          "        return shadow_offsets(self.triangles)",
          "        return np.full(len(self.mesh.faces), 1e-4 * np.linalg.norm(np.ptp(self.bounds, axis=0)), np.float32)",
          ("tests/test_shadow_offset.py::test_a_shadow_stays_where_its_caster_puts_it_on_a_large_ground",)),
    Plant("uv-set-1-ignored-by-the-gbuffer", "fsgl/passes/gbuffer_materials.py",
          'set_uniform(program, "material_uv_sets", uv_sets)', 'set_uniform(program, "material_uv_sets", 0)',
          ("tests/test_uv_sets.py::test_base_colour_on_set_1_and_emission_on_set_0_each_land_where_their_set_says",)),
    Plant("specular-glossiness-diffuse-unweighted", "glsl/materials/bsdf.glsl",
          "if (s.kind == MATERIAL_SPECULAR_GLOSSINESS) return (1.0 - bsdf_fresnel(s, cos_d)) * s.color;",
          "if (s.kind == MATERIAL_SPECULAR_GLOSSINESS) return s.color;",
          ("tests/test_specular_glossiness.py::test_where_the_conversion_is_exact_it_renders_as_that_pbr",)),
    Plant("specular-glossiness-texture-linear", "fsgl/materials/material.py",
          'return TEXTURE_SLOTS[slot] or (slot == "metallic_roughness" and isinstance(material, SpecularGlossiness))',
          "return TEXTURE_SLOTS[slot]",
          ("tests/test_specular_glossiness.py::test_the_gbuffer_holds_its_textured_values",)),
    Plant("broad-lobe-weighted-as-lambertian", "glsl/sampling/fs_product.glsl",
          "incoming * bsdf_eval(s, w) / pdf;", "incoming * (cos_w * INV_PI / pdf) * s.color;",
          ("tests/test_materials_gl.py::test_glossy_pixels_match_their_numpy_twin[fs-product-rough-pbr]",)),
    Plant("broad-lobes-take-fs-mis", "fsgl/shared_constants.py",
          "PRODUCT_GLOSSY_MIN_ALPHA = 0.17", "PRODUCT_GLOSSY_MIN_ALPHA = 2.0",
          ("tests/test_materials_gl.py::test_fs_product_is_less_noisy_than_fs_mis_on_a_broad_lobe",)),
    Plant("cut-outs-read-set-0", "fsgl/geometry.py",
          "            if texture is not None and texture.uv_set != 0:", "            if False:",
          ("tests/test_uv_sets.py::test_a_masks_shadow_has_the_holes_of_its_own_set",
           "tests/test_uv_sets.py::test_an_emitters_coverage_reads_its_own_set")),
    Plant("shadow-offset-not-scaled", "fsgl/geometry.py",
          "SHADOW_OFFSET_ULPS * FLOAT32_ULP * largest",
          "SHADOW_OFFSET_ULPS * FLOAT32_ULP * np.minimum(largest, 1.0)",
          ("tests/test_shadow_offset.py::test_a_surface_far_from_the_origin_does_not_shadow_itself",)),
    Plant("aa-edge-weight", "fsgl/renderer.py",
          "image[edges] = (image[edges] + edge_sum / len(plan.edges[0])) / settings.aa",
          "image[edges] = (image[edges] + edge_sum / len(plan.edges[0])) / (settings.aa + 1)",
          ("tests/test_aa.py::test_an_edge_pixel_is_the_mean_of_what_its_positions_see_in_a_furnace",)),
    Plant("point-aovs-of-the-first-position", "fsgl/aovs.py",
          "        if (float(jitter[0]), float(jitter[1])) == self.point:\n",
          "        if not self.count:\n",
          ("tests/test_aov.py::test_a_renders_point_aovs_are_its_pixel_centres_and_box_aovs_its_positions",)),
    Plant("box-aovs-of-the-first-position-only", "fsgl/aovs.py",
          "        if box:\n            reads = _reads(gbuffer, box)\n",
          "        if box and not self.count:\n            reads = _reads(gbuffer, box)\n",
          ("tests/test_aov.py",)),
    Plant("gbuffer-cache-ignores-the-jitter", "fsgl/gbuffer_cache.py",
          "key = (camera_key(camera), (float(jitter[0]), float(jitter[1])), drawn, float(footprint_scale))",
          "key = (camera_key(camera), drawn, float(footprint_scale))",
          ("tests/test_gbuffer_cache.py",)),
    Plant("ply-big-endian-read-as-little", "fsgl/ply.py",
          '"binary_big_endian": ">"', '"binary_big_endian": "<"',
          ("tests/test_ply.py",)),
    Plant("sah-takes-the-worst-split", "fsgl/visibility/bvh_build.py",
          "candidate = np.argmin(cost, axis=1)", "candidate = np.argmax(cost, axis=1)",
          ("tests/test_bvh.py::test_the_cluster_tree_isolates_large_triangles",)),
    Plant("bvh-node-texels-overlap", "glsl/visibility/bvh.glsl",
          "texelFetch(bvh_nodes, 2 * node + k)", "texelFetch(bvh_nodes, node + k)",
          ("tests/test_bvh.py::test_rays_match_brute_force",)),
    Plant("bvh-stack-refills-the-wrong-entry", "glsl/visibility/bvh.glsl",
          "bvh_stack_deep[s.size - BVH_STACK_REGISTERS - 1]", "bvh_stack_deep[s.size - BVH_STACK_REGISTERS]",
          ("tests/test_bvh.py::test_rays_match_brute_force",)),
    Plant("image-textures-padded-to-powers-of-two", "fsgl/gl/texel_textures.py",
          "while n & (n - 1) == 0:  # 1, 2, 4, 8, ...", "while n & (n - 1) != 0:  # the next power of two",
          ("tests/test_texel_textures.py",)),
    Plant("program-cache-ignores-defines", "fsgl/gl/shaders.py",
          'key = ("compute", src.text)', 'key = ("compute", name)',
          ("tests/test_shaders.py",)),
    Plant("batch-rerun-redoes-finished-jobs", "fsgl/batch/run.py",
          "todo = [job for job in batch.jobs if not is_finished(records.get(job.id), job, outputs, folder)]",
          "todo = list(batch.jobs)",
          ("tests/test_batch.py::test_an_interrupted_batch_keeps_what_it_finished_and_a_rerun_completes_it",)),
    Plant("sigterm-exits-as-sigint", "fsgl/cli.py",
          'return 128 + int(getattr(interrupt, "signum", signal.SIGINT))', "return 128 + int(signal.SIGINT)",
          ("tests/test_robustness.py::test_interrupted_render_exits_mid_render_and_writes_nothing",)),
    Plant("opencv-rotation-transposed", "fsgl/dataset/poses.py",
          "rotation = np.stack([right, -up, forward])", "rotation = np.stack([right, -up, forward]).T",
          ("tests/test_dataset.py::test_back_projected_depth_lands_on_the_surface_by_both_pose_files",
           "tests/test_dataset.py::test_a_surface_point_seen_from_two_views_lands_on_itself")),
    Plant("opencv-principal-point-half-a-pixel-off", "fsgl/dataset/poses.py",
          "camera.width / 2.0 - 0.5", "camera.width / 2.0",
          ("tests/test_dataset.py::test_back_projected_depth_lands_on_the_surface_by_both_pose_files",)),
    Plant("bop-pose-without-the-objects-rotation", "fsgl/dataset/poses.py",
          "return view_rotation @ rotation, (", "return view_rotation, (",
          ("tests/test_dataset.py::test_bop_poses_project_the_written_models_onto_their_masks",)),
    Plant("visible-fraction-of-the-frame-not-the-object-alone", "fsgl/dataset/masks.py",
          "alone = object_map([index]) == index", "alone = visible",
          ("tests/test_dataset.py::test_bop_poses_project_the_written_models_onto_their_masks",)),
    Plant("transparent-background-draws-the-backdrop", "fsgl/renderer.py",
          "else tuple(k for k, obj in enumerate(objects) if not obj.backdrop)", "else None",
          ("tests/test_background.py::test_a_models_ground_is_not_drawn_and_still_casts_its_shadows",)),
    Plant("float-textures-cut-to-8-bits", "fsgl/passes/gbuffer_materials.py",
          "if texture.pixels.dtype == np.uint8:", "if True:",
          ("tests/test_gltf_render.py::test_an_emissive_exr_of_8_renders_8_under_a_black_sky",)),
    Plant("ply-vertex-colours-not-srgb-decoded", "fsgl/mesh.py",
          "linear = source.lower().split(\":\")[0].endswith((\".glb\", \".gltf\"))", "linear = True",
          ("tests/test_vertex_colors.py::test_a_ply_s_colours_are_its_albedo_srgb_decoded",)),
    Plant("single-sided-culls-the-front", "fsgl/passes/gbuffer.py",
          'self.ctx.front_face, self.ctx.cull_face = "ccw", "back"', 'self.ctx.front_face, self.ctx.cull_face = "ccw", "front"',
          ("tests/test_gltf_render.py::test_a_single_sided_material_is_culled_from_behind_for_the_camera",)),
    Plant("voxel-shadow-rays-past-the-light", "glsl/visibility/voxel.glsl",
          "min(min(tmax.x, min(tmax.y, tmax.z)), t_max / voxel_size)", "min(tmax.x, min(tmax.y, tmax.z))",
          ("tests/test_lights.py::test_shadow_rays_stop_at_the_light[voxel]",)),
    Plant("spot-ramp-not-squared", "glsl/lighting/punctual.glsl", "falloff *= s_cone * s_cone;", "falloff *= s_cone;",
          ("tests/test_lights.py::test_a_light_gives_its_irradiance_exactly[spot]",)),
    Plant("cut-out-fragments-kept", "glsl/gbuffer/gbuffer.frag",
          "if (!covered(at, vertex_colored ? v_color.a : 1.0, primitive_base + gl_PrimitiveID)) discard;",
          "covered(at, 1.0, 0);",
          ("tests/test_alpha.py::test_a_masks_holes_show_what_is_behind_and_its_shadow_has_them_too",)),
    Plant("shadow-rays-ignore-coverage", "glsl/visibility/bvh.glsl",
          "return coverage == 0.0 || bvh_covers(int(coverage) - 1, uv);", "return true;",
          ("tests/test_alpha.py::test_a_masks_holes_show_what_is_behind_and_its_shadow_has_them_too",
           "tests/test_alpha.py::test_blend_at_half_covers_half_for_the_camera_and_the_lamp")),
    Plant("emitter-without-its-cosine", "glsl/lighting/emitters.glsl",
          "sum += le * f_cos * (abs(cos_y) * area / (d2 * probability));", "sum += le * f_cos * (area / (d2 * probability));",
          ("tests/test_emitters.py::test_a_panel_lights_the_ground_by_its_irradiance",
           "tests/test_emitters.py::test_an_emissive_room_is_a_furnace")),
    Plant("gltf-light-shines-along-plus-z", "fsgl/gltf_lights.py", "-placed[:, 2]", "placed[:, 2]",
          ("tests/test_lights.py::test_gltf_lights_are_placed_by_their_nodes",)),
    Plant("footprint-from-the-quad", "glsl/gbuffer/footprint.glsl",
          "return finite ? TexturePoint(uv, axes.xy, axes.zw) : quad;", "return quad;",
          ("tests/test_footprint.py::test_the_footprint_is_where_the_neighbouring_rays_meet_the_triangle",)),
    Plant("footprint-filtered-isotropically", "glsl/gbuffer/material.glsl",
          "    int probes = int(clamp(ceil(ratio), 1.0, float(MAX_ANISOTROPY)));", "    int probes = 1;",
          ("tests/test_footprint.py::test_a_grazing_footprint_is_filtered_along_its_major_axis_only",)),
    Plant("footprint-scale-ignored", "fsgl/passes/gbuffer.py",
          'set_uniform(program, "footprint_scale", float(footprint_scale), optional=True)',
          'set_uniform(program, "footprint_scale", 1.0, optional=True)',
          ("tests/test_footprint.py::test_lookups_filter_their_share_of_the_pixel",)),
    Plant("large-m-in-one-pass", "fsgl/pass_plan.py",
          "        pass_spp = math.ceil(total_spp / math.ceil(total_spp / MAX_PASS_SPP))", "        pass_spp = total_spp",
          ("tests/test_gl_render.py::test_a_large_m_is_rendered_whole",)),
    Plant("gutters-left-black", "fsgl/passes/uv_islands.py",
          "        if fills[layout] is not None:", "        if False:",
          ("tests/test_footprint.py::test_no_pixel_of_a_seamed_strip_is_darker_than_its_islands",)),
    Plant("edges-of-geometry-only", "fsgl/passes/edge_pass.py",
          "def mask(self, gbuffers: Sequence[GBuffer], shading: bool = True)",
          "def mask(self, gbuffers: Sequence[GBuffer], shading: bool = False)",
          ("tests/test_aa.py::test_a_textures_colour_boundary_inside_a_surface_is_box_filtered",)),
    Plant("sampled-radiance-from-the-direction", "glsl/sampling/fs_product.glsl",
          "vec3 incoming = e.radiance * visibility(s, w);", "vec3 incoming = env_radiance(w) * visibility(s, w);",
          ("tests/test_samplers_gl.py::test_a_sampled_points_radiance_is_read_where_its_density_was",)),
    Plant("edge-pass-forgets-a-neighbour", "glsl/edges/edges.frag",
          "|| neighbour_differs(a, texel, ivec2(0, 1)) || neighbour_differs(a, texel, ivec2(0, -1));",
          "|| neighbour_differs(a, texel, ivec2(0, 1));",
          ("tests/test_aa.py::test_gpu_edge_pass_is_the_numpy_mask",)),
    Plant("edge-pass-fused-cosine", "glsl/edges/edges.frag",
          "bool turned = normal_cos(a, b) < EDGE_COS_NORMAL;", "bool turned = dot(a.normal, b.normal) < EDGE_COS_NORMAL - 0.01;",
          ("tests/test_aa.py::test_gpu_edge_pass_is_the_numpy_mask",)),
    Plant("pixel-mask-tiles-upside-down", "fsgl/passes/pixel_mask.py",
          "padded[:h, :w] = pixels[::-1]  # GL rows: row 0 at the bottom", "padded[:h, :w] = pixels",
          ("tests/test_aa.py::test_a_masked_pass_shades_exactly_its_pixels_as_the_whole_pass_does",)),
    Plant("product-weight-direction-mirrored", "fsgl/product_tables.py",
          "of_phi = np.stack([np.sin(phi), np.ones(w), -np.cos(phi)], -1)", "of_phi = np.stack([np.sin(phi), np.ones(w), np.cos(phi)], -1)",
          ("tests/test_fs_product.py::test_cosine_weight_is_the_blocks_rms_cosine_and_positive_wherever_the_bin_sees_it",)),
    Plant("cdf-guide-misses-its-last-step", "glsl/common/cdf_search.glsl",
          "int steps_ = int(GUIDE((GUIDE_OFFSET) + k_ + 1)) + 1 - first_, found_;",
          "int steps_ = int(GUIDE((GUIDE_OFFSET) + k_ + 1)) - first_, found_;",
          ("tests/test_cdf_guide.py::test_the_glsl_guided_search_finds_what_the_whole_search_finds",)),
    Plant("cdf-guide-counts-the-first-step", "fsgl/cdf_guide.py",
          "    bins = np.ceil(cdfs[:, 1:] * np.float32(cells))", "    bins = np.floor(cdfs[:, 1:] * np.float32(cells))",
          ("tests/test_cdf_guide.py::test_the_guide_holds_the_searches_answers_at_its_points",)),
    Plant("bvh-slabs-not-widened", "glsl/visibility/bvh.glsl",
          "const float BVH_SLAB_SLACK = 1e-6;", "const float BVH_SLAB_SLACK = 0.0;",
          ("tests/test_bvh.py::test_a_box_test_never_misses_a_box_that_the_ray_touches",)),
    Plant("reference-at-pixel-centres", "fsgl/sampling/registry.py",
          """            pixel_filter="box"),""", """            pixel_filter="center"),""",
          ("tests/test_aa.py::test_reference_integrates_every_pixels_box_by_default",)),
)


def copy_tree(target: Path) -> None:
    """The tracked and untracked-but-not-ignored files of the checkout (as CI sees them)."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                            capture_output=True).stdout.split(b"\0")
    for name in filter(None, listed):
        source = ROOT / name.decode()
        if source.is_file():
            (target / name.decode()).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, target / name.decode())


def run_tests(tree: Path, tests: tuple[str, ...]) -> bool:
    """Whether ``tests`` pass in ``tree`` (its fsgl imported, not the installed one)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    result = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                            cwd=tree, env=env, capture_output=True, text=True)
    return result.returncode == 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--only", help="plants whose name contains this")
    args = parser.parse_args()
    plants = [p for p in PLANTS if args.only is None or args.only in p.name]
    with tempfile.TemporaryDirectory(prefix="fsgl-plants-") as folder:
        tree = Path(folder) / "fsgl"
        copy_tree(tree)
        every_test = tuple(dict.fromkeys(t for plant in plants for t in plant.tests))
        if not run_tests(tree, every_test):
            print("the named tests fail without any plant: fix them first", file=sys.stderr)
            return 1
        missed = []
        for plant in plants:
            path = tree / plant.path
            original = path.read_text(encoding="utf-8")
            if original.count(plant.old) != 1:
                print(f"{plant.name}: its text is not in {plant.path} exactly once; update the plant", file=sys.stderr)
                return 1
            path.write_text(original.replace(plant.old, plant.new), encoding="utf-8")
            try:
                caught = not run_tests(tree, plant.tests)
            finally:
                path.write_text(original, encoding="utf-8")
            print(f"{'caught' if caught else 'MISSED'}  {plant.name:34s} {' '.join(plant.tests)}", flush=True)
            if not caught:
                missed.append(plant.name)
    print(f"{len(plants) - len(missed)} of {len(plants)} planted bugs caught")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
