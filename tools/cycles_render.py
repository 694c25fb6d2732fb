"""Render fsgl views with Blender's Cycles: run by Blender's Python (bpy), not fsgl's.

    /path/to/bpy-venv/bin/python tools/cycles_render.py JOB.json
    /path/to/bpy-venv/bin/python tools/cycles_render.py --serve JOB.json   # renders asked on stdin

tools/bench_cycles.py writes the job and reads what this writes; fsgl is not imported
here (bpy's Python has none), so the job carries everything in fsgl's world (right-handed,
+Y up, docs/conventions.md 2):

    {"model": "m.glb" or null,            # a glTF, imported with Blender's importer
     "model_matrix": 4x4 rows,            # fsgl world from the glTF file's own (scene) space
     "ground": {"vertices": [[x, y, z]...], "faces": [[i, j, k]...], "albedo": [r, g, b]} or null,
     "environment": {"path": "map.exr", "rotation_deg": 0, "scale": 1, "lookup": "texture" or "exact"},
     "cameras": [{"eye", "target", "up", "fov_y", "width", "height"}...],
     "renders": [{"camera": 0, "samples": 16, "seed": 1, "name": "v0-s16"}...],
     "threads": 2, "output": "folder",
     "transparent_bounces": 0}            # optional: through alpha (MASK, BLEND) surfaces

With --serve the job's renders are asked one a line on stdin instead, each {"camera",
"samples", "seed", "name"}, and each is answered on stdout, when done, by a line
"cycles_render: " + its entry of result.json: the caller can time its own renders in
between (tools/bench_cycles.py takes turns, so that both see the same load).

Each render is written as OUTPUT/NAME.exr (linear float32 RGB, row 0 at the top) and
OUTPUT/result.json lists them with the wall and CPU seconds of bpy's render call (the scene is
set up and rendered once, untimed, before the first; persistent data keeps it between
renders, so a timed render is the camera's update and the sampling), and the model's
world box in fsgl's coordinates (the caller checks that the import placed it as fsgl does).

What Cycles is set to: CPU, `max_bounces` 0 and every per-kind bounce 0 (fsgl's direct
light: at the first hit a light sample of the world and a BSDF sample whose ray may
reach the world, combined by Cycles' MIS; a surface that ray hits ends it), no clamping, no
light threshold, no adaptive sampling, no denoising, a box pixel filter 1 pixel wide,
a fixed seed per render, film exposure 1 (x1) and view transform Standard (the EXR holds
scene-linear radiance either way). Blender's default sampling pattern is kept.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterator

import bpy
import numpy as np
from mathutils import Matrix

# fsgl world (x, y, z) -> Blender's Z-up world (x, -z, y): what Blender's glTF importer does
# to a glTF's +Y-up coordinates (a proper rotation, +90 degrees about X).
TO_BLENDER = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
# Blender's equirect puts u = 0.5 at +X and u = 0.25 at +Y (fsgl's -Z); fsgl's u = 0 is -Z
# and u = 1/4 is +X: the lookup direction turns by +90 degrees about Z, less the map's rotation
# (fsgl looks up R_y(-rotation) d; +Y in fsgl is +Z here, turning the same way).
SKY_TURN_DEG = 90.0
ANSWER = "cycles_render: "  # --serve: the mark of the line that answers a request


def blender_vector(v: Any) -> tuple[float, float, float]:
    return tuple(float(c) for c in TO_BLENDER @ np.asarray(v, np.float64))  # type: ignore[return-value]


def blender_matrix(fsgl_matrix: Any) -> Matrix:
    """A 4x4 map of fsgl's world written in Blender's: C M C^-1."""
    c = np.eye(4)
    c[:3, :3] = TO_BLENDER
    return Matrix((c @ np.asarray(fsgl_matrix, np.float64) @ c.T).tolist())


def empty_scene() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def import_model(path: str, fsgl_matrix: Any) -> list[bpy.types.Object]:
    """The glTF's objects, placed by ``fsgl_matrix`` (fsgl's world from the file's)."""
    before = set(bpy.data.objects)
    bpy.ops.import_scene.gltf(filepath=path)
    new = [obj for obj in bpy.data.objects if obj not in before]
    place = blender_matrix(fsgl_matrix)
    for obj in new:
        if obj.parent is None:  # children follow their parents
            obj.matrix_world = place @ obj.matrix_world
        if obj.type in ("CAMERA", "LIGHT"):
            bpy.data.objects.remove(obj)  # a glTF's own cameras and punctual lights are not fsgl's
    return [obj for obj in bpy.data.objects if obj.type == "MESH"]


def model_box(objects: list[bpy.types.Object]) -> list[list[float]]:
    """The meshes' world box in fsgl's coordinates (lo, hi)."""
    bpy.context.view_layer.update()
    points = []
    for obj in objects:
        world = np.array(obj.matrix_world)
        local = np.array([v.co for v in obj.data.vertices], np.float64).reshape(-1, 3)
        points.append(local @ world[:3, :3].T + world[:3, 3])
    fsgl = np.concatenate(points) @ TO_BLENDER  # rows times C: C^T v = C^-1 v
    return [fsgl.min(axis=0).tolist(), fsgl.max(axis=0).tolist()]


