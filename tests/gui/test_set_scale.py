"""Scan > Set Scale…: two points clicked on the scan panel, their distance typed, a user scale.

Clicks are real mouse events on the scan panel's viewport, at positions mapped from scan
pixels through the panel's view transform; the points the tool records are checked against
that same transform, and the scale against what the scan's DPI tag or graph paper says.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtWidgets import QApplication, QDialogButtonBox
from pytestqt.qtbot import QtBot

from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.scan_panel import ScanPanel
from leafstudio.gui.set_scale import DistanceDialog
from leafstudio.model import LeafModel
from leafstudio.paths import samples_dir

SAMPLE_SCAN = samples_dir() / "cornus_sample_scan.png"
#: leafarea__A1-01.jpeg is a flatbed scan tagged 100 dpi.
A1_PX_PER_CM = 100 / 2.54
#: The plot is zoomed so one viewport pixel is at most this many scan pixels: clicks land
#: within half of it of where they are aimed.
MAX_SCAN_PX_PER_VIEW_PX = 0.8


def _open(qtbot: QtBot, window: MainWindow, scan: Path) -> LeafModel:
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.open_scan(scan)
    leaf = window.document.leaf
    assert leaf is not None
    return leaf


def _zoom(window: MainWindow, centre_rc: tuple[float, float], span_px: float) -> float:
    """Widen the scan dock, show `span_px` scan pixels across; scan px per viewport px.

    The plot keeps its aspect: with a thin row range asked for, the columns set the zoom.
    """
    window.resizeDocks([window.docks["dock_scan"]], [900], Qt.Orientation.Horizontal)
    QApplication.processEvents()  # lay the docks out again
    plot = window.scan_panel.plot
    row, col = centre_rc
    half = span_px / 2
    plot.getViewBox().setRange(
        xRange=(col - half, col + half), yRange=(row - 1.0, row + 1.0), padding=0.0
    )
    a, b = _scan_px(window.scan_panel, QPoint(0, 0)), _scan_px(window.scan_panel, QPoint(100, 0))
    return math.dist(a, b) / 100


def _scan_px(panel: ScanPanel, where: QPoint) -> tuple[float, float]:
    """(row, col) in scan pixels of a viewport position, through the panel's transform."""
    point = panel.plot.getViewBox().mapSceneToView(panel.plot.mapToScene(where))
    return (point.y(), point.x())


def _viewport(panel: ScanPanel, row: float, col: float) -> QPoint:
    """The viewport position of scan pixel (row, col), through the panel's transform."""
    scene = panel.plot.getViewBox().mapViewToScene(QPointF(col, row))
    return panel.plot.mapFromScene(scene)


def _click(qtbot: QtBot, panel: ScanPanel, where: QPoint) -> None:
    qtbot.mouseClick(panel.plot.viewport(), Qt.MouseButton.LeftButton, pos=where)


def _type_distance(qtbot: QtBot, dialog: DistanceDialog, distance: float, unit: str) -> None:
    dialog.spin_distance.selectAll()
    qtbot.keyClicks(dialog.spin_distance, dialog.spin_distance.textFromValue(distance))
    dialog.combo_unit.setCurrentText(unit)
    assert dialog.spin_distance.value() == pytest.approx(distance, abs=1e-4)


def _ok(qtbot: QtBot, dialog: DistanceDialog) -> None:
    ok = dialog.buttons.button(QDialogButtonBox.StandardButton.Ok)
    qtbot.mouseClick(ok, Qt.MouseButton.LeftButton)


