"""The bed colour: :class:`BackgroundModel` and its estimate (package notes, step 1).

Candidates are the colour modes of the reduced copy's border band plus any light neutral
mode of the whole copy; the bed is the candidate that covers most of the image, refined by
the median of the samples near it. Names with a leading underscore are for the other
modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from leafstudio.digitize.segment.images import _as_rgb_uint8, _reduced

__all__ = [
    "BackgroundModel",
    "_estimate_background",
    "estimate_background",
]

_BED_SAMPLES: Final[int] = 120_000  # pixels the bed model is estimated from, at most
_BAND_FRACTION: Final[float] = 0.04  # width of the border band the bed colour comes from


@dataclass(frozen=True)
class BackgroundModel:
    """The bed's colour in CIE Lab and how much it varies.

    Attributes
    ----------
    lab : tuple of float
        ``(L, a, b)``: L in [0, 100], a and b in about [-128, 127].
    chroma_noise : float
        Robust standard deviation of the chroma distance over bed pixels.
    lightness_noise : float
        Robust standard deviation of L over bed pixels.
    """

    lab: tuple[float, float, float]
    chroma_noise: float = 0.0
    lightness_noise: float = 0.0

    @property
    def chroma(self) -> float:
        """The bed's own chroma, ``hypot(a, b)``."""
        return float(np.hypot(self.lab[1], self.lab[2]))

    @property
    def is_neutral(self) -> bool:
        """True for a grey, white or black bed (chroma < 6)."""
        return self.chroma < 6.0


def estimate_background(rgb: NDArray[Any]) -> BackgroundModel:
    """Estimate the bed colour (see the package notes, step 1).

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan (any dtype :func:`segment_leaves` accepts).

    Returns
    -------
    BackgroundModel

    Examples
    --------
    >>> import numpy as np
    >>> card = np.full((60, 80, 3), (30, 60, 230), np.uint8)    # a blue card
    >>> card[20:40, 30:50] = (50, 120, 40)                       # a leaf on it
    >>> model = estimate_background(card)
    >>> model.is_neutral, round(model.lab[0])
    (False, 36)
    """
    return _estimate_background(_reduced(_as_rgb_uint8(rgb)))


