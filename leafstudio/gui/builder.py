"""Builds leaf models from scans in a worker thread, so the window keeps animating."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal

from leafstudio.digitize.build import build_leaf
from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams


@dataclass(frozen=True)
class DigitizeSettings:
    """The user's digitizing settings (None: let the digitizer decide).

    Parameters
    ----------
    dpi, px_per_cm : float, optional
        A known scale; it wins over a ruler and the file's DPI tag.
    tolerance_mm : float, optional
        Outline simplification tolerance.
    pick : (row, col), optional
        A point on the wanted leaf of a multi-leaf scan.
    """

    dpi: float | None = None
    px_per_cm: float | None = None
    tolerance_mm: float | None = None
    pick: tuple[float, float] | None = None


class _Signals(QObject):
    progress = Signal(int, float, str)
    built = Signal(int, object, str)
    failed = Signal(int, str, str)


class _BuildJob(QRunnable):
    def __init__(
        self,
        job: int,
        path: Path,
        settings: DigitizeSettings,
        motion: MotionParams | None,
        signals: _Signals,
    ) -> None:
        super().__init__()
        self._job, self._path, self._settings = job, path, settings
        self._motion, self._signals = motion, signals

    def run(self) -> None:
        def progress(fraction: float, stage: str) -> None:
            self._signals.progress.emit(self._job, fraction, stage)

        try:
            model = build_leaf(
                self._path,
                dpi=self._settings.dpi,
                px_per_cm=self._settings.px_per_cm,
                pick=self._settings.pick,
                tolerance_mm=self._settings.tolerance_mm,
                motion=self._motion,
                progress=progress,
            )
        except (ValueError, OSError, MemoryError) as error:
            self._signals.failed.emit(self._job, str(self._path), str(error) or repr(error))
        else:
            self._signals.built.emit(self._job, model, str(self._path))


class ScanBuilder(QObject):
    """Runs :func:`leafstudio.digitize.build.build_leaf` on a thread pool.

    Only the newest build's result is reported: starting a build makes older ones stale.

    Signals
    -------
    started(str)
        A build of the scan began.
    progress(float, str)
        Fraction done and the stage, from the newest build.
    built(object, str)
        The LeafModel and the scan it came from.
    failed(str, str)
        The scan and the one-line reason.
    """

    started = Signal(str)
    progress = Signal(float, str)
    built = Signal(object, str)
    failed = Signal(str, str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._pool = QThreadPool(self)
        self._pool.setMaxThreadCount(1)
        self._signals = _Signals(self)
        self._signals.progress.connect(self._on_progress)
        self._signals.built.connect(self._on_built)
        self._signals.failed.connect(self._on_failed)
        self._job = 0
        self.busy = False
        self.settings = DigitizeSettings()

    def build(
        self,
        path: Path,
        settings: DigitizeSettings | None = None,
        motion: MotionParams | None = None,
    ) -> None:
        """Start building the leaf in `path` (results arrive through the signals)."""
        if settings is not None:
            self.settings = settings
        self._job += 1
        self.busy = True
        self.started.emit(str(path))
        self._pool.start(_BuildJob(self._job, Path(path), self.settings, motion, self._signals))

    def wait(self, msecs: int = -1) -> bool:
        """Block until every build has finished (for shutdown and tests)."""
        return self._pool.waitForDone(msecs)

    def _on_progress(self, job: int, fraction: float, stage: str) -> None:
        if job == self._job:
            self.progress.emit(fraction, stage)

    def _on_built(self, job: int, model: object, path: str) -> None:
        if job == self._job:
            self.busy = False
            self.built.emit(model, path)

    def _on_failed(self, job: int, path: str, message: str) -> None:
        if job == self._job:
            self.busy = False
            self.failed.emit(path, message)


def is_leaf_model(model: object) -> bool:
    """True for a :class:`LeafModel` (a helper for signal payloads typed ``object``)."""
    return isinstance(model, LeafModel)
