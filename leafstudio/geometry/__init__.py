"""Leaf geometry: outline simplification, blade triangulation and the petiole tube.

Pure numpy/scipy plus shapely and Triangle (Shewchuk's, through the ``triangle`` bindings):
no Qt, GL or OpenCV. Coordinates follow :mod:`leafstudio.model`: image ``(row, col)``
pixels in, leaf-frame centimetres out of :class:`leafstudio.model.LeafFrame`.
:func:`arrange` puts leaves on a :class:`Stem` by a :class:`Phyllotaxis` pattern
(:class:`LeafPlacements`, in plant centimetres with +Z up).
"""

from leafstudio.geometry.mesh import petiole_tube, triangulate_lamina
from leafstudio.geometry.outline import (
    DEFAULT_MIN_IOU,
    SimplifiedOutline,
    mask_polygons_px,
    polygon_iou,
    ring_signed_area,
    simplify_outline,
)
from leafstudio.geometry.phyllotaxis import LeafPlacements, Phyllotaxis, Stem, arrange, leaf_frames

__all__ = [
    "DEFAULT_MIN_IOU",
    "LeafPlacements",
    "Phyllotaxis",
    "SimplifiedOutline",
    "Stem",
    "arrange",
    "leaf_frames",
    "mask_polygons_px",
    "petiole_tube",
    "polygon_iou",
    "ring_signed_area",
    "simplify_outline",
    "triangulate_lamina",
]
