"""The coherent spectrum of evenly spaced lines of a scan, in which faint graph paper stands out.

Averaging the power spectra of many rows (:mod:`leafstudio.digitize._grid`) only smooths the
noise floor; a grid a few grey levels deep stays under it. Here the rows' complex spectra are
summed *with their phases*: evenly spaced lines are transformed along their length and then
across the lines, so that at each frequency along the lines every shear (the small tilt of
paper laid by hand on the glass) is tried at once, and the lines of a grid add up in
amplitude (their power grows with the square of the number of lines) while noise adds up in
power only. Each cell of that two-dimensional spectrum is divided by the median over all
shears at its frequency (the noise floor: a grid fills one shear, noise all of them).

Two channels are used and their normalised powers added: the blue-minus-red difference (a
blue or cyan line on grey paper changes it most, while the paper's own grain and dust, grey,
cancel in it) and the luma (which JPEG keeps at full resolution where it halves and coarsens
the colour difference).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from leafstudio.digitize._grid_base import chance_tail, promoted
from leafstudio.digitize._grid_harmonics import (
    MIN_PERIOD_PX,
    _faint_multiple,
    _fundamental,
    _is_harmonic,
    _jpeg_bins,
    _refine,
)

__all__ = [
    "CoherentSpectrum",
    "coherent_spectrum",
    "evenly_spaced",
    "faint_axis",
    "family_of",
    "harmonics_confirm",
    "power_at",
]

#: Luma weights (ITU-R BT.601) and the blue-minus-red difference, the two channels searched.
_CHANNELS: Final[NDArray[np.float32]] = np.array(
    [[0.299, 0.587, 0.114], [-1.0, 0.0, 1.0]], dtype=np.float32
)
_MIN_PAPER: Final[float] = 0.1  # a line with less paper than this is left out (zeroed)
_CLIP_SIGMAS: Final[float] = 4.0  # dust and the leaf's rim are clipped at this many sigmas
_MIN_Z: Final[float] = 20.0  # a line's coherent power over its noise floor (about 2)
_MIN_PROMINENCE: Final[float] = 4.0  # ... and over its shear's neighbouring frequencies
_MAX_TILT: Final[float] = math.tan(math.radians(12.0))  # steeper tilts are not searched
_SHEAR_SLACK: Final[float] = 1.5  # shear bins a grid's harmonic may lie off its tilt's line
_CONFIRM_SHEAR_SLACK: Final[float] = 3.0  # ... when it confirms the other axis's lines
_CONFIRM_HITS: Final[int] = 2  # harmonics of one axis's lines the other axis shows, at least
_CONFIRM_CHANCE: Final[float] = 0.005  # ... which chance alone would give this seldom, at most
_SIDELOBE_BINS: Final[float] = 2.5  # a weaker peak this close to a stronger one is its sidelobe
_MIN_EXPLAINED: Final[int] = 3  # peaks on the fundamental's multiples
_MIN_PERIODS: Final[float] = 6.0  # minor periods along a line, at least
_ENOUGH: Final[float] = 0.75  # the fundamental explains this much of its family's weight
_PEAK_SLACK: Final[float] = 0.01  # a peak this close (relative) to a frequency is at it
_UNSHEARED: Final[tuple[int, ...]] = (0, 1, -1)  # shear bins a fixed pattern leaks into
_FLOOR_BINS: Final[int] = 31  # frequencies over which an unsheared noise floor is taken


@dataclass(frozen=True)
class CoherentSpectrum:
    """Coherent power of evenly spaced lines, normalised by its noise floor.

    Attributes
    ----------
    power : ndarray of float32, shape (n_lines, nfft // 2 + 1)
        For each shear bin (rows, in FFT order) and frequency bin along the lines (columns),
        the summed normalised power of the channels: about 2 (the mean of a Gamma(2, 1)
        variable) where there is only noise.
    strength : ndarray of float32, shape (n_lines, nfft // 2 + 1)
        The coherent power itself, each channel's divided by its noise floor's mean over all
        frequencies: it compares different frequencies as the scan holds them (JPEG's
        quieter high frequencies do not raise the fine harmonics, and a strong harmonic
        that leaks over many shears does not raise its own floor).
    nfft : int
        Length of the transform along the lines (frequency bin ``k`` is ``k / nfft`` cycles
        per pixel).
    stride_px : int
        Spacing of the lines, pixels (shear bin ``v`` is ``v / (n_lines * stride_px)``
        cycles per pixel across the lines, modulo ``1 / stride_px``).
    """

    power: NDArray[np.float32]
    strength: NDArray[np.float32]
    nfft: int
    stride_px: int

    @property
    def best(self) -> tuple[NDArray[np.float32], NDArray[np.intp]]:
        """The strongest shear's power at each frequency, and that shear's signed bin."""
        column = np.argmax(self.power, axis=0)
        strongest = np.take_along_axis(self.power, column[np.newaxis, :], axis=0)[0]
        n = self.power.shape[0]
        signed: NDArray[np.intp] = np.where(column > n // 2, column - n, column)
        return strongest, signed


def evenly_spaced(count: int, most: int) -> tuple[NDArray[np.intp], int]:
    """Up to ``most`` indices out of ``count`` at one fixed stride, centred; and the stride."""
    stride = max(1, count // most)
    n = min(most, count // stride)
    start = (count - (n - 1) * stride - 1) // 2
    index: NDArray[np.intp] = start + stride * np.arange(n, dtype=np.intp)
    return index, stride


def coherent_spectrum(
    lines: NDArray[Any], keep: NDArray[np.bool_], stride_px: int
) -> CoherentSpectrum | None:
    """The coherent spectrum of ``lines``, ``stride_px`` apart, where ``keep`` shows paper.

    Parameters
    ----------
    lines : ndarray, shape (n, L, 3) or (n, L)
        Evenly spaced rows (or columns) of the scan, in order.
    keep : ndarray of bool, shape (n, L)
        True on paper; the leaf and its rim are set to the line's paper mean (zero after
        it is removed), as are whole lines with under 10 % paper.
    stride_px : int
        Spacing of the lines in the scan, pixels.

    Returns
    -------
    CoherentSpectrum or None
        None when there are fewer than 8 lines or they are shorter than 32 pixels.
    """
    n, length = keep.shape
    if n < 8 or length < 32:
        return None
    signal = _channels(lines)
    paper = keep.sum(axis=1)
    signal *= keep
    mean = signal.sum(axis=2) / np.maximum(paper, 1)
    signal -= mean[..., np.newaxis].astype(np.float32)
    signal *= keep
    signal[:, paper < _MIN_PAPER * length] = 0.0
    for channel in signal:  # (in place: clip the dust and anything else far off the paper)
        scale = 1.2533 * float(np.abs(channel).sum()) / max(int(paper.sum()), 1)
        if scale > 0:
            np.clip(channel, -_CLIP_SIGMAS * scale, _CLIP_SIGMAS * scale, out=channel)
    signal *= np.hanning(length).astype(np.float32)
    nfft = scipy.fft.next_fast_len(length, real=True)
    along = scipy.fft.rfft(signal, n=nfft, axis=2)
    along *= np.hanning(n).astype(np.float32)[np.newaxis, :, np.newaxis]
    across = scipy.fft.fft(along, axis=1)
    power = across.real**2 + across.imag**2
    # The floor from the lowest quarter of the shears (of an exponential variable's mean,
    # 0.2877 of it lie under the quartile): a strong grid leaks over many of them.
    floor = np.partition(power, n // 4, axis=1)[:, n // 4] / 0.2877
    normalised = power / np.maximum(floor, 1e-30)[:, np.newaxis, :]
    # A pattern fixed to the image's columns (a scanner's streaks) is the same in every line:
    # unsheared, and spread over all frequencies. There the floor is the median along them.
    for v in _UNSHEARED:
        normalised[:, v] /= np.maximum(_running_floor(normalised[:, v]), 1.0)
    total: NDArray[np.float32] = normalised.sum(axis=0).astype(np.float32)
    level = np.maximum(floor.mean(axis=1), 1e-30)[:, np.newaxis, np.newaxis]
    strength: NDArray[np.float32] = (power / level).sum(axis=0).astype(np.float32)
    return CoherentSpectrum(total, strength, int(nfft), int(stride_px))


def _channels(lines: NDArray[Any]) -> NDArray[np.float32]:
    """The searched channels of ``lines`` (luma, blue minus red; or the grey), ``(k, n, L)``."""
    if lines.ndim == 2:
        grey: NDArray[np.float32] = np.asarray(lines, dtype=np.float32)[np.newaxis].copy()
        return grey
    red, green, blue = (np.asarray(lines[..., c], dtype=np.float32) for c in range(3))
    out = np.empty((len(_CHANNELS), *red.shape), dtype=np.float32)
    for k, (wr, wg, wb) in enumerate(_CHANNELS.tolist()):
        np.multiply(red, wr, out=out[k])
        out[k] += wg * green if wg else 0.0
        out[k] += wb * blue
    return out


def _running_floor(rows: NDArray[np.float32]) -> NDArray[np.float32]:
    """Each row's noise floor along it, as an exponential variable's mean from its median.

    The medians of blocks of :data:`_FLOOR_BINS` bins, interpolated linearly between.
    """
    count, bins = rows.shape
    blocks = max(1, bins // _FLOOR_BINS)
    edge = blocks * _FLOOR_BINS
    medians = np.median(rows[:, :edge].reshape(count, blocks, -1), axis=2) / np.log(2.0)
    centres = (np.arange(blocks) + 0.5) * (edge / blocks)
    where = np.arange(bins, dtype=np.float64)
    out = np.stack([np.interp(where, centres, m) for m in medians])
    result: NDArray[np.float32] = out.astype(np.float32)
    return result


@dataclass(frozen=True)
class _Peak:
    """A peak of the coherent spectrum: frequency (bins, refined), power, signed shear bin."""

    freq: float
    z: float
    shear: int


def faint_axis(
    spectrum: CoherentSpectrum, length: int, tilt: float | None = None
) -> tuple[float, int | None, float, float] | None:
    """A grid in the coherent ``spectrum`` of lines ``length`` pixels long.

    The spectrum's peaks (:func:`_faint_peaks`) that lie on one tilt (:func:`_one_family`:
    a grid's harmonics shear in proportion to their frequency, the crossings of the other
    family of lines do not; or near the given ``tilt``, when the other axis's lines fixed
    it) are read like the averaged spectrum's: their common
    fundamental (at least :data:`_MIN_EXPLAINED` peaks on its multiples, at least three
    periods along a line, and :data:`_MIN_PERIODS` of the minor lines)
    and the minor multiple, from the strengths on the tilt's line
    (:func:`~leafstudio.digitize._grid_harmonics._faint_multiple`). The lines of a grid tilted
    by ``t`` lie ``1 / cos t`` their spacing apart along the scan's lines; the period is
    corrected by that.

    Returns
    -------
    tuple or None
        ``(minor_period_px, major_multiple, snr, tilt)``: the minor line spacing across the
        lines, 5 or 10 when heavier lines are seen every that many minor lines (else None),
        the power of the minor lines' strongest harmonic over the noise floor, and the
        tangent of the lines' tilt (positive when they drift towards higher indices along
        the lines from one line to the next). None when no grid is found.
    """
    per_tilt = spectrum.power.shape[0] * spectrum.stride_px / spectrum.nfft  # slope / tilt
    peaks = _faint_peaks(spectrum, length)
    hint = None if tilt is None else tilt * per_tilt
    slope, family = _one_family(peaks, spectrum, hint)
    if len(family) < 2:
        return None
    nfft = spectrum.nfft
    lowest = max(2.0, 3.0 * nfft / length - 1.0)
    heard = [(p.freq, p.z, p.z) for p in family]
    fundamental, explained = promoted(*_fundamental(heard, enough=_ENOUGH, lowest=lowest), heard)
    if fundamental is None or len(explained) < _MIN_EXPLAINED:
        return None
    count = int(nfft / MIN_PERIOD_PX / fundamental)
    harmonics = np.arange(1, count + 1, dtype=np.float64)
    strength = _on(spectrum.strength, harmonics * fundamental, slope)
    multiple = _faint_multiple(dict(zip(range(1, count + 1), strength.tolist(), strict=True)))
    snr = float(_on(spectrum.power, harmonics[multiple - 1 :: multiple] * fundamental, slope).max())
    minor_bins = multiple * fundamental
    if snr < _MIN_Z or minor_bins < _MIN_PERIODS * nfft / length:
        return None
    found = slope / per_tilt
    minor = nfft / minor_bins / math.hypot(1.0, found)
    return float(minor), (multiple if multiple in (5, 10) else None), float(snr), float(found)


def family_of(spectrum: CoherentSpectrum, length: int) -> list[tuple[float, float]]:
    """``(frequency_bin, power)`` of the coherent spectrum's peaks on the one tilt most lie on.

    (:func:`_faint_peaks`, :func:`_one_family`: what :func:`faint_axis` reads a grid from.)
    """
    _, family = _one_family(_faint_peaks(spectrum, length), spectrum)
    return [(p.freq, p.z) for p in family]


def power_at(spectrum: CoherentSpectrum, period_px: float, tilt: float) -> tuple[float, float]:
    """The peak of lines about ``period_px`` apart tilted by ``tilt`` (see :func:`faint_axis`).

    Returns its normalised power and how far it lies off: the strongest cell within a bin
    along the lines and across them of where such lines would be, its frequency
    refined, and that frequency's distance from theirs in units of half a bin or of
    :data:`_PEAK_SLACK` of it, whichever is larger (1 or less: on it).
    """
    n, bins = spectrum.power.shape
    per_tilt = n * spectrum.stride_px / spectrum.nfft
    stretch = math.hypot(1.0, tilt)
    freq = spectrum.nfft * stretch / period_px
    k = np.arange(round(freq) - 1, round(freq) + 2)
    k = k[(k >= 1) & (k < bins - 1)]
    if k.size == 0:
        return 0.0, math.inf
    v = np.rint(tilt * per_tilt * k).astype(np.intp)[:, np.newaxis] + np.arange(-1, 2)
    near = spectrum.power[v % n, k[:, np.newaxis]]
    at, across = np.unravel_index(int(np.argmax(near)), near.shape)
    row = spectrum.power[int(v[at, across]) % n].astype(np.float64)
    found = _refine(row, int(k[at]))
    return float(near[at, across]), abs(found - freq) / max(0.5, _PEAK_SLACK * freq)


def harmonics_confirm(
    spectrum: CoherentSpectrum, length: int, period_px: float, tilt: float
) -> bool:
    """Whether the spectrum's peaks show harmonics of lines ``period_px`` apart, beyond chance.

    At least :data:`_CONFIRM_HITS` peaks of :func:`_faint_peaks` on multiples of the
    lines' frequency (the period and ``tilt`` as in :func:`power_at`; to a bin or 0.4 %)
    and within :data:`_CONFIRM_SHEAR_SLACK` shear bins of their tilt's line, a count
    chance would reach (each peak's chance: the share of frequencies within the tolerance
    of a multiple, times the share of shears within the slack) no more than
    :data:`_CONFIRM_CHANCE` of the time. Thin faint lines may leave their first harmonic
    under the noise and show higher ones.
    """
    n = spectrum.power.shape[0]
    per_tilt = n * spectrum.stride_px / spectrum.nfft
    base = spectrum.nfft * math.hypot(1.0, tilt) / period_px
    across = min(1.0, (2.0 * _CONFIRM_SHEAR_SLACK + 1.0) / n)
    hits, expected = 0, 0.0
    for p in _faint_peaks(spectrum, length):
        expected += across * min(1.0, 2.0 * max(1.0, 0.004 * p.freq) / base)
        on_line = abs(_off_line(p, tilt * per_tilt, n)) <= _CONFIRM_SHEAR_SLACK
        hits += bool(on_line and _is_harmonic(p.freq, base))
    return hits >= _CONFIRM_HITS and chance_tail(hits, expected) <= _CONFIRM_CHANCE


def _faint_peaks(spectrum: CoherentSpectrum, length: int) -> list[_Peak]:
    """The coherent spectrum's peaks, strongest first (at most 16).

    A peak is a local maximum (along the lines) of the strongest shear's power, at least
    :data:`_MIN_Z`, and :data:`_MIN_PROMINENCE` times the median of its own shear's power
    over the neighbouring frequencies (smooth textures are strong at low frequencies, but
    not narrow), and no weaker peak lies within :data:`_SIDELOBE_BINS` of a stronger one.
    At least three periods must fit along a line, periods under
    :data:`~leafstudio.digitize._grid_harmonics.MIN_PERIOD_PX` are not searched, nor those
    of JPEG's blocks.
    """
    nfft = spectrum.nfft
    strongest, shear = spectrum.best
    z = strongest.astype(np.float64)
    low = max(3, math.ceil(3.0 * nfft / length))
    high = min(len(z) - 2, math.floor(nfft / MIN_PERIOD_PX))
    if high <= low:
        return []
    for centre in _jpeg_bins(nfft):
        z[max(math.floor(centre - 1.5), 0) : math.ceil(centre + 1.5) + 1] = 0.0
    at = z[low : high + 1]
    strong = (at >= _MIN_Z) & (at >= z[low - 1 : high]) & (at >= z[low + 1 : high + 2])
    half = max(7, nfft // 400)
    peaks: list[_Peak] = []
    for k in (np.flatnonzero(strong) + low).tolist():
        row = spectrum.power[shear[k]]
        around = float(np.median(row[max(k - half, 0) : k + half + 1]))
        if z[k] >= _MIN_PROMINENCE * max(around, 1e-30):
            peaks.append(_Peak(_refine(z, k), float(z[k]), int(shear[k])))
    peaks.sort(key=lambda p: -p.z)
    kept: list[_Peak] = []
    for peak in peaks:  # a sidelobe (the leaf's gap in the lines modulates them) is no peak
        if all(abs(peak.freq - other.freq) > _SIDELOBE_BINS for other in kept):
            kept.append(peak)
    return kept[:16]


def _one_family(
    peaks: list[_Peak], spectrum: CoherentSpectrum, hint: float | None = None
) -> tuple[float, list[_Peak]]:
    """The slope (shear bins per frequency bin) most peaks lie on, and those peaks.

    Every peak's shear, and its aliases a whole number of spectrum rows away, within
    :data:`_MAX_TILT`, is a candidate (only the ``hint`` slope when given); the one whose
    line (through the origin) passes within :data:`_SHEAR_SLACK` bins of the heaviest
    peaks (by log power) wins, and is refined by least squares over them.
    """
    n = spectrum.power.shape[0]
    steepest = _MAX_TILT * n * spectrum.stride_px / spectrum.nfft
    best: tuple[float, float, list[_Peak]] = (0.0, 0.0, [])
    if hint is not None:
        on = [p for p in peaks if abs(_off_line(p, hint, n)) <= _SHEAR_SLACK]
        best = (0.0, hint, on)
    for peak in peaks if hint is None else []:
        reach = steepest * peak.freq
        for wrap in range(
            math.ceil((-reach - peak.shear) / n), math.floor((reach - peak.shear) / n) + 1
        ):
            slope = (peak.shear + wrap * n) / peak.freq
            on = [p for p in peaks if abs(_off_line(p, slope, n)) <= _SHEAR_SLACK]
            score = sum(math.log(p.z) for p in on)
            if score > best[0]:
                best = (score, slope, on)
    _, slope, on = best
    if len(on) >= 2:  # least squares through the origin, each shear unwrapped near the line
        unwrapped = [(p.freq, slope * p.freq + _off_line(p, slope, n), math.log(p.z)) for p in on]
        slope = sum(w * f * v for f, v, w in unwrapped) / sum(w * f * f for f, _, w in unwrapped)
    return slope, on


def _off_line(peak: _Peak, slope: float, n: int) -> float:
    """How far (shear bins, modulo ``n``, signed) ``peak`` lies off the line of ``slope``."""
    return (peak.shear - slope * peak.freq + n / 2) % n - n / 2


def _on(power: NDArray[np.float32], freq: NDArray[np.float64], slope: float) -> NDArray[np.float32]:
    """The largest ``power`` within a bin of each ``freq`` and of the shear ``slope`` gives."""
    n, bins = power.shape
    k = np.clip(np.rint(freq)[:, np.newaxis] + np.arange(-1, 2), 0, bins - 1).astype(np.intp)
    v = np.rint(slope * k).astype(np.intp)[..., np.newaxis] + np.arange(-1, 2)
    near: NDArray[np.float32] = power[v % n, k[..., np.newaxis]].max(axis=(1, 2))
    return near
