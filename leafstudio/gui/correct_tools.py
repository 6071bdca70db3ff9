"""Correct what the digitizer found, by hand, on the scan panel's plot.

:class:`CorrectionTools` is a small tool bar and the mouse handling behind it:

* the brushes **Not leaf** and **Leaf**: a drag paints along the path with a round brush of
  the radius set beside them (scan pixels); on release the painted area becomes one
  :class:`~leafstudio.model.corrections.Stroke`
  (:func:`~leafstudio.digitize.corrections.stroke_polygon`);
* **Exclude**: a dragged rectangle becomes one exclusion region (never leaf);
* **Move markers**: a press within :data:`MARKER_GRAB_VIEW_PX` screen pixels of the tip,
  junction or base marker drags it; on release it is a moved landmark
  (``Corrections.landmarks_px``);
* **Edit outline**: the outline's vertices are handles: drag one to move it, Ctrl+click (or
  double-click) on an edge to insert one, Shift+click (or Delete) to delete one; the result
  is the edited outline (``Corrections.outline_px``; :mod:`leafstudio.gui.outline_tool`).

Each finished gesture is announced by :attr:`CorrectionTools.corrected` with every
correction of the leaf so far plus the new one (a new
:class:`~leafstudio.model.corrections.Corrections`) and the name of its undo step
(:data:`UNDO_TEXT`); the scan panel makes that the document's digitize settings (one undo
step that digitizes the scan again). Points are full-resolution scan pixels ``(row, col)``,
mapped through the plot's view transform whatever the reduction the scan is shown at. While
a tool is active the left button belongs to it (Shift+drag still pans, the wheel zooms, the
right button zooms), a help line is shown over the plot, and Esc leaves the tool.
"""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from numpy.typing import NDArray
from PySide6.QtCore import QEvent, QObject, QPoint, QPointF, Qt, Signal
from PySide6.QtGui import QAction, QActionGroup, QKeyEvent, QKeySequence, QMouseEvent, QShortcut
from PySide6.QtWidgets import QDoubleSpinBox, QLabel, QToolBar

from leafstudio.digitize.corrections import stroke_polygon
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.outline_tool import OutlineEditor
from leafstudio.model.corrections import LANDMARK_NAMES, Corrections, Stroke

__all__ = [
    "BRUSH_FRACTION",
    "MARKER_GRAB_VIEW_PX",
    "MAX_BRUSH_PX",
    "MIN_RECTANGLE_PX",
    "TOOLS",
    "UNDO_TEXT",
    "CorrectionTools",
    "default_radius_px",
    "rectangle_px",
    "with_exclusion",
    "with_landmark",
    "with_stroke",
]

#: The tools, by name: the two brushes, the exclusion rectangle, the marker drags and the
#: outline editor.
TOOLS = ("not_leaf", "leaf", "exclude", "move", "outline")
#: The undo step each correction makes, by tool (brushes, exclusion) or by moved landmark
#: (the outline's: :data:`leafstudio.gui.outline_tool.OUTLINE_UNDO_TEXT`).
UNDO_TEXT = {
    "not_leaf": "Erase (not leaf)",
    "leaf": "Paint leaf",
    "exclude": "Exclude region",
    "tip": "Move tip",
    "junction": "Move junction",
    "base": "Move base",
}
#: The brush radius a scan starts with, as a fraction of its longer side.
BRUSH_FRACTION = 0.01
#: Largest brush radius, scan pixels.
MAX_BRUSH_PX = 5000.0
#: A press this close to a marker (viewport pixels) grabs it.
MARKER_GRAB_VIEW_PX = 10.0
#: A rectangle narrower than this (scan pixels) either way excludes nothing.
MIN_RECTANGLE_PX = 1.0

