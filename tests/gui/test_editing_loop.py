"""The editing loop keeps every edit and stays live (issue 11): real windows, worker and GL."""

from __future__ import annotations

import math
import shutil
import warnings as warnings_module
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication
from pytestqt.qtbot import QtBot

from leafstudio.gui.live_motion import HISTORY_S, noise_ready
from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.scan_panel import REBUILD_DELAY_MS
from leafstudio.io import load_leaf, save_leaf
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.gui

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"
SAMPLE_SCAN = samples_dir() / "cornus_sample_scan.png"


def _close(win: MainWindow) -> None:
    win.builder.wait(30_000)
    win.clock.pause()
    win.close_without_asking()


def _spin(win: MainWindow, path: str):  # type: ignore[no-untyped-def]
    spin = win.params_panel.bindings[path].spin
    assert spin is not None
    return spin


@pytest.mark.slow
def test_an_edit_made_while_digitizing_is_kept_with_its_undo(
    qtbot: QtBot, window: MainWindow
) -> None:
    before = window.document.params.max_angle_x_rad
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.open_scan(SAMPLE_SCAN)
        assert window.builder.busy
        _spin(window, "max_angle_x_rad").setValue(21.5)  # the user goes on editing meanwhile
    assert window.document.params.max_angle_x_rad == pytest.approx(math.radians(21.5))
    assert window.document.scan == SAMPLE_SCAN and window.document.dirty
    assert window.document.undo_stack.canUndo()
    window.action_undo.trigger()
    assert window.document.params.max_angle_x_rad == pytest.approx(before)


def test_the_worker_is_sent_no_motion_parameters(window: MainWindow) -> None:
    from leafstudio.gui.tasks import build_task

    assert "motion" not in build_task.__code__.co_varnames[: build_task.__code__.co_argcount]


@pytest.mark.slow
def test_a_changed_tolerance_rebuilds_keeping_the_wind_and_is_undoable(
    qtbot: QtBot, window: MainWindow
) -> None:
    window.document.set_param("helix_coupling", 1.75)
    vertices_before = len(window.document.leaf.landmarks.polygon_px)  # type: ignore[union-attr]
    generation = window.document.generation
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.scan_panel.spin_tolerance.setValue(2.0)  # re-runs after REBUILD_DELAY_MS
    assert window.document.generation == generation + 1
    assert len(window.document.leaf.landmarks.polygon_px) < vertices_before  # type: ignore[union-attr]
    assert window.document.params.helix_coupling == pytest.approx(1.75)
    assert window.action_undo.text().endswith("Change Tolerance")
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.action_undo.trigger()  # the old tolerance, digitized again
    assert window.scan_panel.spin_tolerance.value() == 0.0  # "auto" again
    assert window.document.settings.tolerance_mm is None
    assert len(window.document.leaf.landmarks.polygon_px) == vertices_before  # type: ignore[union-attr]
    assert window.document.params.helix_coupling == pytest.approx(1.75)
    assert window.action_undo.text().endswith("Change a helix")  # the wind's history is whole
    window.action_undo.trigger()
    assert window.document.params.helix_coupling == pytest.approx(0.5)
    assert REBUILD_DELAY_MS < 1000


@pytest.mark.slow
def test_picking_a_leaf_is_an_undo_step(qtbot: QtBot, window: MainWindow) -> None:
    leaf = window.document.leaf
    assert leaf is not None
    row, col = (float(v) for v in leaf.landmarks.junction_px)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.scan_panel.rebuild(pick=(row, col))
    assert window.document.settings.pick == (row, col)
    assert window.action_undo.text().endswith("Pick leaf")
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.action_undo.trigger()
    assert window.document.settings.pick is None


def test_a_parameter_change_in_the_turn_a_leaf_arrives_still_shows_the_new_leaf(
    qtbot: QtBot, window: MainWindow
) -> None:
    def edit_now(*_args: object) -> None:
        window.document.set_param("helix_coupling", -1.0)  # same event-loop turn as the leaf

    window.builder.built.connect(edit_now)
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        window.open_scan(SAMPLE_SCAN)
    generation = window.document.generation
    qtbot.waitUntil(lambda: window.view3d.drawn_generation == generation, timeout=10_000)
    assert window.view3d.renderer is not None
    assert window.view3d.renderer.model is window.document.leaf
    frames = window.view3d.frames_drawn
    qtbot.waitUntil(lambda: window.view3d.frames_drawn > frames + 5, timeout=10_000)
    assert window.view3d.drawn_generation == window.document.generation  # and it stays


