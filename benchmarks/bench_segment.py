"""Segmentation speed on two large real scans, beside the cost of decoding each one.

Run: ``python benchmarks/bench_segment.py [SCANS_DIR]`` (default ``../shared/scans``). For
each scan, runs alternately (so both see the same spells of a shared machine), 5 times each:

- the baseline: ``read_scan`` of the same file (a full decode to 8-bit RGB), the least any
  digitizing of it costs;
- ``segment_leaves`` of the decoded picture (its full resolution, not a working copy);

and prints their medians, the ratio of the medians, and the median and range of the ratio
within each pair. The figures once asserted by the segmentation tests are printed beside
them as targets. Asserts nothing.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import segment_leaves

__all__ = ["SCANS", "main", "measure"]

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "scans"

#: The scans, with the segmentation time their tests once asserted (seconds).
SCANS = (
    ("leafareavision__raw_img1.jpg", 2.0),  # 3307 x 4677, one leaf on a light bed
    ("plantcvmulti__O_HLP_1_P_LEAF_2022-12-07_09_32_15.jpg", 4.0),  # 4608 x 3456, 15 leaves
)


def measure(path: Path, repeats: int = 5) -> tuple[list[float], list[float]]:
    """``(decode_s, segment_s)``: `repeats` timings of each, taken alternately."""
    rgb = read_scan(path).rgb
    segment_leaves(rgb)  # warm-up: imports, caches
    decodes, segments = [], []
    for _ in range(repeats):
        t = time.perf_counter()
        rgb = read_scan(path).rgb
        decodes.append(time.perf_counter() - t)
        t = time.perf_counter()
        segment_leaves(rgb)
        segments.append(time.perf_counter() - t)
    return decodes, segments


def main() -> None:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT
    width = max(len(name) for name, _ in SCANS)
    print(f"{'scan':{width}s}  decode [s]  segment [s]  ratio  (target)")
    for name, target_s in SCANS:
        path = folder / name
        if not path.exists():
            print(f"{name}: not found (the real scans live in ../shared/scans)")
            continue
        decodes, segments = measure(path)
        decode_s, segment_s = statistics.median(decodes), statistics.median(segments)
        ratios = sorted(s / d for s, d in zip(segments, decodes, strict=True))
        print(
            f"{name:{width}s}  {decode_s:10.3f}  {segment_s:11.3f}  {segment_s / decode_s:5.2f}  "
            f"(< {target_s:.0f} s)"
        )
        print(
            f"{'':{width}s}  ratio within each pair: median {statistics.median(ratios):.2f}, "
            f"{ratios[0]:.2f} to {ratios[-1]:.2f}"
        )


if __name__ == "__main__":
    main()
