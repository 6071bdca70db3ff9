"""Wind with a direction, a mean speed and gusts, and the leaf's response to it.

The wind (``docs/motion-beyond.md`` has the equations beside the paper's eq. 9-13):

- **Speed.** ``v(t) = v_mean + sum_j g_j(t)`` in m/s. The leaf's parameters
  (:class:`~leafstudio.motion.MotionParams`) describe its motion in the *reference* wind
  :data:`REFERENCE_SPEED_M_S` (3 m/s, a gentle breeze, Beaufort 2); the strength is the
  dimensionless ``q = v / v_ref``.
- **Gusts** arrive as a Poisson process of mean interval ``gust_interval_s`` (SpeedTree's gust
  frequency), each with a peak ``A_j`` drawn uniformly from [``gust_min_m_s``,
  ``gust_max_m_s``] and a raised-cosine envelope: up over ``gust_rise_s`` as
  ``A (1 - cos(pi u / rise)) / 2``, down over ``gust_fall_s`` as
  ``A (1 + cos(pi (u - rise) / fall)) / 2``, then zero. Arrivals come in blocks of
  :data:`GUST_BLOCK_INTERVALS` mean intervals, block b drawn from
  ``SeedSequence(gust_seed, spawn_key=(b',))``: the same seed gives the same gusts however the
  times are asked for.
- **Response time.** The leaf feels the wind through a first-order lag of time constant
  ``response_s`` (a heavy leaf lags): ``tau dv_leaf/dt + v_leaf = v``. The mean passes
  unchanged; each gust's envelope is convolved with the lag *in closed form* (piece by piece,
  sinusoid plus decaying exponential), so a sample at any time is exact and independent of
  the others: no integration state, the same at any frame rate or order.
- **Leaf response.** With ``q(t) = v_leaf(t) / v_ref``: the fluctuations of eq. (9)-(13) are
  scaled by ``a(q) = q**p`` (``fluctuation_power`` p), and the leaf leans leeward by
  ``delta(q) = lean_rad tanh(LEAN_GAIN (q**2 - 1))`` (drag grows as v**2; the rest pose is
  the pose in the reference wind, so ``delta(1) = 0``; below it the leaf leans back).
- **Direction.** ``azimuth_rad`` psi is the direction the wind pushes the blade in the leaf's
  cross plane (X-Y, perpendicular to the petiole Z), from +X towards +Y: the lean is a swing
  ``delta cos psi`` (eq. 9's x, tip towards +X) and a flap ``-delta sin psi`` (eq. 10's y,
  whose positive sense tips the blade towards -Y), so the tip leans along
  ``(cos psi, sin psi, 0)``. Wind along the petiole streams the leaf and leans it nowhere
  (:func:`azimuth_in_leaf_frame` projects a 3-D wind direction).

So :func:`~leafstudio.motion.living.wind_pose` gives ``x = Wx a(q) Nx + delta cos psi``,
``y = Wy a(q) Ny - delta sin psi``, ``R = WR a(q) NR + a_helix x``, ``S = D a(q) N``: with
gusts off and ``v_mean = v_ref``, ``a = 1`` and ``delta = 0`` and the pose is
:func:`~leafstudio.motion.leaf_pose`'s exactly.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_finite
from leafstudio.motion.channel_dict import MotionDictError
from leafstudio.motion.channel_dict import read_real as _read_real
from leafstudio.motion.loop import check_loop

__all__ = [
    "GUST_BLOCK_INTERVALS",
    "LEAN_GAIN",
    "MAX_SPEED_M_S",
    "REFERENCE_SPEED_M_S",
    "WIND_FIELDS",
    "WindParams",
    "WindResponse",
    "azimuth_in_leaf_frame",
    "gust_arrivals",
    "wind_from_dict",
    "wind_response",
    "wind_to_dict",
]

FloatArray = NDArray[np.float64]

#: The wind speed the leaf's MotionParams describe, in m/s (a gentle breeze, Beaufort 2).
REFERENCE_SPEED_M_S = 3.0
#: Fastest mean or gust speed accepted, in m/s (a hurricane is 33 m/s).
MAX_SPEED_M_S = 60.0
#: k of the lean ``delta = lean_rad tanh(k (q**2 - 1))``: at twice the reference speed the
#: leaf leans 64 % of `lean_rad`, at three times 96 %.
LEAN_GAIN = 0.25
#: Gust arrivals are drawn in blocks of this many mean intervals.
GUST_BLOCK_INTERVALS = 64
#: Exponential tails are cut where exp(-age / tau) < exp(-36) (2e-16): beyond, exactly 0.
_TAIL_TAUS = 36.0
#: Times evaluated together when summing gusts (bounds the temporary arrays).
_CHUNK = 1 << 15


@dataclass(frozen=True)
class WindParams:
    """The wind (direction, mean, gusts) and the leaf's response to it (module docstring).

    Parameters
    ----------
    azimuth_rad : float
        psi: where the wind pushes the blade in the leaf's X-Y plane, from +X towards +Y
        (finite, |psi| <= 2 pi).
    speed_m_s : float
        Mean speed, 0-60 m/s; :data:`REFERENCE_SPEED_M_S` reproduces MotionParams' motion.
    gusts : bool
        Whether gusts blow (off: the speed is the mean).
    gust_interval_s : float
        Mean time between gust arrivals, 0.5-3600 s.
    gust_min_m_s, gust_max_m_s : float
        Range of a gust's peak speed above the mean, 0 <= min <= max <= 60.
    gust_rise_s, gust_fall_s : float
        How long a gust takes to rise to its peak and to fall back, 0.05-600 s each.
    gust_seed : int
        Seed of the arrivals and peaks (0 <= seed < 2**63).
    response_s : float
        The leaf's response time tau (first-order lag), 0-60 s; 0 follows the wind at once.
    lean_rad : float
        The largest leeward lean, 0 to pi/2.
    fluctuation_power : float
        p of the fluctuation scale ``a(q) = q**p``, 0-4 (0: the wind changes only the lean).

    Raises
    ------
    ValueError
        Naming the field, for a value of the wrong type or out of its range.
    """

    azimuth_rad: float = 0.0
    speed_m_s: float = REFERENCE_SPEED_M_S
    gusts: bool = False
    gust_interval_s: float = 8.0
    gust_min_m_s: float = 1.0
    gust_max_m_s: float = 4.0
    gust_rise_s: float = 1.5
    gust_fall_s: float = 3.0
    gust_seed: int = 0
    response_s: float = 0.4
    lean_rad: float = 0.35
    fluctuation_power: float = 1.0

    def __post_init__(self) -> None:
        ranges = {
            "azimuth_rad": (-2.0 * math.pi, 2.0 * math.pi),
            "speed_m_s": (0.0, MAX_SPEED_M_S),
            "gust_interval_s": (0.5, 3600.0),
            "gust_min_m_s": (0.0, MAX_SPEED_M_S),
            "gust_max_m_s": (0.0, MAX_SPEED_M_S),
            "gust_rise_s": (0.05, 600.0),
            "gust_fall_s": (0.05, 600.0),
            "response_s": (0.0, 60.0),
            "lean_rad": (0.0, math.pi / 2.0),
            "fluctuation_power": (0.0, 4.0),
        }
        for name, (low, high) in ranges.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name}: must be a number, got {value!r}")
            value = check_finite(float(value), name)
            if not low <= value <= high:
                raise ValueError(f"{name}: must be in [{low:g}, {high:g}], got {value!r}")
            object.__setattr__(self, name, value)
        if self.gust_min_m_s > self.gust_max_m_s:
            raise ValueError(
                f"gust_min_m_s: must be <= gust_max_m_s ({self.gust_max_m_s:g}), "
                f"got {self.gust_min_m_s!r}"
            )
        if not isinstance(self.gusts, bool):
            raise ValueError(f"gusts: must be a boolean, got {self.gusts!r}")
        seed = self.gust_seed
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ValueError(f"gust_seed: must be an integer, got {seed!r}")
        if not 0 <= int(seed) < 2**63:
            raise ValueError(f"gust_seed: must be in [0, 2**63), got {seed!r}")
        object.__setattr__(self, "gust_seed", int(seed))

    def with_changes(self, **changes: Any) -> WindParams:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain-data form (:func:`wind_to_dict`)."""
        return wind_to_dict(self)

    @property
    def window_s(self) -> float:
        """How long after its arrival a gust still moves the leaf (envelope plus lag tail)."""
        return self.gust_rise_s + self.gust_fall_s + _TAIL_TAUS * self.response_s


