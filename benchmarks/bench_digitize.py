"""End-to-end digitizer speed on the 3307x4677 scan, beside a bare OpenCV floor.

Run: ``python benchmarks/bench_digitize.py [SCAN]`` (default
``../shared/scans/leafareavision__raw_img1.jpg``). Prints the median of 5 runs of

- the floor: ``cv2.imread`` + grey + Otsu threshold + largest external contour + its area;
- ``build_leaf`` end to end (read, segment, scale, petiole, outline, mesh, texture), with the
  time of each stage from one run;

their ratio, and the peak memory (``tracemalloc`` of Python allocations, and the process's peak
resident size). Asserts nothing.
"""

from __future__ import annotations

import resource
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import cv2

from leafstudio.digitize import build
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.scale import find_scale
from leafstudio.digitize.segment import segment_leaves

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "scans" / "leafareavision__raw_img1.jpg"


def floor(path: Path) -> float:
    image = cv2.imread(str(path))
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    _, binary = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    return float(cv2.contourArea(max(contours, key=cv2.contourArea)))


def median_s(fn, repeats: int = 5) -> float:  # type: ignore[no-untyped-def]
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def stages(path: Path) -> list[tuple[str, float]]:
    out = []
    t = time.perf_counter()
    scan = read_scan(path)
    out.append(("read", time.perf_counter() - t))
    t = time.perf_counter()
    regions = segment_leaves(scan.rgb)
    out.append(("segment", time.perf_counter() - t))
    t = time.perf_counter()
    scale = find_scale(scan, build._union(regions))
    out.append(("scale", time.perf_counter() - t))
    t = time.perf_counter()
    build.model_from_region(scan, regions[0], scale)
    out.append(("petiole+outline+mesh+texture", time.perf_counter() - t))
    return out


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    if not path.exists():
        sys.exit(f"{path}: not found (the real scans live in ../shared/scans)")
    floor(path)
    build.build_leaf(path)  # warm-up: imports, caches
    floor_s = median_s(lambda: floor(path))
    full_s = median_s(lambda: build.build_leaf(path))
    print(f"scan: {path.name}")
    print(f"floor (cv2 read + Otsu + largest contour + area): {floor_s:.3f} s")
    print(
        f"build_leaf end to end:                            {full_s:.3f} s  "
        f"ratio {full_s / floor_s:.1f}  (targets: <= 3x the floor, < 1 s)"
    )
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
