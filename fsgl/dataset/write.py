"""A data set's files, from its spec and its frames' masks, once every frame is rendered.

    DIR/transforms.json              nerfstudio / instant-ngp: OpenGL camera-to-world, fl_x ... h
    DIR/cameras.json                 OpenCV: K, world-to-camera R and t per frame
    DIR/coco.json                    COCO instances: images, categories, RLE masks, boxes
    DIR/bop/scene_camera.json        BOP: cam_K per frame
    DIR/bop/scene_gt.json            BOP: cam_R_m2c, cam_t_m2c (mm) per frame and object
    DIR/bop/scene_gt_info.json       BOP: boxes, pixel counts, visib_fract
    DIR/bop/models/obj_NNNNNN.ply    the objects' meshes in mm, in the frame their poses use

The conventions are fsgl/dataset/poses.py's (docs/guide/datasets.md). Each file is written
whole or not at all (fsgl/atomic.py), and a rerun writes the same bytes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from fsgl.atomic import create_folder, write_atomically
from fsgl.batch.jobs import MASKS_SUFFIX
from fsgl.dataset.poses import (MILLIMETRES_PER_UNIT, camera_to_world_gl, field_of_view_x, focal_length,
                                model_to_camera_bop, opencv_matrix, rigid_part, world_to_camera_cv)
from fsgl.dataset.spec import DatasetFrame, DatasetSpec
from fsgl.errors import FsglError
from fsgl.scene import Camera, SceneObject

INTRINSICS = ("fl_x", "fl_y", "cx", "cy", "w", "h", "camera_angle_x", "camera_angle_y")


def write_dataset(dataset: DatasetSpec, folder: Path) -> list[Path]:
    """Write the data set's files into ``folder`` (its frames' images and masks are there);
    the paths written."""
    files: dict[Path, bytes] = {folder / "transforms.json": _json(transforms(dataset)),
                                folder / "cameras.json": _json(opencv_cameras(dataset))}
    if dataset.masks:
        masks = [_read_masks(folder / (frame.id + MASKS_SUFFIX)) for frame in dataset.frames]
        files[folder / "coco.json"] = _json(coco(dataset, masks))
        files.update({folder / "bop" / name: _json(content) for name, content in bop(dataset, masks).items()})
        files.update({folder / "bop" / "models" / f"obj_{number:06d}.ply": model_ply(obj)
                      for number, obj in enumerate(dataset.objects, 1)})
    for path, data in files.items():
        create_folder(path.parent)
        write_atomically(path, lambda tmp, data=data: tmp.write_bytes(data))
    return list(files)


def _json(content: Any) -> bytes:
    return (json.dumps(content, indent=1) + "\n").encode("utf-8")


def _read_masks(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FsglError(f"cannot read the frame's masks {path}: {exc}") from None


def _rows(matrix: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in matrix]


# -- poses ---------------------------------------------------------------------------------------
def intrinsics(camera: Camera) -> dict[str, float | int]:
    """nerfstudio's intrinsics of ``camera``: continuous pixel coordinates (poses.py)."""
    f = focal_length(camera)
    return {"fl_x": f, "fl_y": f, "cx": camera.width / 2.0, "cy": camera.height / 2.0,
            "w": camera.width, "h": camera.height, "camera_angle_x": field_of_view_x(camera),
            "camera_angle_y": float(np.radians(camera.fov_y))}


def transforms(dataset: DatasetSpec) -> dict[str, Any]:
    """transforms.json: the first frame's intrinsics at the top, a frame's own where they differ."""
    shared = intrinsics(dataset.frames[0].camera)
    frames = []
    for frame in dataset.frames:
        entry: dict[str, Any] = {"file_path": frame.id + dataset.image_suffix,
                                 "transform_matrix": _rows(camera_to_world_gl(frame.camera))}
        own = intrinsics(frame.camera)
        if own != shared:
            entry.update(own)
        frames.append(entry)
    return {"camera_model": "OPENCV", **shared, "k1": 0.0, "k2": 0.0, "p1": 0.0, "p2": 0.0, "frames": frames}


def opencv_cameras(dataset: DatasetSpec) -> dict[str, Any]:
    frames = []
    for frame in dataset.frames:
        rotation, translation = world_to_camera_cv(frame.camera)
        frames.append({"id": frame.id, "file_path": frame.id + dataset.image_suffix, "width": frame.camera.width,
                       "height": frame.camera.height, "K": _rows(opencv_matrix(frame.camera)),
                       "R": _rows(rotation), "t": [float(v) for v in translation]})
    return {"convention": "OpenCV: x_camera = R x_world + t; camera x right, y down, z forward; "
                          "K with pixel centres at whole numbers", "frames": frames}


