"""The Plant mode end to end (issue 17): real windows on Xvfb, real GL, real files."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from PySide6.QtGui import QImage
from PySide6.QtWidgets import QMessageBox, QSlider
from pytestqt.qtbot import QtBot

from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.plant_window import PlantWindow, is_plant_file
from leafstudio.io import load_leaf, load_plant
from leafstudio.motion.coherent import plant_poses
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.gui

SAMPLE_PLANT = samples_dir() / "cornus_sample_plant.json"
SAMPLE_LEAF_NAME = "cornus_sample_leaf.json"


def rgb(image: QImage) -> npt.NDArray[np.uint8]:
    image = image.convertToFormat(QImage.Format.Format_RGBA8888)
    rows = np.frombuffer(image.constBits(), dtype=np.uint8, count=image.sizeInBytes())
    rows = rows.reshape(image.height(), image.bytesPerLine())
    return rows[:, : image.width() * 4].reshape(image.height(), image.width(), 4)[..., :3].copy()


def green_fraction(plant_win: PlantWindow) -> float:
    """The share of the view's pixels that are leaf-green (green well above red and blue)."""
    p = rgb(plant_win.view.grabFramebuffer()).astype(int)
    r, g, b = p[..., 0], p[..., 1], p[..., 2]
    return float(((g > r + 12) & (g > b + 12)).mean())


def slider(plant_win: PlantWindow, path: str) -> QSlider:
    found = plant_win.params_panel.bindings[path].slider
    assert found is not None
    return found


@pytest.fixture
def plant_win(qtbot: QtBot, window: MainWindow) -> Iterator[PlantWindow]:
    """A plant window with a new plant of the sample leaf, shown, a frame drawn."""
    assert window.plant_mode.action_new_plant.isEnabled()
    assert window.plant_mode.new_plant()
    win = window.plant_mode.window
    assert win is not None
    qtbot.waitExposed(win)
    qtbot.waitUntil(
        lambda: win.view.frames_drawn > 0 and win.view.drawn_counts != (), timeout=20_000
    )
    yield win
    win.clock.pause()


def test_new_plant_draws_every_leaf_of_the_sample(plant_win: PlantWindow) -> None:
    plant = plant_win.document.plant
    assert plant is not None and len(plant.leaves) == 24
    assert plant_win.view.drawn_counts == (24,)
    many = green_fraction(plant_win)
    assert set(plant_win.view.gl_errors) == {"GL_NO_ERROR"}
    assert many > 0.005, f"only {many:.2%} leaf-green pixels: the plant is not drawn"
    plant_win.document.set_param("generator.node_count", 1)
    plant_win.view.repaint()
    assert plant_win.view.drawn_counts == (1,)
    one = green_fraction(plant_win)
    assert 0 < one < many / 4, f"one leaf {one:.3%} vs 24 leaves {many:.3%}"


def test_a_slider_drag_regenerates_and_undo_gives_the_exact_plant(plant_win: PlantWindow) -> None:
    document = plant_win.document
    before = document.plant
    assert before is not None
    nodes = slider(plant_win, "generator.node_count")
    for position in (100, 200, 300):  # one drag: one undo step
        nodes.setValue(position)
    after = document.plant
    assert after is not None
    spin = plant_win.params_panel.bindings["generator.node_count"].spin
    assert spin is not None
    assert len(after.leaves) == round(spin.value()) != len(before.leaves)
    assert after.generator is not None and after.generator.node_count == len(after.leaves)
    assert document.undo_stack.count() == 1
    plant_win.view.repaint()
    assert plant_win.view.drawn_counts == (len(after.leaves),)
    plant_win.action_undo.trigger()
    assert document.plant == before
    assert spin.value() == 24  # the controls follow the undo
    plant_win.action_redo.trigger()
    assert document.plant == after


def test_save_then_open_gives_an_equal_plant_and_never_overwrites(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, plant_win: PlantWindow
) -> None:
    occupied = tmp_path / SAMPLE_LEAF_NAME  # someone else's file of the leaf's name
    occupied.write_text("not mine", encoding="utf-8")
    target = tmp_path / "shoot.json"
    asked: list[Path] = []
    monkeypatch.setattr(plant_win, "ask_save_path", lambda s: asked.append(s) or target)
    plant_win.document.set_param("coherent.own_share", 0.6)
    assert plant_win.document.dirty
    assert plant_win.save()  # new: Save asks where
    assert asked and not plant_win.document.dirty
    assert occupied.read_text(encoding="utf-8") == "not mine"
    copy = tmp_path / "cornus_sample_leaf-2.json"  # the bundled leaf, copied beside the plant
    assert copy.is_file() and load_leaf(copy).outline_cm.shape[0] > 0
    saved = plant_win.document.plant
    assert saved is not None and {leaf.model for leaf in saved.leaves} == {copy.name}
    assert load_plant(target) == saved
    assert is_plant_file(target) and not is_plant_file(copy)
    plant_win.document.set_param("generator.seed", 5)
    assert plant_win.open_plant(target)  # questions answer Discard
    assert plant_win.document.plant == saved
    assert plant_win.document.path == target and not plant_win.document.dirty


def test_an_edited_leaf_goes_into_the_plant_as_shown(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, window: MainWindow, plant_win: PlantWindow
) -> None:
    window.document.set_param("helix_coupling", 0.37)  # an unsaved edit of the leaf
    assert plant_win.new_from_leaf()
    assert plant_win.document.source(SAMPLE_LEAF_NAME) is None  # not saved as it is
    assert plant_win.save_to(tmp_path / "plant.json")
    written = load_leaf(tmp_path / SAMPLE_LEAF_NAME)
    assert written.motion == window.document.params  # the edit is kept in the copy
    assert window.document.dirty  # and the leaf's own document still asks


