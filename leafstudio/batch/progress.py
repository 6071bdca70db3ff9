"""How far a batch has got, on stderr: a tqdm bar on a terminal, plain lines otherwise.

On a terminal a `tqdm <https://tqdm.github.io>`_ bar is redrawn after each scan: done/total,
percent, scans per second, time left, failures and the last scan's name. Anywhere else (a
log file, a pipe) each finished scan gets a line of its own, ``[i/n] FILE: k leaf(s)`` or
``[i/n] FILE: failed``. Messages (failures, warnings) go on lines of their own either way
(above the bar). The summary line at the end gives files, leaves, failures, skipped
(``--resume``), scans per second and, when the workers said, the largest peak resident memory
of any one of them (``peak 310 MiB per worker``).
"""

from __future__ import annotations

import time
from typing import Any, TextIO

from tqdm import tqdm

__all__ = ["Progress"]


class Progress:
    """The progress of a batch of `total` scans to build (`skipped` more were done already).

    Parameters
    ----------
    total : int
        Scans to build in this run.
    stream : TextIO
        Where it goes (stderr).
    shown : bool
        False: only messages are written (a batch of one scan shows no progress).
    skipped : int
        Scans ``--resume`` found done (counted in the summary).
    """

    def __init__(self, total: int, stream: TextIO, *, shown: bool, skipped: int = 0) -> None:
        self.total, self._stream, self._shown, self.skipped = total, stream, shown, skipped
        isatty = getattr(stream, "isatty", None)
        on_terminal = shown and callable(isatty) and bool(isatty())
        self._bar: Any = (
            tqdm(
                total=total,
                file=stream,
                unit="scan",
                dynamic_ncols=True,
                leave=False,
                mininterval=0,
            )
            if on_terminal
            else None
        )
        self._start_s = time.perf_counter()
        self.files = self.leaves = self.failures = 0
        #: The largest peak resident memory (MiB) a worker reported (0: none reported).
        self.peak_rss_mib = 0.0

    def message(self, line: str) -> None:
        """Write `line` on a line of its own (above the bar, on a terminal)."""
        if self._bar is not None:
            self._bar.write(line, file=self._stream)
        else:
            print(line, file=self._stream, flush=True)

    def step(self, scan: str, leaves: int | None, peak_rss_mib: float = 0.0) -> None:
        """Count one finished scan: `leaves` leaves, or None when it failed.

        `peak_rss_mib` is the peak resident memory of the worker that built it (0: unknown).
        """
        self.files += 1
        self.peak_rss_mib = max(self.peak_rss_mib, peak_rss_mib)
        if leaves is None:
            self.failures += 1
        else:
            self.leaves += leaves
        if self._bar is not None:
            self._bar.set_postfix_str(
                (f"{self.failures} failed | " if self.failures else "") + scan, refresh=False
            )
            self._bar.update(1)
        elif self._shown:
            what = "failed" if leaves is None else f"{leaves} leaf(s)"
            print(f"[{self.files}/{self.total}] {scan}: {what}", file=self._stream, flush=True)

    def rate(self) -> float:
        """Scans built per second so far (0 before the first)."""
        elapsed_s = time.perf_counter() - self._start_s
        return self.files / elapsed_s if elapsed_s > 0 else 0.0

    def close(self) -> None:
        """Clear the bar and write the summary line (when shown)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        if not self._shown:
            return
        skipped = f", {self.skipped} already done" if self.skipped else ""
        peak = f", peak {self.peak_rss_mib:.0f} MiB per worker" if self.peak_rss_mib else ""
        print(
            f"digitized {self.files} file(s): {self.leaves} leaf(s), {self.failures} failed"
            f"{skipped}, {self.rate():.2f} scans/s{peak}",
            file=self._stream,
            flush=True,
        )
