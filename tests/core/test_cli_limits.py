"""Numbers at their limits and honest outcomes of the command line (issue 12), in real processes.

Every bad number gets exit code 2 and one line on stderr naming the option, never a traceback;
the span of time a command works through is bounded (``MAX_SECONDS``), so a long sparse clip
is refused at once instead of drawing noise for minutes; ``sheet`` and ``digitize`` check their
options and output before reading any scan, and ``sheet`` exits 2 when a scan fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import cast

import pytest

from leafstudio.paths import samples_dir
from leafstudio.render_cli import MAX_SECONDS, check_seconds_fps, check_time

pytestmark = pytest.mark.core

#: A hang fails the test instead of hanging the run.
TIMEOUT_S = 60.0
#: For the commands whose point is to finish soon: generous, so only a hang (or minutes of
#: work where a refusal was due) fails on time, never a slow shared machine.
HANG_TIMEOUT_S = 120.0
BIG = "9" * 400  # a 400-digit number: float() makes it inf
LEAF = str(samples_dir() / "cornus_sample_leaf.json")
SCAN = str(samples_dir() / "cornus_sample_scan.png")


def leafstudio(
    *argv: str, cwd: Path, timeout: float = TIMEOUT_S
) -> subprocess.CompletedProcess[str]:
    """Run ``python -m leafstudio ARGV`` headless in `cwd`."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.run(
        [sys.executable, "-m", "leafstudio", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=timeout,
        check=False,
    )


def assert_one_line_error(done: subprocess.CompletedProcess[str], *needles: str) -> str:
    """Exit code 2, exactly one line on stderr containing every needle, no traceback."""
    assert done.returncode == 2, (done.returncode, done.stderr)
    assert "Traceback" not in done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


def _motion(*extra: str) -> list[str]:
    return ["motion", *extra]


def _export(*extra: str) -> list[str]:
    return ["export", LEAF, "-o", "leaf.glb", *extra]


def _clip(*extra: str) -> list[str]:
    return ["render", LEAF, "-o", "leaf.mp4", *extra]


def _still(*extra: str) -> list[str]:
    return ["render", LEAF, "-o", "leaf.png", *extra]


BAD_TIMES = [
    pytest.param(("--seconds", "1e308"), "--seconds", id="seconds-1e308"),
    pytest.param(("--fps", "1e308"), "--fps", id="fps-1e308"),
    pytest.param(("--seconds", BIG), "--seconds", id="seconds-400-digits"),
    pytest.param(("--seconds", "inf"), "--seconds", id="seconds-inf"),
    pytest.param(("--seconds", "nan"), "--seconds", id="seconds-nan"),
    pytest.param(("--seconds=-inf",), "--seconds", id="seconds-minus-inf"),
    pytest.param(("--seconds", "abc"), "--seconds", id="seconds-not-a-number"),
    pytest.param(("--seconds", "1e7", "--fps", "1"), "--seconds", id="span-1e7-at-1-fps"),
    pytest.param(("--seconds", "100000", "--fps", "0.1"), "--seconds", id="sparse-span"),
    pytest.param(("--seconds", "3600", "--fps", "1e5"), "--seconds x --fps", id="frames"),
]


COMMANDS: dict[str, Callable[..., list[str]]] = {
    "motion": _motion,
    "export": _export,
    "render": _clip,
}


@pytest.fixture(scope="module")
def bad_time_runs(
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[dict[tuple[str, object], tuple[subprocess.CompletedProcess[str], Path]]]:
    """Every command with every bad time, run at once (a process each, in parallel)."""
    all_argv = [cast(tuple[str, ...], param.values[0]) for param in BAD_TIMES]
    cases = {
        (name, argv): (command(*argv), tmp_path_factory.mktemp(name))
        for name, command in COMMANDS.items()
        for argv in all_argv
    }
    with ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 1)) as pool:
        futures = {
            key: pool.submit(leafstudio, *argv, cwd=cwd) for key, (argv, cwd) in cases.items()
        }
        yield {key: (future.result(), cases[key][1]) for key, future in futures.items()}


# Slow: its module fixture runs all 30 commands (about 20 s) for whichever case comes first.
@pytest.mark.slow
@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize(("argv", "option"), BAD_TIMES)
def test_bad_seconds_and_fps_are_one_line_errors(
    command: str,
    argv: tuple[str, ...],
    option: str,
    bad_time_runs: dict[tuple[str, object], tuple[subprocess.CompletedProcess[str], Path]],
) -> None:
    done, cwd = bad_time_runs[(command, argv)]
    assert_one_line_error(done, option)
    assert list(cwd.iterdir()) == []  # refused before anything is written


@pytest.mark.parametrize(
    "value", ["1e308", BIG, "inf", "nan", "-1", "3600.5", "1e17"], ids=lambda v: v[:8]
)
def test_bad_still_times_are_one_line_errors(value: str, tmp_path: Path) -> None:
    assert_one_line_error(leafstudio(*_still(f"--t={value}"), cwd=tmp_path), "--t")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (("--seed", BIG), "--seed"),
        (("--seed", "-1"), "--seed"),
        (("--seed", "9" * 5000), "--seed"),  # past Python's int-from-text digit limit
        (("--hurst", BIG), "hurst"),
        (("--hurst", "nan"), "hurst"),
        (("--helix", "1e308"), "helix"),
    ],
    ids=["seed-400-digits", "seed-negative", "seed-5000-digits", "hurst-big", "hurst-nan", "helix"],
)
def test_bad_motion_options_are_one_line_errors(
    argv: tuple[str, ...], option: str, tmp_path: Path
) -> None:
    line = assert_one_line_error(leafstudio("motion", *argv, cwd=tmp_path), option)
    assert len(line) < 400  # a huge number is not echoed in full


