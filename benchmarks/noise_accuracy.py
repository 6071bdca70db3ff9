"""Accuracy of the three generators, as the three estimators read them.

Run: ``python benchmarks/noise_accuracy.py``. Prints mean estimate and its standard error
over 50 realisations of 4096 points (fixed seeds) for H = 0.2 .. 0.8: the figures quoted in
docs/noise.md (RMD's bias away from H = 0.5 among them).
"""

from __future__ import annotations

import numpy as np

from leafstudio.noise import (
    davies_harte,
    hurst_dfa,
    hurst_variogram,
    midpoint_displacement,
    spectral_slope,
    spectral_synthesis,
)

REALISATIONS = 50
LEVELS = 12


def generate(method: str, hurst: float, seed: int) -> np.ndarray:
    if method == "rmd":
        return midpoint_displacement(LEVELS, hurst, rng=seed)
    if method == "exact":
        return davies_harte(1 << LEVELS, hurst, rng=seed)
    return spectral_synthesis(1 << LEVELS, 2 * hurst + 1, rng=seed)


def main() -> None:
    print(f"mean +- standard error over {REALISATIONS} paths of {1 << LEVELS} points")
    print("method    H    variogram H      DFA H          beta (2H+1)")
    for method in ("exact", "rmd", "spectral"):
        for hurst in (0.2, 0.35, 0.5, 0.65, 0.8):
            paths = [generate(method, hurst, 10_000 + s) for s in range(REALISATIONS)]
            cells = []
            for estimate in (hurst_variogram, hurst_dfa, spectral_slope):
                values = np.array([estimate(p) for p in paths])
                se = values.std(ddof=1) / np.sqrt(values.size)
                cells.append(f"{values.mean():.3f} +- {se:.3f}")
            print(f"{method:8s} {hurst:4.2f}  " + "   ".join(cells) + f"   ({2 * hurst + 1:.1f})")


if __name__ == "__main__":
    main()
