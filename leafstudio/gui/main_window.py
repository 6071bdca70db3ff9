"""LeafStudio's main window: the 3D view, dockable panels, menus, files and the scan worker."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QByteArray, QSettings, Qt, Signal
from PySide6.QtGui import (
    QAction,
    QCloseEvent,
    QDragEnterEvent,
    QDropEvent,
    QIcon,
    QKeySequence,
)
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QLabel,
    QMainWindow,
    QMenu,
    QMessageBox,
    QProgressBar,
    QToolBar,
    QWidget,
)

from leafstudio.gui.about import install_help_menu
from leafstudio.gui.builder import ScanBuilder
from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.exports import CLIP_SIZE, STILL_SIZE, Exports
from leafstudio.gui.files import (
    MAX_RECENT,
    MODEL_FILTER,
    MODEL_SUFFIXES,
    SCAN_FILTER,
    add_recent_file,
    ask_open_file,
    ask_save_file,
    fill_recent_menu,
    is_read_only,
    suggested_save_path,
    user_folder,
)
from leafstudio.gui.files import recent_files as _recent_files
from leafstudio.gui.live_motion import HISTORY_S, LiveMotion
from leafstudio.gui.loading import LOAD_POLL_MS, ModelLoader, scan_of
from leafstudio.gui.params_panel import ParamsPanel
from leafstudio.gui.plant_mode import PlantMode
from leafstudio.gui.saving import (
    ask_before_discarding,
    save_or_save_as,
    save_to_chosen,
    show_document_title,
)
from leafstudio.gui.scan_panel import ScanPanel
from leafstudio.gui.signals_panel import SignalsPanel
from leafstudio.gui.tasks import DigitizeSettings
from leafstudio.gui.uifile import load_ui
from leafstudio.gui.view3d import LeafView3D
from leafstudio.gui.window_form import adopt_form
from leafstudio.io import load_leaf, save_leaf
from leafstudio.io.gltf_plant import is_plant_file
from leafstudio.model import LeafModel
from leafstudio.paths import resources_dir

__all__ = [
    "LAYOUT_VERSION",
    "LOAD_POLL_MS",
    "MAX_RECENT",
    "MESSAGE_MS",
    "MODEL_FILTER",
    "MODEL_SUFFIXES",
    "SCAN_FILTER",
    "STAGE_TEXT",
    "MainWindow",
    "is_read_only",
    "user_folder",
]

#: Bump when the docks change, so a layout saved by an older version is not restored.
LAYOUT_VERSION = 1
_SETTINGS_STATE = "main_window/state"
_SETTINGS_GEOMETRY = "main_window/geometry"
#: Milliseconds a status-bar message stays.
MESSAGE_MS = 6000
#: What the digitizer's stages (``build_leaf``'s progress) say to the user: what is done, and
#: what comes next.
STAGE_TEXT = {
    "read": "scan read; finding the leaf",
    "segmented": "leaf found; tracing its outline and petiole",
    "model": "leaf traced; cutting its texture",
    "built": "done",
}


def _read_model(path: Path) -> LeafModel:
    """Read a leaf-model file (on the loader's thread; ``load_leaf`` is looked up then)."""
    return load_leaf(path)


class MainWindow(QMainWindow):
    """The application window.

    Parameters
    ----------
    parent : QWidget, optional
        Qt parent.

    Signals
    -------
    model_opened(str)
        A leaf-model file finished loading and is the document now.
    open_failed(str, str)
        A leaf-model file could not be loaded (the file, the reason); nothing changed.
    """

    model_opened = Signal(str)
    open_failed = Signal(str, str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("main_window")
        self.loader = ModelLoader(_read_model, self)  # leaf-model files, read on a thread
        self.loader.loaded.connect(self._on_loaded)
        self.loader.failed.connect(self._on_load_failed)
        self.setAcceptDrops(True)
        self.document = LeafDocument(self)
        self.clock = AnimationClock(self)
        self.live = LiveMotion(self.document, self.clock, self)
        self.builder = ScanBuilder(self)

        self.view3d = LeafView3D(self.document, self.live, self.clock)
        self.exports = Exports(
            self, self.document, self.view3d, self.clock, self._show_progress, self._hide_progress
        )
        self.exporter = self.exports.runner  # stills and clips, in the worker process
        self.params_panel = ParamsPanel(self.document)
        self.signals_panel = SignalsPanel(self.live, self.clock)
        self.scan_panel = ScanPanel(self.document, self.builder)
        # Menus, toolbar, docks and status bar come from ui/main_window.ui.
        self._form = load_ui("main_window.ui")
        panels: dict[str, QWidget] = {
            "dock_params": self.params_panel,
            "dock_scan": self.scan_panel,
            "dock_signals": self.signals_panel,
        }
        self.docks = adopt_form(self, self._form, self.view3d, panels)

        self.progress = QProgressBar()
        self.progress.setRange(0, 100)
        self.progress.setMaximumWidth(220)
        self.progress.hide()
        self.progress_label = QLabel()
        self.statusBar().addPermanentWidget(self.progress_label)
        self.statusBar().addPermanentWidget(self.progress)

        self._build_actions()
        self._build_menus()
        self._build_toolbar()

        self.document.dirty_changed.connect(self._update_title)
        self.document.path_changed.connect(self._update_title)
        self.document.leaf_changed.connect(self._update_title)
        self.document.digitize_requested.connect(self._digitize)
        self.params_panel.rejected.connect(self._show_message)
        self.builder.started.connect(self._on_build_started)
        self.builder.progress.connect(self._on_build_progress)
        self.builder.built.connect(self._on_built)
        self.builder.failed.connect(self._on_build_failed)
        self.exporter.progress.connect(self._on_build_progress)

        icon = resources_dir() / "icons" / "leafstudio.svg"
        if icon.is_file():
            self.setWindowIcon(QIcon(str(icon)))
        style = resources_dir() / "style.qss"
        if style.is_file():
            self.setStyleSheet(style.read_text(encoding="utf-8"))
        self.resize(1280, 800)
        self.resizeDocks(
            [self.docks["dock_params"], self.docks["dock_scan"]],
            [330, 300],
            Qt.Orientation.Horizontal,
        )
        self.resizeDocks([self.docks["dock_signals"]], [240], Qt.Orientation.Vertical)
        self._restore_layout()
        self._update_title()
        # Start a minute in, so the plots and spectra have a full history from the first frame.
        self.clock.seek(HISTORY_S)
        self.clock.play()

    # -- construction ------------------------------------------------------------------------
    def _ui_action(self, name: str, slot: Callable[..., object]) -> QAction:
        action = self._form.findChild(QAction, name)
        if action is None:
            raise LookupError(f"main_window.ui: no action named {name}")
        action.triggered.connect(slot)
        return action

    def _build_actions(self) -> None:
        self.action_open_scan = self._ui_action("action_open_scan", self._open_scan_dialog)
        self.action_open = self._ui_action("action_open", self._open_model_dialog)
        self.action_save = self._ui_action("action_save", self.save)
        self.action_save_as = self._ui_action("action_save_as", self.save_as)
        self.action_export = self._ui_action("action_export", self.exports.gltf_dialog)
        self.action_export_still = self._ui_action("action_export_still", self.exports.still_dialog)
        self.action_export_clip = self._ui_action("action_export_clip", self.exports.clip_dialog)
        self.action_quit = self._ui_action("action_quit", self.close)
        self.action_play = self._ui_action("action_play", self.clock.toggle)
        self.clock.playing_changed.connect(self.action_play.setChecked)
        self.action_step = self._ui_action("action_step", self.clock.step)
        self.action_reset_camera = self._ui_action("action_reset_camera", self.view3d.reset_camera)
        self.action_split = self._ui_action("action_split", self.view3d.set_split)
        self.action_set_scale = self._ui_action("action_set_scale", self.scan_panel.start_set_scale)
        self.scan_panel.scale_tool.message.connect(self.statusBar().showMessage)
        self.scan_panel.correct_tools.message.connect(self.statusBar().showMessage)
        self.action_undo = self.document.undo_stack.createUndoAction(self, "&Undo")
        self.action_undo.setShortcuts([QKeySequence("Ctrl+Z")])
        self.action_redo = self.document.undo_stack.createRedoAction(self, "&Redo")
        self.action_redo.setShortcuts([QKeySequence("Ctrl+Shift+Z"), QKeySequence("Ctrl+Y")])

    def _menu(self, name: str) -> QMenu:
        menu = self.menuBar().findChild(QMenu, name)  # the menu bar now belongs to self
        if menu is None:
            raise LookupError(f"main_window.ui: no menu named {name}")
        return menu

    def _build_menus(self) -> None:
        self.menu_recent = self._menu("menu_recent")
        file_menu = self._menu("menu_file")
        self.plant_mode = PlantMode(self, self.document, file_menu, self.menu_recent.menuAction())
        menu_edit = self._menu("menu_edit")
        menu_edit.addAction(self.action_undo)
        menu_edit.addAction(self.action_redo)
        menu_view = self._menu("menu_view")
        for dock in self.docks.values():
            menu_view.addAction(dock.toggleViewAction())
        self._fill_recent()
        # Also on the window itself, so the shortcuts work wherever the focus is in it.
        self.addActions(
            [
                self.action_open_scan,
                self.action_open,
                self.action_save,
                self.action_save_as,
                self.action_export,
                self.action_export_still,
                self.action_export_clip,
                self.action_quit,
                self.action_play,
                self.action_step,
                self.action_reset_camera,
                self.action_split,
                self.action_set_scale,
                self.action_undo,
                self.action_redo,
            ]
        )
        install_help_menu(self)

    def _build_toolbar(self) -> None:
        bar = self.findChild(QToolBar, "toolbar_animation")
        if bar is None:
            raise LookupError("main_window.ui: no QToolBar named toolbar_animation")
        # The one control Designer cannot put on a toolbar: the animation speed.
        self.spin_time_scale = QDoubleSpinBox()
        self.spin_time_scale.setRange(0.05, 8.0)
        self.spin_time_scale.setSingleStep(0.25)
        self.spin_time_scale.setValue(1.0)
        self.spin_time_scale.setSuffix(" x")
        self.spin_time_scale.setToolTip("Animation speed")
        self.spin_time_scale.valueChanged.connect(self._set_time_scale)
        bar.addWidget(QLabel(" Speed "))
        bar.addWidget(self.spin_time_scale)

    def _set_time_scale(self, value: float) -> None:
        self.clock.time_scale = value

    # -- settings ----------------------------------------------------------------------------
    def _restore_layout(self) -> None:
        settings = QSettings()
        geometry = settings.value(_SETTINGS_GEOMETRY)
        state = settings.value(_SETTINGS_STATE)
        if isinstance(geometry, QByteArray):
            self.restoreGeometry(geometry)
        if isinstance(state, QByteArray):
            self.restoreState(state, LAYOUT_VERSION)

    def save_layout(self) -> None:
        """Remember the dock layout and window geometry in QSettings."""
        settings = QSettings()
        settings.setValue(_SETTINGS_GEOMETRY, self.saveGeometry())
        settings.setValue(_SETTINGS_STATE, self.saveState(LAYOUT_VERSION))
        settings.sync()

    def recent_files(self) -> list[str]:
        """Recently opened or saved files, newest first."""
        return _recent_files()

    def _add_recent(self, path: Path) -> None:
        add_recent_file(path)
        self._fill_recent()

    def _fill_recent(self) -> None:
        fill_recent_menu(self.menu_recent, self.open_path)

    # -- opening -----------------------------------------------------------------------------
    def open_path(self, path: Path) -> bool:
        """Open a plant (in Plant mode) or leaf model (``.json``), or digitize a scan.

        Returns
        -------
        bool
            False when nothing was started (cancelled, or a model that failed to load).
        """
        path = Path(path)
        if path.suffix.lower() in MODEL_SUFFIXES and is_plant_file(path):
            return self.plant_mode.open_plant(path)
        if path.suffix.lower() in MODEL_SUFFIXES:
            return self.open_model(path)
        return self.open_scan(path)

    def open_model(self, path: Path) -> bool:
        """Start loading a leaf-model JSON file, on a thread; it opens when read.

        A bad file is reported (a dialog naming it and the problem, :attr:`open_failed`) and
        the current leaf and its edits stay. Returns False when nothing was started (the user
        kept unsaved changes).
        """
        if not self.maybe_discard():
            return False
        path = Path(path)
        self.loader.load(path)
        self._show_progress(f"Opening {path.name}…")
        return True

    @property
    def loading(self) -> bool:
        """True while a leaf-model file is being read."""
        return self.loader.busy

    def wait_loaded(self, timeout_s: float = 60.0) -> None:
        """Block until the model being loaded has opened or failed (scripts, tests)."""
        self.loader.wait(timeout_s)

    def _on_loaded(self, model: object, name: str) -> None:
        self._hide_progress()
        path = Path(name)
        if isinstance(model, LeafModel):
            scan = scan_of(model, path)
            self.document.open_model(model, path, scan=scan, read_only=is_read_only(path))
            self._add_recent(path)
            self.model_opened.emit(name)

    def _on_load_failed(self, name: str, message: str) -> None:
        self._hide_progress()
        self.show_error(Path(name), message)
        self.open_failed.emit(name, message)

    def open_scan(self, path: Path) -> bool:
        """Digitize a scan in the worker; the leaf arrives later (see :attr:`builder`).

        The current leaf, its wind and the undo history stay until the new leaf arrives (and
        the wind and history stay after: edits made meanwhile are kept).
        """
        if not self.maybe_discard():
            return False
        self.builder.build(Path(path), self.scan_panel.settings_for_new_scan(), new_document=True)
        return True

    def _digitize(self, scan: object, settings: object) -> None:
        """Digitize the document's scan again (a settings edit, its undo or redo)."""
        if isinstance(scan, Path) and isinstance(settings, DigitizeSettings):
            self.builder.build(scan, settings)

    def _open_scan_dialog(self) -> None:
        chosen = ask_open_file(self, "Open scan", SCAN_FILTER)
        if chosen is not None:
            self.open_scan(chosen)

    def _open_model_dialog(self) -> None:
        chosen = ask_open_file(self, "Open leaf model", MODEL_FILTER)
        if chosen is not None:
            self.open_model(chosen)

    def _show_progress(self, text: str) -> None:
        self.progress.setValue(0)
        self.progress.show()
        self.progress_label.setText(text)

    def _hide_progress(self) -> None:
        self.progress.hide()
        self.progress_label.setText("")

    def _on_build_started(self, path: str) -> None:
        self._show_progress(f"Digitizing {Path(path).name}…")
        self.progress_label.setToolTip(path)
        self.view3d.set_status(f"Digitizing {Path(path).name}: reading the scan…")

    def _on_build_progress(self, fraction: float, stage: str) -> None:
        self.progress.setValue(round(100 * fraction))
        text = STAGE_TEXT.get(stage, stage)
        self.progress_label.setText(text)
        if self.builder.busy and self.view3d.status_label.isVisible():
            name = Path(self.progress_label.toolTip() or "scan").name
            self.view3d.set_status(f"Digitizing {name}: {text} ({round(100 * fraction)} %)")

    def _on_built(self, model: object, path: str) -> None:
        self._hide_progress()
        self.view3d.set_status("")
        if isinstance(model, LeafModel):
            new_scan = self.builder.new_document or self.document.scan != Path(path)
            self.document.set_leaf(model, Path(path), self.builder.settings, new_document=new_scan)
            if new_scan:
                self._add_recent(Path(path))
            self._show_message(f"Digitized {Path(path).name}")

    def _on_build_failed(self, path: str, message: str) -> None:
        self._hide_progress()
        self.view3d.set_status("")
        again = not self.builder.new_document and self.document.scan == Path(path)
        if not again:
            self.show_error(Path(path), message)
            return
        # A correction or setting that cannot be built: undone, so the document holds what
        # the leaf shown was made with.
        taken = self.document.take_back_settings(self.builder.settings)
        self.builder.settings = self.document.settings
        step = "" if taken is None else f' ("{taken}" was undone; the leaf is as it was)'
        QMessageBox.warning(
            self, "LeafStudio", f"Could not digitize {path} again{step}:\n\n{message}"
        )

    def _show_message(self, text: str) -> None:
        self.statusBar().showMessage(text, MESSAGE_MS)

    def show_error(self, path: Path, message: str) -> None:
        """Tell the user a file could not be used (naming it and the problem)."""
        QMessageBox.warning(self, "LeafStudio", f"Could not open {path}:\n\n{message}")

    # -- saving ------------------------------------------------------------------------------
    def save(self) -> bool:
        """Save to the current file; ask for one when there is none or it is read-only.

        The bundled sample, a packaged file or a read-only one is never overwritten: it
        behaves like a new document (Save goes to Save As).
        """
        document = self.document
        return save_or_save_as(document.path, document.read_only, self.save_to, self.save_as)

    def suggested_save_path(self) -> Path:
        """Where Save As proposes to save: the user's folder, named after the leaf."""
        return suggested_save_path(self.document.path, self.document.scan, self.document.read_only)

    def ask_save_path(self, suggested: Path) -> Path | None:
        """The file dialog of Save As, starting at `suggested`; None when cancelled."""
        return ask_save_file(self, "Save leaf model", str(suggested), MODEL_FILTER)

    def save_as(self) -> bool:
        """Ask for a file (a name in the user's folder is suggested) and save there."""
        return save_to_chosen(self, self.ask_save_path(self.suggested_save_path()), self.save_to)

    def save_to(self, path: Path) -> bool:
        """Write the leaf model (with the current parameters) to `path`."""
        model = self.document.compose()
        if model is None:
            return False
        try:
            save_leaf(model, path)
        except (OSError, ValueError) as error:
            QMessageBox.warning(self, "LeafStudio", f"Could not save {path}:\n\n{error}")
            return False
        self.document.mark_saved(Path(path))
        self._add_recent(Path(path))
        self.statusBar().showMessage(f"Saved {Path(path).name}", 5000)
        return True

    # -- exports (see leafstudio.gui.exports) -------------------------------------------------
    def export_to(
        self, path: Path, seconds: float = 10.0, fps: float = 30.0, loop: bool = False
    ) -> bool:
        """Export the leaf as the view shows it, its motion baked as keyframes (binary glTF)."""
        return self.exports.export_to(path, seconds, fps, loop)

    def export_still_to(self, path: Path, size: tuple[int, int] = STILL_SIZE) -> bool:
        """Render the view as it is now to a PNG, in the worker (see :attr:`exporter`)."""
        return self.exports.export_still_to(path, size)

    def export_clip_to(
        self,
        path: Path,
        seconds: float = 10.0,
        fps: float = 30.0,
        size: tuple[int, int] = CLIP_SIZE,
        loop: bool = False,
    ) -> bool:
        """Render `seconds` of the motion to an MP4 or GIF, in the worker (see :attr:`exporter`)."""
        return self.exports.export_clip_to(path, seconds, fps, size, loop)

    def maybe_discard(self) -> bool:
        """Ask before unsaved changes are lost; True when it is fine to go on."""
        return ask_before_discarding(self, self.document.dirty, "The leaf", self.save)

    def _update_title(self, *_args: object) -> None:
        doc = self.document
        show_document_title(
            self, doc.path, doc.read_only, doc.dirty, untitled="untitled", app="LeafStudio"
        )

    # -- events ------------------------------------------------------------------------------
    def dragEnterEvent(self, event: QDragEnterEvent) -> None:
        """Accept local files dragged over the window."""
        if event.mimeData().hasUrls() and any(u.isLocalFile() for u in event.mimeData().urls()):
            event.acceptProposedAction()

    def dropEvent(self, event: QDropEvent) -> None:
        """Open the first dropped file (a scan or a leaf model)."""
        files = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if files:
            event.acceptProposedAction()
            self.open_path(Path(files[0]))

    def close_without_asking(self) -> bool:
        """Close even with unsaved changes (the session is ending: nobody can answer)."""
        self._closing_unasked = True
        return self.close()

    def closeEvent(self, event: QCloseEvent) -> None:
        """Ask about unsaved changes (the plant's first), remember the layout, stop the worker."""
        unasked = getattr(self, "_closing_unasked", False)
        if not self.plant_mode.close_window(ask=not unasked):
            event.ignore()
            return
        if not unasked and not self.maybe_discard():
            event.ignore()
            return
        self.save_layout()
        self.clock.pause()
        self.scan_panel.cancel_pending()
        self.builder.wait()
        self.exporter.wait()
        event.accept()
