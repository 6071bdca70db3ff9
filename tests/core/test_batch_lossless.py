"""``leafstudio digitize`` loses nothing it finished and resumes (issue 18).

Rows, journal lines and failures are on disk as each scan finishes; a batch killed at any
moment leaves whole CSV lines and loadable models only, and ``--resume`` then finishes it with
exactly one row per leaf. Scans are small synthetic ones, each leaf a different length.
"""

from __future__ import annotations

import csv
import io
import json
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from leafstudio.batch import CSV_COLUMNS
from leafstudio.batch.journal import BatchFiles, read_journal, settings_key
from leafstudio.batch.scan import ScanResult, Settings
from leafstudio.cli import main
from leafstudio.io import load_leaf
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

pytestmark = pytest.mark.core

KILLS = 20
TIMEOUT_S = 300.0


def small_scans(folder: Path, count: int) -> list[Path]:
    """`count` small scans (75 dpi) of leaves 4, 4.5, 5... cm long."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        leaf = LeafSpec(blade_length_cm=4 + 0.5 * i, blade_width_cm=2.5, petiole_length_cm=1.5)
        path = folder / f"s{i}.png"
        write_scan(synthesize_scan(leaf, ScanSpec(dpi=75, margin_cm=1.0), rng=i), path)
        paths.append(path)
    return paths


def rows_of(table: Path) -> list[dict[str, str]]:
    with open(table, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def as_set(rows: list[dict[str, str]]) -> set[tuple[str, ...]]:
    return {tuple(r[c] for c in CSV_COLUMNS) for r in rows}


def inodes(out: Path) -> dict[str, int]:
    """Each model file's inode: an atomic save makes a new one, a skipped scan keeps it."""
    return {p.name: p.stat().st_ino for p in out.glob("*.json")}


def digitize(*argv: str) -> int:
    return main(["digitize", *argv])


# --- the files as the batch goes ------------------------------------------------------------


def _result(scan: str, n_leaves: int) -> ScanResult:
    rows = [dict.fromkeys(CSV_COLUMNS, "1") | {"file": scan, "leaf": str(n)} for n in (1, 2)]
    return ScanResult(scan, sha256="0" * 64, models=["m.json"], rows=rows[:n_leaves])


def test_each_scan_is_on_disk_before_the_next(tmp_path: Path) -> None:
    table = tmp_path / "m.csv"
    files = BatchFiles(tmp_path, str(table), Settings(), resume=False)
    assert files.start(["a.png", "b.png"]) == ["a.png", "b.png"]
    assert table.read_bytes() == (",".join(CSV_COLUMNS) + "\r\n").encode()
    files.finished(_result("a.png", 2))
    # read through another handle while the batch still holds its own
    assert [(r["file"], r["leaf"]) for r in rows_of(table)] == [("a.png", "1"), ("a.png", "2")]
    (entry,) = read_journal(tmp_path / "m.csv.done")
    assert entry["file"] == "a.png" and len(entry["rows"]) == 2
    assert entry["settings"] == settings_key(Settings())
    files.failed("b.png", "b.png: not an image")
    assert rows_of(tmp_path / "failures.csv") == [{"file": "b.png", "error": "b.png: not an image"}]
    files.close()


def test_the_settings_key_changes_with_every_setting() -> None:
    keys = {
        settings_key(s)
        for s in (
            Settings(),
            Settings(dpi=300.0),
            Settings(px_per_cm=300.0),
            Settings(reference_square_cm=5.0),
            Settings(all_leaves=True),
            Settings(tolerance_mm=0.1),
            Settings(full_resolution=True),
            Settings(corrections_path="c.json", corrections_sha256="ab" * 32),
        )
    }
    assert len(keys) == 8
    # a corrections file counts by its bytes, not where it lies
    moved = Settings(corrections_path="elsewhere/c.json", corrections_sha256="ab" * 32)
    assert settings_key(moved) in keys


def test_a_torn_or_broken_journal_line_is_left_out(tmp_path: Path) -> None:
    journal = tmp_path / "m.csv.done"
    whole = {"file": "a.png", "sha256": "0", "settings": "k", "models": [], "rows": []}
    journal.write_text(
        json.dumps(whole) + "\n" + "not json\n" + '["a list"]\n' + json.dumps(whole)[:20]
    )
    assert read_journal(journal) == [whole]
    assert read_journal(tmp_path / "missing.done") == []


# --- resume ---------------------------------------------------------------------------------


@pytest.fixture
def batch(tmp_path: Path) -> Iterator[tuple[list[str], Path, Path]]:
    """Three scans done once into out/ and m.csv, one job."""
    scans = [str(p) for p in small_scans(tmp_path / "in", 3)]
    out, table = tmp_path / "out", tmp_path / "m.csv"
    assert digitize(*scans, "-o", str(out), "--csv", str(table), "--jobs", "1") == 0
    yield scans, out, table


