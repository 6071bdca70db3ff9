"""The scan panel's correction tools: brushes, exclusion rectangle, marker drags, as data.

Every gesture is real mouse events on the scan panel's viewport, at positions mapped from
scan pixels through the panel's view transform; what the tools record is checked against
that same transform (the stroke's polygon is :func:`stroke_polygon` of the mapped path), and
what the digitizer makes of it against the geometry of the gesture: a "not leaf" stroke
inside the blade takes its own area out of the tissue, give or take one pixel along its
outline; a "leaf" stroke adds the part outside the blade; an exclusion rectangle removes the
blade inside it. Each correction is one undo step that gives back the exact previous leaf.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from PIL import Image, ImageOps
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtWidgets import QApplication
from pytestqt.qtbot import QtBot
from shapely.ops import polylabel

from leafstudio.cli import main as cli_main
from leafstudio.digitize.corrections import stroke_polygon
from leafstudio.gui.correct_tools import MARKER_GRAB_VIEW_PX, default_radius_px
from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.scan_panel import ScanPanel
from leafstudio.io import load_leaf, save_leaf
from leafstudio.model import LeafModel
from leafstudio.model.corrections import Corrections
from leafstudio.motion import MotionParams
from leafstudio.paths import samples_dir

SAMPLE_SCAN = samples_dir() / "cornus_sample_scan.png"
REAL_SCAN = "dabasler__167_12453_A.jpeg"
#: The scans each test runs on: the bundled sample, and a real flatbed scan (slow: 3.5 Mpx).
SCANS = [
    pytest.param("sample", id="sample"),
    pytest.param("real", id="real", marks=pytest.mark.slow),
]
#: The same, for the tests that digitize the scan four times or more (slow on both).
SCANS_SLOW = [pytest.param(p.values[0], id=p.id, marks=pytest.mark.slow) for p in SCANS]
BUILD_TIMEOUT_MS = 120_000


@pytest.fixture
def scan(request: pytest.FixtureRequest) -> Path:
    """The scan named by the test's parameter (the real one through ``scans_dir``)."""
    if request.param == "sample":
        return SAMPLE_SCAN
    scans_dir: Path = request.getfixturevalue("scans_dir")
    return scans_dir / REAL_SCAN


def _open(qtbot: QtBot, window: MainWindow, scan: Path) -> LeafModel:
    """Open `scan`, with the panel widened so the scan shows large; its leaf."""
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        assert window.open_scan(scan)
    window.resizeDocks([window.docks["dock_scan"]], [900], Qt.Orientation.Horizontal)
    QApplication.processEvents()
    window.scan_panel.plot.getViewBox().autoRange(padding=0.02)
    QApplication.processEvents()
    leaf = window.document.leaf
    assert leaf is not None
    return leaf


def _scan_px(panel: ScanPanel, where: QPoint) -> tuple[float, float]:
    """(row, col) in scan pixels of a viewport position, through the panel's transform."""
    point = panel.plot.getViewBox().mapSceneToView(panel.plot.mapToScene(where))
    return (point.y(), point.x())


def _viewport(panel: ScanPanel, point_rc: tuple[float, float]) -> QPoint:
    """The viewport position of scan pixel (row, col), through the panel's transform."""
    scene = panel.plot.getViewBox().mapViewToScene(QPointF(point_rc[1], point_rc[0]))
    return panel.plot.mapFromScene(scene)


def _zoom(panel: ScanPanel, centre_rc: tuple[float, float], span_px: float) -> None:
    """Show about `span_px` scan pixels around `centre_rc` (the plot keeps its aspect)."""
    row, col = centre_rc
    half = span_px / 2
    panel.plot.getViewBox().setRange(
        xRange=(col - half, col + half), yRange=(row - half, row + half), padding=0.0
    )
    QApplication.processEvents()


