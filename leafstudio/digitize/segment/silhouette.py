"""Telling a binary silhouette (an image of exactly two colours) from a scan.

A silhouette has no bed colour to model: it is segmented by level, the level that does not
hold most of the image's border being leaf (see :func:`_two_levels`). Names with a leading
underscore are for the other modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "_two_levels",
    "is_two_level",
]


def is_two_level(rgb: NDArray[np.uint8]) -> bool:
    """Whether ``rgb`` (uint8 RGB) is a binary silhouette, segmented by level (not colour).

    See the Notes of :func:`segment_leaves`. A photograph or scan is told at once, from a
    sample of its pixels.
    """
    return _two_levels(np.ascontiguousarray(rgb)) is not None


def _two_levels(image: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], NDArray[np.uint8]] | None:
    """``(leaf, bed)`` colours of a two-level image (a binary silhouette), else None.

    Only images of exactly two colours qualify (a bilevel, palette or thresholded PNG; not a
    JPEG of one, whose compression noise makes it a photograph). The bed is the level that
    holds most of the image's border (on a tie, most of the image). A sample of the pixels
    rules out the common case, a photograph or a scan, at once.
    """
    height, width = image.shape[:2]
    step = max(1, math.isqrt(height * width // 20_000))
    sample = np.ascontiguousarray(image[::step, ::step]).reshape(-1, 3)
    packed = (sample[:, 0].astype(np.uint32) << 16) | (sample[:, 1].astype(np.uint32) << 8)
    values, first = np.unique(packed | sample[:, 2], return_index=True)
    if values.size > 2:
        return None
    colours = [sample[i].copy() for i in first.tolist()]
    if values.size == 1:  # the sample missed the other level, if there is one
        other = np.flatnonzero(cv2.inRange(image, colours[0], colours[0]).ravel() == 0)
        if other.size == 0:
            return None  # one level: a blank page
        colours.append(image.reshape(-1, 3)[other[0]].copy())
    counts = [cv2.countNonZero(cv2.inRange(image, c, c)) for c in colours]
    if sum(counts) != height * width:
        return None
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    on_border = [int(np.count_nonzero((border == c).all(axis=1))) for c in colours]
    bed = int(np.argmax(on_border)) if on_border[0] != on_border[1] else int(np.argmax(counts))
    return colours[1 - bed], colours[bed]
