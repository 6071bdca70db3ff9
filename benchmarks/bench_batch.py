"""``leafstudio digitize`` batches: ``--jobs`` speed-up, per-scan cost against a floor, memory.

Run: ``python benchmarks/bench_batch.py [--rounds N] [--scans N] [--jobs N] [--big-scans N]``
(defaults 3 rounds of 20 scans, against 2 jobs, 2 big scans). Asserts nothing about time.

1. **Jobs.** The batch is the seven LeafArea flatbed scans of ``../shared/scans`` (823x1169
   px, 100 dpi) linked under distinct names into a temporary folder until there are 20 (or,
   without that folder, synthetic scans from :mod:`leafstudio.testing` written to disk). Each
   round runs the whole command line (``python -m leafstudio digitize FOLDER -o ... --csv
   ...``, start-up and worker start included) with one job, then with N, and prints each wall
   time, scans per second, and the speed-up (median over rounds); it checks that both runs
   wrote the same set of rows.
2. **Per scan.** In this process, on each LeafArea scan: the *floor* (``cv2.imread``, Otsu
   threshold, largest outer contour, its box cut out as RGBA with the mask as alpha, encoded
   by the model format's own PNG encoder and written to a file) against the *cost*
   (``build_leaf`` + ``save_leaf``), split into build, texture PNG, the rest of the document,
   and the atomic write; medians over scans and rounds, and the cost / floor ratio. Both are
   measured with the build's default two threads and on one thread (a batch job's budget,
   :func:`leafstudio.digitize.threads.one_thread`), alternating scan by scan.
3. **Memory.** ``--big-scans`` synthetic 15 MP scans (PNG files) digitized with ``--jobs N``;
   the batch's summary line gives the largest peak resident memory of any worker.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import os
import re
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


def run(folder: Path, out: Path, jobs: int) -> tuple[float, set[tuple[str, ...]], str]:
    """Wall seconds of one whole batch, the set of its rows, and its summary line."""
    table = out / "leaves.csv"
    command = [sys.executable, "-m", "leafstudio", "digitize", str(folder), "-o", str(out)]
    start = time.perf_counter()
    done = subprocess.run(
        [*command, "--csv", str(table), "--jobs", str(jobs)],
        check=False,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    seconds = time.perf_counter() - start
    with open(table, newline="") as handle:
        rows = {(r["file"], r["leaf"], r["area_px"], r["model"]) for r in csv.DictReader(handle)}
    shutil.rmtree(out)
    lines = done.stderr.decode(errors="replace").splitlines()
    return seconds, rows, lines[-1] if lines else ""


def bench_jobs(temp: Path, rounds: int, scans: int, jobs: int) -> None:
    folder = temp / "scans"
    what = make_batch(folder, scans)
    print(f"1. jobs -- batch: {what}; cores: {os.cpu_count()}")
    ratios, times = [], {1: [], jobs: []}
    for r in range(rounds):
        one_s, one_rows, _ = run(folder, temp / "out1", 1)
        many_s, many_rows, summary = run(folder, temp / "outN", jobs)
        same = "same rows" if one_rows == many_rows else "ROWS DIFFER"
        times[1].append(one_s)
        times[jobs].append(many_s)
        ratios.append(one_s / many_s)
        peak = re.search(r"peak \d+ MiB per worker", summary)
        print(
            f"   round {r + 1}: --jobs 1 {one_s:6.2f} s ({scans / one_s:.2f} scans/s), "
            f"--jobs {jobs} {many_s:6.2f} s ({scans / many_s:.2f} scans/s), "
            f"speed-up {one_s / many_s:.2f}x, {same} ({len(one_rows)} rows)"
            + (f", {peak.group(0)}" if peak else "")
        )
    print(
        f"   median: --jobs 1 {statistics.median(times[1]):.2f} s, --jobs {jobs} "
        f"{statistics.median(times[jobs]):.2f} s, "
        f"speed-up {statistics.median(ratios):.2f}x"
    )


def _floor_s(scan: Path, out: Path) -> float:
    """Seconds of read + threshold + contour + writing the leaf's texture PNG."""
    import cv2
    import numpy as np

    from leafstudio.io.leaf_json import encode_png

    start = time.perf_counter()
    bgr = cv2.imread(str(scan))
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    _, mask = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    x, y, w, h = cv2.boundingRect(max(contours, key=cv2.contourArea))
    rgba = cv2.cvtColor(bgr[y : y + h, x : x + w], cv2.COLOR_BGR2RGBA)
    rgba[..., 3] = mask[y : y + h, x : x + w]
    (out / "floor.png").write_bytes(encode_png(np.ascontiguousarray(rgba)))
    return time.perf_counter() - start