#: WindParams' fields, in the order :func:`wind_to_dict` writes them.
WIND_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(WindParams))


def wind_to_dict(wind: WindParams) -> dict[str, Any]:
    """The JSON-ready form of `wind`: ``{field: value}`` in :data:`WIND_FIELDS` order."""
    return {name: getattr(wind, name) for name in WIND_FIELDS}


def wind_from_dict(data: Any, where: str = "wind") -> WindParams:
    """The WindParams that :func:`wind_to_dict` wrote, every value checked.

    Raises
    ------
    MotionDictError
        Naming the path of the first bad field (``wind.gust_rise_s: must be in ...``): not an
        object, a missing or unknown key, a wrong type (a boolean is not a number), or a
        value out of range.
    """
    prefix = f"{where}." if where else ""
    if not isinstance(data, dict):
        raise MotionDictError(where, f"must be an object, got {type(data).__name__}")
    for key in WIND_FIELDS:
        if key not in data:
            raise MotionDictError(prefix + key, "missing")
    for key in data:
        if key not in WIND_FIELDS:
            raise MotionDictError(prefix + str(key), "unknown key (see docs/motion-beyond.md)")
    values = {key: data[key] for key in WIND_FIELDS}
    for key in WIND_FIELDS:
        if key not in ("gusts", "gust_seed"):  # a huge integer reads as "must be finite"
            values[key] = _read_real(values[key], prefix + key)
    try:
        return WindParams(**values)
    except ValueError as error:
        name, _, reason = str(error).partition(":")
        raise MotionDictError(prefix + name, reason.strip()) from error


