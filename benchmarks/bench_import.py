"""Import cost of the public API, beside ``import numpy`` measured in the same run.

Run: ``python benchmarks/bench_import.py [runs]``. Prints figures; asserts nothing (see
README). Each import is timed in a fresh interpreter (``python -c "import X"`` minus a bare
``python -c pass``), alternating the modules run after run so a busy spell hits all of them.
Targets (issue 13): ``import leafstudio`` <= 0.3 s, ``import leafstudio.noise`` <= 0.6 s.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

MODULES = ("numpy", "leafstudio", "leafstudio.noise", "leafstudio.digitize", "scipy.signal")


def wall_s(code: str) -> float:
    """Wall time of a fresh interpreter running `code`."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - start


def main(runs: int = 7) -> None:
    times: dict[str, list[float]] = {name: [] for name in ("(bare)", *MODULES)}
    for _ in range(runs):
        times["(bare)"].append(wall_s("pass"))
        for name in MODULES:
            times[name].append(wall_s(f"import {name}"))
    bare = statistics.median(times["(bare)"])
    numpy_s = statistics.median(times["numpy"]) - bare
    print(f"interpreter start (subtracted): {bare:.3f} s; median of {runs} alternated runs")
    for name in MODULES:
        cost = statistics.median(times[name]) - bare
        print(f"import {name:22s} {cost:6.3f} s   {cost / numpy_s:5.2f} x numpy")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