_KEYS = "Shift+drag pans, the wheel zooms; Esc leaves the tool."
_HELP = {
    "not_leaf": "Not leaf: drag over what is not leaf (tape, a label, a shadow, a touching "
    "object) to take it out. ",
    "leaf": "Leaf: drag over leaf the digitizer missed (a pale patch, a torn margin) to add it. ",
    "exclude": "Exclude: drag a rectangle over a region that is never leaf (a colour card, a "
    "ruler, a label). ",
    "move": "Move markers: drag the tip (green), junction (magenta) or base (orange) marker "
    "to where it belongs. ",
    "outline": "Edit outline: drag a vertex to move it; Ctrl+click (or double-click) on the "
    "outline inserts a vertex; Shift+click a vertex (or select it and press Delete) deletes "
    "it. ",
}
_LABELS = {
    "not_leaf": ("Not leaf", "Brush: paint what is not leaf, to take it out of the leaf"),
    "leaf": ("Leaf", "Brush: paint leaf the digitizer missed, to add it"),
    "exclude": ("Exclude", "Drag a rectangle that is never leaf (a colour card, a ruler)"),
    "move": ("Move markers", "Drag the tip, junction or base marker (press on it)"),
    "outline": (
        "Edit outline",
        "Edit the outline's vertices: drag one to move it; Ctrl+click or double-click on an "
        "edge inserts one; Shift+click (or Delete on the selected one) deletes one",
    ),
}
_STROKE_PENS = {"not_leaf": "#ff3030", "leaf": "#30ff60"}


def default_radius_px(scan_size_px: tuple[int, int]) -> float:
    """The brush radius a scan of `scan_size_px` (rows, cols) starts with (>= 1 px)."""
    return float(max(1, round(BRUSH_FRACTION * max(scan_size_px))))


def rectangle_px(
    corner_px: tuple[float, float], other_px: tuple[float, float]
) -> NDArray[np.float64]:
    """The ``(4, 2)`` ``(row, col)`` polygon of the axis-aligned rectangle of two corners."""
    (r0, c0), (r1, c1) = corner_px, other_px
    return np.array([(r0, c0), (r0, c1), (r1, c1), (r1, c0)], dtype=np.float64)


def _start(base: Corrections | None, scan_size_px: tuple[int, int]) -> Corrections:
    """`base`, or no corrections yet on a scan of `scan_size_px` (when `base` is None)."""
    return Corrections(scan_size_px) if base is None else base


def with_stroke(
    base: Corrections | None, scan_size_px: tuple[int, int], stroke: Stroke
) -> Corrections:
    """`base` (None: none yet, on a scan of `scan_size_px`) with `stroke` painted last."""
    start = _start(base, scan_size_px)
    return Corrections(
        start.scan_size_px,
        dict(start.landmarks_px),
        (*start.strokes, stroke),
        start.exclusions_px,
        start.outline_px,
    )


def with_exclusion(
    base: Corrections | None, scan_size_px: tuple[int, int], polygon_px: NDArray[np.float64]
) -> Corrections:
    """`base` (None: none yet, on a scan of `scan_size_px`) with one more excluded region."""
    start = _start(base, scan_size_px)
    return Corrections(
        start.scan_size_px,
        dict(start.landmarks_px),
        start.strokes,
        (*start.exclusions_px, polygon_px),
        start.outline_px,
    )


def with_landmark(
    base: Corrections | None,
    scan_size_px: tuple[int, int],
    name: str,
    point_px: tuple[float, float],
) -> Corrections:
    """`base` (None: none yet, on a scan of `scan_size_px`) with landmark `name` at `point_px`."""
    start = _start(base, scan_size_px)
    return Corrections(
        start.scan_size_px,
        {**start.landmarks_px, name: point_px},
        start.strokes,
        start.exclusions_px,
        start.outline_px,
    )


