"""The Plant mode's window: many leaves on a stem in one wind, edited live (issue 17).

A window of its own beside the leaf's main window: the plant's 3D view in the middle, its
parameters (sliders with spin boxes, each edit an undo step) and the leaf chooser in a dock,
and the chosen leaf's signals below. Its File menu makes a new plant from the main window's
leaf, opens and saves plant files; nothing is lost on the way (``docs/app.md``, Plant mode):

* closing the window, opening another plant or making a new one asks first when the plant has
  unsaved changes (Save, Discard, Cancel);
* a plant file refers to its leaf models by paths inside its folder, so Save writes a leaf
  model that lives elsewhere (a bundled sample, another folder) or that is not saved as it is
  (a leaf never saved, or with unsaved edits) *beside the plant*, under a name no file there
  has, and says so; every file is replaced atomically, a bundled plant is never overwritten
  (Save asks for a new file);
* a plant file that cannot be read is reported, naming it and the problem, and the plant
  shown stays as it was.
"""

from __future__ import annotations

import os
from pathlib import Path

from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence, QShowEvent
from PySide6.QtWidgets import QDockWidget, QMainWindow, QMessageBox, QWidget

from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.files import ask_open_file, ask_save_file, is_read_only, user_folder
from leafstudio.gui.live_motion import HISTORY_S
from leafstudio.gui.plant_document import PlantDocument, new_plant
from leafstudio.gui.plant_params import PlantParamsPanel
from leafstudio.gui.plant_signals import PlantMotion, leaf_sampler
from leafstudio.gui.plant_view import PlantView
from leafstudio.gui.saving import (
    ask_before_discarding,
    save_or_save_as,
    save_to_chosen,
    show_document_title,
)
from leafstudio.gui.signals_panel import SignalsPanel
from leafstudio.io import LeafModelError
from leafstudio.io.gltf_plant import is_plant_file
from leafstudio.model import LeafModel
from leafstudio.paths import is_bundled

# is_plant_file is :func:`leafstudio.io.gltf_plant.is_plant_file`, named here for the GUI.
__all__ = ["PLANT_FILTER", "PLANT_MESSAGE_MS", "PlantWindow", "is_plant_file"]

PLANT_FILTER = "LeafStudio plants (*.json);;All files (*)"
#: Milliseconds a status-bar message stays.
PLANT_MESSAGE_MS = 8000


def _reference_name(name: str) -> str:
    """`name` as a leaf model reference: one file name, no control character or backslash."""
    cleaned = "".join("_" if ord(c) < 32 or c in "\\/\x7f" else c for c in name).strip()
    return cleaned or "leaf.json"


