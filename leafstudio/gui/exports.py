"""The main window's exports: glTF (here), and rendered stills and clips (in the worker process).

:class:`Exports` holds the export dialogs and what they run; the window owns one and keeps
thin methods of the same names (``export_to``, ``export_still_to``, ``export_clip_to``). The
progress of a rendered export is shown with the window's progress bar (the two callables it
is given) and reported through :attr:`Exports.runner`'s signals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from PySide6.QtCore import QObject
from PySide6.QtWidgets import (
    QCheckBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFileDialog,
    QMainWindow,
    QMessageBox,
    QSpinBox,
    QWidget,
)

from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.tasks import clip_task, still_task
from leafstudio.gui.uifile import child, load_ui
from leafstudio.gui.view3d import LeafView3D
from leafstudio.gui.worker import TaskRunner
from leafstudio.io import export_gltf
from leafstudio.motion import loop_frame_times
from leafstudio.render_cli import living_options

__all__ = [
    "CLIP_SIZE",
    "EXPORT_MESSAGE_MS",
    "STILL_SIZE",
    "ExportOptions",
    "Exports",
]

#: Pixels (width, height) a still is rendered at unless asked otherwise.
STILL_SIZE = (1920, 1080)
#: Pixels (width, height) a clip is rendered at unless asked otherwise.
CLIP_SIZE = (1280, 720)
#: Milliseconds the status bar says an export was written.
EXPORT_MESSAGE_MS = 5000
#: Supersampling factor of rendered exports.
_SUPERSAMPLE = 4


@dataclass(frozen=True)
class ExportOptions:
    """What the export dialog asked for: pixels ``(width, height)``, length, rate, loop."""

    size: tuple[int, int]
    seconds: float
    fps: float
    loop: bool


def _whole_frames(seconds: float, fps: float) -> bool:
    """Whether ``seconds * fps`` is a whole number of frames (as a loop needs)."""
    try:
        loop_frame_times(seconds, fps)
    except ValueError:
        return False
    return True


class Exports(QObject):
    """The export dialogs and the exports they start, for one window.

    Parameters
    ----------
    window : QMainWindow
        The dialogs' parent; its status bar tells the user an export was written.
    document, view3d, clock
        What is exported: the composed leaf, the view's camera, the animation time.
    show_progress, hide_progress : callable
        Show the window's progress bar with a text, and hide it.
    """

    def __init__(
        self,
        window: QMainWindow,
        document: LeafDocument,
        view3d: LeafView3D,
        clock: AnimationClock,
        show_progress: Callable[[str], None],
        hide_progress: Callable[[], None],
    ) -> None:
        super().__init__(window)
        self._window = window
        self._document = document
        self._view3d = view3d
        self._clock = clock
        self._show_progress = show_progress
        self._hide_progress = hide_progress
        #: Runs stills and clips in the worker process; its signals report each export.
        self.runner = TaskRunner(parent=window)
        self.runner.started.connect(self._on_started)
        self.runner.finished.connect(self._on_exported)
        self.runner.failed.connect(self._on_failed)

    # -- exports -----------------------------------------------------------------------------
    def export_to(
        self, path: Path, seconds: float = 10.0, fps: float = 30.0, loop: bool = False
    ) -> bool:
        """Export the leaf with its motion baked as keyframes (binary glTF), here and now.

        The file holds what the view shows: the blade's bending as morph targets and the
        leaf's wind (:func:`~leafstudio.render_cli.living_options`, as ``leafstudio export``
        does); with `loop`, a seamless loop of `seconds` (``seconds * fps`` whole frames).
        Returns False (after telling the user why, for a failed write) when nothing was
        written.
        """
        model = self._document.compose()
        if model is None:
            return False
        try:
            export_gltf(model, path, **living_options(model, seconds=seconds, fps=fps, loop=loop))
        except (OSError, ValueError) as error:
            QMessageBox.warning(self._window, "LeafStudio", f"Could not export {path}:\n\n{error}")
            return False
        self._window.statusBar().showMessage(f"Exported {Path(path).name}", EXPORT_MESSAGE_MS)
        return True

    def export_still_to(self, path: Path, size: tuple[int, int] = STILL_SIZE) -> bool:
        """Render the leaf as the view shows it now (time, camera) to a PNG, in the worker.

        Returns False when there is no leaf; the result arrives through :attr:`runner`.
        """
        model = self._document.compose()
        if model is None:
            return False
        camera = self._view3d.export_camera(size)
        time_s = self._clock.time_s
        self.runner.run(
            str(path), still_task, model, Path(path), time_s, size, camera, _SUPERSAMPLE
        )
        return True

    def export_clip_to(
        self,
        path: Path,
        seconds: float = 10.0,
        fps: float = 30.0,
        size: tuple[int, int] = CLIP_SIZE,
        loop: bool = False,
    ) -> bool:
        """Render `seconds` of the motion from t = 0 to an MP4 or GIF, in the worker.

        As the view shows it (the blade bending, the leaf's wind); with `loop`, a seamless
        loop of `seconds` (``seconds * fps`` whole frames). Returns False when there is no
        leaf, or (with a message) when `loop` is asked of a length that is not whole frames;
        the result arrives through :attr:`runner`.
        """
        model = self._document.compose()
        if model is None:
            return False
        if loop and not _whole_frames(seconds, fps):
            QMessageBox.warning(
                self._window,
                "LeafStudio",
                f"Could not export {path}:\n\na loop of {seconds:g} s at {fps:g} fps is not a "
                "whole number of frames",
            )
            return False
        camera = self._view3d.export_camera(size)
        self.runner.run(
            str(path), clip_task, model, Path(path), seconds, fps, size, camera, _SUPERSAMPLE, loop
        )
        return True

    # -- dialogs -----------------------------------------------------------------------------
    def gltf_dialog(self) -> None:
        """Ask for a ``.glb`` file, the animation's length, frame rate and loop; export."""
        name, _ = QFileDialog.getSaveFileName(
            self._window, "Export glTF", "", "glTF binary (*.glb)"
        )
        if not name:
            return
        options = self._options("Export glTF", kind="gltf")
        if options is not None:
            path = Path(name) if Path(name).suffix else Path(name).with_suffix(".glb")
            self.export_to(path, options.seconds, options.fps, options.loop)

    def still_dialog(self) -> None:
        """Ask for a PNG file and the image size, and render a still to it."""
        name, _ = QFileDialog.getSaveFileName(self._window, "Export still", "", "PNG image (*.png)")
        if not name:
            return
        options = self._options("Export still", kind="still")
        if options is not None:
            path = Path(name) if Path(name).suffix else Path(name).with_suffix(".png")
            self.export_still_to(path, options.size)

    def clip_dialog(self) -> None:
        """Ask for an MP4 or GIF file, the size, length and frame rate, and render a clip."""
        name, chosen = QFileDialog.getSaveFileName(
            self._window, "Export video clip", "", "MP4 video (*.mp4);;GIF animation (*.gif)"
        )
        if not name:
            return
        options = self._options("Export video clip", kind="clip")
        if options is not None:
            path = Path(name)
            if path.suffix.lower() not in (".mp4", ".gif"):
                path = path.with_suffix(".gif" if "gif" in chosen.lower() else ".mp4")
            self.export_clip_to(path, options.seconds, options.fps, options.size, options.loop)

    def _options(self, title: str, kind: str) -> ExportOptions | None:
        """What ``ui/export_dialog.ui`` says for a ``"still"``, ``"clip"`` or ``"gltf"``.

        None if cancelled. A loop's length is rounded to whole frames (at least two).
        """
        dialog = load_ui("export_dialog.ui", self._window)
        if not isinstance(dialog, QDialog):
            raise OSError("export_dialog.ui: the top-level widget must be a QDialog")
        dialog.setWindowTitle(title)
        spins = {n: child(dialog, QSpinBox, n) for n in ("spin_width", "spin_height")}
        floats = {n: child(dialog, QDoubleSpinBox, n) for n in ("spin_seconds", "spin_fps")}
        check_loop = child(dialog, QCheckBox, "check_loop")
        hidden = {
            "still": ("spin_seconds", "spin_fps", "label_seconds", "label_fps"),
            "clip": (),
            "gltf": ("spin_width", "spin_height", "label_width", "label_height"),
        }[kind]
        if kind == "still":
            hidden += ("check_loop", "label_loop")
        if kind == "clip":
            spins["spin_width"].setValue(CLIP_SIZE[0])
            spins["spin_height"].setValue(CLIP_SIZE[1])
        for name in hidden:
            child(dialog, QWidget, name).hide()
        buttons = child(dialog, QDialogButtonBox, "buttons")
        buttons.accepted.connect(dialog.accept)
        buttons.rejected.connect(dialog.reject)
        if dialog.exec() != QDialog.DialogCode.Accepted:
            return None
        seconds, fps = floats["spin_seconds"].value(), floats["spin_fps"].value()
        loop = kind != "still" and check_loop.isChecked()
        if loop:
            seconds = max(2, round(seconds * fps)) / fps
        return ExportOptions(
            (spins["spin_width"].value(), spins["spin_height"].value()), seconds, fps, loop
        )

    # -- worker -> window --------------------------------------------------------------------
    def _on_started(self, path: str) -> None:
        self._show_progress(f"Exporting {Path(path).name}…")

    def _on_exported(self, _result: object, path: str) -> None:
        self._hide_progress()
        self._window.statusBar().showMessage(f"Exported {Path(path).name}", EXPORT_MESSAGE_MS)

    def _on_failed(self, path: str, message: str) -> None:
        self._hide_progress()
        QMessageBox.warning(self._window, "LeafStudio", f"Could not export {path}:\n\n{message}")
