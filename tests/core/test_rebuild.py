"""Rebuilding after each correction (issue 15): the same model as a fresh build, made faster.

:class:`~leafstudio.digitize.rebuild.Rebuilder` keeps the stages of its last build. The
property that matters is that what it returns is exactly what
:func:`~leafstudio.digitize.build.build_leaf` returns for the same inputs, whatever came
before: every model of a sequence of edits (and of the way back, as undo goes) is saved and
compared byte for byte with a fresh build's file. The second is that a moved landmark does
not read, segment, split or texture the scan again: those stages are counted.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from leafstudio.digitize import _region_model
from leafstudio.digitize import build as build_module
from leafstudio.digitize.build import build_leaf
from leafstudio.digitize.corrections import stroke_polygon
from leafstudio.digitize.rebuild import Rebuilder
from leafstudio.io.leaf_json import save_leaf
from leafstudio.model import LeafModel
from leafstudio.model.corrections import Corrections, Stroke
from leafstudio.paths import samples_dir
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

SAMPLE = samples_dir() / "cornus_sample_scan.png"


def _file_bytes(model: LeafModel, folder: Path, name: str) -> bytes:
    path = folder / f"{name}.json"
    save_leaf(model, path)
    return path.read_bytes()


def _edits(leaf: LeafModel) -> list[tuple[str, Corrections | None, dict[str, Any]]]:
    """A user's session: landmark drags, a stroke, an exclusion, an outline edit, a
    tolerance change, and the way back (undo) to where it started."""
    size = leaf.source.size_px
    lm = leaf.landmarks
    tip = (lm.tip_px[0] + 6.0, lm.tip_px[1] - 4.0)
    junction = (lm.junction_px[0] - 3.0, lm.junction_px[1] + 2.0)
    base = (lm.base_px[0] + 5.0, lm.base_px[1] + 5.0)
    tip_a, base_a = np.asarray(lm.tip_px), np.asarray(lm.base_px)
    at = tip_a + 0.15 * (base_a - tip_a)
    across = np.array([-(base_a - tip_a)[1], (base_a - tip_a)[0]])
    across /= np.hypot(*across)
    cut = Stroke("not_leaf", stroke_polygon(np.stack([at - 300 * across, at + 300 * across]), 4))
    r0, c0 = np.min(lm.polygon_px, axis=0)
    box = np.array([[r0 - 5, c0 - 5], [r0 - 5, c0 + 25], [r0 + 25, c0 + 25], [r0 + 25, c0 - 5]])
    polygon = np.asarray(lm.polygon_px, dtype=np.float64)
    outline = np.delete(polygon, [len(polygon) // 3], axis=0)
    moved = {"tip": tip}
    both = {"tip": tip, "junction": junction}
    three = {**both, "base": base}
    c = Corrections
    steps: list[tuple[str, Corrections | None, dict[str, Any]]] = [
        ("tip", c(size, landmarks_px=moved), {}),
        ("junction", c(size, landmarks_px=both), {}),
        ("base", c(size, landmarks_px=three), {}),
        ("stroke", c(size, landmarks_px=three, strokes=(cut,)), {}),
        ("exclusion", c(size, landmarks_px=three, strokes=(cut,), exclusions_px=(box,)), {}),
        ("outline", c(size, landmarks_px=moved, outline_px=outline), {}),
        (
            "outline+tolerance",
            c(size, landmarks_px=moved, outline_px=outline),
            {"tolerance_mm": 0.5},
        ),
        ("tolerance", c(size, landmarks_px=moved), {"tolerance_mm": 0.5}),
    ]
    back = [(f"undo {name}", corr, opts) for name, corr, opts in reversed(steps[:-1])]
    return [*steps, *back, ("undo all", None, {})]


@pytest.fixture(scope="module")
def unscaled_scan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A synthetic leaf with no scale at all (a nominal scale, pixel measurements)."""
    truth = synthesize_scan(LeafSpec(petiole_length_cm=1.5), ScanSpec(dpi=90), rng=4)
    path = tmp_path_factory.mktemp("unscaled") / "leaf.png"
    Image.fromarray(truth.image_rgb).save(path)  # (no DPI tag)
    return path


@pytest.mark.parametrize("which", ["sample", "unscaled"])
def test_every_model_of_an_editing_session_is_a_fresh_builds_file(
    which: str, unscaled_scan: Path, tmp_path: Path
) -> None:
    scan = SAMPLE if which == "sample" else unscaled_scan
    rebuild = Rebuilder()
    first = rebuild.build_leaf(scan)
    assert _file_bytes(first, tmp_path, "a") == _file_bytes(build_leaf(scan), tmp_path, "b")
    seen = set()
    for name, corrections, options in _edits(first):
        reused = rebuild.build_leaf(scan, corrections=corrections, **options)
        fresh = build_leaf(scan, corrections=corrections, **options)
        got = _file_bytes(reused, tmp_path, "reused")
        assert got == _file_bytes(fresh, tmp_path, "fresh"), name
        seen.add(got)
    assert len(seen) >= 6  # (the edits do change the model)


