"""Array aliases and the argument checks every model record uses (read-only copies)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "FloatArray",
    "IntArray",
    "UInt8Array",
    "finite_points",
    "image_point",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int32]
UInt8Array = NDArray[np.uint8]


def finite_points(value: ArrayLike, name: str, width: int, *, min_rows: int = 0) -> FloatArray:
    """A read-only finite float64 copy of shape (N, width), N >= min_rows."""
    arr = np.array(value, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name}: must have shape (N, {width}), got {arr.shape}")
    if arr.shape[0] < min_rows:
        raise ValueError(f"{name}: needs at least {min_rows} points, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    arr.flags.writeable = False
    return arr


def image_point(value: ArrayLike, name: str) -> tuple[float, float]:
    """`value` as a finite ``(row, col)`` pair of floats (ValueError otherwise)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be a finite (row, col) pair, got {value!r}")
    return (float(arr[0]), float(arr[1]))
