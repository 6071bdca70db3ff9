"""``leafstudio digitize`` inputs (issue 18): folders, globs, unique model names, failures.

Scans are small synthetic ones (:mod:`leafstudio.testing`), each leaf a different length, so
a row, its model file and its scan can be matched by the leaf's size.
"""

from __future__ import annotations

import csv
import os
import re
import shutil
from pathlib import Path

import pytest

from leafstudio.batch import expand_inputs, model_stems
from leafstudio.batch.inputs import IMAGE_SUFFIXES
from leafstudio.cli import main
from leafstudio.io import load_leaf
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

pytestmark = pytest.mark.core


def small_scan(path: Path, blade_length_cm: float, seed: int = 0) -> Path:
    """A small scan (75 dpi) of one leaf of the given blade length, written at `path`."""
    leaf = LeafSpec(blade_length_cm=blade_length_cm, blade_width_cm=2.5, petiole_length_cm=1.5)
    scan = synthesize_scan(leaf, ScanSpec(dpi=75, margin_cm=1.0), rng=seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_scan(scan, path)
    return path


def rows_of(table: Path) -> list[dict[str, str]]:
    with open(table, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


# --- naming ---------------------------------------------------------------------------------


def test_names_come_from_the_path_below_the_common_folder(tmp_path: Path) -> None:
    scans = [str(tmp_path / p) for p in ("a/leaf.jpg", "b/leaf.jpg", "b/c/oak.png")]
    assert model_stems(scans) == ["a__leaf", "b__leaf", "b__c__oak"]
    # One folder: the plain stems, as before issue 18.
    assert model_stems([str(tmp_path / "x.png"), str(tmp_path / "y.png")]) == ["x", "y"]
    assert model_stems(["scan.png"]) == ["scan"]


def test_names_that_still_clash_get_a_hash_of_their_path(tmp_path: Path) -> None:
    scans = [str(tmp_path / p) for p in ("leaf.jpg", "leaf.png", "Leaf.tif", "a/x.png", "a__x.png")]
    stems = model_stems(scans)
    assert len({s.casefold() for s in stems}) == len(stems)
    assert stems[0] == "leaf" and stems[3] == "a__x"  # the first of each keeps its name
    for stem, base in zip(stems[1:3], ("leaf", "Leaf"), strict=True):
        assert stem.startswith(base + "-") and len(stem) == len(base) + 9
    assert model_stems(scans) == stems  # the same batch, the same names


def test_same_file_name_in_two_folders_gives_two_models_and_two_rows(tmp_path: Path) -> None:
    small_scan(tmp_path / "in" / "a" / "leaf.png", 4.0)
    small_scan(tmp_path / "in" / "b" / "leaf.png", 6.0, seed=1)
    out, table = tmp_path / "out", tmp_path / "m.csv"
    scans = [str(tmp_path / "in" / f / "leaf.png") for f in ("a", "b")]
    assert main(["digitize", *scans, "-o", str(out), "--csv", str(table), "--jobs", "1"]) == 0
    assert sorted(p.name for p in out.glob("*.json")) == ["a__leaf.json", "b__leaf.json"]
    rows = {Path(r["file"]).parent.name: r for r in rows_of(table)}
    assert set(rows) == {"a", "b"}
    for folder, row in rows.items():
        model = load_leaf(out / row["model"])
        assert row["model"] == f"{folder}__leaf.json"
        assert model.measurements.blade_length == pytest.approx(
            float(row["blade_length_px"]), abs=0.005
        )
    # the longer leaf is b's: each row names its own scan's model
    assert float(rows["b"]["blade_length_px"]) > 1.3 * float(rows["a"]["blade_length_px"])


# --- folders and globs ----------------------------------------------------------------------


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """in/: two scans at the top, two below (one two folders down), and files not scans."""
    root = tmp_path / "in"
    small_scan(root / "b.png", 4.0)
    small_scan(root / "a.png", 4.5, seed=1)
    small_scan(root / "sub" / "c.png", 5.0, seed=2)
    small_scan(root / "sub" / "deeper" / "d.png", 5.5, seed=3)
    (root / "notes.txt").write_text("not a scan")
    (root / "sub" / "leaves.csv").write_text("a,b\n")
    (root / ".hidden.png").write_bytes(b"")
    return root


def test_a_folder_gives_its_images_sorted_and_recursive_adds_subfolders(tree: Path) -> None:
    top = expand_inputs([str(tree)])
    assert top.scans == [str(tree / "a.png"), str(tree / "b.png")] and top.problems == []
    every = expand_inputs([str(tree)], recursive=True)
    names = [Path(p).relative_to(tree).as_posix() for p in every.scans]
    assert names == ["a.png", "b.png", "sub/c.png", "sub/deeper/d.png"]
    assert all(Path(p).suffix in IMAGE_SUFFIXES for p in every.scans)


def test_globs_and_repeats(tree: Path) -> None:
    found = expand_inputs([str(tree / "**" / "*.png"), str(tree / "a.png")])
    names = [Path(p).relative_to(tree).as_posix() for p in found.scans]
    assert names == ["a.png", "b.png", "sub/c.png", "sub/deeper/d.png"]  # a.png once
    assert expand_inputs([str(tree / "sub" / "*.png")]).scans == [str(tree / "sub" / "c.png")]
    none = expand_inputs([str(tree / "*.tif"), str(tree / "sub" / "deeper" / "nothing")])
    assert none.scans == [str(tree / "sub" / "deeper" / "nothing")]  # a plain missing file
    ((argument, problem),) = none.problems
    assert argument == str(tree / "*.tif") and "matches no image file" in problem


def test_digitize_a_folder_recursively_from_the_command_line(
    tree: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, table = tmp_path / "out", tmp_path / "m.csv"
    argv = ["digitize", str(tree), "-o", str(out), "--csv", str(table), "--jobs", "1"]
    assert main([*argv, "--recursive"]) == 0
    rows = rows_of(table)
    assert sorted(r["model"] for r in rows) == [
        "a.json",
        "b.json",
        "sub__c.json",
        "sub__deeper__d.json",
    ]
    assert sorted(p.name for p in out.glob("*.json")) == sorted(r["model"] for r in rows)
    assert not (tmp_path / "failures.csv").exists()
    err = capsys.readouterr().err.splitlines()
    assert err[-1].startswith("digitized 4 file(s): 4 leaf(s), 0 failed")
    # An empty folder fails the batch (exit 2) and is listed, the rest still done.
    (tree / "empty").mkdir()
    assert main([*argv[:2], str(tree / "empty"), *argv[2:]]) == 2
    assert [r["file"] for r in rows_of(tmp_path / "failures.csv")] == [str(tree / "empty")]
    assert len(rows_of(table)) == 2


# --- failures -------------------------------------------------------------------------------


def test_a_non_image_and_a_truncated_jpeg_are_listed_and_the_rest_done(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = [small_scan(tmp_path / f"good{i}.png", 4.0 + i, seed=i) for i in range(3)]
    jpeg = small_scan(tmp_path / "whole.jpg", 5.0, seed=7)
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(jpeg.read_bytes()[: jpeg.stat().st_size // 2])
    jpeg.unlink()
    text = tmp_path / "notes.png"
    text.write_text("these are field notes, not a scan")
    out, table = tmp_path / "out", tmp_path / "tables" / "m.csv"
    table.parent.mkdir()
    scans = [str(good[0]), str(text), str(good[1]), str(cut), str(good[2])]
    assert main(["digitize", *scans, "-o", str(out), "--csv", str(table)]) == 2
    failures = rows_of(table.parent / "failures.csv")
    assert sorted(f["file"] for f in failures) == sorted([str(text), str(cut)])
    for failure in failures:
        assert Path(failure["file"]).name in failure["error"] and "\n" not in failure["error"]
    assert sorted(r["file"] for r in rows_of(table)) == sorted(map(str, good))
    assert sorted(p.name for p in out.glob("*.json")) == ["good0.json", "good1.json", "good2.json"]
    messages = [m for m in capsys.readouterr().err.splitlines() if "leafstudio digitize:" in m]
    assert (
        sum("notes.png" in m for m in messages) == 1 and sum("cut.jpg" in m for m in messages) == 1
    )
    # A later run without failures leaves no stale manifest behind.
    assert main(["digitize", *map(str, good), "-o", str(out), "--csv", str(table)]) == 0
    assert not (table.parent / "failures.csv").exists()


def test_without_csv_the_manifest_goes_to_the_models_folder(tmp_path: Path) -> None:
    text = tmp_path / "notes.png"
    text.write_text("not a scan")
    good = small_scan(tmp_path / "good.png", 4.0)
    out = tmp_path / "out"
    assert main(["digitize", str(good), str(text), "-o", str(out), "--jobs", "1"]) == 2
    assert [f["file"] for f in rows_of(out / "failures.csv")] == [str(text)]
    shutil.rmtree(out)
    assert main(["digitize", str(good), "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["good.json"]  # no journal, no manifest


def test_a_bad_jobs_count_is_refused_before_anything(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    assert main(["digitize", str(tmp_path / "x.png"), "-o", str(out), "--jobs", "0"]) == 2
    err = capsys.readouterr().err
    assert "--jobs" in err and err.count("\n") == 1
    assert not out.exists()


def test_the_terminal_bar_is_tqdms_and_messages_stay_whole() -> None:
    import io

    from leafstudio.batch.progress import Progress

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    out = Terminal()
    progress = Progress(3, out, shown=True)
    progress.step("a.jpg", 2)
    progress.message("leafstudio digitize: b.jpg: not an image")
    progress.step("b.jpg", None)
    progress.step("c.jpg", 1)
    progress.close()
    text = out.getvalue()
    assert "3/3" in text and "scan" in text  # tqdm's counter and unit
    pieces = [piece.strip() for piece in text.replace("\r", "\n").split("\n")]
    assert "leafstudio digitize: b.jpg: not an image" in pieces  # a whole line of its own
    assert re.search(r"digitized 3 file\(s\): 3 leaf\(s\), 1 failed, [0-9.]+ scans/s\n$", text)
    plain = io.StringIO()  # not a terminal: a line per scan, no bar
    progress = Progress(1, plain, shown=True)
    progress.step("a.jpg", 2)
    progress.close()
    assert plain.getvalue().splitlines()[0] == "[1/1] a.jpg: 2 leaf(s)"


def test_the_summary_gives_the_largest_peak_memory_of_a_worker() -> None:
    import io

    from leafstudio.batch.progress import Progress

    plain = io.StringIO()
    progress = Progress(3, plain, shown=True)
    for scan, leaves, peak_mib in (("a.jpg", 1, 180.4), ("b.jpg", None, 310.0), ("c.jpg", 2, 0.0)):
        progress.step(scan, leaves, peak_mib)
    progress.close()
    summary = plain.getvalue().splitlines()[-1]
    assert summary.startswith("digitized 3 file(s): 3 leaf(s), 1 failed, ")
    assert summary.endswith("scans/s, peak 310 MiB per worker")


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="reads /proc (Linux)")
def test_a_scan_reports_the_peak_memory_of_its_worker(tmp_path: Path) -> None:
    from leafstudio.batch.scan import ScanJob, Settings, digitize_scan

    scan = small_scan(tmp_path / "in" / "leaf.png", 5.0)
    out = tmp_path / "out"
    out.mkdir()
    page_mib = os.sysconf("SC_PAGE_SIZE") / 2**20
    resident_mib = int(Path("/proc/self/statm").read_text().split()[1]) * page_mib
    result = digitize_scan(ScanJob(str(scan), "leaf", str(out), Settings()))
    # in MiB (not KiB or bytes): at least what the process held before, and far below 2 GiB
    assert result.error is None and resident_mib <= result.peak_rss_mib < 2048
