"""How many pixels make a centimetre: from the user, graph paper under the leaf, or the DPI tag.

:func:`find_scale` decides, in this order of trust:

1. **user** — a ``px_per_cm`` (or ``dpi``) the caller measured or knows.
2. **grid** — graph paper under the leaf, found in the background's spectrum by
   :func:`detect_grid`. Printed coordinate paper has thin lines every millimetre and heavier
   ones every 5 or 10 mm; the scale is trusted only when such heavier lines are seen at 5x or
   10x the minor period, and the minor squares are then **assumed to be 1 mm**. (Paper with
   2 mm squares and 1 cm majors, or 1/10-inch squares with inch majors, would be misread;
   when the file also carries a believable DPI tag, the minor size that agrees with it —
   1, 2 or 5 mm, 1/20, 1/10 or 1/4 inch — is used instead and the note says so.) A
   regular pattern without heavier lines (a plain grid, a ruler's ticks, scanner moire) is
   reported in the note but not used: its period in millimetres is unknown.
3. **dpi-tag** — the file's resolution tag, only when the picture looks like a flatbed scan:
   no camera exposure tags in the EXIF (a camera's "300 dpi" says nothing about the subject),
   not one of the 72/96 dpi screen defaults, within 72..1200 dpi, and a page size it implies
   between 2.5 inches and 17.5 inches a side (A3 is 16.5 in); the largest leaf must also
   come out between 0.5 and 60 cm long.
4. **unknown** — with a note saying why each of the above did not apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final, Literal

import cv2
import numpy as np
import scipy.fft
from numpy.typing import NDArray
from scipy import ndimage

from leafstudio.digitize.read import Scan

__all__ = [
    "CAMERA_EXIF_TAGS",
    "GridDetection",
    "ScaleEstimate",
    "ScaleSource",
    "detect_grid",
    "find_scale",
    "grid_period_px",
]

CM_PER_INCH: Final[float] = 2.54
#: EXIF tags only a camera writes; any of them means the DPI tag is meaningless.
CAMERA_EXIF_TAGS: Final[frozenset[str]] = frozenset(
    {
        "ExposureTime",
        "FNumber",
        "FocalLength",
        "FocalLengthIn35mmFilm",
        "ISOSpeedRatings",
        "PhotographicSensitivity",
        "ApertureValue",
        "ShutterSpeedValue",
        "LensModel",
        "LensMake",
    }
)
#: DPI values that are screen defaults written by image editors, not measurements.
SCREEN_DEFAULT_DPI: Final[tuple[float, ...]] = (72.0, 96.0)
#: Range of believable flatbed resolutions, dots per inch.
DPI_RANGE: Final[tuple[float, float]] = (72.0, 1200.0)
#: Range of believable page sides implied by pixel size / DPI, inches.
PAGE_SIDE_RANGE_IN: Final[tuple[float, float]] = (2.5, 17.5)
#: Range of believable leaf lengths (largest leaf's longer bounding-box side), cm.
LEAF_LENGTH_RANGE_CM: Final[tuple[float, float]] = (0.5, 60.0)
#: Minor square sizes considered when a DPI tag helps read the grid, in mm.
_MINOR_SIZES_MM: Final[tuple[tuple[float, str], ...]] = (
    (1.0, "1 mm"),
    (2.0, "2 mm"),
    (5.0, "5 mm"),
    (1.27, "1/20 inch"),
    (2.54, "1/10 inch"),
    (6.35, "1/4 inch"),
)

_MAX_LINES: Final[int] = 300  # rows (and columns) whose spectra are averaged
_MIN_SNR: Final[float] = 12.0  # a spectral peak this far above its neighbourhood is real
_MIN_PERIOD_PX: Final[float] = 2.5
_PRECHECK_LINES: Final[int] = 32  # rows (and columns) of the first look for a grid
_PRECHECK_SNR: Final[float] = 6.0  # a peak this strong in them is worth a proper look

ScaleSource = Literal["user", "grid", "dpi-tag", "unknown"]


@dataclass(frozen=True)
class ScaleEstimate:
    """The scan's scale and where it came from.

    Attributes
    ----------
    px_per_cm : float or None
        Pixels per centimetre on the scanned page; None when unknown.
    source : {"user", "grid", "dpi-tag", "unknown"}
        Where the number came from (see the module notes for the order of trust).
    note : str
        One or two sentences for the user: what was found, what was assumed, or why the scale
        is unknown.
    """

    px_per_cm: float | None
    source: ScaleSource
    note: str

    @property
    def dpi(self) -> float | None:
        """The same scale in dots per inch."""
        return None if self.px_per_cm is None else self.px_per_cm * CM_PER_INCH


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


def find_scale(
    scan: Scan,
    mask: NDArray[np.bool_] | None = None,
    *,
    px_per_cm: float | None = None,
    dpi: float | None = None,
    mask_factor: int = 1,
) -> ScaleEstimate:
    """Decide the scan's scale, trusting the user, then graph paper, then the DPI tag.

    Parameters
    ----------
    scan : Scan
        The scan (:func:`leafstudio.digitize.read.read_scan`): its pixels, DPI tag and EXIF.
    mask : ndarray of bool, shape (H, W), optional
        The leaf (or leaves): kept out of the grid search and used to check that the DPI tag
        gives the leaf a believable size. None: the whole picture is background.
    px_per_cm : float, optional
        A scale the user knows; wins over everything (and over ``dpi``).
    dpi : float, optional
        A resolution the user knows (e.g. the scanner setting); wins over grid and tag.
    mask_factor : int, optional
        ``mask`` is given at the scan's scale reduced by this factor: shape
        ``(H // f, W // f)``, each of its pixels an ``f`` x ``f`` block of the scan's (the
        leaves found on a working copy, :mod:`leafstudio.digitize.work`).

    Returns
    -------
    ScaleEstimate

    Raises
    ------
    ValueError
        ``px_per_cm`` or ``dpi`` is given but is not a finite positive number, or ``mask``
        does not match the scan's shape.

    Examples
    --------
    >>> import numpy as np
    >>> from leafstudio.digitize.read import read_scan
    >>> scan = read_scan(np.full((100, 100, 3), 250, np.uint8))
    >>> find_scale(scan).source
    'unknown'
    >>> find_scale(scan, dpi=254).px_per_cm
    100.0
    """
    user = _user_scale(px_per_cm, dpi)
    if user is not None:
        return user
    leaf, f = _checked_mask(mask, scan.rgb.shape[:2], mask_factor)
    tag_ok, tag_why = _dpi_tag_believable(scan, leaf, f)
    tag_px_per_cm = float(np.mean(scan.dpi)) / CM_PER_INCH if tag_ok and scan.dpi else None

    grid = _detect_grid(scan.rgb, leaf, f)
    if grid is not None and grid.major_multiple is not None:
        return _grid_scale(grid, grid.major_multiple, tag_px_per_cm)
    grid_why = _why_no_grid(grid)
    if tag_ok and tag_px_per_cm is not None and scan.dpi is not None:
        note = f"file's DPI tag {_dpi_text(scan.dpi)} ({tag_why}); {grid_why}"
        return ScaleEstimate(tag_px_per_cm, "dpi-tag", note)
    return ScaleEstimate(None, "unknown", f"scale unknown: {grid_why}; DPI tag not used: {tag_why}")


def _user_scale(px_per_cm: float | None, dpi: float | None) -> ScaleEstimate | None:
    """The scale the caller gave (``px_per_cm`` before ``dpi``), checked; None if neither."""
    if px_per_cm is not None:
        value = _positive(px_per_cm, "px_per_cm")
        return ScaleEstimate(value, "user", f"{value:.4g} px/cm, as given")
    if dpi is not None:
        value = _positive(dpi, "dpi")
        return ScaleEstimate(value / CM_PER_INCH, "user", f"{value:.4g} dpi, as given")
    return None


def _checked_mask(
    mask: NDArray[np.bool_] | None, shape: tuple[int, ...], mask_factor: int
) -> tuple[NDArray[np.bool_] | None, int]:
    """:func:`find_scale`'s ``mask`` as a bool array and its factor, checked against ``shape``.

    The factor ``f = int(mask_factor)`` must be at least 1 and the mask ``(H // f, W // f)``.
    """
    height, width = shape[:2]
    f = int(mask_factor)
    if f < 1:
        raise ValueError(f"mask_factor: must be a positive integer, got {mask_factor!r}")
    if mask is None:
        return None, f
    leaf = np.asarray(mask, dtype=bool)
    if leaf.shape != (height // f, width // f):
        raise ValueError(
            f"mask shape {leaf.shape} does not match the scan ({height}, {width})"
            + (f" reduced by {f}" if f > 1 else "")
        )
    return leaf, f


def _grid_scale(
    grid: GridDetection, major_multiple: int, tag_px_per_cm: float | None
) -> ScaleEstimate:
    """The scale of graph paper with heavier lines: 1 mm squares, or the size the tag agrees."""
    minor_mm, how = 1.0, "assumed 1 mm squares"
    if tag_px_per_cm is not None:
        tag_mm = grid.minor_period_px / (tag_px_per_cm / 10.0)
        matches = [(mm, name) for mm, name in _MINOR_SIZES_MM if abs(tag_mm / mm - 1) < 0.03]
        if matches:
            minor_mm, name = matches[0]
            how = f"{name} squares, as the DPI tag agrees"
    value = 10.0 * grid.minor_period_px / minor_mm
    note = (
        f"graph paper: lines every {grid.minor_period_px:.3f} px, heavier lines every "
        f"{major_multiple}; {how} -> {value:.4g} px/cm"
    )
    return ScaleEstimate(value, "grid", note)


def _why_no_grid(grid: GridDetection | None) -> str:
    """Why the grid (none, or a pattern without heavier lines) gave no scale."""
    if grid is None:
        return "no graph-paper grid in the background"
    return (
        f"a regular pattern every {grid.minor_period_px:.2f} px was found, but no heavier "
        "lines at 5x or 10x to show it is 1 mm graph paper"
    )


def grid_period_px(rgb: NDArray[Any], background_mask: NDArray[np.bool_] | None) -> float | None:
    """Minor period, in pixels, of graph-paper lines in the background, or None.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3) or (H, W)
        The scan.
    background_mask : ndarray of bool, shape (H, W), or None
        True where the background (paper) shows; the leaf should be False. None: everything.

    Returns
    -------
    float or None
        The spacing of the finest lines (:attr:`GridDetection.minor_period_px`), None if no
        strong periodic pattern is found.

    Examples
    --------
    >>> import numpy as np
    >>> paper = np.full((400, 400, 3), 245, np.uint8)
    >>> paper[:, 3::12] = paper[3::12, :] = (90, 170, 160)    # lines every 12 px
    >>> round(grid_period_px(paper, None), 2)
    12.0
    """
    found = detect_grid(rgb, background_mask)
    return None if found is None else found.minor_period_px


def detect_grid(
    rgb: NDArray[Any], background_mask: NDArray[np.bool_] | None
) -> GridDetection | None:
    """Find a graph-paper grid in the background from the spectra of its rows and columns.

    The darkest channel (a coloured line on white paper darkens at least one channel
    strongly) of up to 300 rows and 300 columns is taken; the leaf, and a rim of ~0.25 % of
    the image round it (its blurred edge), is replaced by the line's median background; each
    line is Hann-windowed and its power spectrum computed, and the spectra are averaged per
    axis. Peaks more than 12x above the spectrum's running median are the pattern's
    harmonics; their common fundamental (refined by least squares over all of them) is the
    pattern period. The minor line spacing is its 5th or 10th harmonic when that stands out
    as a tooth 3x above its neighbours (heavier lines every 5 or 10 minor lines), else the
    finest harmonic above which only its own multiples stay strong (a plain grid). A weak or
    lone peak is not a grid. Periods below 2.5 px are not searched, and the 16-, 8-, 5.33-,
    4-, 3.2-, 2.67- and 2.29-pixel periods of JPEG's 8x8 / 16x16 blocks are ignored (so a
    grid of exactly such a period is missed).

    All this runs only after a first look at 32 rows and 32 columns finds some spectral
    peak 6x above the median (a grid's peaks stand as high in a few lines as in many, only
    the noise floor is rougher): a plain background, the common case, costs only that look.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3) or (H, W)
        The scan.
    background_mask : ndarray of bool, shape (H, W), or None
        True where paper shows (see :func:`grid_period_px`).

    Returns
    -------
    GridDetection or None
    """
    if background_mask is None:
        return _detect_grid(rgb, None)
    usable = np.asarray(background_mask, dtype=bool)
    shape = np.shape(rgb)[:2]
    if usable.shape != shape:
        raise ValueError(f"background_mask shape {usable.shape} != image {shape}")
    return _detect_grid(rgb, ~usable)


def _detect_grid(
    rgb: NDArray[Any], leaf: NDArray[np.bool_] | None, factor: int = 1
) -> GridDetection | None:
    """:func:`detect_grid` with the leaf (True) given instead of the background.

    ``leaf`` may be at the image's scale reduced by ``factor`` (see :func:`find_scale`).
    """
    array = np.asarray(rgb)
    if array.ndim not in (2, 3):
        raise ValueError(f"expected an (H, W, 3) or (H, W) image, got shape {array.shape}")
    height, width = array.shape[:2]
    if leaf is not None and leaf.shape != (height // factor, width // factor):
        raise ValueError(f"leaf mask shape {leaf.shape} != image {(height, width)} / {factor}")
    # A plain background (the common case) shows no strong spectral peak even in a few lines:
    # look at those first, and measure the spectrum properly only when something is there.
    rough = _LeafRim.of(leaf, (height, width), exact=False, factor=factor)
    if not any(_has_peak(_Lines(array, rough, axis), _PRECHECK_LINES) for axis in ("rows", "cols")):
        return None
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


def _jpeg_bins(nfft: int) -> list[float]:
    return [nfft * m / 16.0 for m in range(1, 8)]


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


def _refine(spectrum: NDArray[np.float64], k: int) -> float:
    """Sub-bin peak position by a parabola through the log power at k-1, k, k+1."""
    y0, y1, y2 = np.log(np.maximum(spectrum[k - 1 : k + 2], 1e-300))
    denominator = y0 - 2.0 * y1 + y2
    if denominator >= 0:
        return float(k)
    return float(k + 0.5 * (y0 - y2) / denominator)


def _fundamental(
    peaks: list[tuple[float, float, float]],
) -> tuple[float | None, list[tuple[int, float, float]]]:
    """The largest frequency whose multiples explain (nearly) all peaks, refined by least squares.

    Returns the fundamental (in bins) and the explained peaks as ``(harmonic, bin, weight)``.
    """
    weights = [math.log(p[2]) for p in peaks]
    total = sum(weights)
    best = _best_base(peaks, weights, total)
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
    peaks: list[tuple[float, float, float]], weights: list[float], total: float
) -> tuple[float, float] | None:
    """``(score, fundamental)`` of the best-explaining candidate of at least 2 bins.

    The candidates (each peak over 1 .. 12) are tried from the largest down; the score of
    one is the weight of the peaks on its multiples, and the first to explain 90 % of
    ``total`` wins at once; else the first of the highest score.
    """
    best: tuple[float, float] | None = None  # (score, fundamental)
    candidates = sorted({p[0] / m for p in peaks for m in range(1, 13)}, reverse=True)
    for base in candidates:
        if base < 2.0:
            break
        score = 0.0
        for (freq, _, _), weight in zip(peaks, weights, strict=True):
            if _is_harmonic(freq, base):
                score += weight
        if best is None or score > best[0] + 1e-9:
            best = (score, base)
        if score >= 0.9 * total:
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


def _power_near(spectrum: NDArray[np.float64], freq: float) -> float:
    k = round(freq)
    lo, hi = max(k - 1, 0), min(k + 2, len(spectrum))
    return float(spectrum[lo:hi].max()) if hi > lo else 0.0


def _snr_near(spectrum: NDArray[np.float64], freq: float) -> float:
    k = round(freq)
    width = max(15, 2 * (len(spectrum) // 200) + 1)
    lo, hi = max(k - width, 0), min(k + width + 1, len(spectrum))
    return _power_near(spectrum, freq) / max(float(np.median(spectrum[lo:hi])), 1e-300)


# --------------------------------------------------------------------------------------------
# DPI tag


def _dpi_tag_believable(
    scan: Scan, leaf: NDArray[np.bool_] | None, factor: int = 1
) -> tuple[bool, str]:
    """Whether the file's DPI tag can be believed, and a short reason either way.

    ``leaf`` may be at the scan's scale reduced by ``factor`` (see :func:`find_scale`).
    """
    if scan.dpi is None:
        return False, "the file has no DPI tag"
    x_dpi, y_dpi = scan.dpi
    text = _dpi_text(scan.dpi)
    camera = sorted(CAMERA_EXIF_TAGS.intersection(scan.exif))
    if camera:
        model = " ".join(v for k in ("Make", "Model") if (v := scan.exif.get(k)))
        who = f" ({model})" if model else ""
        return False, (
            f"{text} is from a camera photo{who}, EXIF {', '.join(camera[:2])}: a camera's DPI "
            "tag says nothing about the subject's size"
        )
    if abs(x_dpi / y_dpi - 1.0) > 0.01:
        return False, f"{text} differs between the axes"
    value = 0.5 * (x_dpi + y_dpi)
    if any(abs(value - default) < 0.5 for default in SCREEN_DEFAULT_DPI):
        return False, f"{text} is a screen default written by image software, not a scan setting"
    if not DPI_RANGE[0] <= value <= DPI_RANGE[1]:
        return False, (
            f"{text} is outside the {DPI_RANGE[0]:g}..{DPI_RANGE[1]:g} dpi of flatbed scans"
        )
    width_in, height_in = scan.width / value, scan.height / value
    low, high = PAGE_SIDE_RANGE_IN
    if max(width_in, height_in) > high or min(width_in, height_in) < low:
        return False, (
            f"{text} would make the page {width_in:.2f} x {height_in:.2f} in, not a "
            f"scanner page ({low:g}..{high:g} in a side)"
        )
    if leaf is not None and leaf.any():
        length_cm = factor * _largest_leaf_length_px(leaf) / (value / CM_PER_INCH)
        lo_cm, hi_cm = LEAF_LENGTH_RANGE_CM
        if not lo_cm <= length_cm <= hi_cm:
            return False, f"{text} would make the leaf {length_cm:.2g} cm long"
    page = f"{width_in * CM_PER_INCH:.1f} x {height_in * CM_PER_INCH:.1f} cm page"
    return True, f"looks like a flatbed scan: {page}, no camera tags"


def _largest_leaf_length_px(leaf: NDArray[np.bool_]) -> float:
    """Longer bounding-box side of the largest 8-connected component of ``leaf``."""
    x, y, w, h = cv2.boundingRect(np.ascontiguousarray(leaf).view(np.uint8))
    crop = np.ascontiguousarray(leaf[y : y + h, x : x + w]).view(np.uint8)
    if cv2.connectedComponents(crop, connectivity=8)[0] == 2:  # one leaf: its box is the crop
        return float(max(w, h))
    count, _, stats, _ = cv2.connectedComponentsWithStats(crop, connectivity=8)
    if count <= 1:
        return 0.0
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return float(max(stats[biggest, cv2.CC_STAT_WIDTH], stats[biggest, cv2.CC_STAT_HEIGHT]))


def _dpi_text(dpi: tuple[float, float]) -> str:
    x_dpi, y_dpi = dpi
    if abs(x_dpi - y_dpi) < 1e-6:
        return f"{x_dpi:g} dpi"
    return f"{x_dpi:g} x {y_dpi:g} dpi"


# --------------------------------------------------------------------------------------------
# Helpers


def _positive(value: float, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number) or number <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return number
