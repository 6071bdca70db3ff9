"""The scan as the segmenter reads it: uint8 RGB, and its coarse and reduced copies.

Any accepted image array becomes contiguous ``(H, W, 3)`` uint8 (:func:`_as_rgb_uint8`, by
the rule of :func:`~leafstudio.digitize.imaging.as_rgb8`); a large scan gets a copy
box-averaged by an integer factor (:func:`coarse_factor`, :func:`_coarse`) and a copy of
:data:`BED_ESTIMATE_SIDE_PX` px the bed and the cuts are estimated on (:func:`_reduced`, area
resampling at a scale that is not a whole fraction). Names with a leading underscore are
for the other modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.imaging import as_rgb8, box_reduce

__all__ = [
    "BED_ESTIMATE_SIDE_PX",
    "_as_rgb_uint8",
    "_border",
    "_coarse",
    "_reduced",
    "_reduced_from",
    "coarse_factor",
]

#: Longer side, in pixels, of the reduced copy the bed colour and the cuts are estimated on.
BED_ESTIMATE_SIDE_PX: Final[int] = 800
#: A scan longer than this (px) is first classified on a copy reduced by an integer factor
#: to at most about this size (see :class:`_Field`).
_COARSE_SIDE: Final[int] = 1000


def _as_rgb_uint8(rgb: NDArray[Any]) -> NDArray[np.uint8]:
    """:func:`~leafstudio.digitize.imaging.as_rgb8` of an image of at least 2 x 2 px.

    Raises
    ------
    ValueError
        As :func:`~leafstudio.digitize.imaging.as_rgb8` does, and if the image is smaller.
    """
    out = as_rgb8(rgb)
    if out.shape[0] < 2 or out.shape[1] < 2:
        raise ValueError(f"image too small to segment: {out.shape[1]} x {out.shape[0]} px")
    return out


def _border(
    image: NDArray[np.uint8], top: int, bottom: int, left: int, right: int, kind: int
) -> NDArray[np.uint8]:
    """``image`` padded by OpenCV's border of ``kind`` (``cv2.BORDER_*``)."""
    return np.asarray(cv2.copyMakeBorder(image, top, bottom, left, right, kind), np.uint8)


def coarse_factor(shape: tuple[int, ...]) -> int:
    """The integer factor a scan of ``shape`` is first classified at (1: not reduced).

    A scan longer than about 1000 px is classified on a copy box-averaged by this factor
    first (see the package notes, step 3); :func:`coarse_look` takes that copy made another
    way (a JPEG decoded at a reduced scale).
    """
    return max(1, max(shape[:2]) // _COARSE_SIDE)


def _coarse(image: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], int]:
    """The scan box-averaged by an integer factor ``f``, and ``f``.

    ``f`` (:func:`coarse_factor`) brings the longer side to at most about
    :data:`_COARSE_SIDE` px; rows and columns past a multiple of ``f`` are left out. A scan
    that small already is returned as it is.
    """
    f = coarse_factor(image.shape)
    return box_reduce(image, f), f


def _reduced(
    image: NDArray[np.uint8], coarse: tuple[NDArray[np.uint8], int] | None = None
) -> NDArray[np.uint8]:
    """The copy of :data:`BED_ESTIMATE_SIDE_PX` px the bed and the cuts are estimated on.

    Made from the coarse copy (:func:`_coarse`, passed in when already made), which costs
    a fraction of reducing the whole scan again and is the same box average to within
    rounding.
    """
    height, width = image.shape[:2]
    if max(height, width) <= BED_ESTIMATE_SIDE_PX:
        return image
    return _reduced_from((height, width), _coarse(image) if coarse is None else coarse)


def _reduced_from(
    shape: tuple[int, ...], coarse: tuple[NDArray[np.uint8], int]
) -> NDArray[np.uint8]:
    """:func:`_reduced` of a scan of ``shape`` (longer than :data:`BED_ESTIMATE_SIDE_PX`).

    Made from ``coarse`` (the coarse copy and its factor).
    """
    height, width = shape[:2]
    scale = BED_ESTIMATE_SIDE_PX / max(height, width)
    source, _ = coarse
    if max(source.shape[:2]) <= BED_ESTIMATE_SIDE_PX:  # the coarse copy is small enough itself
        return source
    size = (max(2, round(width * scale)), max(2, round(height * scale)))
    small = np.asarray(cv2.resize(source, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    return small
