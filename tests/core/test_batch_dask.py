"""``leafstudio digitize --scheduler``: a batch on a real Dask cluster on 127.0.0.1 (issue 18).

A scheduler and two workers run as processes of their own (``python -m distributed.cli...``,
each in its own process group, killed at the end whatever happens); the batch is the command
line in a subprocess. Its CSV is compared with a local run's as a multiset of rows (the
cluster's rows come in the order its tasks complete), and its models byte for byte; then a
worker is killed mid-batch and the batch must still end with exactly one row per scan.
"""

from __future__ import annotations

import contextlib
import csv
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from leafstudio.batch import CSV_COLUMNS
from leafstudio.batch.journal import read_journal
from leafstudio.batch.runner import run_digitize
from leafstudio.batch.scan import ScanJob, Settings, digitize_scan, digitize_scan_bytes
from leafstudio.cli import main
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

pytestmark = pytest.mark.core

distributed = pytest.importorskip("distributed")

SCANS = 20
#: Every wait of this file ends by then (seconds): nothing here may hang.
TIMEOUT_S = 240.0


def small_scans(folder: Path, count: int) -> list[str]:
    """`count` small scans (75 dpi) of leaves 4, 4.25, 4.5... cm long."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i in range(count):
        leaf = LeafSpec(blade_length_cm=4 + 0.25 * i, blade_width_cm=2.5, petiole_length_cm=1.5)
        path = folder / f"s{i:02d}.png"
        write_scan(synthesize_scan(leaf, ScanSpec(dpi=75, margin_cm=1.0), rng=i), path)
        paths.append(str(path))
    return paths


def rows_of(table: Path) -> list[tuple[str, ...]]:
    with open(table, newline="", encoding="utf-8") as handle:
        return [tuple(row[c] for c in CSV_COLUMNS) for row in csv.DictReader(handle)]


def models_of(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.glob("*.json"))}


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def _start(argv: list[str], cwd: Path, log: Path) -> subprocess.Popen[bytes]:
    """``python ARGV`` in a process group of its own, its output in `log`."""
    with open(log, "wb") as handle:
        return subprocess.Popen(
            [sys.executable, *argv],
            cwd=cwd,
            stdout=handle,
            stderr=subprocess.STDOUT,
            env=_env(),
            start_new_session=True,
        )


def _kill(process: subprocess.Popen[bytes]) -> None:
    """SIGKILL `process`'s whole group (a worker's nanny and its worker) and reap it."""
    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    process.wait(30)


@dataclass
class Cluster:
    scheduler_file: Path
    scheduler: subprocess.Popen[bytes]
    workers: list[subprocess.Popen[bytes]]


@contextlib.contextmanager
def dask_cluster(root: Path, workers: int) -> Iterator[Cluster]:
    """A scheduler on 127.0.0.1 (a free port, told by its scheduler file) and `workers`."""
    root.mkdir(parents=True, exist_ok=True)
    file = root / "scheduler.json"
    processes = []
    try:
        scheduler = _start(
            ["-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(file)],
            root, root / "scheduler.log",
        )  # fmt: skip
        processes.append(scheduler)
        for n in range(workers):
            local = root / f"worker{n}"
            local.mkdir()
            argv = [
                "-m", "distributed.cli.dask_worker", "--scheduler-file", str(file),
                "--nthreads", "1", "--no-dashboard", "--local-directory", str(local),
                "--name", f"w{n}",
            ]  # fmt: skip
            processes.append(_start(argv, local, root / f"worker{n}.log"))
        deadline = time.monotonic() + TIMEOUT_S
        while not (file.exists() and file.stat().st_size) and time.monotonic() < deadline:
            assert scheduler.poll() is None, (root / "scheduler.log").read_text()
            time.sleep(0.1)
        with distributed.Client(scheduler_file=str(file), timeout=60) as client:
            client.wait_for_workers(workers, timeout=TIMEOUT_S)
        yield Cluster(file, scheduler, processes[1:])
    finally:
        for process in reversed(processes):
            _kill(process)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    """A scheduler and two workers for the module (the last test kills one)."""
    with dask_cluster(tmp_path_factory.mktemp("dask"), 2) as running:
        yield running


@dataclass(frozen=True)
class Local:
    #: The folder of the scans' folder ``in``: models folders beside ``in`` hold the same
    #: relative path to each scan, so the same model bytes.
    root: Path
    scans: list[str]
    rows: list[tuple[str, ...]]
    models: dict[str, bytes]


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> Local:
    """Twenty scans and what a local batch (one job) makes of them."""
    root = tmp_path_factory.mktemp("local")
    scans = small_scans(root / "in", SCANS)
    out, table = root / "out", root / "leaves.csv"
    argv = ["digitize", *scans, "-o", str(out), "--csv", str(table), "--dpi", "75", "--jobs", "1"]
    assert main(argv) == 0
    rows = rows_of(table)
    assert len(rows) == SCANS and len({r[0] for r in rows}) == SCANS
    return Local(root, scans, rows, models_of(out))


def batch(local: Local, cluster: Cluster, out: Path, table: Path, *extra: str) -> list[str]:
    return [
        "-m", "leafstudio", "digitize", *local.scans, "-o", str(out), "--csv", str(table),
        "--dpi", "75", "--scheduler", str(cluster.scheduler_file), *extra,
    ]  # fmt: skip


@pytest.mark.slow
def test_a_cluster_batch_writes_what_a_local_batch_writes(
    local: Local, cluster: Cluster, tmp_path: Path
) -> None:
    out, table = local.root / "cluster-out", tmp_path / "leaves.csv"
    argv = batch(local, cluster, out, table)
    done = subprocess.run([sys.executable, *argv], capture_output=True, timeout=TIMEOUT_S)
    assert done.returncode == 0, done.stderr.decode()
    # Order-independent: the same multiset of rows (sorted), the same model files, byte for byte.
    assert sorted(rows_of(table)) == sorted(local.rows)
    assert models_of(out) == local.models
    assert "peak" in done.stderr.decode().splitlines()[-1]
    # The same resume rule: all done, nothing sent again, nothing rewritten.
    inodes = {p.name: p.stat().st_ino for p in out.glob("*.json")}
    again = subprocess.run(
        [sys.executable, *argv, "--resume"], capture_output=True, timeout=TIMEOUT_S
    )
    assert again.returncode == 0, again.stderr.decode()
    assert again.stderr.decode().splitlines()[-1].startswith("digitized 0 file(s)")
    assert {p.name: p.stat().st_ino for p in out.glob("*.json")} == inodes
    assert sorted(rows_of(table)) == sorted(local.rows)


@pytest.mark.slow
def test_a_worker_killed_mid_batch_loses_nothing(
    local: Local, cluster: Cluster, tmp_path: Path
) -> None:
    out, table = local.root / "killed-out", tmp_path / "leaves.csv"
    journal = table.with_name(table.name + ".done")
    watcher = distributed.Client(scheduler_file=str(cluster.scheduler_file), timeout=60)
    workers = watcher.scheduler_info()["workers"]
    (address,) = (a for a, w in workers.items() if w["name"] == "w1")
    runner = _start(batch(local, cluster, out, table), tmp_path, tmp_path / "batch.log")
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline and not (
            len(read_journal(journal)) >= 4 and watcher.processing().get(address)
        ):
            assert runner.poll() is None, (tmp_path / "batch.log").read_text()
            time.sleep(0.01)
        landed = rows_of(table)
        # killed mid-batch, holding scans: some rows in, most to come
        assert 4 <= len(landed) < SCANS and watcher.processing()[address]
        victim = cluster.workers[-1]
        _kill(victim)
        assert victim.returncode is not None
        assert runner.wait(TIMEOUT_S) == 0, (tmp_path / "batch.log").read_text()
    finally:
        _kill(runner)
        watcher.close()
    rows = rows_of(table)
    assert rows[: len(landed)] == landed  # what had landed stayed
    assert len(rows) == SCANS and sorted(rows) == sorted(local.rows)  # one row per leaf
    assert [e["file"] for e in read_journal(journal)].count(local.scans[0]) == 1
    assert sorted(e["file"] for e in read_journal(journal)) == sorted(local.scans)
    assert models_of(out) == local.models


@pytest.mark.slow
def test_a_lost_scheduler_ends_the_batch_in_one_line_and_resume_finishes_it(
    local: Local, tmp_path: Path
) -> None:
    out, table = local.root / "lost-out", tmp_path / "leaves.csv"
    with dask_cluster(tmp_path / "dask", 1) as lost:
        runner = _start(batch(local, lost, out, table), tmp_path, tmp_path / "batch.log")
        try:
            deadline = time.monotonic() + TIMEOUT_S
            while not read_journal(table.with_name(table.name + ".done")):
                assert runner.poll() is None and time.monotonic() < deadline
                time.sleep(0.01)
            _kill(lost.scheduler)
            assert runner.wait(TIMEOUT_S) == 2  # ends, does not wait for the scheduler
        finally:
            _kill(runner)
    lines = (tmp_path / "batch.log").read_text().splitlines()
    assert any("lost the Dask scheduler" in line and "--resume" in line for line in lines)
    assert "Traceback" not in "\n".join(lines)
    landed = rows_of(table)
    assert 1 <= len(landed) < SCANS and set(landed) <= set(local.rows)
    argv = ["digitize", *local.scans, "-o", str(out), "--csv", str(table), "--dpi", "75"]
    assert main([*argv, "--jobs", "2", "--resume"]) == 0  # finished here, same rule
    assert sorted(rows_of(table)) == sorted(local.rows)
    assert models_of(out) == local.models


# --- without a cluster ------------------------------------------------------------------------


def test_a_worker_elsewhere_gives_the_bytes_a_local_worker_writes(tmp_path: Path) -> None:
    (scan,) = small_scans(tmp_path / "in", 1)
    out = tmp_path / "out"
    out.mkdir()
    job = ScanJob(scan, "leaf", str(out), Settings())
    here = digitize_scan(job)
    elsewhere = digitize_scan_bytes(job, Path(scan).read_bytes(), os.path.realpath(scan))
    assert here.error is None and elsewhere.error is None
    assert elsewhere.files == [("leaf.json", (out / "leaf.json").read_bytes())]
    assert (elsewhere.rows, elsewhere.sha256) == (here.rows, here.sha256)
    assert elsewhere.peak_rss_mib > 0
    # A scan that is no image fails naming the batch's path, not the worker's copy.
    broken = digitize_scan_bytes(job, b"not an image", os.path.realpath(scan))
    assert broken.error is not None and broken.error.startswith(scan) and not broken.files
    assert "leafstudio-scan-" not in broken.error


def _closed_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port: int = probe.getsockname()[1]
    return port


def test_an_unreachable_scheduler_is_one_line_exit_2_and_nothing_lost(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import io

    from leafstudio.batch import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT_S", 1.0)
    (scan,) = small_scans(tmp_path / "in", 1)
    table = tmp_path / "leaves.csv"
    table.write_text("rows of an earlier batch\n")
    address = f"tcp://127.0.0.1:{_closed_port()}"
    err = io.StringIO()
    code = run_digitize(
        [scan], out_dir=str(tmp_path / "out"), csv_path=str(table), scheduler=address, stderr=err
    )
    assert code == 2
    (line,) = err.getvalue().splitlines()
    assert address in line and "scheduler" in line
    assert table.read_text() == "rows of an earlier batch\n"
    assert not (tmp_path / "out").exists() and not (tmp_path / "failures.csv").exists()


@pytest.mark.slow
def test_a_local_batch_never_imports_dask(tmp_path: Path) -> None:
    scans = small_scans(tmp_path / "in", 2)
    code = (
        "import sys\n"
        "from leafstudio.cli import main\n"
        f"code = main(['digitize', *{scans!r}, '-o', {str(tmp_path / 'out')!r}, '--jobs', '2'])\n"
        "assert code == 0, code\n"
        "loaded = [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')]\n"
        "assert not loaded and 'leafstudio.batch.cluster' not in sys.modules, loaded\n"
        "print('ok')\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, timeout=TIMEOUT_S, env=_env()
    )
    assert done.returncode == 0 and done.stdout.decode().split() == ["ok"], done.stderr.decode()
    assert sorted(p.name for p in (tmp_path / "out").glob("*.json")) == ["s00.json", "s01.json"]
