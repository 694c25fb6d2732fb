"""Edge pixels for anti-aliasing (Renderer.render(aa=N)): where a pixel's N G-buffer samples disagree.

An interior pixel's N sub-pixel samples see the same smooth surface, so its box-filtered
value differs from its centre's by a second-order term; an edge pixel's see different
surfaces (or the background), and the centre shading is a staircase there. As MSAA does,
only edge pixels are shaded at the N positions, so interior pixels keep the centre render
(docs/conventions.md 4).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fsgl.aovs import Reads
from fsgl.passes.gbuffer_layout import coverage, object_index, view_depth

# A pixel is an edge where any sample k differs from sample 0 by: coverage; object index;
# a shading-normal turn beyond EDGE_NORMAL_DEGREES (a crease, or a silhouette's grazing
# side of a curved object); or a view depth more than EDGE_DEPTH_RATIO apart relative to
# the nearer (one surface in front of another of the same object). A smooth tessellated
# sphere turns by a few degrees per pixel, a ground plane's depth by a few percent.
EDGE_NORMAL_DEGREES = 20.0
EDGE_DEPTH_RATIO = 0.05
EDGE_TARGETS = ("position", "normal", "geometric")  # the G-buffer targets edge_mask reads
_COS_NORMAL = float(np.cos(np.radians(EDGE_NORMAL_DEGREES)))


def edge_mask(samples: Sequence[Reads]) -> np.ndarray:
    """(H, W) bool: the pixels whose G-buffer samples (EDGE_TARGETS of each sub-pixel position,
    row 0 = top) disagree; all False for one sample."""
    first = samples[0]
    covered0 = coverage(first) > 0
    object0 = object_index(first)
    normal0 = first["normal"][..., :3]
    depth0 = view_depth(first)
    edges = np.zeros(covered0.shape, bool)
    for reads in samples[1:]:
        covered = coverage(reads) > 0
        depth = view_depth(reads)
        both = covered & covered0
        turned = np.einsum("hwc,hwc->hw", reads["normal"][..., :3], normal0) < _COS_NORMAL
        jumped = np.abs(depth - depth0) > EDGE_DEPTH_RATIO * np.minimum(depth, depth0)
        edges |= (covered != covered0) | (both & ((object_index(reads) != object0) | turned | jumped))
    return edges