def _drag(
    qtbot: QtBot, panel: ScanPanel, points_rc: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Press at the first scan point, move through the others, release at the last.

    Returns the scan points the viewport positions map to (repeats of a point dropped), as
    the view showed them during the drag.
    """
    where = [_viewport(panel, p) for p in points_rc]
    path: list[tuple[float, float]] = []
    for point in (_scan_px(panel, w) for w in where):
        if not path or point != path[-1]:
            path.append(point)
    viewport = panel.plot.viewport()
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=where[0])
    for point in where[1:]:
        qtbot.mouseMove(viewport, point)
    qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=where[-1])
    return path


def _segment(
    start: tuple[float, float], end: tuple[float, float], n: int
) -> list[tuple[float, float]]:
    return [
        (start[0] + (end[0] - start[0]) * i / n, start[1] + (end[1] - start[1]) * i / n)
        for i in range(n + 1)
    ]


def _scan_size(scan: Path) -> tuple[int, int]:
    """The full size (rows, cols) of `scan`, upright."""
    with Image.open(scan) as image:
        cols, rows = ImageOps.exif_transpose(image).size
    return (rows, cols)


def _corrections(window: MainWindow) -> Corrections:
    corrections = window.document.settings.corrections
    assert corrections is not None
    return corrections


def _blade(leaf: LeafModel) -> shapely.Polygon:
    """The leaf's outer contour as a polygon in (row, col) scan pixels."""
    return shapely.Polygon(leaf.landmarks.contour_px)


def _same_leaf(a: LeafModel, b: LeafModel) -> None:
    """The two leaves have equal measurements and landmarks (arrays compared exactly)."""
    assert a.measurements == b.measurements
    assert a.warnings == b.warnings
    for field in dataclasses.fields(a.landmarks):
        left, right = getattr(a.landmarks, field.name), getattr(b.landmarks, field.name)
        assert np.array_equal(np.asarray(left), np.asarray(right)), field.name


def _undo(qtbot: QtBot, window: MainWindow) -> None:
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        window.action_undo.trigger()


def _redo(qtbot: QtBot, window: MainWindow) -> None:
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        window.action_redo.trigger()


def _stroke_inside(
    qtbot: QtBot, window: MainWindow, before: LeafModel
) -> tuple[list[tuple[float, float]], list[list[float]]]:
    """Drag the active brush across the middle of the blade (well inside it).

    Returns the brush's path and the view range it was drawn in (zoomed in on it).
    """
    panel = window.scan_panel
    blade = _blade(before)
    centre = polylabel(blade, tolerance=1.0)
    inner = blade.exterior.distance(centre)  # the largest circle inside the blade
    radius = round(inner / 5)
    panel.correct_tools.spin_radius.setValue(radius)
    row, col = centre.x, centre.y  # shapely's x, y are the contour's (row, col)
    _zoom(panel, (row, col), 1.5 * inner)
    view = panel.plot.getViewBox().viewRange()
    points = _segment((row, col - inner / 3), (row, col + inner / 3), 12)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        path = _drag(qtbot, panel, points)
    return path, view


@pytest.mark.parametrize("scan", SCANS_SLOW, indirect=True)
def test_not_leaf_stroke_cuts_its_area_out_and_undo_gives_the_leaf_back(
    qtbot: QtBot, window: MainWindow, scan: Path
) -> None:
    before = _open(qtbot, window, scan)
    panel = window.scan_panel
    tools = panel.correct_tools
    rows, cols = _scan_size(scan)
    assert tools.radius_px == default_radius_px((rows, cols))
    steps = window.document.undo_stack.count()
    tools.actions["not_leaf"].trigger()
    assert tools.tool == "not_leaf" and tools.help.isVisible()
    assert "Not leaf" in tools.help.text() and "Esc" in tools.help.text()
    assert "Shift+drag" in tools.actions["not_leaf"].toolTip()

    path, view = _stroke_inside(qtbot, window, before)
    after = window.document.leaf
    assert after is not None
    assert after is not before
    assert window.document.undo_stack.count() == steps + 1
    assert window.document.undo_stack.undoText() == "Erase (not leaf)"
    corrections = _corrections(window)
    assert corrections.scan_size_px == (rows, cols)
    (stroke,) = corrections.strokes
    assert stroke.kind == "not_leaf"
    assert np.array_equal(stroke.polygon_px, stroke_polygon(path, tools.radius_px))
    assert panel.plot.getViewBox().viewRange() == view  # the rebuilt leaf keeps the zoom
    assert after.corrections is not None and after.corrections.same_as(corrections)

    _check_cut(panel, before, after, shapely.Polygon(stroke.polygon_px))
    _undo_and_redo(qtbot, window, before, after)
    assert window.document.settings.corrections is corrections


def _check_cut(
    panel: ScanPanel, before: LeafModel, after: LeafModel, stroked: shapely.Polygon
) -> None:
    """A "not leaf" stroke inside the blade cut its area out of the tissue (a hole)."""
    assert _blade(before).contains(stroked)
    px2 = after.scale.px_per_cm**2
    cut = before.measurements.tissue_area - after.measurements.tissue_area
    assert cut == pytest.approx(stroked.area / px2, abs=stroked.length / px2)
    assert after.measurements.filled_area == pytest.approx(
        before.measurements.filled_area, rel=1e-3
    )  # a hole: the outline stays
    assert ("Tissue area", f"{after.measurements.tissue_area:.3f} cm²") in panel.measurement_rows()
    assert panel.warning_codes() == [w.code for w in after.warnings]


def _undo_and_redo(qtbot: QtBot, window: MainWindow, before: LeafModel, after: LeafModel) -> None:
    """Undo gives `before` back exactly, with no corrections; redo gives `after` again."""
    _undo(qtbot, window)
    assert window.document.settings.corrections is None
    restored = window.document.leaf
    assert restored is not None
    _same_leaf(restored, before)
    _redo(qtbot, window)
    again = window.document.leaf
    assert again is not None
    _same_leaf(again, after)


@pytest.mark.parametrize("scan", SCANS, indirect=True)
def test_leaf_stroke_adds_what_it_paints_outside_the_blade(
    qtbot: QtBot, window: MainWindow, scan: Path
) -> None:
    before = _open(qtbot, window, scan)
    panel = window.scan_panel
    tools = panel.correct_tools
    blade = _blade(before)
    contour = before.landmarks.contour_px
    cols = _scan_size(scan)[1]
    radius = max(6.0, 0.02 * math.sqrt(blade.area))
    tools.spin_radius.setValue(radius)
    # Half a brush beyond the blade's leftmost or rightmost point, where the scan has room.
    if contour[:, 1].min() > cols - 1 - contour[:, 1].max():
        edge = contour[int(np.argmin(contour[:, 1]))]
        row, col = float(edge[0]), float(edge[1]) - radius / 2
    else:
        edge = contour[int(np.argmax(contour[:, 1]))]
        row, col = float(edge[0]), float(edge[1]) + radius / 2
    assert radius * 1.5 < min(col, cols - 1 - col)  # the brush stays on the scan
    points = _segment((row - 2 * radius, col), (row + 2 * radius, col), 8)
    _zoom(panel, (row, col), 8 * radius)
    tools.actions["leaf"].trigger()
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        path = _drag(qtbot, panel, points)
    assert window.document.undo_stack.undoText() == "Paint leaf"
    (stroke,) = _corrections(window).strokes
    assert stroke.kind == "leaf"
    assert np.array_equal(stroke.polygon_px, stroke_polygon(path, tools.radius_px))
    after = window.document.leaf
    assert after is not None
    painted = shapely.Polygon(stroke.polygon_px)
    outside = painted.difference(blade)
    assert outside.area > 0.3 * painted.area  # the stroke reaches out of the blade
    px2 = after.scale.px_per_cm**2
    added = after.measurements.tissue_area - before.measurements.tissue_area
    assert added == pytest.approx(outside.area / px2, abs=painted.length / px2)
    assert _blade(after).buffer(1.0).contains(painted)


@pytest.mark.parametrize("scan", SCANS_SLOW, indirect=True)
def test_exclusion_rectangle_removes_the_blade_in_it_and_stays_through_a_tolerance_change(
    qtbot: QtBot, window: MainWindow, scan: Path
) -> None:
    before = _open(qtbot, window, scan)
    panel = window.scan_panel
    blade = _blade(before)
    tip = before.landmarks.tip_px
    half = 0.15 * max(np.ptp(before.landmarks.contour_px, axis=0))
    first = (float(tip[0]) - half, float(tip[1]) - half)
    last = (float(tip[0]) + half, float(tip[1]) + half)
    _zoom(panel, (float(tip[0]), float(tip[1])), 2.5 * half)
    panel.correct_tools.actions["exclude"].trigger()
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        path = _drag(qtbot, panel, _segment(first, last, 6))
    assert window.document.undo_stack.undoText() == "Exclude region"
    corrections = _corrections(window)
    (region,) = corrections.exclusions_px
    (r0, c0), (r1, c1) = path[0], path[-1]
    assert sorted(map(tuple, region.tolist())) == sorted([(r0, c0), (r0, c1), (r1, c1), (r1, c0)])
    excluded = shapely.Polygon(region)
    after = window.document.leaf
    assert after is not None
    px2 = after.scale.px_per_cm**2
    removed = before.measurements.filled_area - after.measurements.filled_area
    cut = blade.intersection(excluded)
    assert cut.area > 0.01 * blade.area
    assert removed == pytest.approx(cut.area / px2, abs=(cut.length + excluded.length) / px2)
    assert not _blade(after).intersects(excluded.buffer(-1.0))

    # An unrelated setting changed afterwards keeps the exclusion.
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        panel.spin_tolerance.setValue(0.5)
    assert window.document.settings.tolerance_mm == 0.5
    assert window.document.settings.corrections is corrections
    later = window.document.leaf
    assert later is not None and later.corrections is not None
    assert later.corrections.same_as(corrections)
    assert later.measurements.tissue_area == after.measurements.tissue_area
    assert not _blade(later).intersects(excluded.buffer(-1.0))
    _undo(qtbot, window)  # the tolerance change only
    assert window.document.settings.corrections is corrections
    restored = window.document.leaf
    assert restored is not None
    _same_leaf(restored, after)


@pytest.mark.parametrize("scan", SCANS, indirect=True)
def test_saved_corrections_give_the_same_file_from_the_command_line(
    qtbot: QtBot, window: MainWindow, scan: Path, tmp_path: Path
) -> None:
    before = _open(qtbot, window, scan)
    window.document.set_params(MotionParams())  # the command line's default motion
    window.scan_panel.correct_tools.actions["not_leaf"].trigger()
    _stroke_inside(qtbot, window, before)
    composed = window.document.compose()
    assert composed is not None and composed.corrections is _corrections(window)
    saved = tmp_path / "app" / f"{scan.stem}.json"  # beside the other: the same scan path
    saved.parent.mkdir()
    save_leaf(composed, saved)
    loaded = load_leaf(saved)
    assert loaded.corrections is not None and loaded.corrections.same_as(composed.corrections)

    out = tmp_path / "cli"
    assert cli_main(["digitize", str(scan), "--corrections", str(saved), "-o", str(out)]) == 0
    assert (out / f"{scan.stem}.json").read_bytes() == saved.read_bytes()

    # Reopening the saved model restores its corrections in the settings.
    window.open_model(saved)
    window.wait_loaded()
    qtbot.waitUntil(lambda: window.document.path == saved, timeout=10_000)
    reopened = window.document.settings.corrections
    assert reopened is not None and reopened.same_as(composed.corrections)


@pytest.mark.parametrize("scan", SCANS, indirect=True)
def test_dragging_the_tip_marker_moves_the_tip(
    qtbot: QtBot, window: MainWindow, scan: Path
) -> None:
    before = _open(qtbot, window, scan)
    panel = window.scan_panel
    tools = panel.correct_tools
    tools.actions["move"].trigger()
    tip_rc = (float(before.landmarks.tip_px[0]), float(before.landmarks.tip_px[1]))
    _zoom(panel, tip_rc, 200.0)
    tip = _viewport(panel, tip_rc)
    grab = tip + QPoint(3, -2)
    assert math.hypot(3, 2) < MARKER_GRAB_VIEW_PX
    # Away from every marker: nothing is grabbed, nothing changes.
    steps = window.document.undo_stack.count()
    viewport = panel.plot.viewport()
    qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=tip + QPoint(30, 30))
    qtbot.mouseMove(viewport, tip + QPoint(60, 30))
    qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=tip + QPoint(60, 30))
    assert window.document.undo_stack.count() == steps
    assert "press on the tip" in tools.help.text()

    target = grab + QPoint(15, 20)
    dropped = _scan_px(panel, target)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=grab)
        qtbot.mouseMove(viewport, grab + QPoint(5, 10))
        assert tools.marker_item.isVisible()
        qtbot.mouseMove(viewport, target)
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=target)
    assert window.document.undo_stack.undoText() == "Move tip"
    moved = _corrections(window).landmarks_px
    assert set(moved) == {"tip"}
    assert moved["tip"] == pytest.approx(dropped, abs=1e-9)
    assert math.dist(dropped, tip_rc) > 3.0
    after = window.document.leaf
    assert after is not None and after.corrections is not None
    assert after.corrections.landmarks_px == moved
    assert math.dist(after.landmarks.tip_px, moved["tip"]) <= 2.0
    _undo(qtbot, window)
    restored = window.document.leaf
    assert restored is not None
    _same_leaf(restored, before)


