"""``leafstudio`` with no display: one clear line and exit status 2, not Qt's abort.

The application runs in a subprocess, so this process never imports Qt.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from leafstudio.cli import main
from leafstudio.gui.display import display_problem

pytestmark = pytest.mark.core

REPO_ROOT = Path(__file__).resolve().parents[2]

#: Variables that would give the app a display (or pick its Qt platform).
DISPLAY_VARIABLES = ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET", "QT_QPA_PLATFORM")


def _headless_env(tmp_path: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in DISPLAY_VARIABLES}
    env.pop("XDG_SESSION_TYPE", None)  # "wayland" would make Qt look for wayland-0
    env["XDG_RUNTIME_DIR"] = str(tmp_path)  # an empty one: no compositor socket in it
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO_ROOT), env.get("PYTHONPATH")]))
    env.update(extra)
    return env


def _run_app(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "leafstudio", *args],
        env=env,
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def _assert_one_line_no_display(done: subprocess.CompletedProcess[str]) -> str:
    assert done.returncode >= 0, f"killed by signal {-done.returncode} (Qt's abort?)"
    assert done.returncode == 2, done.stderr
    assert "reinstalling" not in done.stderr.lower()
    assert "core dumped" not in done.stderr.lower()
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    line = lines[0]
    assert line.strip()
    assert "display" in line.lower()
    assert "digitize" in line
    assert "headless" in line
    assert done.stdout == ""
    return line


def _x_display_is_free(number: int) -> bool:
    """Whether no X server of any kind answers for display `number` on this machine."""
    path = f"/tmp/.X11-unix/X{number}"
    if os.path.exists(path) or os.path.exists(f"/tmp/.X{number}-lock"):
        return False
    for family, address in (
        (socket.AF_UNIX, "\0" + path),
        (socket.AF_INET, ("127.0.0.1", 6000 + number)),
    ):
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.settimeout(0.5)
            try:
                probe.connect(address)
            except OSError:
                continue
            return False
    return True


@pytest.fixture
def free_x_display() -> int:
    for number in range(97, 200):
        if _x_display_is_free(number):
            return number
    pytest.skip("no free X display number in 97..199")


@pytest.fixture
def listening_socket(tmp_path: Path) -> Iterator[Path]:
    """A unix socket in `tmp_path` that accepts connections (a stand-in compositor)."""
    path = tmp_path / "wayland-test"
    if len(str(path)) > 100:  # AF_UNIX paths hold about 108 bytes
        pytest.skip(f"tmp_path too long for a unix socket: {path}")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(str(path))
    server.listen(4)
    try:
        yield path
    finally:
        server.close()


def test_no_display_variables_exit_2_with_one_line(tmp_path: Path) -> None:
    line = _assert_one_line_no_display(_run_app(_headless_env(tmp_path)))
    assert "DISPLAY is not set" in line


def test_a_scan_argument_with_no_display_exits_2_too(tmp_path: Path) -> None:
    done = _run_app(_headless_env(tmp_path), str(tmp_path / "scan.jpg"))
    _assert_one_line_no_display(done)


def test_display_without_a_server_exits_2_with_one_line(
    tmp_path: Path, free_x_display: int
) -> None:
    display = f":{free_x_display}"
    line = _assert_one_line_no_display(_run_app(_headless_env(tmp_path, DISPLAY=display)))
    assert f"DISPLAY={display}" in line


def test_display_problem_offscreen_and_other_self_contained_platforms_are_fine() -> None:
    for platform in ("offscreen", "minimal", "vnc:size=800x600", "eglfs", "linuxfb"):
        assert display_problem({"QT_QPA_PLATFORM": platform}, "linux") is None, platform


def test_display_problem_accepts_a_listening_wayland_socket(listening_socket: Path) -> None:
    relative = {
        "WAYLAND_DISPLAY": listening_socket.name,
        "XDG_RUNTIME_DIR": str(listening_socket.parent),
    }
    assert display_problem(relative, "linux") is None
    assert display_problem({"WAYLAND_DISPLAY": str(listening_socket)}, "linux") is None
    # Wayland picked by the session type, with no DISPLAY to fall back on.
    assert display_problem({**relative, "XDG_SESSION_TYPE": "wayland"}, "linux") is None
    assert display_problem({**relative, "QT_QPA_PLATFORM": "wayland"}, "linux") is None


def test_display_problem_reports_a_missing_or_dead_wayland_socket(
    tmp_path: Path, listening_socket: Path
) -> None:
    missing = {"WAYLAND_DISPLAY": "wayland-9", "XDG_RUNTIME_DIR": str(tmp_path)}
    problem = display_problem(missing, "linux")
    assert problem is not None
    assert str(tmp_path / "wayland-9") in problem
    assert "digitize" in problem and "\n" not in problem
    # A socket file that nobody listens on any more (a compositor that crashed).
    dead = tmp_path / "wayland-dead"
    stale = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    stale.bind(str(dead))
    stale.close()
    assert dead.exists()
    assert display_problem({"WAYLAND_DISPLAY": str(dead)}, "linux") is not None
    # No XDG_RUNTIME_DIR: a relative WAYLAND_DISPLAY cannot be found.
    assert display_problem({"WAYLAND_DISPLAY": listening_socket.name}, "linux") is not None


def test_display_problem_falls_back_from_wayland_to_x11(
    tmp_path: Path, free_x_display: int
) -> None:
    dead_wayland = {"WAYLAND_DISPLAY": "wayland-9", "XDG_RUNTIME_DIR": str(tmp_path)}
    problem = display_problem({**dead_wayland, "DISPLAY": f":{free_x_display}"}, "linux")
    assert problem is not None
    assert "Wayland" in problem and f"DISPLAY=:{free_x_display}" in problem
    # An explicit platform list is tried in order, as Qt does.
    listed = {**dead_wayland, "QT_QPA_PLATFORM": "wayland;offscreen"}
    assert display_problem(listed, "linux") is None


def test_display_problem_needs_a_reachable_x_server(free_x_display: int) -> None:
    assert display_problem({}, "linux") is not None
    assert display_problem({"DISPLAY": f":{free_x_display}"}, "linux") is not None
    assert display_problem({"DISPLAY": f"unix:{free_x_display}.0"}, "linux") is not None
    assert display_problem({"DISPLAY": "not-a-display"}, "linux") is not None
    assert display_problem({"DISPLAY": f"localhost:{free_x_display}"}, "linux") is not None


def test_display_problem_does_not_probe_macos_or_windows() -> None:
    assert display_problem({}, "darwin") is None
    assert display_problem({}, "win32") is None


def test_help_says_what_no_arguments_and_file_open(capsys: pytest.CaptureFixture[str]) -> None:
    for flag in ("--help", "-h"):
        with pytest.raises(SystemExit) as done:
            main([flag])
        assert done.value.code == 0
        out = capsys.readouterr().out
        text = " ".join(out.split())  # argparse may wrap lines
        assert "With no arguments, leafstudio opens the application on the bundled sample" in text
        assert "leafstudio FILE opens FILE in the application" in text
        assert "a scan" in text and ".json leaf model" in text
        for command in ("motion", "digitize", "export", "render", "sheet"):
            assert command in out


#: Prints the Qt modules loaded by ``main([FLAG])`` (its help text goes to a buffer).
_QT_AFTER_HELP = """
import contextlib, io, sys
from leafstudio.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main([sys.argv[1]])
    except SystemExit as done:
        assert done.code == 0, done.code
print(sorted(m for m in sys.modules if m == "PySide6" or m.startswith("PySide6.")))
"""


@pytest.mark.parametrize("flag", ["--help", "-h"])
def test_help_starts_no_qt(tmp_path: Path, flag: str) -> None:
    # In a fresh process: this one may have loaded Qt for other tests.
    done = subprocess.run(
        [sys.executable, "-c", _QT_AFTER_HELP, flag],
        env=_headless_env(tmp_path),
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "[]\n"