def _pick_two(
    qtbot: QtBot, window: MainWindow, first: QPoint, second: QPoint
) -> tuple[tuple[float, float], tuple[float, float]]:
    """Set Scale from the menu, click `first` then `second`; the scan points they map to."""
    panel = window.scan_panel
    window.action_set_scale.trigger()
    assert "first point" in window.statusBar().currentMessage()
    _click(qtbot, panel, first)
    assert "second point" in window.statusBar().currentMessage()
    assert panel.scale_tool.line.isVisible()
    _click(qtbot, panel, second)
    expected = (_scan_px(panel, first), _scan_px(panel, second))
    got = [v for point in panel.scale_tool.points_px for v in point]
    assert got == pytest.approx([v for point in expected for v in point], abs=1e-9)
    cols, rows = panel.scale_tool.line.getData()  # the line drawn between the two points
    assert list(rows) == pytest.approx([expected[0][0], expected[1][0]], abs=1e-9)
    assert list(cols) == pytest.approx([expected[0][1], expected[1][1]], abs=1e-9)
    assert panel.scale_tool.dialog is not None
    assert "distance" in window.statusBar().currentMessage()
    return expected


def test_set_scale_is_in_the_scan_menu(window: MainWindow) -> None:
    assert window.action_set_scale in window._menu("menu_scan").actions()
    assert window.action_set_scale in window.actions()


@pytest.mark.slow
def test_ten_cm_on_a_100_dpi_scan_gives_its_dpi_scale_and_undo_restores_it(
    qtbot: QtBot, window: MainWindow, scans_dir: Path
) -> None:
    by_tag = _open(qtbot, window, scans_dir / "leafarea__A1-01.jpeg")
    assert by_tag.scale.source == "dpi-tag"
    assert by_tag.scale.px_per_cm == pytest.approx(A1_PX_PER_CM, rel=1e-6)
    before_settings = window.document.settings
    steps = window.document.undo_stack.count()

    panel = window.scan_panel
    row, col = 500.0, 200.0
    wanted_px = 10 * A1_PX_PER_CM  # 393.7 px: 10 cm apart, horizontally
    scan_per_view = _zoom(window, (row, col + wanted_px / 2), wanted_px + 100)
    assert scan_per_view <= MAX_SCAN_PX_PER_VIEW_PX
    first = _viewport(panel, row, col)
    second = first + QPoint(round(wanted_px / scan_per_view), 0)
    a, b = _pick_two(qtbot, window, first, second)
    clicked_px = math.dist(a, b)
    assert clicked_px == pytest.approx(wanted_px, abs=scan_per_view)

    dialog = panel.scale_tool.dialog
    assert dialog is not None
    _type_distance(qtbot, dialog, 10.0, "cm")
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        _ok(qtbot, dialog)
    assert not panel.scale_tool.active and not panel.scale_tool.line.isVisible()
    user = window.document.leaf
    assert user is not None and user is not by_tag
    assert user.scale.source == "user"
    assert user.scale.px_per_cm == pytest.approx(clicked_px / 10.0, rel=1e-9)
    assert user.scale.px_per_cm == pytest.approx(A1_PX_PER_CM, rel=0.005)
    assert user.measurements.unit == "cm"
    assert user.measurements.tissue_area == pytest.approx(
        by_tag.measurements.tissue_area, rel=0.005
    )
    assert window.document.settings.px_per_cm == user.scale.px_per_cm
    assert panel.spin_px_per_cm.value() == pytest.approx(user.scale.px_per_cm, abs=0.01)
    assert window.document.undo_stack.count() == steps + 1  # one undo step

    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.action_undo.trigger()  # Ctrl+Z
    undone = window.document.leaf
    assert undone is not None
    assert undone.scale == by_tag.scale
    assert undone.measurements == by_tag.measurements
    assert window.document.settings == before_settings