#: The hand's tip of dabasler 167's middle lobe, where its midrib ends ((row, col) scan px;
#: read on a zoomed crop, as in tests/core/test_axis_petiole.py). It lies over the tape.
DABASLER_TIP_RC = (1630.0, 2505.0)


@pytest.mark.slow
def test_dabasler_a_stroke_across_the_tape_and_a_tip_drag_give_the_hand_masks_leaf(
    qtbot: QtBot, window: MainWindow, scans_dir: Path, dabasler_hand_mask: np.ndarray
) -> None:
    # The example: one "not leaf" stroke across the tape strip by the right border,
    # and the tip dragged to where the midrib ends; the area is then within 1 % of the hand
    # mask and there is no (tape) petiole.
    before = _open(qtbot, window, scans_dir / REAL_SCAN)
    panel = window.scan_panel
    tools = panel.correct_tools
    hand_cm2 = np.count_nonzero(dabasler_hand_mask) / before.scale.px_per_cm**2
    tools.actions["not_leaf"].trigger()
    tools.spin_radius.setValue(20)
    across = _segment((2000.0, 2420.0), (2000.0, 2548.0), 10)  # rows 1290..2350: tape only
    _zoom(panel, (2000.0, 2480.0), 300.0)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        _drag(qtbot, panel, across)
    stroked = window.document.leaf
    assert stroked is not None and window.document.undo_stack.undoText() == "Erase (not leaf)"
    # The tape is not leaf already: the stroke takes at most its own thin overlap off.
    assert stroked.measurements.tissue_area == pytest.approx(
        before.measurements.tissue_area, rel=1e-3
    )

    tools.actions["move"].trigger()
    tip_rc = (float(stroked.landmarks.tip_px[0]), float(stroked.landmarks.tip_px[1]))
    _zoom(panel, tip_rc, 200.0)
    viewport = panel.plot.viewport()
    grab, target = _viewport(panel, tip_rc), _viewport(panel, DABASLER_TIP_RC)
    dropped = _scan_px(panel, target)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=grab)
        qtbot.mouseMove(viewport, (grab + target) / 2)
        qtbot.mouseMove(viewport, target)
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=target)
    assert window.document.undo_stack.undoText() == "Move tip"
    after = window.document.leaf
    assert after is not None
    assert math.dist(after.landmarks.tip_px, dropped) <= 2.0
    assert math.dist(dropped, DABASLER_TIP_RC) <= 2.0
    assert after.measurements.tissue_area == pytest.approx(hand_cm2, rel=0.01)
    assert after.measurements.petiole_length < 0.3
    assert ("Tissue area", f"{after.measurements.tissue_area:.3f} cm²") in panel.measurement_rows()
    # Both steps undo, back to the leaf as it was digitized.
    _undo(qtbot, window)
    _undo(qtbot, window)
    restored = window.document.leaf
    assert restored is not None and window.document.settings.corrections is None
    _same_leaf(restored, before)


