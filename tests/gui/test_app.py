"""The LeafStudio window end to end: real windows on Xvfb, real GL, real files."""

from __future__ import annotations

import warnings as warnings_module
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import shiboken6
from PIL import Image
from PySide6.QtCore import QEventLoop, QMimeData, QPoint, QPointF, Qt, QTimer, QUrl
from PySide6.QtGui import QDragEnterEvent, QDropEvent, QImage
from PySide6.QtWidgets import QApplication, QFileDialog, QMessageBox, QSlider
from pytestqt.qtbot import QtBot

from leafstudio.gui.app import main
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.presets import BUILTIN_PRESETS
from leafstudio.gui.scan_panel import REBUILD_DELAY_MS
from leafstudio.gui.signals_panel import SERIES
from leafstudio.io import load_leaf, save_leaf
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.gui

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"
SAMPLE_SCAN = samples_dir() / "cornus_sample_scan.png"


def rgb(image: QImage) -> npt.NDArray[np.uint8]:
    image = image.convertToFormat(QImage.Format.Format_RGBA8888)
    rows = np.frombuffer(image.constBits(), dtype=np.uint8, count=image.sizeInBytes())
    rows = rows.reshape(image.height(), image.bytesPerLine())
    return rows[:, : image.width() * 4].reshape(image.height(), image.width(), 4)[..., :3].copy()


