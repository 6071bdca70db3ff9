"""Blade landmarks and the small conversions of a petiole split's results.

The tip (the blade point farthest along the blade's main axis, :func:`_tip`), that axis
(:func:`_blade_axis`), a blade's mirror line (:func:`_symmetry_axis`, :func:`_on_axis`), the
sinuses between a lobed blade's lobes and its basal one (:func:`_deep_sinuses`,
:class:`_Sinuses`), a mask's centroid (:func:`_centroid`), and the helpers that put crop
results back into the image (:func:`_uncrop`, :func:`_pt`, :func:`_frozen`). Points are
``(row, col)`` pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Longest side (px) of the copy the blade's mirror symmetry is scored on.
SYMMETRY_SIDE_PX = 160
#: Step (degrees) between the mirror lines tried.
SYMMETRY_STEP_DEG = 2.0
#: The runner-up mirror line is the best one at least this far (degrees) from the best.
SYMMETRY_APART_DEG = 30.0
#: Base and tip on a mirror line: boundary points within this fraction of the blade's
#: extent across the line.
AXIS_BAND = 0.04
#: A sinus (a stretch of the outline between two neighbours on its convex hull) at least
#: this deep, relative to the square root of the blade's area, parts two lobes ...
SINUS_MIN_DEPTH = 0.1
#: ... a blade with at least this many is palmately lobed (its lobes' sinuses and the basal
#: one, where the petiole is attached) ...
LOBED_MIN_SINUSES = 3
#: ... and its basal sinus is the one that opens widest, by at least this many degrees more
#: than any other (the basal lobes spread apart; neighbouring lobes part at a narrow V).
BASAL_SINUS_LEAD_DEG = 20.0

__all__ = [
    "AXIS_BAND",
    "BASAL_SINUS_LEAD_DEG",
    "LOBED_MIN_SINUSES",
    "SINUS_MIN_DEPTH",
    "SYMMETRY_APART_DEG",
    "SYMMETRY_SIDE_PX",
    "SYMMETRY_STEP_DEG",
    "_Sinuses",
    "_blade_axis",
    "_boundary_points",
    "_centroid",
    "_deep_sinuses",
    "_frozen",
    "_length_width",
    "_on_axis",
    "_pt",
    "_symmetry_axis",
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
    return (tip, *_length_width(boundary, start, tip, axis))


def _length_width(
    boundary: FloatArray, start: FloatArray, tip: FloatArray, axis: FloatArray
) -> tuple[float, float]:
    """Blade length ``start`` -> ``tip`` and the boundary's extent across that line."""
    mid = tip - start
    length = float(np.hypot(*mid))
    across = np.array([-mid[1], mid[0]]) / length if length > 0 else np.array([-axis[1], axis[0]])
    side = (boundary - start) @ across
    return length, float(side.max() - side.min())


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


def _symmetry_axis(blade: BoolArray, centroid: FloatArray) -> tuple[FloatArray, float, float]:
    """The blade's best mirror line through its centroid, its score and the runner-up's.

    The blade (reduced to about :data:`SYMMETRY_SIDE_PX` a side) is reflected about lines
    through its centroid every :data:`SYMMETRY_STEP_DEG`; a line's score is the IoU of the
    blade with its mirror image. Returns the best line's unit direction ``(d_row, d_col)``
    pointing down the image (towards larger rows), its score, and the best score of the
    lines at least :data:`SYMMETRY_APART_DEG` from it.
    """
    h, w = blade.shape
    f = min(1.0, SYMMETRY_SIDE_PX / max(h, w))
    small = cv2.resize(
        blade.view(np.uint8),
        (max(1, round(w * f)), max(1, round(h * f))),
        interpolation=cv2.INTER_AREA,
    ).astype(np.float32)
    cy, cx = (centroid + 0.5) * f - 0.5
    angles = np.arange(0.0, 180.0, SYMMETRY_STEP_DEG)
    scores = np.zeros(angles.size)
    for k, angle in enumerate(np.radians(angles)):
        d = np.array([math.cos(angle), math.sin(angle)])  # (x, y)
        m = 2.0 * np.outer(d, d) - np.eye(2)  # reflection about the line along d
        t = np.array([cx, cy]) - m @ np.array([cx, cy])
        mirror = cv2.warpAffine(small, np.hstack([m, t[:, None]]), small.shape[::-1])
        union = float(np.maximum(small, mirror).sum())
        scores[k] = float(np.minimum(small, mirror).sum()) / max(union, 1e-9)
    best = int(np.argmax(scores))
    gap = np.abs((angles - angles[best] + 90.0) % 180.0 - 90.0)
    runner = float(scores[gap >= SYMMETRY_APART_DEG].max())
    a = math.radians(float(angles[best]))
    axis = np.array([math.sin(a), math.cos(a)])  # (row, col)
    if axis[0] < 0 or (abs(axis[0]) < 1e-12 and axis[1] > 0):
        axis = -axis
    return axis, float(scores[best]), runner


