"""Data sets (fsgl/dataset): camera sets, poses other tools load, masks and boxes.

The proofs are geometric: every view's depth AOV back-projected through the intrinsics and
poses the data set wrote lands on the G-buffer's own world positions, and a surface point
seen in one view lands on itself in another; the COCO file decodes to the object-id AOV;
the BOP pose projects the written model onto its mask.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest

from fsgl.batch import load_spec, run_batch
from fsgl.batch.manifest import MANIFEST_NAME
from fsgl.dataset.cameras import Framing, SetTable, orbit, random_views, sphere
from fsgl.errors import FsglError
from fsgl.gltf_cameras import gltf_cameras
from fsgl.gltf_json import read_json
from fsgl.model import load_scene, up_rotation
from fsgl.resources import ASSETS_DIR

from gltf_files import glb_bytes

pytestmark = pytest.mark.xdist_group("dataset")  # the batch's GL workers, one module at a time

SIZE = 48
# Turned 30 degrees about +Y and stretched: its BOP pose is the rigid part, its model the rest.
CRATE_MATRIX = np.array([[math.cos(math.pi / 6), 0, math.sin(math.pi / 6), 0], [0, 1, 0, 0.3],
                         [-math.sin(math.pi / 6), 0, math.cos(math.pi / 6), 0], [0, 0, 0, 1]]) @ np.diag([1, 0.6, 1.4, 1])


def write_model(path: Path, cameras: list[dict] = ()) -> Path:
    """A .glb of two boxes ("crate", stretched by CRATE_MATRIX, and "cube" beside it) and the
    glTF ``cameras`` ({"node": node JSON, "camera": camera JSON}) as extra nodes."""
    import trimesh

    scene = trimesh.Scene()
    scene.add_geometry(trimesh.creation.box((1.0, 1.0, 1.0)), node_name="crate", geom_name="crate",
                       transform=CRATE_MATRIX)
    cube = np.eye(4)
    cube[:3, 3] = (0.95, 0.25, 0.5)
    scene.add_geometry(trimesh.creation.box((0.5, 0.5, 0.5)), node_name="cube", geom_name="cube", transform=cube)
    data = scene.export(file_type="glb")
    if cameras:
        length = struct.unpack("<I", data[12:16])[0]
        header = json.loads(data[20:20 + length])
        binary = data[20 + length + 8:]
        header["cameras"] = [entry["camera"] for entry in cameras]
        for index, entry in enumerate(cameras):
            header["nodes"].append({**entry["node"], "camera": index})
            header["scenes"][header.get("scene", 0)]["nodes"].append(len(header["nodes"]) - 1)
        data = glb_bytes(json.dumps(header).encode(), binary)
    path.write_bytes(data)
    return path


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    return write_model(tmp_path_factory.mktemp("model") / "boxes.glb")


def framing_of(model: Path, width: int = SIZE, height: int = SIZE) -> Framing:
    scene = load_scene(model)
    return Framing.of_model(scene.objects[:-1], width, height)


def directions(cameras, centre) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(azimuths, elevations in degrees, distances) of the cameras' eyes about ``centre``."""
    offsets = np.array([camera.eye for camera in cameras]) - np.asarray(centre)
    distance = np.linalg.norm(offsets, axis=1)
    azimuth = np.degrees(np.arctan2(offsets[:, 0], offsets[:, 2])) % 360.0
    return azimuth, np.degrees(np.arcsin(offsets[:, 1] / distance)), distance


# -- camera sets ------------------------------------------------------------------------------------
def test_an_orbit_of_n_cameras_has_n_distinct_evenly_spaced_azimuths(model):
    framing = framing_of(model)
    cameras = orbit(SetTable({"kind": "orbit", "count": 7, "elevation_deg": [15, 40], "start_azimuth_deg": 10},
                             "test"), framing)
    assert len(cameras) == 14
    for ring, elevation in ((cameras[:7], 15.0), (cameras[7:], 40.0)):
        azimuth, elevations, distance = directions(ring, framing.centre)
        steps = np.diff(np.sort(azimuth))
        assert len(set(np.round(azimuth, 6))) == 7 and np.allclose(steps, 360.0 / 7, atol=1e-9)
        assert np.isclose(azimuth[0], 10.0) and np.allclose(elevations, elevation)
        assert np.allclose(distance, framing.distance)
    for camera in cameras:  # each looks at the centre, and the model's sphere fits its image
        assert np.allclose(camera.target, framing.centre)
        assert math.degrees(math.asin(framing.radius / framing.distance)) < camera.fov_y / 2


