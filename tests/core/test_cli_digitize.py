"""leafstudio digitize: a batch with bad files, the CSV, the written models."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from leafstudio.batch import CSV_COLUMNS
from leafstudio.cli import main
from leafstudio.io import load_leaf
from leafstudio.paths import samples_dir


def test_batch_reports_bad_files_and_processes_the_rest(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "good.png"
    shutil.copy(samples_dir() / "cornus_sample_scan.png", good)
    (tmp_path / "text.png").write_text("hello")
    (tmp_path / "empty.jpg").write_bytes(b"")
    (tmp_path / "cut.png").write_bytes(good.read_bytes()[:5000])
    blank = tmp_path / "blank.png"
    from PIL import Image

    Image.new("RGB", (200, 150), (250, 250, 250)).save(blank)
    scans = [tmp_path / n for n in ("text.png", "good.png", "empty.jpg", "cut.png", "blank.png")]
    out = tmp_path / "out"
    table = tmp_path / "m.csv"
    code = main(["digitize", *map(str, scans), "-o", str(out), "--csv", str(table)])
    assert code == 2
    err = capsys.readouterr().err
    messages = [line for line in err.splitlines() if line.startswith("leafstudio digitize:")]
    assert len(messages) == 4
    for name in ("text.png", "empty.jpg", "cut.png", "blank.png"):
        assert sum(name in m for m in messages) == 1
    assert "no leaf" in next(m for m in messages if "blank.png" in m)
    rows = list(csv.DictReader(table.open()))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 1
    assert rows[0]["scale_source"] == "grid"
    assert 40 < float(rows[0]["area_cm2"]) < 44
    model = load_leaf(out / "good.json")
    assert model.measurements.tissue_area == pytest.approx(float(rows[0]["area_cm2"]), abs=1e-4)


def test_all_leaves_and_user_scale(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scan = samples_dir() / "cornus_sample_scan.png"
    code = main(["digitize", str(scan), "--all", "--dpi", "300", "-o", str(tmp_path), "--csv", "-"])
    assert code == 0
    rows = list(csv.DictReader(capsys.readouterr().out.splitlines()))
    assert len(rows) == 1 and rows[0]["scale_source"] == "user"
    assert float(rows[0]["px_per_cm"]) == pytest.approx(300 / 2.54, rel=1e-4)
    # the user said 300 dpi for a 150 dpi scan: areas come out a quarter of the truth
    assert 9 < float(rows[0]["area_cm2"]) < 12


def test_doubtful_leaves_are_flagged_in_the_csv_and_on_stderr(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2
    import numpy as np

    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

    truth = synthesize_scan(LeafSpec(), ScanSpec(dpi=100), rng=4)
    rows_with_leaf = np.flatnonzero(truth.mask.any(axis=1))
    cut = truth.image_rgb[rows_with_leaf[0] + 40 :]  # the tip runs off the top
    board = np.full((900, 900, 3), 245, np.uint8)
    for i in range(8):
        for j in range(8):
            if (i + j) % 2 == 0:
                board[100 + 60 * i : 160 + 60 * i, 100 + 60 * j : 160 + 60 * j] = 20
    cv2.imwrite(str(tmp_path / "cut.png"), cut[:, :, ::-1])
    cv2.imwrite(str(tmp_path / "board.png"), board)
    shutil.copy(samples_dir() / "cornus_sample_scan.png", tmp_path / "good.png")
    scans = [str(tmp_path / n) for n in ("cut.png", "board.png", "good.png")]
    table = tmp_path / "m.csv"
    code = main(["digitize", *scans, "-o", str(tmp_path / "out"), "--csv", str(table)])
    assert code == 0  # a warning is not a failure: the rows are written
    rows = {Path(r["file"]).name: r for r in csv.DictReader(table.open())}
    assert "image border" in rows["cut.png"]["warnings"]
    assert "checkerboard" in rows["board.png"]["warnings"]
    assert rows["good.png"]["warnings"] == ""
    err = [line for line in capsys.readouterr().err.splitlines() if "warning:" in line]
    # cut.png: the border and no scale; board.png: a made object, round, no scale.
    assert len(err) == 5
    assert any("cut.png: leaf 1: warning: touches the image border" in line for line in err)
    assert [w.code for w in load_leaf(tmp_path / "out" / "board.json").warnings] == [
        "regular_pattern",
        "axis_uncertain",
        "no_scale",
    ]


def test_the_csv_gives_pixel_values_with_or_without_a_scale(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import cv2

    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

    truth = synthesize_scan(LeafSpec(), ScanSpec(dpi=100), rng=5)
    unscaled = tmp_path / "unscaled.png"  # white bed, no DPI tag, no grid: no scale
    cv2.imwrite(str(unscaled), truth.image_rgb[:, :, ::-1])
    scan = samples_dir() / "cornus_sample_scan.png"  # graph paper: a scale
    code = main(["digitize", str(scan), str(unscaled), "-o", str(tmp_path / "o"), "--csv", "-"])
    assert code == 0
    rows = {Path(r["file"]).name: r for r in csv.DictReader(capsys.readouterr().out.splitlines())}
    scaled, bare = rows["cornus_sample_scan.png"], rows["unscaled.png"]
    k = float(scaled["px_per_cm"])
    area_px = float(scaled["area_cm2"]) * k * k
    assert float(scaled["area_px"]) == pytest.approx(area_px, rel=1e-4)
    assert float(scaled["perimeter_px"]) == pytest.approx(
        float(scaled["perimeter_cm"]) * k, rel=1e-4
    )
    assert bare["scale_source"] == "none" and bare["area_cm2"] == "" and bare["px_per_cm"] == ""
    # Unscaled, the pixel columns still hold the leaf: its true area in px, within 1 %.
    assert float(bare["area_px"]) == pytest.approx(np.count_nonzero(truth.mask), rel=0.01)
    for name in ("area", "filled_area", "blade_length", "blade_width", "petiole_length"):
        assert float(bare[f"{name}_px"]) > 0, name
