"""Long jobs (digitizing, rendering clips) in a worker process, watched from a thread.

The work runs in a separate **process** (one, shared by every window, started in the
background when the first window opens so its imports are done before the user needs it),
watched by a Qt worker thread that relays its progress as signals. A process rather than a
thread because parts of the digitizer hold Python's GIL for tens of milliseconds at a time
(scikit-image's skeleton, numpy reductions on 15-megapixel images), which starved the GUI
thread of frames; the worker also runs at a lower scheduling priority, so on a 2-core machine
the animation keeps its share. A crash of the worker (a decoder fault, the out-of-memory
killer) is reported as a failed job and a new worker started; the window and its leaf are
untouched.

Task functions run in the worker and must be importable at module level; they get
``(report, *args)`` where ``report(fraction, stage)`` sends progress to the window
(:mod:`leafstudio.gui.tasks`).
"""

from __future__ import annotations

import atexit
import contextlib
import itertools
import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from PySide6.QtCore import QObject, QRunnable, QThreadPool, Signal

__all__ = [
    "WORKER_NICENESS",
    "ProgressBoard",
    "TaskRunner",
    "WorkerProcess",
    "worker_process",
]

#: Seconds between looks at the worker's progress queue while a job runs.
_POLL_S = 0.05
#: Seconds between the worker's looks at whether the application still runs.
_PARENT_POLL_S = 0.5
#: Scheduling niceness added to the worker process (POSIX).
WORKER_NICENESS = 10

#: Longest stage text relayed, bytes.
_STAGE_BYTES = 160


class ProgressBoard:
    """The worker's latest progress, in shared memory without locks.

    A queue or a lock shared with the worker can be left broken by a worker killed in the
    middle of a write (half a message in the pipe, or a lock never released), and the
    window's next read would wait forever. This board is read without waiting: the worker
    writes stage, fraction and job, then bumps a sequence number; the window polls it and
    relays the newest state (intermediate states may be skipped, which a progress bar does
    not mind). A torn read can at worst show a stale stage text for one poll.
    """

    def __init__(self, context: Any) -> None:
        self.sequence = context.Value("q", 0, lock=False)
        self.job = context.Value("q", 0, lock=False)
        self.fraction = context.Value("d", 0.0, lock=False)
        self.stage = context.Array("c", _STAGE_BYTES, lock=False)

    def post(self, job: int, fraction: float, stage: str) -> None:
        """Worker side: publish a progress report."""
        self.stage.value = stage.encode("utf-8")[: _STAGE_BYTES - 1]
        self.fraction.value = fraction
        self.job.value = job
        self.sequence.value += 1

    def read(self) -> tuple[int, int, float, str]:
        """Window side: (sequence, job, fraction, stage) as last posted."""
        stage = bytes(self.stage.value).decode("utf-8", errors="replace")
        return self.sequence.value, self.job.value, self.fraction.value, stage


_board: ProgressBoard | None = None  # set in the worker process


def _exit_with_parent(parent_pid: int) -> None:
    """Worker side: end this process when the window's process is gone (killed, crashed)."""
    while True:
        time.sleep(_PARENT_POLL_S)
        if os.getppid() != parent_pid:  # re-parented: the application died
            os._exit(0)


def _init_worker(board: ProgressBoard, parent_pid: int) -> None:
    """Worker process start: lower its priority and import the heavy modules once."""
    global _board
    _board = board
    # A killed application cannot ask its worker to stop: the worker watches for it. (The
    # application's pid comes with the call: it may already be gone when this runs.)
    if os.getppid() != parent_pid:
        os._exit(0)
    threading.Thread(
        target=_exit_with_parent, args=(parent_pid,), name="parent-watch", daemon=True
    ).start()
    if hasattr(os, "nice"):
        with contextlib.suppress(OSError):
            os.nice(WORKER_NICENESS)
    import leafstudio.gui.tasks  # noqa: F401  (its imports are the slow part of a start)


def _ready() -> bool:
    return True


def _run_task(job: int, task: Callable[..., Any], args: tuple[Any, ...]) -> Any:
    """In the worker: run `task` with a progress reporter tagged with `job`."""

    def report(fraction: float, stage: str) -> None:
        if _board is not None:
            _board.post(job, float(fraction), str(stage))

    return task(report, *args)