def test_sphere_views_spread_evenly_and_random_views_follow_their_seed(model):
    framing = framing_of(model)
    upper = sphere(SetTable({"kind": "sphere", "count": 200}, "test"), framing)
    whole = sphere(SetTable({"kind": "sphere", "count": 200, "hemisphere": False}, "test"), framing)
    for cameras, low in ((upper, 0.0), (whole, -1.0)):
        heights = np.sin(np.radians(directions(cameras, framing.centre)[1]))
        # Equal areas: the heights are spread uniformly over the band (Archimedes).
        assert heights.min() > low and np.allclose(np.sort(heights), np.linspace(low, 1, 401)[1::2], atol=1e-9)
    table = {"kind": "random", "count": 50, "seed": 3, "elevation_deg": [5, 30], "distance_scale": [1.2, 2]}
    first, again = (random_views(SetTable(dict(table), "test"), framing) for _ in range(2))
    other = random_views(SetTable({**table, "seed": 4}, "test"), framing)
    assert [c.eye for c in first] == [c.eye for c in again] and [c.eye for c in first] != [c.eye for c in other]
    _, elevation, distance = directions(first, framing.centre)
    assert elevation.min() >= 5 - 1e-9 and elevation.max() <= 30 + 1e-9
    assert distance.min() >= 1.2 * framing.distance - 1e-9 and distance.max() <= 2 * framing.distance + 1e-9


def test_straight_above_and_below_the_camera_is_defined(model):
    framing = framing_of(model)
    for elevation in (90.0, -90.0):
        camera = framing.camera(30.0, elevation, framing.distance, "test")
        right, up, forward = camera.basis()
        assert np.isclose(abs(forward[1]), 1.0) and np.isfinite(right).all() and abs(up[1]) < 1e-9


