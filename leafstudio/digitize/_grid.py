"""Graph paper in a scan's background, found in the spectra of its rows and columns.

:func:`_detect_grid` is :func:`leafstudio.digitize.scale.detect_grid` with the leaf given
instead of the background (see there for the method): along each axis (:func:`_detect_axis`)
up to :data:`_MAX_LINES` lines that are mostly paper (:class:`_Lines`, the leaf and its rim
kept off by :class:`_LeafRim`) are averaged into one power spectrum, whose strong peaks
(:func:`_spectral_peaks`) give the pattern's fundamental (:func:`_fundamental`) and the
minor line spacing (:func:`_minor_multiple`); the two axes are then merged
(:func:`_both_axes`). The result is a :class:`GridDetection`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Final

import cv2
import numpy as np
import scipy.fft
from numpy.typing import NDArray
from scipy import ndimage

from leafstudio.digitize._grid_coherent import (
    CoherentSpectrum,
    coherent_spectrum,
    evenly_spaced,
    faint_axis,
    family_of,
    harmonics_confirm,
    power_at,
)
from leafstudio.digitize._grid_harmonics import MIN_PERIOD_PX as _MIN_PERIOD_PX
from leafstudio.digitize._grid_harmonics import (
    _fundamental,
    _jpeg_bins,
    _minor_multiple,
    _power_near,
    _refine,
)

__all__ = [
    "GridDetection",
    "_detect_grid",
]

_MAX_LINES: Final[int] = 300  # rows (and columns) whose spectra are averaged
_MIN_SNR: Final[float] = 12.0  # a spectral peak this far above its neighbourhood is real
_PRECHECK_LINES: Final[int] = 32  # rows (and columns) of the first look for a grid
_PRECHECK_SNR: Final[float] = 6.0  # a peak this strong in them is worth a proper look
_FAINT_LINES: Final[int] = 128  # evenly spaced rows (and columns) of the coherent search
_FAINT_DEPTH: Final[int] = 8  # neighbouring lines summed into each of them, at most
_FAINT_CONFIRM: Final[float] = 20.0  # the other axis's power at one axis's minor lines
_FAINT_ALONE: Final[float] = 100.0  # a reading this strong needs only twice that power
_FAINT_PIXELS: Final[int] = 1_500_000  # pixels summed into the lines of one axis, at most
_SECOND_LOOK_PX: Final[int] = 2_000_000  # scans up to this size get the columns' own look
_FAINT_AGREE: Final[float] = 0.01  # the two axes' minor periods agree this well
_FAINT_TILT_AGREE: Final[float] = 0.015  # ... and their tilts (tangents) this well


@dataclass(frozen=True)
class GridDetection:
    """A periodic line pattern (graph paper) found in the background.

    Attributes
    ----------
    minor_period_px : float
        Spacing of the finest lines, pixels.
    major_multiple : int or None
        Heavier lines every this many minor lines (5 or 10) when seen, else None.
    pattern_period_px : float
        The pattern's fundamental period (= ``minor_period_px * major_multiple`` when majors
        are seen, else ``minor_period_px``).
    snr : float
        Strength of the minor peak over the spectrum's local median (dimensionless).
    axes : str
        ``"rows"``, ``"cols"`` or ``"both"``: along which image axes the grid was found.
    """

    minor_period_px: float
    major_multiple: int | None
    pattern_period_px: float
    snr: float
    axes: str


def _detect_grid(
    rgb: NDArray[Any], leaf: NDArray[np.bool_] | None, factor: int = 1
) -> GridDetection | None:
    """:func:`~leafstudio.digitize.scale.detect_grid`, the leaf (True) given, not the background.

    ``leaf`` may be at the image's scale reduced by ``factor`` (see
    :func:`~leafstudio.digitize.scale.find_scale`).
    """
    array = np.asarray(rgb)
    if array.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W, 3) or (H, W) image, got shape {array.shape}")
    height, width = array.shape[:2]
    if leaf is not None and leaf.shape != (height // factor, width // factor):
        raise ValueError(f"leaf mask shape {leaf.shape} != image {(height, width)} / {factor}")
    # A grid with heavier lines seen along one axis only is checked against the faint search
    # (which needs both axes to agree) before it is believed.
    # A plain background (the common case) shows no strong spectral peak even in a few lines:
    # look at those first, and measure the spectrum properly only when something is there.
    rough = _LeafRim.of(leaf, (height, width), exact=False, factor=factor)
    strong = None
    if any(_has_peak(_Lines(array, rough, axis), _PRECHECK_LINES) for axis in ("rows", "cols")):
        strong = _detect_strong(array, leaf, factor)
    if strong is not None and strong.major_multiple is not None and strong.axes == "both":
        return strong
    faint = _detect_faint(array, rough)
    if faint is not None and (
        strong is None or strong.major_multiple is None or faint.major_multiple is not None
    ):
        return faint
    return strong


def _detect_strong(
    array: NDArray[Any], leaf: NDArray[np.bool_] | None, factor: int
) -> GridDetection | None:
    """The grid from the averaged power spectra of the rows and of the columns."""
    height, width = array.shape[:2]
    rim = _LeafRim.of(leaf, (height, width), factor=factor)
    found: list[tuple[GridDetection, str]] = []
    for name in ("rows", "cols"):
        detection = _detect_axis(_Lines(array, rim, name), name)
        if detection is not None:
            found.append((detection, name))
    if not found:
        return None
    if len(found) == 2:
        both = _both_axes(found[0][0], found[1][0])
        if both is not None:
            return both
    return max((item[0] for item in found), key=lambda d: d.snr)


def _both_axes(a: GridDetection, b: GridDetection) -> GridDetection | None:
    """One grid of the rows' and the columns' detections when their periods agree (2 %)."""
    if not abs(a.minor_period_px / b.minor_period_px - 1.0) < 0.02:  # (NaN: no)
        return None
    weight_a, weight_b = a.snr, b.snr
    minor = (a.minor_period_px * weight_a + b.minor_period_px * weight_b) / (weight_a + weight_b)
    multiple = a.major_multiple if a.major_multiple == b.major_multiple else None
    if multiple is None:
        multiple = a.major_multiple or b.major_multiple
    return GridDetection(
        minor_period_px=minor,
        major_multiple=multiple,
        pattern_period_px=minor * (multiple or 1),
        snr=max(a.snr, b.snr),
        axes="both",
    )


# --------------------------------------------------------------------------------------------
# Grid detection along one axis


@dataclass(frozen=True)
class _LeafRim:
    """Where the leaf and its rim (blurred edge, shadow) keep the grid search off the paper.

    Only the leaf's bounding box (grown by the rim) is dilated; every line outside it is
    all paper.
    """

    near: NDArray[np.bool_]  # leaf dilated by the rim, inside `box`
    box: tuple[int, int, int, int]  # (r0, r1, c0, c1) of `near` in the image
    shape: tuple[int, int]

    @classmethod
    def of(
        cls,
        leaf: NDArray[np.bool_] | None,
        shape: tuple[int, int],
        *,
        exact: bool = True,
        factor: int = 1,
    ) -> _LeafRim:
        """The rim of ``leaf``: a disc of ~0.25 % of the image round it.

        Not ``exact``: the square around that disc, several times quicker to grow, which
        keeps a little more off the paper (good enough for a first look). A ``leaf`` at the
        image's scale reduced by ``factor`` is grown there (by the rim's reach in its
        pixels, rounded up) and the result enlarged to the image's pixels.
        """
        empty = cls(np.zeros((0, 0), bool), (0, 0, 0, 0), shape)
        if leaf is None:
            return empty
        x, y, w, h = cv2.boundingRect(np.ascontiguousarray(leaf).view(np.uint8))
        if w == 0 or h == 0:
            return empty
        height, width = shape[0] // factor, shape[1] // factor
        reach = max(2, round(max(shape) / 400.0))
        reach = -(-reach // factor)
        r0, r1 = max(0, y - reach), min(height, y + h + reach)
        c0, c1 = max(0, x - reach), min(width, x + w + reach)
        shape_of = cv2.MORPH_ELLIPSE if exact else cv2.MORPH_RECT
        kernel = cv2.getStructuringElement(shape_of, (2 * reach + 1, 2 * reach + 1))
        crop = np.ascontiguousarray(leaf[r0:r1, c0:c1]).view(np.uint8)
        near = np.asarray(cv2.dilate(crop, kernel), dtype=np.uint8)
        if factor > 1:
            near = np.asarray(
                cv2.resize(
                    near,
                    (near.shape[1] * factor, near.shape[0] * factor),
                    interpolation=cv2.INTER_NEAREST,
                ),
                dtype=np.uint8,
            )
            r0, r1, c0, c1 = (factor * v for v in (r0, r1, c0, c1))
        return cls(near.view(bool), (r0, r1, c0, c1), shape)

    def usable_fraction(self, axis: str) -> NDArray[np.float64]:
        """Fraction of paper (not leaf or rim) along each row (``"rows"``) or column."""
        height, width = self.shape
        r0, r1, c0, c1 = self.box
        rows = axis == "rows"
        fraction = np.ones(height if rows else width)
        if self.near.size:
            near = self.near.view(np.uint8)
            counts = cv2.reduce(near, 1 if rows else 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
            if rows:
                fraction[r0:r1] -= counts.ravel() / width
            else:
                fraction[c0:c1] -= counts.ravel() / height
        return fraction

    def usable_strips(
        self, first: int, n: int, stride: int, deep: int, axis: str
    ) -> NDArray[np.bool_]:
        """Where all lines ``first + i * stride + (0 .. deep - 1)`` are paper, ``(n, length)``."""
        height, width = self.shape
        r0, r1, c0, c1 = self.box
        length = width if axis == "rows" else height
        keep = np.ones((n, length), bool)
        lo, hi, a, b = (r0, r1, c0, c1) if axis == "rows" else (c0, c1, r0, r1)
        if not self.near.size:
            return keep
        near = self.near if axis == "rows" else self.near.T
        for o in range(deep):
            index = first + o + stride * np.arange(n)
            inside = (index >= lo) & (index < hi)
            if inside.any():
                keep[inside, a:b] &= ~near[index[inside] - lo]
        return keep

    def usable(self, index: NDArray[np.intp], axis: str) -> NDArray[np.bool_]:
        """Paper pixels of the rows (or columns) ``index``, shape ``(len(index), length)``."""
        height, width = self.shape
        r0, r1, c0, c1 = self.box
        length = width if axis == "rows" else height
        keep = np.ones((index.size, length), bool)
        lo, hi, a, b = (r0, r1, c0, c1) if axis == "rows" else (c0, c1, r0, r1)
        inside = (index >= lo) & (index < hi)
        if inside.any():
            near = self.near if axis == "rows" else self.near.T
            keep[inside, a:b] = ~near[index[inside] - lo]
        return keep


@dataclass(frozen=True)
class _Lines:
    """The rows (or columns) of a scan the grid is searched along, read only when picked."""

    image: NDArray[Any]
    rim: _LeafRim
    axis: str

    @property
    def count(self) -> int:
        return int(self.image.shape[0 if self.axis == "rows" else 1])

    @property
    def length(self) -> int:
        return int(self.image.shape[1 if self.axis == "rows" else 0])

    def strips(
        self, index: NDArray[np.intp], stride: int, depth: int
    ) -> tuple[NDArray[Any], NDArray[np.bool_]]:
        """The sum of up to ``depth`` neighbouring lines at each of the lines ``index``.

        ``index`` is ``stride`` apart (:func:`~leafstudio.digitize._grid_coherent.evenly_spaced`);
        line ``i`` of the result sums the lines centred on ``index[i]`` (shifted to fit in the
        image), as many as ``depth``, ``stride`` and :data:`_FAINT_PIXELS` allow, and is
        paper where all of them are.
        """
        n = index.size
        deep = max(1, min(depth, stride, _FAINT_PIXELS // max(n * self.length, 1)))
        first = int(min(max(int(index[0]) - deep // 2, 0), self.count - (n - 1) * stride - deep))
        last = first + (n - 1) * stride  # (the last strip alone: it may end the image)
        if self.axis == "rows":
            body = self.image[first:last].reshape(n - 1, stride, *self.image.shape[1:])
            lines = np.concatenate(
                [
                    body[:, :deep].sum(axis=1, dtype=np.float32),
                    self.image[last : last + deep].sum(axis=0, dtype=np.float32)[np.newaxis],
                ]
            )
        else:  # (split along each row, a view: columns read as copies are slow)
            height = self.image.shape[0]
            body = self.image[:, first:last].reshape(height, n - 1, stride, *self.image.shape[2:])
            lines = np.concatenate(
                [
                    body[:, :, :deep].sum(axis=2, dtype=np.float32),
                    self.image[:, last : last + deep].sum(axis=1, dtype=np.float32)[:, np.newaxis],
                ],
                axis=1,
            ).swapaxes(0, 1)
        return lines, self.rim.usable_strips(first, n, stride, deep, self.axis)

    def read(self, index: NDArray[np.intp]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The darkest channel of lines ``index``, and where they show paper.

        A coloured line on white paper darkens at least one channel strongly.
        """
        lines = self.image[index] if self.axis == "rows" else self.image[:, index].swapaxes(0, 1)
        if lines.ndim == 3:  # (the darkest of three channels, without a slow 3-wide reduce)
            lines = np.minimum(np.minimum(lines[..., 0], lines[..., 1]), lines[..., 2])
        return lines.astype(np.float64), self.rim.usable(index, self.axis)


