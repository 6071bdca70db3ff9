"""Set scale (as ImageJ's): two points clicked on the scan and the known distance between them.

:class:`SetScaleTool` runs the steps on the scan panel's plot: the first point, the second
(a line follows the cursor from the first and stays between the two), then a
:class:`DistanceDialog` for the distance and its unit. The scale it finds,
``px_per_cm = distance_px / distance_cm``, is announced by :attr:`SetScaleTool.scale_chosen`;
the scan panel makes it the scan's user scale (one undo step that digitizes the scan again).
Points are in full-resolution scan pixels (the plot's view coordinates), whatever the
reduction the scan is shown at. Esc, or Cancel in the dialog, cancels; every step is
explained by :attr:`SetScaleTool.message` (the window's status bar shows it).
"""

from __future__ import annotations

import math

import pyqtgraph as pg
from PySide6.QtCore import QEvent, QObject, QPointF, Qt, Signal
from PySide6.QtGui import QKeyEvent, QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QDoubleSpinBox,
    QFormLayout,
    QLabel,
    QVBoxLayout,
    QWidget,
)

__all__ = [
    "CM_PER_UNIT",
    "DONE_MESSAGE_MS",
    "MIN_POINT_DISTANCE_PX",
    "DistanceDialog",
    "SetScaleTool",
    "px_per_cm_between",
]

#: Centimetres in one of each unit the distance may be given in.
CM_PER_UNIT = {"cm": 1.0, "mm": 0.1, "inch": 2.54}
#: Two points closer than this (scan pixels) are the same point: no distance to measure.
MIN_POINT_DISTANCE_PX = 1.0
#: Milliseconds the last message (scale set, cancelled) stays in the status bar; the steps'
#: instructions stay (0) until the next step.
DONE_MESSAGE_MS = 6000

_FIRST = "Set scale: click the first point of a known distance (a ruler mark, a corner of the "
_FIRST += "reference square). Esc cancels."
_SECOND = "Set scale: click the second point, a known distance from the first. Esc cancels."
_SAME = "Set scale: the two points are the same; click a second point away from the first."
_ASK = "Set scale: type the distance between the two points, and its unit."
_ZERO = "The distance must be more than zero."


def px_per_cm_between(
    first_px: tuple[float, float], second_px: tuple[float, float], distance: float, unit: str
) -> float:
    """The scale (px/cm) that puts two scan points `distance` `unit` apart.

    Parameters
    ----------
    first_px, second_px : (row, col)
        The points, in scan pixels.
    distance : float
        How far apart they are, in `unit`.
    unit : {"cm", "mm", "inch"}
        The unit of `distance`.

    Raises
    ------
    ValueError
        With a message for the user: the points are the same (closer than
        :data:`MIN_POINT_DISTANCE_PX`), the distance is not more than zero (or not finite),
        or the unit is unknown.
    """
    if unit not in CM_PER_UNIT:
        raise ValueError(f"unit: one of {', '.join(CM_PER_UNIT)}, got {unit!r}")
    distance_px = math.dist(first_px, second_px)
    if not distance_px >= MIN_POINT_DISTANCE_PX:
        raise ValueError("The two points are the same: there is no distance between them.")
    if not (math.isfinite(distance) and distance > 0):
        raise ValueError(_ZERO)
    return distance_px / (distance * CM_PER_UNIT[unit])


