"""Blade landmarks and the small conversions of a petiole split's results.

The tip (the blade point farthest along the blade's main axis, :func:`_tip`), that axis
(:func:`_blade_axis`), a mask's centroid (:func:`_centroid`), and the helpers that put crop
results back into the image (:func:`_uncrop`, :func:`_pt`, :func:`_frozen`). Points are
``(row, col)`` pixels.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

__all__ = [
    "_blade_axis",
    "_boundary_points",
    "_centroid",
    "_frozen",
    "_pt",
    "_tip",
    "_uncrop",
]


def _boundary_points(blade: BoolArray) -> FloatArray:
    contours, _ = cv2.findContours(blade.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    pts = np.concatenate([c[:, 0, ::-1] for c in contours]).astype(np.float64)
    return pts


def _centroid(mask: BoolArray) -> FloatArray:
    """``(row, col)`` mean of a non-empty mask's pixels (its image moments m01, m10 / m00).

    From the pixel counts of its rows and of its columns (two reductions, a tenth of the
    cost of ``cv2.moments``); the sums are of integers, exact in float64, so the result is
    the same to the last bit.
    """
    pixels = np.ascontiguousarray(mask).view(np.uint8)
    per_row = cv2.reduce(pixels, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.float64)
    per_col = cv2.reduce(pixels, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.float64)
    count = float(per_row.sum())
    m01 = float(np.arange(per_row.size, dtype=np.float64) @ per_row)
    m10 = float(np.arange(per_col.size, dtype=np.float64) @ per_col)
    return np.array([m01 / count, m10 / count])


def _blade_axis(blade: BoolArray, junction: FloatArray, tangent: FloatArray) -> FloatArray:
    centroid = _centroid(blade)
    to_centroid = centroid - junction
    n = float(np.hypot(*to_centroid))
    # The centroid's direction counts twice: a curved petiole can arrive at the blade at a
    # slant that the midrib does not follow.
    axis = tangent + (2.0 * to_centroid / n if n > 0 else 0.0)
    m = float(np.hypot(*axis))
    return axis / m if m > 1e-9 else tangent


def _tip(blade: BoolArray, start: FloatArray, axis: FloatArray) -> tuple[FloatArray, float, float]:
    """The blade point farthest along `axis` from `start`; blade length and width."""
    boundary = _boundary_points(blade)
    proj = (boundary - start) @ axis
    tip = boundary[int(np.argmax(proj))]
    mid = tip - start
    length = float(np.hypot(*mid))
    across = np.array([-mid[1], mid[0]]) / length if length > 0 else np.array([-axis[1], axis[0]])
    side = (boundary - start) @ across
    return tip, length, float(side.max() - side.min())


def _uncrop(part: BoolArray, shape: tuple[int, ...], origin: tuple[int, int]) -> BoolArray:
    out = np.zeros(shape, dtype=bool)
    r0, c0 = origin
    h, w = part.shape
    rs, cs = max(0, -r0), max(0, -c0)
    re, ce = min(h, shape[0] - r0), min(w, shape[1] - c0)
    out[r0 + rs : r0 + re, c0 + cs : c0 + ce] = part[rs:re, cs:ce]
    return out


def _pt(p: FloatArray) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _frozen(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out
