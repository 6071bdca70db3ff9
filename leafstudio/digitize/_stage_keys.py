"""What a build's stages are kept under: a one-entry-per-stage memo and the keys of its inputs.

A rebuild after an edit (:class:`~leafstudio.digitize.rebuild.Rebuilder`) takes again what
the last build made from the same inputs. A key is equal exactly when the inputs are: the
file by its path, identity, size and modification time; corrections and points by their
exact values.
"""

from __future__ import annotations

import os
from collections.abc import Hashable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize import work
from leafstudio.model import Corrections

__all__ = ["StageMemo", "array_key", "mask_key", "source_key"]


class StageMemo:
    """The latest value of each stage of a build, under the key of the inputs it came from.

    One entry per stage: a new key replaces the old value (a rebuild after an edit needs
    only the last build's). A ``None`` key is never kept nor found (inputs that cannot be
    named, e.g. an array whose contents may change).
    """

    def __init__(self) -> None:
        self._entries: dict[str, tuple[Hashable, Any]] = {}

    def look(self, stage: str, key: Hashable | None) -> Any | None:
        """The value kept for `stage` under `key`, or None."""
        if key is None:
            return None
        entry = self._entries.get(stage)
        return entry[1] if entry is not None and entry[0] == key else None

    def keep(self, stage: str, key: Hashable | None, value: Any) -> None:
        """Keep `value` for `stage` under `key` (the stage's older value is dropped)."""
        if key is not None:
            self._entries[stage] = (key, value)

    def clear(self) -> None:
        """Forget every stage."""
        self._entries.clear()


def array_key(points: NDArray[Any] | None) -> Hashable:
    """A key equal for arrays of the same shape, type and values (None for None)."""
    if points is None:
        return None
    a = np.ascontiguousarray(points)
    return (a.shape, a.dtype.str, a.tobytes())


def source_key(image_or_path: object, full_resolution: bool) -> Hashable | None:
    """The key of a scan file as read and segmented; None for anything but a path.

    A file that cannot be looked at has no key either (reading it gives the error).
    """
    if not isinstance(image_or_path, str | os.PathLike):
        return None
    path = os.fspath(image_or_path)
    try:
        stat = os.stat(path)
    except (OSError, ValueError):
        return None
    real = os.path.realpath(path)
    # (The working copy's size limit decides the factor the scan is worked at.)
    limit = work.WORKING_COPY_MAX_PIXELS
    return (
        path,
        real,
        stat.st_dev,
        stat.st_ino,
        stat.st_size,
        stat.st_mtime_ns,
        full_resolution,
        limit,
    )


def mask_key(corrections: Corrections | None) -> Hashable:
    """The key of the corrections that decide which pixels are leaf (strokes, exclusions).

    No corrections and corrections that change no pixel (moved landmarks, an edited
    outline) have the same key: the region found is the same.
    """
    if corrections is None or not corrections.changes_mask:
        return ()
    strokes = tuple((s.kind, array_key(s.polygon_px)) for s in corrections.strokes)
    exclusions = tuple(array_key(p) for p in corrections.exclusions_px)
    return (strokes, exclusions)