class DistanceDialog(QDialog):
    """Asks how far apart the two points are: a distance and its unit.

    OK with a distance that is not more than zero is refused: the dialog stays, saying why
    (:attr:`error`). :attr:`chosen` carries the distance and unit of an accepted dialog.

    Signals
    -------
    chosen(float, str)
        The distance and its unit (one of :data:`CM_PER_UNIT`), when OK is accepted.
    """

    chosen = Signal(float, str)

    def __init__(self, distance_px: float, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("set_scale_dialog")
        self.setWindowTitle("Set scale")
        self.spin_distance = QDoubleSpinBox()
        self.spin_distance.setObjectName("spin_distance")
        self.spin_distance.setRange(0.0, 1e6)
        self.spin_distance.setDecimals(4)
        self.spin_distance.setValue(1.0)
        self.combo_unit = QComboBox()
        self.combo_unit.setObjectName("combo_unit")
        self.combo_unit.addItems(list(CM_PER_UNIT))
        self.error = QLabel()
        self.error.setObjectName("error")
        self.error.setStyleSheet("color: #c00000")
        self.error.hide()
        self.buttons = QDialogButtonBox(
            QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel
        )
        self.buttons.accepted.connect(self._on_ok)
        self.buttons.rejected.connect(self.reject)
        form = QFormLayout()
        form.addRow("Known distance:", self.spin_distance)
        form.addRow("Unit:", self.combo_unit)
        layout = QVBoxLayout(self)
        layout.addWidget(QLabel(f"The two points are {distance_px:.1f} scan pixels apart."))
        layout.addLayout(form)
        layout.addWidget(self.error)
        layout.addWidget(self.buttons)

    def _on_ok(self) -> None:
        distance = self.spin_distance.value()
        if not distance > 0:
            self.error.setText(_ZERO)
            self.error.show()
            return
        self.chosen.emit(distance, self.combo_unit.currentText())
        self.accept()


class SetScaleTool(QObject):
    """The two-point "Set scale" mode of a scan plot.

    Parameters
    ----------
    plot : pyqtgraph.PlotWidget
        The scan's plot; its view coordinates are scan pixels (x = column, y = row).
    parent : QObject, optional
        Qt parent.

    Signals
    -------
    message(str, int)
        What the user should do now, or what happened, and for how many milliseconds to show
        it (0: until the next message).
    scale_chosen(float)
        The scale the two points and the distance give, in px/cm.
    """

    message = Signal(str, int)
    scale_chosen = Signal(float)

    def __init__(self, plot: pg.PlotWidget, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._plot = plot
        self._points_px: list[tuple[float, float]] = []
        self._picking = False
        self.dialog: DistanceDialog | None = None
        #: The line between the points (while picking, from the first point to the cursor).
        self.line = pg.PlotDataItem(
            pen=pg.mkPen("#ff1493", width=2, style=Qt.PenStyle.DashLine),
            symbol="+",
            symbolSize=14,
            symbolPen=pg.mkPen("#ff1493", width=2),
        )
        self.line.setZValue(20)
        self.line.hide()
        plot.addItem(self.line, ignoreBounds=True)
        plot.scene().sigMouseClicked.connect(self._on_click)
        plot.scene().sigMouseMoved.connect(self._on_move)
        self._escape = QShortcut(QKeySequence(Qt.Key.Key_Escape), plot)
        self._escape.setContext(Qt.ShortcutContext.WindowShortcut)
        self._escape.setEnabled(False)
        self._escape.activated.connect(self.cancel)
        plot.installEventFilter(self)  # Esc with the focus on the plot, whatever the window

    @property
    def active(self) -> bool:
        """True from :meth:`start` until the scale is chosen or the mode cancelled."""
        return self._picking or self.dialog is not None

    @property
    def points_px(self) -> tuple[tuple[float, float], ...]:
        """The points clicked so far, (row, col) in scan pixels."""
        return tuple(self._points_px)

    def start(self) -> None:
        """Start over: wait for the first point (the plot takes the focus, for Esc)."""
        self._reset()
        self._picking = True
        self._escape.setEnabled(True)
        self._plot.viewport().setCursor(Qt.CursorShape.CrossCursor)
        self._plot.setFocus()
        self.message.emit(_FIRST, 0)

    def cancel(self) -> None:
        """Leave the mode without changing the scale (Esc, Cancel); nothing when inactive."""
        if not self.active:
            return
        self._reset()
        self.message.emit("Set scale cancelled; the scale is unchanged.", DONE_MESSAGE_MS)

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        """Esc pressed on the plot cancels the mode."""
        if (
            self.active
            and event.type() == QEvent.Type.KeyPress
            and isinstance(event, QKeyEvent)
            and event.key() == Qt.Key.Key_Escape
        ):
            self.cancel()
            return True
        return super().eventFilter(watched, event)

    # -- internals ---------------------------------------------------------------------------
    def _reset(self) -> None:
        self._picking = False
        self._points_px.clear()
        self._escape.setEnabled(False)
        self._plot.viewport().unsetCursor()
        self.line.setData([], [])
        self.line.hide()
        dialog, self.dialog = self.dialog, None
        if dialog is not None:
            dialog.close()
            dialog.deleteLater()

    def _scan_point(self, scene_pos: QPointF) -> tuple[float, float]:
        point = self._plot.getViewBox().mapSceneToView(scene_pos)
        return (point.y(), point.x())

    def _draw(self, points_px: list[tuple[float, float]]) -> None:
        self.line.setData([p[1] for p in points_px], [p[0] for p in points_px])
        self.line.show()

    def _on_move(self, scene_pos: QPointF) -> None:
        if self._picking and len(self._points_px) == 1:
            self._draw([self._points_px[0], self._scan_point(scene_pos)])

    def _on_click(self, event: object) -> None:
        button = getattr(event, "button", None)
        scene_pos = getattr(event, "scenePos", None)
        if not self._picking or scene_pos is None or button is None:
            return
        if button() != Qt.MouseButton.LeftButton:
            return
        point = self._scan_point(scene_pos())
        if not self._points_px:
            self._points_px.append(point)
            self._draw([point, point])
            self.message.emit(_SECOND, 0)
            return
        if math.dist(self._points_px[0], point) < MIN_POINT_DISTANCE_PX:
            self.message.emit(_SAME, 0)
            return
        self._points_px.append(point)
        self._draw(self._points_px)
        self._picking = False
        self._ask_distance(math.dist(*self._points_px))

    def _ask_distance(self, distance_px: float) -> None:
        self.dialog = DistanceDialog(distance_px, self._plot)
        self.dialog.chosen.connect(self._on_distance)
        self.dialog.rejected.connect(self.cancel)
        self.message.emit(_ASK, 0)
        self.dialog.open()

    def _on_distance(self, distance: float, unit: str) -> None:
        first, second = self._points_px
        try:
            px_per_cm = px_per_cm_between(first, second, distance, unit)
        except ValueError as error:  # the dialog refuses these already; say so all the same
            self.message.emit(f"Set scale: {error}", 0)
            return
        dialog, self.dialog = self.dialog, None  # accepted: it closes itself
        self._reset()
        if dialog is not None:
            dialog.deleteLater()
        self.message.emit(
            f"Scale set: {px_per_cm:.4g} px/cm ({distance:g} {unit} = "
            f"{math.dist(first, second):.1f} px); digitizing the scan again…",
            DONE_MESSAGE_MS,
        )
        self.scale_chosen.emit(px_per_cm)
