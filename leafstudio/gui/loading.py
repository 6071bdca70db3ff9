"""Reading leaf-model files off the GUI thread, for the main window.

A big or hostile file must not freeze the window: :class:`ModelLoader` reads it on a thread
and reports, on the GUI thread, the model read (:attr:`ModelLoader.loaded`) or why it could
not be (:attr:`ModelLoader.failed`).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future
from pathlib import Path

from PySide6.QtCore import QObject, QTimer, Signal

from leafstudio._pools import LazyPool
from leafstudio.io import LeafModelError
from leafstudio.model import LeafModel

__all__ = [
    "LOAD_POLL_MS",
    "ModelLoader",
    "scan_of",
]

#: Milliseconds between looks at a model being loaded.
LOAD_POLL_MS = 15

#: The thread leaf-model files are read on (never the GUI thread).
_load_pool = LazyPool(1, "leafstudio-load")


def scan_of(model: LeafModel, path: Path) -> Path | None:
    """The scan a model saved at `path` was made from, when that file exists.

    A relative scan path is taken from the model file's folder.
    """
    if model.source.path is None:
        return None
    scan = Path(model.source.path)
    if not scan.is_absolute():
        scan = path.parent / scan
    return scan if scan.is_file() else None


class ModelLoader(QObject):
    """Reads one leaf-model file at a time on a thread.

    Parameters
    ----------
    read : callable
        Reads a leaf-model file (:func:`leafstudio.io.load_leaf`); called on the thread.
        It may raise LeafModelError, OSError, ValueError or MemoryError for a bad file (their
        message is what :attr:`failed` carries); anything else is an internal error.
    parent : QObject, optional
        Qt parent.

    Signals
    -------
    loaded(object, str)
        The :class:`LeafModel` read, and the file it was read from.
    failed(str, str)
        The file, and why it could not be read (the message a user is shown).
    """

    loaded = Signal(object, str)
    failed = Signal(str, str)

    def __init__(self, read: Callable[[Path], LeafModel], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._read = read
        self._job: tuple[Path, Future[LeafModel]] | None = None
        self._timer = QTimer(self)
        self._timer.setInterval(LOAD_POLL_MS)
        self._timer.timeout.connect(self._check)

    @property
    def busy(self) -> bool:
        """True while a file is being read."""
        return self._job is not None

    def load(self, path: Path) -> None:
        """Start reading `path`; one signal reports the outcome later (on the GUI thread)."""
        path = Path(path)
        self._job = (path, _load_pool().submit(self._read, path))
        self._timer.start()

    def wait(self, timeout_s: float = 60.0) -> None:
        """Block until the file being read is read or failed, and report it (scripts, tests)."""
        if self._job is not None:
            self._job[1].exception(timeout=timeout_s)
            self._check()

    def _check(self) -> None:
        if self._job is None:
            self._timer.stop()
            return
        path, future = self._job
        if not future.done():
            return
        self._job = None
        self._timer.stop()
        error = future.exception()
        if error is None:
            self.loaded.emit(future.result(), str(path))
            return
        known = isinstance(error, LeafModelError | OSError | ValueError | MemoryError)
        self.failed.emit(str(path), str(error) if known else f"internal error: {error!r}")
