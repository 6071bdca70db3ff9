"""The main window's way into the Plant mode: File ▸ New Plant, File ▸ Open Plant…, plant files.

:class:`PlantMode` adds the two actions to the main window's File menu (New Plant from the
current leaf is disabled while there is none), opens the
:class:`~leafstudio.gui.plant_window.PlantWindow` when needed (one, made on first use), sends
plant files opened by drag and drop or on the command line there, and closes it with the main
window (asking about unsaved plant changes first).
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QMainWindow, QMenu

from leafstudio.gui.document import LeafDocument
from leafstudio.gui.files import ask_open_file
from leafstudio.gui.plant_window import PLANT_FILTER, PlantWindow
from leafstudio.io.gltf_plant import is_plant_file

__all__ = ["PlantMode", "is_plant_file"]


class PlantMode(QObject):
    """The Plant mode of a main window.

    Parameters
    ----------
    main : QMainWindow
        The main window (the plant window's parent; the actions' shortcuts live on it).
    leaf_document : LeafDocument
        Its leaf: what New Plant starts from.
    file_menu : QMenu
        Where the actions go, before `before`.
    before : QAction, optional
        The File menu entry the actions go in front of (None: at the end).
    """

    def __init__(
        self,
        main: QMainWindow,
        leaf_document: LeafDocument,
        file_menu: QMenu,
        before: QAction | None = None,
    ) -> None:
        super().__init__(main)
        self._main = main
        self._leaf_document = leaf_document
        self._window: PlantWindow | None = None
        self._leaf_was_playing = False
        self.action_new_plant = QAction("New &Plant from Current Leaf", main)
        self.action_new_plant.setObjectName("action_new_plant")
        self.action_new_plant.setShortcut(QKeySequence("Ctrl+Shift+P"))
        self.action_new_plant.triggered.connect(self.new_plant)
        self.action_open_plant = QAction("Open P&lant…", main)
        self.action_open_plant.setObjectName("action_open_plant")
        self.action_open_plant.triggered.connect(self._open_dialog)
        actions = [self.action_new_plant, self.action_open_plant]
        if before is None:
            file_menu.addActions(actions)
        else:
            file_menu.insertActions(before, actions)
        main.addActions(actions)
        leaf_document.leaf_changed.connect(self._update_enabled)
        self._update_enabled()

    @property
    def window(self) -> PlantWindow | None:
        """The plant window, once it was made."""
        return self._window

    def plant_window(self) -> PlantWindow:
        """The plant window (made now if there is none yet)."""
        if self._window is None:
            self._window = PlantWindow(self._leaf_document, self._main)
            self._window.shown_changed.connect(self._hold_leaf_animation)
            add_recent = getattr(self._main, "_add_recent", None)
            if add_recent is not None:  # plant files join the leaf files in File > Recent
                self._window.file_used.connect(lambda name: add_recent(Path(name)))
        return self._window

    def _hold_leaf_animation(self, plant_shown: bool) -> None:
        """Pause the main window's leaf while the plant animates; play it again after.

        Two live 3D views share the machine's rasteriser: with software GL each would get
        about half the frame rate. The leaf plays again when the plant window closes, if it
        was playing when the plant window opened.
        """
        clock = getattr(self._main, "clock", None)
        if clock is None:
            return
        if plant_shown:
            self._leaf_was_playing = self._leaf_was_playing or clock.playing
            clock.pause()
        elif self._leaf_was_playing:
            self._leaf_was_playing = False
            clock.play()

    def _update_enabled(self) -> None:
        self.action_new_plant.setEnabled(self._leaf_document.leaf is not None)

    def _show(self, window: PlantWindow) -> None:
        window.show()
        window.raise_()
        window.activateWindow()

    def new_plant(self) -> bool:
        """A new plant from the current leaf, in the plant window; False if none was made."""
        window = self.plant_window()
        made = window.new_from_leaf()
        if made or window.document.plant is not None:
            self._show(window)
        return made

    def open_plant(self, path: Path) -> bool:
        """Open the plant file `path` in the plant window; False if it was not opened."""
        window = self.plant_window()
        opened = window.open_plant(Path(path))
        if opened or window.document.plant is not None:
            self._show(window)
        return opened

    def _open_dialog(self) -> None:
        chosen = ask_open_file(self._main, "Open plant", PLANT_FILTER)
        if chosen is not None:
            self.open_plant(chosen)

    def close_window(self, *, ask: bool = True) -> bool:
        """Close the plant window (asking about unsaved changes when `ask`); True if closed."""
        window = self._window
        if window is None or not window.isVisible():
            return True
        return window.close() if ask else window.close_without_asking()
