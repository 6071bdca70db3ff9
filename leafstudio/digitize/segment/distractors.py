"""Components that look manufactured rather than grown (package notes, step 6).

Rectangles and straight strips (rulers, tape, paint chips, colour-card patches, reference
squares, labels), neutral stuff along the image border, neutral discs (coins, washers) and
colour charts, told by shape and colour statistics. Names with a leading underscore are for
the other modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "_distractor_reason",
    "_inside",
]


def _distractor_reason(
    crop: NDArray[np.bool_],
    filled: NDArray[np.bool_],
    box: tuple[int, int, int, int],
    lab: NDArray[np.uint8] | None,
    shape: tuple[int, int],
    *,
    one_piece: bool = False,
) -> str | None:
    """Why a component looks manufactured rather than grown, or None if it looks a leaf.

    ``lab`` None (a silhouette, no colours): only the shape rules apply. ``one_piece``:
    ``filled`` is known to be one 8-connected component (its outline is then read from its
    rows' end pixels, which have the same convex hull, instead of traced). The rules are
    tried in order, the first that applies naming the reason: the bounding rectangle
    (:func:`_box_reason`), the image border (:func:`_border_reason`), a neutral disc
    (:func:`_disc_reason`), a colour chart (:func:`_chart_reason`).
    """
    outline = _hull(filled) if one_piece else _largest_outline(filled)
    if outline is None:
        return "empty"
    filled_area = float(cv2.countNonZero(filled.view(np.uint8)))
    colours = None if lab is None else _ColourStats.of(lab, crop)
    # Without colours nothing is known to be neutral: the colour rules below do not apply.
    median_chroma = np.inf if colours is None else colours.median_chroma
    return (
        _box_reason(outline, filled_area, shape)
        or _border_reason(crop, filled, box, shape, median_chroma)
        or _disc_reason(outline, filled_area, median_chroma)
        or _chart_reason(colours)
    )


def _box_reason(
    outline: NDArray[np.int32], filled_area: float, shape: tuple[int, int]
) -> str | None:
    """A rectangle, a straight strip or a hair-thin line, from the least-area rectangle."""
    (_, _), (rect_w, rect_h), _ = cv2.minAreaRect(outline)
    rect_w, rect_h = rect_w + 1.0, rect_h + 1.0  # contour runs through pixel centres
    rect_fill = filled_area / max(rect_w * rect_h, 1.0)
    long_side, short_side = max(rect_w, rect_h), max(min(rect_w, rect_h), 1.0)
    aspect = long_side / short_side
    height, width = shape
    if rect_fill > 0.87:
        return "rectangle"  # colour-card patches, reference squares, labels, paint chips
    if rect_fill > 0.80 and aspect > 3.0:
        return "straight strip"  # tape, rulers, paint-chip strips, scanner-lid edges
    if short_side < 0.008 * max(height, width) and aspect > 8.0:
        return "hair-thin"  # a scratch, a fibre, a lid edge
    return None


def _border_reason(
    crop: NDArray[np.bool_],
    filled: NDArray[np.bool_],
    box: tuple[int, int, int, int],
    shape: tuple[int, int],
    median_chroma: float,
) -> str | None:
    """Neutral or thin stuff lying mostly along the image border (``inf`` chroma: unknown)."""
    height, width = shape
    thin = _thinner_than(filled, 0.01 * min(height, width))
    if median_chroma < 8.0 or thin:
        along_border = _border_fraction(crop, box, shape)
        if median_chroma < 8.0 and along_border > 0.6:
            return "neutral, along the border"  # a black surround, a frame, a lid shadow
        if thin and along_border > 0.5:
            return "thin, along the border"  # what is left of tape or a frame after clearing
    return None


def _disc_reason(
    outline: NDArray[np.int32], filled_area: float, median_chroma: float
) -> str | None:
    """A neutral disc: filling most of its enclosing circle (``inf`` chroma: unknown)."""
    (_, _), radius = cv2.minEnclosingCircle(outline)
    radius += 0.5
    if median_chroma < 12.0 and filled_area / max(np.pi * radius * radius, 1.0) > 0.75:
        return "neutral disc"  # coins, washers
    return None


def _chart_reason(colours: _ColourStats | None) -> str | None:
    """A colour chart: many saturated pixels, spread over five hue sextants or more."""
    if colours is None:
        return None
    sextants = colours.sextants
    if colours.rich > 50 and np.count_nonzero(sextants >= 0.03 * sextants.sum()) >= 5:
        return "colour chart"  # saturated patches of (nearly) every hue
    return None


def _largest_outline(filled: NDArray[np.bool_]) -> NDArray[np.int32] | None:
    """The outer contour of largest area of ``filled``, or None if it is empty."""
    contours, _ = cv2.findContours(
        filled.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    if not contours:
        return None
    outline = max(contours, key=cv2.contourArea)
    return np.asarray(outline, dtype=np.int32)


def _hull(mask: NDArray[np.bool_]) -> NDArray[np.int32] | None:
    """Convex hull of a mask with a pixel in every row (its rows' first and last pixels)."""
    if mask.size == 0:
        return None
    rows = np.arange(mask.shape[0], dtype=np.int32)
    first = np.argmax(mask, axis=1).astype(np.int32)
    last = (mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)).astype(np.int32)
    points = np.concatenate([np.stack([first, rows], 1), np.stack([last, rows], 1)])
    return np.asarray(cv2.convexHull(points), dtype=np.int32)


@dataclass(frozen=True)
class _ColourStats:
    """Colour statistics of a component's pixels, from their 2-D (a, b) histogram.

    The same numbers as computed pixel by pixel (every pixel with the same 8-bit (a, b) has
    the same chroma and hue), at the cost of one masked histogram.
    """

    median_chroma: float
    rich: int  # pixels with chroma > 15
    sextants: NDArray[np.int64]  # their count per 60-degree hue sextant

    @classmethod
    def of(cls, lab: NDArray[np.uint8], mask: NDArray[np.bool_]) -> _ColourStats:
        hist = cv2.calcHist(
            [np.ascontiguousarray(lab)],
            [1, 2],
            np.ascontiguousarray(mask).view(np.uint8),
            [256, 256],
            [0, 256, 0, 256],
        )
        counts = np.rint(hist).astype(np.int64).ravel()  # index a8 * 256 + b8
        a_b = _AB_CHROMA
        order = _AB_ORDER
        total = int(counts.sum())
        if total == 0:
            return cls(0.0, 0, np.zeros(6, np.int64))
        cumulative = np.cumsum(counts[order])
        # np.median: the middle value, or the mean of the two middle ones (in float32).
        lo = a_b[order[np.searchsorted(cumulative, (total - 1) // 2 + 1)]]
        hi = a_b[order[np.searchsorted(cumulative, total // 2 + 1)]]
        median = float((lo + hi) / np.float32(2.0))
        rich = a_b > 15.0
        sextants = np.bincount(_AB_SEXTANT[rich], weights=counts[rich], minlength=6)[:6]
        return cls(median, int(counts[rich].sum()), np.rint(sextants).astype(np.int64))


def _ab_tables() -> tuple[NDArray[np.float32], NDArray[np.intp], NDArray[np.intp]]:
    """Chroma and hue sextant of every 8-bit (a, b), and the (a, b) in order of chroma.

    Indexed ``a8 * 256 + b8``, in float32 as the per-pixel formulas have them.
    """
    a = np.repeat(np.arange(256, dtype=np.float32) - np.float32(128.0), 256)
    b = np.tile(np.arange(256, dtype=np.float32) - np.float32(128.0), 256)
    chroma = np.hypot(a, b)
    hue = np.degrees(np.arctan2(b, a)) % np.float32(360.0)
    sextant = (hue // np.float32(60.0)).astype(np.intp)
    return chroma, sextant, np.argsort(chroma, kind="stable")


_AB_CHROMA, _AB_SEXTANT, _AB_ORDER = _ab_tables()


def _inside(box: tuple[int, int, int, int], outer: tuple[int, int, int, int]) -> bool:
    """Whether ``box`` lies within ``outer`` grown by a tenth of its size on every side."""
    grow_r = 0.1 * (outer[2] - outer[0])
    grow_c = 0.1 * (outer[3] - outer[1])
    return (
        box[0] >= outer[0] - grow_r
        and box[1] >= outer[1] - grow_c
        and box[2] <= outer[2] + grow_r
        and box[3] <= outer[3] + grow_c
    )


def _half_width(mask: NDArray[np.bool_]) -> float:
    """Radius of the largest disc inside ``mask`` (its thickest point), in pixels."""
    padded = np.pad(mask, 1).view(np.uint8)
    return float(cv2.distanceTransform(padded, cv2.DIST_L2, 3).max())


def _thinner_than(mask: NDArray[np.bool_], limit: float) -> bool:
    """Whether :func:`_half_width` of ``mask`` is below ``limit``.

    Decided on blocks of 4 x 4 pixels first when the mask is large: a block-level distance
    D (from a full block to the nearest block that is not full) guarantees a disc of about
    4 (D - 1) pixels, so only masks that are not clearly thicker than the limit need the
    full-resolution transform.
    """
    k = 4
    if min(mask.shape) >= 16 * k:
        full = cv2.erode(mask.view(np.uint8), np.ones((k, k), np.uint8), anchor=(0, 0))
        blocks = np.pad(np.ascontiguousarray(full[::k, ::k]), 1)
        depth = float(cv2.distanceTransform(blocks, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).max())
        if k * (depth - 1.5) >= limit:
            return False
    return _half_width(mask) < limit


def _border_fraction(
    crop: NDArray[np.bool_], box: tuple[int, int, int, int], shape: tuple[int, int]
) -> float:
    """Fraction of the component's pixels within 10 % of the image's shorter side of an edge."""
    height, width = shape
    reach = 0.10 * min(height, width)
    total = cv2.countNonZero(crop.view(np.uint8))
    # Pixels at distance >= reach from every edge: rows and columns in [ceil(reach),
    # size - 1 - ceil(reach)] (distance d = min(r, H - 1 - r, c, W - 1 - c), integer).
    edge = math.ceil(reach)
    r0, r1 = max(edge - box[0], 0), min(height - edge - box[0], crop.shape[0])
    c0, c1 = max(edge - box[1], 0), min(width - edge - box[1], crop.shape[1])
    inner = 0
    if r1 > r0 and c1 > c0:
        inner = cv2.countNonZero(np.ascontiguousarray(crop[r0:r1, c0:c1]).view(np.uint8))
    return float(total - inner) / max(total, 1)
