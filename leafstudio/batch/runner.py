"""``leafstudio digitize``: many scans to leaf model files and one CSV of measurements.

The scans are built by ``jobs`` worker processes (:func:`~leafstudio.batch.scan.digitize_scan`;
one job, or one scan, runs in this process); this process writes each scan's rows, journal
line and failures as the scan finishes (:class:`~leafstudio.batch.journal.BatchFiles`), so the
CSV's rows come in the order the scans finish, which with more than one job may differ from
the order of the scans; the set of rows does not depend on ``jobs``.

A scan that fails (not an image, truncated, empty, no leaf) gets a one-line message naming it
on stderr and a line in ``failures.csv``; the rest of the batch is still processed, and the
exit code is 2 at the end.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TextIO

from leafstudio.batch.inputs import expand_inputs, model_stems
from leafstudio.batch.journal import BatchFiles
from leafstudio.batch.progress import Progress
from leafstudio.batch.scan import (
    ScanJob,
    ScanResult,
    Settings,
    check_options,
    digitize_scan,
    file_sha256,
    init_worker,
    load_corrections,
)

__all__ = ["check_jobs", "default_jobs", "run_digitize"]

_PREFIX = "leafstudio digitize:"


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


def _context() -> multiprocessing.context.BaseContext:
    """How worker processes start: never as a fork of this process and its threads.

    ``forkserver`` where there is one (POSIX): forked from a server that imported the
    digitizer once; ``spawn`` elsewhere.
    """
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["leafstudio.batch.scan"])
        return context
    return multiprocessing.get_context("spawn")


def _results(jobs: Sequence[ScanJob], workers: int) -> Iterator[ScanResult]:
    """Each job's result as it finishes: here for one worker, in `workers` processes else."""
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield digitize_scan(job)
        return
    pool = ProcessPoolExecutor(min(workers, len(jobs)), _context(), initializer=init_worker)
    try:
        futures = [pool.submit(digitize_scan, job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _record(result: ScanResult, files: BatchFiles, progress: Progress) -> bool:
    """Write one finished scan's rows or failure; True when it failed."""
    if result.error is not None:
        files.failed(result.scan, result.error)
        progress.message(f"{_PREFIX} {result.error}")
        progress.step(result.scan, None)
        return True
    files.finished(result)
    for warning in result.warnings:
        progress.message(f"{_PREFIX} {result.scan}: {warning}")
    progress.step(result.scan, len(result.rows))
    return False


def _run(jobs: Sequence[ScanJob], workers: int, files: BatchFiles, progress: Progress) -> int:
    """Build `jobs`, recording each as it finishes; return how many failed."""
    failed = 0
    try:
        for result in _results(jobs, workers):
            failed += _record(result, files, progress)
    except BrokenProcessPool as error:
        progress.message(f"{_PREFIX} a worker process died ({error}); run again with --resume")
        failed += 1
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
        Worker processes (None: every core this process may use).
    resume : bool
        Skip the scans the journal says are done with these settings.
    recursive : bool
        Folders contribute their subfolders' images too.

    Returns
    -------
    int
        0, or 2 when an option was bad (one line on `stderr`, before any scan is read or any
        folder made), a scan failed, or a folder or glob named no image.
    """
    err = sys.stderr if stderr is None else stderr
    try:
        check_options(dpi, px_per_cm, tolerance_mm, reference_square_cm)
        check_jobs(jobs)
        settings = _settings(
            dpi, px_per_cm, reference_square_cm, all_leaves, tolerance_mm, full_resolution,
            corrections_path,
        )  # fmt: skip
    except (ValueError, OSError) as error:
        print(f"{_PREFIX} {error}", file=err)
        return 2
    inputs = expand_inputs(scans, recursive=recursive)
    stems = dict(zip(inputs.scans, model_stems(inputs.scans), strict=True))
    out = Path(out_dir)
    files = BatchFiles(out, csv_path, settings, resume=resume)
    try:
        out.mkdir(parents=True, exist_ok=True)
        pending = files.start(inputs.scans)
    except OSError as error:
        files.close()
        print(f"{_PREFIX} {error}", file=err)
        return 2
    try:
        for argument, problem in inputs.problems:
            files.failed(argument, problem)
            print(f"{_PREFIX} {problem}", file=err)
        shown = len(inputs.scans) > 1
        progress = Progress(len(pending), err, shown=shown, skipped=len(files.done))
        work = [ScanJob(scan, stems[scan], str(out), settings) for scan in pending]
        failed = _run(work, default_jobs() if jobs is None else jobs, files, progress)
        progress.close()
    finally:
        files.close()
    return 2 if failed or inputs.problems else 0