def _picked_lines(lines: _Lines, most: int) -> NDArray[np.intp] | None:
    """Up to ``most`` lines, evenly spread over those that are at least 30 % paper."""
    candidates = np.flatnonzero(lines.rim.usable_fraction(lines.axis) >= 0.3)
    if candidates.size < 4:
        return None
    spread = np.linspace(0, candidates.size - 1, min(most, candidates.size)).astype(int)
    picked: NDArray[np.intp] = candidates[spread]
    return picked


def _has_peak(lines: _Lines, most: int) -> bool:
    """Whether a few lines show any spectral peak a grid could make (a cheap first look).

    A grid's harmonics stand as far above the spectrum's median in a few lines as in
    :data:`_MAX_LINES` (only the noise floor is rougher), so a peak of :data:`_PRECHECK_SNR`,
    well under the :data:`_MIN_SNR` a detection needs, is enough to look properly.
    """
    if lines.length < 32 or lines.count < 4:
        return False
    pick = _picked_lines(lines, most)
    if pick is None:
        return False
    spectrum = _mean_power_spectrum(*lines.read(pick))
    nfft = 2 * (len(spectrum) - 1)
    return bool(_spectral_peaks(spectrum, nfft, lines.length, min_snr=_PRECHECK_SNR))


def _detect_axis(lines: _Lines, axis: str) -> GridDetection | None:
    length = lines.length
    if length < 32 or lines.count < 4:
        return None
    pick = _picked_lines(lines, _MAX_LINES)
    if pick is None:
        return None
    spectrum = _mean_power_spectrum(*lines.read(pick))
    nfft = 2 * (len(spectrum) - 1)
    peaks = _spectral_peaks(spectrum, nfft, length)
    if not peaks:
        return None
    fundamental, explained = _fundamental(peaks)
    if fundamental is None or not explained:
        return None
    band_top = nfft / _MIN_PERIOD_PX
    harmonics = [m for m in range(1, int(band_top / fundamental) + 1)]
    if not harmonics:
        return None
    power = {m: _power_near(spectrum, m * fundamental) for m in harmonics}
    strongest = _minor_multiple(power)
    minor_freq = strongest * fundamental
    snr = _snr_near(spectrum, minor_freq)
    if snr < _MIN_SNR or (len(explained) < 2 and snr < 4 * _MIN_SNR):
        return None  # one lone or weak peak: texture, a ruler's edge, a row of paint chips
    multiple = strongest if strongest in (5, 10) else None
    minor_period = nfft / minor_freq
    return GridDetection(
        minor_period_px=float(minor_period),
        major_multiple=multiple,
        pattern_period_px=float(nfft / fundamental) if multiple else float(minor_period),
        snr=float(snr),
        axes=axis,
    )