def test_a_new_hurst_is_prepared_off_the_gui_thread_while_the_old_wind_plays(
    qtbot: QtBot, window: MainWindow
) -> None:
    window.document.set_param("channel_x.period_s", 60.0)
    window.live.settle()
    old = window.live.params
    ready_when_shown: list[bool] = []

    def on_shown(_field: str) -> None:
        t = window.clock.time_s
        ready_when_shown.append(noise_ready(window.live.params, t - HISTORY_S, t))

    window.live.changed.connect(on_shown)
    window.document.set_param("channel_x.hurst", 0.3141)
    # The document has the new H at once; the views keep drawing the old wind meanwhile.
    assert window.document.params.channel_x.hurst == pytest.approx(0.3141)
    assert window.live.params == old and window.live.pending
    frames = window.view3d.frames_drawn
    qtbot.waitUntil(lambda: not window.live.pending, timeout=30_000)
    assert window.view3d.frames_drawn > frames  # the view kept drawing
    assert window.live.params.channel_x.hurst == pytest.approx(0.3141)
    assert ready_when_shown == [True]  # its noise was all there: the GUI thread drew none


def test_the_signals_refill_is_throttled_and_the_last_value_wins(
    qtbot: QtBot, window: MainWindow
) -> None:
    qtbot.wait(300)
    refills = window.signals_panel.refills
    for step in range(20):
        window.document.set_param("max_angle_x_rad", math.radians(5 + step))
    qtbot.wait(400)
    assert window.signals_panel.refills - refills <= 2
    assert window.signals_panel.history.params == window.document.params
    _times, data = window.signals_panel.history.ordered(1.0)
    wx = window.document.params.max_angle_x_rad
    np.testing.assert_allclose(data[3], np.degrees(wx * data[0]), rtol=1e-9, atol=1e-9)


def test_ctrl_s_on_the_bundled_sample_saves_a_copy_elsewhere(
    qtbot: QtBot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, window: MainWindow
) -> None:
    original = SAMPLE_MODEL.read_bytes()
    asked: list[Path] = []
    target = tmp_path / "my_leaf.json"

    def ask(suggested: Path) -> Path | None:
        asked.append(suggested)
        return target

    monkeypatch.setattr(window, "ask_save_path", ask)
    assert window.document.read_only
    window.document.set_param("helix_coupling", 2.5)
    # Xvfb has no window manager to activate windows, and shortcuts need an active one.
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)
        QApplication.setActiveWindow(window)
    window.view3d.setFocus()
    QTest.keyClick(window.view3d, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)
    assert len(asked) == 1
    assert not asked[0].resolve().is_relative_to(samples_dir().resolve())
    assert asked[0].suffix == ".json" and asked[0].stem == SAMPLE_MODEL.stem
    assert SAMPLE_MODEL.read_bytes() == original  # the sample is untouched
    assert window.document.path == target and not window.document.dirty
    assert load_leaf(target).motion.helix_coupling == pytest.approx(2.5)
    window.document.set_param("helix_coupling", 3.0)
    QTest.keyClick(window.view3d, Qt.Key.Key_S, Qt.KeyboardModifier.ControlModifier)
    assert len(asked) == 1  # the user's own file now: saved in place
    assert load_leaf(target).motion.helix_coupling == pytest.approx(3.0)


def test_a_read_only_model_file_saves_as_a_copy(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, window: MainWindow
) -> None:
    folder = tmp_path / "models"
    folder.mkdir()
    model = folder / "leaf.json"
    save_leaf(load_leaf(SAMPLE_MODEL), model)
    texture_files = sorted(p.name for p in folder.iterdir())
    model.chmod(0o444)
    asked: list[Path] = []
    monkeypatch.setattr(window, "ask_save_path", lambda s: asked.append(s) or None)
    assert window.open_model(model)
    window.wait_loaded()
    window.document.set_param("helix_coupling", 2.0)
    assert not window.save()  # the dialog was cancelled: nothing written
    assert len(asked) == 1
    assert sorted(p.name for p in folder.iterdir()) == texture_files
    assert load_leaf(model).motion.helix_coupling == pytest.approx(0.5)
    model.chmod(0o644)