def test_resume_drops_what_a_kill_leaves_and_redoes_only_that_scan(
    batch: tuple[list[str], Path, Path],
) -> None:
    scans, out, table = batch
    before, models = rows_of(table), inodes(out)
    journal = table.with_name("m.csv.done")
    lines = journal.read_bytes().splitlines(keepends=True)
    # Killed after s2's rows, before its journal line; then a torn row and journal line.
    journal.write_bytes(b"".join(lines[:2]) + lines[2][:40])
    with open(table, "a", newline="") as handle:
        handle.write(table.read_text().splitlines()[-1][:30])
    assert digitize(*scans, "-o", str(out), "--csv", str(table), "--jobs", "1", "--resume") == 0
    after = rows_of(table)
    assert len(after) == 3 and as_set(after) == as_set(before)
    assert table.read_bytes().endswith(b"\r\n")
    rebuilt = {name for name, ino in inodes(out).items() if models[name] != ino}
    assert rebuilt == {"s2.json"}
    assert [e["file"] for e in read_journal(journal)] == scans


def test_resume_redoes_scans_whose_bytes_or_settings_changed(
    batch: tuple[list[str], Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    scans, out, table = batch
    models = inodes(out)
    argv = [*scans, "-o", str(out), "--csv", str(table), "--jobs", "1", "--resume"]
    assert digitize(*argv) == 0
    assert inodes(out) == models  # all done: nothing rebuilt
    assert "0 file(s)" in capsys.readouterr().err.splitlines()[-1]
    # s1 replaced by another leaf: only s1 is rebuilt, and its row is the new leaf's
    leaf = LeafSpec(blade_length_cm=7.0, blade_width_cm=2.5, petiole_length_cm=1.5)
    write_scan(synthesize_scan(leaf, ScanSpec(dpi=75, margin_cm=1.0), rng=9), scans[1])
    old_row = next(r for r in rows_of(table) if r["file"] == scans[1])
    assert digitize(*argv) == 0
    rebuilt = {name for name, ino in inodes(out).items() if models[name] != ino}
    assert rebuilt == {"s1.json"}
    rows = rows_of(table)
    new_row = next(r for r in rows if r["file"] == scans[1])
    assert len(rows) == 3 and float(new_row["area_px"]) > float(old_row["area_px"])
    # Other settings: every scan again, one row each, with the new scale.
    assert digitize(*argv, "--dpi", "80") == 0
    rows = rows_of(table)
    assert len(rows) == 3 and {r["scale_source"] for r in rows} == {"user"}
    assert sorted(r["file"] for r in rows) == sorted(scans)


def test_resume_without_csv_keeps_its_journal_in_the_models_folder(tmp_path: Path) -> None:
    scans = [str(p) for p in small_scans(tmp_path / "in", 2)]
    out = tmp_path / "out"
    assert digitize(*scans, "-o", str(out), "--jobs", "1", "--resume") == 0
    assert [e["file"] for e in read_journal(out / "digitize.done")] == scans
    models = inodes(out)
    assert digitize(*scans, "-o", str(out), "--jobs", "1", "--resume") == 0
    assert inodes(out) == models
    (out / "s0.json").unlink()  # a model gone: its scan is not done any more
    assert digitize(*scans, "-o", str(out), "--jobs", "1", "--resume") == 0
    assert (
        set(inodes(out)) == {"s0.json", "s1.json"} and inodes(out)["s1.json"] == models["s1.json"]
    )


def test_resume_with_stdout_prints_the_done_rows_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scans = [str(p) for p in small_scans(tmp_path / "in", 2)]
    out = tmp_path / "out"
    argv = [*scans, "-o", str(out), "--csv", "-", "--jobs", "1", "--resume"]
    assert digitize(*argv) == 0
    first = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    models = inodes(out)
    assert digitize(*argv) == 0
    again = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert inodes(out) == models  # nothing rebuilt (journal: out/digitize.done)
    assert len(again) == 2 and as_set(again) == as_set(first)


# --- jobs -----------------------------------------------------------------------------------


@pytest.mark.slow
def test_one_job_and_two_jobs_give_the_same_rows_and_models(tmp_path: Path) -> None:
    scans = [str(p) for p in small_scans(tmp_path / "in", 4)]
    tables = {}
    for jobs in ("1", "2"):
        out, table = tmp_path / f"out{jobs}", tmp_path / f"m{jobs}.csv"
        assert digitize(*scans, "-o", str(out), "--csv", str(table), "--jobs", jobs) == 0
        tables[jobs] = rows_of(table)
    assert len(tables["1"]) == 4 and as_set(tables["1"]) == as_set(tables["2"])
    assert [r["file"] for r in tables["1"]] == scans  # one job: the scans' order
    for row in tables["2"]:
        model = load_leaf(tmp_path / "out2" / row["model"])
        assert model.measurements.tissue_area == pytest.approx(float(row["area_px"]), abs=0.005)


# --- killed batches -------------------------------------------------------------------------


def leafstudio(*argv: str) -> subprocess.Popen[bytes]:
    """``python -m leafstudio ARGV`` in a process group of its own (its workers with it)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    return subprocess.Popen(
        [sys.executable, "-m", "leafstudio", *argv],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env=env,
        start_new_session=True,
    )


@dataclass(frozen=True)
class Reference:
    scans: list[str]
    rows: set[tuple[str, ...]]
    models: set[str]
    #: By --jobs: seconds from the start to the CSV's appearance (imports, setup), to the
    #: first journal line (the first scan done), to the end.
    csv_s: dict[str, float]
    first_s: dict[str, float]
    end_s: dict[str, float]


def wait_for(path: Path, process: subprocess.Popen[bytes]) -> None:
    """Return once `path` exists and is not empty, or `process` has ended."""
    deadline = time.perf_counter() + TIMEOUT_S
    while process.poll() is None and time.perf_counter() < deadline:
        if path.exists() and path.stat().st_size > 0:
            return
        time.sleep(0.005)


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    """Six scans and the rows and models of whole, unkilled batches of them (and times)."""
    root = tmp_path_factory.mktemp("killed")
    scans = [str(p) for p in small_scans(root / "in", 6)]
    csv_s, first_s, end_s, rows, models = {}, {}, {}, [], []
    for jobs in ("1", "2"):
        out, table = root / f"out{jobs}", root / f"m{jobs}.csv"
        start = time.perf_counter()
        done = leafstudio("digitize", *scans, "-o", str(out), "--csv", str(table), "--jobs", jobs)
        wait_for(table, done)
        csv_s[jobs] = time.perf_counter() - start
        wait_for(table.with_name(table.name + ".done"), done)
        first_s[jobs] = time.perf_counter() - start
        assert done.wait(TIMEOUT_S) == 0
        end_s[jobs] = time.perf_counter() - start
        rows.append(as_set(rows_of(table)))
        models.append(set(inodes(out)))
    assert rows[0] == rows[1] and models[0] == models[1]
    return Reference(scans, rows[0], models[0], csv_s, first_s, end_s)


def assert_whole(table: Path, out: Path, reference: Reference) -> None:
    """What a killed batch left: whole CSV lines of real rows, each once; models that load."""
    if table.exists():
        text = table.read_text(encoding="utf-8")
        assert text.endswith("\n"), text[-200:]
        lines = list(csv.reader(io.StringIO(text)))
        assert tuple(lines[0]) == CSV_COLUMNS
        assert all(len(line) == len(CSV_COLUMNS) for line in lines[1:]), lines
        rows = [tuple(line) for line in lines[1:]]
        assert len(set(rows)) == len(rows) and set(rows) <= reference.rows
    journal = table.with_name(table.name + ".done")
    if journal.exists() and journal.stat().st_size:
        assert journal.read_bytes().endswith(b"\n")
    for model in out.glob("*.json"):
        assert model.name in reference.models
        load_leaf(model)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(KILLS))
def test_a_killed_batch_keeps_what_it_finished_and_resume_finishes_it(
    seed: int, reference: Reference, tmp_path: Path
) -> None:
    rng = random.Random(seed)
    jobs = str(1 + seed % 2)
    out, table = tmp_path / "out", tmp_path / "m.csv"
    argv = ["digitize", *reference.scans, "-o", str(out), "--csv", str(table), "--jobs", jobs]
    batch = leafstudio(*argv)
    phase = seed % 3
    if phase == 0:  # anywhere from the start, setup included
        delay_s = rng.uniform(0.0, 1.1 * reference.end_s[jobs])
    elif phase == 1:  # once the CSV is there: starting the workers, building
        wait_for(table, batch)
        delay_s = rng.uniform(0.0, 1.1 * (reference.end_s[jobs] - reference.csv_s[jobs]))
    else:  # once the first scan is done: while scans are built and written
        wait_for(table.with_name(table.name + ".done"), batch)
        delay_s = rng.uniform(0.0, 1.1 * (reference.end_s[jobs] - reference.first_s[jobs]))
    try:
        batch.wait(delay_s)
    except subprocess.TimeoutExpired:
        os.killpg(batch.pid, signal.SIGKILL)
    batch.wait(TIMEOUT_S)
    time.sleep(0.2)  # let the killed group's last writes land before reading
    assert_whole(table, out, reference)
    assert leafstudio(*argv, "--resume").wait(TIMEOUT_S) == 0
    rows = rows_of(table)
    assert len(rows) == len(reference.rows) and as_set(rows) == reference.rows
    assert set(inodes(out)) == reference.models
    for model in out.glob("*.json"):
        load_leaf(model)
