"""Noise and motion speed, each beside a baseline measured in the same run.

Run: ``python benchmarks/bench_noise.py``. Prints figures; asserts nothing (see README).

- RMD and Davies-Harte at 2**16 and 2**20 samples, beside numpy's ``standard_normal`` of the
  same size (the floor: any generator must draw at least that many normals);
- the per-frame cost of sampling three channels (a frame loop, one time per call);
- one ``leaf_pose`` update of 10,000 leaves (phases scattered over a minute).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from leafstudio.motion import MotionParams, leaf_pose, scatter_leaf_phases
from leafstudio.noise import davies_harte, midpoint_displacement
from leafstudio.noise.exact import _spectral_amplitudes


def median_time_s(fn: Callable[[], object], repeats: int) -> float:
    """Median wall time of `repeats` calls after one warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def generators() -> None:
    rng = np.random.default_rng(0)
    print("generator                 n   time [ms]   floor [ms]   ratio  (target)")
    for levels in (16, 20):
        n = 1 << levels
        repeats = 40 if levels == 16 else 8
        floor = median_time_s(lambda n=n: rng.standard_normal(n + 1), repeats)
        rmd = median_time_s(lambda k=levels: midpoint_displacement(k, 0.7, rng=rng), repeats)
        exact = median_time_s(lambda n=n: davies_harte(n, 0.7, rng=rng), repeats)

        def exact_cold(n: int = n) -> None:
            _spectral_amplitudes.cache_clear()
            davies_harte(n, 0.7, rng=rng)

        cold = median_time_s(exact_cold, max(3, repeats // 4))
        for name, value, target in (
            ("midpoint_displacement", rmd, "<= 2.5"),
            ("davies_harte (cached)", exact, "<= 5"),
            ("davies_harte (cold)", cold, "-"),
        ):
            print(
                f"{name:22s} 2^{levels}  {value * 1e3:9.2f}   {floor * 1e3:9.2f}   "
                f"{value / floor:5.2f}  ({target})"
            )


def frames() -> None:
    params = MotionParams()
    channels = (params.channel_x, params.channel_y, params.channel_roll)
    fps = 60.0
    n_frames = 60 * 60 * 5  # five minutes of frames
    for channel in channels:
        channel.sample(0.0)
    start = time.perf_counter()
    for frame in range(n_frames):
        t = frame / fps
        for channel in channels:
            channel.sample(t)
    per_frame = (time.perf_counter() - start) / n_frames
    print(f"3 channels per frame (5 min at 60 fps, scalar): {per_frame * 1e6:7.1f} us  (<= 50)")
    start = time.perf_counter()
    for frame in range(n_frames // 10):
        leaf_pose(params, frame / fps)
    per_pose = (time.perf_counter() - start) / (n_frames // 10)
    print(f"leaf_pose of one leaf per frame (with transform): {per_pose * 1e6:7.1f} us")


def many_leaves() -> None:
    params = MotionParams()
    phases = scatter_leaf_phases(10_000, seed=1, spread_s=60.0)
    frame = [0]

    def update() -> None:
        frame[0] += 1
        leaf_pose(params, frame[0] / 60.0, leaf_phase_s=phases)

    per_update = median_time_s(update, 200)
    baseline = median_time_s(lambda: np.cos(phases) @ np.ones(3), 200)
    print(
        f"leaf_pose, 10,000 leaves per frame: {per_update * 1e3:6.2f} ms  (<= 3)  "
        f"[numpy cos of the same 30,000 phases: {baseline * 1e3:.2f} ms, ratio "
        f"{per_update / baseline:.1f}]"
    )


if __name__ == "__main__":
    generators()
    frames()
    many_leaves()
