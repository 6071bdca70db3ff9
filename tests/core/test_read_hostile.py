"""Hostile scan files: FIFOs, devices, huge files, and pictures that end early.

Each read runs with a time limit (a thread, or a subprocess for the CLI), so a reader that
hangs fails its test instead of hanging the suite.
"""

from __future__ import annotations

import io
import os
import struct
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from leafstudio.digitize.read import MAX_FILE_BYTES, ScanError, read_scan

SAMPLE = Path(__file__).resolve().parents[2] / "samples" / "cornus_sample_scan.png"


def _read_within(path: Path, seconds: float = 5.0) -> BaseException | None:
    """``read_scan(path)`` in a thread; the exception it raised (None if it read the file)."""
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            read_scan(path)
        except BaseException as exc:
            outcome.append(exc)
        else:
            outcome.append(None)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"read_scan({path}) still running after {seconds} s"
    return outcome[0]


def _sample_jpeg(*, progressive: bool = False) -> bytes:
    buffer = io.BytesIO()
    with Image.open(SAMPLE) as image:
        image.convert("RGB").save(buffer, "JPEG", quality=90, progressive=progressive)
    return buffer.getvalue()


def _half_closed(data: bytes) -> bytes:
    """The first half of a JPEG, closed with an end-of-image marker."""
    return data[: len(data) // 2] + b"\xff\xd9"


def _one_line_naming(exc: BaseException | None, path: Path) -> str:
    assert isinstance(exc, ScanError), repr(exc)
    message = str(exc)
    assert "\n" not in message
    assert str(path) in message
    return message


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_fifo_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "scan.png"
    os.mkfifo(fifo)
    message = _one_line_naming(_read_within(fifo, 1.0), fifo)
    assert "FIFO" in message


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_device_is_refused_at_once() -> None:
    message = _one_line_naming(_read_within(Path("/dev/zero"), 1.0), Path("/dev/zero"))
    assert "device" in message


def test_file_over_the_cap_is_refused_without_reading_it(tmp_path: Path) -> None:
    big = tmp_path / "huge.png"
    with big.open("wb") as file:
        file.write(b"\x89PNG\r\n\x1a\n")
        file.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk cost
    message = _one_line_naming(_read_within(big, 2.0), big)
    assert "too large" in message


def test_sample_jpeg_reads(tmp_path: Path) -> None:
    whole = tmp_path / "whole.jpg"
    whole.write_bytes(_sample_jpeg())
    assert _read_within(whole) is None


@pytest.mark.parametrize("progressive", [False, True], ids=["baseline", "progressive"])
def test_jpeg_cut_at_half_and_closed_is_refused(tmp_path: Path, progressive: bool) -> None:
    cut = tmp_path / "half.jpg"
    cut.write_bytes(_half_closed(_sample_jpeg(progressive=progressive)))
    message = _one_line_naming(_read_within(cut), cut)
    assert "truncated" in message and "corrupt" in message


def test_flat_grey_jpeg_is_not_taken_for_a_truncated_one(tmp_path: Path) -> None:
    """A complete picture whose last pixels are exactly 128 grey is read as it is."""
    grey = tmp_path / "grey.jpg"
    Image.fromarray(np.full((64, 48, 3), 128, np.uint8)).save(grey, "JPEG")
    assert _read_within(grey) is None
    scan = read_scan(grey)
    assert bool(np.all(scan.rgb == 128))


def _png_claiming_rows(rows: int) -> bytes:
    buffer = io.BytesIO()
    with Image.open(SAMPLE) as image:
        image.convert("RGB").save(buffer, "PNG")
    data = bytearray(buffer.getvalue())
    assert data[12:16] == b"IHDR"
    width = struct.unpack(">I", data[16:20])[0]
    data[16:24] = struct.pack(">II", width, rows)
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])) & 0xFFFFFFFF)
    return bytes(data)


def test_png_header_overstating_its_size_is_corrupt(tmp_path: Path) -> None:
    with Image.open(SAMPLE) as image:
        height = image.height
    tall = tmp_path / "tall.png"
    tall.write_bytes(_png_claiming_rows(2 * height))
    message = _one_line_naming(_read_within(tall), tall)
    assert "corrupt" in message and "no leaf" not in message


def test_real_jpegs_still_read(scans_dir: Path) -> None:
    scans = sorted(scans_dir.glob("*.jp*g"))[:6]
    assert len(scans) == 6
    for scan in scans:
        assert _read_within(scan, 60.0) is None, scan


def _digitize(path: Path, out: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "leafstudio", "digitize", str(path), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )


def _assert_one_line_failure(done: subprocess.CompletedProcess[str], path: Path) -> None:
    assert done.returncode == 2, done
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert str(path) in lines[0]
    assert "Traceback" not in done.stderr + done.stdout
    assert "Corrupt JPEG data" not in done.stderr + done.stdout  # libjpeg's raw warning


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_cli_refuses_a_fifo(tmp_path: Path) -> None:
    fifo = tmp_path / "scan.jpg"
    os.mkfifo(fifo)
    _assert_one_line_failure(_digitize(fifo, tmp_path / "out"), fifo)


def test_cli_refuses_a_truncated_jpeg(tmp_path: Path) -> None:
    cut = tmp_path / "half.jpg"
    cut.write_bytes(_half_closed(_sample_jpeg()))
    done = _digitize(cut, tmp_path / "out")
    _assert_one_line_failure(done, cut)
    assert list((tmp_path / "out").glob("*.json")) == []  # (glob of a missing folder: [])


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_scan_preview_refuses_a_fifo(tmp_path: Path) -> None:
    from leafstudio.gui import tasks

    fifo = tmp_path / "scan.png"
    os.mkfifo(fifo)
    outcome: list[BaseException] = []
    thread = threading.Thread(
        target=lambda: outcome.extend(_raised(lambda: tasks.scan_preview(fifo))), daemon=True
    )
    thread.start()
    thread.join(2.0)
    assert not thread.is_alive(), "scan_preview blocked on a FIFO"
    assert len(outcome) == 1 and isinstance(outcome[0], OSError)


def _raised(call: object) -> list[BaseException]:
    try:
        call()  # type: ignore[operator]
    except BaseException as exc:
        return [exc]
    return []


def test_reading_a_scan_allocates_about_its_size_not_the_cap(tmp_path: Path) -> None:
    # file.read(cap) would allocate the 1 GiB cap for every scan before shrinking it.
    import tracemalloc

    from leafstudio._checks import read_capped as _read_capped

    path = tmp_path / "small.bin"
    path.write_bytes(b"x" * 100_000)
    tracemalloc.start()
    try:
        with path.open("rb") as handle:
            data = _read_capped(handle, 100_000, (1 << 30) + 1)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert data == b"x" * 100_000
    assert peak < 1_000_000
    # A file that grew after its stat is read on to the cap, and no further.
    with path.open("rb") as handle:
        assert len(_read_capped(handle, 10, 50_001)) == 50_001
    with path.open("rb") as handle:
        assert len(_read_capped(handle, 10, 200_001)) == 100_000
