"""leafstudio digitize: a batch with bad files, the CSV, the written models."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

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
