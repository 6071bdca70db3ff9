"""Leaf geometry: outline simplification, blade triangulation and the petiole tube.

Pure numpy/scipy plus shapely and Triangle (Shewchuk's, through the ``triangle`` bindings):
no Qt, GL or OpenCV. Coordinates follow :mod:`leafstudio.model`: image ``(row, col)``
pixels in, leaf-frame centimetres out of :class:`leafstudio.model.LeafFrame`.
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

__all__ = [
    "DEFAULT_MIN_IOU",
    "SimplifiedOutline",
    "mask_polygons_px",
    "petiole_tube",
    "polygon_iou",
    "ring_signed_area",
    "simplify_outline",
    "triangulate_lamina",
]
