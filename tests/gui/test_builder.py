"""The scan builder: the digitizer runs in its own process, and survives that process dying."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from pytestqt.qtbot import QtBot

from leafstudio.digitize import work
from leafstudio.digitize.build import build_leaf
from leafstudio.gui.builder import ScanBuilder, is_leaf_model
from leafstudio.gui.tasks import DigitizeSettings, build_task
from leafstudio.gui.worker import worker_process
from leafstudio.paths import samples_dir
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

SAMPLE_SCAN = samples_dir() / "cornus_sample_scan.png"


def _worker_pids() -> list[int]:
    return worker_process().pids()


def test_build_runs_in_a_separate_process_and_reports_progress(qtbot: QtBot) -> None:
    builder = ScanBuilder()
    fractions: list[float] = []
    builder.progress.connect(lambda fraction, _stage: fractions.append(fraction))
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(SAMPLE_SCAN)
    model, path = blocker.args
    assert is_leaf_model(model) and Path(path) == SAMPLE_SCAN
    assert model.measurements.blade_length > 0
    pids = _worker_pids()
    assert pids and os.getpid() not in pids
    assert fractions and fractions == sorted(fractions) and max(fractions) <= 1.0
    assert not builder.busy


def test_a_killed_worker_is_a_failed_build_and_the_next_build_works(qtbot: QtBot) -> None:
    builder = ScanBuilder()
    with qtbot.waitSignal(builder.progress, timeout=60_000):
        builder.build(SAMPLE_SCAN)  # wait until the worker is really digitizing
    with qtbot.waitSignal(builder.failed, timeout=30_000) as blocker:
        for pid in _worker_pids():
            os.kill(pid, 9)
    path, message = blocker.args
    assert Path(path) == SAMPLE_SCAN
    assert "stopped unexpectedly" in message
    assert not builder.busy
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(SAMPLE_SCAN)
    assert is_leaf_model(blocker.args[0])


def test_the_task_passes_full_resolution_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A 2.6 Mpx synthetic scan with the working limit lowered to 1 Mpx: the task asked for
    # full resolution builds what an unreduced build gives, the default task does not.
    truth = synthesize_scan(LeafSpec(holes=1), ScanSpec(dpi=300), rng=4)
    path = tmp_path / "leaf.png"
    write_scan(truth, path, dpi=300)
    own = build_leaf(path)
    monkeypatch.setattr(work, "WORKING_COPY_MAX_PIXELS", 1_000_000)
    full = build_task(_silent, path, DigitizeSettings(full_resolution=True))
    worked = build_task(_silent, path, DigitizeSettings())
    assert full.model.measurements == own.measurements
    assert worked.model.measurements != own.measurements


def _silent(fraction: float, stage: str) -> None:
    del fraction, stage