# -- annotations ---------------------------------------------------------------------------------
def categories(dataset: DatasetSpec) -> dict[str, int]:
    """Object name -> COCO category id (1, 2, ... in order of first appearance)."""
    return {name: number for number, name in enumerate(dict.fromkeys(obj.name for obj in dataset.objects), 1)}


def coco(dataset: DatasetSpec, masks: list[dict[str, Any]]) -> dict[str, Any]:
    """COCO instances: every visible annotated object of every frame, its mask as RLE."""
    category_of = categories(dataset)
    images, annotations = [], []
    for number, (frame, record) in enumerate(zip(dataset.frames, masks), 1):
        images.append({"id": number, "file_name": frame.id + dataset.image_suffix,
                       "width": frame.camera.width, "height": frame.camera.height, "fsgl_frame": frame.id,
                       "fsgl_lighting": _lighting(frame)})
        for obj, entry in zip(dataset.objects, record["objects"]):
            if entry["area"]:
                annotations.append({"id": len(annotations) + 1, "image_id": number,
                                    "category_id": category_of[obj.name], "segmentation": entry["mask"],
                                    "area": entry["area"], "bbox": entry["bbox"], "iscrowd": 0,
                                    "visib_fract": entry["visib_fract"]})
    return {"info": {"description": f"fsgl data set of {dataset.scene.name}"}, "images": images,
            "annotations": annotations,
            "categories": [{"id": number, "name": name, "supercategory": "object"}
                           for name, number in category_of.items()]}


def _lighting(frame: DatasetFrame) -> dict[str, Any]:
    light = frame.lighting
    return {"env": None if light.env is None else light.env.name, "rotation_deg": light.rotation_deg,
            "scale": light.scale}


def bop(dataset: DatasetSpec, masks: list[dict[str, Any]]) -> dict[str, Any]:
    """BOP's scene_camera, scene_gt and scene_gt_info of the frames (image ids 0, 1, ...);
    object ids are the annotated objects' numbers, 1, 2, ..."""
    scene_camera, scene_gt, scene_gt_info = {}, {}, {}
    for image, (frame, record) in enumerate(zip(dataset.frames, masks)):
        scene_camera[str(image)] = {"cam_K": [float(v) for v in opencv_matrix(frame.camera).ravel()],
                                    "depth_scale": 1.0}
        poses, infos = [], []
        for number, (obj, entry) in enumerate(zip(dataset.objects, record["objects"]), 1):
            rotation, translation = model_to_camera_bop(frame.camera, obj.matrix)
            poses.append({"obj_id": number, "cam_R_m2c": [float(v) for v in rotation.ravel()],
                          "cam_t_m2c": [float(v) for v in translation]})
            infos.append({"bbox_obj": entry["alone_bbox"] or [-1, -1, -1, -1],
                          "bbox_visib": entry["bbox"] or [-1, -1, -1, -1], "px_count_all": entry["alone_area"],
                          "px_count_visib": entry["area"], "visib_fract": entry["visib_fract"]})
        scene_gt[str(image)], scene_gt_info[str(image)] = poses, infos
    return {"scene_camera.json": scene_camera, "scene_gt.json": scene_gt, "scene_gt_info.json": scene_gt_info}


def model_ply(obj: SceneObject) -> bytes:
    """The object's mesh as binary PLY in millimetres, in the frame of its BOP pose: its
    own vertices through the non-rigid part of its placement (poses.rigid_part)."""
    _, stretch, _ = rigid_part(obj.matrix)
    vertices = (obj.mesh.vertices.astype(np.float64) @ stretch.T * MILLIMETRES_PER_UNIT).astype("<f4")
    faces = obj.mesh.faces.astype("<i4")
    if np.linalg.det(stretch) < 0:  # a mirror turns the winding around: keep the faces outward
        faces = faces[:, ::-1]
    header = (f"ply\nformat binary_little_endian 1.0\ncomment fsgl data set model, millimetres\n"
              f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n").encode("ascii")
    face_rows = np.empty(len(faces), dtype=[("count", "u1"), ("indices", "<i4", (3,))])
    face_rows["count"], face_rows["indices"] = 3, faces
    return header + np.ascontiguousarray(vertices).tobytes() + face_rows.tobytes()