def _estimate_background(small: NDArray[np.uint8]) -> BackgroundModel:
    """The bed model of the reduced copy ``small``, from at most about :data:`_BED_SAMPLES`.

    A larger copy is sampled on a regular grid (every ``step``-th row and column): the
    modes, medians and noise of a few hundred thousand pixels are those of a hundred
    thousand to well within a Lab unit, and sampling (unlike averaging) keeps the noise.
    """
    height, width = small.shape[:2]
    step = max(1, math.ceil(math.sqrt(height * width / _BED_SAMPLES)))
    if step > 1:
        small = np.ascontiguousarray(small[::step, ::step])
    lab = _lab_float(small)
    height, width = lab.shape[:2]
    band = max(1, min(round(_BAND_FRACTION * min(height, width)), min(height, width) // 2))
    ring = np.zeros((height, width), bool)
    ring[:band] = ring[-band:] = True
    ring[:, :band] = ring[:, -band:] = True
    flat = lab.reshape(-1, 3)
    columns = _LabColumns.of(flat)
    bins = _histogram_bins(columns)
    candidates = _histogram_peaks(bins[ring.ravel()], 0.15)
    candidates += [
        c for c in _histogram_peaks(bins, 0.15) if c[0] > 50.0 and np.hypot(c[1], c[2]) < 12.0
    ]
    centre: NDArray[np.floating[Any]] = _best_supported(columns, candidates)
    for radius_l, radius_c in ((10.0, 8.0), (6.0, 5.0)):
        near = columns.near(centre, radius_l, radius_c)
        if near.size < 16:
            break
        centre = columns.median(near)
    near = columns.near(centre, 12.0, 10.0)
    bed = columns.take(near) if near.size >= 16 else columns
    chroma = np.hypot(bed.a - centre[1], bed.b - centre[2])
    l_noise = 1.4826 * float(np.median(np.abs(bed.lightness - centre[0])))
    c_noise = float(np.median(chroma)) / 1.1774  # median of a Rayleigh -> its sigma
    return BackgroundModel(
        lab=(float(centre[0]), float(centre[1]), float(centre[2])),
        chroma_noise=c_noise,
        lightness_noise=l_noise,
    )


@dataclass(frozen=True)
class _LabColumns:
    """Float Lab samples as three contiguous columns (fast to scan, same values and types)."""

    lightness: NDArray[np.float32]
    a: NDArray[np.float32]
    b: NDArray[np.float32]
    _bands: dict[tuple[float, str, float], NDArray[np.intp]] = field(
        default_factory=dict, compare=False
    )

    @classmethod
    def of(cls, flat: NDArray[np.float32]) -> _LabColumns:
        lightness, a, b = (np.ascontiguousarray(flat[:, i]) for i in range(3))
        return cls(lightness, a, b)

    def near(
        self, centre: NDArray[np.floating[Any]], radius_l: float, radius_c: float
    ) -> NDArray[np.intp]:
        """Indices of the samples within ``radius_l`` in L and ``radius_c`` in (a, b).

        Computed in the centre's precision (float64 for a histogram peak, float32 for a
        median), as ``|L - L0| < radius_l`` and ``hypot(a - a0, b - b0) < radius_c``.
        """
        key = (float(centre[0]), centre.dtype.str, radius_l)
        close = self._bands.get(key)
        if close is None:  # the L band is shared by candidates of one lightness
            close = np.flatnonzero(np.abs(self.lightness - centre[0]) < radius_l)
            self._bands[key] = close
        da = self.a[close] - centre[1]
        db = self.b[close] - centre[2]
        # hypot(da, db) < radius_c, by the squares (3x faster); hypot decides the few
        # samples whose squared distance is within rounding of the radius's square.
        squared = da * da + db * db
        limit = radius_c * radius_c
        inside = squared < limit
        tolerance = 64.0 * float(np.finfo(squared.dtype).eps) * limit
        doubt = np.flatnonzero(np.abs(squared - limit) <= tolerance)
        if doubt.size:
            inside[doubt] = np.hypot(da[doubt], db[doubt]) < radius_c
        index: NDArray[np.intp] = close[inside]
        return index

    def take(self, index: NDArray[np.intp]) -> _LabColumns:
        return _LabColumns(self.lightness[index], self.a[index], self.b[index])

    def median(self, index: NDArray[np.intp]) -> NDArray[np.float32]:
        """Per-channel median of the samples ``index`` (float32, as ``np.median`` gives)."""
        return np.array(
            [np.median(column[index]) for column in (self.lightness, self.a, self.b)],
            dtype=np.float32,
        )


def _histogram_bins(samples: _LabColumns) -> NDArray[np.intp]:
    """Bin of each Lab sample in the coarse histogram of :func:`_histogram_peaks`."""
    idx_l = np.clip(np.rint(samples.lightness / 4.0).astype(np.intp), 0, 25)
    idx_a = np.clip(np.rint(samples.a / 4.0).astype(np.intp) + 32, 0, 64)
    idx_b = np.clip(np.rint(samples.b / 4.0).astype(np.intp) + 32, 0, 64)
    bins: NDArray[np.intp] = (idx_l * 65 + idx_a) * 65 + idx_b
    return bins


def _histogram_peaks(bins: NDArray[np.intp], min_ratio: float) -> list[NDArray[np.float64]]:
    """Lab modes of samples: local maxima of a coarse, smoothed 3-D histogram.

    ``bins`` are the samples' :func:`_histogram_bins`.
    Bins are 4 Lab units wide and centred on a = b = 0, so a neutral bed is one bin. Peaks
    below ``min_ratio`` of the highest are ignored; at most six are returned, highest first.
    """
    hist = np.bincount(bins, minlength=26 * 65 * 65).astype(np.float64).reshape(26, 65, 65)
    hist = ndimage.uniform_filter(hist, size=3, mode="constant")
    top = ndimage.maximum_filter(hist, size=5, mode="constant")
    peaks = np.argwhere((hist == top) & (hist >= min_ratio * hist.max()) & (hist > 0))
    order = np.argsort(-hist[tuple(peaks.T)])
    return [np.array([p[0] * 4.0, (p[1] - 32) * 4.0, (p[2] - 32) * 4.0]) for p in peaks[order][:6]]


def _support(columns: _LabColumns, centre: NDArray[np.float64]) -> float:
    """Fraction of pixels within (10 L, 6 chroma) units of ``centre``."""
    return float(columns.near(centre, 10.0, 6.0).size) / max(columns.lightness.size, 1)


def _best_supported(
    columns: _LabColumns, candidates: list[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """The candidate of greatest :func:`_support` (the first of equals).

    Counted on every 4th sample first; only candidates within 10 % of the best there are
    counted on all of them.
    """
    if len(candidates) == 1:
        return candidates[0]
    sparse = _LabColumns(columns.lightness[::4], columns.a[::4], columns.b[::4])
    rough = [_support(sparse, c) for c in candidates]
    close = [i for i, r in enumerate(rough) if r >= 0.9 * max(rough)]
    if len(close) == 1:
        return candidates[close[0]]
    return max((candidates[i] for i in close), key=lambda c: _support(columns, c))


def _lab_float(image: NDArray[np.uint8]) -> NDArray[np.float32]:
    lab = cv2.cvtColor(image.astype(np.float32) * np.float32(1.0 / 255.0), cv2.COLOR_RGB2Lab)
    return np.asarray(lab, dtype=np.float32)