class CorrectionTools(QObject):
    """The correction tools of a scan plot: a tool bar, the mouse gestures, their drawing.

    Parameters
    ----------
    plot : pyqtgraph.PlotWidget
        The scan's plot; its view coordinates are scan pixels (x = column, y = row).
    document : LeafDocument
        Read for the corrections made so far (its settings') and the markers (its leaf's
        landmarks); never changed here.
    parent : QObject, optional
        Qt parent.

    Signals
    -------
    corrected(object, str)
        The leaf's corrections with the new one added (a Corrections), and the undo text.
    started()
        A tool became active (other click modes of the plot should end).
    message(str, int)
        What happened, for a status bar, and for how many milliseconds (0: until the next).
    """

    corrected = Signal(object, str)
    started = Signal()
    message = Signal(str, int)

    def __init__(
        self, plot: pg.PlotWidget, document: LeafDocument, parent: QObject | None = None
    ) -> None:
        super().__init__(parent)
        self._plot = plot
        self._document = document
        self._scan_size_px: tuple[int, int] | None = None
        self._path_px: list[tuple[float, float]] = []
        self._anchor_px: tuple[float, float] | None = None
        self._marker: str | None = None
        self._dragging = False
        self.bar = QToolBar("Correct")
        self.bar.setObjectName("toolbar_correct")
        self.group = QActionGroup(self)
        self.group.setExclusionPolicy(QActionGroup.ExclusionPolicy.ExclusiveOptional)
        self.actions: dict[str, QAction] = {}
        for tool in TOOLS:
            self.actions[tool] = self._make_action(tool)
            if tool == "exclude":  # the brush radius goes with the brushes
                self.bar.addWidget(QLabel(" radius "))
                self.spin_radius = self._make_spin()
                self.bar.addWidget(self.spin_radius)
        self.help = QLabel(plot)
        self.help.setObjectName("correct_help")
        self.help.setWordWrap(True)
        self.help.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)  # the plot's
        self.help.setStyleSheet(
            "QLabel { background: rgba(0, 0, 0, 170); color: #ffffff; padding: 3px; }"
        )
        self.help.hide()
        self.stroke_item = pg.PlotCurveItem(fillOutline=True)
        self.rectangle_item = pg.PlotCurveItem(
            pen=pg.mkPen("#ffa500", width=2, style=Qt.PenStyle.DashLine),
            brush=pg.mkBrush(255, 165, 0, 50),
            fillOutline=True,
        )
        self.marker_item = pg.ScatterPlotItem(size=14, pen=pg.mkPen("w", width=2))
        for item in (self.stroke_item, self.rectangle_item, self.marker_item):
            item.setZValue(25)
            item.hide()
            plot.addItem(item, ignoreBounds=True)
        #: The Edit outline tool's handles and gestures.
        self.outline = OutlineEditor(plot, document, self._say, self)
        self._escape = QShortcut(QKeySequence(Qt.Key.Key_Escape), plot)
        self._escape.setContext(Qt.ShortcutContext.WindowShortcut)
        self._escape.setEnabled(False)
        self._escape.activated.connect(self.leave)
        plot.viewport().installEventFilter(self)
        plot.installEventFilter(self)  # Esc with the focus on the plot
        self.set_scan_size(None)

    def _make_action(self, tool: str) -> QAction:
        text, tip = _LABELS[tool]
        action = QAction(text, self)
        action.setObjectName(f"action_correct_{tool}")
        action.setCheckable(True)
        gesture = "" if tool == "outline" else " Left-drag on the scan;"
        action.setToolTip(f"{tip}.{gesture} {_KEYS}")
        action.toggled.connect(lambda on, name=tool: self._on_toggled(name, on))
        self.group.addAction(action)
        self.bar.addAction(action)
        return action

    def _make_spin(self) -> QDoubleSpinBox:
        spin = QDoubleSpinBox()
        spin.setObjectName("spin_brush_radius")
        spin.setRange(1.0, MAX_BRUSH_PX)
        spin.setDecimals(1)
        spin.setSuffix(" px")
        spin.setToolTip(
            "Brush radius, in scan pixels (a new scan starts at 1 % of its longer side)"
        )
        return spin

    # -- state -------------------------------------------------------------------------------
    @property
    def tool(self) -> str | None:
        """The active tool (one of :data:`TOOLS`), or None."""
        checked = self.group.checkedAction()
        return next((t for t, a in self.actions.items() if a is checked), None)

    @property
    def active(self) -> bool:
        """True while a tool is active."""
        return self.tool is not None

    @property
    def radius_px(self) -> float:
        """The brush radius, scan pixels."""
        return float(self.spin_radius.value())

    @property
    def path_px(self) -> tuple[tuple[float, float], ...]:
        """The brush path of the drag under way, ``(row, col)`` scan pixels."""
        return tuple(self._path_px)

    def set_scan_size(self, scan_size_px: tuple[int, int] | None) -> None:
        """The shown scan's full size (rows, cols), or None when none is shown.

        A scan of another size resets the brush radius (:func:`default_radius_px`); no scan
        leaves the tool and disables the tools.
        """
        size = None if scan_size_px is None else (int(scan_size_px[0]), int(scan_size_px[1]))
        if size is None:
            self.leave()
        elif size != self._scan_size_px:
            self.spin_radius.setValue(default_radius_px(size))
        self._scan_size_px = size
        self.outline.scan_size_px = size
        for action in self.actions.values():
            action.setEnabled(size is not None)

    def start(self, tool: str) -> None:
        """Make `tool` (one of :data:`TOOLS`) the active one."""
        self.actions[tool].setChecked(True)

    def leave(self) -> None:
        """Leave the active tool, dropping a gesture under way (nothing when none is active)."""
        checked = self.group.checkedAction()
        if checked is not None:
            checked.setChecked(False)
        self._reset_drag()

    # -- events ------------------------------------------------------------------------------
    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        """The left button on the plot's viewport while a tool is active; Esc leaves it.

        With Edit outline active, Delete (or Backspace) deletes the selected vertex.
        """
        kind = event.type()
        if kind == QEvent.Type.KeyPress and isinstance(event, QKeyEvent):
            return self._key(event)
        if not self.active or not isinstance(event, QMouseEvent):
            return False
        if watched is not self._plot.viewport():
            return False
        if kind == QEvent.Type.MouseButtonPress:
            return self._press(event)
        if kind == QEvent.Type.MouseMove:
            return self._move(event)
        if kind == QEvent.Type.MouseButtonRelease:
            return self._release(event)
        if kind == QEvent.Type.MouseButtonDblClick:
            return self._double_click(event)
        return False

    def _key(self, event: QKeyEvent) -> bool:
        if self.active and event.key() == Qt.Key.Key_Escape:
            self.leave()
            return True
        if self.tool == "outline" and event.key() in (Qt.Key.Key_Delete, Qt.Key.Key_Backspace):
            self._announce(self.outline.delete_selected())
            return True
        return False

    def _double_click(self, event: QMouseEvent) -> bool:
        if event.button() != Qt.MouseButton.LeftButton:
            return False
        if self.tool == "outline" and self._scan_size_px is not None:
            where = event.position().toPoint()
            self._announce(self.outline.insert_at(where, self._scan_point(where)))
        return True

    def _announce(self, result: tuple[Corrections, str] | None) -> None:
        if result is not None:
            self.corrected.emit(*result)

    def _press_outline(self, event: QMouseEvent) -> bool:
        where = event.position().toPoint()
        taken, result = self.outline.press(where, event.modifiers(), self._scan_point(where))
        self._dragging = self.outline.dragging
        self._announce(result)
        return taken

    def _press(self, event: QMouseEvent) -> bool:
        if event.button() != Qt.MouseButton.LeftButton:
            return False
        if self.tool == "outline" and self._scan_size_px is not None:
            return self._press_outline(event)
        if event.modifiers() & Qt.KeyboardModifier.ShiftModifier:
            return False  # Shift+drag pans, as without a tool
        if self._scan_size_px is None:
            return True
        where = event.position().toPoint()
        point = self._scan_point(where)
        tool = self.tool
        if tool in _STROKE_PENS:
            self._path_px = [point]
            self._draw_stroke(tool or "")
        elif tool == "exclude":
            self._anchor_px = point
            self._draw_rectangle(point)
        else:
            self._marker = self._marker_near(where)
            if self._marker is None:
                self._say("Move markers: press on the tip, junction or base marker to drag it.")
                return True
            self._draw_marker(point)
        self._dragging = True
        return True

    def _move(self, event: QMouseEvent) -> bool:
        if not self._dragging:
            return False
        point = self._scan_point(event.position().toPoint())
        tool = self.tool or ""
        if tool in _STROKE_PENS:
            if point != self._path_px[-1]:
                self._path_px.append(point)
                self._draw_stroke(tool)
        elif tool == "exclude":
            self._draw_rectangle(point)
        elif tool == "outline":
            self.outline.move(point)
        else:
            self._draw_marker(point)
        return True

    def _release(self, event: QMouseEvent) -> bool:
        if event.button() != Qt.MouseButton.LeftButton or not self._dragging:
            return False
        point = self._scan_point(event.position().toPoint())
        tool = self.tool or ""
        if tool in _STROKE_PENS and point != self._path_px[-1]:
            self._path_px.append(point)
        result = self._finish(tool, point)
        self._reset_drag()
        self._announce(result)
        return True

    def _finish(self, tool: str, point: tuple[float, float]) -> tuple[Corrections, str] | None:
        """The corrections the gesture ending at `point` makes, and their undo text."""
        if tool == "outline":
            return self.outline.release(point)
        size = self._scan_size_px
        base = self._document.settings.corrections
        if size is None:
            return None
        if tool in _STROKE_PENS:
            polygon = stroke_polygon(self._path_px, self.radius_px)
            stroke = Stroke("leaf" if tool == "leaf" else "not_leaf", polygon)
            return with_stroke(base, size, stroke), UNDO_TEXT[tool]
        if tool == "exclude" and self._anchor_px is not None:
            (r0, c0), (r1, c1) = self._anchor_px, point
            if min(abs(r1 - r0), abs(c1 - c0)) < MIN_RECTANGLE_PX:
                self._say("Exclude: drag a rectangle, not a line or a point.")
                return None
            return with_exclusion(base, size, rectangle_px(self._anchor_px, point)), UNDO_TEXT[tool]
        if tool == "move" and self._marker is not None:
            row = min(max(point[0], 0.0), size[0] - 1.0)
            col = min(max(point[1], 0.0), size[1] - 1.0)
            moved = with_landmark(base, size, self._marker, (row, col))
            return moved, UNDO_TEXT[self._marker]
        return None

    # -- internals ---------------------------------------------------------------------------
    def _on_toggled(self, tool: str, on: bool) -> None:
        self._reset_drag()
        if tool == "outline":
            self.outline.show(on)
        if on:
            self._escape.setEnabled(True)
            self._plot.viewport().setCursor(Qt.CursorShape.CrossCursor)
            self._plot.setFocus()
            self._say(_HELP[tool] + _KEYS)
            self.started.emit()
        elif not self.active:
            self._escape.setEnabled(False)
            self._plot.viewport().unsetCursor()
            self.help.hide()

    def _say(self, text: str) -> None:
        self.help.setText(text)
        self.help.setFixedWidth(max(120, self._plot.width() - 12))
        self.help.adjustSize()
        self.help.move(6, 6)
        self.help.show()
        self.help.raise_()
        self.message.emit(text, 0)

    def _reset_drag(self) -> None:
        self._dragging = False
        self._path_px = []
        self._anchor_px = None
        self._marker = None
        for item in (self.stroke_item, self.rectangle_item):
            item.setData([], [])
            item.hide()
        self.marker_item.setData([])
        self.marker_item.hide()
        self.outline.cancel()

    def _scan_point(self, where: QPoint) -> tuple[float, float]:
        point = self._plot.getViewBox().mapSceneToView(self._plot.mapToScene(where))
        return (point.y(), point.x())

    def _viewport_point(self, point_px: tuple[float, float]) -> QPointF:
        scene = self._plot.getViewBox().mapViewToScene(QPointF(point_px[1], point_px[0]))
        return QPointF(self._plot.mapFromScene(scene))

    def _marker_near(self, where: QPoint) -> str | None:
        """The landmark whose marker is nearest `where`, within :data:`MARKER_GRAB_VIEW_PX`."""
        leaf = self._document.leaf
        if leaf is None:
            return None
        marks = leaf.landmarks
        spots = {"tip": marks.tip_px, "junction": marks.junction_px, "base": marks.base_px}
        best: tuple[float, str] | None = None
        for name in LANDMARK_NAMES:
            spot = self._viewport_point((float(spots[name][0]), float(spots[name][1])))
            distance = math.hypot(spot.x() - where.x(), spot.y() - where.y())
            if distance <= MARKER_GRAB_VIEW_PX and (best is None or distance < best[0]):
                best = (distance, name)
        return None if best is None else best[1]

    def _draw_stroke(self, tool: str) -> None:
        ring = stroke_polygon(self._path_px, self.radius_px)
        closed = np.vstack([ring, ring[:1]])
        colour = pg.mkColor(_STROKE_PENS[tool])
        self.stroke_item.setPen(pg.mkPen(colour, width=1.5))
        colour.setAlpha(70)
        self.stroke_item.setBrush(pg.mkBrush(colour))
        self.stroke_item.setData(closed[:, 1], closed[:, 0])
        self.stroke_item.show()

    def _draw_rectangle(self, point: tuple[float, float]) -> None:
        if self._anchor_px is None:
            return
        corners = rectangle_px(self._anchor_px, point)
        closed = np.vstack([corners, corners[:1]])
        self.rectangle_item.setData(closed[:, 1], closed[:, 0])
        self.rectangle_item.show()

    def _draw_marker(self, point: tuple[float, float]) -> None:
        self.marker_item.setData([{"pos": (point[1], point[0]), "brush": "#ffffff"}])
        self.marker_item.show()
