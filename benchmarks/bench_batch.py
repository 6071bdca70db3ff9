"""``leafstudio digitize`` speed on a 20-scan batch with ``--jobs 1`` and ``--jobs 2``.

Run: ``python benchmarks/bench_batch.py [--rounds N] [--scans N] [--jobs N]`` (defaults 1 round
of 20 scans, against 2 jobs). The batch is the seven LeafArea flatbed scans of
``../shared/scans`` (823x1169 px, 100 dpi) linked under distinct names into a temporary folder
until there are 20 (or, without that folder, synthetic scans from :mod:`leafstudio.testing`
written to disk). Each round runs the whole command line (``python -m leafstudio digitize
FOLDER -o ... --csv ...``, start-up and worker start included) with one job, then with N, and
the script prints each wall time, scans per second, and the speed-up (median over rounds). It
also checks that both runs wrote the same set of rows. Asserts nothing about time.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCANS = Path(__file__).resolve().parents[2] / "shared" / "scans"


def make_batch(folder: Path, count: int) -> str:
    """`count` scans in `folder` (links to real scans, or synthetic ones); what they are."""
    folder.mkdir(parents=True)
    real = sorted(SCANS.glob("leafarea__A*.jpeg"))
    if real:
        for i in range(count):
            source = real[i % len(real)]
            os.symlink(source, folder / f"{i:02d}_{source.name}")
        return f"{len(real)} LeafArea scans (823x1169 px) linked {count} times"
    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

    for i in range(count):
        leaf = LeafSpec(blade_length_cm=6 + 0.2 * i, blade_width_cm=4.0)
        write_scan(synthesize_scan(leaf, ScanSpec(dpi=150), rng=i), folder / f"s{i:02d}.png")
    return f"{count} synthetic 150 dpi scans"


def run(folder: Path, out: Path, jobs: int) -> tuple[float, set[tuple[str, ...]]]:
    """Wall seconds of one whole batch, and the set of its rows (file name, leaf, area)."""
    table = out / "leaves.csv"
    command = [sys.executable, "-m", "leafstudio", "digitize", str(folder), "-o", str(out)]
    start = time.perf_counter()
    subprocess.run(
        [*command, "--csv", str(table), "--jobs", str(jobs)],
        check=False,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    seconds = time.perf_counter() - start
    with open(table, newline="") as handle:
        rows = {(r["file"], r["leaf"], r["area_px"], r["model"]) for r in csv.DictReader(handle)}
    shutil.rmtree(out)
    return seconds, rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--scans", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as temp:
        folder = Path(temp) / "scans"
        what = make_batch(folder, args.scans)
        print(f"batch: {what}; cores: {os.cpu_count()}")
        ratios, times = [], {1: [], args.jobs: []}
        for r in range(args.rounds):
            one_s, one_rows = run(folder, Path(temp) / "out1", 1)
            many_s, many_rows = run(folder, Path(temp) / "outN", args.jobs)
            same = "same rows" if one_rows == many_rows else "ROWS DIFFER"
            times[1].append(one_s)
            times[args.jobs].append(many_s)
            ratios.append(one_s / many_s)
            print(
                f"round {r + 1}: --jobs 1 {one_s:6.2f} s ({args.scans / one_s:.2f} scans/s), "
                f"--jobs {args.jobs} {many_s:6.2f} s ({args.scans / many_s:.2f} scans/s), "
                f"speed-up {one_s / many_s:.2f}x, {same} ({len(one_rows)} rows)"
            )
        print(
            f"median: --jobs 1 {statistics.median(times[1]):.2f} s, --jobs {args.jobs} "
            f"{statistics.median(times[args.jobs]):.2f} s, "
            f"speed-up {statistics.median(ratios):.2f}x"
        )


if __name__ == "__main__":
    main()