def test_esc_leaves_the_tool_and_a_new_scan_starts_without_corrections(
    qtbot: QtBot, window: MainWindow
) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    tools = window.scan_panel.correct_tools
    tools.actions["exclude"].trigger()
    assert tools.active and tools.help.isVisible()
    qtbot.keyClick(window.scan_panel.plot, Qt.Key.Key_Escape)
    assert not tools.active and not tools.help.isVisible()
    tools.actions["not_leaf"].trigger()
    _stroke_inside(qtbot, window, before)
    assert window.document.settings.corrections is not None
    _open(qtbot, window, SAMPLE_SCAN)
    assert window.document.settings.corrections is None
    leaf = window.document.leaf
    assert leaf is not None and leaf.corrections is None


# -- Edit outline -------------------------------------------------------------------------------


def _outline(window: MainWindow) -> np.ndarray:
    """The outline the Edit outline tool edits (its handles), ``(N, 2)`` row/col."""
    outline = window.scan_panel.correct_tools.outline.outline_px()
    assert outline is not None
    return outline


def _index_of(outline: np.ndarray, point_rc: np.ndarray) -> int:
    """The index of the vertex of `outline` at `point_rc` (exactly there)."""
    (hits,) = np.nonzero(np.all(outline == point_rc, axis=1))
    assert len(hits) == 1
    return int(hits[0])