def _on_axis(boundary: FloatArray, centroid: FloatArray, axis: FloatArray) -> FloatArray:
    """The boundary points within :data:`AXIS_BAND` of the blade's extent from the line."""
    across = np.array([-axis[1], axis[0]])
    side = (boundary - centroid) @ across
    band = AXIS_BAND * max(float(np.ptp(side)), 1.0)
    near = boundary[np.abs(side) <= band]
    return near if near.shape[0] else boundary


@dataclass(frozen=True)
class _Sinuses:
    """The deep sinuses of a blade's outline (:func:`_deep_sinuses`).

    Attributes
    ----------
    points : ndarray, shape (n, 2)
        Each sinus's deepest outline point ``(row, col)`` (farthest from its hull chord).
    angles_deg : ndarray, shape (n,)
        The angle each opens at its deepest point, between the ends of its hull chord.
    size_px : float
        The square root of the blade's area, the scale of the depths.
    """

    points: FloatArray
    angles_deg: FloatArray
    size_px: float

    @property
    def lobed(self) -> bool:
        """Whether the blade has at least :data:`LOBED_MIN_SINUSES` deep sinuses."""
        return self.angles_deg.size >= LOBED_MIN_SINUSES

    def basal(self) -> FloatArray | None:
        """The widest sinus's deepest point, if it leads by :data:`BASAL_SINUS_LEAD_DEG`."""
        if self.angles_deg.size == 0:
            return None
        order = np.argsort(self.angles_deg)[::-1]
        lead = self.angles_deg[order[0]] - (self.angles_deg[order[1]] if order.size > 1 else 0.0)
        return self.points[order[0]].copy() if lead >= BASAL_SINUS_LEAD_DEG else None


def _deep_sinuses(blade: BoolArray) -> _Sinuses:
    """The sinuses of the blade's outline at least :data:`SINUS_MIN_DEPTH` deep.

    A sinus is the outline between two consecutive vertices of its convex hull; its depth is
    the largest distance of that stretch from the chord joining them (computed here rather
    than by ``cv2.convexityDefects``, which refuses self-touching outlines).
    """
    pixels = np.ascontiguousarray(blade).view(np.uint8)
    contours, _ = cv2.findContours(pixels, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    size = math.sqrt(float(cv2.countNonZero(pixels)))
    none = _Sinuses(np.zeros((0, 2)), np.zeros(0), size)
    if not contours:
        return none
    contour = max(contours, key=cv2.contourArea)
    pts = contour[:, 0, ::-1].astype(np.float64)  # (row, col)
    hull = np.unique(cv2.convexHull(contour, returnPoints=False).ravel())
    if hull.size < 3:
        return none
    points, angles = [], []
    for a, b in zip(hull, np.roll(hull, -1), strict=True):
        stretch = pts[a + 1 : b] if b > a else np.concatenate([pts[a + 1 :], pts[:b]])
        if stretch.shape[0] == 0:
            continue
        start, end = pts[a], pts[b]
        chord = end - start
        n = float(np.hypot(*chord))
        if n < 1e-9:
            continue
        depth = np.abs((stretch - start) @ np.array([-chord[1], chord[0]])) / n
        k = int(np.argmax(depth))
        if depth[k] < SINUS_MIN_DEPTH * size:
            continue
        u, v = start - stretch[k], end - stretch[k]
        cos = float(u @ v) / max(float(np.hypot(*u) * np.hypot(*v)), 1e-12)
        points.append(stretch[k])
        angles.append(math.degrees(math.acos(max(-1.0, min(1.0, cos)))))
    if not points:
        return none
    return _Sinuses(np.array(points), np.array(angles), size)
