"""The scan builder: the digitizer runs in its own process, and survives that process dying."""

from __future__ import annotations

import contextlib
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


def test_a_killed_worker_is_a_failed_build_and_the_next_build_works(
    qtbot: QtBot, tmp_path: Path
) -> None:
    # A scan the worker has not built yet (it would reuse what it made of one it has).
    scan = tmp_path / "leaf.png"
    write_scan(synthesize_scan(LeafSpec(), ScanSpec(dpi=300), rng=8), scan, dpi=300)
    builder = ScanBuilder()
    with qtbot.waitSignal(builder.progress, timeout=60_000):
        builder.build(scan)  # wait until the worker is really digitizing
    with qtbot.waitSignal(builder.failed, timeout=30_000) as blocker:
        for pid in _worker_pids():
            os.kill(pid, 9)
    path, message = blocker.args
    assert Path(path) == scan
    assert "stopped unexpectedly" in message
    assert not builder.busy
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(scan)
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


def test_a_rebuild_that_keeps_the_texture_does_not_send_it_again(qtbot: QtBot) -> None:
    """A moved landmark changes no pixel of the texture: the worker sends the model without
    it and the builder puts back the one it holds (the same array: nothing to upload); a
    brush stroke changes it, and it comes whole."""
    from leafstudio.digitize.corrections import stroke_polygon
    from leafstudio.model.corrections import Corrections, Stroke

    builder = ScanBuilder()
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(SAMPLE_SCAN, new_document=True)
    first = blocker.args[0]
    size, tip = first.source.size_px, first.landmarks.tip_px
    moved = Corrections(size, landmarks_px={"tip": (tip[0] + 5.0, tip[1] + 3.0)})
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(SAMPLE_SCAN, DigitizeSettings(corrections=moved))
    second = blocker.args[0]
    assert second.texture_rgba is first.texture_rgba
    assert second.landmarks.tip_px == pytest.approx(moved.landmarks_px["tip"], abs=1.0)
    assert second.measurements != first.measurements
    # ... and it is the model a build in this process makes, texture and all.
    assert second.measurements == build_leaf(SAMPLE_SCAN, corrections=moved).measurements
    r, c = tip
    stroke = Stroke("not_leaf", stroke_polygon([[r - 4, c - 30], [r - 4, c + 30]], 4.0))
    cut = Corrections(size, landmarks_px=moved.landmarks_px, strokes=(stroke,))
    with qtbot.waitSignal(builder.built, timeout=60_000) as blocker:
        builder.build(SAMPLE_SCAN, DigitizeSettings(corrections=cut))
    third = blocker.args[0]
    fresh = build_leaf(SAMPLE_SCAN, corrections=cut)
    assert third.texture_rgba is not first.texture_rgba
    assert third.texture_rgba.shape == fresh.texture_rgba.shape
    assert (third.texture_rgba == fresh.texture_rgba).all()


def test_a_worker_killed_while_idle_is_replaced_by_the_next_window(qtbot: QtBot) -> None:
    builder = ScanBuilder()
    assert worker_process().warm_up().result(timeout=60)
    pids = _worker_pids()
    for pid in pids:
        os.kill(pid, 9)
    for pid in pids:  # (reaped by the pool's own thread once it sees the death)
        with contextlib.suppress(ChildProcessError, OSError):
            os.waitpid(pid, 0)
    qtbot.wait(200)
    again = ScanBuilder()  # a new window's builder warms the worker up: no error
    with qtbot.waitSignal(again.built, timeout=60_000) as blocker:
        again.build(SAMPLE_SCAN)
    assert is_leaf_model(blocker.args[0])
    assert set(_worker_pids()).isdisjoint(pids)
    del builder