def _cost_s(scan: Path, out: Path) -> dict[str, float]:
    """Seconds of build_leaf and save_leaf, the save split into its parts."""
    from leafstudio.digitize.build import build_leaf
    from leafstudio.io.leaf_json import encode_png, leaf_bytes, save_leaf

    start = time.perf_counter()
    model = build_leaf(scan)
    built = time.perf_counter()
    save_leaf(model, out / "leaf.json")
    saved = time.perf_counter()
    encode_png(model.texture_rgba)
    encoded = time.perf_counter()
    data = leaf_bytes(model, out / "leaf.json")
    documented = time.perf_counter()
    del data
    save_s = saved - built
    png_s, document_s = encoded - saved, documented - encoded - (encoded - saved)
    return {
        "build": built - start,
        "save": save_s,
        "png": png_s,
        "document": document_s,
        "write": max(0.0, save_s - png_s - document_s),
    }


def bench_per_scan(temp: Path, rounds: int) -> None:
    real = sorted(SCANS.glob("leafarea__A*.jpeg"))
    if not real:
        print("2. per scan -- skipped: no ../shared/scans")
        return
    from leafstudio.digitize.threads import one_thread

    out = temp / "per-scan"
    out.mkdir()
    _cost_s(real[0], out)  # imports, first-call set-up
    budgets = {
        "two threads (build_leaf's default)": contextlib.nullcontext,
        "one thread (a batch job's)": one_thread,
    }
    floors: dict[str, list[float]] = {name: [] for name in budgets}
    parts: dict[str, dict[str, list[float]]] = {name: {} for name in budgets}
    cpu: dict[str, list[float]] = {name: [] for name in budgets}
    for _ in range(rounds):
        for scan in real:
            for budget, limit in budgets.items():  # (alternating, in one process)
                with limit():
                    floors[budget].append(_floor_s(scan, out))
                    started = time.process_time()
                    seen = _cost_s(scan, out)
                    cpu[budget].append(time.process_time() - started)
                for name, seconds in seen.items():
                    parts[budget].setdefault(name, []).append(seconds)
    print(f"2. per scan -- {len(real)} LeafArea scans x {rounds} rounds, medians:")
    for budget in budgets:
        floor = statistics.median(floors[budget])
        median = {name: statistics.median(v) for name, v in parts[budget].items()}
        cost = median["build"] + median["save"]
        print(
            f"   {budget}: floor (read + threshold + contour + texture PNG written) "
            f"{floor * 1e3:.0f} ms; cost (build + save) {cost * 1e3:.0f} ms = "
            f"{cost / floor:.1f}x the floor; CPU of the cost "
            f"{statistics.median(cpu[budget]) * 1e3:.0f} ms (with the save's re-encodes)"
        )
        print(
            "     cost: "
            + ", ".join(f"{name} {median[name] * 1e3:.0f} ms" for name in ("build", "save"))
            + " (save: "
            + ", ".join(f"{n} {median[n] * 1e3:.0f} ms" for n in ("png", "document", "write"))
            + ")"
        )


def bench_memory(temp: Path, count: int, jobs: int) -> None:
    if count <= 0:
        return
    from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan, write_scan

    folder = temp / "big"
    folder.mkdir()
    for i in range(count):
        leaf = LeafSpec(blade_length_cm=20, blade_width_cm=12, petiole_length_cm=4)
        truth = synthesize_scan(leaf, ScanSpec(dpi=430, margin_cm=3), rng=i)
        write_scan(truth, folder / f"big{i}.png")
    h, w = truth.image_rgb.shape[:2]
    seconds, rows, summary = run(folder, temp / "outbig", jobs)
    print(
        f"3. memory -- {count} synthetic scans of {h}x{w} px ({h * w / 1e6:.1f} MP), "
        f"--jobs {jobs}: {seconds:.1f} s, {len(rows)} rows; {summary}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--scans", type=int, default=20)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--big-scans", type=int, default=2)
    parser.add_argument("--only", choices=("jobs", "per-scan", "memory"))
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as name:
        temp = Path(name)
        if args.only in (None, "jobs"):
            bench_jobs(temp, args.rounds, args.scans, args.jobs)
        if args.only in (None, "per-scan"):
            bench_per_scan(temp, args.rounds)
        if args.only in (None, "memory"):
            bench_memory(temp, args.big_scans, args.jobs)


if __name__ == "__main__":
    main()