def leaf_green(pixels: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    p = pixels.astype(int)
    r, g, b = p[..., 0], p[..., 1], p[..., 2]
    return (g > r + 12) & (g > b + 12)


def frame(win: MainWindow) -> npt.NDArray[np.uint8]:
    return rgb(win.view3d.grabFramebuffer())


def slider(win: MainWindow, suffix: str) -> QSlider:
    found = win.params_panel.form.findChild(QSlider, f"slider_{suffix}")
    assert found is not None
    return found


def test_starts_with_the_sample_and_draws_the_leaf(window: MainWindow) -> None:
    assert window.document.leaf is not None
    assert window.document.path == SAMPLE_MODEL
    assert not window.document.dirty
    assert window.view3d.renderer_name == "leafstudio.render"
    pixels = frame(window)
    assert set(window.view3d.gl_errors) == {"GL_NO_ERROR"}
    green = leaf_green(pixels).mean()
    assert green > 0.01, f"only {green:.2%} leaf-green pixels: the leaf is not drawn"
    assert pixels.std() > 5  # not a blank frame


def test_open_scan_builds_the_leaf_in_the_worker(qtbot: QtBot, window: MainWindow) -> None:
    before = window.document.leaf
    frames_before = window.view3d.frames_drawn
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.open_scan(SAMPLE_SCAN)  # the menu's Open Scan… calls this
        assert window.builder.busy
    assert window.document.leaf is not before
    assert window.document.dirty  # built, not saved yet
    assert window.document.path is None
    assert not window.progress.isVisible()
    assert window.scan_panel.table.rowCount() > 0
    assert window.view3d.frames_drawn > frames_before  # kept animating


def test_slider_changes_params_plots_and_frame(qtbot: QtBot, window: MainWindow) -> None:
    window.clock.pause()
    window.clock.seek(3.0)
    qtbot.wait(50)
    old_params = window.document.params
    _t, old_x = window.signals_panel.curves["x"].getData()
    old_frame = frame(window)

    slider(window, "max_angle_x_rad").setValue(700)  # 63 degrees of swing

    new_params = window.document.params
    assert new_params.max_angle_x_rad != old_params.max_angle_x_rad
    assert np.degrees(new_params.max_angle_x_rad) == pytest.approx(63.0, abs=0.1)
    _t, new_x = window.signals_panel.curves["x"].getData()
    assert not np.allclose(old_x, new_x)
    assert np.abs(new_x).max() > np.abs(old_x).max()
    new_frame = frame(window)
    assert np.abs(new_frame.astype(int) - old_frame.astype(int)).sum() > 1000
    assert window.document.dirty


def test_spin_box_units_and_channels(window: MainWindow) -> None:
    binding = window.params_panel.bindings["channel_y.hurst"]
    assert binding.spin is not None and binding.spin.objectName() == "spin_channel_y__hurst"
    binding.spin.setValue(0.35)
    assert window.document.params.channel_y.hurst == pytest.approx(0.35)
    combo = window.params_panel.bindings["channel_roll.method"].combo
    assert combo is not None
    combo.setCurrentText("exact")
    assert window.document.params.channel_roll.method == "exact"
    seed = window.params_panel.bindings["channel_x.seed"].spin
    assert seed is not None
    seed.setValue(42)
    assert window.document.params.channel_x.seed == 42
    angle = window.params_panel.bindings["max_roll_rad"].spin
    assert angle is not None
    angle.setValue(30.0)
    assert window.document.params.max_roll_rad == pytest.approx(np.radians(30.0))
    assert "(13)" in angle.toolTip()


def test_undo_redo_merges_edits_of_one_field(window: MainWindow) -> None:
    doc = window.document
    original = doc.params
    spin = window.params_panel.bindings["helix_coupling"].spin
    assert spin is not None
    for value in (1.0, 1.5, 2.0):
        spin.setValue(value)
    window.params_panel.bindings["max_shift_x_cm"].spin.setValue(1.0)  # type: ignore[union-attr]
    assert doc.undo_stack.count() == 2
    assert window.action_undo.shortcut().toString() == "Ctrl+Z"
    assert "Ctrl+Shift+Z" in [s.toString() for s in window.action_redo.shortcuts()]
    window.action_undo.trigger()
    assert doc.params.max_shift_x_cm == original.max_shift_x_cm
    assert doc.params.helix_coupling == pytest.approx(2.0)
    window.action_undo.trigger()
    assert doc.params == original
    assert spin.value() == pytest.approx(original.helix_coupling)
    assert not doc.dirty
    window.action_redo.trigger()
    assert doc.params.helix_coupling == pytest.approx(2.0)
    assert spin.value() == pytest.approx(2.0)
    assert doc.dirty


def test_undo_redo_keyboard_shortcuts(qtbot: QtBot, window: MainWindow) -> None:
    # Xvfb has no window manager to activate windows, and shortcuts need an active one.
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)
        QApplication.setActiveWindow(window)
    window.view3d.setFocus()
    window.document.set_param("helix_coupling", 1.25)
    qtbot.keyClick(window.view3d, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert window.document.params.helix_coupling == pytest.approx(0.5)
    qtbot.keyClick(
        window.view3d,
        Qt.Key.Key_Z,
        Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier,
    )
    assert window.document.params.helix_coupling == pytest.approx(1.25)


def test_undo_shortcut_from_a_focused_spin_box(qtbot: QtBot, window: MainWindow) -> None:
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)
        QApplication.setActiveWindow(window)
    spin = window.params_panel.bindings["helix_coupling"].spin
    assert spin is not None
    spin.setFocus()
    spin.setValue(1.75)
    qtbot.keyClick(spin.lineEdit(), Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert window.document.params.helix_coupling == pytest.approx(0.5)
    assert spin.value() == pytest.approx(0.5)


def test_presets_and_wind_strength(window: MainWindow) -> None:
    doc = window.document
    window.params_panel.apply_preset("storm")
    assert doc.params == BUILTIN_PRESETS["storm"]
    before = doc.params
    window.params_panel.spin_wind_strength.setValue(50)
    assert doc.params.max_angle_y_rad == pytest.approx(before.max_angle_y_rad / 2)
    assert doc.params.max_shift_y_cm == pytest.approx(before.max_shift_y_cm / 2)
    window.params_panel.spin_wind_strength.setValue(25)
    doc.undo_stack.undo()  # both strength changes are one step
    assert doc.params == before
    window.params_panel.save_preset("mine")
    assert "mine" in [
        window.params_panel.combo_preset.itemText(i)
        for i in range(window.params_panel.combo_preset.count())
    ]
    doc.set_param("helix_coupling", -1.0)
    window.params_panel.apply_preset("mine")
    assert doc.params == before


def test_save_reopen_compare(tmp_path: Path, window: MainWindow) -> None:
    window.document.set_param("channel_x.period_s", 7.5)
    window.document.set_param("max_angle_y_rad", 0.3)
    target = tmp_path / "saved" / "leaf.json"
    target.parent.mkdir()
    assert window.save_to(target)
    assert not window.document.dirty
    saved_params = window.document.params
    saved_vertices = window.document.leaf.mesh.vertices_cm  # type: ignore[union-attr]
    assert window.open_model(SAMPLE_MODEL)
    window.wait_loaded()
    assert window.document.params != saved_params
    assert window.open_model(target)
    window.wait_loaded()
    assert window.document.params == saved_params
    np.testing.assert_allclose(window.document.leaf.mesh.vertices_cm, saved_vertices)  # type: ignore[union-attr]
    assert load_leaf(target).motion == saved_params
    assert str(target) in window.recent_files()


def test_unsaved_changes_prompt(questions: Any, window: MainWindow) -> None:
    window.document.set_param("helix_coupling", 2.0)
    questions.answer = QMessageBox.StandardButton.Cancel
    assert not window.open_model(SAMPLE_MODEL)
    assert questions.calls and "unsaved" in questions.calls[-1]
    assert window.document.params.helix_coupling == pytest.approx(2.0)
    questions.answer = QMessageBox.StandardButton.Discard
    assert window.open_model(SAMPLE_MODEL)
    window.wait_loaded()
    assert window.document.params.helix_coupling == pytest.approx(0.5)


def test_bad_model_file_keeps_the_current_leaf(
    tmp_path: Path, warnings: Any, window: MainWindow
) -> None:
    window.document.set_param("helix_coupling", 1.5)
    window.document.mark_saved(SAMPLE_MODEL)  # no prompt: we test the error path
    model = window.document.leaf
    bad = tmp_path / "broken.json"
    bad.write_text('{"format": "leafstudio-leaf", "version": 1, "outline_cm": [1, 2')
    assert window.open_model(bad)  # read on a thread: the report comes when it is read
    window.wait_loaded()
    assert len(warnings.calls) == 1
    assert "broken.json" in warnings.calls[0]
    assert window.document.leaf is model
    assert window.document.params.helix_coupling == pytest.approx(1.5)


def test_bad_scan_reports_and_keeps_the_leaf(
    qtbot: QtBot, tmp_path: Path, warnings: Any, window: MainWindow
) -> None:
    model = window.document.leaf
    bad = tmp_path / "not_a_scan.png"
    bad.write_bytes(b"this is not an image")
    with qtbot.waitSignal(window.builder.failed, timeout=30_000):
        window.open_scan(bad)
    assert warnings.calls and "not_a_scan.png" in warnings.calls[-1]
    assert window.document.leaf is model


def _bad_scan(kind: str, folder: Path) -> Path:
    if kind == "empty":
        path = folder / "empty.png"
        path.write_bytes(b"")
    elif kind == "truncated":
        path = folder / "truncated.jpg"
        buffer = folder / "whole.jpg"
        Image.open(SAMPLE_SCAN).convert("RGB").save(buffer, format="JPEG")
        path.write_bytes(buffer.read_bytes()[:2000])
    else:  # "no leaf": a clean white page
        path = folder / "blank_page.png"
        Image.fromarray(np.full((400, 300, 3), 250, dtype=np.uint8)).save(path)
    return path


@pytest.mark.parametrize(
    ("kind", "reason"),
    [("empty", "empty file"), ("truncated", "truncated"), ("no leaf", "no leaf")],
)
def test_bad_scan_keeps_the_leaf_and_its_unsaved_edits(
    qtbot: QtBot,
    tmp_path: Path,
    warnings: Any,
    questions: Any,
    window: MainWindow,
    kind: str,
    reason: str,
) -> None:
    window.document.set_param("helix_coupling", 1.25)  # an unsaved edit
    model = window.document.leaf
    bad = _bad_scan(kind, tmp_path)
    with qtbot.waitSignal(window.builder.failed, timeout=30_000):
        window.open_scan(bad)  # "Discard?" is answered yes: the new leaf never comes
    assert warnings.calls and bad.name in warnings.calls[-1]
    assert reason in warnings.calls[-1]  # says what is wrong
    assert window.document.leaf is model
    assert window.document.dirty
    assert window.document.params.helix_coupling == pytest.approx(1.25)


def drop(window: MainWindow, path: Path) -> QDropEvent:
    """Drag `path` over the window and drop it, as a file manager would."""
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)  # QPoint constructor
        enter = QDragEnterEvent(
            QPoint(20, 20),
            Qt.DropAction.CopyAction,
            mime,
            Qt.MouseButton.LeftButton,
            Qt.KeyboardModifier.NoModifier,
        )
    QApplication.sendEvent(window, enter)
    assert enter.isAccepted()
    event = QDropEvent(
        QPointF(20, 20),
        Qt.DropAction.CopyAction,
        mime,
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.NoModifier,
    )
    QApplication.sendEvent(window, event)
    return event


