"""``leafstudio digitize``: many scans to leaf model files and one CSV of measurements.

The scans are built by ``jobs`` worker processes (:func:`~leafstudio.batch.scan.digitize_scan`;
one job, or one scan, runs in this process), or on a Dask cluster (``scheduler``,
:mod:`leafstudio.batch.cluster`); this process writes each scan's rows, journal line and
failures as the scan finishes (:class:`~leafstudio.batch.journal.BatchFiles`), and a cluster's
models too, so the CSV's rows come in the order the scans finish, which with more than one job
may differ from the order of the scans; the set of rows does not depend on ``jobs`` or on
where the scans were built.

A scan that fails (not an image, truncated, empty, no leaf) gets a one-line message naming it
on stderr and a line in ``failures.csv``; the rest of the batch is still processed, and the
exit code is 2 at the end.

Each scan is built on one thread, OpenCV's included (a worker's budget:
:func:`~leafstudio.batch.scan.init_worker`; and one job's in this process:
:func:`~leafstudio.batch.scan.digitize_scan_alone`), so ``jobs`` workers use ``jobs`` cores.

Start-up: this process imports neither the digitizer nor Dask (a local batch never imports
Dask). With more than one job the workers' server process (``forkserver``) is started first,
so that it imports the digitizer on one core while this process sets the batch up on another.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TextIO

from leafstudio.batch.inputs import Inputs, expand_inputs, model_stems
from leafstudio.batch.progress import Progress
from leafstudio.batch.scan import (
    BatchInterruptedError,
    ScanJob,
    ScanResult,
    Settings,
    check_options,
    digitize_scan,
    digitize_scan_alone,
    file_sha256,
    init_worker,
    load_corrections,
)

if TYPE_CHECKING:
    from leafstudio.batch.journal import BatchFiles

__all__ = ["WORKER_THREAD_ENV", "check_jobs", "default_jobs", "run_digitize"]

_PREFIX = "leafstudio digitize:"

#: What the workers import before their first scan (in the server they are forked from): the
#: digitizer, the file format, and their first-call set-up (:mod:`leafstudio.batch._preload`).
_PRELOAD = ["leafstudio.batch._preload"]

#: Thread pools of the numeric libraries, one thread each in the workers (the workers share
#: the cores; a variable the user set is left as it is).
WORKER_THREAD_ENV = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)


def default_jobs() -> int:
    """The cores this process may use (``os.process_cpu_count``, else the affinity mask)."""
    count = getattr(os, "process_cpu_count", None)
    if callable(count):
        found = count()
        if isinstance(found, int):
            return max(1, found)
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def check_jobs(jobs: int | None) -> None:
    """Refuse a ``--jobs`` under 1 (ValueError naming the option); None means all cores."""
    if jobs is not None and jobs < 1:
        raise ValueError(f"--jobs: must be a whole number >= 1, got {jobs!r}")


def _settings(
    dpi: float | None,
    px_per_cm: float | None,
    reference_square_cm: float | None,
    all_leaves: bool,
    tolerance_mm: float | None,
    full_resolution: bool,
    corrections_path: str | None,
) -> Settings:
    """The batch's :class:`Settings`; the corrections file is checked here (ValueError)."""
    corrections_sha256 = None
    if corrections_path is not None:
        if all_leaves:
            raise ValueError("--corrections: corrects one leaf; it can't go with --all")
        load_corrections(corrections_path)
        corrections_sha256 = file_sha256(corrections_path)
    return Settings(
        dpi=dpi,
        px_per_cm=px_per_cm,
        reference_square_cm=reference_square_cm,
        all_leaves=all_leaves,
        tolerance_mm=tolerance_mm,
        full_resolution=full_resolution,
        corrections_path=corrections_path,
        corrections_sha256=corrections_sha256,
    )


