"""An endless, bounded, seamless wind-noise signal N(t): one channel of the paper's section 3.

How a channel is built (``docs/noise.md`` has the derivation and the measured figures):

1. **Segments.** Segment k is one fBm path drawn by the chosen generator (``"rmd"``: the paper's
   midpoint displacement; ``"exact"``: Davies-Harte; ``"spectral"``: inverse FFT) on a grid of
   ``2**L + 1`` points spanning four periods. Its random numbers come from
   ``SeedSequence(seed, spawn_key=(k + 1,))``, so a segment depends on (seed, k) only.
2. **Stationary segments.** fBm itself wanders without bound. Subtracting its running mean over
   one period (a filter whose weights sum to zero, so it sees only increments) leaves a
   *stationary* signal: fBm-like (spectrum 1/f**(2H+1)) at time scales shorter than the period,
   flat beyond it. It is divided by its theoretical standard deviation (from the generator's
   structure function), so it has unit variance for every H and method, between grid points
   too (the interpolation keeps the variance: :func:`interpolation_loss`).
3. **Cross-fade.** A segment starts every period and is used for two; at any time two overlap,
   weighted by ``sin`` and ``cos`` of a quarter turn over the period. The squared weights sum to
   one, so the variance stays one through the joins; the weights' slopes are the same size at
   every instant, so a join is statistically like any other moment. Where in its four periods
   a segment's two are taken is drawn per segment (between 0.5 and 1.5 periods from its start),
   so joins land on random points of RMD's dyadic grid, whose creases are not stationary.
4. **Bounded.** The Gaussian result G is squashed smoothly into (-1, 1):
   ``N = G / sqrt(K**2 + G**2)`` with K = 1.5 (so 1, 2, 3 standard deviations read 0.55, 0.80,
   0.89). W and D in the motion model are therefore true maxima, never exceeded.

Time is read as docs/noise.md reads the paper, ``u = (t + phase_s) / period_s``: `phase_s`
shifts the
signal in time, and `period_s` is the channel's time scale, the longest time over which the
noise keeps wandering one way (the generated fBm segment spans four periods, of which the
running mean keeps the structure below one period). A longer period stretches the same
wiggles over more time. The paper's claim that a larger period or phase gives larger swings
cannot hold with N bounded; here they change the tempo and the timing, not the size.

Sampling evaluates only additions, multiplications, divisions and square roots on the cached
grid values, so N(t) is bitwise the same however t is batched, at any frame rate, in any order.

The generated segments live in one process-wide store (:data:`SEGMENT_STORE`, from
:mod:`leafstudio.noise.store`, re-exported here), keyed by the
settings that shape them (H, period, seed, method; the phase only shifts time), bounded in
bytes and least-recently-used first out, and safe to fill from another thread
(:meth:`NoiseChannel.prepare`). A channel object holds its five settings and nothing else, so
keeping many of them (an undo history) costs no signal memory, and two equal channels share
their segments.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_finite, check_hurst, check_positive
from leafstudio.noise.exact import davies_harte
from leafstudio.noise.rmd import displacement_std, midpoint_displacement
from leafstudio.noise.spectral import spectral_autocovariance, spectral_synthesis
from leafstudio.noise.store import CACHE_BYTES, CACHE_TABLES, SEGMENT_STORE, SegmentStore, _Key

__all__ = [
    "CACHE_BYTES",
    "CACHE_TABLES",
    "MAX_PERIOD_S",
    "MAX_PHASE_S",
    "METHODS",
    "MIN_PERIOD_S",
    "MIN_POINTS_PER_S",
    "SEGMENT_PERIODS",
    "SEGMENT_STORE",
    "SQUASH",
    "WINDOW_START_PERIODS",
    "Method",
    "NoiseChannel",
    "SegmentStore",
    "interpolation_loss",
    "segment_levels",
]

Method = Literal["rmd", "exact", "spectral"]
#: The generators a channel can use; ``"rmd"`` is the paper's and the default.
METHODS: tuple[Method, ...] = ("rmd", "exact", "spectral")

#: Span of one generated segment, in periods.
SEGMENT_PERIODS = 4
#: A segment's two periods of use begin between these many periods from its start (drawn per
#: segment, so joins do not fall on the same point of RMD's dyadic grid every time).
WINDOW_START_PERIODS = (0.5, 1.5)
#: The squashing constant K of ``N = G / sqrt(K**2 + G**2)``.
SQUASH = 1.5
#: Grid density: at least this many grid points per second of signal (see ``segment_levels``).
MIN_POINTS_PER_S = 1024
#: Segments one vectorised run of :meth:`NoiseChannel.gaussian` gathers from, at most.
_RUN_SEGMENTS = 32
#: Segments of a fixed seed that measure a channel's neighbour correlation (interpolation_loss).
_LOSS_SEGMENTS = 4
#: A run whose times read fewer than 1/this of the segments it spans draws only those.
_SPARSE_RATIO = 2
#: Largest period accepted, in seconds (an hour).
MAX_PERIOD_S = 3600.0
#: Smallest period accepted, in seconds: a minute of signal then needs 600 segments (14 MB a
#: channel; the three fit the shared store together); shorter periods would churn the store
#: on every look at the history.
MIN_PERIOD_S = 0.1
#: Largest phase accepted, in seconds (an hour): far beyond, ``t + phase`` loses the fractions
#: of a second that the animation needs.
MAX_PHASE_S = 3600.0


def segment_levels(period_s: float) -> int:
    """Number of RMD levels L of a segment spanning `period_s` seconds.

    A segment spans ``SEGMENT_PERIODS`` periods on ``2**L`` intervals, at least
    ``MIN_POINTS_PER_S`` grid points per second (so several grid points lie between the frames of
    a 144 fps display), with 12 <= L <= 18. The cap makes periods over 64 s coarser (2**18 points
    over four periods: 18 points per second at the longest period, an hour), where the signal is
    linear between grid points.
    """
    wanted = max(1.0, SEGMENT_PERIODS * period_s * MIN_POINTS_PER_S)
    return int(min(18, max(12, math.ceil(math.log2(wanted)))))


def _raw_path(
    method: Method, levels: int, hurst: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """One fBm-like path of ``2**levels + 1`` samples on [0, 1] from the chosen generator."""
    n = 1 << levels
    if method == "rmd":
        return midpoint_displacement(levels, hurst, rng=rng)
    if method == "exact":
        return davies_harte(n, hurst, rng=rng)
    # The spectral signal is periodic with its length: draw twice the span and keep half, so
    # the segment's two ends are not tied together.
    return spectral_synthesis(2 * n, 2.0 * hurst + 1.0, rng=rng)[: n + 1]


@lru_cache(maxsize=8)
def _structure_function(
    method: Literal["exact", "spectral"], levels: int, hurst: float
) -> NDArray[np.float64]:
    """``V(k) = E[(X(j + k) - X(j))**2]`` at grid lags ``k = 0 .. 2**levels`` (X on [0, 1]).

    fBm's ``(k / 2**levels)**(2H)`` (eq. 1, 4) for ``"exact"``; for ``"spectral"`` the exact
    ``2 (r(0) - r(k))`` of the periodic signal it draws. (RMD has no stationary structure
    function: see :func:`_rmd_highpass_std`.)
    """
    n = 1 << levels
    if method == "spectral":
        r = spectral_autocovariance(2 * n, 2.0 * hurst + 1.0)[: n + 1]
        structure: NDArray[np.float64] = 2.0 * (r[0] - r)
        return structure
    k = np.arange(n + 1, dtype=np.float64)
    return (k / n) ** (2.0 * hurst)


@lru_cache(maxsize=32)
def _highpass_std(method: Literal["exact", "spectral"], levels: int, hurst: float) -> float:
    """Standard deviation of ``X(i) - mean(X(i - h) .. X(i + h))`` (h = half the boxcar).

    For a process with stationary increments and structure function V, with m = 2h + 1:
    ``var = (1/m) sum_|d|<=h V(|d|) - (1/(2 m**2)) sum_|d|<=2h (m - |d|) V(|d|)``.
    """
    v = _structure_function(method, levels, hurst)
    h = _boxcar_half_width(levels)
    m = 2 * h + 1
    near = (v[0] + 2.0 * v[1 : h + 1].sum()) / m
    d = np.arange(1, 2 * h + 1)
    pairs = (m * v[0] + 2.0 * np.sum((m - d) * v[1 : 2 * h + 1])) / m**2
    return math.sqrt(near - 0.5 * pairs)


@lru_cache(maxsize=8)
def _rmd_highpass_std(levels: int, hurst: float) -> NDArray[np.float64]:
    """Pointwise standard deviation of a high-passed RMD segment (its trimmed grid points).

    RMD's increments are not stationary, so after the running-mean filter its variance depends
    on the position in the dyadic grid. In Schauder form an RMD path is ``X(1) u`` plus, per
    level n, independent offsets (std from eq. 8) times tents of half-width ``2**(L - n)``;
    the filter maps ``u`` to zero and each tent to the same shape g_n, so the variance is
    ``sum_n var_n * sum_j g_n(i - c_j)**2``: per level, a comb of tent centres convolved
    with ``g_n**2``.
    """
    n_points = (1 << levels) + 1
    h = _boxcar_half_width(levels)
    variance = np.zeros(n_points)
    for level, std in enumerate(displacement_std(levels, hurst), start=1):
        half = 1 << (levels - level)
        tent = 1.0 - np.abs(np.arange(-half, half + 1)) / half
        padded = np.pad(tent, 2 * h)
        shape = padded - _running_mean(padded, h)
        comb = np.zeros(n_points)
        comb[half :: 2 * half] = 1.0
        spread = _convolve_full(comb, shape * shape)
        offset = half + 2 * h  # index of the shape's centre
        variance += std * std * spread[offset : offset + n_points]
    result = np.sqrt(np.clip(variance[h:-h], 0.0, None))
    result.setflags(write=False)
    return result


def _stationary_values(
    method: Method, levels: int, hurst: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """A segment's grid values: one fBm path minus its one-period running mean, unit variance."""
    h = _boxcar_half_width(levels)
    path = _raw_path(method, levels, hurst, rng)
    sums = np.concatenate([[0.0], np.cumsum(path)])
    running_mean = (sums[2 * h + 1 :] - sums[: -2 * h - 1]) / (2 * h + 1)
    values: NDArray[np.float64] = path[h:-h] - running_mean
    if method == "rmd":
        values /= _rmd_highpass_std(levels, hurst)
    else:
        values /= _highpass_std(method, levels, hurst)
    return values


