"""Small image operations the digitizer's steps share: RGB conversion, hole filling, box reduction.

:func:`as_rgb8` is the one rule by which the scan reader, the segmenter and the texture take
an image array as uint8 RGB (alpha composited on white); :func:`fill_holes` fills a mask's
holes; :func:`box_reduce` averages an image over blocks of an integer size.
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["as_rgb8", "box_reduce", "fill_holes"]


def as_rgb8(image: ArrayLike) -> NDArray[np.uint8]:
    """``image`` as C-contiguous ``(H, W, 3)`` uint8 RGB: the one conversion of the digitizer.

    The rule, used by the scan reader, the segmenter and the texture alike:

    * **Channels.** Grey ``(H, W)`` or ``(H, W, 1)`` is repeated into three channels. The last
      channel of ``(H, W, 2)`` (grey + alpha) and ``(H, W, 4)`` (RGBA) is alpha, and the
      colour is composited on white, ``c * alpha + 1 * (1 - alpha)``: what shows through a
      transparent part of a scan is the paper.
    * **Samples** map to [0, 1] by their dtype: bool as 0 or 1, uint8 ``v / 255``, uint16
      (either byte order) ``v / 65535``, other integer types by 65535 when no sample exceeds
      it (Pillow's 32-bit mode holds 16-bit greyscale) and by the dtype's maximum otherwise,
      negatives clipped to 0; floating point clipped to [0, 1]. The result is
      ``rint(255 * value)`` computed in float32 (uint16 ``v`` becomes ``round(v / 257)``).
    * uint8 input without alpha, or with alpha 255 everywhere, takes no arithmetic; a
      C-contiguous uint8 RGB array is returned itself, not copied.

    Parameters
    ----------
    image : array_like, shape (H, W) or (H, W, C) with C in 1..4
        bool, integer or floating point samples.

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)

    Raises
    ------
    ValueError
        If ``image`` has another shape, no pixels, another dtype, or NaN/infinite samples.
    """
    array = np.asarray(image)
    if array.ndim == 2:
        array = array[:, :, np.newaxis]
    if array.ndim != 3 or array.shape[2] not in (1, 2, 3, 4):
        raise ValueError(
            f"unusable image array of shape {array.shape}: expected (H, W) or (H, W, C) "
            "with 1 to 4 channels"
        )
    if array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"zero-size image ({array.shape[1]} x {array.shape[0]} px)")
    channels = array.shape[2]
    if array.dtype == np.uint8 and channels in (2, 4) and bool(array[:, :, -1].min() == 255):
        array, channels = array[:, :, :-1], channels - 1  # opaque: compositing changes nothing
    if array.dtype == np.uint8 and channels in (1, 3):
        plain = np.repeat(array, 3, axis=2) if channels == 1 else array
        return np.ascontiguousarray(plain)
    unit = _unit_samples(array)
    if channels in (2, 4):
        alpha = unit[:, :, -1:]
        unit = unit[:, :, :-1] * alpha + (np.float32(1.0) - alpha)
    if unit.shape[2] == 1:
        unit = np.repeat(unit, 3, axis=2)
    out: NDArray[np.uint8] = np.rint(unit * np.float32(255.0)).astype(np.uint8)
    return np.ascontiguousarray(out)


def _unit_samples(array: NDArray[Any]) -> NDArray[np.float32]:
    """Samples as float32 in [0, 1] by the rule of :func:`as_rgb8`."""
    dtype = array.dtype
    if dtype == np.bool_:
        return array.astype(np.float32)
    if dtype == np.uint8:
        return array.astype(np.float32) / np.float32(255.0)
    if np.issubdtype(dtype, np.unsignedinteger) and dtype.itemsize == 2:
        return array.astype(np.float32) / np.float32(65535.0)
    if np.issubdtype(dtype, np.integer):
        top = float(array.max(initial=0))
        full = 65535.0 if top <= 65535 else float(np.iinfo(dtype).max)
        return np.clip(array.astype(np.float64) / full, 0.0, 1.0).astype(np.float32)
    if np.issubdtype(dtype, np.floating):
        if not np.all(np.isfinite(array)):
            raise ValueError("image holds NaN or infinite samples")
        unit: NDArray[np.float32] = np.clip(array, 0.0, 1.0).astype(np.float32)
        return unit
    raise ValueError(f"unsupported image dtype {dtype}")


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
