"""A batch job's thread budget: one thread per build, the same model as with two.

:mod:`leafstudio.digitize.threads` makes a build's "second thread" the calling thread and
OpenCV single-threaded; a batch worker (:func:`~leafstudio.batch.scan.init_worker`) and a
one-job batch in its own process (:func:`~leafstudio.batch.scan.digitize_scan_alone`) build
under it, so ``--jobs N`` uses N cores and ``--jobs 1`` one.
"""

from __future__ import annotations

import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.batch.scan import ScanJob, Settings, digitize_scan_alone, init_worker
from leafstudio.digitize.build import build_leaf
from leafstudio.digitize.threads import (
    InlineExecutor,
    one_thread,
    one_thread_now,
    second_thread,
)
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel
from leafstudio.paths import samples_dir

SAMPLE = samples_dir() / "cornus_sample_scan.png"


def _same_model(a: LeafModel, b: LeafModel) -> None:
    np.testing.assert_array_equal(a.outline_cm, b.outline_cm)
    np.testing.assert_array_equal(a.texture_rgba, b.texture_rgba)
    np.testing.assert_array_equal(a.mesh.vertices_cm, b.mesh.vertices_cm)
    np.testing.assert_array_equal(a.mesh.triangles, b.mesh.triangles)
    np.testing.assert_array_equal(a.landmarks.contour_px, b.landmarks.contour_px)
    assert a.measurements == b.measurements
    assert a.scale == b.scale
    assert a.warnings == b.warnings


def test_inline_executor_makes_each_call_when_queued() -> None:
    calls: list[int] = []
    with InlineExecutor() as pool:
        done = pool.submit(calls.append, 1)
        assert calls == [1] and done.done() and done.result() is None
        assert not done.cancel()
        failed = pool.submit(int, "not a number")
    assert failed.done()
    with pytest.raises(ValueError):
        failed.result()


def test_one_thread_sets_and_restores_the_budget() -> None:
    before = cv2.getNumThreads()
    assert not one_thread_now()
    with one_thread():
        assert one_thread_now() and cv2.getNumThreads() == 1
        assert isinstance(second_thread(), InlineExecutor)
        with one_thread():  # nested: still one thread, and after the inner block too
            assert cv2.getNumThreads() == 1
        assert one_thread_now() and cv2.getNumThreads() == 1
    assert not one_thread_now()
    assert cv2.getNumThreads() == before
    assert not isinstance(second_thread(), InlineExecutor)


def test_a_build_on_one_thread_starts_no_thread_and_gives_the_same_model() -> None:
    seen: list[set[str]] = []

    def progress(fraction: float, stage: str) -> None:
        del fraction, stage
        seen.append({t.name for t in threading.enumerate()})

    two = build_leaf(SAMPLE)
    before = {t.name for t in threading.enumerate()}
    with one_thread():
        one = build_leaf(SAMPLE, progress=progress)
    assert seen and all(names <= before for names in seen)
    _same_model(one, two)


def test_one_job_in_this_process_builds_on_one_thread_and_restores(tmp_path: Path) -> None:
    before = cv2.getNumThreads()
    result = digitize_scan_alone(ScanJob(str(SAMPLE), "leaf", str(tmp_path), Settings()))
    assert result.error is None and result.models == ["leaf.json"]
    assert cv2.getNumThreads() == before and not one_thread_now()
    _same_model(load_leaf(tmp_path / "leaf.json"), build_leaf(SAMPLE))


def _budget() -> tuple[int, bool]:
    return cv2.getNumThreads(), one_thread_now()


@pytest.mark.skipif(
    "forkserver" not in multiprocessing.get_all_start_methods(), reason="POSIX forkserver"
)
def test_a_worker_process_builds_on_one_thread() -> None:
    context = multiprocessing.get_context("forkserver")
    with ProcessPoolExecutor(1, context, initializer=init_worker) as pool:
        assert pool.submit(_budget).result(timeout=120) == (1, True)
