"""A frame's instance masks: per annotated object its visible mask, box and visible fraction.

The masks come from the `object` AOV, one sample at each pixel centre (fsgl/aovs.py), so a
pixel belongs to exactly one object or to none. The visible fraction is BOP's
``visib_fract``: the object's visible pixels over its pixels when it is rendered alone
(the same camera, every other object left out of the G-buffer pass). Masks are stored as
COCO run-length encodings (pycocotools), column-major as COCO's are.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np

ObjectMap = Callable[[Sequence[int] | None], np.ndarray]  # objects drawn (None: all) -> (H, W) int32 ids


def encode(mask: np.ndarray) -> dict[str, Any]:
    """COCO's RLE of a (H, W) bool mask, with its counts as text (JSON)."""
    from pycocotools import mask as coco_mask  # imported where masks are made: a compiled extension

    rle = coco_mask.encode(np.asfortranarray(mask.astype(np.uint8)))
    return {"size": [int(v) for v in rle["size"]], "counts": rle["counts"].decode("ascii")}


def decode(rle: dict[str, Any]) -> np.ndarray:
    """The (H, W) bool mask of an RLE that ``encode`` wrote."""
    from pycocotools import mask as coco_mask

    return coco_mask.decode({"size": rle["size"], "counts": rle["counts"].encode("ascii")}).astype(bool)


def box(mask: np.ndarray) -> list[int] | None:
    """COCO's [x, y, width, height] of the mask's pixels (whole pixels), None if it is empty."""
    rows, columns = np.nonzero(mask)
    if not len(rows):
        return None
    return [int(columns.min()), int(rows.min()), int(columns.max() - columns.min() + 1),
            int(rows.max() - rows.min() + 1)]


def frame_masks(object_map: ObjectMap, annotated: Sequence[int]) -> dict[str, Any]:
    """The masks record of one frame: for each index in ``annotated``, its visible mask (RLE),
    area and box, and the area and box it has alone, and their ratio ``visib_fract``."""
    seen = object_map(None)
    objects = []
    for index in annotated:
        visible = seen == index
        alone = object_map([index]) == index
        area, alone_area = int(visible.sum()), int(alone.sum())
        objects.append({"index": int(index), "mask": encode(visible), "area": area, "bbox": box(visible),
                        "alone_area": alone_area, "alone_bbox": box(alone),
                        "visib_fract": area / alone_area if alone_area else 0.0})
    return {"height": int(seen.shape[0]), "width": int(seen.shape[1]), "objects": objects}