class PlantWindow(QMainWindow):
    """The Plant mode: the plant's view, parameters, chosen leaf's signals and files.

    Parameters
    ----------
    leaf_document : LeafDocument, optional
        The main window's leaf: New Plant from Current Leaf uses it.
    parent : QWidget, optional
        The main window (the plant window stays a window of its own).

    Attributes
    ----------
    document : PlantDocument
        The plant, its files and undo history.
    view : PlantView
        The live 3D view.
    params_panel : PlantParamsPanel
        The sliders and the leaf chooser.
    signals_panel : SignalsPanel
        The chosen leaf's Nx, Ny, NR and pose, as ``plant_poses`` gives them.

    Signals
    -------
    shown_changed(bool)
        True when the window is shown, False once it closed.
    file_used(str)
        The plant file just opened or saved (for the recent files).
    """

    shown_changed = Signal(bool)
    file_used = Signal(str)

    def __init__(
        self, leaf_document: LeafDocument | None = None, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setWindowFlag(Qt.WindowType.Window)
        self.setObjectName("plant_window")
        self._leaf_document = leaf_document
        self._closing_unasked = False
        self.document = PlantDocument(self)
        self.clock = AnimationClock(self)
        self.motion = PlantMotion(self.document, self)
        self.view = PlantView(self.document, self.clock)
        self.setCentralWidget(self.view)
        self.params_panel = PlantParamsPanel(self.document)
        self.signals_panel = SignalsPanel(self.motion, self.clock)
        self.docks = {
            "params": self._dock("Plant", self.params_panel, Qt.DockWidgetArea.LeftDockWidgetArea),
            "signals": self._dock(
                "Signals of the chosen leaf",
                self.signals_panel,
                Qt.DockWidgetArea.BottomDockWidgetArea,
            ),
        }
        self._build_menus()
        self.document.plant_changed.connect(self._update_sampler)
        self.document.dirty_changed.connect(self._update_title)
        self.document.path_changed.connect(self._update_title)
        self.params_panel.leaf_chosen.connect(self._update_sampler)
        self.params_panel.rejected.connect(self._show_message)
        self.resize(1280, 800)
        self.resizeDocks([self.docks["params"]], [360], Qt.Orientation.Horizontal)
        self.resizeDocks([self.docks["signals"]], [240], Qt.Orientation.Vertical)
        self._update_title()
        self.clock.seek(HISTORY_S)  # a full minute of history from the first frame
        self.clock.play()

    # -- construction -------------------------------------------------------------------------
    def _dock(self, title: str, widget: QWidget, area: Qt.DockWidgetArea) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(f"plant_dock_{widget.objectName()}")
        dock.setWidget(widget)
        self.addDockWidget(area, dock)
        return dock

    def _action(self, text: str, slot: object, *keys: str) -> QAction:
        action = QAction(text, self)
        action.triggered.connect(slot)
        if keys:
            action.setShortcuts([QKeySequence(key) for key in keys])
        self.addAction(action)
        return action

    def _build_menus(self) -> None:
        self.action_new_plant = self._action("&New Plant from Current Leaf", self.new_from_leaf)
        self.action_open_plant = self._action("&Open Plant…", self._open_dialog, "Ctrl+O")
        self.action_save_plant = self._action("&Save Plant", self.save, "Ctrl+S")
        self.action_save_plant_as = self._action("Save Plant &As…", self.save_as, "Ctrl+Shift+S")
        self.action_close = self._action("&Close", self.close, "Ctrl+W")
        self.action_undo = self.document.undo_stack.createUndoAction(self, "&Undo")
        self.action_undo.setShortcuts([QKeySequence("Ctrl+Z")])
        self.action_redo = self.document.undo_stack.createRedoAction(self, "&Redo")
        self.action_redo.setShortcuts([QKeySequence("Ctrl+Shift+Z"), QKeySequence("Ctrl+Y")])
        self.addActions([self.action_undo, self.action_redo])
        self.action_play = self._action("&Play", self.clock.toggle, "Space")
        self.action_play.setCheckable(True)
        self.action_play.setChecked(True)
        self.clock.playing_changed.connect(self.action_play.setChecked)
        self.action_reset_camera = self._action("&Reset Camera", self.view.reset_camera, "Home")
        bar = self.menuBar()
        menu_file = bar.addMenu("&File")
        menu_file.addActions([self.action_new_plant, self.action_open_plant])
        menu_file.addSeparator()
        menu_file.addActions([self.action_save_plant, self.action_save_plant_as])
        menu_file.addSeparator()
        menu_file.addAction(self.action_close)
        bar.addMenu("&Edit").addActions([self.action_undo, self.action_redo])
        menu_view = bar.addMenu("&View")
        menu_view.addActions([self.action_play, self.action_reset_camera])
        menu_view.addSeparator()
        for dock in self.docks.values():
            menu_view.addAction(dock.toggleViewAction())
        for action in (self.action_save_plant, self.action_save_plant_as):
            action.setEnabled(False)
        self.document.opened.connect(lambda: self.action_save_plant.setEnabled(True))
        self.document.opened.connect(lambda: self.action_save_plant_as.setEnabled(True))

    # -- state shown ----------------------------------------------------------------------------
    @property
    def chosen_leaf(self) -> int:
        """The index (0-based) of the leaf whose signals are plotted."""
        return self.params_panel.chosen_leaf

    def _update_sampler(self, *_args: object) -> None:
        plant = self.document.plant
        if plant is None or not plant.leaves:
            self.signals_panel.set_sampler(None)
            return
        index = min(max(0, self.chosen_leaf), len(plant.leaves) - 1)
        self.signals_panel.set_sampler(leaf_sampler(plant, index))

    def _update_title(self, *_args: object) -> None:
        doc, untitled = self.document, "untitled plant"
        show_document_title(
            self, doc.path, doc.read_only, doc.dirty, untitled=untitled, app="LeafStudio Plant"
        )

    def _show_message(self, text: str) -> None:
        self.statusBar().showMessage(text, PLANT_MESSAGE_MS)

    # -- new and open ---------------------------------------------------------------------------
    def new_from_leaf(self) -> bool:
        """A new plant carrying copies of the main window's leaf, as it is now.

        The plant refers to the leaf's file when it is saved as it is; otherwise (never saved,
        or unsaved edits) the leaf as shown is kept in memory and Save Plant writes it beside
        the plant. Returns False when there is no leaf or the user kept the current plant.
        """
        leaf_doc = self._leaf_document
        model = None if leaf_doc is None else leaf_doc.compose()
        if leaf_doc is None or model is None:
            QMessageBox.warning(self, "LeafStudio", "Open or digitize a leaf first.")
            return False
        path = leaf_doc.path
        saved = path is not None and not leaf_doc.dirty and path.is_file()
        if path is not None:
            name = path.name
        else:
            name = f"{leaf_doc.scan.stem}_leaf.json" if leaf_doc.scan is not None else "leaf.json"
        return self.new_plant_from(model, path if saved else None, _reference_name(name))

    def new_plant_from(self, model: LeafModel, source: Path | None, reference: str) -> bool:
        """A new plant of `model` (:func:`~leafstudio.gui.plant_document.new_plant`).

        Parameters
        ----------
        model : LeafModel
            The leaf (its motion becomes the plant's shared motion).
        source : Path or None
            The file `model` is saved in as it is, or None.
        reference : str
            The name the plant calls it by (a file name).
        """
        if not self.maybe_discard():
            return False
        plant = new_plant(model, reference, name=f"{Path(reference).stem} plant"[:200])
        self.document.start(plant, {reference: model}, {reference: source})
        if source is None:
            self._show_message(
                "The leaf is not saved as it is: Save Plant writes it beside the plant."
            )
        return True

    def _open_dialog(self) -> None:
        chosen = ask_open_file(self, "Open plant", PLANT_FILTER)
        if chosen is not None:
            self.open_plant(chosen)

    def open_plant(self, path: Path) -> bool:
        """Open a plant file and its leaf models; a bad file is reported and changes nothing.

        Returns False when the plant was not opened (kept unsaved changes, or a bad file).
        """
        if not self.maybe_discard():
            return False
        path = Path(path)
        try:
            self.document.open(path, read_only=is_read_only(path))
        except (LeafModelError, OSError, ValueError) as error:
            QMessageBox.warning(self, "LeafStudio", f"Could not open the plant {path}:\n\n{error}")
            return False
        count = 0 if self.document.plant is None else len(self.document.plant.leaves)
        self._show_message(f"Opened {path.name}: {count} leaves")
        self.file_used.emit(str(path))
        return True

    # -- saving -------------------------------------------------------------------------------
    def save(self) -> bool:
        """Save to the plant's file; ask for one when it has none or it is read-only."""
        document = self.document
        return save_or_save_as(document.path, document.read_only, self.save_to, self.save_as)

    def suggested_save_path(self) -> Path:
        """Where Save Plant As proposes to save: the plant's file, else a writable folder."""
        path = self.document.path
        if path is not None and not self.document.read_only and not is_read_only(path):
            return path
        plant = self.document.plant
        stem = path.stem if path is not None else _reference_name(plant.name if plant else "plant")
        folder = user_folder()
        for ref in self.document.models:
            source = self.document.source(ref)
            if source is not None and not is_bundled(source) and os.access(source.parent, os.W_OK):
                folder = source.parent
                break
        return folder / f"{stem.replace(' ', '_')}.json"

    def ask_save_path(self, suggested: Path) -> Path | None:
        """The file dialog of Save Plant As, starting at `suggested`; None when cancelled."""
        return ask_save_file(self, "Save plant", str(suggested), PLANT_FILTER)

    def save_as(self) -> bool:
        """Ask for a file and save the plant there (a bundled or read-only file is refused)."""
        if self.document.plant is None:
            return False
        return save_to_chosen(self, self.ask_save_path(self.suggested_save_path()), self.save_to)

    def save_to(self, path: Path) -> bool:
        """Write the plant (and any leaf model it needs beside it) to `path`."""
        try:
            copies = self.document.save_to(Path(path))
        except (LeafModelError, OSError, ValueError) as error:
            QMessageBox.warning(self, "LeafStudio", f"Could not save {path}:\n\n{error}")
            return False
        also = f", and its leaf as {', '.join(c.name for c in copies)} beside it" if copies else ""
        self._show_message(f"Saved {Path(path).name}{also}")
        self.file_used.emit(str(path))
        return True

    # -- closing ------------------------------------------------------------------------------
    def maybe_discard(self) -> bool:
        """Ask before unsaved plant changes are lost; True when it is fine to go on."""
        return ask_before_discarding(self, self.document.dirty, "The plant", self.save)

    def close_without_asking(self) -> bool:
        """Close even with unsaved changes (the session is ending: nobody can answer)."""
        self._closing_unasked = True
        return self.close()

    def showEvent(self, event: QShowEvent) -> None:
        """Animate again when shown (closing paused the clock)."""
        super().showEvent(event)
        self._closing_unasked = False
        self.clock.play()
        self.shown_changed.emit(True)

    def closeEvent(self, event: QCloseEvent) -> None:
        """Ask about unsaved changes, then stop the animation."""
        if not self._closing_unasked and not self.maybe_discard():
            event.ignore()
            return
        if not self._closing_unasked and self.document.dirty:
            self.document.close_plant()  # the user chose Discard: it is gone, not asked again
        self.clock.pause()
        event.accept()
        self.shown_changed.emit(False)
