"""The files a batch writes as it goes, so that a killed batch loses nothing it finished.

Three files, each appended to one record at a time, each record in one ``write()`` on a file
opened in append mode and fsynced before the next scan's records:

* the CSV of measurements (``--csv FILE``; all the rows of one scan are one record);
* the journal, JSON lines (``FILE.done`` beside the CSV; without ``--csv``,
  ``OUT/digitize.done`` in the models folder, written only with ``--resume``): one line per
  finished scan, written after its rows, holding its path, the sha256 of its bytes, the
  settings key (:func:`settings_key`), its model files and its rows;
* the failures manifest, ``failures.csv`` (``file,error``) beside the CSV, or in the models
  folder without one, made at the first failure (one from an earlier run is removed first).

Models built on a cluster come back as bytes and are written here, each atomically, before
their scan's rows; local workers write their own (atomically too) before returning.

A scan is done when its journal line is whole. ``--resume`` keeps the journal's whole lines
whose scan still has the same bytes, settings and model files, rewrites the journal and the
CSV from them (each in one atomic replace), and appends the rest: a torn last line of a
killed run, rows written without their journal line, rows made with other settings are all
dropped, so each leaf ends with exactly one row.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import json
import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, TextIO

from leafstudio.batch.scan import CSV_COLUMNS, ScanResult, Settings, file_sha256
from leafstudio.io._atomic import atomic_write

__all__ = [
    "FAILURES_COLUMNS",
    "AppendFile",
    "BatchFiles",
    "csv_text",
    "read_journal",
    "settings_key",
]

#: The columns of ``failures.csv``.
FAILURES_COLUMNS = ("file", "error")


def settings_key(settings: Settings) -> str:
    """16 hex digits naming the options that change a batch's results.

    The corrections file counts by its bytes (``corrections_sha256``), not its path.
    """
    fields = dataclasses.asdict(settings)
    del fields["corrections_path"]
    text = json.dumps(fields, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def csv_text(rows: Iterable[Mapping[str, str]], columns: Sequence[str] = CSV_COLUMNS) -> str:
    """`rows` as CSV lines (CR LF after each, as :mod:`csv` writes them), no header."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns)
    writer.writerows(rows)
    return buffer.getvalue()


def _header(columns: Sequence[str]) -> str:
    buffer = io.StringIO()
    csv.writer(buffer).writerow(columns)
    return buffer.getvalue()


class _Sink(Protocol):
    def append(self, text: str) -> None: ...  # pragma: no cover

    def close(self) -> None: ...  # pragma: no cover


class AppendFile:
    """A file written only at its end: each :meth:`append` is one ``write()``, then fsync."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)

    def append(self, text: str) -> None:
        """Add `text` at the end of the file and make it durable before returning."""
        data = text.encode("utf-8", "surrogateescape")
        while data:  # one write() unless the kernel takes less (a full disk raises)
            data = data[os.write(self._fd, data) :]
        os.fsync(self._fd)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class _Stream:
    """Rows to a stream (``--csv -``): written and flushed as they come."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream

    def append(self, text: str) -> None:
        self._stream.write(text)
        self._stream.flush()

    def close(self) -> None:
        pass


def read_journal(path: Path) -> list[dict[str, Any]]:
    """The whole lines of the journal at `path` that hold an entry ([] when it is missing).

    A last line without its newline (torn by a kill) and lines that are not a JSON object
    with the journal's keys are left out.
    """
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        return []
    entries = []
    for line in data.split(b"\n")[:-1]:  # the piece after the last newline is torn
        with contextlib.suppress(ValueError):
            entry = json.loads(line)
            if isinstance(entry, dict) and {"file", "sha256", "settings", "models", "rows"} <= set(
                entry
            ):
                entries.append(entry)
    return entries


def _entry(result: ScanResult, key: str) -> dict[str, Any]:
    return {
        "file": result.scan,
        "sha256": result.sha256,
        "settings": key,
        "models": result.models,
        "rows": result.rows,
    }


def _still_done(entry: Mapping[str, Any], key: str, out_dir: Path) -> bool:
    """Whether `entry`'s scan needs no new build: same settings, models there, same bytes."""
    if entry["settings"] != key or not isinstance(entry["models"], list):
        return False
    if not all((out_dir / str(name)).is_file() for name in entry["models"]):
        return False
    try:
        return bool(file_sha256(str(entry["file"])) == entry["sha256"])
    except (OSError, ValueError):
        return False