def test_no_typed_or_loaded_value_raises_in_a_slot(
    qtbot: QtBot, tmp_path: Path, window: MainWindow
) -> None:
    params = window.document.params
    binding = window.params_panel.bindings["max_angle_x_rad"]
    messages: list[str] = []
    window.params_panel.rejected.connect(messages.append)
    for hostile in (math.inf, -math.inf, math.nan):
        binding._on_spin(hostile)  # what a slot could be handed
    assert window.document.params == params
    assert len(messages) == 3 and "Wx swing" in messages[0]
    assert "Wx swing" in window.statusBar().currentMessage()
    binding._on_spin(1e308)  # clamped to the box's range, not raised
    assert window.document.params.max_angle_x_rad == pytest.approx(math.pi / 2)
    # A model with a 64-bit seed loads, shows exactly, and edits on.
    huge = 2**62 + 12345
    model = load_leaf(SAMPLE_MODEL)
    channel = model.motion.channel_y.__class__(0.6, 4.0, 0.0, huge, "rmd")
    path = tmp_path / "huge_seed.json"
    motion = model.motion.with_changes(channel_y=channel)
    save_leaf(model.__class__(**{**model.__dict__, "motion": motion}), path)
    assert window.open_model(path)
    window.wait_loaded()
    seed_box = _spin(window, "channel_y.seed")
    assert seed_box.value() == huge
    seed_box.setValue(huge + 1)
    assert window.document.params.channel_y.seed == huge + 1


def test_undo_texts_name_the_field(window: MainWindow) -> None:
    _spin(window, "max_angle_x_rad").setValue(12.0)
    assert window.action_undo.text().replace("&", "") == "Undo Change Wx swing"
    _spin(window, "channel_roll.hurst").setValue(0.42)
    assert window.action_undo.text().replace("&", "") == "Undo Change NR H"
    window.action_undo.trigger()
    assert window.action_redo.text().replace("&", "") == "Redo Change NR H"


def test_the_scale_box_steps_from_the_found_scale_not_from_one(window: MainWindow) -> None:
    spin = window.scan_panel.spin_px_per_cm
    assert spin.value() == spin.minimum()  # "auto"
    spin.stepBy(1)
    found = window.document.leaf.scale.px_per_cm  # type: ignore[union-attr]
    assert found is not None
    assert spin.value() == pytest.approx(round(found, spin.decimals()))


def test_the_helix_comparison_labels_its_two_leaves(qtbot: QtBot, window: MainWindow) -> None:
    left, right = window.view3d.split_labels
    assert not left.isVisible()
    window.action_split.trigger()
    assert left.isVisible() and right.isVisible()
    assert "a = 0.50" in left.text() and "a = 0 " in right.text() + " "
    assert left.geometry().right() < right.geometry().left()
    window.document.set_param("helix_coupling", 1.25)
    qtbot.waitUntil(lambda: "a = 1.25" in left.text(), timeout=5000)


def test_every_measurement_can_be_scrolled_into_view_at_the_default_size(
    window: MainWindow,
) -> None:
    table = window.scan_panel.table
    rows = table.rowCount()
    assert rows >= 9
    last = rows - 1
    # At the default size the scan takes most of the dock: the last rows are below the fold
    # and the table scrolls to them (it does not cut them off).
    assert table.rowViewportPosition(last) + table.rowHeight(last) > table.viewport().height()
    assert table.verticalScrollBar().isVisible()
    table.scrollToBottom()
    assert table.rowViewportPosition(last) >= 0
    assert table.rowViewportPosition(last) + table.rowHeight(last) <= table.viewport().height()