def test_drag_and_drop_a_model(
    qtbot: QtBot, tmp_path: Path, warnings: Any, window: MainWindow
) -> None:
    copy = tmp_path / "dropped.json"
    save_leaf(load_leaf(SAMPLE_MODEL), copy)
    event = drop(window, copy)
    assert event.isAccepted()
    window.wait_loaded()
    assert warnings.calls == []
    assert window.document.path == copy


def test_drag_and_drop_a_scan(qtbot: QtBot, window: MainWindow) -> None:
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        drop(window, SAMPLE_SCAN)
    assert window.document.path is None and window.document.dirty


def test_split_view_shows_two_leaves(window: MainWindow) -> None:
    window.clock.pause()
    window.clock.seek(2.0)
    window.view3d.set_split(True)
    pixels = frame(window)
    green = leaf_green(pixels)
    half = green.shape[1] // 2
    assert green[:, :half].mean() > 0.005
    assert green[:, half:].mean() > 0.005


def test_signals_follow_the_clock_and_fit_slopes(qtbot: QtBot, window: MainWindow) -> None:
    window.clock.pause()
    window.clock.seek(30.0)
    panel = window.signals_panel
    times, _ = panel.history.ordered(10.0)
    assert times[-1] == pytest.approx(30.0, abs=0.05)
    ago, _ = panel.curves["Nx"].getData()  # plotted against time relative to now
    assert ago[-1] == pytest.approx(0.0, abs=0.05)
    assert ago[-1] - ago[0] == pytest.approx(10.0, abs=0.05)
    # Fixed ranges: the axes do not scroll, and every plotted sample lies inside them.
    for plot, names in ((panel.noise_plot, SERIES[:3]), (panel.pose_plot, SERIES[3:])):
        (x0, x1), (y0, y1) = plot.viewRange()
        assert (x0, x1) == pytest.approx((-10.0, 0.0))
        for name in names:
            x, y = panel.curves[name].getData()
            assert x.min() >= x0 - 1e-9 and x.max() <= x1 + 1e-9
            assert y.min() >= y0 and y.max() <= y1
    window.signals_panel.update_spectra()
    slopes = window.signals_panel.fitted_slopes
    assert all(np.isfinite(slopes))
    expected = [2 * window.document.params.channel_x.hurst + 1]
    assert abs(slopes[0] - expected[0]) < 1.2
    window.clock.step()
    times, _ = panel.history.ordered(10.0)
    assert times[-1] == pytest.approx(30.0 + 1 / 30, abs=0.03)
    assert panel.noise_plot.viewRange()[0] == pytest.approx([-10.0, 0.0])