def _block_key(block: int) -> int:
    """A non-negative spawn key for block `block` (blocks before t = 0 included)."""
    return 2 * block if block >= 0 else -2 * block - 1


def gust_arrivals(wind: WindParams, t0_s: float, t1_s: float) -> tuple[FloatArray, FloatArray]:
    """Gusts arriving in [`t0_s`, `t1_s`): their arrival times (sorted) and peak speeds, m/s.

    The same gust has the same time and peak whatever interval it is asked in (blocks of
    :data:`GUST_BLOCK_INTERVALS` mean intervals, each from its own seed). Times before 0 have
    gusts too, so the wind at t = 0 is already in its stationary state.
    """
    block_s = GUST_BLOCK_INTERVALS * wind.gust_interval_s
    first = math.floor(t0_s / block_s)
    last = math.floor(t1_s / block_s)
    starts: list[FloatArray] = []
    peaks: list[FloatArray] = []
    for block in range(first, last + 1):
        rng = np.random.default_rng(
            np.random.SeedSequence(wind.gust_seed, spawn_key=(_block_key(block),))
        )
        n = int(rng.poisson(GUST_BLOCK_INTERVALS))
        starts.append(block * block_s + np.sort(rng.uniform(0.0, block_s, n)))
        peaks.append(rng.uniform(wind.gust_min_m_s, wind.gust_max_m_s, n))
    start = np.concatenate(starts) if starts else np.zeros(0)
    peak = np.concatenate(peaks) if peaks else np.zeros(0)
    keep = (start >= t0_s) & (start < t1_s)
    return start[keep], peak[keep]