def test_a_gltf_files_cameras_are_placed_as_its_nodes_place_them(tmp_path):
    half = math.radians(-10.0) / 2  # turned 10 degrees down about +X
    cameras = [{"node": {"translation": [0.2, 1.0, 5.0], "rotation": [math.sin(half), 0, 0, math.cos(half)]},
                "camera": {"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 1.5, "znear": 0.1}}},
               {"node": {"translation": [0, 0, 3]}, "camera": {"type": "orthographic",
                                                                "orthographic": {"xmag": 1, "ymag": 1,
                                                                                 "znear": 0.1, "zfar": 9}}}]
    path = write_model(tmp_path / "with_cameras.glb", cameras)
    placed, ortho = gltf_cameras(path, np.eye(3))
    camera = placed.camera(height=40)
    forward = np.subtract(camera.target, camera.eye)
    assert np.allclose(camera.eye, (0.2, 1.0, 5.0))
    assert np.allclose(forward / np.linalg.norm(forward), (0, -math.sin(math.radians(10)), -math.cos(math.radians(10))))
    assert np.isclose(camera.fov_y, math.degrees(0.6)) and (camera.width, camera.height) == (60, 40)
    square = ortho.camera(height=40)  # xmag = ymag = 1: 2 units high, square
    assert square.orthographic and square.ortho_height == 2.0 and (square.width, square.height) == (40, 40)
    assert np.allclose(square.eye, (0, 0, 3)) and np.allclose(np.subtract(square.target, square.eye), (0, 0, -1))
    turned, _ = gltf_cameras(path, np.asarray(up_rotation("+z")))  # the model's up turn applies too
    assert np.allclose(turned.eye, (0.2, 5.0, -1.0))
    assert read_json(path)["nodes"][-1]["camera"] == 1
    spec = {"scene": str(path), "width": SIZE, "height": SIZE, "cameras": [{"kind": "gltf"}]}
    with pytest.raises(FsglError, match="orthographic; data sets write pinhole intrinsics"):
        load_spec({"dataset": spec})  # transforms.json and OpenCV's K have no orthographic camera


# -- bad specs ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("change, message", [
    ({"cameras": [{"kind": "orbit", "count": 4, "distance_scale": 0.2}]}, "inside the model"),
    ({"cameras": [{"kind": "list", "views": [{"eye": [0.1, 0.3, 0.1]}]}]}, "inside the model's box"),
    ({"cameras": []}, "at least one camera set"),
    ({"cameras": [{"kind": "orbit", "count": 0}]}, "count: expected a whole number from 1"),
    ({"cameras": [{"kind": "orbit", "count": 4, "elevation_deg": 95}]}, "elevation 95 is outside -90 to 90"),
    ({"cameras": [{"kind": "orbit", "count": 4, "radius": 3}]}, "unknown key 'radius'"),
    ({"cameras": [{"kind": "spiral", "count": 4}]}, "kind: expected one of orbit"),
    ({"cameras": [{"kind": "orbit", "count": 2}, {"kind": "orbit", "count": 3}]}, "a second set named 'orbit'"),
    ({"colour": "red"}, "unknown key 'colour'"),
    ({"objects": ["barrel"]}, "no object named 'barrel'"),
    ({"lighting": {"envs": ["missing.exr"]}}, "environment map not found"),
    ({"lighting": {"scale": [2, 1]}}, "low <= high"),
    ({"cameras": [{"kind": "gltf"}], "scene": "default.toml"}, "up and ground are for a model file"),
])
def test_bad_specs_are_one_line_errors_before_anything_renders(model, change, message):
    table = {"scene": str(model), "width": SIZE, "height": SIZE, "cameras": [{"kind": "orbit", "count": 2}]}
    table.update(change)
    if table["scene"] == "default.toml":
        table.update(scene=str(ASSETS_DIR / "scenes" / "default.toml"), ground=False)
    with pytest.raises(FsglError, match=message) as caught:
        load_spec({"dataset": table})
    assert "\n" not in str(caught.value)


def test_a_data_set_spec_has_no_batch_tables_beside_it(model):
    with pytest.raises(FsglError, match=r"\[dataset\] only"):
        load_spec({"dataset": {"scene": str(model), "cameras": [{"kind": "orbit", "count": 2}]},
                   "batch": {"scenes": [str(model)]}})


def test_lighting_is_drawn_per_frame_or_once_per_model_from_the_seed(model):
    env = str(ASSETS_DIR / "env" / "overcast.exr")
    spec = {"scene": str(model), "cameras": [{"kind": "orbit", "count": 6}],
            "lighting": {"envs": [env, str(ASSETS_DIR / "env" / "clear_sky.exr")], "rotation_deg": [0, 360],
                         "scale": [0.5, 2], "seed": 5}}
    frames = load_spec({"dataset": spec}).dataset.frames
    again = load_spec({"dataset": spec}).dataset.frames
    assert [f.lighting for f in frames] == [f.lighting for f in again]
    rotations = [f.lighting.rotation_deg for f in frames]
    assert len(set(rotations)) == 6 and all(0 <= r <= 360 for r in rotations)
    assert all(0.5 <= f.lighting.scale <= 2 for f in frames) and {f.lighting.env.name for f in frames} <= {
        "overcast.exr", "clear_sky.exr"}
    once = load_spec({"dataset": {**spec, "lighting": {**spec["lighting"], "per": "model"}}}).dataset.frames
    assert len({f.lighting for f in once}) == 1


# -- a rendered data set ----------------------------------------------------------------------------
def rendered_spec(model: Path) -> dict:
    """Three orbit views and a closer one of the boxes, with the AOVs the proofs read."""
    return {"dataset": {"scene": str(model), "width": SIZE, "height": SIZE, "sampler": "mis", "spp": 2,
                        "aovs": ["depth", "position", "normal", "object"],
                        "cameras": [{"kind": "orbit", "count": 3, "elevation_deg": 25},
                                    {"kind": "list", "name": "close", "views": [{"eye": [2.2, 1.6, 2.6],
                                                                                 "fov_y": 50}]}]}}


