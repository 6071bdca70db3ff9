"""A board in a field photograph: the bed that does not reach the picture's edge (step 1b).

A flatbed scan's bed fills the border of the image. A field photograph shows a white board
(or a sheet) lying on soil or among plants: the bed colour (the light neutral mode of the
whole image, see step 1) then holds almost none of the border band. When so, the board is
the largest patch of bed colour, taken as its convex hull (a board is convex; leaves lying
over its edge do not notch it); the leaf search is kept inside it (:meth:`_Board.interior`),
the darkness cut is placed between the board and the leaves on it by Otsu's method (dull,
pale leaves are darker than the board by less than a soil-and-sky photograph's shadow cut),
and strokes (a drawn frame, handwriting) are not leaves (:func:`_is_stroke`). Names with a
leading underscore are for the other modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.background import BackgroundModel
from leafstudio.digitize.segment.foreground import _Planes, _Thresholds

__all__ = [
    "BOARD_RING_MAX",
    "_Board",
    "_board_of",
    "_is_stroke",
    "_off_board_border",
]

#: The bed holds at most this share of the image's border band when it is a board.
BOARD_RING_MAX: Final[float] = 0.15
_RING_FRACTION: Final[float] = 0.04  # the border band, as a fraction of the shorter side
_BOARD_MIN_SHARE: Final[float] = 0.2  # a board covers at least this share of the image
_BOARD_MIN_SOLIDITY: Final[float] = 0.85  # ... and this share of its convex hull
_BOARD_MARGIN: Final[float] = 0.01  # its rim (x the longer side) is left out of the search
_BED_LIGHTNESS: Final[float] = 30.0  # bed colour: within this many L units of the bed ...
_MIN_DARK_CUT: Final[float] = 8.0  # the Otsu darkness cut is never below this (L units)
#: A component whose widest point is under this fraction of sqrt(area) and that fills
#: under this share of its convex hull is strokes (doubt.py's thin_lines test).
_STROKE_RADIUS: Final[float] = 0.08
_STROKE_SOLIDITY: Final[float] = 0.2


@dataclass(frozen=True)
class _Board:
    """The board found in the reduced copy: its convex hull, and the cuts to use on it."""

    hull: NDArray[np.int32]  # (K, 1, 2) x, y in the reduced copy's pixels
    small_shape: tuple[int, int]  # (h, w) of the reduced copy
    cuts: _Thresholds

    def interior(self, shape: tuple[int, int]) -> NDArray[np.bool_]:
        """The board less its rim, in an image of ``shape`` (the scan the copy is of)."""
        height, width = shape
        sy, sx = height / self.small_shape[0], width / self.small_shape[1]
        points = self.hull.reshape(-1, 2).astype(np.float64) * (sx, sy)
        inside = np.zeros((height, width), np.uint8)
        cv2.fillPoly(inside, [np.rint(points).astype(np.int32)], 1)
        margin = max(1, round(_BOARD_MARGIN * max(height, width)))
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * margin + 1, 2 * margin + 1))
        out: NDArray[np.bool_] = cv2.erode(inside, kernel).view(bool)
        return out


def _ring(image: NDArray[np.uint8], step: int = 1) -> NDArray[np.uint8]:
    """The border band of ``image`` (every ``step``-th pixel), as one (N, 1, 3) column."""
    height, width = image.shape[:2]
    band = max(1, round(_RING_FRACTION * min(height, width)))
    parts = [
        image[:band:step, ::step],
        image[height - band :: step, ::step],
        image[band : height - band : step, :band:step],
        image[band : height - band : step, width - band :: step],
    ]
    return np.ascontiguousarray(np.concatenate([p.reshape(-1, 3) for p in parts])[:, None, :])


def _bed_like(planes: _Planes, bg: BackgroundModel, cuts: _Thresholds) -> NDArray[np.bool_]:
    """Pixels of bed colour: within the noise cuts of its chroma, darkness and lightness."""
    lightness = planes.lab[..., 0].astype(np.float32) * np.float32(100.0 / 255.0)
    near: NDArray[np.bool_] = (
        (planes.chroma <= cuts.chroma_base)
        & (planes.dark <= cuts.dark_weak)
        & (np.abs(lightness - np.float32(bg.lab[0])) < _BED_LIGHTNESS)
    )
    return near


def _off_board_border(image: NDArray[np.uint8], bg: BackgroundModel, cuts: _Thresholds) -> bool:
    """Whether the bed holds under :data:`BOARD_RING_MAX` of the border band of ``image``."""
    step = max(1, math.ceil(max(image.shape[:2]) / 800))
    ring = _Planes.of(_ring(image, step), bg, blur=False)
    return float(np.mean(_bed_like(ring, bg, cuts))) < BOARD_RING_MAX


def _board_of(small: NDArray[np.uint8], bg: BackgroundModel, cuts: _Thresholds) -> _Board | None:
    """The board in the reduced copy ``small``, or None for a scan whose bed fills its border.

    None too when the largest patch of bed colour covers under :data:`_BOARD_MIN_SHARE` of
    the image or under :data:`_BOARD_MIN_SOLIDITY` of its hull (no board to speak of).
    """
    if not _off_board_border(small, bg, cuts):
        return None
    planes = _Planes.of(small, bg, blur=False)
    bed = _bed_like(planes, bg, cuts).view(np.uint8)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(bed, connectivity=4)
    if count < 2:
        return None
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = float(stats[k, cv2.CC_STAT_AREA])
    contours, _ = cv2.findContours(
        (labels == k).view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE
    )
    hull = np.asarray(cv2.convexHull(max(contours, key=cv2.contourArea)), dtype=np.int32)
    hull_area = float(cv2.contourArea(hull))
    filled = float(cv2.contourArea(max(contours, key=cv2.contourArea)))
    if area < _BOARD_MIN_SHARE * bed.size or filled < _BOARD_MIN_SOLIDITY * hull_area:
        return None
    inside = np.zeros(bed.shape, np.uint8)
    cv2.fillPoly(inside, [hull], 1)
    dark = planes.dark[inside > 0]
    level = _otsu(dark)
    strong = float(np.clip(level, _MIN_DARK_CUT, cuts.dark_strong))
    weak = min(cuts.dark_weak, strong, max(_MIN_DARK_CUT, 0.5 * strong))
    board_cuts = replace(cuts, dark_strong=strong, dark_weak=weak)
    return _Board(hull, (small.shape[0], small.shape[1]), board_cuts)


def _otsu(values: NDArray[np.uint8]) -> float:
    """Otsu's threshold of 8-bit values: the level that best splits them in two."""
    level, _ = cv2.threshold(values.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return float(level)


def _is_stroke(filled: NDArray[np.bool_]) -> bool:
    """Whether a component (holes filled) is strokes: thin, and filling little of its hull."""
    area = float(cv2.countNonZero(filled.view(np.uint8)))
    if area == 0:
        return False
    padded = np.pad(filled, 1).view(np.uint8)
    radius = float(cv2.distanceTransform(padded, cv2.DIST_L2, 3).max())
    if radius >= _STROKE_RADIUS * math.sqrt(area):
        return False
    points = cv2.findNonZero(padded)
    hull_area = float(cv2.contourArea(cv2.convexHull(points)))
    return area < _STROKE_SOLIDITY * max(hull_area, 1.0)
