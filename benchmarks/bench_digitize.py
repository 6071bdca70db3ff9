"""End-to-end digitizer speed on the 3307x4677 scan, beside a bare OpenCV floor.

Run: ``python benchmarks/bench_digitize.py [SCAN]`` (default
``../shared/scans/leafareavision__raw_img1.jpg``). Runs, alternately (so both see the same
spells of a shared machine), 7 times each:

- the floor: ``cv2.imread`` + grey + Otsu threshold + largest external contour + its area;
- ``build_leaf`` end to end (read, segment, scale, petiole, outline, mesh, texture);

and prints their medians, the median and range of the ratio within each pair, the time of
each stage run one after another on one thread (their sum is the build's work, which the
build spreads over two threads), and the peak memory (``tracemalloc`` of Python
allocations, and the process's peak resident size). Asserts nothing.
"""

from __future__ import annotations

import resource
import statistics
import sys
import time
import tracemalloc
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2

from leafstudio.digitize import _region_model, build
from leafstudio.digitize.petiole import split_component
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.scale import find_scale
from leafstudio.digitize.segment import segment_leaves
from leafstudio.digitize.work import reduced, work_factor

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "scans" / "leafareavision__raw_img1.jpg"


def floor(path: Path) -> float:
    image = cv2.imread(str(path))
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    _, binary = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    return float(cv2.contourArea(max(contours, key=cv2.contourArea)))


def stages(path: Path) -> list[tuple[str, float]]:
    """Each stage of a build, one after another on this thread: ``(name, seconds)``."""
    out = []
    t = time.perf_counter()
    scan = read_scan(path)
    out.append(("read (full decode)", time.perf_counter() - t))
    factor = work_factor(scan.rgb.shape)
    t = time.perf_counter()
    copy = reduced(scan.rgb, factor)
    out.append((f"working copy (1/{factor})", time.perf_counter() - t))
    t = time.perf_counter()
    regions = segment_leaves(copy)
    out.append(("segment", time.perf_counter() - t))
    t = time.perf_counter()
    scale = find_scale(scan, build._union(regions), mask_factor=factor)
    out.append(("scale", time.perf_counter() - t))
    with ThreadPoolExecutor(max_workers=1) as pool:
        t = time.perf_counter()
        region = regions[0]
        split = split_component(
            region.crop_mask, region.crop_filled, (0, 0), region.crop_mask.shape
        )
        out.append(("petiole", time.perf_counter() - t))
        del split
        t = time.perf_counter()
        _region_model.model_from_region(  # (a region of the working copy)
            scan,
            factor,
            region,
            lambda: _region_model.Stealable.done(scale),
            pool,
            tolerance_mm=None,
            motion=None,
        )
        out.append(("model (petiole again, outline, mesh, texture)", time.perf_counter() - t))
    return out


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    if not path.exists():
        sys.exit(f"{path}: not found (the real scans live in ../shared/scans)")
    floor(path)
    build.build_leaf(path)  # warm-up: imports, caches
    floors, builds = [], []
    for _ in range(7):
        t = time.perf_counter()
        floor(path)
        floors.append(time.perf_counter() - t)
        t = time.perf_counter()
        build.build_leaf(path)
        builds.append(time.perf_counter() - t)
    floor_s, full_s = statistics.median(floors), statistics.median(builds)
    ratios = sorted(b / f for b, f in zip(builds, floors, strict=True))
    print(f"scan: {path.name}")
    print(f"floor (cv2 read + Otsu + largest contour + area): {floor_s:.3f} s")
    print(
        f"build_leaf end to end:                            {full_s:.3f} s  "
        f"ratio {full_s / floor_s:.1f}  (targets: <= 3x the floor, < 1 s)"
    )
    print(
        f"ratio within each pair: median {statistics.median(ratios):.2f}, "
        f"{ratios[0]:.2f} to {ratios[-1]:.2f}"
    )
    print("stages, one after another on one thread:")
    for name, seconds in stages(path):
        print(f"  {name:30s} {seconds:.3f} s")
    tracemalloc.start()
    build.build_leaf(path)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"peak Python allocations during one build: {peak / 2**20:.0f} MiB; "
        f"process peak resident: {rss_mib:.0f} MiB"
    )


if __name__ == "__main__":
    main()
