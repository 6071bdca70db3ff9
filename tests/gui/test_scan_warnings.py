"""The scan panel shows a badge when the digitizer is unsure of the leaf, and why."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image
from pytestqt.qtbot import QtBot

from leafstudio.gui.main_window import MainWindow
from leafstudio.io.leaf_json import load_leaf, save_leaf
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

pytestmark = pytest.mark.gui


def _cut_leaf(folder: Path) -> Path:
    """A synthetic leaf whose tip runs off the top of the picture."""
    truth = synthesize_scan(
        LeafSpec(blade_length_cm=8, blade_width_cm=5, petiole_length_cm=2),
        ScanSpec(dpi=100, margin_cm=1.0),
        rng=3,
    )
    rows = np.flatnonzero(truth.mask.any(axis=1))
    cut = truth.image_rgb[rows[0] + (rows[-1] - rows[0]) // 5 :]
    path = folder / "cut tip.png"
    Image.fromarray(cut).save(path, dpi=(100, 100))  # a scale, so the border is the doubt
    return path


def test_a_doubtful_leaf_shows_a_badge_that_saves_and_goes(
    qtbot: QtBot, window: MainWindow, tmp_path: Path, questions: Any
) -> None:
    panel = window.scan_panel
    assert not panel.warnings.isVisible()  # the sample leaf is sure
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.open_scan(_cut_leaf(tmp_path))
    qtbot.waitUntil(lambda: panel.warning_codes() == ["touches_border"], timeout=60_000)
    assert panel.warnings.isVisible()
    assert "1 warning" in panel.warnings.text() and "image border" in panel.warnings.text()
    assert "touches_border" in panel.warnings.toolTip()
    assert ("Warning", window.document.leaf.warnings[0].message) in panel.measurement_rows()
    # The warning is part of the model: it is saved with it and comes back.
    target = tmp_path / "cut.json"
    document = window.document.compose()
    assert document is not None
    save_leaf(document, target)
    assert [w.code for w in load_leaf(target).warnings] == ["touches_border"]
    # A sure leaf hides the badge again.
    whole = tmp_path / "whole.png"
    image = synthesize_scan(LeafSpec(), ScanSpec(dpi=100), rng=1).image_rgb
    Image.fromarray(image).save(whole, dpi=(100, 100))
    with qtbot.waitSignal(window.document.leaf_changed, timeout=60_000):
        assert window.open_scan(whole)
    qtbot.waitUntil(lambda: not panel.warnings.isVisible(), timeout=60_000)
    assert panel.warning_codes() == [] and panel.warnings.text() == ""
