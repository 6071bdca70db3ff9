"""Adopting the main window's Designer form (``ui/main_window.ui``) into the real window.

QUiLoader cannot build a QMainWindow subclass, so the form is loaded as a plain QMainWindow
and its parts (menu bar, toolbars, docks, status bar) are moved into the application's
window, keeping the areas the .ui file gives them.
"""

from __future__ import annotations

from PySide6.QtWidgets import QDockWidget, QMainWindow, QToolBar, QWidget

__all__ = ["adopt_form"]


def adopt_form(
    window: QMainWindow, form: QWidget, central: QWidget, panels: dict[str, QWidget]
) -> dict[str, QDockWidget]:
    """Move `form`'s menu bar, toolbars, docks and status bar into `window`.

    Each dock's placeholder is replaced by its panel of `panels` (by the dock's object name)
    and `central` becomes the central widget. The form stays, hidden, a child of `window`, as
    the owner of the actions.

    Returns
    -------
    dict of str to QDockWidget
        The docks, by object name.

    Raises
    ------
    OSError
        When the form is not a QMainWindow.
    LookupError
        When a dock has no panel, or a panel no dock.
    """
    if not isinstance(form, QMainWindow):
        raise OSError("main_window.ui: the top-level widget must be a QMainWindow")
    form.setParent(window)
    form.hide()
    window.setCentralWidget(central)
    window.setMenuBar(form.menuBar())
    window.setStatusBar(form.statusBar())
    window.setDockNestingEnabled(form.isDockNestingEnabled())
    for bar in form.findChildren(QToolBar):
        window.addToolBar(form.toolBarArea(bar), bar)
    docks: dict[str, QDockWidget] = {}
    for dock in form.findChildren(QDockWidget):
        name = dock.objectName()
        if name not in panels:
            raise LookupError(f"main_window.ui: no panel for the dock {name}")
        area = form.dockWidgetArea(dock)
        placeholder = dock.widget()
        dock.setWidget(panels[name])
        if placeholder is not None:
            placeholder.deleteLater()
        window.addDockWidget(area, dock)
        docks[name] = dock
    missing = set(panels) - set(docks)
    if missing:
        raise LookupError(f"main_window.ui: no dock named {', '.join(sorted(missing))}")
    return docks