class WorkerProcess:
    """The one worker process all windows share, restarted after a crash.

    Use :func:`worker_process` to get it.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._context = multiprocessing.get_context("spawn")
        self._executor: ProcessPoolExecutor | None = None
        self.board = ProgressBoard(self._context)

    def executor(self) -> ProcessPoolExecutor:
        """The pool of one worker, started (in the background) on first use."""
        with self._lock:
            if self._executor is None:
                self._executor = ProcessPoolExecutor(
                    max_workers=1,
                    mp_context=self._context,
                    initializer=_init_worker,
                    initargs=(self.board, os.getpid()),
                )
            return self._executor

    def pids(self) -> list[int]:
        """Process ids of the running worker (empty before it starts)."""
        with self._lock:
            executor = self._executor
        processes = getattr(executor, "_processes", None) or {}
        return [p.pid for p in processes.values() if p.pid is not None]

    def warm_up(self) -> Future[bool]:
        """Start the worker now, so the first job does not wait for its imports.

        A worker that died while idle (killed, out of memory) is replaced first.
        """
        try:
            return self.executor().submit(_ready)
        except BrokenProcessPool:
            self.restart()
            return self.executor().submit(_ready)

    def restart(self) -> None:
        """Drop a broken worker; the next job starts a fresh one."""
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)

    def shutdown(self) -> None:
        """Stop the worker (at exit), killing a job still running."""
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


_job_numbers = itertools.count(1)
_worker: WorkerProcess | None = None
_worker_lock = threading.Lock()


def worker_process() -> WorkerProcess:
    """The shared :class:`WorkerProcess` (created on first call, stopped at exit)."""
    global _worker
    with _worker_lock:
        if _worker is None:
            _worker = WorkerProcess()
            atexit.register(_worker.shutdown)
        return _worker


class _Signals(QObject):
    progress = Signal(int, float, str)
    finished = Signal(int, object, str)
    failed = Signal(int, str, str)


class _RelayedTask(QRunnable):
    """Submits one task to the worker process and relays its progress until it ends."""

    def __init__(
        self,
        job: int,
        path: str,
        task: Callable[..., Any],
        args: tuple[Any, ...],
        expected_errors: tuple[type[BaseException], ...],
        signals: _Signals,
    ) -> None:
        super().__init__()
        self._job, self._path, self._task, self._args = job, path, task, args
        self._expected, self._signals = expected_errors, signals

    def run(self) -> None:
        worker = worker_process()
        try:
            future = worker.executor().submit(_run_task, self._job, self._task, self._args)
            seen = worker.board.read()[0]
            while True:
                wait([future], timeout=_POLL_S)
                sequence, job, fraction, stage = worker.board.read()
                if sequence != seen:
                    seen = sequence
                    self._signals.progress.emit(job, fraction, stage)
                if future.done():
                    break
            result = future.result()
        except BrokenProcessPool:
            worker.restart()
            self._signals.failed.emit(
                self._job, self._path, "the worker process stopped unexpectedly (out of memory?)"
            )
        except self._expected as error:
            self._signals.failed.emit(self._job, self._path, str(error) or repr(error))
        except Exception as error:  # a bug in a task must not leave the job hanging
            self._signals.failed.emit(self._job, self._path, f"internal error: {error!r}")
        else:
            self._signals.finished.emit(self._job, result, self._path)


class TaskRunner(QObject):
    """Runs tasks in the worker process one after another; reports only the newest.

    Starting a job makes older ones of this runner stale: their results are dropped.

    Signals
    -------
    started(str)
        A job on the file began.
    progress(float, str)
        Fraction done and the stage, from the newest job.
    finished(object, str)
        The task's result and the file.
    failed(str, str)
        The file and the one-line reason.
    """

    started = Signal(str)
    progress = Signal(float, str)
    finished = Signal(object, str)
    failed = Signal(str, str)

    def __init__(
        self,
        expected_errors: tuple[type[BaseException], ...] = (ValueError, OSError, MemoryError),
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self._expected = expected_errors
        self._pool = QThreadPool(self)
        self._pool.setMaxThreadCount(1)
        self._signals = _Signals(self)
        self._signals.progress.connect(self._on_progress)
        self._signals.finished.connect(self._on_finished)
        self._signals.failed.connect(self._on_failed)
        self._job = 0
        self.busy = False
        worker_process().warm_up()

    def run(self, path: str, task: Callable[..., Any], *args: Any) -> None:
        """Start ``task(report, *args)`` in the worker (results arrive through the signals)."""
        self._job = next(_job_numbers)  # unique across runners: the board is shared
        self.busy = True
        self.started.emit(path)
        self._pool.start(_RelayedTask(self._job, path, task, args, self._expected, self._signals))

    def wait(self, msecs: int = -1) -> bool:
        """Block until every job has finished (for shutdown and tests)."""
        return self._pool.waitForDone(msecs)

    def _on_progress(self, job: int, fraction: float, stage: str) -> None:
        if job == self._job:
            self.progress.emit(fraction, stage)

    def _on_finished(self, job: int, result: object, path: str) -> None:
        if job == self._job:
            self.busy = False
            self.finished.emit(result, path)

    def _on_failed(self, job: int, path: str, message: str) -> None:
        if job == self._job:
            self.busy = False
            self.failed.emit(path, message)