def add_ground(ground: dict[str, Any]) -> None:
    """The ground's world-space triangles with a Lambertian (Diffuse BSDF) of its albedo."""
    mesh = bpy.data.meshes.new("ground")
    mesh.from_pydata([blender_vector(v) for v in ground["vertices"]], [], [tuple(f) for f in ground["faces"]])
    material = bpy.data.materials.new("ground")
    material.use_nodes = True
    nodes = material.node_tree.nodes
    nodes.clear()
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (*ground["albedo"], 1.0)
    diffuse.inputs["Roughness"].default_value = 0.0  # Lambert
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(diffuse.outputs["BSDF"], output.inputs["Surface"])
    mesh.materials.append(material)
    bpy.context.scene.collection.objects.link(bpy.data.objects.new("ground", mesh))


def set_world(environment: dict[str, Any]) -> None:
    """The map, looked up as fsgl looks it up (docs/conventions.md 3), by ``lookup``:
    "texture", Blender's Environment Texture node (how Blender is used; its rows lie half a
    texel from fsgl's), or "exact", the same (u, v) by math nodes into an Image Texture."""
    world = bpy.data.worlds.new("fsgl")
    bpy.context.scene.world = world
    world.use_nodes = True
    tree = world.node_tree
    tree.nodes.clear()
    coords = tree.nodes.new("ShaderNodeTexCoord")
    mapping = tree.nodes.new("ShaderNodeMapping")
    mapping.vector_type = "POINT"
    mapping.inputs["Rotation"].default_value = (0.0, 0.0, math.radians(SKY_TURN_DEG - environment["rotation_deg"]))
    tree.links.new(coords.outputs["Generated"], mapping.inputs["Vector"])  # a world's Generated: the ray direction
    image = bpy.data.images.load(environment["path"])
    image.colorspace_settings.name = "Linear Rec.709"
    if environment.get("lookup", "texture") == "exact":
        texture = tree.nodes.new("ShaderNodeTexImage")
        texture.extension = "REPEAT"  # u wraps; the rows never leave [first, last] centre
        tree.links.new(exact_uv(tree, mapping.outputs["Vector"], image.size[1]), texture.inputs["Vector"])
    else:
        texture = tree.nodes.new("ShaderNodeTexEnvironment")
        texture.projection = "EQUIRECTANGULAR"
        tree.links.new(mapping.outputs["Vector"], texture.inputs["Vector"])
    texture.interpolation = "Linear"  # bilinear, as fsgl's
    texture.image = image
    background = tree.nodes.new("ShaderNodeBackground")
    background.inputs["Strength"].default_value = float(environment["scale"])
    output = tree.nodes.new("ShaderNodeOutputWorld")
    tree.links.new(texture.outputs["Color"], background.inputs["Color"])
    tree.links.new(background.outputs["Background"], output.inputs["Surface"])


def exact_uv(tree: bpy.types.NodeTree, direction: bpy.types.NodeSocket, rows: int) -> bpy.types.NodeSocket:
    """Image coordinates of fsgl's bilinear lookup for a (turned) direction: u as Blender's
    equirect's, 1/2 - atan2(y, x) / 2pi, and the row coordinate v (H - 1), v = acos(z) / pi
    from the top row; Blender's rows count from the bottom at t H - 1/2, so
    t = (H - 1/2 - v (H - 1)) / H."""
    def math_node(operation: str, *inputs: Any) -> bpy.types.NodeSocket:
        node = tree.nodes.new("ShaderNodeMath")
        node.operation = operation
        for socket, value in zip(node.inputs, inputs):
            if isinstance(value, bpy.types.NodeSocket):
                tree.links.new(value, socket)
            else:
                socket.default_value = value
        return node.outputs["Value"]

    xyz = tree.nodes.new("ShaderNodeSeparateXYZ")
    tree.links.new(direction, xyz.inputs["Vector"])
    x, y, z = (xyz.outputs[axis] for axis in "XYZ")
    u = math_node("MULTIPLY_ADD", math_node("ARCTAN2", y, x), -1.0 / (2.0 * math.pi), 0.5)
    v = math_node("DIVIDE", math_node("ARCCOSINE", math_node("MINIMUM", math_node("MAXIMUM", z, -1.0), 1.0)), math.pi)
    t = math_node("MULTIPLY_ADD", v, -(rows - 1.0) / rows, (rows - 0.5) / rows)
    uv = tree.nodes.new("ShaderNodeCombineXYZ")
    tree.links.new(u, uv.inputs["X"])
    tree.links.new(t, uv.inputs["Y"])
    return uv.outputs["Vector"]


