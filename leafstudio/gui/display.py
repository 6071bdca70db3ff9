"""Is there a display for the application's window? Asked before Qt is started.

Without one, Qt's platform plugin cannot start and aborts the process (SIGABRT, a core
dump) with the text "Reinstalling the application may fix this problem", which sends the
user the wrong way. :func:`display_problem` answers the question with the environment and
a few socket probes, without importing Qt, so that ``leafstudio`` can say what is wrong in
one line and exit with status 2.

The platform is the one Qt 6 would pick on Linux and the BSDs: ``QT_QPA_PLATFORM`` if set
(a ``;``-separated list, tried in order), otherwise Wayland when ``WAYLAND_DISPLAY`` is set
or ``XDG_SESSION_TYPE`` is ``wayland``, with X11 (``xcb``) as the fallback. macOS and
Windows always have a display for Qt's purposes and are not probed.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
from collections.abc import Mapping
from pathlib import Path

__all__ = [
    "HEADLESS_HINT",
    "PROBE_TIMEOUT_S",
    "REPLY_TIMEOUT_S",
    "TCP_DEADLINE_S",
    "X11_SOCKET_DIR",
    "X11_TCP_PORT",
    "display_problem",
]

#: Seconds each socket probe may take (a TCP connect to a remote X server, one address).
PROBE_TIMEOUT_S = 0.5

#: Seconds a TCP probe waits for the X server's answer to its connection setup.
REPLY_TIMEOUT_S = 1.5

#: Seconds a TCP probe may take in all, name resolution included.
TCP_DEADLINE_S = 3.0

#: An X11 connection setup request: little-endian, protocol 11.0, no authorization.
_X11_SETUP_REQUEST = b"l\x00\x0b\x00\x00\x00\x00\x00\x00\x00\x00\x00"

#: What the user can do without a display.
HEADLESS_HINT = (
    "the command-line subcommands work headless: leafstudio digitize, sheet, render, "
    "export, motion (see leafstudio --help)"
)

#: Where X servers put their sockets, one per display number (``X0``, ``X1``, ...).
X11_SOCKET_DIR = "/tmp/.X11-unix"

#: The first TCP port of the X protocol; display N listens on 6000 + N.
X11_TCP_PORT = 6000

#: Qt platform plugins that need no window system to start (or that the user picked and
#: that bring their own output: a framebuffer, a VNC server, a KMS screen).
_SELF_CONTAINED = frozenset(
    {
        "offscreen",
        "minimal",
        "minimalegl",
        "vnc",
        "eglfs",
        "linuxfb",
        "vkkhrdisplay",
        "directfb",
        "bsdfb",
        "kms",
    }
)


def display_problem(
    environ: Mapping[str, str] = os.environ, platform: str = sys.platform
) -> str | None:
    """Why the application's window cannot be shown here, or None if it can.

    Parameters
    ----------
    environ : mapping of str to str, optional
        The environment Qt will see (default: this process's).
    platform : str, optional
        The operating system, as :data:`sys.platform` names it (default: this one's).

    Returns
    -------
    str or None
        None when Qt will find a display (or one is not needed: ``offscreen``, ``vnc``,
        an unknown plugin that Qt will judge itself, macOS, Windows); otherwise one line
        for the user that says there is no display and that the subcommands work
        without one.

    Notes
    -----
    Every probe is a connect to a local socket or a TCP port with a timeout (a TCP probe
    also reads the first byte of the X server's answer, see :func:`_tcp_x11_answers`), so
    this returns within a few seconds at worst. For X11 (``xcb``), ``DISPLAY`` must name
    a server that accepts a connection: ``:N`` and ``unix:N`` the socket
    ``/tmp/.X11-unix/XN`` (or, on Linux, its abstract twin), then TCP port 6000 + N on
    this machine; ``host:N`` TCP port 6000 + N on that host. For Wayland, the
    compositor's socket (``$XDG_RUNTIME_DIR/$WAYLAND_DISPLAY``, ``wayland-0`` by
    default, or an absolute path) must accept a connection; ``WAYLAND_SOCKET`` (a
    connection handed over by the parent) counts as one.
    """
    if platform.startswith(("win32", "cygwin", "msys", "darwin", "ios", "emscripten", "wasi")):
        return None
    reasons: list[str] = []
    for name in _platform_candidates(environ):
        if name == "xcb":
            reason = _x11_problem(environ)
        elif name.startswith("wayland"):
            reason = _wayland_problem(environ)
        else:  # self-contained, or a plugin Qt will judge (and report) itself
            return None
        if reason is None:
            return None
        if reason not in reasons:
            reasons.append(reason)
    if not reasons:
        return None
    return f"leafstudio: no display to open the window on ({'; '.join(reasons)}); {HEADLESS_HINT}"


def _platform_candidates(environ: Mapping[str, str]) -> list[str]:
    """The platform plugins Qt will try, in order (names only, arguments dropped)."""
    chosen = environ.get("QT_QPA_PLATFORM", "").strip()
    if chosen:
        names = [part.split(":", 1)[0].strip().lower() for part in chosen.split(";")]
        names = [name for name in names if name]
        if names:
            return names
    session = environ.get("XDG_SESSION_TYPE", "").strip().lower()
    if environ.get("WAYLAND_DISPLAY") or session == "wayland":
        return ["wayland", "xcb"]
    return ["xcb"]


def _x11_problem(environ: Mapping[str, str]) -> str | None:
    """Why there is no X server to talk to, or None if there is one (or it can't be told)."""
    display = environ.get("DISPLAY", "").strip()
    if not display:
        return "DISPLAY is not set"
    if display.startswith("/"):  # a socket path (XQuartz style), maybe with ":N" after it
        if _x11_path_answers(display):
            return None
        return f"no X server answers at DISPLAY={display}"
    parsed = _parse_x11_display(display)
    if parsed is None:
        return f"DISPLAY={display} is not an X display name"
    if _x11_server_answers(*parsed):
        return None
    return f"no X server answers at DISPLAY={display}"


def _x11_path_answers(display: str) -> bool:
    """Whether an X server accepts a connection at the socket path `display`.

    `display` starts with ``/``; a trailing ``:N`` (with no ``/`` after the colon) may be
    part of the path or a display number, so the path without it is tried too.
    """
    paths = [display]
    head, colon, tail = display.rpartition(":")
    if colon and "/" not in tail:
        paths.append(head)
    return any(_unix_accepts(path) for path in paths)


def _x11_server_answers(protocol: str | None, host: str, number: int) -> bool:
    """Whether X display `number` answers on `host` by `protocol`, as libxcb would reach it.

    A local name (no host, or ``unix``) is tried on the socket ``X11_SOCKET_DIR/XN`` (and,
    on Linux, its abstract twin), then, for a bare ``:N``, on TCP port 6000 + N of this
    machine; any other host on TCP port 6000 + N only.
    """
    if protocol in (None, "unix") and host in ("", "unix"):
        path = f"{X11_SOCKET_DIR}/X{number}"
        if _unix_accepts(path) or (sys.platform.startswith("linux") and _unix_accepts("\0" + path)):
            return True
        # libxcb tries TCP on this machine when ":N" has no socket.
        local_tcp = protocol is None and host == ""
        return local_tcp and _tcp_x11_answers("localhost", X11_TCP_PORT + number)
    return _tcp_x11_answers(host or "localhost", X11_TCP_PORT + number)


def _parse_x11_display(display: str) -> tuple[str | None, str, int] | None:
    """``[protocol/][host]:N[.screen]`` as (protocol, host, N); None if it is not one."""
    protocol: str | None = None
    head, colon, tail = display.rpartition(":")
    if not colon or head.endswith(":"):  # no display number, or DECnet ("host::N")
        return None
    if "/" in head:
        protocol, _slash, head = head.partition("/")
        protocol = protocol.lower()
    if head.startswith("[") and head.endswith("]"):
        head = head[1:-1]
    number = tail.split(".", 1)[0]
    if not (number.isascii() and number.isdigit()) or int(number) > 0xFFFF - X11_TCP_PORT:
        return None
    return protocol, head, int(number)


def _wayland_problem(environ: Mapping[str, str]) -> str | None:
    """Why there is no Wayland compositor to talk to, or None if there is one."""
    if environ.get("WAYLAND_SOCKET", "").strip():
        return None  # the parent handed over a connection: trust it
    name = environ.get("WAYLAND_DISPLAY", "").strip() or "wayland-0"
    if os.path.isabs(name):
        path = name
    else:
        runtime_dir = environ.get("XDG_RUNTIME_DIR", "").strip()
        if not runtime_dir:
            return f"XDG_RUNTIME_DIR is not set, so WAYLAND_DISPLAY={name} cannot be found"
        path = str(Path(runtime_dir) / name)
    if _unix_accepts(path):
        return None
    return f"no Wayland compositor answers at {path}"


def _unix_accepts(path: str) -> bool:
    """Whether a server accepts a connection on the unix socket `path`.

    A `path` that starts with a NUL character names a Linux abstract socket.
    """
    if not hasattr(socket, "AF_UNIX"):
        return False
    if not path.startswith("\0") and not os.path.exists(path):
        return False
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as probe:
            probe.settimeout(PROBE_TIMEOUT_S)
            probe.connect(path)
    except (OSError, ValueError):
        return False
    return True


def _tcp_x11_answers(host: str, port: int) -> bool:
    """Whether an X server (or something that may be one) listens on `host`:`port`.

    A TCP connect alone proves little where a proxy accepts every connection, so the probe
    sends the 12-byte connection setup of the X protocol (no authorization) and reads the
    first byte of the answer: an X server answers 0 (refused, e.g. for want of the
    cookie Qt will send), 1 (accepted) or 2 (authenticate). Anything else, or the
    connection closed unanswered, is not an X server. No answer within
    :data:`REPLY_TIMEOUT_S` (a slow link, an SSH tunnel) gets the benefit of the doubt.
    The name is resolved on a daemon thread, since :func:`socket.getaddrinfo` has no
    timeout of its own; a resolver that does not answer within :data:`TCP_DEADLINE_S`
    counts as no server.
    """
    connected = threading.Event()
    verdict: list[bool] = []

    def probe() -> None:
        try:
            with socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S) as conn:
                connected.set()
                conn.settimeout(REPLY_TIMEOUT_S)
                conn.sendall(_X11_SETUP_REQUEST)
                first = conn.recv(1)
        except TimeoutError:
            verdict.append(connected.is_set())  # connected but no answer yet
            return
        except (OSError, ValueError, UnicodeError):
            verdict.append(False)
            return
        verdict.append(first[:1] in (b"\x00", b"\x01", b"\x02"))

    worker = threading.Thread(target=probe, name="leafstudio-display-probe", daemon=True)
    worker.start()
    worker.join(TCP_DEADLINE_S)
    if verdict:
        return verdict[0]
    return connected.is_set()
