"""The application entry point: ``leafstudio`` (sample model) or ``leafstudio FILE``.

FILE is a scan to digitize, a ``.json`` leaf model, or a ``.json`` plant file (opened in the
Plant mode's window).
"""

from __future__ import annotations

import gc
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QCoreApplication, QEvent, Qt, QTimer
from PySide6.QtGui import QSurfaceFormat
from PySide6.QtWidgets import QApplication, QWidget

from leafstudio.gui.display import display_problem
from leafstudio.paths import samples_dir

__all__ = [
    "SAMPLE_MODEL",
    "create_window",
    "ensure_application",
    "gl_format",
    "main",
]

if TYPE_CHECKING:
    from leafstudio.gui.main_window import MainWindow

#: The model opened when no file is given.
SAMPLE_MODEL = "cornus_sample_leaf.json"


def gl_format() -> QSurfaceFormat:
    """OpenGL 3.3 core, 24-bit depth: what the 3D view's shaders need."""
    fmt = QSurfaceFormat()
    fmt.setRenderableType(QSurfaceFormat.RenderableType.OpenGL)
    fmt.setVersion(3, 3)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setStencilBufferSize(8)
    return fmt


def ensure_application(argv: Sequence[str]) -> QApplication:
    """The QApplication, created (after setting the GL format) if there is none yet."""
    existing = QApplication.instance()
    if isinstance(existing, QApplication):
        return existing
    QSurfaceFormat.setDefaultFormat(gl_format())
    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    app = QApplication(list(argv))
    app.setOrganizationName("LeafStudio")
    app.setApplicationName("LeafStudio")
    return app


def create_window(file: Path | None = None) -> MainWindow:
    """A main window with `file` (a scan, a leaf model or a plant) or the bundled sample open."""
    from leafstudio.gui.main_window import MainWindow  # after the GL format is set

    window = MainWindow()
    window.open_path(file if file is not None else samples_dir() / SAMPLE_MODEL)
    # The objects made so far (modules, Qt wrappers, pyqtgraph items) live as long as the
    # app: move them out of the collector's sight, so its full passes, which visit every
    # tracked object, take a few milliseconds instead of stalling a frame by 20-50 ms.
    gc.collect()
    gc.freeze()
    return window


def main(argv: Sequence[str] | None = None) -> int:
    """Run LeafStudio.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments after the program name: none (open the bundled sample model)
        or one FILE (a scan to digitize, a ``.json`` leaf model, or a ``.json`` plant file,
        opened in the Plant mode).

    Returns
    -------
    int
        The exit status: 0, or 2 for a usage error or when there is no display to open
        the window on (said in one line on stderr, before Qt is started: Qt would abort).
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) > 1 or any(a in ("-h", "--help") for a in args):
        print("usage: leafstudio [FILE]  (a leaf scan image, a .json leaf model or plant)")
        return 0 if args and args[0] in ("-h", "--help") else 2
    if QApplication.instance() is None:  # an existing one (a test, an embedder) has a display
        problem = display_problem()
        if problem is not None:
            print(problem, file=sys.stderr)
            return 2
    terminate = _TerminateOnSignal()  # from here on SIGTERM ends the app cleanly
    app = ensure_application([sys.argv[0] if sys.argv else "leafstudio", *args])
    terminate.attach(app)
    window = create_window(Path(args[0]) if args else None)
    window.show()
    status = int(app.exec())
    _tear_down(app, window)
    return status


def _tear_down(app: QApplication, window: QWidget) -> None:
    """Destroy the window's Qt objects now, while Python is whole.

    Left to the interpreter's shutdown, Qt objects die in whatever order its finalizer
    reaches them, and a pyqtgraph item could then get a Qt event and call back into a
    half-finalized Python (a segfault at exit, about one run in three after an early close).
    """
    window.deleteLater()
    app.sendPostedEvents(None, QEvent.Type.DeferredDelete.value)
    app.processEvents()
    gc.collect()


class _TerminateOnSignal:
    """SIGTERM (a logout, ``kill``, a service manager) ends the app the normal way.

    Python runs signal handlers only between bytecodes, so a timer wakes the interpreter
    from Qt's event loop a few times a second. The handler closes the windows as the user
    would (``QApplication.quit`` destroys their native windows under pending repaints,
    which crashed Qt's xcb backend about one time in five); the last one closed ends the
    event loop, and the exit handlers stop the worker process. A signal that comes before
    the event loop runs is acted on as soon as it starts. Unsaved changes cannot be asked
    about at that point.
    """

    def __init__(self) -> None:
        self._app: QApplication | None = None
        self._requested = False
        if hasattr(signal, "SIGTERM"):
            signal.signal(signal.SIGTERM, self._on_signal)

    def attach(self, app: QApplication) -> None:
        """Start the wake-up timer on `app`'s event loop."""
        self._app = app
        timer = QTimer(app)
        timer.timeout.connect(lambda: None)
        timer.start(250)
        if self._requested:
            QTimer.singleShot(0, self._close_windows)

    def _on_signal(self, *_args: object) -> None:
        # Only schedule: the handler runs between any two bytecodes, maybe inside a Qt
        # callback, where raising (SystemExit) or closing windows is not safe.
        self._requested = True
        if self._app is not None:
            QTimer.singleShot(0, self._close_windows)

    def _close_windows(self) -> None:
        from leafstudio.gui.main_window import MainWindow

        app = self._app
        if app is None:
            return
        for window in [w for w in app.topLevelWidgets() if isinstance(w, MainWindow)]:
            window.close_without_asking()
        if not any(w.isVisible() for w in app.topLevelWidgets()):
            app.quit()
