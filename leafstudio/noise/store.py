"""The process-wide store of generated noise segments: thread-safe, LRU, bounded in bytes.

:class:`~leafstudio.noise.channel.NoiseChannel` draws every generated fBm segment (and its
gathered segment tables) into the one :data:`SEGMENT_STORE`, keyed by the settings that shape
the channel (H, period, seed, method) and the segment's index. The store keeps at most
:data:`CACHE_BYTES` bytes of segment values and :data:`CACHE_TABLES` tables, least recently
used first out; :mod:`leafstudio.noise.channel` re-exports every public name here.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["CACHE_BYTES", "CACHE_TABLES", "SEGMENT_STORE", "SegmentStore"]

#: Bytes of generated segments kept by the process-wide store, all channels together (a segment
#: is 6 * 2**L bytes: 48 KiB at L = 13, 1.5 MiB at L = 18).
CACHE_BYTES = 48 * 1024 * 1024
#: Gathered segment tables kept (one per channel settings, the newest few).
CACHE_TABLES = 8

#: A channel's shape: (H, period, seed, method); the phase only shifts time.
_Key = tuple[float, float, int, str]
_Segment = tuple[NDArray[np.float64], float]


class SegmentStore:
    """The process-wide cache of generated segments: thread-safe, LRU, bounded in bytes.

    Parameters
    ----------
    max_bytes : int
        Bytes of segment values kept, all channels together; the least recently used go
        first (the newest segment always stays).
    max_tables : int
        Gathered tables (see :meth:`leafstudio.noise.channel.NoiseChannel.gaussian`) kept,
        least recently used out.
    """

    def __init__(self, max_bytes: int = CACHE_BYTES, max_tables: int = CACHE_TABLES) -> None:
        self.max_bytes = int(max_bytes)
        self.max_tables = int(max_tables)
        self._lock = threading.Lock()
        self._segments: OrderedDict[tuple[_Key, int], _Segment] = OrderedDict()
        self._tables: OrderedDict[_Key, tuple[int, int, NDArray[np.float64], Any, int]] = (
            OrderedDict()
        )
        self._bytes = 0

    @property
    def nbytes(self) -> int:
        """Bytes of segment values held now."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._segments)

    def get(self, key: _Key, k: int) -> _Segment | None:
        """Segment `k` of the channel shaped `key`, if held (it becomes the most recent)."""
        with self._lock:
            found = self._segments.get((key, k))
            if found is not None:
                self._segments.move_to_end((key, k))
            return found

    def __contains__(self, item: tuple[_Key, int]) -> bool:
        with self._lock:
            return item in self._segments

    def put(self, key: _Key, k: int, segment: _Segment) -> _Segment:
        """Keep `segment`; returns the one held (an equal one another thread stored first)."""
        with self._lock:
            held = self._segments.get((key, k))
            if held is not None:
                return held
            self._segments[(key, k)] = segment
            self._bytes += segment[0].nbytes
            while self._bytes > self.max_bytes and len(self._segments) > 1:
                _, (values, _start) = self._segments.popitem(last=False)
                self._bytes -= values.nbytes
            return segment

    def table(self, key: _Key) -> tuple[int, int, NDArray[np.float64], Any, int] | None:
        """The newest gathered table of the channel shaped `key`, if held."""
        with self._lock:
            found = self._tables.get(key)
            if found is not None:
                self._tables.move_to_end(key)
            return found

    def hold_table(self, key: _Key, table: tuple[int, int, NDArray[np.float64], Any, int]) -> None:
        """Keep `table` as the channel's newest gathered table."""
        with self._lock:
            self._tables[key] = table
            self._tables.move_to_end(key)
            while len(self._tables) > self.max_tables:
                self._tables.popitem(last=False)

    def clear(self) -> None:
        """Forget every segment and table (benchmarks measure cold costs this way)."""
        with self._lock:
            self._segments.clear()
            self._tables.clear()
            self._bytes = 0


#: The one store every :class:`~leafstudio.noise.channel.NoiseChannel` of the process draws into.
SEGMENT_STORE = SegmentStore()