@pytest.mark.slow
def test_a_distance_in_mm_that_matches_the_graph_paper_keeps_the_sample_as_it_is(
    qtbot: QtBot, window: MainWindow
) -> None:
    found = _open(qtbot, window, SAMPLE_SCAN)
    true_px_per_cm = found.scale.px_per_cm
    assert true_px_per_cm is not None and found.scale.source != "user"

    panel = window.scan_panel
    first = _viewport(panel, 150.0, 300.0)  # the whole scan shown, reduced
    second = _viewport(panel, 650.0, 300.0)  # vertically, about 8.5 cm
    assert panel.plot.viewport().rect().contains(second)
    a, b = _pick_two(qtbot, window, first, second)
    distance_mm = round(10 * math.dist(a, b) / true_px_per_cm, 4)

    dialog = panel.scale_tool.dialog
    assert dialog is not None
    _type_distance(qtbot, dialog, distance_mm, "mm")
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        _ok(qtbot, dialog)
    user = window.document.leaf
    assert user is not None
    assert user.scale.source == "user"
    assert user.scale.px_per_cm == pytest.approx(true_px_per_cm, rel=1e-5)
    assert user.measurements.unit == "cm"
    for name in ("tissue_area", "filled_area", "blade_length", "blade_width"):
        got, want = getattr(user.measurements, name), getattr(found.measurements, name)
        assert got == pytest.approx(want, rel=1e-3), name

    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.action_undo.trigger()
    undone = window.document.leaf
    assert undone is not None
    assert undone.scale == found.scale
    assert undone.measurements == found.measurements


def _scan_shown(qtbot: QtBot, window: MainWindow) -> ScanPanel:
    if window.scan_panel.scan_path() is None:
        _open(qtbot, window, SAMPLE_SCAN)
    return window.scan_panel


def test_esc_cancels_the_two_point_mode(qtbot: QtBot, window: MainWindow) -> None:
    panel = _scan_shown(qtbot, window)
    settings, steps = window.document.settings, window.document.undo_stack.count()
    window.action_set_scale.trigger()
    centre = QPoint(panel.plot.viewport().width() // 2, panel.plot.viewport().height() // 2)
    _click(qtbot, panel, centre)
    assert len(panel.scale_tool.points_px) == 1 and panel.scale_tool.line.isVisible()

    qtbot.keyClick(panel.plot, Qt.Key.Key_Escape)
    assert not panel.scale_tool.active
    assert not panel.scale_tool.line.isVisible() and panel.scale_tool.points_px == ()
    assert "cancelled" in window.statusBar().currentMessage()
    _click(qtbot, panel, centre + QPoint(40, 0))  # clicks mean nothing now
    _click(qtbot, panel, centre + QPoint(80, 0))
    assert panel.scale_tool.dialog is None and panel.scale_tool.points_px == ()
    assert window.document.settings == settings
    assert window.document.undo_stack.count() == steps


def test_the_same_point_twice_and_a_zero_distance_are_refused(
    qtbot: QtBot, window: MainWindow
) -> None:
    panel = _scan_shown(qtbot, window)
    settings, steps = window.document.settings, window.document.undo_stack.count()
    window.action_set_scale.trigger()
    centre = QPoint(panel.plot.viewport().width() // 2, panel.plot.viewport().height() // 2)
    _click(qtbot, panel, centre)
    _click(qtbot, panel, centre)  # the very same point
    assert "same" in window.statusBar().currentMessage()
    assert len(panel.scale_tool.points_px) == 1 and panel.scale_tool.dialog is None

    _click(qtbot, panel, centre + QPoint(60, 0))
    dialog = panel.scale_tool.dialog
    assert dialog is not None and dialog.isVisible()
    _type_distance(qtbot, dialog, 0.0, "cm")
    _ok(qtbot, dialog)
    assert dialog.isVisible() and dialog.error.isVisible()
    assert "more than zero" in dialog.error.text()
    assert panel.scale_tool.active
    assert window.document.settings == settings
    assert window.document.undo_stack.count() == steps

    cancel = dialog.buttons.button(QDialogButtonBox.StandardButton.Cancel)
    qtbot.mouseClick(cancel, Qt.MouseButton.LeftButton)
    assert not panel.scale_tool.active and not panel.scale_tool.line.isVisible()
    assert window.document.settings == settings
    assert window.document.undo_stack.count() == steps
