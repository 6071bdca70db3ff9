"""Foreign parts cut off a leaf they touch: tape, a page edge, a label (package notes, step 5b).

A component of the leaf rule is one leaf and whatever touches it. A part of it whose colour
is nearer the bed's than the body's (cream tape, a grey page edge, a white label's rim)
and whose shape is manufactured (a straight strip, or a block against the image's border)
is not leaf, and is cut off. Names with a leading underscore are for the other modules of
:mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.foreground import _Planes

__all__ = [
    "_drop_foreign_parts",
]

#: A foreign part is at least this thick (radius, as a fraction of the image's longer side).
FOREIGN_MIN_RADIUS_FRACTION: Final[float] = 0.003
#: ... and at least this share of the component's pixels.
FOREIGN_MIN_SHARE: Final[float] = 0.005
#: The body must lie at least this far from the bed (Lab units) for colours to tell parts.
_MIN_BODY_CONTRAST: Final[float] = 15.0
#: A pixel is off the body when this many times as far from its colour as from the bed's.
_OFF_MARGIN: Final[float] = 1.5
#: A body at least this chromatic (Lab units) tells grey parts from its own.
_CHROMATIC_BODY: Final[float] = 12.0
#: A part's least-area rectangle filled this much, this elongated, is a straight strip.
_STRIP_FILL: Final[float] = 0.75
_STRIP_ASPECT: Final[float] = 3.0
#: A part within this many radii of the image's edge lies against the border.
_BORDER_REACH: Final[float] = 1.0
#: What is left: the largest piece, and every piece at least this share of it.
_KEEP_SHARE: Final[float] = 0.2


def _drop_foreign_parts(
    crop: NDArray[np.bool_],
    planes: _Planes,
    corner: tuple[int, int],
    shape: tuple[int, int],
    min_area: int,
) -> NDArray[np.bool_]:
    """``crop`` less its foreign parts; ``crop`` itself when it has none.

    A pixel is *off* the body when its Lab colour is clearly nearer the bed's (``planes``'
    chroma distance and darkening) than the body's (the median colour of ``crop``; see
    :func:`_off_body`). A foreign part
    is a run of off pixels thicker than :data:`FOREIGN_MIN_RADIUS_FRACTION` of the image
    (the leaf's own blended rim and its pale veins are thinner), of at least
    :data:`FOREIGN_MIN_SHARE` of the component, on its outline, and shaped as nothing grown
    is: a straight strip (its least-area rectangle at least :data:`_STRIP_FILL` full and
    :data:`_STRIP_ASPECT` times as long as wide) or lying against the image's border. Such
    parts, and the off pixels within their thickness of them, are removed; of what remains
    the largest piece is kept with every piece at least :data:`_KEEP_SHARE` of it and of
    ``min_area`` pixels. ``corner`` is ``(row, col)`` of ``crop`` in an image of ``shape``.

    The parts are looked for on every ``step``-th pixel (``step`` about a third of the
    radius, so a part is still a few samples thick); only the cut is made in full.
    """
    radius = max(2.0, FOREIGN_MIN_RADIUS_FRACTION * max(shape))
    step = max(1, int(radius // 3))
    sparse = (slice(None, None, step), slice(None, None, step))
    small = np.ascontiguousarray(crop[sparse])
    samples = _Planes(planes.lab[sparse], planes.chroma[sparse], planes.dark[sparse])
    body = _body_colour(small, samples)
    if body is None:
        return crop
    off = _off_body(small, samples, body)
    found = _foreign(small, off, radius / step, corner, step, shape, min_area / step**2)
    if found is None:
        return crop
    # The cut, in full: off pixels within the radius of the parts (nearest-upsampled).
    height, width = crop.shape
    up = cv2.resize(found.view(np.uint8), None, fx=step, fy=step, interpolation=cv2.INTER_NEAREST)
    grow = 2 * round(radius) + 1
    near = cv2.dilate(
        up[:height, :width], cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (grow, grow))
    )
    rows, cols = np.flatnonzero(near.any(axis=1)), np.flatnonzero(near.any(axis=0))
    window = (slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1))
    off_here = _off_body(crop[window], planes.window(*window), body)
    kept = crop.copy()
    kept[window] &= ~(off_here & (near[window] > 0))
    return _largest_pieces(kept, min_area)


def _foreign(
    crop: NDArray[np.bool_],
    off: NDArray[np.bool_],
    radius: float,
    corner: tuple[int, int],
    step: int,
    shape: tuple[int, int],
    min_area: float,
) -> NDArray[np.bool_] | None:
    """The foreign parts of a (sampled) component, or None if it has none.

    ``off`` its pixels off the body, ``radius`` the least thickness in its samples,
    ``corner`` and ``step`` where its samples lie in the image of ``shape``.
    """
    least = max(min_area, FOREIGN_MIN_SHARE * float(cv2.countNonZero(crop.view(np.uint8))))
    if cv2.countNonZero(off.view(np.uint8)) < least:
        return None  # too few off pixels for a part of its own
    padded = np.pad(off, 1).view(np.uint8)
    depth = cv2.distanceTransform(padded, cv2.DIST_L2, 3)[1:-1, 1:-1]
    core = depth > radius
    if cv2.countNonZero(core.view(np.uint8)) == 0:
        return None
    reach = cv2.distanceTransform((~core).view(np.uint8), cv2.DIST_L2, 3)
    opened = (reach <= radius) & off
    count, labels, stats, _ = cv2.connectedComponentsWithStats(
        opened.view(np.uint8), connectivity=8
    )
    foreign = np.zeros(count, bool)
    outside = _outside(crop)
    large = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] >= least)
    for k in large[large > 0].tolist():
        x, y, w, h = (int(v) for v in stats[k, :4])
        part = labels[y : y + h, x : x + w] == k
        if not np.any(part & outside[y : y + h, x : x + w]):
            continue  # enclosed: a pale patch of the blade
        box = (
            corner[0] + step * y,
            corner[1] + step * x,
            corner[0] + step * (y + h),
            corner[1] + step * (x + w),
        )
        foreign[k] = _is_strip(part) or _against_border(box, shape, step * _BORDER_REACH * radius)
    if not foreign.any():
        return None
    out: NDArray[np.bool_] = foreign[np.asarray(labels, dtype=np.int32)]
    return out


def _body_colour(crop: NDArray[np.bool_], planes: _Planes) -> tuple[float, float, float] | None:
    """The median 8-bit Lab of ``crop``; None when within :data:`_MIN_BODY_CONTRAST` of the bed."""
    mask = crop.view(np.uint8)
    dark = _masked_median(np.ascontiguousarray(planes.dark), mask)
    chroma = _masked_median(np.ascontiguousarray(planes.chroma), mask)
    if np.hypot(dark, chroma) < _MIN_BODY_CONTRAST:
        return None
    lab = planes.lab
    lightness, a, b = (_masked_median(np.ascontiguousarray(lab[..., i]), mask) for i in range(3))
    return lightness, a, b


def _off_body(
    crop: NDArray[np.bool_], planes: _Planes, body: tuple[float, float, float]
) -> NDArray[np.bool_]:
    """The pixels of ``crop`` clearly nearer the bed's colour than the ``body``'s (8-bit Lab).

    Clearly: :data:`_OFF_MARGIN` times as far from the body's colour as from the bed's (a
    pale petiole or a glossy patch of a dark leaf lies about half-way, and is not off). On
    a chromatic body (chroma at least :data:`_CHROMATIC_BODY`) grey of the pixel's own
    lightness counts as the bed's colour too (a grey ruler, a dark page edge).
    """
    levels = np.arange(256, dtype=np.float32)
    squares = levels**2
    lab = planes.lab
    to_body = np.take(((levels - body[0]) * np.float32(100.0 / 255.0)) ** 2, lab[..., 0])
    to_body += np.take((levels - body[1]) ** 2, lab[..., 1])
    to_body += np.take((levels - body[2]) ** 2, lab[..., 2])
    to_bed = np.take(squares, planes.chroma) + np.take(squares, planes.dark)
    if np.hypot(body[1] - 128.0, body[2] - 128.0) >= _CHROMATIC_BODY:
        grey = (levels - 128.0) ** 2
        to_bed = np.minimum(to_bed, np.take(grey, lab[..., 1]) + np.take(grey, lab[..., 2]))
    off: NDArray[np.bool_] = crop & (to_body > np.float32(_OFF_MARGIN**2) * to_bed)
    return off


def _masked_median(plane: NDArray[np.uint8], mask: NDArray[np.uint8]) -> float:
    """The median of the 8-bit ``plane`` over ``mask`` (the lower middle value)."""
    hist = cv2.calcHist([plane], [0], mask, [256], [0, 256]).ravel()
    cumulative = np.cumsum(hist)
    return float(np.searchsorted(cumulative, 0.5 * cumulative[-1]))


def _outside(crop: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Pixels of ``crop``'s box next to its outside (not in an enclosed hole), one deep."""
    flood = np.pad(crop, 1).view(np.uint8).copy()
    cv2.floodFill(flood, None, (0, 0), 2)  # the outside, from the padding's corner
    exterior = flood == 2
    grown = cv2.dilate(exterior.view(np.uint8), np.ones((3, 3), np.uint8)).view(bool)
    out: NDArray[np.bool_] = grown[1:-1, 1:-1] & crop
    return out


def _is_strip(part: NDArray[np.bool_]) -> bool:
    """Whether ``part`` fills most of a long least-area rectangle (tape, a page edge)."""
    points = cv2.findNonZero(part.view(np.uint8))
    (_, _), (rect_w, rect_h), _ = cv2.minAreaRect(points)
    rect_w, rect_h = rect_w + 1.0, rect_h + 1.0
    fill = float(len(points)) / max(rect_w * rect_h, 1.0)
    aspect = max(rect_w, rect_h) / max(min(rect_w, rect_h), 1.0)
    return fill > _STRIP_FILL and aspect > _STRIP_ASPECT


def _against_border(box: tuple[int, int, int, int], shape: tuple[int, int], reach: float) -> bool:
    """Whether the box ``(r0, c0, r1, c1)`` comes within ``reach`` px of the image's edge."""
    r0, c0, r1, c1 = box
    return min(r0, c0, shape[0] - r1, shape[1] - c1) <= reach


def _largest_pieces(mask: NDArray[np.bool_], min_area: int) -> NDArray[np.bool_]:
    """The largest 8-connected piece of ``mask`` and every one :data:`_KEEP_SHARE` of it."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.view(np.uint8), connectivity=8)
    if count <= 1:
        return mask
    sizes = stats[:, cv2.CC_STAT_AREA].copy()
    sizes[0] = 0
    keep = (sizes >= _KEEP_SHARE * sizes.max()) & (sizes >= min_area)
    keep[0] = False
    out: NDArray[np.bool_] = keep[np.asarray(labels, dtype=np.int32)]
    return out
