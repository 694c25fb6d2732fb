"""Edge pixels for anti-aliasing (Renderer.render(aa=N)): where a pixel's N G-buffer samples disagree.

An interior pixel's N sub-pixel samples see the same smooth surface with the same shading,
so its box-filtered value differs from its centre's by a second-order term; an edge pixel's
see different surfaces (or the background), or one surface whose texture, material or
normal map changes inside the pixel, and its centre is one point of that. As MSAA does,
only edge pixels are shaded at the N positions, so interior pixels keep the centre render
(docs/conventions.md 4).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from fsgl.aovs import Reads
from fsgl.passes.gbuffer_layout import coverage, object_index, view_depth

# Geometry: a pixel is an edge where any sample k differs from sample 0 by coverage; object
# index; a shading-normal turn beyond EDGE_NORMAL_DEGREES (a crease, or a silhouette's
# grazing side of a curved object); or a view depth more than EDGE_DEPTH_RATIO apart relative
# to the nearer (one surface in front of another of the same object). A smooth tessellated
# sphere turns by a few degrees per pixel, a ground plane's depth by a few percent.
EDGE_NORMAL_DEGREES = 20.0
EDGE_DEPTH_RATIO = 0.05
# Shading detail: a textured or normal-mapped surface varies inside a pixel with no edge of
# its geometry, and its centre is one point of it. So a pixel is an edge too where a sample's
# colour or emission differs from sample 0's by more than EDGE_COLOR_CONTRAST of the brighter
# (in some channel, above EDGE_COLOR_FLOOR; a specular-glossiness specular colour too), its
# metallic by more than EDGE_METALLIC, its GGX alpha by more than a factor EDGE_ALPHA_RATIO,
# its material kind; or, on a glossy surface
# (alpha below EDGE_GLOSSY_ALPHA, where a bump moves a sharp reflection), its shading normal
# turns beyond EDGE_GLOSSY_NORMAL_DEGREES.
EDGE_COLOR_CONTRAST = 0.2
EDGE_COLOR_FLOOR = 0.02
EDGE_METALLIC = 0.2
EDGE_ALPHA_RATIO = 1.5
EDGE_GLOSSY_ALPHA = 0.1
EDGE_GLOSSY_NORMAL_DEGREES = 5.0
# Neighbours: a texture's feature narrower than the positions' spacing can fall between all
# of one pixel's samples; where the centre samples of two neighbouring pixels of one object
# differ in shading (the test above), both are edges. Geometry, and the boundary between two
# objects, are not compared across pixels: they cross the pixels whose samples they separate.
EDGE_TARGETS = ("position", "normal", "geometric", "albedo", "material", "emission", "specular")  # what edge_mask reads
COS_NORMAL = float(np.cos(np.radians(EDGE_NORMAL_DEGREES)))
# Each pixel and the pixel below it, then each pixel and the one to its right, as slices.
_ALL, _HEAD, _TAIL = slice(None), slice(None, -1), slice(1, None)
_NEIGHBOURS = (((_HEAD, _ALL), (_TAIL, _ALL)), ((_ALL, _HEAD), (_ALL, _TAIL)))
COS_GLOSSY_NORMAL = float(np.cos(np.radians(EDGE_GLOSSY_NORMAL_DEGREES)))


def edge_mask(samples: Sequence[Reads], shading: bool = True) -> np.ndarray:
    """(H, W) bool: the pixels whose G-buffer samples (EDGE_TARGETS of each sub-pixel position,
    row 0 = top) disagree, or whose centre sample disagrees with a neighbour's of the same
    object in shading; all False for one sample (nothing to supersample with). ``shading``
    False: geometry alone (the test before shading detail counted; tools/bench_aa.py)."""
    first = samples[0]
    edges = np.zeros(coverage(first).shape, bool)
    if len(samples) == 1:
        return edges
    for reads in samples[1:]:
        edges |= _geometry_differs(first, reads) | (shading & _shading_differs(first, reads))
    for here, there in _NEIGHBOURS if shading else ():
        a, b = ({name: first[name][pixels] for name in EDGE_TARGETS} for pixels in (here, there))  # views
        differs = _shading_differs(a, b) & (object_index(a) == object_index(b))
        edges[here] |= differs
        edges[there] |= differs
    return edges


def _geometry_differs(a: Reads, b: Reads) -> np.ndarray:
    covered_a, covered_b = coverage(a) > 0, coverage(b) > 0
    depth_a, depth_b = view_depth(a), view_depth(b)
    turned = _cos(a, b) < COS_NORMAL
    jumped = np.abs(depth_b - depth_a) > EDGE_DEPTH_RATIO * np.minimum(depth_a, depth_b)
    return (covered_a != covered_b) | (covered_a & covered_b & ((object_index(a) != object_index(b)) | turned | jumped))


def _shading_differs(a: Reads, b: Reads) -> np.ndarray:
    """Where both samples see a surface and its material or (glossy) shading normal differ."""
    both = (coverage(a) > 0) & (coverage(b) > 0)
    material_a, material_b = a["material"], b["material"]
    alpha_a, alpha_b = material_a[..., 1], material_b[..., 1]
    glossy = np.minimum(alpha_a, alpha_b) < EDGE_GLOSSY_ALPHA
    return both & (_contrast(a["albedo"], b["albedo"]) | _contrast(a["emission"], b["emission"])
                   | _contrast(a["specular"], b["specular"])
                   | (np.abs(material_a[..., 0] - material_b[..., 0]) > EDGE_METALLIC)
                   | (np.maximum(alpha_a, alpha_b) > EDGE_ALPHA_RATIO * np.minimum(alpha_a, alpha_b))
                   | (material_a[..., 2] != material_b[..., 2])
                   | (glossy & (_cos(a, b) < COS_GLOSSY_NORMAL)))


def _contrast(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Where two rgb(a) reads differ by more than EDGE_COLOR_CONTRAST of the brighter in a channel."""
    a, b = a[..., :3], b[..., :3]
    brighter = np.maximum(np.maximum(a, b), EDGE_COLOR_FLOOR)
    return (np.abs(a - b) > EDGE_COLOR_CONTRAST * brighter).any(axis=-1)


def _cos(a: Reads, b: Reads) -> np.ndarray:
    return np.einsum("hwc,hwc->hw", a["normal"][..., :3], b["normal"][..., :3])