def test_digitizing_on_a_fresh_start_shows_the_scan_and_a_state(
    qtbot: QtBot, warnings: Any, questions: Any, tmp_path: Path
) -> None:
    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

    # A scan the worker has not digitized yet (one it has is rebuilt from what it kept,
    # too fast for progress in steps).
    scan = tmp_path / "fresh_leaf.png"
    write_scan(synthesize_scan(LeafSpec(), ScanSpec(dpi=300), rng=21), scan, dpi=300)
    win = MainWindow()
    qtbot.addWidget(win)
    win.show()
    qtbot.waitExposed(win)
    stages: list[str] = []
    win.builder.progress.connect(lambda _f, stage: stages.append(stage))
    with qtbot.waitSignal(win.document.leaf_changed, timeout=60_000):
        win.open_path(scan)
        assert win.view3d.status_label.isVisible()
        assert "Digitizing" in win.view3d.status_label.text()
        assert "digitizing" in win.scan_panel.status.text()
    assert not win.view3d.status_label.isVisible()
    assert win.scan_panel.status.text() == scan.name  # no longer "digitizing…"
    assert win.scan_panel.image.image is not None
    assert len(set(stages)) >= 2  # the progress says where it is, in steps
    _close(win)


def test_a_packaged_copy_of_the_sample_counts_as_read_only(tmp_path: Path) -> None:
    from leafstudio.gui.main_window import is_read_only

    assert is_read_only(SAMPLE_MODEL)
    mine = tmp_path / "copy.json"
    shutil.copy(SAMPLE_MODEL, mine)
    assert not is_read_only(mine)
    mine.chmod(0o444)
    assert is_read_only(mine)


def test_the_wind_strength_box_rebases_after_an_undo(window: MainWindow) -> None:
    panel = window.params_panel
    dx = window.document.params.max_shift_x_cm
    panel.spin_wind_strength.setValue(10)
    assert window.document.params.max_shift_x_cm == pytest.approx(dx * 0.1)
    window.action_undo.trigger()
    assert window.document.params.max_shift_x_cm == pytest.approx(dx)
    assert panel.spin_wind_strength.value() == 100  # it shows what now is, not the undone 10
    panel.spin_wind_strength.setValue(300)
    assert window.document.params.max_shift_x_cm == pytest.approx(dx * 3.0)  # not 30x


def test_a_shift_the_model_holds_is_shown_as_it_is(window: MainWindow) -> None:
    window.document.set_param("max_shift_x_cm", 75.0)  # beyond the slider's useful range
    assert _spin(window, "max_shift_x_cm").value() == pytest.approx(75.0)
    slider = window.params_panel.bindings["max_shift_x_cm"].slider
    assert slider is not None and slider.value() == slider.maximum()
    _spin(window, "max_shift_x_cm").setValue(20.0)  # and the user can bring it back
    assert window.document.params.max_shift_x_cm == pytest.approx(20.0)


def test_the_shortest_period_is_prepared_and_shown(qtbot: QtBot, window: MainWindow) -> None:
    from leafstudio.noise.channel import MIN_PERIOD_S

    window.document.set_param("channel_x.period_s", MIN_PERIOD_S)  # 600 segments a minute
    qtbot.waitUntil(lambda: not window.live.pending, timeout=60_000)
    assert window.live.params.channel_x.period_s == MIN_PERIOD_S
    with pytest.raises(ValueError, match="period_s"):
        window.document.set_param("channel_x.period_s", MIN_PERIOD_S / 10)
    with pytest.raises(ValueError, match="phase_s"):
        window.document.set_param("channel_x.phase_s", 1e308)


def test_a_model_is_read_off_the_gui_thread_and_a_fifo_cannot_freeze_it(
    qtbot: QtBot, tmp_path: Path, warnings: Any, monkeypatch: pytest.MonkeyPatch, window: MainWindow
) -> None:
    import os
    import threading

    import leafstudio.gui.main_window as main_window

    threads: list[str] = []

    def reading(path: Path):  # type: ignore[no-untyped-def]
        threads.append(threading.current_thread().name)
        return load_leaf(path)  # the real loader, on whatever thread calls it

    monkeypatch.setattr(main_window, "load_leaf", reading)
    with qtbot.waitSignal(window.model_opened, timeout=30_000):
        assert window.open_model(SAMPLE_MODEL)
        assert window.loading
    assert threads and threads[0] != threading.main_thread().name
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    leaf = window.document.leaf
    frames = window.view3d.frames_drawn
    with qtbot.waitSignal(window.open_failed, timeout=10_000) as failed:
        assert window.open_model(fifo)
    assert failed.args is not None and "pipe.json" in failed.args[0]
    assert warnings.calls and "pipe.json" in warnings.calls[-1]
    assert window.document.leaf is leaf  # nothing changed
    qtbot.waitUntil(lambda: window.view3d.frames_drawn > frames, timeout=5000)
