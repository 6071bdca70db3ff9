"""Edit the blade's outer outline by hand: the **Edit outline** tool of the scan panel.

The outline being edited is the leaf's corrections' ``outline_px`` when the user has edited
it already, else the digitized leaf's ``landmarks.polygon_px`` (scan pixels ``(row, col)``).
Its vertices are drawn as handles while the tool is active:

* a press within :data:`VERTEX_GRAB_VIEW_PX` screen pixels of a vertex selects it, and a
  drag moves it (released: "Move outline vertex");
* Ctrl+click on an edge (within :data:`EDGE_GRAB_VIEW_PX` of it), or a double-click there,
  inserts a vertex at that point; with Ctrl held the new vertex follows the drag until the
  release ("Insert outline vertex");
* Shift+click on a vertex, or Delete (Backspace) with a vertex selected, deletes it
  ("Delete outline vertex"); an outline keeps at least :data:`MIN_VERTICES` vertices.

An edit whose outline would cross itself, enclose no area, or put a vertex on its neighbour
is refused with a message (:func:`outline_problem`), before anything reaches the document:
the leaf and the undo history stay as they are. The digitizer refuses such an outline too
(``ValueError: the edited outline crosses itself ...``, shown by the main window as a failed
build that keeps the previous leaf).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pyqtgraph as pg
import shapely
from numpy.typing import ArrayLike, NDArray
from PySide6.QtCore import QObject, QPoint, QPointF, Qt

from leafstudio.gui.document import LeafDocument
from leafstudio.model.corrections import Corrections

__all__ = [
    "EDGE_GRAB_VIEW_PX",
    "MIN_EDGE_PX",
    "MIN_VERTICES",
    "OUTLINE_UNDO_TEXT",
    "VERTEX_GRAB_VIEW_PX",
    "OutlineEditor",
    "deleted_vertex",
    "inserted_vertex",
    "moved_vertex",
    "nearest_edge",
    "nearest_vertex",
    "outline_problem",
    "with_outline",
]

#: The undo step each outline edit makes.
OUTLINE_UNDO_TEXT = {
    "move": "Move outline vertex",
    "insert": "Insert outline vertex",
    "delete": "Delete outline vertex",
}
#: A press this close to a vertex (viewport pixels) grabs it.
VERTEX_GRAB_VIEW_PX = 8.0
#: A Ctrl+click or double-click this close to an edge (viewport pixels) inserts a vertex.
EDGE_GRAB_VIEW_PX = 8.0
#: The fewest vertices an outline keeps.
MIN_VERTICES = 3
#: An edited vertex closer than this to a neighbour (scan pixels) is refused.
MIN_EDGE_PX = 0.5

_HANDLE_BRUSH = "#00bfff"
_SELECTED_BRUSH = "#ffff00"
_DRAFT_PEN = "#00bfff"
_BAD_PEN = "#ff3030"

Result = tuple[Corrections, str]


def _points(polygon: ArrayLike) -> NDArray[np.float64]:
    return np.asarray(polygon, dtype=np.float64).reshape(-1, 2)


def moved_vertex(
    polygon_px: ArrayLike, index: int, point_px: tuple[float, float]
) -> NDArray[np.float64]:
    """A copy of `polygon_px` (``(N, 2)``) with vertex `index` at `point_px`."""
    out = _points(polygon_px).copy()
    out[index] = point_px
    return out


def inserted_vertex(
    polygon_px: ArrayLike, edge: int, point_px: tuple[float, float]
) -> NDArray[np.float64]:
    """A copy of `polygon_px` with `point_px` inserted on edge `edge` (vertex edge -> edge+1).

    The new vertex is at index ``edge + 1``; the last edge (``N - 1``) closes the ring and
    its new vertex goes last.
    """
    points = _points(polygon_px)
    return np.insert(points, edge + 1, np.asarray(point_px, dtype=np.float64), axis=0)


def deleted_vertex(polygon_px: ArrayLike, index: int) -> NDArray[np.float64]:
    """A copy of `polygon_px` without vertex `index`.

    Raises
    ------
    ValueError
        When the outline has :data:`MIN_VERTICES` vertices or fewer (it would be no polygon).
    """
    points = _points(polygon_px)
    if len(points) <= MIN_VERTICES:
        raise ValueError(f"an outline keeps at least {MIN_VERTICES} vertices")
    return np.delete(points, index, axis=0)


def outline_problem(polygon_px: ArrayLike, changed: int | None = None) -> str | None:
    """Why `polygon_px` can't be the blade's outline, or None when it can.

    Parameters
    ----------
    polygon_px : array_like, shape (N, 2)
        The outline, ``(row, col)``, no repeated closing point.
    changed : int, optional
        The vertex just moved or inserted: refused when it lies within :data:`MIN_EDGE_PX`
        of a neighbour (the other vertices are left as the digitizer or the user made them).

    Returns
    -------
    str or None
        A sentence for the user (the outline would cross itself, enclose no area, or have
        fewer than :data:`MIN_VERTICES` vertices, or two vertices in one place).
    """
    points = _points(polygon_px)
    if len(points) < MIN_VERTICES:
        return f"an outline keeps at least {MIN_VERTICES} vertices"
    if changed is not None:
        n = len(points)
        for other in ((changed - 1) % n, (changed + 1) % n):
            if math.dist(points[changed], points[other]) < MIN_EDGE_PX:
                return "that puts the vertex on its neighbour (Shift+click deletes a vertex)"
    polygon = shapely.Polygon(points)
    if not polygon.is_valid:
        return "that would make the outline cross itself"
    if polygon.area <= 0:
        return "that outline encloses no area"
    return None


def nearest_vertex(
    points_view: NDArray[np.float64], where: tuple[float, float], grab_view_px: float
) -> int | None:
    """The index of the point of `points_view` ``(N, 2)`` nearest `where`, within the grab."""
    if not len(points_view):
        return None
    distance = np.hypot(points_view[:, 0] - where[0], points_view[:, 1] - where[1])
    best = int(np.argmin(distance))
    return best if distance[best] <= grab_view_px else None


def nearest_edge(
    points_view: NDArray[np.float64], where: tuple[float, float], grab_view_px: float
) -> int | None:
    """The edge (``i`` joins point ``i`` to ``i + 1``, closing) nearest `where`, within the grab.

    `points_view` are the vertices in the same (screen) coordinates as `where`.
    """
    n = len(points_view)
    if n < 2:
        return None
    start = points_view
    step = np.roll(points_view, -1, axis=0) - start
    offset = np.asarray(where, dtype=np.float64) - start
    length2 = np.einsum("ij,ij->i", step, step)
    t = np.clip(np.einsum("ij,ij->i", offset, step) / np.where(length2 > 0, length2, 1.0), 0, 1)
    foot = start + t[:, None] * step
    distance = np.hypot(*(foot - np.asarray(where, dtype=np.float64)).T)
    best = int(np.argmin(distance))
    return best if distance[best] <= grab_view_px else None


def with_outline(
    base: Corrections | None, scan_size_px: tuple[int, int], outline_px: NDArray[np.float64]
) -> Corrections:
    """`base` (None: none yet, on a scan of `scan_size_px`) with `outline_px` as the outline."""
    start = Corrections(scan_size_px) if base is None else base
    return Corrections(
        start.scan_size_px,
        dict(start.landmarks_px),
        start.strokes,
        start.exclusions_px,
        outline_px,
    )


class OutlineEditor(QObject):
    """The vertex handles and the gestures of the Edit outline tool on a scan plot.

    The owner (:class:`~leafstudio.gui.correct_tools.CorrectionTools`) routes the left
    button's events here while the tool is active, and announces the corrections each
    finished edit returns.

    Parameters
    ----------
    plot : pyqtgraph.PlotWidget
        The scan's plot (view coordinates: x = column, y = row, scan pixels).
    document : LeafDocument
        Read for the outline (its settings' corrections, else its leaf); never changed here.
    say : callable
        Shows a sentence to the user (the tool's help line).
    parent : QObject, optional
        Qt parent.
    """

    def __init__(
        self,
        plot: pg.PlotWidget,
        document: LeafDocument,
        say: Callable[[str], None],
        parent: QObject | None = None,
    ) -> None:
        super().__init__(parent)
        self._plot = plot
        self._document = document
        self._say = say
        self._shown = False
        #: The shown scan's full size (rows, cols), set by the owner; None: no scan.
        self.scan_size_px: tuple[int, int] | None = None
        self._moved = False
        #: The selected vertex (Delete deletes it), an index into :meth:`outline_px`.
        self.selected: int | None = None
        self._draft: NDArray[np.float64] | None = None
        self._drag_index: int | None = None
        self._kind = ""
        self.handles = pg.ScatterPlotItem(size=9, symbol="s", pen=pg.mkPen("k", width=1))
        self.draft_item = pg.PlotCurveItem()
        for z, item in ((27, self.handles), (26, self.draft_item)):
            item.setZValue(z)
            item.hide()
            plot.addItem(item, ignoreBounds=True)
        document.leaf_changed.connect(self.refresh)
        document.settings_changed.connect(self.refresh)

    # -- state -------------------------------------------------------------------------------
    def outline_px(self) -> NDArray[np.float64] | None:
        """The outline edited: the corrections' edited one, else the leaf's polygon (or None)."""
        corrections = self._document.settings.corrections
        if corrections is not None and corrections.outline_px is not None:
            return _points(corrections.outline_px)
        leaf = self._document.leaf
        return None if leaf is None else _points(leaf.landmarks.polygon_px)

    @property
    def dragging(self) -> bool:
        """True while a vertex is being dragged (moved, or inserted with Ctrl)."""
        return self._drag_index is not None

    def show(self, on: bool) -> None:
        """Show the handles (the tool became active) or hide them and drop any drag."""
        self._shown = on
        self.selected = None
        self.cancel()
        self.refresh()

    def cancel(self) -> None:
        """Drop the drag under way (nothing changes)."""
        self._draft = None
        self._drag_index = None
        self._kind = ""
        self._moved = False
        self.draft_item.setData([], [])
        self.draft_item.hide()

    def refresh(self) -> None:
        """Draw the handles of :meth:`outline_px` (hidden while the tool is not active)."""
        outline = self._draft if self._draft is not None else self.outline_px()
        if not self._shown or outline is None:
            self.handles.setData([])
            self.handles.hide()
            return
        if self.selected is not None and self.selected >= len(outline):
            self.selected = None
        brushes = [
            pg.mkBrush(_SELECTED_BRUSH if i == self.selected else _HANDLE_BRUSH)
            for i in range(len(outline))
        ]
        self.handles.setData(x=outline[:, 1], y=outline[:, 0], brush=brushes)
        self.handles.show()

    # -- gestures ----------------------------------------------------------------------------
    def press(
        self, where: QPoint, modifiers: Qt.KeyboardModifier, point_px: tuple[float, float]
    ) -> tuple[bool, Result | None]:
        """A left press at viewport `where` (scan point `point_px`) with `modifiers`.

        Returns whether the press was taken (False: let the plot pan, as for Shift+drag away
        from a vertex) and the corrections of an edit it finished (a Shift+click deletion).
        """
        outline = self.outline_px()
        if outline is None:
            return True, None
        view = self._view_points(outline)
        spot = (float(where.x()), float(where.y()))
        vertex = nearest_vertex(view, spot, VERTEX_GRAB_VIEW_PX)
        if modifiers & Qt.KeyboardModifier.ShiftModifier:
            if vertex is None:
                return False, None  # Shift+drag pans
            return True, self._delete(outline, vertex)
        if modifiers & Qt.KeyboardModifier.ControlModifier:
            edge = nearest_edge(view, spot, EDGE_GRAB_VIEW_PX)
            if edge is None:
                self._say("Edit outline: Ctrl+click on the outline (between two vertices).")
                return True, None
            self._draft = inserted_vertex(outline, edge, point_px)
            self._drag_index, self._kind = edge + 1, "insert"
            self.selected = edge + 1
        elif vertex is None:
            self._say(
                "Edit outline: press on a vertex to drag it; Ctrl+click or double-click on "
                "the outline inserts one."
            )
            return True, None
        else:
            self._draft = outline.copy()
            self._drag_index, self._kind = vertex, "move"
            self.selected = vertex
        self._draw_draft()
        return True, None

    def move(self, point_px: tuple[float, float]) -> None:
        """The drag under way reached `point_px`: the vertex follows it."""
        if self._draft is None or self._drag_index is None:
            return
        self._moved = True
        self._draft[self._drag_index] = point_px
        self._draw_draft()

    def release(self, point_px: tuple[float, float]) -> Result | None:
        """The drag ended at `point_px` (kept on the scan): the edit's corrections.

        None when nothing changed: a click on a vertex only selects it.
        """
        draft, index, kind, moved = self._draft, self._drag_index, self._kind, self._moved
        self.cancel()
        size = self.scan_size_px
        if draft is None or index is None or size is None:
            return None
        if kind == "move" and not moved:
            self.refresh()  # a click: the vertex is selected, nothing moved
            return None
        row = min(max(point_px[0], 0.0), size[0] - 1.0)
        col = min(max(point_px[1], 0.0), size[1] - 1.0)
        draft[index] = (row, col)
        return self._result(draft, kind, index)

    def insert_at(self, where: QPoint, point_px: tuple[float, float]) -> Result | None:
        """A double-click at viewport `where`: a vertex inserted on the edge there."""
        outline = self.outline_px()
        if outline is None:
            return None
        view = self._view_points(outline)
        spot = (float(where.x()), float(where.y()))
        if nearest_vertex(view, spot, VERTEX_GRAB_VIEW_PX) is not None:
            return None  # on a vertex: it is only selected
        edge = nearest_edge(view, spot, EDGE_GRAB_VIEW_PX)
        if edge is None:
            return None
        self.selected = edge + 1
        return self._result(inserted_vertex(outline, edge, point_px), "insert", edge + 1)

    def delete_selected(self) -> Result | None:
        """Delete the selected vertex (the Delete key); None when none is selected."""
        outline = self.outline_px()
        if outline is None or self.selected is None or self.selected >= len(outline):
            self._say("Edit outline: click a vertex to select it, then Delete deletes it.")
            return None
        return self._delete(outline, self.selected)

    # -- internals ---------------------------------------------------------------------------
    def _delete(self, outline: NDArray[np.float64], index: int) -> Result | None:
        if len(outline) <= MIN_VERTICES:
            self._say(f"Edit outline: an outline keeps at least {MIN_VERTICES} vertices.")
            return None
        self.selected = None
        return self._result(deleted_vertex(outline, index), "delete", None)

    def _result(
        self, outline: NDArray[np.float64], kind: str, changed: int | None
    ) -> Result | None:
        problem = outline_problem(outline, changed)
        if problem is not None:
            self._say(f"Edit outline: {problem}; the outline was not changed.")
            self.refresh()
            return None
        size = self.scan_size_px
        if size is None:
            return None
        base = self._document.settings.corrections
        return with_outline(base, size, outline), OUTLINE_UNDO_TEXT[kind]

    def _view_points(self, outline: NDArray[np.float64]) -> NDArray[np.float64]:
        """The outline's vertices in viewport pixels (x, y)."""
        box = self._plot.getViewBox()
        out = np.empty((len(outline), 2), dtype=np.float64)
        for i, (row, col) in enumerate(outline):
            spot = QPointF(self._plot.mapFromScene(box.mapViewToScene(QPointF(col, row))))
            out[i] = (spot.x(), spot.y())
        return out

    def _draw_draft(self) -> None:
        if self._draft is None:
            return
        ring = np.vstack([self._draft, self._draft[:1]])
        bad = outline_problem(self._draft, self._drag_index) is not None
        colour = _BAD_PEN if bad else _DRAFT_PEN
        self.draft_item.setPen(pg.mkPen(colour, width=2, style=Qt.PenStyle.DashLine))
        self.draft_item.setData(ring[:, 1], ring[:, 0])
        self.draft_item.show()
        self.refresh()
