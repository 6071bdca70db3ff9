"""The application and its worker process end together, however the application ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from leafstudio.paths import samples_dir

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"


def _children(pid: int) -> list[int]:
    """Process ids whose parent is `pid` (Linux /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(condition: object, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():  # type: ignore[operator]
            return True
        time.sleep(0.1)
    return False


def _start_app(tmp_path: Path) -> tuple[subprocess.Popen[bytes], int]:
    env = dict(os.environ, XDG_CONFIG_HOME=str(tmp_path))  # its own settings store
    # Output to a file, not a pipe: a worker left behind would hold a pipe open forever.
    with (tmp_path / "app.log").open("wb") as log:
        app = subprocess.Popen(
            [sys.executable, "-m", "leafstudio", str(SAMPLE_MODEL)],
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
    workers: list[int] = []

    def started() -> bool:
        workers[:] = [p for p in _children(app.pid) if "spawn_main" in _cmdline(p)]
        return bool(workers)

    assert _wait_for(started, 60.0), "the worker process did not start"
    return app, workers[0]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")


def test_sigterm_quits_the_app_and_its_worker(tmp_path: Path) -> None:
    app, worker = _start_app(tmp_path)
    time.sleep(1.0)  # let it reach the event loop
    app.send_signal(signal.SIGTERM)
    assert app.wait(timeout=30) == 0, (tmp_path / "app.log").read_text(errors="replace")
    assert _wait_for(lambda: not _alive(worker), 10.0), "the worker outlived the app"


def test_a_killed_app_leaves_no_worker_behind(tmp_path: Path) -> None:
    app, worker = _start_app(tmp_path)
    app.kill()  # no exit handlers run
    app.wait(timeout=10)
    assert _wait_for(lambda: not _alive(worker), 10.0), "the worker outlived the app"