class BatchFiles:
    """The CSV, the journal and the failures manifest of one batch (see the module).

    Parameters
    ----------
    out_dir : Path
        The models folder (it must exist).
    csv_path : str or None
        ``--csv``: a file, ``"-"`` for stdout, None for no CSV.
    settings : Settings
        The batch's options (their :func:`settings_key` goes into each journal line).
    resume : bool
        Keep the scans the journal says are done (see the module).
    stdout : TextIO or None
        Where ``--csv -`` goes (default ``sys.stdout``).

    Raises
    ------
    OSError
        When the CSV or the journal cannot be written (its folder is missing, say).
    """

    def __init__(
        self,
        out_dir: Path,
        csv_path: str | None,
        settings: Settings,
        *,
        resume: bool = False,
        stdout: TextIO | None = None,
    ) -> None:
        self.key = settings_key(settings)
        self._out = out_dir
        to_file = csv_path is not None and csv_path != "-"
        self.csv_file = Path(csv_path) if to_file and csv_path is not None else None
        if self.csv_file is not None:
            self.journal_path: Path | None = self.csv_file.with_name(self.csv_file.name + ".done")
        else:
            self.journal_path = out_dir / "digitize.done" if resume else None
        manifest_dir = out_dir if self.csv_file is None else self.csv_file.parent
        self.failures_path = manifest_dir / "failures.csv"
        self._resume = resume
        self._csv_path = csv_path
        self._stdout = sys.stdout if stdout is None else stdout
        self.done: dict[str, dict[str, Any]] = {}
        self._csv: _Sink | None = None
        self._journal: AppendFile | None = None
        self._failures: AppendFile | None = None

    def start(self, scans: Sequence[str]) -> list[str]:
        """Set the files up for a batch of `scans`; return the scans still to be built.

        Without ``resume`` every scan is to be built and the CSV and journal start empty
        (the CSV with its header). With it, the done scans (:attr:`done`) keep their rows.
        """
        if self._resume and self.journal_path is not None:
            self.done = self._done_of(scans, self.journal_path)
        kept = list(self.done.values())
        rows = [row for entry in kept for row in entry["rows"]]
        text = _header(CSV_COLUMNS) + csv_text(rows)
        if self.csv_file is not None:
            atomic_write(self.csv_file, text.encode("utf-8", "surrogateescape"))
            self._csv = AppendFile(self.csv_file)
        elif self._csv_path == "-":
            self._csv = _Stream(self._stdout)
            self._csv.append(text)
        if self.journal_path is not None:
            lines = "".join(json.dumps(e) + "\n" for e in kept)
            atomic_write(self.journal_path, lines.encode("utf-8", "surrogateescape"))
            self._journal = AppendFile(self.journal_path)
        with contextlib.suppress(FileNotFoundError):
            self.failures_path.unlink()
        return [scan for scan in scans if scan not in self.done]

    def _done_of(self, scans: Sequence[str], journal: Path) -> dict[str, dict[str, Any]]:
        """The journal's entry of each of `scans` that is still done (the last one kept)."""
        entries = {str(e["file"]): e for e in read_journal(journal)}
        done = {}
        for scan in scans:
            entry = entries.get(scan)
            if entry is not None and _still_done(entry, self.key, self._out):
                done[scan] = entry
        return done

    def finished(self, result: ScanResult) -> None:
        """Record a scan that was built: its rows, then its journal line (each durable).

        A result that brings its model files' bytes (``result.files``, from a cluster) has
        them written first, each atomically, in the models folder (OSError: nothing of the
        scan is recorded, and models written before it stay whole).
        """
        for name, data in result.files:
            atomic_write(self._out / name, data)
        if self._csv is not None:
            self._csv.append(csv_text(result.rows))
        if self._journal is not None:
            self._journal.append(json.dumps(_entry(result, self.key)) + "\n")

    def failed(self, scan: str, error: str) -> None:
        """Add a line to the failures manifest (made, with its header, at the first)."""
        text = csv_text([{"file": scan, "error": error}], FAILURES_COLUMNS)
        if self._failures is None:
            self._failures = AppendFile(self.failures_path)
            text = _header(FAILURES_COLUMNS) + text
        self._failures.append(text)

    def close(self) -> None:
        """Close every file (idempotent)."""
        for sink in (self._csv, self._journal, self._failures):
            if sink is not None:
                sink.close()
        self._csv = self._journal = self._failures = None