def set_cycles(scene: bpy.types.Scene, threads: int, transparent_bounces: int = 0) -> None:
    scene.render.engine = "CYCLES"
    cycles = scene.cycles
    cycles.device = "CPU"
    for bounces in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                    "volume_bounces", "transparent_max_bounces"):
        setattr(cycles, bounces, 0)  # direct light only
    # Alpha (a glTF's MASK or BLEND: Principled alpha) passes a ray on through a transparent
    # bounce; fsgl's cut-out surfaces let camera and shadow rays through (tools/check_cycles_alpha.py).
    cycles.transparent_max_bounces = transparent_bounces
    cycles.sample_clamp_direct = cycles.sample_clamp_indirect = 0.0
    cycles.light_sampling_threshold = 0.0
    cycles.blur_glossy = 0.0
    cycles.use_adaptive_sampling = False
    cycles.use_denoising = False
    cycles.pixel_filter_type = "BOX"
    cycles.filter_width = 1.0
    cycles.use_animated_seed = False
    cycles.film_exposure = 1.0
    scene.render.film_transparent = False
    scene.render.use_persistent_data = True  # renders after the first update the camera only
    scene.render.threads_mode = "FIXED"
    scene.render.threads = threads
    scene.render.resolution_percentage = 100
    scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_depth = "32"
    settings.exr_codec = "ZIP"


def add_camera(scene: bpy.types.Scene) -> bpy.types.Object:
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.data.sensor_fit = "VERTICAL"
    return camera


def point_camera(scene: bpy.types.Scene, camera: bpy.types.Object, view: dict[str, Any]) -> None:
    """fsgl's pinhole (docs/conventions.md 4): Blender's camera looks along its -Z, up its +Y."""
    eye, target = np.asarray(view["eye"], np.float64), np.asarray(view["target"], np.float64)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, view["up"])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    world = np.eye(4)
    world[:3, 0], world[:3, 1], world[:3, 2] = (TO_BLENDER @ v for v in (right, up, -forward))
    world[:3, 3] = TO_BLENDER @ eye
    camera.matrix_world = Matrix(world.tolist())
    camera.data.angle_y = math.radians(view["fov_y"])
    distance = float(np.linalg.norm(target - eye))
    camera.data.clip_start, camera.data.clip_end = 1e-3 * distance, 1e4 * distance
    scene.render.resolution_x, scene.render.resolution_y = int(view["width"]), int(view["height"])


def render(scene: bpy.types.Scene, samples: int, seed: int) -> tuple[float, float]:
    """Render the scene's camera; the wall and CPU seconds (all threads) of the render call."""
    scene.cycles.samples = samples
    scene.cycles.seed = seed
    wall, cpu = time.perf_counter(), time.process_time()
    bpy.ops.render.render(write_still=False)
    return time.perf_counter() - wall, time.process_time() - cpu


def build(job: dict[str, Any]) -> tuple[bpy.types.Scene, bpy.types.Object, list[bpy.types.Object]]:
    """The job's scene, set up and rendered once (untimed: the first sync builds the BVH,
    loads the images and the world's importance map); its camera and model objects."""
    scene = empty_scene()
    set_cycles(scene, int(job["threads"]), int(job.get("transparent_bounces", 0)))
    model = import_model(job["model"], job["model_matrix"]) if job.get("model") else []
    if job.get("ground"):
        add_ground(job["ground"])
    set_world(job["environment"])
    camera = add_camera(scene)
    point_camera(scene, camera, job["cameras"][0])
    render(scene, 1, 0)
    return scene, camera, model


def render_item(scene: bpy.types.Scene, camera: bpy.types.Object, job: dict[str, Any],
                item: dict[str, Any]) -> dict[str, Any]:
    """One render of the job's list (or of a request): timed, then written (untimed)."""
    point_camera(scene, camera, job["cameras"][item["camera"]])
    seconds, cpu_seconds = render(scene, int(item["samples"]), int(item["seed"]))
    path = Path(job["output"]) / f"{item['name']}.exr"
    bpy.data.images["Render Result"].save_render(filepath=str(path), scene=scene)
    return {**item, "seconds": seconds, "cpu_seconds": cpu_seconds, "file": str(path)}


def requests() -> Iterator[dict[str, Any]]:
    """--serve: one render request a line of stdin, until it closes."""
    for line in sys.stdin:
        if line.strip():
            yield json.loads(line)


def run(job: dict[str, Any], serve: bool) -> dict[str, Any]:
    Path(job["output"]).mkdir(parents=True, exist_ok=True)
    scene, camera, model = build(job)
    done = []
    for item in requests() if serve else job["renders"]:
        done.append(render_item(scene, camera, job, item))
        if serve:  # Blender writes its log to stdout too: the answer is the line with the mark
            print(ANSWER + json.dumps(done[-1]), flush=True)
    return {"blender": bpy.app.version_string, "threads": scene.render.threads,
            "sampling_pattern": scene.cycles.sampling_pattern,
            "model_box": model_box(model) if model else None, "renders": done}


def main() -> None:
    arguments = sys.argv[1:]
    serve = "--serve" in arguments
    paths = [a for a in arguments if a != "--serve"]
    if len(paths) != 1:
        raise SystemExit("usage: python tools/cycles_render.py [--serve] JOB.json")
    job = json.loads(Path(paths[0]).read_text())
    result = run(job, serve)
    Path(job["output"], "result.json").write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