def test_measurements_copy(window: MainWindow) -> None:
    text = window.scan_panel.copy_measurements()
    assert "Blade length\t" in text
    assert QApplication.clipboard().text() == text


def test_export_gltf(tmp_path: Path, window: MainWindow) -> None:
    target = tmp_path / "leaf.glb"
    assert window.export_to(target, seconds=1.0, fps=10.0)
    assert target.read_bytes()[:4] == b"glTF"


def test_layout_is_remembered(qtbot: QtBot, window: MainWindow) -> None:
    window.docks["dock_signals"].hide()
    window.save_layout()
    second = MainWindow()
    qtbot.addWidget(second)
    second.show()
    qtbot.waitExposed(second)
    assert not second.docks["dock_signals"].isVisible()
    second.clock.pause()


def test_document_signals(qtbot: QtBot) -> None:
    doc = LeafDocument()
    doc.open_model(load_leaf(SAMPLE_MODEL), SAMPLE_MODEL)
    with qtbot.waitSignal(doc.params_changed) as blocker:
        doc.set_param("channel_roll.phase_s", 4.0)
    assert blocker.args == ["channel_roll.phase_s"]
    with pytest.raises(ValueError, match="hurst"):
        doc.set_param("channel_x.hurst", 1.5)
    composed = doc.compose()
    assert composed is not None and composed.motion.channel_roll.phase_s == 4.0
    assert composed is not doc.compose()  # composed afresh: reading changes nothing
    assert doc.leaf is not None and doc.leaf.motion.channel_roll.phase_s != 4.0


def test_open_scan_menu_action(
    qtbot: QtBot, monkeypatch: pytest.MonkeyPatch, window: MainWindow
) -> None:
    monkeypatch.setattr(QFileDialog, "getOpenFileName", lambda *_a, **_k: (str(SAMPLE_SCAN), ""))
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.action_open_scan.trigger()
    assert window.document.leaf is not None
    assert window.document.leaf.source.path is not None
    assert Path(window.document.leaf.source.path).name == SAMPLE_SCAN.name
    assert window.scan_panel.contour.getData()[0] is not None


