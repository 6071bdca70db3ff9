"""Argument checks shared by every layer: finite numbers, ranges, counts, 1-D signals.

The messages start with the argument's name, so callers can report the field that is wrong.
"""

from __future__ import annotations

import math
import numbers
from typing import BinaryIO

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "as_signal",
    "brief_integer",
    "check_count",
    "check_finite",
    "check_hurst",
    "check_non_negative",
    "check_positive",
    "json_path",
    "read_capped",
    "value_kind",
]


def check_hurst(hurst: float, name: str = "hurst") -> float:
    """Return `hurst` as a float, or raise ``ValueError`` unless 0 < H < 1."""
    value = check_finite(hurst, name)
    if not 0.0 < value < 1.0:
        raise ValueError(f"{name}: must be in (0, 1), got {value!r}")
    return value


def check_finite(value: float, name: str) -> float:
    """Return `value` as a float, or raise ``ValueError`` if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: must be a real number, got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ValueError(f"{name}: must be finite, got {result!r}")
    return result


def check_positive(value: float, name: str) -> float:
    """Return `value` as a float, or raise ``ValueError`` unless it is finite and > 0."""
    result = check_finite(value, name)
    if result <= 0.0:
        raise ValueError(f"{name}: must be > 0, got {result!r}")
    return result


def check_non_negative(value: float, name: str) -> float:
    """Return `value` as a float, or raise ``ValueError`` unless it is finite and >= 0."""
    result = check_finite(value, name)
    if result < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {result!r}")
    return result


def check_count(value: int, name: str, minimum: int, maximum: int | None = None) -> int:
    """Return `value` as an int, or raise ``ValueError`` unless it is an integer in range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name}: must be an integer, got {value!r}")
    result = int(value)
    if result < minimum or (maximum is not None and result > maximum):
        upper = "" if maximum is None else f" and <= {maximum}"
        raise ValueError(f"{name}: must be >= {minimum}{upper}, got {result}")
    return result


def as_signal(x: ArrayLike, name: str = "x", minimum_length: int = 16) -> NDArray[np.float64]:
    """Return `x` as a finite 1-D float64 array of at least `minimum_length` samples."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name}: must be one-dimensional, got shape {arr.shape}")
    if arr.size < minimum_length:
        raise ValueError(f"{name}: needs at least {minimum_length} samples, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


# ---------------------------------------------------------------------------------------------
# words for messages about parsed JSON (the leaf model file, presets)


def json_path(where: str, key: str) -> str:
    """The JSON path of `key` inside the object at `where` (``""`` is the top level)."""
    return key if not where else f"{where}.{key}"


def value_kind(value: object) -> str:
    """What `value` is, said briefly for an error message (a string shows 40 characters)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    return repr(value)


def brief_integer(value: int) -> str:
    """A huge integer, said briefly (a 400-digit number is not worth echoing)."""
    if abs(value) < 10**30:
        return str(value)
    count = int(abs(value).bit_length() * math.log10(2)) + 1  # str() refuses 4,300+ digits
    return f"a number of about {count} digits"


# ---------------------------------------------------------------------------------------------
# bounded reads

#: Chunks a file that grew after its stat is read on in.
_CHUNK_BYTES = 1 << 20


def read_capped(file: BinaryIO, expected: int, cap: int) -> bytes:
    """At most `cap` bytes of `file`, with buffers sized by its `expected` length.

    ``file.read(cap)`` would allocate `cap` bytes (a gigabyte for a scan) before shrinking to
    the file's size; this asks for the stat's size plus one, and reads on in small chunks only
    if the file has grown since. A result of `cap` bytes means the file holds at least that.
    """
    first = min(expected, cap - 1) + 1
    data = file.read(first)
    if len(data) < first:
        return data
    parts, total = [data], len(data)
    while total < cap:
        chunk = file.read(min(_CHUNK_BYTES, cap - total))
        if not chunk:
            break
        parts.append(chunk)
        total += len(chunk)
    return b"".join(parts)