@lru_cache(maxsize=1024)
def interpolation_loss(
    method: Literal["rmd", "exact", "spectral"], levels: int, hurst: float
) -> float:
    """``1 - rho``: one minus the correlation of neighbouring grid values of a segment.

    Between grid points a and b (unit variance, correlation rho) the straight line
    ``(1 - f) a + f b`` has variance ``1 - 2 f (1 - f) (1 - rho)``: for a rough signal (small
    H, rho far below 1) it sags between the points, to 0.84 standard deviations at H = 0.01.
    :meth:`NoiseChannel.gaussian` divides by the square root of that, so the variance is one
    at every instant. Measured once per (method, L, H) on :data:`_LOSS_SEGMENTS` segments of a
    fixed seed (so it is the same in every process); its standard error is about 0.002.
    """
    products = []
    for k in range(_LOSS_SEGMENTS):
        rng = np.random.default_rng(np.random.SeedSequence(0, spawn_key=(2**32 + k,)))
        values = _stationary_values(method, levels, hurst, rng)
        products.append(float(np.mean(values[:-1] * values[1:])))
    return min(1.0, max(0.0, 1.0 - float(np.mean(products))))


def _convolve_full(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The full linear convolution of `a` and `b`, by FFT (numpy's; no scipy import)."""
    size = a.size + b.size - 1
    n = 1 << (size - 1).bit_length()
    out: NDArray[np.float64] = np.fft.irfft(np.fft.rfft(a, n) * np.fft.rfft(b, n), n)[:size]
    return out


def _running_mean(values: NDArray[np.float64], h: int) -> NDArray[np.float64]:
    """Mean over ``values[i - h .. i + h]``, zero beyond the ends (a boxcar, by prefix sums)."""
    n = values.size
    sums = np.concatenate([[0.0], np.cumsum(values)])
    i = np.arange(n)
    mean: NDArray[np.float64] = (sums[np.minimum(i + h + 1, n)] - sums[np.maximum(i - h, 0)]) / (
        2 * h + 1
    )
    return mean


def _boxcar_half_width(levels: int) -> int:
    """Half-width in grid points of the one-period running mean (a segment spans 4 periods)."""
    return (1 << levels) // (2 * SEGMENT_PERIODS)


def _segments_read(offset_k: NDArray[np.int64], k_first: int) -> NDArray[np.float64]:
    """The sorted distinct segments that hop indices ``k = k_first + offset_k`` read.

    Each k reads k and k - 1: this is ``np.unique(np.concatenate([k, k - 1]))`` without the
    sort (`offset_k` is >= 1 and spans few segments, so a mask of them is marked instead).
    """
    marks = np.zeros(int(offset_k.max()) + 1, dtype=bool)
    marks[offset_k] = True  # each k
    marks[:-1] |= marks[1:]  # and each k - 1
    needed = np.flatnonzero(marks).astype(np.float64)
    needed += k_first
    return needed


# Taylor coefficients of sin(x) / x in powers of x**2, through x**14: on [0, pi/2] the error of
# sin is below 7e-12, so sin**2 + cos**2 = 1 to 1e-11.
_SIN_COEFFICIENTS = tuple((-1.0) ** j / math.factorial(2 * j + 1) for j in range(7, -1, -1))


def _quarter_sine(
    r: NDArray[np.float64], out: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """``sin(pi r / 2)`` for r in [0, 1] with only + and * (bitwise reproducible anywhere).

    With `out` (an array of r's shape), the result is written there; `r` is kept either way.
    """
    x = r * (math.pi / 2.0)
    x2 = x * x
    acc = np.multiply(x2, _SIN_COEFFICIENTS[0], out=out)
    acc += _SIN_COEFFICIENTS[1]
    for c in _SIN_COEFFICIENTS[2:]:
        acc *= x2
        acc += c
    acc *= x
    return acc


def _quarter_sine_scalar(r: float) -> float:
    """Scalar twin of :func:`_quarter_sine` (the same operations in the same order)."""
    x = r * (math.pi / 2.0)
    x2 = x * x
    acc = _SIN_COEFFICIENTS[0]
    for c in _SIN_COEFFICIENTS[1:]:
        acc = acc * x2 + c
    return acc * x


@dataclass(frozen=True)
class NoiseChannel:
    """One endless wind-noise channel N(t) in [-1, 1] (paper section 2.1 and section 3).

    Parameters
    ----------
    hurst : float
        Hurst exponent H, 0 < H < 1: larger is smoother, calmer motion (paper section 3 (1)).
    period_s : float
        Time scale in seconds: one generated fBm segment spans `period_s`
        (0.1 <= period <= 3600).
    phase_s : float
        Time offset in seconds (0 <= phase <= 3600): ``N(t) = noise((t + phase_s) / period_s)``.
    seed : int
        Seed of the channel's random stream (>= 0). Same seed, same signal, on every run.
    method : {"rmd", "exact", "spectral"}
        Segment generator: the paper's random midpoint displacement (default), exact
        Davies-Harte fBm, or inverse-FFT 1/f**(2H + 1) noise.

    Notes
    -----
    The module docstring describes the construction. Sampling keeps the segments it made in the
    process-wide :data:`SEGMENT_STORE`, so playing forward costs O(1) per sample: a new segment
    is drawn once per period, never per frame. Equality and hashing use the five settings only.

    Examples
    --------
    >>> channel = NoiseChannel(hurst=0.7, period_s=4.0, phase_s=0.0, seed=1)
    >>> n = channel.sample(np.arange(0, 10, 1 / 60))
    >>> bool(np.all(np.abs(n) < 1))
    True
    """

    hurst: float = 0.7
    period_s: float = 4.0
    phase_s: float = 0.0
    seed: int = 0
    method: Method = "rmd"
    _stats: dict[str, int] = field(
        init=False, repr=False, compare=False, hash=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "hurst", check_hurst(self.hurst, "hurst"))
        period = check_positive(self.period_s, "period_s")
        if not MIN_PERIOD_S <= period <= MAX_PERIOD_S:
            raise ValueError(
                f"period_s: must be in [{MIN_PERIOD_S:g}, {MAX_PERIOD_S:g}], got {period!r}"
            )
        object.__setattr__(self, "period_s", period)
        phase = check_finite(self.phase_s, "phase_s")
        if not 0.0 <= phase <= MAX_PHASE_S:
            raise ValueError(f"phase_s: must be in [0, {MAX_PHASE_S:g}], got {phase!r}")
        object.__setattr__(self, "phase_s", phase)
        if isinstance(self.seed, bool) or not isinstance(self.seed, numbers.Integral):
            raise ValueError(f"seed: must be an integer, got {self.seed!r}")
        if not 0 <= int(self.seed) < 2**63:
            raise ValueError(f"seed: must be in [0, 2**63), got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        if self.method not in METHODS:
            raise ValueError(f"method: must be one of {', '.join(METHODS)}, got {self.method!r}")
        self._stats["segments_generated"] = 0

    @property
    def key(self) -> _Key:
        """What shapes the segments: (H, period, seed, method); equal keys share them."""
        return (self.hurst, self.period_s, self.seed, self.method)

    @property
    def levels(self) -> int:
        """RMD levels L of a segment: it has ``2**L + 1`` grid points."""
        return segment_levels(self.period_s)

    @property
    def interpolation_loss(self) -> float:
        """One minus the neighbour correlation of this channel's grid (see the function)."""
        return interpolation_loss(self.method, self.levels, self.hurst)

    @property
    def hop_s(self) -> float:
        """Seconds between the starts of consecutive segments (where they join): one period."""
        return self.period_s

    @property
    def segments_generated(self) -> int:
        """How many segments this channel has drawn so far (a cost counter)."""
        return self._stats["segments_generated"]

    def join_times_s(self, t_end_s: float) -> NDArray[np.float64]:
        """The times in [0, `t_end_s`] at which a segment starts (the joins)."""
        first = math.ceil(self.phase_s / self.hop_s)
        last = math.floor((t_end_s + self.phase_s) / self.hop_s)
        k = np.arange(first, last + 1, dtype=np.float64)
        return k * self.hop_s - self.phase_s

    def segment(self, k: int) -> tuple[NDArray[np.float64], float]:
        """Segment `k` after the running-mean high-pass and scaling, and where its use starts.

        Returns
        -------
        values : ndarray (read-only)
            The grid points from half a period after the segment's start to half a period
            before its end (where the one-period running mean is defined).
        start : float
            Index into `values` (fractional) of the instant the segment's cross-fade begins.
        """
        key = self.key
        cached = SEGMENT_STORE.get(key, k)
        if cached is not None:
            return cached
        levels = self.levels
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(k + 1,)))
        h = _boxcar_half_width(levels)
        # A period is 2h grid points and the stored values begin half a period in.
        start = float(rng.uniform(*WINDOW_START_PERIODS)) * 2 * h - h
        values = _stationary_values(self.method, levels, self.hurst, rng)
        values.setflags(write=False)
        self._stats["segments_generated"] += 1
        return SEGMENT_STORE.put(key, k, (values, start))

    def segment_range(self, t0_s: float, t1_s: float) -> range:
        """The segments that samples at times in [`t0_s`, `t1_s`] read (two overlap anywhere)."""
        t0 = max(0.0, check_finite(t0_s, "t0_s"))
        t1 = max(t0, check_finite(t1_s, "t1_s"))
        first = math.floor((t0 + self.phase_s) / self.period_s) - 1
        last = math.floor((t1 + self.phase_s) / self.period_s)
        return range(first, last + 1)

    def is_ready(self, t0_s: float, t1_s: float) -> bool:
        """True when sampling anywhere in [`t0_s`, `t1_s`] draws nothing new (all in the store)."""
        key = self.key
        return all((key, k) in SEGMENT_STORE for k in self.segment_range(t0_s, t1_s))

    def prepare(self, t0_s: float, t1_s: float) -> int:
        """Draw now, into the shared store, every segment that [`t0_s`, `t1_s`] needs.

        Safe to call from another thread (the GUI warms a new channel this way while the old
        one keeps playing). Returns how many segments were drawn.
        """
        before = self.segments_generated
        self.interpolation_loss  # noqa: B018 (measured once, here rather than on a frame)
        for k in self.segment_range(t0_s, t1_s):
            self.segment(k)
        return self.segments_generated - before

    def gaussian(self, t: ArrayLike) -> NDArray[np.float64]:
        """The unbounded, unit-variance Gaussian signal G(t) before squashing."""
        if isinstance(t, float | int) and not isinstance(t, bool):
            return np.float64(self._gaussian_scalar(float(t)))
        times = np.asarray(t, dtype=np.float64)
        flat = times.reshape(-1)
        if not flat.size:
            return np.empty_like(times)
        low, high = float(flat.min()), float(flat.max())  # NaN and inf reach one of them
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ValueError("t: must be finite")
        if low < 0.0:
            raise ValueError(f"t: must be >= 0, got {times.min()!r}")
        v = flat + self.phase_s
        v /= self.period_s
        k = np.floor(v)
        # floor((t + phase) / period) rises with t: the extreme k are those of the extreme t.
        k_low = math.floor((low + self.phase_s) / self.period_s)
        k_high = math.floor((high + self.phase_s) / self.period_s)
        if k_high - k_low < _RUN_SEGMENTS:
            return self._gaussian_run(v, k, (k_low, k_high)).reshape(times.shape)
        out = np.empty_like(flat)
        # Work through the times in runs that touch a bounded set of segments, so the table
        # of segments gathered from stays small whatever span of t is asked for.
        order = np.argsort(k, kind="stable")
        bounds = np.flatnonzero(np.diff(k[order] // _RUN_SEGMENTS)) + 1
        for chunk in np.split(order, bounds):
            out[chunk] = self._gaussian_run(v[chunk], k[chunk])
        return out.reshape(times.shape)

    def _gaussian_run(
        self,
        v: NDArray[np.float64],
        k: NDArray[np.float64],
        k_range: tuple[int, int] | None = None,
    ) -> NDArray[np.float64]:
        """G at hop coordinates `v` (integer parts `k`) that span few segments.

        `k_range` is (min, max) of `k` where the caller knows it. The rising and the falling
        segment are read in one pass over twice the points, in place where it can be: the
        same operations per point as :meth:`_gaussian_scalar`, so bitwise the same result.
        """
        k_low, k_high = (int(k.min()), int(k.max())) if k_range is None else k_range
        k_first, k_last = k_low - 1, k_high
        n = v.size
        # Rows (rising, falling): the falling segment, k - 1, is the entry before k.
        rows = np.empty(2 * n, dtype=np.int64)
        offset_k = (k - k_first).astype(np.int64)  # exact: small integers
        # Every k reads k and k - 1: at least two segments, so a span of up to twice the
        # sparse ratio is never sparse.
        span = k_last - k_first + 1
        needed = _segments_read(offset_k, k_first) if span > 2 * _SPARSE_RATIO else None
        if needed is not None and needed.size * _SPARSE_RATIO < span:
            # Sparse times (a sample a minute of a 5 s period): draw only the segments they
            # read, not every one between them.
            segments = [self.segment(int(j)) for j in needed]
            flat_table = np.concatenate([values for values, _ in segments])
            width = segments[0][0].shape[0]
            starts = np.array([start for _, start in segments])
            rows[:n] = np.searchsorted(needed, k)
        else:
            table_first, flat_table, starts, width = self._table(k_first, k_last)
            np.add(offset_k, k_first - table_first, out=rows[:n])
        np.subtract(rows[:n], 1, out=rows[n:])
        # Positions within the period, in [0, 1): r, and r + 1 for the falling segment.
        r2 = np.empty(2 * n, dtype=np.float64)
        np.subtract(v, k, out=r2[:n])
        np.add(r2[:n], 1.0, out=r2[n:])
        position = starts.take(rows)
        scaled = np.multiply(r2, 2.0 * _boxcar_half_width(self.levels))  # grid points
        position += scaled
        rows *= width
        both = _interpolate(flat_table, rows, position, self.interpolation_loss)
        # Weights sin(pi r / 2) and sin(pi (1 - r) / 2).
        np.subtract(1.0, r2[:n], out=r2[n:])
        both *= _quarter_sine(r2, scaled)
        result: NDArray[np.float64] = both[:n]
        result += both[n:]
        return result

    def _gaussian_scalar(self, t: float) -> float:
        """G at one time, in plain float arithmetic (a frame's cost: a few microseconds).

        The same operations in the same order as the vectorised path, so the result is
        bitwise identical to it (IEEE float64 both ways; no transcendental functions).
        """
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"t: must be finite and >= 0, got {t!r}")
        v = (t + self.phase_s) / self.period_s
        k = math.floor(v)
        r = v - k
        points_per_period = 2.0 * _boxcar_half_width(self.levels)
        rising_values, rising_start = self.segment(k)
        falling_values, falling_start = self.segment(k - 1)
        loss = self.interpolation_loss
        rising = _interpolate_scalar(rising_values, rising_start + r * points_per_period, loss)
        falling = _interpolate_scalar(
            falling_values, falling_start + (r + 1.0) * points_per_period, loss
        )
        return _quarter_sine_scalar(r) * rising + _quarter_sine_scalar(1.0 - r) * falling

    def _table(
        self, k_first: int, k_last: int
    ) -> tuple[int, NDArray[np.float64], NDArray[np.float64], int]:
        """Gather segments k_first..k_last into one table.

        Returns the table's first segment, the stacked segments (flattened), their starts and
        the row width.

        The newest table of each channel is kept (in the store): frame after frame asks for
        the same segments, and gathering them again would copy every segment once per frame.
        """
        key = self.key
        held = SEGMENT_STORE.table(key)
        if held is not None and held[0] <= k_first and k_last <= held[1]:
            return held[0], held[2], held[3], held[4]
        segments = [self.segment(j) for j in range(k_first, k_last + 1)]
        table = np.stack([values for values, _ in segments])
        starts = np.array([start for _, start in segments])
        entry = (k_first, k_last, table.reshape(-1), starts, table.shape[1])
        SEGMENT_STORE.hold_table(key, entry)
        return k_first, entry[2], entry[3], entry[4]

    def sample(self, t: ArrayLike) -> NDArray[np.float64]:
        """N(t) in (-1, 1) for any t >= 0 (scalar or array); the same shape as `t`."""
        if isinstance(t, float | int) and not isinstance(t, bool):
            g = self._gaussian_scalar(float(t))
            return np.float64(g / math.sqrt(SQUASH * SQUASH + g * g))
        g_array = self.gaussian(t)
        return g_array / np.sqrt(SQUASH * SQUASH + g_array * g_array)


def _interpolate_scalar(values: NDArray[np.float64], position: float, loss: float) -> float:
    """Scalar twin of :func:`_interpolate` (the same operations in the same order)."""
    index = int(position)
    fraction = position - index
    left = float(values[index])
    right = float(values[index + 1])
    line = left + fraction * (right - left)
    return line / math.sqrt(1.0 - 2.0 * fraction * (1.0 - fraction) * loss)


def _interpolate(
    flat_table: NDArray[np.float64],
    offset: NDArray[np.int64],
    position: NDArray[np.float64],
    loss: float,
) -> NDArray[np.float64]:
    """Variance-preserving linear interpolation in rows of a flattened table.

    The straight line between neighbouring grid values, divided by its standard deviation
    ``sqrt(1 - 2 f (1 - f) loss)`` (``loss`` from :func:`interpolation_loss`), so a sample
    between grid points has the variance of one on them. Works in place: `offset` and
    `position` are overwritten.
    """
    index = position.astype(np.int64)  # positions are >= 0: truncation is floor
    fraction = position
    fraction -= index
    offset += index
    left = flat_table.take(offset)
    offset += 1
    line = flat_table.take(offset)
    line -= left
    line *= fraction
    line += left
    if loss != 0.0:  # with no loss the divisor is exactly 1
        spread = np.subtract(1.0, fraction, out=left)
        fraction *= 2.0
        fraction *= spread
        fraction *= loss
        np.subtract(1.0, fraction, out=fraction)
        np.sqrt(fraction, out=fraction)
        line /= fraction
    return line
