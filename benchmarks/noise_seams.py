"""Seams of NoiseChannel: variance and lag-1 increment correlation at joins vs elsewhere.

Run: ``python benchmarks/noise_seams.py``. 100 seeds x 120 s at 60 fps, period 2 s, per method
and H: the figures quoted in docs/noise.md (tests/core/test_noise_channel.py asserts the limits:
variance ratio >= 0.95, correlation difference <= 0.05).
"""

from __future__ import annotations

import numpy as np

from leafstudio.noise import METHODS, NoiseChannel

FPS, SECONDS, SEEDS, PERIOD_S = 60.0, 120.0, 100, 2.0


def main() -> None:
    t = np.arange(int(SECONDS * FPS)) / FPS
    print("method    H     var(join)/var(else)   lag-1 corr join   elsewhere   difference")
    for method in METHODS:
        for hurst in (0.2, 0.5, 0.8):
            n = np.array(
                [NoiseChannel(hurst, PERIOD_S, 0.0, s, method).sample(t) for s in range(SEEDS)]
            )
            joins = NoiseChannel(hurst, PERIOD_S, 0.0, 0, method).join_times_s(SECONDS)
            at_join = np.abs(t[:, None] - joins[None, :]).min(axis=1) < 0.5 / FPS
            variance = n.var(axis=0)
            ratio = variance[at_join].mean() / variance[~at_join].mean()
            steps = np.diff(n, axis=1)
            pair = at_join[1:-1]
            a, b = steps[:, :-1], steps[:, 1:]
            seam = np.corrcoef(a[:, pair].ravel(), b[:, pair].ravel())[0, 1]
            rest = np.corrcoef(a[:, ~pair].ravel(), b[:, ~pair].ravel())[0, 1]
            print(
                f"{method:8s} {hurst:4.2f}   {ratio:8.3f}             {seam:7.3f}         "
                f"{rest:7.3f}    {seam - rest:+.3f}"
            )


if __name__ == "__main__":
    main()
