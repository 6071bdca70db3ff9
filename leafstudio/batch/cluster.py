"""``leafstudio digitize --scheduler ADDRESS``: a batch built by the workers of a Dask cluster.

`Dask distributed <https://distributed.dask.org>`_ is imported here only (a local batch never
imports it). The batch's own process (the *client*) reads each scan, sends its bytes to the
cluster as a task (:func:`~leafstudio.batch.scan.digitize_scan_bytes`), and gets back, as the
tasks complete (``as_completed``), each scan's rows and its model files' bytes, which it writes
itself (:class:`~leafstudio.batch.journal.BatchFiles`: models atomically, then rows, then the
journal line). So a worker needs only leafstudio installed, not the batch's files; the CSV,
the models and the resume rule are those of a local batch; and a worker killed mid-scan loses
nothing: the scheduler runs its task again on another worker (a task whose workers died
:data:`distributed.scheduler.allowed-failures` times fails, named, like a bad scan).

At most :data:`IN_FLIGHT_PER_THREAD` tasks per worker thread (and at least
:data:`MIN_IN_FLIGHT`) are out at a time, so the client holds a bounded number of scans'
bytes whatever the size of the batch.
"""

from __future__ import annotations

import logging
import os
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from leafstudio.batch.scan import (
    BatchInterruptedError,
    ScanJob,
    ScanResult,
    digitize_scan_bytes,
    read_scan_bytes,
)

__all__ = [
    "CONNECT_TIMEOUT_S",
    "IN_FLIGHT_PER_THREAD",
    "MIN_IN_FLIGHT",
    "DaskBatch",
    "SchedulerLostError",
    "SchedulerUnreachableError",
]

#: distributed's loggers of the client's connection to the scheduler (its batched stream,
#: comms and RPC), which log a lost scheduler with tracebacks.
_CONNECTION_LOGGERS = ("distributed.batched", "distributed.comm", "distributed.core")
#: How long to try to reach the scheduler before giving up, seconds.
CONNECT_TIMEOUT_S = 10.0
#: Tasks out at a time per worker thread of the cluster (so no thread waits for the next).
IN_FLIGHT_PER_THREAD = 2
#: Tasks out at a time at least (a cluster whose workers are still starting has no threads).
MIN_IN_FLIGHT = 4


class SchedulerUnreachableError(OSError):
    """The Dask scheduler could not be reached (the message names its address)."""


class SchedulerLostError(BatchInterruptedError):
    """The connection to the Dask scheduler was lost mid-batch (the message names it)."""


def _distributed() -> Any:
    """The ``distributed`` module (ValueError saying how to install it, when it is missing)."""
    try:
        import distributed
    except ImportError as error:
        raise ValueError(
            "--scheduler: needs Dask distributed on this machine "
            "(pip install 'leafstudio[cluster]')"
        ) from error
    return distributed


def _one_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


class DaskBatch:
    """The workers of the Dask cluster whose scheduler is at `address`.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` (or any address ``distributed.Client`` takes), or the path of a
        scheduler file (``dask scheduler --scheduler-file FILE``).
    timeout_s : float or None
        How long to try to connect (None: :data:`CONNECT_TIMEOUT_S`).

    Raises
    ------
    ValueError
        When Dask distributed is not installed here.
    SchedulerUnreachableError
        When no scheduler answers at `address` within `timeout_s` (one line naming it).
    """

    def __init__(self, address: str, *, timeout_s: float | None = None) -> None:
        timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
        self._distributed = _distributed()
        self.address = address
        client = self._distributed.Client
        try:
            if os.path.isfile(address):
                self._client = client(
                    scheduler_file=address, timeout=timeout_s, set_as_default=False
                )
            else:
                self._client = client(address, timeout=timeout_s, set_as_default=False)
        except Exception as error:  # OSError, TimeoutError, ValueError for a bad address...
            raise SchedulerUnreachableError(
                f"--scheduler {address}: can't reach the Dask scheduler ({_one_line(error)})"
            ) from None
        # A lost connection is the batch's to report, in one line (SchedulerLostError): the
        # connection's own loggers would print tracebacks of it, as the scheduler goes.
        for name in _CONNECTION_LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL)

    def _window(self) -> int:
        """How many tasks may be out now (:data:`IN_FLIGHT_PER_THREAD` per worker thread)."""
        try:
            threads = sum(self._client.nthreads().values())
        except Exception:  # the scheduler gone: the tasks out will say so
            threads = 0
        return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)

    def _submit(self, job: ScanJob, out_dir: str) -> Any:
        """Send `job`'s scan to the cluster (OSError, ValueError when it can't be read)."""
        data = read_scan_bytes(job.scan)
        task = replace(job, out_dir=out_dir)
        source = os.path.realpath(job.scan)
        return self._client.submit(digitize_scan_bytes, task, data, source, pure=False)

    def results(self, jobs: Sequence[ScanJob]) -> Iterator[ScanResult]:
        """Each job's result as its task completes (model files as bytes, to be written)."""
        queue = deque(jobs)
        running = self._distributed.as_completed(loop=self._client.loop)
        job_of: dict[str, ScanJob] = {}
        out_dirs: dict[str, str] = {}
        while queue or running.count():
            self._check_connected(len(queue) + running.count())
            window = self._window()
            while queue and running.count() < window:
                job = queue.popleft()
                out_dir = out_dirs.setdefault(job.out_dir, os.path.realpath(job.out_dir))
                try:
                    future = self._submit(job, out_dir)
                except (OSError, ValueError) as error:
                    yield ScanResult(job.scan, error=_scan_error(error, job.scan))
                    continue
                job_of[future.key] = job
                running.add(future)
            if running.count():
                future = next(running)
                yield _result_of(future, job_of.pop(future.key))
                future.release()

    def _check_connected(self, left: int) -> None:
        """Raise SchedulerLostError when the client is no longer connected (`left` scans)."""
        if self._client.status != "running":
            raise SchedulerLostError(
                f"--scheduler {self.address}: lost the Dask scheduler with {left} scan(s) not "
                "done; run again with --resume"
            )

    def close(self) -> None:
        """Disconnect from the scheduler (the cluster goes on).

        With the scheduler lost, the client's own error log of its last reconnection attempt
        is left out (the batch has said what happened, in one line).
        """
        if self._client.status != "running":
            logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        self._client.close()


def _scan_error(error: BaseException, scan: str) -> str:
    """One line naming `scan` and why it failed."""
    message = _one_line(error)
    return message if Path(scan).name in message else f"{scan}: {message}"


def _result_of(future: Any, job: ScanJob) -> ScanResult:
    """The result of a completed task; a failed one (its workers died...) fails its scan."""
    try:
        result: ScanResult = future.result()
    except Exception as error:  # KilledWorker, CancelledError (the scheduler gone), a bug
        return ScanResult(job.scan, error=_scan_error(error, job.scan))
    return result