class _Counter:
    """Counts the calls of functions by name, passing them through."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.calls: dict[str, int] = {}
        self._patch = monkeypatch

    def watch(self, module: object, name: str) -> None:
        real: Callable[..., Any] = getattr(module, name)

        def counted(*args: Any, **kwargs: Any) -> Any:
            self.calls[name] = self.calls.get(name, 0) + 1
            return real(*args, **kwargs)

        self._patch.setattr(module, name, counted)


@pytest.fixture
def counter(monkeypatch: pytest.MonkeyPatch) -> Iterator[_Counter]:
    counting = _Counter(monkeypatch)
    for module, name in (
        (build_module, "read_scan_staged"),
        (build_module, "segment_leaves"),
        (build_module, "_scale_of"),
        (_region_model, "split_component"),
        (_region_model, "split_petiole"),
        (_region_model, "texture_parts"),
        (_region_model, "simplify_outline"),
        (_region_model, "triangulate_lamina"),
    ):
        counting.watch(module, name)
    yield counting


def test_a_moved_landmark_reuses_every_stage_before_it(counter: _Counter) -> None:
    rebuild = Rebuilder()
    leaf = rebuild.build_leaf(SAMPLE)
    built = dict(counter.calls)
    assert built.get("read_scan_staged") == 1 and built.get("texture_parts") == 1
    size, lm = leaf.source.size_px, leaf.landmarks
    for step in range(1, 4):
        tip = (lm.tip_px[0] + 2.0 * step, lm.tip_px[1])
        moved = rebuild.build_leaf(SAMPLE, corrections=Corrections(size, landmarks_px={"tip": tip}))
        assert moved.landmarks.tip_px != leaf.landmarks.tip_px
    assert counter.calls == built  # not one stage more: only the landmarks and what follows
    # A brush stroke changes the leaf's pixels: the region and all after it are made again,
    # the scan is not read again.
    r, c = lm.tip_px
    stroke = Stroke("not_leaf", stroke_polygon(np.array([[r - 3, c - 20], [r - 3, c + 20]]), 3))
    rebuild.build_leaf(SAMPLE, corrections=Corrections(size, strokes=(stroke,)))
    assert counter.calls["read_scan_staged"] == 1
    assert counter.calls["texture_parts"] == 2


def test_a_file_changed_on_disk_is_read_again(tmp_path: Path) -> None:
    a = synthesize_scan(LeafSpec(blade_length_cm=5), ScanSpec(dpi=80), rng=1).image_rgb
    b = synthesize_scan(LeafSpec(blade_length_cm=7), ScanSpec(dpi=80), rng=2).image_rgb
    path = tmp_path / "scan.png"
    Image.fromarray(a).save(path, dpi=(80, 80))
    rebuild = Rebuilder()
    first = rebuild.build_leaf(path)
    stat = path.stat()
    Image.fromarray(b).save(path, dpi=(80, 80))
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 1_000_000))
    second = rebuild.build_leaf(path)
    assert second.source.sha256 != first.source.sha256
    assert second.measurements.blade_length > 1.2 * first.measurements.blade_length
    assert _file_bytes(second, tmp_path, "x") == _file_bytes(build_leaf(path), tmp_path, "y")


def test_a_failed_rebuild_keeps_what_was_made_and_the_next_one_is_right(tmp_path: Path) -> None:
    rebuild = Rebuilder()
    leaf = rebuild.build_leaf(SAMPLE)
    rows, cols = leaf.source.size_px
    everything = np.array([[0, 0], [0, cols], [rows, cols], [rows, 0]], dtype=float)
    with pytest.raises(ValueError, match="no leaf"):
        rebuild.build_leaf(
            SAMPLE, corrections=Corrections((rows, cols), exclusions_px=(everything,))
        )
    tip = (leaf.landmarks.tip_px[0] + 4.0, leaf.landmarks.tip_px[1])
    corrections = Corrections((rows, cols), landmarks_px={"tip": tip})
    again = rebuild.build_leaf(SAMPLE, corrections=corrections)
    fresh = build_leaf(SAMPLE, corrections=corrections)
    assert _file_bytes(again, tmp_path, "a") == _file_bytes(fresh, tmp_path, "b")


def test_a_base_dropped_beside_the_petiole_still_makes_a_petiole() -> None:
    """A landmark a few pixels off a thin petiole (over the bed) gives it its neighbours'
    width, not a width of 0 (which no model accepts)."""
    leaf = build_leaf(SAMPLE)
    lm = leaf.landmarks
    line = np.asarray(lm.petiole_centreline_px)
    direction = line[0] - line[min(5, len(line) - 1)]
    direction /= np.hypot(*direction)
    length_px = float(np.sum(np.hypot(*np.diff(line, axis=0).T)))
    # Beyond the petiole's end, on the bed, far enough that the petiole's first sixth is
    # over the bed (its base width was 0 there).
    off = np.asarray(lm.base_px) + 0.4 * length_px * direction
    corrections = Corrections(leaf.source.size_px, landmarks_px={"base": (off[0], off[1])})
    moved = build_leaf(SAMPLE, corrections=corrections)
    assert moved.petiole.present
    assert moved.landmarks.base_px == pytest.approx(tuple(off), abs=1.0)
    assert moved.petiole.length_cm > leaf.petiole.length_cm
    assert moved.petiole.base_radius_cm > 0
    assert moved.petiole.base_radius_cm <= 2 * max(leaf.petiole.base_radius_cm, 1e-3) + 0.05