@contextlib.contextmanager
def _one_thread_each() -> Iterator[None]:
    """:data:`WORKER_THREAD_ENV` set to 1 (where unset) for processes started meanwhile."""
    added = [name for name in WORKER_THREAD_ENV if name not in os.environ]
    for name in added:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


def _context() -> multiprocessing.context.BaseContext:
    """How worker processes start: never as a fork of this process and its threads.

    ``forkserver`` where there is one (POSIX): forked from a server that imported the
    digitizer once (started now, see the module); ``spawn`` elsewhere.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(_PRELOAD)
    from multiprocessing import forkserver

    with _one_thread_each():
        forkserver.ensure_running()
    return context


class _Backend(Protocol):
    """Where the scans are built: :meth:`results` gives each job's result as it finishes."""

    def results(self, jobs: Sequence[ScanJob]) -> Iterator[ScanResult]: ...  # pragma: no cover

    def close(self) -> None: ...  # pragma: no cover


class _Local:
    """`workers` processes on this machine (this process itself for one)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._context = _context() if workers > 1 else None

    def results(self, jobs: Sequence[ScanJob]) -> Iterator[ScanResult]:
        """Each job's result as it finishes (in `jobs`' order in this process)."""
        if self._context is None or len(jobs) <= 1:
            for job in jobs:
                yield digitize_scan_alone(job)
            return
        workers = min(self.workers, len(jobs))
        with _one_thread_each():  # for spawn, which starts each worker afresh
            pool = ProcessPoolExecutor(workers, self._context, initializer=init_worker)
            try:
                futures = [pool.submit(digitize_scan, job) for job in jobs]
            except BaseException:
                pool.shutdown(wait=True, cancel_futures=True)
                raise
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Nothing to release (the pool ends with :meth:`results`)."""


def _backend(scheduler: str | None, jobs: int | None, scans: int) -> _Backend:
    """The cluster at `scheduler`, else `jobs` local workers (fewer for fewer `scans`)."""
    if scheduler is None:
        workers = default_jobs() if jobs is None else jobs
        return _Local(max(1, min(workers, scans)))
    if jobs is not None:
        raise ValueError("--jobs: for a local batch; with --scheduler the cluster's workers build")
    from leafstudio.batch.cluster import DaskBatch

    return DaskBatch(scheduler)


def _record(result: ScanResult, files: BatchFiles, progress: Progress) -> bool:
    """Write one finished scan's models (if it brought them), rows or failure; True if failed."""
    if result.error is None:
        try:
            files.finished(result)
        except OSError as error:
            result = ScanResult(result.scan, error=f"{result.scan}: could not write ({error})")
    if result.error is not None:
        files.failed(result.scan, result.error)
        progress.message(f"{_PREFIX} {result.error}")
        progress.step(result.scan, None, result.peak_rss_mib)
        return True
    for warning in result.warnings:
        progress.message(f"{_PREFIX} {result.scan}: {warning}")
    progress.step(result.scan, len(result.rows), result.peak_rss_mib)
    return False


def _run(jobs: Sequence[ScanJob], backend: _Backend, files: BatchFiles, progress: Progress) -> int:
    """Build `jobs`, recording each as it finishes; return how many failed."""
    failed = 0
    try:
        for result in backend.results(jobs):
            failed += _record(result, files, progress)
    except BrokenProcessPool as error:
        progress.message(f"{_PREFIX} a worker process died ({error}); run again with --resume")
        failed += 1
    except BatchInterruptedError as error:  # a cluster's scheduler lost
        progress.message(f"{_PREFIX} {error}")
        failed += 1
    return failed


def _batch(
    inputs: Inputs,
    pending: Sequence[str],
    backend: _Backend,
    out: Path,
    files: BatchFiles,
    settings: Settings,
    err: TextIO,
) -> int:
    """Build the `pending` scans of `inputs` with the batch's files set up; return the failures."""
    for argument, problem in inputs.problems:
        files.failed(argument, problem)
        print(f"{_PREFIX} {problem}", file=err)
    stems = dict(zip(inputs.scans, model_stems(inputs.scans), strict=True))
    progress = Progress(len(pending), err, shown=len(inputs.scans) > 1, skipped=len(files.done))
    work = [ScanJob(scan, stems[scan], str(out), settings) for scan in pending]
    failed = _run(work, backend, files, progress)
    progress.close()
    return failed


