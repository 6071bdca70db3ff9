"""The working resolution: large scans are digitized on a copy reduced by an integer factor.

A 400 dpi A4 scan (3307 x 4677 px, 15.5 Mpx) resolves a leaf's edge to 0.06 mm, far finer
than the model keeps: its outline polygon departs from the mask by up to 0.86 mm there (the
simplification that keeps IoU >= 0.99; a working pixel is 0.13 mm), and the LeafArea
reference areas (the accuracy test) come from 100 dpi scans. Segmentation, the petiole split
and the outline cost in proportion to the pixels they look at, so scans larger than
:data:`WORKING_COPY_MAX_PIXELS` are worked on a copy reduced by the smallest power of two
that brings them under it (the 400 dpi page at 200 dpi; measured effect in
``docs/digitize.md``). The
texture is still cut from the scan itself at full resolution, the mask upsampled to it; every
point, length and area in the model is in the scan's own pixels.

Pixel-centre convention: working pixel ``(i, j)`` covers scan pixels ``f i .. f i + f - 1``,
so a working point ``p`` is the scan point ``f p + (f - 1) / 2``.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.digitize.imaging import box_reduce

__all__ = [
    "WORKING_COPY_MAX_PIXELS",
    "reduced",
    "to_scan_px",
    "to_working_px",
    "upsampled_mask",
    "upsampled_mask255",
    "work_factor",
]

#: Most pixels of the working copy (up to a reduction of 8), so the largest image digitized
#: at its own resolution: an A4 page at 300 dpi (8.7 Mpx) and a 12 Mpx camera photo are; a
#: 400 dpi A4 page (15.5 Mpx) is worked at half resolution.
WORKING_COPY_MAX_PIXELS: Final[int] = 12_000_000
#: The reductions the working copy is made at (a JPEG decodes at 1/2, 1/4, 1/8 directly).
_FACTORS: Final[tuple[int, ...]] = (1, 2, 4, 8)


def work_factor(shape: tuple[int, ...]) -> int:
    """The factor a scan of ``shape`` ``(H, W, ...)`` is worked at (1: its own resolution).

    The smallest of 1, 2, 4, 8 that brings ``H * W / f**2`` to at most
    :data:`WORKING_COPY_MAX_PIXELS` (8 for anything larger still).

    Examples
    --------
    >>> work_factor((2480, 3508)), work_factor((4677, 3307)), work_factor((9354, 6614))
    (1, 2, 4)
    """
    pixels = int(shape[0]) * int(shape[1])
    for f in _FACTORS:
        if pixels <= WORKING_COPY_MAX_PIXELS * f * f:
            return f
    return _FACTORS[-1]


def reduced(rgb: NDArray[np.uint8], factor: int) -> NDArray[np.uint8]:
    """``rgb`` box-averaged by ``factor``, cut to whole blocks: ``(H // f, W // f, 3)``.

    The working copy: :func:`~leafstudio.digitize.imaging.box_reduce` (``rgb`` itself when
    ``factor`` is 1).
    """
    return box_reduce(rgb, factor)


def to_scan_px(points: NDArray[np.float64], factor: int) -> NDArray[np.float64]:
    """Working ``(row, col)`` points as scan points (``f p + (f - 1) / 2``)."""
    if factor == 1:
        return points
    return np.asarray(points, dtype=np.float64) * factor + 0.5 * (factor - 1)


def to_working_px(points: ArrayLike, factor: int) -> NDArray[np.float64]:
    """Scan ``(row, col)`` points as working points: ``(p - (f - 1) / 2) / f``.

    The inverse of :func:`to_scan_px`.
    """
    return (np.asarray(points, dtype=np.float64) - 0.5 * (factor - 1)) / factor


def upsampled_mask(mask: NDArray[np.bool_], factor: int) -> NDArray[np.bool_]:
    """A working mask at the scan's resolution, ``(f h, f w)``, its edge smoothed.

    Bilinear interpolation of the mask (pixel centres as in :func:`to_scan_px`) cut at one
    half: the edge runs between the working pixels' centres as a line, not as steps of
    ``f`` pixels, and a working pixel's area maps to ``f**2`` scan pixels on average.
    """
    if factor == 1:
        return mask
    return upsampled_mask255(mask.view(np.uint8) * np.uint8(255), factor) > 0


def upsampled_mask255(mask255: NDArray[np.uint8], factor: int) -> NDArray[np.uint8]:
    """:func:`upsampled_mask` of a 0/255 mask, as 0/255 (one buffer at the scan's size)."""
    height, width = mask255.shape
    up = np.asarray(
        cv2.resize(mask255, (width * factor, height * factor), interpolation=cv2.INTER_LINEAR),
        dtype=np.uint8,
    )
    cv2.threshold(up, 127, 255, cv2.THRESH_BINARY, dst=up)  # >= 128: at least one half
    return up