def _mean_power_spectrum(rows: NDArray[np.float64], keep: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Average power spectrum of ``rows``, the leaf (``~keep``) filled with each row's median."""
    length = rows.shape[1]
    fill = np.median(rows, axis=1)
    partial = np.flatnonzero(~keep.all(axis=1))
    for i in partial.tolist():
        fill[i] = np.median(rows[i, keep[i]])
        rows[i, ~keep[i]] = fill[i]
    rows -= rows.mean(axis=1, keepdims=True)
    rows *= np.hanning(length)[np.newaxis, :]
    nfft = scipy.fft.next_fast_len(length, real=True)
    power = np.abs(scipy.fft.rfft(rows, n=nfft, axis=1)) ** 2
    spectrum: NDArray[np.float64] = power.mean(axis=0)
    return spectrum


def _spectral_peaks(
    spectrum: NDArray[np.float64], nfft: int, length: int, *, min_snr: float = _MIN_SNR
) -> list[tuple[float, float, float]]:
    """``(frequency_bin, power, snr)`` of the strong local maxima, strongest first."""
    width = max(15, 2 * (nfft // 400) + 1)
    baseline = ndimage.median_filter(spectrum, size=width, mode="nearest")
    snr = spectrum / np.maximum(baseline, 1e-12 * max(float(spectrum.max()), 1e-300))
    low = max(3, math.ceil(3.0 * nfft / length))  # at least three periods along a line
    high = min(len(spectrum) - 2, math.floor(nfft / _MIN_PERIOD_PX))
    if high <= low:
        return []
    for centre in _jpeg_bins(nfft):
        lo, hi = math.floor(centre - 1.5), math.ceil(centre + 1.5)
        snr[max(lo, 0) : hi + 1] = 0.0
    # Local maxima at least min_snr over the baseline (found in one pass, not bin by bin).
    at = spectrum[low : high + 1]
    strong = (
        (snr[low : high + 1] >= min_snr)
        & (at >= spectrum[low - 1 : high])
        & (at >= spectrum[low + 1 : high + 2])
    )
    peaks: list[tuple[float, float, float]] = [
        (_refine(spectrum, k), float(spectrum[k]), float(snr[k]))
        for k in (np.flatnonzero(strong) + low).tolist()
    ]
    peaks.sort(key=lambda p: -p[1])
    return peaks[:16]


def _snr_near(spectrum: NDArray[np.float64], freq: float) -> float:
    k = round(freq)
    width = max(15, 2 * (len(spectrum) // 200) + 1)
    lo, hi = max(k - width, 0), min(k + width + 1, len(spectrum))
    return _power_near(spectrum, freq) / max(float(np.median(spectrum[lo:hi])), 1e-300)


# --------------------------------------------------------------------------------------------
# Faint grids: the coherent spectrum


_Reading = tuple[float, int | None, float, float]  # minor period, multiple, snr, tilt


def _worth_a_second_look(array: NDArray[Any], rows: tuple[CoherentSpectrum, int] | None) -> bool:
    """Whether rows that gave no grid are worth reading the columns on their own for one.

    When the rows' coherent spectrum shows at least two peaks on one tilt, on a scan of up
    to :data:`_SECOND_LOOK_PX` pixels (the look costs as much as the rows' did).
    """
    if rows is None or array.shape[0] * array.shape[1] > _SECOND_LOOK_PX:
        return False
    return len(family_of(*rows)) >= 2


def _detect_faint(array: NDArray[Any], rim: _LeafRim) -> GridDetection | None:
    """A grid too faint for the averaged power spectra, seen alike along rows and columns.

    Each axis is read from the coherent spectrum of :data:`_FAINT_LINES` evenly spaced lines,
    each the sum of up to :data:`_FAINT_DEPTH` neighbours (:class:`_FaintAxes`). Graph
    paper has lines both ways, perpendicular: the columns are read along the tilt the rows'
    lines fix, and the two readings make a grid when they agree, or when one is confirmed
    by the other axis (:func:`_faint_grid`). The columns are searched only when the rows
    found a grid, or showed a family of peaks (:func:`_worth_a_second_look`); where the
    first pairing gives no grid, the columns are read on their own and the rows along
    their tilt.
    """
    axes = _FaintAxes(array, rim)
    rows = axes.read("rows", None)
    both = None if rows is None else _faint_grid(axes, rows, axes.read("cols", -rows[3]))
    if both is None and (rows is not None or _worth_a_second_look(array, axes.spectrum("rows"))):
        cols = axes.read("cols", None)
        if cols is not None:
            both = _faint_grid(axes, axes.read("rows", -cols[3]), cols)
    return both


@dataclass
class _FaintAxes:
    """The coherent spectra of a scan's rows and columns, each computed when first needed."""

    array: NDArray[Any]
    rim: _LeafRim
    spectra: dict[str, tuple[CoherentSpectrum, int] | None] = field(default_factory=dict)

    def spectrum(self, axis: str) -> tuple[CoherentSpectrum, int] | None:
        """The coherent spectrum of ``axis`` and the length of its lines (None: too few)."""
        if axis not in self.spectra:
            lines = _Lines(self.array, self.rim, axis)
            index, stride = evenly_spaced(lines.count, _FAINT_LINES)
            spectrum = coherent_spectrum(*lines.strips(index, stride, _FAINT_DEPTH), stride)
            self.spectra[axis] = None if spectrum is None else (spectrum, lines.length)
        return self.spectra[axis]

    def read(self, axis: str, tilt: float | None) -> _Reading | None:
        """:func:`~leafstudio.digitize._grid_coherent.faint_axis` of ``axis``."""
        found = self.spectrum(axis)
        return None if found is None else faint_axis(*found, tilt)


def _faint_grid(
    axes: _FaintAxes, rows: _Reading | None, cols: _Reading | None
) -> GridDetection | None:
    """The grid of the rows' and columns' readings: where they agree, or one is confirmed.

    Failing agreement (:func:`_faint_pair`), a reading (those with heavier lines first, then
    the strongest) is confirmed by the other axis's spectrum showing its minor lines
    (:func:`_confirmed`) at the opposite tilt: :data:`_FAINT_CONFIRM` strong where the
    other axis read the same pattern (:func:`_consistent`), twice that where the other
    axis read another or none and the reading is at least :data:`_FAINT_ALONE` strong;
    or by the other axis's peaks on several harmonics of its minor lines, more than chance
    would put there (:func:`~leafstudio.digitize._grid_coherent.harmonics_confirm`).
    """
    both = _faint_pair(rows, cols)
    candidates = [
        (reading, other, axis)
        for reading, other, axis in ((rows, cols, "cols"), (cols, rows, "rows"))
        if reading is not None
    ]
    candidates.sort(key=lambda c: (c[0][1] is None, -c[0][2]))
    for reading, other, axis in candidates:
        found = axes.spectrum(axis)
        if both is not None or found is None:
            break
        minor, _, snr, tilt = reading
        if other is not None and _consistent(reading, other):
            both = _confirmed(reading, power_at(found[0], minor, -tilt), 1.0)
        elif snr >= _FAINT_ALONE:
            both = _confirmed(reading, power_at(found[0], minor, -tilt), 2.0)
        if both is None and harmonics_confirm(*found, minor, -tilt):
            both = _confirmed(reading, (snr, 0.0), 0.0)
    return both


def _consistent(reading: _Reading, other: _Reading) -> bool:
    """Whether ``other`` (the other axis) read ``reading``'s lines, or a pattern of them.

    Its minor period a whole number (1 to 10) of ``reading``'s (:data:`_FAINT_AGREE`), at the
    opposite tilt (:data:`_FAINT_TILT_AGREE`).
    """
    ratio = other[0] / reading[0]
    whole = max(round(ratio), 1)
    return (
        whole <= 10
        and abs(ratio / whole - 1.0) <= _FAINT_AGREE
        and abs(reading[3] + other[3]) <= _FAINT_TILT_AGREE
    )


def _confirmed(reading: _Reading, peak: tuple[float, float], times: float) -> GridDetection | None:
    """One axis's reading, confirmed by the other's ``peak`` at its minor lines.

    The ``peak`` (power, misfit: see :func:`~leafstudio.digitize._grid_coherent.power_at`)
    at least ``times`` :data:`_FAINT_CONFIRM` strong and on the lines' frequency.
    """
    minor, multiple, snr, _ = reading
    power, misfit = peak
    if power < times * _FAINT_CONFIRM or misfit > 1.0:
        return None
    return GridDetection(
        minor_period_px=minor,
        major_multiple=multiple,
        pattern_period_px=minor * (multiple or 1),
        snr=min(snr, power),
        axes="both",
    )


def _faint_pair(
    rows_reading: _Reading | None, cols_reading: _Reading | None
) -> GridDetection | None:
    """One grid of the rows' and the columns' faint readings, when they agree."""
    if rows_reading is None or cols_reading is None:
        return None
    found = [
        GridDetection(
            minor_period_px=minor,
            major_multiple=multiple,
            pattern_period_px=minor * (multiple or 1),
            snr=snr,
            axes=axis,
        )
        for (minor, multiple, snr, _), axis in ((rows_reading, "rows"), (cols_reading, "cols"))
    ]
    rows, cols = sorted(found, key=lambda d: d.minor_period_px)
    if abs(cols.minor_period_px / rows.minor_period_px - 2.0) <= 2.0 * _FAINT_AGREE:
        # One axis took the minor lines' second harmonic for them: the other is right.
        rows = replace(cols, axes=rows.axes, snr=rows.snr)
    if abs(rows.minor_period_px / cols.minor_period_px - 1.0) > _FAINT_AGREE:
        return None
    if abs(rows_reading[3] + cols_reading[3]) > _FAINT_TILT_AGREE:
        return None
    return _both_axes(rows, cols)