def _lagged_piece(
    u: FloatArray, c0: FloatArray, c1: FloatArray, omega: float, tau: float, y0: FloatArray
) -> FloatArray:
    """Solution of ``tau y' + y = c0 + c1 cos(omega u)`` from ``y(0) = y0``, at `u` >= 0."""
    k = omega * tau
    gain = 1.0 / (1.0 + k * k)
    steady = c0 + c1 * gain * (np.cos(omega * u) + k * np.sin(omega * u))
    return np.asarray(steady + (y0 - c0 - c1 * gain) * np.exp(-u / tau), dtype=np.float64)


def _gust_shape(wind: WindParams, age: FloatArray, peak: FloatArray, lagged: bool) -> FloatArray:
    """One gust's speed (m/s) `age` seconds after its arrival: the envelope, or it lagged."""
    rise, fall, tau = wind.gust_rise_s, wind.gust_fall_s, wind.response_s
    half = 0.5 * peak
    rising = (age >= 0.0) & (age < rise)
    falling = (age >= rise) & (age < rise + fall)
    if not lagged or tau == 0.0:
        up = half * (1.0 - np.cos(np.pi * age / rise))
        down = half * (1.0 + np.cos(np.pi * (age - rise) / fall))
        return np.asarray(np.where(rising, up, np.where(falling, down, 0.0)), dtype=np.float64)
    zero = np.zeros_like(peak)
    a = np.clip(age, 0.0, None)
    up = _lagged_piece(np.minimum(a, rise), half, -half, math.pi / rise, tau, zero)
    at_peak = _lagged_piece(np.full_like(a, rise), half, -half, math.pi / rise, tau, zero)
    down_u = np.clip(a - rise, 0.0, fall)
    down = _lagged_piece(down_u, half, half, math.pi / fall, tau, at_peak)
    at_end = _lagged_piece(np.full_like(a, fall), half, half, math.pi / fall, tau, at_peak)
    tail = at_end * np.exp(-np.clip(a - rise - fall, 0.0, None) / tau)
    out = np.where(rising, up, np.where(falling, down, tail))
    return np.asarray(np.where(age >= 0.0, out, 0.0), dtype=np.float64)


def _gust_sum(
    wind: WindParams, times: FloatArray, loop_s: float | None, lagged: bool
) -> FloatArray:
    """Sum of every gust's (lagged) speed at `times` (flat, >= 0; already wrapped if looped)."""
    out = np.zeros_like(times)
    if not wind.gusts or times.size == 0:
        return out
    window = wind.gust_rise_s + wind.gust_fall_s + (_TAIL_TAUS * wind.response_s if lagged else 0.0)
    if loop_s is None:
        starts, peaks = gust_arrivals(wind, float(times.min()) - window, float(times.max()) + 1.0)
    else:
        # The clip's own gusts, repeated every loop_s before it for as long as they last.
        base, base_peaks = gust_arrivals(wind, 0.0, loop_s)
        images = math.ceil(window / loop_s) + 1
        shifts = -loop_s * np.arange(images, dtype=np.float64)
        starts = (base[None, :] + shifts[:, None]).ravel()
        peaks = np.tile(base_peaks, images)
        order = np.argsort(starts, kind="stable")
        starts, peaks = starts[order], peaks[order]
    if starts.size == 0:
        return out
    for begin in range(0, times.size, _CHUNK):
        t = times[begin : begin + _CHUNK]
        lo = np.searchsorted(starts, t - window, side="right")
        hi = np.searchsorted(starts, t, side="right")
        width = int((hi - lo).max())
        if width == 0:
            continue
        index = lo[:, None] + np.arange(width)[None, :]
        valid = index < hi[:, None]
        index = np.minimum(index, starts.size - 1)
        age = np.where(valid, t[:, None] - starts[index], -1.0)
        out[begin : begin + _CHUNK] = _gust_shape(wind, age, peaks[index], lagged).sum(axis=1)
    return out


