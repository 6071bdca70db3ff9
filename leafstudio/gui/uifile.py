"""Loading the Qt Designer files of ``ui/`` at runtime (QUiLoader), custom widgets included."""

from __future__ import annotations

from typing import TypeVar

import pyqtgraph as pg
from PySide6.QtCore import QFile, QIODevice
from PySide6.QtUiTools import QUiLoader
from PySide6.QtWidgets import QWidget

from leafstudio.gui.spinboxes import AutoSpinBox, SeedSpinBox
from leafstudio.paths import ui_dir

__all__ = [
    "CUSTOM_WIDGETS",
    "child",
    "load_ui",
]

#: Widgets the .ui files may use as promoted widgets: pyqtgraph's (header ``pyqtgraph``) and
#: the spin boxes of :mod:`leafstudio.gui.spinboxes` (header ``leafstudio.gui.spinboxes``).
CUSTOM_WIDGETS: tuple[type[QWidget], ...] = (
    pg.PlotWidget,
    pg.GraphicsLayoutWidget,
    SeedSpinBox,
    AutoSpinBox,
)

_W = TypeVar("_W", bound=QWidget)


def load_ui(name: str, parent: QWidget | None = None) -> QWidget:
    """Load ``ui/<name>`` with QUiLoader.

    Raises
    ------
    OSError
        When the file cannot be read or parsed.
    """
    path = ui_dir() / name
    file = QFile(str(path))
    if not file.open(QIODevice.OpenModeFlag.ReadOnly):
        raise OSError(f"{path}: cannot open ({file.errorString()})")
    loader = QUiLoader()
    for widget_class in CUSTOM_WIDGETS:
        loader.registerCustomWidget(widget_class)
    try:
        widget = loader.load(file, parent)
    except RuntimeError as error:
        raise OSError(f"{path}: {loader.errorString() or error}") from error
    finally:
        file.close()
    if widget is None:
        raise OSError(f"{path}: not a valid Designer file ({loader.errorString()})")
    return widget


def child(root: QWidget, kind: type[_W], name: str) -> _W:
    """The widget of type `kind` named `name` in a loaded form (LookupError naming the file)."""
    widget = root.findChild(kind, name)
    if widget is None:
        form = root.objectName() or type(root).__name__
        raise LookupError(f"{form}: no {kind.__name__} named {name}")
    return widget