def run_digitize(
    scans: Sequence[str],
    *,
    out_dir: str = ".",
    dpi: float | None = None,
    px_per_cm: float | None = None,
    all_leaves: bool = False,
    csv_path: str | None = None,
    tolerance_mm: float | None = None,
    full_resolution: bool = False,
    stderr: TextIO | None = None,
    reference_square_cm: float | None = None,
    corrections_path: str | None = None,
    jobs: int | None = None,
    resume: bool = False,
    recursive: bool = False,
    scheduler: str | None = None,
) -> int:
    """Digitize `scans`; return 0, or 2 when any of them failed.

    Parameters
    ----------
    scans : sequence of str
        Scan files, folders and globs (:func:`~leafstudio.batch.inputs.expand_inputs`).
    out_dir : str
        The models folder (made if missing). Model names: :mod:`leafstudio.batch.inputs`.
    dpi, px_per_cm, reference_square_cm, all_leaves, tolerance_mm, full_resolution
        As for :func:`~leafstudio.digitize.build.build_leaf` / ``build_leaves``.
    csv_path : str or None
        The CSV of measurements (``"-"``: stdout), written a scan at a time
        (:mod:`leafstudio.batch.journal`).
    stderr : TextIO or None
        Messages and progress (default ``sys.stderr``).
    corrections_path : str or None
        A model file whose hand corrections are applied to the same leaf of each scan (which
        must be the scan, or one of its size, the corrections were made on).
    jobs : int or None
        Worker processes (None: every core this process may use); not with `scheduler`.
    resume : bool
        Skip the scans the journal says are done with these settings.
    recursive : bool
        Folders contribute their subfolders' images too.
    scheduler : str or None
        A Dask scheduler's address (``tcp://HOST:PORT``) or scheduler file: the scans are
        built by its workers and their models and rows written here
        (:mod:`leafstudio.batch.cluster`); None builds them on this machine.

    Returns
    -------
    int
        0, or 2 when an option was bad or the scheduler could not be reached (one line on
        `stderr`, before any scan is read or any file written), a scan failed, or a folder or
        glob named no image.
    """
    err = sys.stderr if stderr is None else stderr
    try:
        check_options(dpi, px_per_cm, tolerance_mm, reference_square_cm)
        check_jobs(jobs)
        settings = _settings(
            dpi, px_per_cm, reference_square_cm, all_leaves, tolerance_mm, full_resolution,
            corrections_path,
        )  # fmt: skip
        inputs = expand_inputs(scans, recursive=recursive)
        backend = _backend(scheduler, jobs, len(inputs.scans))
    except (ValueError, OSError) as error:
        print(f"{_PREFIX} {error}", file=err)
        return 2
    try:
        return _started(inputs, backend, Path(out_dir), csv_path, settings, resume, err)
    finally:
        backend.close()


def _started(
    inputs: Inputs,
    backend: _Backend,
    out: Path,
    csv_path: str | None,
    settings: Settings,
    resume: bool,
    err: TextIO,
) -> int:
    """The batch once its workers are on their way: its files set up, its scans built."""
    from leafstudio.batch.journal import BatchFiles  # the file formats: after the workers

    files = BatchFiles(out, csv_path, settings, resume=resume)
    try:
        out.mkdir(parents=True, exist_ok=True)
        pending = files.start(inputs.scans)
    except OSError as error:
        files.close()
        print(f"{_PREFIX} {error}", file=err)
        return 2
    try:
        failed = _batch(inputs, pending, backend, out, files, settings, err)
    finally:
        files.close()
    return 2 if failed or inputs.problems else 0