@pytest.fixture(scope="module")
def rendered(model, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("dataset")
    summary = run_batch(rendered_spec(model), folder, workers=1)
    assert summary.rendered == 4 and not summary.failed
    return folder


def exr_channels_of(path: Path) -> dict[str, np.ndarray]:
    import OpenImageIO as oiio

    read = oiio.ImageBuf(str(path))
    pixels = read.get_pixels(oiio.FLOAT)
    return {name: pixels[..., k] for k, name in enumerate(read.spec().channelnames)}


def frame_data(folder: Path) -> list[dict]:
    """Per frame: transforms.json's and cameras.json's entries and the EXR's AOV channels."""
    transforms = json.loads((folder / "transforms.json").read_text())
    opencv = json.loads((folder / "cameras.json").read_text())["frames"]
    frames = []
    for gl, cv in zip(transforms["frames"], opencv):
        channels = exr_channels_of(folder / (cv["id"] + ".exr"))
        frames.append({"gl": {**{k: transforms[k] for k in ("fl_x", "fl_y", "cx", "cy", "w", "h")}, **gl},
                       "cv": cv, "depth": channels["Z"],
                       "position": np.dstack([channels["P.X"], channels["P.Y"], channels["P.Z"]]),
                       "normal": np.dstack([channels["N.X"], channels["N.Y"], channels["N.Z"]]),
                       "object": np.rint(channels["object.id"]).astype(int)})
    return frames


def back_projected_gl(frame: dict) -> np.ndarray:
    """World points of every pixel centre from its depth, by transforms.json (OpenGL axes)."""
    gl = frame["gl"]
    rows, columns = np.mgrid[0:gl["h"], 0:gl["w"]] + 0.5  # continuous pixel coordinates
    camera = np.dstack([(columns - gl["cx"]) / gl["fl_x"], -(rows - gl["cy"]) / gl["fl_y"],
                        -np.ones_like(rows)]) * frame["depth"][..., None]
    pose = np.asarray(gl["transform_matrix"])
    return camera @ pose[:3, :3].T + pose[:3, 3]


def back_projected_cv(frame: dict, rows: np.ndarray, columns: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """World points at OpenCV pixel coordinates (rows, columns) and depths, by cameras.json."""
    cv = frame["cv"]
    k, rotation, translation = np.asarray(cv["K"]), np.asarray(cv["R"]), np.asarray(cv["t"])
    rays = np.stack([columns, rows, np.ones_like(rows)], axis=-1) @ np.linalg.inv(k).T
    return (rays * depth[..., None] - translation) @ rotation  # R^T (x - t), row by row


def test_back_projected_depth_lands_on_the_surface_by_both_pose_files(rendered):
    scene_size = 2.0  # the boxes' extent, about
    frames = frame_data(rendered)
    for frame in frames:
        covered = frame["object"] >= 0
        assert covered.sum() > 100
        rows, columns = np.mgrid[0:SIZE, 0:SIZE].astype(np.float64)
        for points in (back_projected_gl(frame), back_projected_cv(frame, rows, columns, frame["depth"])):
            error = np.linalg.norm(points - frame["position"], axis=-1)[covered]
            assert error.max() < 1e-4 * scene_size


def test_a_surface_point_seen_from_two_views_lands_on_itself(rendered):
    """Each point of view A, projected into view B by B's pose files: where B sees the same
    flat face around it, B's depth there (1/z is affine across a plane's image, so the
    interpolation is exact) back-projects onto the same point."""
    frames = frame_data(rendered)
    checked = 0
    for a, b in [(0, 1), (1, 2), (2, 0), (3, 0)]:
        fa, fb = frames[a], frames[b]
        covered = fa["object"] >= 0
        points = fa["position"][covered].astype(np.float64)
        rotation, translation, k = (np.asarray(fb["cv"][key]) for key in ("R", "t", "K"))
        camera = points @ rotation.T + translation
        pixels = camera @ k.T
        u, v = pixels[:, 0] / pixels[:, 2], pixels[:, 1] / pixels[:, 2]
        c0, r0 = np.floor(u).astype(int), np.floor(v).astype(int)
        inside = (c0 >= 0) & (r0 >= 0) & (c0 < SIZE - 1) & (r0 < SIZE - 1)
        c0, r0, u, v, camera, points = c0[inside], r0[inside], u[inside], v[inside], camera[inside], points[inside]
        corners = [(r0, c0), (r0, c0 + 1), (r0 + 1, c0), (r0 + 1, c0 + 1)]
        same_face = np.ones(len(u), bool)
        for r, c in corners:
            same_face &= (fb["object"][r, c] == fb["object"][r0, c0]) & (fb["object"][r, c] >= 0)
            same_face &= np.abs(fb["normal"][r, c] - fb["normal"][r0, c0]).max(axis=-1) < 1e-5
        # ... and is that face the point's own (not one in front of it): B's depth agrees roughly.
        s, t = u - c0, v - r0
        inverse = sum(w / fb["depth"][r, c] for w, (r, c) in zip(
            [(1 - s) * (1 - t), s * (1 - t), (1 - s) * t, s * t], corners))
        visible = same_face & (np.abs(1.0 / inverse - camera[:, 2]) < 0.01)
        landed = back_projected_cv(fb, v[visible], u[visible], 1.0 / inverse[visible])
        if visible.any():
            assert np.linalg.norm(landed - points[visible], axis=-1).max() < 1e-4 * 2.0
        checked += int(visible.sum())
    assert checked > 500  # the views share much of the boxes


@pytest.mark.filterwarnings("ignore:__array__ implementation:DeprecationWarning")  # pycocotools on numpy 2
def test_coco_masks_decode_to_the_object_aov_with_their_boxes(rendered, model):
    from pycocotools.coco import COCO

    coco = COCO(str(rendered / "coco.json"))
    names = [obj.name for obj in load_scene(model).objects]  # the `object` AOV's ids: the scene's order
    categories = {c["id"]: c["name"] for c in coco.loadCats(coco.getCatIds())}
    assert sorted(categories.values()) == ["crate", "cube"] and names[-1] == "ground"
    frames = {frame["cv"]["id"]: frame for frame in frame_data(rendered)}
    seen = 0
    for image in coco.loadImgs(coco.getImgIds()):
        ids = frames[image["fsgl_frame"]]["object"]
        assert (rendered / image["file_name"]).is_file()
        for annotation in coco.loadAnns(coco.getAnnIds(imgIds=image["id"])):
            index = names.index(categories[annotation["category_id"]])  # one object per name here
            expected = ids == index
            assert np.array_equal(coco.annToMask(annotation).astype(bool), expected)
            rows, columns = np.nonzero(expected)
            assert annotation["bbox"] == [columns.min(), rows.min(), np.ptp(columns) + 1, np.ptp(rows) + 1]
            assert annotation["area"] == expected.sum() and 0 < annotation["visib_fract"] <= 1
            seen += 1
    assert seen >= 7


def test_bop_poses_project_the_written_models_onto_their_masks(rendered):
    import trimesh

    scene_gt = json.loads((rendered / "bop" / "scene_gt.json").read_text())
    info = json.loads((rendered / "bop" / "scene_gt_info.json").read_text())
    cameras = json.loads((rendered / "bop" / "scene_camera.json").read_text())
    occluded = 0
    for image, poses in scene_gt.items():
        k = np.asarray(cameras[image]["cam_K"]).reshape(3, 3)
        for pose, entry in zip(poses, info[image]):
            model = trimesh.load(rendered / "bop" / "models" / f"obj_{pose['obj_id']:06d}.ply")
            rotation = np.asarray(pose["cam_R_m2c"]).reshape(3, 3)
            assert np.allclose(rotation @ rotation.T, np.eye(3)) and np.isclose(np.linalg.det(rotation), 1)
            camera = model.vertices @ rotation.T + pose["cam_t_m2c"]  # millimetres
            pixels = camera @ k.T
            u, v = pixels[:, 0] / pixels[:, 2], pixels[:, 1] / pixels[:, 2]
            # A box's silhouette is spanned by its corners: their image spans the box of its
            # mask alone (pixel centres inside it: half a pixel in from the corners' reach).
            x, y, w, h = entry["bbox_obj"]
            assert abs(math.ceil(u.min() - 0.5) - x) <= 1 and abs(math.ceil(v.min() - 0.5) - y) <= 1
            assert abs(math.floor(u.max() - 0.5) - (x + w - 1)) <= 1 and abs(math.floor(v.max() - 0.5) - (y + h - 1)) <= 1
            assert entry["px_count_visib"] <= entry["px_count_all"]
            occluded += entry["visib_fract"] < 1
    assert occluded >= 1  # the cube hides part of the crate somewhere: visib_fract is not always 1


def test_a_rerun_writes_the_same_data_set_and_renders_only_what_is_missing(rendered, model):
    names = ["transforms.json", "cameras.json", "coco.json", "bop/scene_gt.json"]
    before = {name: (rendered / name).read_bytes() for name in names}
    (rendered / "orbit-001.png").unlink()
    spec = rendered_spec(model)
    summary = run_batch(spec, rendered, workers=1)
    assert (summary.rendered, summary.skipped) == (1, 3)
    assert {name: (rendered / name).read_bytes() for name in names} == before
    transforms = json.loads(before["transforms.json"])
    assert [f["file_path"] for f in transforms["frames"]] == [
        "orbit-000.png", "orbit-001.png", "orbit-002.png", "close-000.png"]
    assert transforms["frames"][3]["fl_x"] != transforms["fl_x"]  # its own field of view
    assert "fl_x" not in transforms["frames"][1]
    # A frame given another camera under the same id is rendered again, not taken as done.
    spec["dataset"]["cameras"][0]["elevation_deg"] = 30
    assert run_batch(spec, rendered, workers=1).rendered == 3
    lines = [json.loads(line) for line in (rendered / MANIFEST_NAME).read_text().splitlines()]
    assert lines[-1]["settings"]["camera"]["width"] == SIZE


def test_a_gltf_camera_is_what_render_batch_and_the_api_render_from(tmp_path, capsys):
    from fsgl.cli import main

    half = math.radians(-10.0) / 2
    path = write_model(tmp_path / "front.glb", [{
        "node": {"name": "front", "translation": [0.2, 1.0, 5.0], "rotation": [math.sin(half), 0, 0, math.cos(half)]},
        "camera": {"type": "perspective", "perspective": {"yfov": 0.6, "aspectRatio": 1.5, "znear": 0.1}}}])
    by_name, by_index = load_scene(path, camera="front").camera, load_scene(path, camera=0, height=60).camera
    assert np.allclose(by_name.eye, (0.2, 1.0, 5.0)) and (by_name.width, by_name.height) == (576, 384)
    assert (by_index.width, by_index.height) == (90, 60) and by_index.eye == by_name.eye
    jobs = load_spec({"job": [{"scene": str(path), "camera": "front", "width": 30, "height": 20}]}).jobs
    assert jobs[0].model_camera == "front" and "camfront" in jobs[0].id
    with pytest.raises(FsglError, match="no camera 3; the file has 1"):
        load_spec({"job": [{"scene": str(path), "camera": 3}]})
    with pytest.raises(FsglError, match="is a glTF model's"):
        load_spec({"job": [{"scene": str(ASSETS_DIR / "meshes" / "torus_knot.ply"), "camera": 0}]})
    assert main(["render", str(path), "--camera", "front", "--height", "20", "--spp", "2", "--quiet",
                 "-o", str(tmp_path / "front.png")]) == 0
    assert "(30x20," in capsys.readouterr().out
    assert main(["info", str(path)]) == 0
    assert "0  'front'  fov_y 34.38 deg, aspect 1.5" in capsys.readouterr().out
