"""Builds leaf models from scans off the GUI thread, so the window keeps animating.

The digitizer runs in a separate **process** (one, started in the background when the first
window opens, its imports done before the user opens a scan), watched by a worker thread that
relays its progress as Qt signals. A process rather than a thread because parts of the
digitizer hold Python's GIL for tens of milliseconds at a time (scikit-image's skeleton, numpy
reductions on 15-megapixel images), which starved the GUI thread of frames; the worker also
runs at a lower scheduling priority, so on a 2-core machine the animation keeps its share. A
crash of the worker (a decoder fault, the out-of-memory killer) is reported as a failed build
and a new worker started; the window and its leaf are untouched.
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing
import os
import queue
import threading
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing.queues import Queue
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal

from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams

#: Seconds between looks at the worker's progress queue while a build runs.
_POLL_S = 0.05
#: Scheduling niceness added to the worker process (POSIX).
WORKER_NICENESS = 10

_progress_queue: Queue[tuple[int, float, str]] | None = None  # in the worker process


def _init_worker(progress_queue: Queue[tuple[int, float, str]]) -> None:
    """Worker process start: lower its priority and import the digitizer once."""
    global _progress_queue
    _progress_queue = progress_queue
    if hasattr(os, "nice"):
        with contextlib.suppress(OSError):
            os.nice(WORKER_NICENESS)
    import leafstudio.digitize.build  # noqa: F401  (the imports are the slow part of a start)


def _ready() -> bool:
    return True


def _build_in_worker(
    job: int, path: Path, settings: DigitizeSettings, motion: MotionParams | None
) -> LeafModel:
    """Runs in the worker process: build the leaf, sending progress to the parent."""
    from leafstudio.digitize.build import build_leaf

    def progress(fraction: float, stage: str) -> None:
        if _progress_queue is not None:
            _progress_queue.put((job, fraction, stage))

    return build_leaf(
        path,
        dpi=settings.dpi,
        px_per_cm=settings.px_per_cm,
        pick=settings.pick,
        tolerance_mm=settings.tolerance_mm,
        motion=motion,
        progress=progress,
    )


class DigitizerProcess:
    """The one worker process all windows share, restarted after a crash.

    Use :func:`digitizer_process` to get it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._context = multiprocessing.get_context("spawn")
        self._executor: ProcessPoolExecutor | None = None
        self.progress_queue: Queue[tuple[int, float, str]] = self._context.Queue()

    def executor(self) -> ProcessPoolExecutor:
        """The pool of one worker, started (in the background) on first use."""
        with self._lock:
            if self._executor is None:
                self._executor = ProcessPoolExecutor(
                    max_workers=1,
                    mp_context=self._context,
                    initializer=_init_worker,
                    initargs=(self.progress_queue,),
                )
            return self._executor

    def warm_up(self) -> Future[bool]:
        """Start the worker now, so the first scan does not wait for its imports."""
        return self.executor().submit(_ready)

    def restart(self) -> None:
        """Drop a broken worker; the next build starts a fresh one."""
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)

    def shutdown(self) -> None:
        """Stop the worker (at exit), killing a build still running."""
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is None:
            return
        processes: dict[int, Any] = dict(getattr(executor, "_processes", None) or {})
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes.values():
            if process.is_alive():
                process.terminate()
            process.join(timeout=2.0)


_digitizer: DigitizerProcess | None = None
_digitizer_lock = threading.Lock()


def digitizer_process() -> DigitizerProcess:
    """The shared :class:`DigitizerProcess` (created on first call, stopped at exit)."""
    global _digitizer
    with _digitizer_lock:
        if _digitizer is None:
            _digitizer = DigitizerProcess()
            atexit.register(_digitizer.shutdown)
        return _digitizer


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
        worker = digitizer_process()
        path = str(self._path)
        try:
            future = worker.executor().submit(
                _build_in_worker, self._job, self._path, self._settings, self._motion
            )
            while True:
                try:
                    job, fraction, stage = worker.progress_queue.get(timeout=_POLL_S)
                except queue.Empty:
                    if future.done():
                        break
                    continue
                self._signals.progress.emit(job, fraction, stage)
            model = future.result()
        except BrokenProcessPool:
            worker.restart()
            self._signals.failed.emit(
                self._job, path, "the digitizer process stopped unexpectedly (out of memory?)"
            )
        except (ValueError, OSError, MemoryError) as error:
            self._signals.failed.emit(self._job, path, str(error) or repr(error))
        except Exception as error:  # a bug in the digitizer must not leave the build hanging
            self._signals.failed.emit(
                self._job, path, f"internal error while digitizing: {error!r}"
            )
        else:
            self._signals.built.emit(self._job, model, path)


class ScanBuilder(QObject):
    """Runs :func:`leafstudio.digitize.build.build_leaf` in the worker process.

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
        digitizer_process().warm_up()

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
