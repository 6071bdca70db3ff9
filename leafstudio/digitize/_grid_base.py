"""A faint line pattern's fundamental and its confirmation, judged against chance.

The coherent spectrum (:mod:`leafstudio.digitize._grid_coherent`) of a faint grid shows its
harmonics among peaks that are not the grid's: JPEG's blocks beat with the grid's lines
(peaks at a block frequency plus or minus a harmonic), dust and the paper's grain leave a
few more. The largest frequency whose multiples explain nearly all peaks may then be a
sub-harmonic of the pattern's (a half, a third, ...) that explains a stray peak by chance;
:func:`promoted` raises it back where the peaks it adds are what chance would give
(:func:`chance_tail`).
"""

from __future__ import annotations

import math
from typing import Final

from leafstudio.digitize._grid_harmonics import _is_harmonic

__all__ = [
    "chance_tail",
    "promoted",
]

_MAX_DIVISOR: Final[int] = 12  # a fundamental is raised by at most this factor
_MIN_EXPLAINED: Final[int] = 3  # peaks a raised fundamental still explains, at least
_CHANCE: Final[float] = 0.05  # peaks a sub-harmonic adds this likely by chance: not its own


def _tolerance(freq: float) -> float:
    """How far (bins) a peak may lie off a multiple and count as on it (see ``_is_harmonic``)."""
    return max(1.0, 0.004 * freq)


def chance_tail(count: int, expected: float) -> float:
    """``P(X >= count)`` for a Poisson variable ``X`` of mean ``expected``."""
    term, below = math.exp(-expected), 0.0
    for i in range(count):
        below += term
        term *= expected / (i + 1)
    return max(0.0, 1.0 - below)


def promoted(
    fundamental: float | None,
    explained: list[tuple[int, float, float]],
    peaks: list[tuple[float, float, float]],
) -> tuple[float | None, list[tuple[int, float, float]]]:
    """The fundamental, raised to a multiple of it where the peaks it adds are chance.

    ``fundamental`` (bins) and ``explained`` (``(harmonic, bin, weight)``) are
    :func:`~leafstudio.digitize._grid_harmonics._fundamental`'s reading of ``peaks``
    (``(frequency_bin, power, snr)``). A stray peak (JPEG's blocks beating with the lines,
    dust) lies on some multiple of a small enough frequency: the fundamental that explains
    it may be a sub-harmonic of the pattern's. The fundamental ``f`` is raised to ``k f``
    (``k`` from :data:`_MAX_DIVISOR` down to 2, the largest that passes) when ``k f``
    explains the strongest peak and at least :data:`_MIN_EXPLAINED` peaks, and the peaks
    that ``f`` explains but ``k f`` does not are no more than the others (those ``k f``
    does not explain) would put on ``f``'s other multiples by chance: a Poisson tail of at
    least :data:`_CHANCE`, each peak's chance ``2 t (k - 1) / (k f)`` (``t`` its tolerance).
    The raised fundamental is refined by least squares over its peaks.
    """
    if fundamental is None or not peaks:
        return fundamental, explained
    strongest = max(peaks, key=lambda p: p[1])[0]
    for k in range(_MAX_DIVISOR, 1, -1):
        raised = _raised(fundamental, k, strongest, peaks)
        if raised is not None:
            return raised
    return fundamental, explained


def _raised(
    fundamental: float, k: int, strongest: float, peaks: list[tuple[float, float, float]]
) -> tuple[float, list[tuple[int, float, float]]] | None:
    """``k`` times ``fundamental``, refined, and its peaks, where it passes (:func:`promoted`)."""
    base = k * fundamental
    if not _is_harmonic(strongest, base):
        return None
    on = [_is_harmonic(p[0], base) for p in peaks]
    if sum(on) < _MIN_EXPLAINED:
        return None
    others = [p[0] for p, kept in zip(peaks, on, strict=True) if not kept]
    gained = sum(_is_harmonic(f, fundamental) for f in others)
    expected = sum(min(1.0, 2.0 * _tolerance(f) * (k - 1) / base) for f in others)
    if chance_tail(gained, expected) < _CHANCE:
        return None
    kept_peaks = [
        (round(p[0] / base), p[0], w)
        for p, w, kept in zip(peaks, _weights(peaks), on, strict=True)
        if kept
    ]
    numerator = sum(w * m * f for m, f, w in kept_peaks)
    denominator = sum(w * m * m for m, _, w in kept_peaks)
    return numerator / denominator, kept_peaks


def _weights(peaks: list[tuple[float, float, float]]) -> list[float]:
    """Each peak's weight in a fundamental's fit: the log of its snr (as ``_fundamental``)."""
    return [math.log(p[2]) for p in peaks]
