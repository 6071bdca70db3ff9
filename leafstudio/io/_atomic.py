"""Atomic file replacement: the one way every LeafStudio file is written.

A save writes its bytes to a temporary file in the target's folder, named
``.NAME.<host>-<pid>.<random>.lstmp`` so that it is recognisably ours, holds an exclusive
``flock`` on it while writing, fsyncs it and renames it over ``NAME`` (atomic on POSIX). A
process killed mid-save leaves its temporary file behind; the next save to the same ``NAME``
removes such leftovers, and only those: files matching that exact pattern whose lock is free
and whose writer is gone (its pid no longer exists on this host, or the file is older than
:data:`STALE_TEMP_S`).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import re
import secrets
import socket
import stat
import sys
import time
from pathlib import Path

__all__ = [
    "STALE_TEMP_S",
    "TEMP_SUFFIX",
    "atomic_write",
    "fsync_folder",
    "remove_stale_temps",
    "temp_pattern",
    "write_new",
]

#: The suffix of every temporary file :func:`atomic_write` creates.
TEMP_SUFFIX = ".lstmp"
#: A leftover temporary file this old (seconds) is stale even if its pid looks alive.
STALE_TEMP_S = 600.0


def _host_tag() -> str:
    """Eight hex digits naming this machine (temp files on shared folders say whose they are)."""
    return hashlib.sha256(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def temp_pattern(name: str) -> re.Pattern[str]:
    """The names of :func:`atomic_write`'s temporary files for the target file `name`."""
    return re.compile(
        "\\."
        + re.escape(name)
        + r"\.(?P<host>[0-9a-f]{8})-(?P<pid>[0-9]+)\.[0-9a-f]{16}"
        + re.escape(TEMP_SUFFIX)
    )


def atomic_write(path: Path, data: bytes) -> None:
    """Write `data` to `path` so that a crash leaves either the old file or the new one.

    The bytes go to a temporary file in the same folder (see the module's docstring), which is
    flushed and fsynced and then renamed over `path` (atomic on POSIX); the folder is fsynced so
    the rename is durable. The new file keeps the old one's permissions, or gets those a plain
    ``open`` would (0o666 less the umask). Leftovers of earlier saves to `path` that were killed
    are removed first.

    Parameters
    ----------
    path : Path
        The file to create or replace.
    data : bytes
        Its new content.

    Raises
    ------
    OSError
        When the folder is not writable or the disk is full; `path` is then unchanged and no
        temporary file is left.
    """
    remove_stale_temps(path)
    temp = _create_temp(path)
    try:
        _write_locked(temp, data, _file_mode(path))
        os.replace(temp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise
    fsync_folder(path.parent)


def write_new(path: Path, data: bytes) -> bool:
    """Create `path` with `data` atomically, never replacing an existing file.

    Parameters
    ----------
    path : Path
        The file to create.
    data : bytes
        Its content.

    Returns
    -------
    bool
        True when the file was created; False when `path` already existed (it is then left
        exactly as it was, whatever it holds).
    """
    remove_stale_temps(path)
    temp = _create_temp(path)
    try:
        _write_locked(temp, data, _file_mode(path))
        try:
            os.link(temp, path)  # fails if `path` exists: nothing is ever overwritten
        except FileExistsError:
            return False
        except OSError:
            # a file system without hard links: the check and the rename are not one step
            if os.path.lexists(path):
                return False
            os.replace(temp, path)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(temp)
    fsync_folder(path.parent)
    return True


def fsync_folder(folder: Path) -> None:
    """Make a rename in `folder` durable (best effort: not every platform can)."""
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def remove_stale_temps(path: Path) -> list[Path]:
    """Remove the temporary files that killed saves to `path` left behind; return them.

    Only regular files whose name matches :func:`temp_pattern` are candidates, and of those
    only ones no live writer holds: the exclusive lock is free and either the writer's pid is
    gone from this host or the file is older than :data:`STALE_TEMP_S`.
    """
    pattern = temp_pattern(path.name)
    removed: list[Path] = []
    folder = path.parent if str(path.parent) else Path(".")
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    here = _host_tag()
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match is None:
            continue
        try:
            info = entry.stat(follow_symlinks=False)
        except OSError:
            continue
        if not stat.S_ISREG(info.st_mode):
            continue
        old = time.time() - info.st_mtime > STALE_TEMP_S
        gone = match["host"] == here and not _pid_alive(int(match["pid"]))
        if (old or gone) and _unlink_if_unlocked(Path(entry.path)):
            removed.append(Path(entry.path))
    return removed


def _create_temp(path: Path) -> Path:
    """A new, empty temporary file beside `path` (``O_EXCL``: never someone else's)."""
    folder = path.parent if str(path.parent) else Path(".")
    while True:
        name = f".{path.name}.{_host_tag()}-{os.getpid()}.{secrets.token_hex(8)}{TEMP_SUFFIX}"
        temp = folder / name
        try:
            fd = os.open(temp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        except FileExistsError:
            continue
        os.close(fd)
        return temp


def _write_locked(temp: Path, data: bytes, mode: int) -> None:
    """Fill `temp` with `data` under an exclusive lock, then flush and fsync it."""
    with open(temp, "r+b") as handle:
        _lock(handle.fileno(), blocking=True)
        os.chmod(temp, mode)
        handle.write(data)
        handle.truncate()
        handle.flush()
        os.fsync(handle.fileno())


def _lock(fd: int, *, blocking: bool) -> bool:
    if sys.platform == "win32":
        return True
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True


def _unlink_if_unlocked(temp: Path) -> bool:
    """Delete `temp` if no process holds its lock (a dead writer's locks are released)."""
    if sys.platform == "win32":
        return False
    try:
        fd = os.open(temp, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode) or not _lock(fd, blocking=False):
            return False
        os.unlink(temp)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def _pid_alive(pid: int) -> bool:
    if pid <= 0 or sys.platform == "win32":  # Windows' os.kill would terminate the process
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # it exists, but belongs to someone else
    return True


def _file_mode(path: Path) -> int:
    """The existing file's permissions, or those the umask gives a new file."""
    try:
        return path.stat().st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask
