"""The app's exports are what its view shows: the bending blade, the leaf's wind, loops.

The window's glTF export must be the file ``leafstudio export`` writes for the same model
(:func:`leafstudio.render_cli.living_options`), byte for byte; the export dialog offers a
seamless loop and rounds its length to whole frames; a clip loops on request.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import pytest
from PIL import Image
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QApplication, QCheckBox, QDialog, QDoubleSpinBox, QFileDialog
from pytestqt.qtbot import QtBot

from leafstudio.gui.main_window import MainWindow
from leafstudio.io import export_gltf
from leafstudio.render_cli import living_options


def _gltf_json(path: Path) -> dict[str, Any]:
    """The JSON chunk of a binary glTF file."""
    data = path.read_bytes()
    length, kind = struct.unpack_from("<I4s", data, 12)
    assert kind == b"JSON"
    document: dict[str, Any] = json.loads(data[20 : 20 + length])
    return document


def test_the_windows_gltf_is_the_command_lines_with_the_bending_blade(
    tmp_path: Path, window: MainWindow
) -> None:
    model = window.document.compose()
    assert model is not None and model.motion.deform.enabled  # the sample's blade is living
    app_file, cli_file, rigid_file = (tmp_path / n for n in ("app.glb", "cli.glb", "rigid.glb"))
    assert window.export_to(app_file, seconds=2.0, fps=10.0, loop=True)
    export_gltf(model, cli_file, **living_options(model, seconds=2.0, fps=10.0, loop=True))
    assert app_file.read_bytes() == cli_file.read_bytes()
    export_gltf(model, rigid_file, seconds=2.0, fps=10.0)
    assert app_file.read_bytes() != rigid_file.read_bytes()
    document = _gltf_json(app_file)
    assert any("targets" in p for mesh in document["meshes"] for p in mesh["primitives"])
    paths = {c["target"]["path"] for a in document["animations"] for c in a["channels"]}
    assert "weights" in paths  # the blade's modes are animated
    # A loop of 2 s at 10 fps: keys at 0, 0.1, ..., 2.0 (the last holds the first again).
    times = [a for a in document["accessors"] if a.get("min") == [0.0]]
    assert times and all(t["max"] == [pytest.approx(2.0)] for t in times)


def _answer_dialog(seconds: float, fps: float, loop: bool, seen: dict[str, Any]) -> None:
    """Fill in the export dialog when it opens, note what it shows, and press OK."""

    def answer() -> None:
        dialog = next(w for w in QApplication.topLevelWidgets() if isinstance(w, QDialog))
        loop_box = dialog.findChild(QCheckBox, "check_loop")
        seen["title"] = dialog.windowTitle()
        seen["loop_shown"] = not loop_box.isHidden()
        seen["length_shown"] = not dialog.findChild(QDoubleSpinBox, "spin_seconds").isHidden()
        dialog.findChild(QDoubleSpinBox, "spin_seconds").setValue(seconds)
        dialog.findChild(QDoubleSpinBox, "spin_fps").setValue(fps)
        loop_box.setChecked(loop)
        dialog.accept()

    QTimer.singleShot(200, answer)


def test_the_gltf_dialog_asks_for_a_loop_and_rounds_it_to_whole_frames(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, window: MainWindow
) -> None:
    target = tmp_path / "loop"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *_a, **_k: (str(target), ""))
    asked: list[tuple[float, float, bool]] = []
    monkeypatch.setattr(
        window.exports, "export_to", lambda _p, s, f, loop: asked.append((s, f, loop)) or True
    )
    seen: dict[str, Any] = {}
    _answer_dialog(0.3, 12.5, True, seen)  # 3.75 frames: a loop takes 4, 0.32 s
    window.exports.gltf_dialog()
    assert seen == {"title": "Export glTF", "loop_shown": True, "length_shown": True}
    ((seconds, fps, loop),) = asked
    assert loop and fps == 12.5 and seconds * fps == pytest.approx(4.0, abs=1e-12)


def test_a_still_has_no_loop_box(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, window: MainWindow
) -> None:
    target = tmp_path / "still.png"
    monkeypatch.setattr(QFileDialog, "getSaveFileName", lambda *_a, **_k: (str(target), ""))
    monkeypatch.setattr(window.exports, "export_still_to", lambda *_a: True)
    seen: dict[str, Any] = {}
    _answer_dialog(1.0, 10.0, True, seen)
    window.exports.still_dialog()
    assert seen["loop_shown"] is False and seen["length_shown"] is False


def test_a_looped_clip_has_whole_frames_and_a_loop_that_is_not_is_refused(
    qtbot: QtBot, tmp_path: Path, warnings: Any, window: MainWindow
) -> None:
    target = tmp_path / "loop.gif"
    with qtbot.waitSignal(window.exporter.finished, timeout=120_000):
        assert window.export_clip_to(target, seconds=1.0, fps=8.0, size=(96, 64), loop=True)
    with Image.open(target) as image:
        assert image.n_frames == 8  # frames at 0 .. 7/8 s; the one after the last is t = 0
    refused = tmp_path / "refused.gif"
    assert not window.export_clip_to(refused, seconds=0.3, fps=12.5, size=(96, 64), loop=True)
    assert warnings.calls and "whole number of frames" in warnings.calls[-1]
    assert not refused.exists()