def test_the_scan_fills_its_panel_once_the_window_is_laid_out(
    qtbot: QtBot, window: MainWindow
) -> None:
    # The leaf (and its scan) arrived before the window was shown: the panel's view still
    # fits the scan to the panel as laid out, and again after a resize (the margin is the
    # fit's padding and the landmark dots; a view fitted to the panel's first, small size
    # showed the scan at 0.31 of it).
    panel = window.scan_panel

    def fill() -> float:
        (x0, x1), (y0, y1) = panel.plot.getViewBox().viewRange()
        rect = panel.image.boundingRect()
        return max(rect.width() / (x1 - x0), rect.height() / (y1 - y0))

    qtbot.waitUntil(lambda: fill() > 0.8, timeout=5_000)
    window.resize(window.width() - 200, window.height() + 100)
    qtbot.waitUntil(lambda: fill() > 0.8, timeout=5_000)


@pytest.mark.slow
def test_a_changed_setting_rebuilds_by_itself(qtbot: QtBot, window: MainWindow) -> None:
    vertices_before = len(window.document.leaf.landmarks.polygon_px)  # type: ignore[union-attr]
    started: list[str] = []
    window.builder.started.connect(started.append)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.scan_panel.spin_tolerance.setValue(2.0)  # coarse outline: fewer vertices
    assert len(window.document.leaf.landmarks.polygon_px) < vertices_before  # type: ignore[union-attr]
    assert window.builder.settings.tolerance_mm == pytest.approx(2.0)
    qtbot.wait(2 * REBUILD_DELAY_MS)
    assert len(started) == 1  # one change, one re-run
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.scan_panel.rebuild()  # the button does it on demand


def test_the_full_resolution_switch_rebuilds_with_it(qtbot: QtBot, window: MainWindow) -> None:
    started: list[str] = []
    window.builder.started.connect(started.append)
    assert not window.builder.settings.full_resolution
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.scan_panel.check_full_resolution.setChecked(True)
    assert window.builder.settings.full_resolution
    qtbot.wait(2 * REBUILD_DELAY_MS)
    assert len(started) == 1  # one toggle, one re-run


def test_main_opens_the_sample(
    qtbot: QtBot, monkeypatch: pytest.MonkeyPatch, questions: Any
) -> None:
    seen: list[MainWindow] = []
    # main() ends in QApplication.exec(); run it as a local event loop instead, because
    # QApplication.quit() leaves Qt's "quit now" flag set and every later test's event loop
    # would then return at once.
    loop = QEventLoop()
    monkeypatch.setattr(QApplication, "exec", lambda *_a: loop.exec())

    def finish() -> None:
        for widget in QApplication.topLevelWidgets():
            if isinstance(widget, MainWindow) and widget.isVisible():
                seen.append(widget)
                widget.clock.pause()
        loop.quit()

    QTimer.singleShot(1500, finish)
    assert main([]) == 0
    assert seen and seen[-1].document.path == SAMPLE_MODEL
    # main() destroys its window before returning (not the interpreter's shutdown).
    assert not any(shiboken6.isValid(win) for win in seen)
    assert main(["a", "b"]) == 2


def test_export_still_renders_the_view_to_png(
    qtbot: QtBot, tmp_path: Path, window: MainWindow
) -> None:
    target = tmp_path / "still.png"
    window.clock.pause()
    with qtbot.waitSignal(window.exporter.finished, timeout=60_000):
        assert window.export_still_to(target, (320, 200))
    with Image.open(target) as image:
        assert image.size == (320, 200)
        pixels = np.asarray(image.convert("RGB"))
    assert leaf_green(pixels).mean() > 0.01  # the leaf is in the picture
    assert "Exported still.png" in window.statusBar().currentMessage()


def test_export_clip_writes_every_frame(qtbot: QtBot, tmp_path: Path, window: MainWindow) -> None:
    target = tmp_path / "clip.gif"
    stages: list[str] = []
    window.exporter.progress.connect(lambda _f, stage: stages.append(stage))
    with qtbot.waitSignal(window.exporter.finished, timeout=120_000):
        assert window.export_clip_to(target, seconds=1.0, fps=8.0, size=(160, 120))
    with Image.open(target) as image:
        assert image.size == (160, 120)
        assert image.n_frames == 8
    assert any(stage.startswith("Rendering frame") for stage in stages)


