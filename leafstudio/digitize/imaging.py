"""Small image operations the digitizer's steps share: RGB conversion, hole filling, box reduction.

:func:`as_rgb8` is the one rule by which the segmenter and the texture take an image array
as uint8 RGB (the scan reader composites alpha on white instead, and keeps its own rule:
:mod:`leafstudio.digitize.read`); :func:`fill_holes` fills a mask's holes; :func:`box_reduce`
averages an image over blocks of an integer size.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["as_rgb8", "box_reduce", "fill_holes"]


def as_rgb8(image: ArrayLike) -> NDArray[np.uint8]:
    """``image`` as C-contiguous ``(H, W, 3)`` uint8 RGB.

    A grey ``(H, W)`` image is repeated into three channels; of an ``(H, W, 4)`` image the
    fourth channel (alpha) is ignored, not composited. Samples map to 0..255 by their dtype:
    uint8 as they are, uint16 ``v`` to ``round(v / 257)``, bool to 0 or 255, floating point
    clipped to [0, 1] and scaled by 255 (rounded half to even, in the array's own float
    precision). A C-contiguous uint8 RGB array is returned itself, not copied.

    Parameters
    ----------
    image : array_like, shape (H, W), (H, W, 3) or (H, W, 4)
        uint8, uint16, bool or floating point samples.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)

    Raises
    ------
    ValueError
        If ``image`` has another shape or dtype (other integer types included).
    """
    array = np.asarray(image)
    if array.ndim == 2:
        array = np.repeat(array[:, :, np.newaxis], 3, axis=2)
    if array.ndim != 3 or array.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W), (H, W, 3) or (H, W, 4) image, got {array.shape}")
    array = array[:, :, :3]
    out: NDArray[np.uint8]
    if array.dtype == np.uint8:
        out = np.ascontiguousarray(array)
    elif array.dtype == np.uint16:  # v * (255 / 65535) in float32 rounds as v / 257 exactly
        out = np.rint(array.astype(np.float32) * np.float32(255.0 / 65535.0)).astype(np.uint8)
    elif array.dtype == np.bool_:
        out = np.ascontiguousarray(array.astype(np.uint8) * np.uint8(255))
    elif np.issubdtype(array.dtype, np.floating):
        out = np.rint(np.clip(array, 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        raise ValueError(f"unsupported image dtype {array.dtype}")
    return out


def fill_holes(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask`` with every hole filled.

    A hole is background not 4-connected to the outside of the mask (the mask is taken as
    surrounded by background, so background touching its border is never a hole).

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)

    Returns
    -------
    ndarray of bool, shape (H, W)
        A new array; ``mask`` is not changed.
    """
    h, w = mask.shape
    padded = np.zeros((h + 2, w + 2), np.uint8)
    padded[1:-1, 1:-1] = mask
    cv2.floodFill(padded, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 2, flags=4)
    filled: NDArray[np.bool_] = padded[1:-1, 1:-1] != 2
    return filled


def box_reduce(image: NDArray[np.uint8], factor: int) -> NDArray[np.uint8]:
    """``image`` averaged over ``factor`` x ``factor`` blocks: shape ``(H // f, W // f, ...)``.

    Rows and columns past the last whole block are left out. Each output pixel is its
    block's mean, rounded to the nearest integer (OpenCV's area resampling at an integer
    scale). A ``factor`` of 1 returns ``image`` itself.

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W) or (H, W, C)
        At least ``factor`` pixels each way.
    factor : int
        The block side, at least 1.

    Returns
    -------
    ndarray of uint8
        C-contiguous (unless ``factor`` is 1).
    """
    if factor == 1:
        return image
    height, width = image.shape[0] // factor, image.shape[1] // factor
    whole = image[: height * factor, : width * factor]
    small = cv2.resize(whole, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(small, dtype=np.uint8)