def test_a_long_sparse_span_is_refused_at_once(tmp_path: Path) -> None:
    """``--seconds 100000 --fps 0.1`` drew noise for 41 s; now it is refused (MAX_SECONDS)."""
    done = leafstudio(
        "motion", "--seconds", "100000", "--fps", "0.1", cwd=tmp_path, timeout=HANG_TIMEOUT_S
    )
    assert_one_line_error(done, "--seconds", "3600")
    assert done.stdout == ""  # refused before drawing a single sample
    assert list(tmp_path.iterdir()) == []


def test_the_longest_sparse_span_is_drawn_in_full(tmp_path: Path) -> None:
    done = leafstudio(
        "motion",
        "--seconds",
        str(MAX_SECONDS),
        "--fps",
        "0.1",
        cwd=tmp_path,
        timeout=HANG_TIMEOUT_S,
    )
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) == 1 + 361


def test_the_span_and_frame_checks() -> None:
    assert check_seconds_fps(MAX_SECONDS, 30.0, 108_000) == 108_000
    assert check_seconds_fps(0.01, 30.0, 10) == 1
    assert check_seconds_fps(1.0, 10.0, 11, endpoint=True) == 11
    assert check_seconds_fps(5e-324, 1.0, 10, endpoint=True) == 1
    for seconds, fps in [(MAX_SECONDS * 1.0001, 1.0), (10.0, 1e308), (3600.0, 1e300)]:
        with pytest.raises(ValueError, match="--seconds"):
            check_seconds_fps(seconds, fps, 1000)
    assert check_time(MAX_SECONDS) == MAX_SECONDS
    with pytest.raises(ValueError, match="--t"):
        check_time(float("inf"))


# --- digitize and sheet ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("argv", "option"),
    [
        (("--dpi", "-5"), "--dpi"),
        (("--dpi", "1e309"), "--dpi"),
        (("--px-per-cm", "nan"), "--px-per-cm"),
        (("--px-per-cm", BIG), "--px-per-cm"),
        (("--tolerance-mm", "nan"), "--tolerance-mm"),
        (("--tolerance-mm", "-1"), "--tolerance-mm"),
    ],
    ids=["dpi-negative", "dpi-inf", "px-nan", "px-big", "tol-nan", "tol-negative"],
)
def test_a_bad_digitize_option_is_reported_once_per_batch(
    argv: tuple[str, ...], option: str, tmp_path: Path
) -> None:
    out = tmp_path / "models"
    done = leafstudio("digitize", SCAN, SCAN, SCAN, "-o", str(out), *argv, cwd=tmp_path)
    assert_one_line_error(done, "leafstudio digitize:", option)
    assert not out.exists()  # nothing read, nothing made


def test_sheet_refuses_an_unknown_suffix_before_digitizing(tmp_path: Path) -> None:
    # Digitizing these would take many seconds, and reading the missing one would add a line
    # of its own to stderr: the single line about the output shows that no scan was read.
    scans = ["missing-scan.png"] + [SCAN] * 20
    done = leafstudio("sheet", *scans, "-o", "out.xyz", cwd=tmp_path, timeout=HANG_TIMEOUT_S)
    line = assert_one_line_error(done, "out.xyz", ".png")
    assert "missing-scan" not in line
    assert done.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_sheet_refuses_a_missing_folder_before_digitizing(tmp_path: Path) -> None:
    done = leafstudio("sheet", SCAN, "-o", str(tmp_path / "no" / "sheet.png"), cwd=tmp_path)
    assert_one_line_error(done, "does not exist")


def test_sheet_exits_2_when_a_scan_fails_and_keeps_the_good_one(tmp_path: Path) -> None:
    good = tmp_path / "good.png"
    shutil.copy(SCAN, good)
    bad = tmp_path / "notes.png"
    bad.write_text("not an image")
    sheet = tmp_path / "sheet.png"
    done = leafstudio("sheet", str(good), str(bad), "-o", str(sheet), cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    errors = done.stderr.splitlines()
    assert sum(str(bad) in line for line in errors) == 1  # the user's file, named once
    assert all(line.startswith("leafstudio sheet:") for line in errors)
    assert "1 of 2" in errors[-1]
    assert done.stdout.splitlines() == [
        line for line in done.stdout.splitlines() if "good.png" in line
    ]
    assert "good.png: 1 leaf(s)" in done.stdout
    assert sheet.stat().st_size > 1000

    from PIL import Image

    with Image.open(sheet) as image:
        assert image.size == (5 * 420, 420)


def test_sheet_of_good_scans_exits_0(tmp_path: Path) -> None:
    done = leafstudio("sheet", SCAN, "-o", "sheet.jpg", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert (tmp_path / "sheet.jpg").stat().st_size > 1000
