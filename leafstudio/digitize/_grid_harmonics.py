"""Reading a line pattern's spectral peaks: its fundamental and its minor line spacing.

Shared by the two grid searches of :mod:`leafstudio.digitize._grid` (averaged power
spectra) and :mod:`leafstudio.digitize._grid_coherent` (the coherent spectrum). A peak is
``(frequency_bin, power, snr)``, the frequency in bins of an ``nfft``-point transform.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MIN_PERIOD_PX",
    "_best_base",
    "_faint_multiple",
    "_fundamental",
    "_is_harmonic",
    "_is_tooth",
    "_jpeg_bins",
    "_minor_multiple",
    "_power_near",
    "_refine",
]

#: Periods below this are not searched, pixels.
MIN_PERIOD_PX: Final[float] = 2.5
_RISING_TOOTH: Final[float] = 1.25  # a tooth over the harmonic two below it, at least
_FALLING_TOOTH: Final[float] = 4.0  # ... and over the one two above it


def _jpeg_bins(nfft: int) -> list[float]:
    return [nfft * m / 16.0 for m in range(1, 8)]


def _refine(spectrum: NDArray[np.float64], k: int) -> float:
    """Sub-bin peak position by a parabola through the log power at k-1, k, k+1."""
    y0, y1, y2 = np.log(np.maximum(spectrum[k - 1 : k + 2], 1e-300))
    denominator = y0 - 2.0 * y1 + y2
    if denominator >= 0:
        return float(k)
    return float(k + 0.5 * (y0 - y2) / denominator)


def _fundamental(
    peaks: list[tuple[float, float, float]], *, enough: float = 0.9, lowest: float = 2.0
) -> tuple[float | None, list[tuple[int, float, float]]]:
    """The largest frequency whose multiples explain (nearly) all peaks, refined by least squares.

    Returns the fundamental (in bins, at least ``lowest``) and the explained peaks as
    ``(harmonic, bin, weight)``; ``enough`` is as in :func:`_best_base`.
    """
    weights = [math.log(p[2]) for p in peaks]
    total = sum(weights)
    best = _best_base(peaks, weights, total, enough=enough, lowest=lowest)
    if best is None or best[0] < 0.6 * total:
        return None, []
    base = best[1]
    explained = [
        (round(freq / base), freq, weight)
        for (freq, _, _), weight in zip(peaks, weights, strict=True)
        if _is_harmonic(freq, base)
    ]
    numerator = sum(w * m * f for m, f, w in explained)
    denominator = sum(w * m * m for m, _, w in explained)
    return numerator / denominator, explained


def _is_harmonic(freq: float, base: float) -> bool:
    """Whether ``freq`` lies on a multiple (>= 1) of ``base``, to a bin or 0.4 %."""
    m = round(freq / base)
    return m >= 1 and abs(freq - m * base) <= max(1.0, 0.004 * freq)


def _best_base(
    peaks: list[tuple[float, float, float]],
    weights: list[float],
    total: float,
    *,
    enough: float = 0.9,
    lowest: float = 2.0,
) -> tuple[float, float] | None:
    """``(score, fundamental)`` of the best-explaining candidate of at least ``lowest`` bins.

    The candidates (each peak over 1 .. 12) are tried from the largest down; the score of
    one is the weight of the peaks on its multiples, and the first to explain ``enough``
    (a fraction) of ``total`` wins at once; else the first of the highest score.
    """
    best: tuple[float, float] | None = None  # (score, fundamental)
    candidates = sorted({p[0] / m for p in peaks for m in range(1, 13)}, reverse=True)
    for base in candidates:
        if base < lowest:
            break
        score = 0.0
        for (freq, _, _), weight in zip(peaks, weights, strict=True):
            if _is_harmonic(freq, base):
                score += weight
        if best is None or score > best[0] + 1e-9:
            best = (score, base)
        if score >= enough * total:
            return (score, base)
    return best


def _minor_multiple(power: dict[int, float]) -> int:
    """Which harmonic of the pattern's fundamental is the minor line spacing.

    First, heavier lines every 5 or 10 minor lines: harmonic 5 (then 10) of the pattern is
    the minor spacing if it stands out as a tooth, 3x above both neighbouring harmonics (5 is
    tried first, so the second harmonic of 1 mm lines on a 5 mm pattern is not taken for
    0.5 mm lines). Otherwise the finest lines are the harmonic ``r`` (1 for a plain grid, or
    2) that is at least half the strongest and above which only multiples of ``r`` stay
    strong (every other harmonic under half of ``r``'s); failing that, the strongest.
    """
    top = max(power.values())
    for r in (5, 10):
        if r not in power or r - 1 not in power or r + 1 not in power:
            continue
        tooth = power[r]
        if tooth >= 0.05 * top and tooth >= 3.0 * max(power[r - 1], power[r + 1]):
            return r
    for r in (1, 2):
        if r not in power or power[r] < 0.5 * top:
            continue
        others = [p for m, p in power.items() if m > r and m % r != 0]
        if not others or max(others) < 0.5 * power[r]:
            return r
    return max(power, key=lambda m: power[m])


def _faint_multiple(power: dict[int, float], *, floor: float = 20.0) -> int:
    """Which harmonic of a faint pattern's fundamental is the minor line spacing: 10, 5, 2 or 1.

    ``power`` holds the harmonics' strengths, each comparable with the others (1, 2, ...).
    Heavier lines every 5 or 10 minor lines make harmonic 5 (then 10) a tooth: 3x above the
    harmonics either side and 2x above those two away (on 1 mm paper read at a 10 mm period, the 5th
    harmonic, where the 5 mm lines cancel the 10 mm ones, is lower than its even
    neighbours); or :data:`_RISING_TOOTH` times above the harmonic two below and
    :data:`_FALLING_TOOTH` times above the one two above it: the 5 mm lines of 1 mm paper
    raise the 8th harmonic of its 10 mm pattern near the tooth, but its 12th stays far
    under it, where 5 mm lines read at 10 mm have their 12th harmonic near their 10th. A thin
    line half-way between heavy ones (5 mm squares with heavier lines every 10 mm), or a pattern
    read at twice its period, makes the even harmonics stronger than the odd ones between them:
    2 when the median of ``P[m] / sqrt(P[m-1] P[m+1])`` over the even ``m`` whose triple reaches
    ``floor`` is at least 1.6 (over two such at least).
    Otherwise 1.
    """
    top = max(power.values())
    for r in (5, 10):
        if _is_tooth(power, r, top):
            return r
    ratios = [
        power[m] / math.sqrt(max(power[m - 1] * power[m + 1], 1e-30))
        for m in power
        if m % 2 == 0 and m + 1 in power and max(power[m - 1], power[m], power[m + 1]) >= floor
    ]
    if len(ratios) >= 2 and float(np.median(ratios)) >= 1.6:
        return 2
    return 1


def _is_tooth(power: dict[int, float], r: int, top: float) -> bool:
    """Whether harmonic ``r`` is a tooth in ``power`` (see :func:`_faint_multiple`)."""
    if r not in power or r - 1 not in power or r + 1 not in power:
        return False
    beside = max(power[r - 1], power[r + 1])
    below, above = power.get(r - 2, 0.0), power.get(r + 2, 0.0)
    return (
        power[r] >= 0.05 * top
        and power[r] >= 3.0 * beside
        and (
            power[r] >= 2.0 * max(below, above)
            or (power[r] >= _RISING_TOOTH * below and power[r] >= _FALLING_TOOTH * above)
        )
    )


def _power_near(spectrum: NDArray[np.float64], freq: float) -> float:
    k = round(freq)
    lo, hi = max(k - 1, 0), min(k + 2, len(spectrum))
    return float(spectrum[lo:hi].max()) if hi > lo else 0.0