def test_export_to_a_missing_folder_reports_and_keeps_the_leaf(
    qtbot: QtBot, tmp_path: Path, warnings: Any, window: MainWindow
) -> None:
    model = window.document.leaf
    target = tmp_path / "no such folder" / "still.png"
    with qtbot.waitSignal(window.exporter.failed, timeout=60_000):
        window.export_still_to(target, (64, 64))
    assert warnings.calls and "still.png" in warnings.calls[-1]
    assert window.document.leaf is model
    assert not target.exists()


def _two_leaf_scan(path: Path) -> tuple[int, int]:
    """A scan of a big leaf (left) and a small one (right); returns their tissue areas, px."""
    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

    scan = ScanSpec(dpi=60.0)
    big = synthesize_scan(LeafSpec(), scan, rng=1)
    small = synthesize_scan(LeafSpec(blade_length_cm=6.0, blade_width_cm=3.5), scan, rng=2)
    height = max(big.image_rgb.shape[0], small.image_rgb.shape[0])

    def padded(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
        out = np.full((height, image.shape[1], 3), 255, dtype=np.uint8)
        out[: image.shape[0]] = image
        return out

    Image.fromarray(np.hstack([padded(big.image_rgb), padded(small.image_rgb)])).save(
        path, dpi=(60, 60)
    )
    return int(big.mask.sum()), int(small.mask.sum())


def test_click_picks_the_leaf_under_the_cursor(
    qtbot: QtBot, tmp_path: Path, window: MainWindow
) -> None:
    scan = tmp_path / "two_leaves.png"
    big_px, small_px = _two_leaf_scan(scan)
    window.document.mark_saved(SAMPLE_MODEL)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.open_scan(scan)
    by_default = window.document.leaf
    assert by_default is not None  # the largest leaf
    width = Image.open(scan).size[0]
    assert by_default.landmarks.tip_px[1] < width / 2

    panel = window.scan_panel
    panel.button_pick.setChecked(True)
    # Click the middle of the small leaf's bounding box, as the user would on screen.
    with Image.open(scan) as image:
        right = np.asarray(image.convert("L"))[:, width // 2 :] < 200
    rows, cols = np.nonzero(right)
    target = QPointF(width // 2 + float(np.median(cols)), float(np.median(rows)))
    scene = panel.plot.getViewBox().mapViewToScene(target)
    where = panel.plot.mapFromScene(scene)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        qtbot.mouseClick(panel.plot.viewport(), Qt.MouseButton.LeftButton, pos=where)
    picked = window.document.leaf
    assert picked is not None and picked is not by_default
    assert picked.landmarks.tip_px[1] > width / 2  # the right-hand leaf
    assert not panel.button_pick.isChecked()  # one click, one pick
    ratio = picked.measurements.tissue_area / by_default.measurements.tissue_area
    assert ratio == pytest.approx(small_px / big_px, rel=0.05)


def test_the_view_bends_the_blade_of_a_leaf_whose_motion_deforms_it(
    qtbot: QtBot, window: MainWindow
) -> None:
    """The sample's motion bends its blade: once the blade's noise is drawn (on its own
    thread), the 3D view draws the bent leaf; the same instant with the blade switched off
    is the paper's rigid leaf, another picture."""
    from leafstudio.gui.live_motion import blade_ready

    params = window.document.params
    assert params.deform.enabled
    window.clock.pause()
    window.clock.seek(7.0)
    strong = params.deform.with_changes(bend_rad=0.7, fold_rad=0.5)
    window.document.set_params(params.with_changes(deform=strong), "Bend")
    qtbot.waitUntil(lambda: window.view3d._live.params.deform == strong, timeout=20_000)
    qtbot.waitUntil(lambda: blade_ready(window.view3d._live.params, 7.0, 7.0), timeout=30_000)
    qtbot.wait(100)
    bent = frame(window)
    window.document.set_params(
        window.document.params.with_changes(deform=strong.with_changes(enabled=False)), "Flat"
    )
    qtbot.waitUntil(lambda: not window.view3d._live.params.deform.enabled, timeout=20_000)
    qtbot.wait(100)
    flat = frame(window)
    changed = np.abs(bent.astype(int) - flat.astype(int)).sum(axis=2) > 30
    assert changed.mean() > 0.005  # the blade's silhouette and shading moved
    assert leaf_green(bent).sum() > 0 and leaf_green(flat).sum() > 0
