"""The application entry point: ``leafstudio`` (sample model) or ``leafstudio FILE``."""

from __future__ import annotations

import gc
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtCore import QCoreApplication, Qt
from PySide6.QtGui import QSurfaceFormat
from PySide6.QtWidgets import QApplication

from leafstudio.paths import samples_dir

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
    """A main window with `file` (a scan or a leaf model) or the bundled sample open."""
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
        or one FILE (a scan to digitize, or a ``.json`` leaf model).

    Returns
    -------
    int
        The exit status: 0, or 2 for a usage error.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) > 1 or any(a in ("-h", "--help") for a in args):
        print("usage: leafstudio [FILE]  (a leaf scan image or a .json leaf model)")
        return 0 if args and args[0] in ("-h", "--help") else 2
    app = ensure_application([sys.argv[0] if sys.argv else "leafstudio", *args])
    window = create_window(Path(args[0]) if args else None)
    window.show()
    return int(app.exec())
