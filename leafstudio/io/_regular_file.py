"""Bounded reads of regular files only: a FIFO, a device or a folder is refused, never waited on.

The leaf model file and its external texture are both read through :func:`read_bounded`, so a
hostile path can neither block a load nor make it read without limit.
"""

from __future__ import annotations

import contextlib
import io
import os
import stat
from collections.abc import Iterator
from pathlib import Path

from leafstudio._checks import read_capped

__all__ = ["NotRegularError", "holds", "open_regular", "read_bounded"]


class NotRegularError(Exception):
    """The path names a FIFO, a device, a socket or a folder, not a regular file."""


@contextlib.contextmanager
def open_regular(path: Path) -> Iterator[io.BufferedReader]:
    """Open `path` for reading only if it is a regular file (a FIFO is never waited on).

    The type is checked before opening (``stat``) and again on the opened descriptor (a file
    swapped for a FIFO in between is refused too); ``O_NONBLOCK`` keeps the open itself from
    blocking on a FIFO.

    Raises
    ------
    NotRegularError
        When `path` is not a regular file.
    OSError
        When it cannot be opened (``FileNotFoundError`` when missing).
    """
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise NotRegularError(str(path))
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise NotRegularError(str(path))
        handle = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with handle:
        yield handle


def read_bounded(path: Path, limit: int) -> bytes | None:
    """The bytes of the regular file `path`, or None when it holds more than `limit` bytes.

    Raises what :func:`open_regular` raises.
    """
    with open_regular(path) as handle:
        data = read_capped(handle, os.fstat(handle.fileno()).st_size, limit + 1)
    return None if len(data) > limit else data


def holds(path: Path, data: bytes) -> bool:
    """Whether `path` is a regular file with exactly the bytes `data` (read at most that many)."""
    try:
        with open_regular(path) as handle:
            return handle.read(len(data) + 1) == data
    except (OSError, NotRegularError):
        return False