@dataclass(frozen=True)
class WindResponse:
    """The wind and what the leaf makes of it, at the times asked for (all of their shape).

    Attributes
    ----------
    speed_m_s : ndarray
        The wind's speed v(t), gusts included (for plotting beside the channels).
    felt_m_s : ndarray
        v_leaf(t): the speed through the leaf's first-order lag.
    strength : ndarray
        q = v_leaf / :data:`REFERENCE_SPEED_M_S`.
    scale : ndarray
        a(q) = q**p, the factor on eq. (9)-(13)'s fluctuations.
    lean_rad : ndarray
        delta(q), the leeward lean.
    lean_x_rad, lean_y_rad : ndarray
        The lean as swing (``delta cos psi``) and flap (``-delta sin psi``).
    deform_scale : ndarray
        The factor on the blade's deformation amplitudes: a(q) up to 1, then
        ``1 + tanh(a - 1)`` (at most 2, so a storm does not tear the blade).
    """

    speed_m_s: FloatArray
    felt_m_s: FloatArray
    strength: FloatArray
    scale: FloatArray
    lean_rad: FloatArray
    lean_x_rad: FloatArray
    lean_y_rad: FloatArray
    deform_scale: FloatArray


def wind_response(wind: WindParams, t: ArrayLike, *, loop_s: float | None = None) -> WindResponse:
    """The wind and the leaf's response at times `t` (seconds, >= 0, any shape).

    With `loop_s`, the gusts of [0, loop_s) repeat every `loop_s` (each wrapped modulo T,
    its lag tail included), so the response is periodic in `loop_s`.
    """
    times = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(times)):
        raise ValueError("t: must be finite")
    if times.size and times.min() < 0.0:
        raise ValueError(f"t: must be >= 0, got {times.min()!r}")
    flat = times.reshape(-1)
    if loop_s is not None:
        loop_s = check_loop(loop_s)
        flat = np.mod(flat, loop_s)
    speed = wind.speed_m_s + _gust_sum(wind, flat, loop_s, lagged=False)
    felt = wind.speed_m_s + _gust_sum(wind, flat, loop_s, lagged=True)
    q = felt / REFERENCE_SPEED_M_S
    scale = q**wind.fluctuation_power
    lean = wind.lean_rad * np.tanh(LEAN_GAIN * (q * q - 1.0))
    deform = np.where(scale <= 1.0, scale, 1.0 + np.tanh(scale - 1.0))
    shape = times.shape
    return WindResponse(
        speed_m_s=speed.reshape(shape),
        felt_m_s=felt.reshape(shape),
        strength=q.reshape(shape),
        scale=scale.reshape(shape),
        lean_rad=lean.reshape(shape),
        lean_x_rad=(lean * math.cos(wind.azimuth_rad)).reshape(shape),
        lean_y_rad=(-lean * math.sin(wind.azimuth_rad)).reshape(shape),
        deform_scale=deform.reshape(shape),
    )


def azimuth_in_leaf_frame(direction: ArrayLike) -> tuple[float, float]:
    """A wind direction in the leaf's frame as (azimuth psi, fraction of its speed that leans).

    The component along the petiole (Z) streams the leaf and leans it nowhere, so only the
    cross-plane part ``(d_x, d_y)`` counts: ``psi = atan2(d_y, d_x)`` and the fraction is
    ``hypot(d_x, d_y) / |d|`` (multiply ``speed_m_s`` by it). Raises ValueError for a zero or
    non-finite vector.
    """
    d = np.asarray(direction, dtype=np.float64).reshape(-1)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or not float(np.linalg.norm(d)) > 0.0:
        raise ValueError(f"direction: must be a finite, non-zero 3-vector, got {d.tolist()}")
    cross = math.hypot(float(d[0]), float(d[1]))
    return math.atan2(float(d[1]), float(d[0])), cross / float(np.linalg.norm(d))


def __getattr__(name: str) -> Any:
    """``wind_pose``, re-exported lazily from :mod:`leafstudio.motion.living`.

    living imports this module, so this module cannot import it at load time.
    """
    if name == "wind_pose":
        from leafstudio.motion.living import wind_pose

        return wind_pose
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