def _valid_mesh(leaf: LeafModel, reference: LeafModel) -> None:
    """Every triangle of `leaf` has area and none is flipped against `reference`'s."""
    from leafstudio.geometry.mesh import triangle_areas

    areas = triangle_areas(leaf.mesh.vertices_cm[:, [0, 2]], leaf.mesh.triangles)
    first = triangle_areas(reference.mesh.vertices_cm[:, [0, 2]], reference.mesh.triangles)[0]
    assert np.abs(areas).min() > 0
    assert np.all(np.sign(areas) == np.sign(first))
    assert np.unique(leaf.mesh.triangles).size == len(leaf.mesh.vertices_cm)


def _click(
    qtbot: QtBot,
    window: MainWindow,
    point_rc: tuple[float, float],
    modifier: Qt.KeyboardModifier = Qt.KeyboardModifier.NoModifier,
) -> None:
    """Zoom on `point_rc` and click there (with `modifier`); waits for no rebuild."""
    panel = window.scan_panel
    _zoom(panel, point_rc, 200.0)
    where = _viewport(panel, point_rc) + QPoint(2, -1)  # a little off: within the grab
    qtbot.mouseClick(panel.plot.viewport(), Qt.MouseButton.LeftButton, modifier, pos=where)


def test_deleting_three_outline_vertices_lowers_the_count_by_three_with_a_valid_mesh(
    qtbot: QtBot, window: MainWindow
) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    tools = window.scan_panel.correct_tools
    polygon = np.asarray(before.landmarks.polygon_px)
    n = len(polygon)
    tip = tools.actions["outline"].toolTip()
    assert "Shift+click" in tip and "Ctrl+click" in tip and "Delete" in tip
    tools.actions["outline"].trigger()
    assert tools.tool == "outline" and "Edit outline" in tools.help.text()
    assert tools.outline.handles.isVisible() and len(tools.outline.handles.data) == n
    steps = window.document.undo_stack.count()
    doomed = [polygon[n // 6], polygon[n // 2], polygon[5 * n // 6]]
    # Two Shift+clicks, and a click that selects a vertex followed by the Delete key.
    for i, vertex in enumerate(doomed):
        point = (float(vertex[0]), float(vertex[1]))
        with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
            if i < 2:
                _click(qtbot, window, point, Qt.KeyboardModifier.ShiftModifier)
            else:
                _click(qtbot, window, point)
                assert window.document.undo_stack.count() == steps + 2  # selected only
                assert tools.outline.selected == _index_of(_outline(window), vertex)
                qtbot.keyClick(window.scan_panel.plot, Qt.Key.Key_Delete)
        assert window.document.undo_stack.undoText() == "Delete outline vertex"
        leaf = window.document.leaf
        assert leaf is not None and len(leaf.landmarks.polygon_px) == n - 1 - i
    assert window.document.undo_stack.count() == steps + 3
    after = window.document.leaf
    assert after is not None
    assert len(after.landmarks.polygon_px) == n - 3
    kept = np.delete(polygon, [n // 6, n // 2, 5 * n // 6], axis=0)
    assert np.array_equal(_corrections(window).outline_px, kept)
    assert np.allclose(np.sort(after.landmarks.polygon_px, axis=0), np.sort(kept, axis=0))
    assert len(tools.outline.handles.data) == n - 3
    _valid_mesh(after, before)
    assert after.measurements.filled_area != before.measurements.filled_area


def test_dragging_an_outline_vertex_moves_it_to_the_release_point_and_undo_restores(
    qtbot: QtBot, window: MainWindow
) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    panel = window.scan_panel
    tools = panel.correct_tools
    tools.actions["outline"].trigger()
    polygon = np.asarray(before.landmarks.polygon_px)
    index = len(polygon) // 3
    vertex = (float(polygon[index][0]), float(polygon[index][1]))
    steps = window.document.undo_stack.count()
    _click(qtbot, window, vertex)  # a click without a drag selects, changes nothing
    assert tools.outline.selected == index
    assert window.document.undo_stack.count() == steps

    outward = polygon[index] - polygon.mean(axis=0)
    outward = 12.0 * outward / np.hypot(*outward)
    target_rc = (vertex[0] + float(outward[0]), vertex[1] + float(outward[1]))
    grab = _viewport(panel, vertex) + QPoint(2, 2)
    target = _viewport(panel, target_rc)
    dropped = _scan_px(panel, target)
    viewport = panel.plot.viewport()
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        qtbot.mousePress(viewport, Qt.MouseButton.LeftButton, pos=grab)
        qtbot.mouseMove(viewport, (grab + target) / 2)
        assert tools.outline.draft_item.isVisible()
        qtbot.mouseMove(viewport, target)
        qtbot.mouseRelease(viewport, Qt.MouseButton.LeftButton, pos=target)
    assert window.document.undo_stack.undoText() == "Move outline vertex"
    edited = _corrections(window).outline_px
    assert edited is not None
    assert np.array_equal(np.delete(edited, index, axis=0), np.delete(polygon, index, axis=0))
    assert tuple(edited[index]) == pytest.approx(dropped, abs=1e-9)
    after = window.document.leaf
    assert after is not None
    moved = np.asarray(after.landmarks.polygon_px)
    assert len(moved) == len(polygon)
    assert np.hypot(*(moved - dropped).T).min() <= 1.0  # the vertex is at the release point
    assert np.hypot(*(moved - vertex).T).min() > 5.0  # and no longer where it was
    pulled = shapely.Polygon(moved).area - shapely.Polygon(polygon).area
    assert pulled > 0  # pulled out: the blade's outline encloses more
    _valid_mesh(after, before)

    _undo(qtbot, window)
    assert window.document.settings.corrections is None
    restored = window.document.leaf
    assert restored is not None
    _same_leaf(restored, before)
    assert np.array_equal(_outline(window), polygon)


def test_ctrl_click_and_double_click_insert_an_outline_vertex_a_crossing_drag_is_refused(
    qtbot: QtBot, window: MainWindow
) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    panel = window.scan_panel
    tools = panel.correct_tools
    tools.actions["outline"].trigger()
    polygon = np.asarray(before.landmarks.polygon_px)
    n = len(polygon)
    viewport = panel.plot.viewport()
    for edge, gesture in ((n // 4, "ctrl"), (3 * n // 4, "double")):
        outline = _outline(window)
        middle_rc = tuple(float(v) for v in (outline[edge] + outline[edge + 1]) / 2)
        _zoom(panel, middle_rc, 200.0)
        where = _viewport(panel, middle_rc)
        clicked = _scan_px(panel, where)
        with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
            if gesture == "ctrl":
                qtbot.mouseClick(
                    viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ControlModifier, where
                )
            else:
                qtbot.mouseDClick(viewport, Qt.MouseButton.LeftButton, pos=where)
        assert window.document.undo_stack.undoText() == "Insert outline vertex"
        edited = _corrections(window).outline_px
        assert edited is not None and len(edited) == len(outline) + 1
        assert tuple(edited[edge + 1]) == pytest.approx(clicked, abs=1e-9)
        assert np.array_equal(np.delete(edited, edge + 1, axis=0), outline)
        leaf = window.document.leaf
        assert leaf is not None and len(leaf.landmarks.polygon_px) == len(edited)
        assert np.hypot(*(leaf.landmarks.polygon_px - clicked).T).min() <= 1.0
    inserted = window.document.leaf
    assert inserted is not None
    _valid_mesh(inserted, before)

    # A vertex dragged across the blade to beyond its opposite side: the outline would cross
    # itself, so nothing changes (no undo step, no digitizing) and the help line says why.
    steps = window.document.undo_stack.count()
    outline = _outline(window)
    window.scan_panel.plot.getViewBox().autoRange(padding=0.02)
    QApplication.processEvents()
    centre = outline.mean(axis=0)
    far = tuple(float(v) for v in centre + 1.3 * (centre - outline[2]))
    _drag(qtbot, panel, _segment((float(outline[2][0]), float(outline[2][1])), far, 6))
    assert window.document.undo_stack.count() == steps
    assert "cross itself" in tools.help.text() and "not changed" in tools.help.text()
    assert window.document.leaf is inserted
    assert not window.builder.busy
    assert np.array_equal(_outline(window), outline)


def test_a_crossing_outline_from_elsewhere_fails_with_a_message_and_is_taken_back(
    qtbot: QtBot, window: MainWindow, warnings: object
) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    panel = window.scan_panel
    steps = window.document.undo_stack.count()
    bowtie = np.asarray(before.landmarks.polygon_px).copy()
    bowtie[[2, 10]] = bowtie[[10, 2]]
    calls: list[str] = warnings.calls  # type: ignore[attr-defined]
    with qtbot.waitSignal(window.builder.failed, timeout=BUILD_TIMEOUT_MS):
        assert panel.apply_corrections(
            Corrections(_scan_size(SAMPLE_SCAN), outline_px=bowtie), "Move outline vertex"
        )
    assert calls and "crosses itself" in calls[-1]
    assert "Could not digitize" in calls[-1] and str(SAMPLE_SCAN) in calls[-1]
    assert '"Move outline vertex" was undone' in calls[-1]
    assert window.document.leaf is before  # the previous leaf stays, and is shown
    x, y = panel.polygon.getData()
    assert np.array_equal(y[:-1], before.landmarks.polygon_px[:, 0])
    assert np.array_equal(x[:-1], before.landmarks.polygon_px[:, 1])
    # The document holds what the leaf shown was made with, and the step is gone: neither
    # undo nor redo brings the failed edit back.
    assert window.document.settings.corrections is None
    assert window.document.undo_stack.count() == steps
    assert not window.document.undo_stack.canRedo()
    assert not window.builder.busy  # (taking it back digitized nothing)


def test_an_outline_edit_keeps_the_petiole(qtbot: QtBot, window: MainWindow) -> None:
    before = _open(qtbot, window, SAMPLE_SCAN)
    tools = window.scan_panel.correct_tools
    tools.actions["outline"].trigger()
    polygon = np.asarray(before.landmarks.polygon_px)
    vertex = polygon[len(polygon) // 2]
    with qtbot.waitSignal(window.document.leaf_changed, timeout=BUILD_TIMEOUT_MS):
        _click(
            qtbot, window, (float(vertex[0]), float(vertex[1])), Qt.KeyboardModifier.ShiftModifier
        )
    after = window.document.leaf
    assert after is not None and len(after.landmarks.polygon_px) == len(polygon) - 1
    assert before.measurements.petiole_length > 1.0
    assert after.measurements.petiole_length == pytest.approx(
        before.measurements.petiole_length, rel=0.05
    )