def test_a_broken_file_or_a_failed_save_is_named_and_the_plant_stays(
    tmp_path: Path, warnings: Any, plant_win: PlantWindow
) -> None:
    plant_win.document.set_param("stem.radius_cm", 0.5)
    before = plant_win.document.plant
    broken = tmp_path / "broken_plant.json"
    broken.write_text(SAMPLE_PLANT.read_text(encoding="utf-8")[:900], encoding="utf-8")
    assert not plant_win.open_plant(broken)
    assert warnings.calls and str(broken) in warnings.calls[-1]
    nowhere = tmp_path / "no such folder" / "plant.json"
    assert not plant_win.save_to(nowhere)
    assert str(nowhere) in warnings.calls[-1] and not nowhere.parent.exists()
    assert plant_win.document.plant == before
    assert plant_win.document.path is None
    assert plant_win.document.dirty and plant_win.document.undo_stack.count() == 1


def test_closing_with_unsaved_changes_asks(
    qtbot: QtBot, questions: Any, plant_win: PlantWindow
) -> None:
    plant_win.document.set_param("generator.petiole_angle_rad", 1.0)
    questions.answer = QMessageBox.StandardButton.Cancel
    calls = len(questions.calls)
    assert not plant_win.close()
    assert plant_win.isVisible() and "unsaved" in questions.calls[calls]
    assert plant_win.document.plant is not None
    questions.answer = QMessageBox.StandardButton.Discard
    assert plant_win.close()
    assert not plant_win.isVisible()
    # Discarded means gone: nothing unsaved is left, so a new plant asks nothing more.
    assert plant_win.document.plant is None and not plant_win.document.dirty
    calls = len(questions.calls)
    assert plant_win.new_from_leaf()
    assert len(questions.calls) == calls and plant_win.document.plant is not None


def test_the_signals_are_the_chosen_leafs_in_the_coherent_wind(plant_win: PlantWindow) -> None:
    plant = plant_win.document.plant
    assert plant is not None
    attach = np.stack([leaf.attach_cm for leaf in plant.leaves])
    seeds = np.array([leaf.seed for leaf in plant.leaves])
    plotted = {}
    for index in (3, 17):
        plant_win.params_panel.choose_leaf(index)
        assert plant_win.chosen_leaf == index
        plant_win.signals_panel.refill()
        times, data = plant_win.signals_panel.history.ordered()
        assert times.size > 1000
        pose = plant_poses(
            plant.motion, attach, seeds, times, plant.coherent, frames=plant.frames()
        )
        for row, noise in enumerate((pose.noise_x, pose.noise_y, pose.noise_roll)):
            np.testing.assert_allclose(data[row], noise[:, index], rtol=0, atol=1e-12)
        np.testing.assert_allclose(data[5], np.degrees(pose.roll_rad[:, index]), atol=1e-9)
        plotted[index] = data[:3]
    difference = np.abs(plotted[3] - plotted[17]).mean()
    assert difference > 0.05, f"two leaves' signals differ by {difference:.3f} only"


def test_a_plant_file_opens_in_plant_mode_from_a_bare_window(
    qtbot: QtBot, monkeypatch: pytest.MonkeyPatch, tmp_path: Path, questions: Any, warnings: Any
) -> None:
    main = MainWindow()
    qtbot.addWidget(main)
    assert main.document.leaf is None
    assert not main.plant_mode.action_new_plant.isEnabled()  # no leaf: no New Plant
    assert main.open_path(SAMPLE_PLANT)  # what a drop or `leafstudio PLANT.json` does
    plant_win = main.plant_mode.window
    assert plant_win is not None and plant_win.isVisible()
    assert plant_win.document.plant == load_plant(SAMPLE_PLANT)
    assert plant_win.document.read_only and not plant_win.document.dirty
    asked: list[Path] = []
    monkeypatch.setattr(plant_win, "ask_save_path", lambda s: asked.append(s))
    assert not plant_win.save()  # the bundled sample is never overwritten: Save asks
    assert asked and asked[0].parent != SAMPLE_PLANT.parent
    plant_win.clock.pause()
    main.clock.pause()
    assert main.close()
    assert not plant_win.isVisible()


def test_the_leaf_rests_while_the_plant_animates(qtbot: QtBot, window: MainWindow) -> None:
    """Two live 3D views would share the rasteriser: the main window's leaf pauses while the
    plant window is open and plays again once it closes (only if it was playing)."""
    window.clock.play()
    assert window.plant_mode.new_plant()
    win = window.plant_mode.window
    assert win is not None
    qtbot.waitExposed(win)
    assert win.clock.playing and not window.clock.playing
    assert win.close_without_asking()
    assert window.clock.playing and not win.clock.playing
    window.clock.pause()  # a paused leaf stays paused through the plant window
    assert window.plant_mode.new_plant()
    qtbot.waitExposed(win)
    assert win.close_without_asking()
    assert not window.clock.playing


def test_plant_files_join_the_recent_files_and_reopen_in_plant_mode(
    tmp_path: Path, window: MainWindow, plant_win: PlantWindow
) -> None:
    target = tmp_path / "branch.json"
    assert plant_win.save_to(target)
    assert window.recent_files()[0] == str(target)
    titles = [action.toolTip() for action in window.menu_recent.actions()]
    assert titles[0] == str(target)
    plant_win.document.set_param("generator.node_count", 3)
    assert plant_win.save_to(target)
    other = tmp_path / "other.json"
    assert plant_win.save_to(other)
    assert window.recent_files()[:2] == [str(other), str(target)]
    window.menu_recent.actions()[1].trigger()  # File > Recent > branch.json
    assert plant_win.document.path == target
    assert plant_win.document.plant == load_plant(target)
