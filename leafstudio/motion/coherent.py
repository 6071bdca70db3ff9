"""One coherent wind for every leaf of a plant: shared gusts that travel, plus each leaf's own.

A plant's leaves (issue 17) do not move independently: a gust crosses the plant, reaching the
leeward leaves later, and on top of it each leaf flutters on its own. :func:`plant_poses`
evaluates the paper's eq. (9)-(13) for M leaves at T times, in plant coordinates
(centimetres, +Z up; :mod:`leafstudio.geometry.phyllotaxis`), with this model:

- **Direction.** The wind blows horizontally along ``w = (cos psi, sin psi, 0)``, psi the
  ``MotionParams.wind.azimuth_rad``.
- **Travel.** A wind feature crosses the plant at :attr:`CoherentWind.front_speed_m_s` v.
  Leaf i, attached at ``p_i``, lies ``d_i = 0.01 p_i . w`` metres downwind of the plant's
  origin and meets the shared wind ``d_i / v`` seconds after the origin does: it reads
  every shared signal (the three channels and the gusts of
  :func:`~leafstudio.motion.wind.wind_response`) at its wind time
  ``tau_i(t) = t + lead_s - d_i / v``. Cross-wind and vertical offsets change nothing.
  The delay ``d_i / v`` is rounded to whole :data:`DELAY_STEP_S` (1 ms, in which a 3 m/s
  front moves 3 mm), so leaves at one delay read the shared signals once between them: a
  plant of 10,000 leaves a metre across reads each channel at a few hundred wind times.
  `lead_s` (:attr:`CoherentWind.lead_s`) is how long the wind has blown past the origin
  at t = 0, so leaves up to ``v lead_s`` metres downwind have a wind time >= 0 from the start.
- **Own noise.** Each channel's value is mixed, in the channel's Gaussian core G (unit
  variance, :meth:`~leafstudio.noise.NoiseChannel.gaussian`), from the shared G and the
  leaf's own, then squashed as the channel squashes (``N = G / sqrt(K**2 + G**2)``)::

      G_i(t) = sqrt(1 - s**2) G_shared(tau_i(t)) + s G_own(t + o_i)

  with s = :attr:`CoherentWind.own_share`. Shared and own G are independent unit-variance
  Gaussian signals, so ``G_i`` is again a unit-variance Gaussian and ``N_i`` has exactly one
  channel's distribution (bounded in (-1, 1), W and D of eq. 9-13 still true maxima) for
  every s; mixing the bounded N instead would keep the variance but neither the
  distribution nor the bound. The correlation of two leaves' G is
  ``(1 - s**2) rho_G(d_ij / v)`` plus the own signals' (small) part.
- **Own signals, cheaply.** Giving 10,000 leaves their own NoiseChannel each would draw and
  keep 10,000 x 3 sets of segments. Instead each shared channel has one *own* twin
  (:func:`own_channel`: its H, period and generator, a seed derived from its own), and leaf
  i's own G is ``(G_twin(t + o_i1) + G_twin(t + o_i2)) / sqrt(2)``, two reads at offsets
  hashed from ``seeds[i]`` and the channel (:func:`own_offsets_s`), in windows
  :data:`OWN_WINDOW_PERIODS` periods wide and two periods apart: samples two periods apart
  read disjoint segments, so the two reads are independent and the sum has unit variance
  (the way :func:`~leafstudio.motion.scatter_leaf_phases` spreads a tree over one channel).
  Two leaves' own signals correlate by the mean of the twin's autocorrelation at their two
  offset differences: near 0 for most pairs, up to about 0.5 for the few pairs whose
  offsets nearly meet once. A frame reads :data:`OWN_SPREAD_PERIODS` periods of each twin
  (about 3.5 MB of segments per channel at a 5 s period), however many leaves. The offsets
  lie on a grid of :data:`OWN_STEP_PERIODS` (1/256 of a period, over which the twin's
  correlation stays above 0.99), so a frame reads each twin at most at the grid's 4,096
  steps whatever the number of leaves, each step once, and leaves on one step share it.

So ``x_i = Wx a(q_i) Nx_i + lean``, ``y_i = Wy a(q_i) Ny_i - lean``, ``Sx_i = Dx a Nx_i``,
``Sy_i = Dy a Ny_i``, ``R_i = WR a NR_i + a_helix x_i`` (eq. 9-13 in the wind, as
:func:`~leafstudio.motion.wind_pose`), with the wind's strength q_i read at ``tau_i(t)``. A leaf
at the origin with ``own_share = 0`` is exactly ``wind_pose(params, params.wind, t + lead_s)``
(``leaf_pose(params, t)`` with ``lead_s = 0`` and the default wind).

Loops
-----
With ``loop_s = T`` (:mod:`leafstudio.motion.loop`) every signal is made periodic in T, so
every leaf's pose is: ``pose_i(t + T) = pose_i(t)``. The shared channels are read through
:func:`~leafstudio.motion.loop.loop_gaussian` at the wind time ``tau_i(t)`` and the gusts
through ``wind_response(..., loop_s=T)``, both modulo T: the looped shared wind is one
periodic signal that every leaf reads with its own delay, as without a loop. Leaf i's own
reads are the own twin looped *at its offset*: ``loop_gaussian`` of the twin shifted by
``o_i`` (``G(o_i + u + T)`` blended with ``G(o_i + u)``, ``u = t mod T``), so each leaf keeps
its own stretch of the twin and own signals stay as unrelated as without a loop (looping the
twin first and reading it at ``t + o_i`` would fold every offset into one clip, making all
own signals circular shifts of one T-long signal). A looped wind has blown for ever, so a
negative wind time is read modulo T like any other: `lead_s` only shifts the loop's phase
and no leaf is too far downwind.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_finite
from leafstudio.motion.loop import check_loop, lag_correlation, loop_gaussian
from leafstudio.motion.params import MotionParams
from leafstudio.motion.pose import FloatArray, LeafPose, scaled_pose
from leafstudio.motion.wind import MAX_SPEED_M_S, WindParams, wind_response
from leafstudio.noise import NoiseChannel
from leafstudio.noise.channel import SQUASH

__all__ = [
    "DELAY_STEP_S",
    "MAX_LEAD_S",
    "OWN_SPREAD_PERIODS",
    "OWN_STEP_PERIODS",
    "OWN_WINDOW_PERIODS",
    "CoherentWind",
    "front_delays_s",
    "own_channel",
    "own_offsets_s",
    "plant_poses",
]

#: Each of a leaf's two reads of an own twin lies in a window this many periods wide.
OWN_WINDOW_PERIODS = 7.0
#: Periods between the two windows: samples two periods apart read disjoint segments.
_OWN_GAP_PERIODS = 2.0
#: Reads of the own twin per leaf and channel, averaged (sqrt-weighted) into its own noise.
_OWN_READS = 2
#: The own twin's signal a frame reads spans this many periods past the frame's time.
OWN_SPREAD_PERIODS = _OWN_READS * OWN_WINDOW_PERIODS + (_OWN_READS - 1) * _OWN_GAP_PERIODS
#: Own offsets lie on a grid of this many periods (1/256: a 5 s channel's 20 ms), so a
#: plant's many leaves read the twin at a few thousand distinct times (module notes).
OWN_STEP_PERIODS = 1.0 / 256.0
#: Delays to the wind front are whole milliseconds (a front at 3 m/s moves 3 mm in one).
DELAY_STEP_S = 1e-3
#: Largest lead accepted, in seconds (an hour, as a channel's phase).
MAX_LEAD_S = 3600.0
_MASK64 = (1 << 64) - 1
#: Salts that make the three channels' own offsets (and the own twins' seeds) differ.
_SALTS = (0x243F6A8885A308D3, 0x13198A2E03707344, 0xA4093822299F31D0)
_OWN_SEED_SALT = 0x082EFA98EC4E6C89


@dataclass(frozen=True)
class CoherentWind:
    """How one wind moves a whole plant (the module docstring has the model).

    Parameters
    ----------
    front_speed_m_s : float
        v: how fast a wind feature travels across the plant, in m/s (0 < v <= 60). A leaf
        d metres downwind meets it d / v seconds later.
    own_share : float
        s in [0, 1]: the weight of each leaf's own noise, ``G = sqrt(1 - s**2) shared + s own``;
        0 moves every leaf with the shared wind only, 1 with its own noise only.
    lead_s : float
        How long the shared wind has blown past the plant's origin at t = 0, in [0, 3600] s:
        leaves up to ``front_speed_m_s * lead_s`` metres downwind can be posed from t = 0.

    Raises
    ------
    ValueError
        Naming the field, for a value that is not a finite number in its range.
    """

    front_speed_m_s: float = 3.0
    own_share: float = 0.35
    lead_s: float = 10.0

    def __post_init__(self) -> None:
        ranges = {
            "front_speed_m_s": (0.0, MAX_SPEED_M_S),
            "own_share": (0.0, 1.0),
            "lead_s": (0.0, MAX_LEAD_S),
        }
        for name, (low, high) in ranges.items():
            value = check_finite(getattr(self, name), name)
            if not low <= value <= high:
                raise ValueError(f"{name}: must be in [{low:g}, {high:g}], got {value!r}")
            object.__setattr__(self, name, value)
        if self.front_speed_m_s <= 0.0:
            raise ValueError(f"front_speed_m_s: must be > 0, got {self.front_speed_m_s!r}")


def _splitmix64(values: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """SplitMix64's finaliser on an array (wrapping uint64 arithmetic): a strong 64-bit hash."""
    z = values + np.uint64(0x9E3779B97F4A7C15)
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    result: NDArray[np.uint64] = z ^ (z >> np.uint64(31))
    return result


def own_channel(channel: NoiseChannel, index: int) -> NoiseChannel:
    """The own-noise twin of `channel` (index 0, 1, 2 for x, y, roll): a derived seed.

    Same H, period, phase and generator, so its statistics are the channel's; its seed is a
    hash of the channel's seed and `index`, so it is independent of every shared channel.
    """
    key = np.array([channel.seed ^ _SALTS[index] ^ _OWN_SEED_SALT], dtype=np.uint64)
    return replace(channel, seed=int(_splitmix64(key)[0]) >> 1)


@lru_cache(maxsize=64)
def _own_twin(channel: NoiseChannel, index: int) -> NoiseChannel:
    """:func:`own_channel`, kept (a channel hashes by its settings): no hash per frame."""
    return own_channel(channel, index)


def own_offsets_s(seeds: ArrayLike, index: int, period_s: float) -> FloatArray:
    """Each leaf's two offsets into the own twin of channel `index`, seconds, shape (M, 2).

    Read j lies in ``[j (W + 2), j (W + 2) + W)`` periods, W = :data:`OWN_WINDOW_PERIODS`,
    on the grid of :data:`OWN_STEP_PERIODS`: ``n * (OWN_STEP_PERIODS * period_s)`` for a
    whole n. The two reads are always at least two periods apart, so they read disjoint
    segments and are independent. A hash of the leaf's seed, the channel and the read, so
    the same seed reads the same own noise in every process, and the three channels of one
    leaf read unrelated stretches.
    """
    return _own_offsets_of(_own_steps(seeds, index), period_s)


def _own_steps(seeds: ArrayLike, index: int) -> FloatArray:
    """:func:`own_offsets_s` in whole :data:`OWN_STEP_PERIODS` (floats), shape (M, 2)."""
    base = _splitmix64(np.asarray(seeds, dtype=np.uint64).reshape(-1) ^ np.uint64(_SALTS[index]))
    keys = _splitmix64(base[:, None] + np.arange(_OWN_READS, dtype=np.uint64)[None, :])
    unit = (keys >> np.uint64(11)).astype(np.float64) * 2.0**-53
    steps: FloatArray = np.floor(unit * _OWN_WINDOW_STEPS)
    steps += np.arange(_OWN_READS, dtype=np.float64)[None, :] * _OWN_READ_STEPS
    return steps


#: Grid steps of one read's window, and from one read's window to the next.
_OWN_WINDOW_STEPS = OWN_WINDOW_PERIODS / OWN_STEP_PERIODS
_OWN_READ_STEPS = (OWN_WINDOW_PERIODS + _OWN_GAP_PERIODS) / OWN_STEP_PERIODS


def _own_offsets_of(steps: FloatArray, period_s: float) -> FloatArray:
    """Grid steps (whole numbers as floats) as own offsets in seconds.

    One expression for leaves and grids, so a leaf's offset and the same step of a dense
    grid are the same float.
    """
    offsets: FloatArray = steps * (OWN_STEP_PERIODS * period_s)
    return offsets


def front_delays_s(wind: WindParams, attach_cm: ArrayLike, coherent: CoherentWind) -> FloatArray:
    """``d_i / v``: how many seconds after the origin each leaf meets the shared wind.

    ``d_i = 0.01 attach_i . (cos psi, sin psi, 0)`` metres (psi = ``wind.azimuth_rad``);
    negative upwind of the origin. Rounded to whole :data:`DELAY_STEP_S` (``n *
    DELAY_STEP_S``, n whole), so that leaves a few millimetres apart along the wind read the
    shared signals at one time (module notes).
    """
    return _delays_of(_delay_steps(wind, np.asarray(attach_cm, dtype=np.float64), coherent))


def _delay_steps(wind: WindParams, attach_cm: FloatArray, coherent: CoherentWind) -> FloatArray:
    """:func:`front_delays_s` in whole :data:`DELAY_STEP_S` (floats)."""
    direction = np.array([math.cos(wind.azimuth_rad), math.sin(wind.azimuth_rad), 0.0])
    distance_m = 0.01 * (attach_cm @ direction)
    steps: FloatArray = np.rint(distance_m / (coherent.front_speed_m_s * DELAY_STEP_S))
    return steps


def _delays_of(steps: FloatArray) -> FloatArray:
    """Whole delay steps as seconds (the one expression for leaves and the dense grid)."""
    delays: FloatArray = steps * DELAY_STEP_S
    return delays


def _dense_grid(steps: FloatArray) -> tuple[FloatArray, NDArray[np.intp]] | None:
    """``(grid, index)`` with ``steps == grid[index]``, or None.

    `grid` is every whole step from the least to the greatest of `steps`; None where it
    would hold more entries than `steps` (then reading each entry of `steps` is cheaper).
    """
    if not steps.size:
        return None
    low, high = float(steps.min()), float(steps.max())
    if high - low + 1.0 > steps.size:
        return None
    grid = np.arange(low, high + 1.0, dtype=np.float64)
    index = (steps - low).astype(np.intp)
    return grid, index


def _checked_seeds(seeds: ArrayLike, m: int) -> NDArray[np.int64]:
    """`seeds` as M int64 in [0, 2**63), or ValueError naming ``seeds``."""
    seed_array = np.asarray(seeds)
    if seed_array.shape != (m,) or (m and seed_array.dtype.kind not in "iu"):
        raise ValueError(
            f"seeds: must be {m} integers (one per leaf), got {seed_array.dtype} "
            f"of shape {seed_array.shape}"
        )
    if m and (int(seed_array.min()) < 0 or int(seed_array.max()) >= 2**63):
        raise ValueError("seeds: must be in [0, 2**63)")
    return seed_array.astype(np.int64)


def _checked_times(t_s: ArrayLike) -> FloatArray:
    """`t_s` as a (T,) array of finite times >= 0 (a scalar is one time), or ValueError."""
    times = np.asarray(t_s, dtype=np.float64)
    times = times.reshape(1) if times.ndim == 0 else times
    if times.ndim != 1 or not np.all(np.isfinite(times)) or (times.size and times.min() < 0):
        raise ValueError(f"t_s: must be finite times >= 0 of shape (T,), got shape {times.shape}")
    return times


def _checked_array(values: ArrayLike, name: str, shape: tuple[int, ...]) -> FloatArray:
    """`values` as a finite float array of `shape` (-1: any length), or ValueError naming it."""
    array = np.asarray(values, dtype=np.float64)
    fits = array.ndim == len(shape) and all(
        w in (-1, n) for w, n in zip(shape, array.shape, strict=True)
    )
    if not fits or not np.all(np.isfinite(array)):
        wanted = ", ".join("M" if w == -1 else str(w) for w in shape)
        raise ValueError(f"{name}: must be a finite ({wanted}) array, got shape {array.shape}")
    return array


def _wind_times(
    times: FloatArray, delays: FloatArray, coherent: CoherentWind, loop_s: float | None
) -> FloatArray:
    """``tau_i(t) = t + lead_s - d_i / v``, shape (T, M), for delays already checked.

    With `loop_s`, ``tau_i(t) mod loop_s`` in [0, loop_s] (a looped wind has no beginning:
    module notes).
    """
    tau: FloatArray = (times[:, None] + coherent.lead_s) - delays[None, :]
    if loop_s is not None:
        np.mod(tau, loop_s, out=tau)
    return tau


def _check_reach(times: FloatArray, delays: FloatArray, coherent: CoherentWind) -> None:
    """ValueError naming the leaf whose wind time ``t + lead_s - d_i / v`` is negative."""
    if times.size and delays.size and (times.min() + coherent.lead_s) - delays.max() < 0.0:
        worst = int(np.argmax(delays))
        need = float(delays[worst]) - coherent.lead_s
        raise ValueError(
            f"t_s: leaf {worst} meets the wind {float(delays[worst]):g} s after the origin, "
            f"more than lead_s ({coherent.lead_s:g} s): ask for times >= {need:g} s or "
            f"raise CoherentWind.lead_s"
        )


@dataclass(frozen=True)
class _OwnPlan:
    """How one channel's own twin is read for a plant's leaves, kept between frames.

    `offsets_s` are the offsets a frame reads, in rising order so that it reads the twin's
    segments in memory order: every grid step from the plant's least to its greatest own
    offset when there are fewer of those than reads (many leaves: each step is read once,
    however many leaves share it), otherwise every leaf's two offsets
    (:func:`own_offsets_s`) sorted. `first` and `second` say where each leaf's two reads
    are among them. Either way each leaf's read is bitwise what an unsorted read at its own
    offset gives (the same float offset, the same operations).
    """

    offsets_s: FloatArray
    first: NDArray[np.intp]
    second: NDArray[np.intp]


#: Own-read plans of the plants posed lately: (seeds, {(index, period): plan}), newest last.
_OWN_PLANS: list[tuple[NDArray[np.int64], dict[tuple[int, float], _OwnPlan]]] = []
#: Plants (seed arrays) whose plans are kept.
_OWN_PLAN_PLANTS = 4


def _own_plan(seeds: NDArray[np.int64], index: int, period_s: float) -> _OwnPlan:
    """The (cached) :class:`_OwnPlan` of `seeds` for channel `index` of period `period_s`."""
    plans = None
    for held_seeds, held in _OWN_PLANS:
        if held_seeds.shape == seeds.shape and np.array_equal(held_seeds, seeds):
            plans = held
            break
    if plans is None:
        plans = {}
        _OWN_PLANS.append((seeds.copy(), plans))
        del _OWN_PLANS[:-_OWN_PLAN_PLANTS]
    plan = plans.get((index, period_s))
    if plan is None:
        steps = _own_steps(seeds, index).reshape(-1)
        dense = _dense_grid(steps)
        if dense is not None:
            grid, rank = dense
            offsets = _own_offsets_of(grid, period_s)
        else:
            order = np.argsort(steps, kind="stable")
            rank = np.empty_like(order)
            rank[order] = np.arange(order.size)
            offsets = _own_offsets_of(steps[order], period_s)
        pairs = rank.reshape(-1, _OWN_READS)
        plan = _OwnPlan(offsets, pairs[:, 0].copy(), pairs[:, 1].copy())
        plans[(index, period_s)] = plan
    return plan


def _looped_reads(
    twin: NoiseChannel, times: FloatArray, offsets_s: FloatArray, loop_s: float
) -> FloatArray:
    """``loop_gaussian`` of `twin` shifted by each offset, at each time: shape (T, K).

    Column k is ``loop_gaussian(twin_k, times, loop_s)`` for the twin read from
    ``offsets_s[k]`` on (``G_k(t) = G(offsets_s[k] + t)``): the blend of
    :mod:`leafstudio.motion.loop` of ``G(o + u + T)`` and ``G(o + u)``, ``u = t mod T``, with the
    same weights and the same rho(T) (a shift changes neither), so periodic in `loop_s` with
    unit variance.
    """
    u = np.mod(times, loop_s)
    s = u / loop_s
    reads = u[:, None] + offsets_s[None, :]
    blend: FloatArray = twin.gaussian(reads + loop_s)
    blend *= np.cos(0.5 * np.pi * s)[:, None]
    now = twin.gaussian(reads)
    now *= np.sin(0.5 * np.pi * s)[:, None]
    blend += now
    rho = lag_correlation(twin, loop_s)
    if rho != 0.0:
        blend /= np.sqrt(1.0 + rho * np.sin(np.pi * s))[:, None]
    return blend


def _own_gaussian(
    channel: NoiseChannel,
    index: int,
    times: FloatArray,
    seeds: NDArray[np.int64],
    loop_s: float | None = None,
) -> FloatArray:
    """Every leaf's own G: its two reads of the own twin, summed and scaled (T, M).

    With `loop_s` each read is the twin looped at its offset (:func:`_looped_reads`).
    """
    plan = _own_plan(seeds, index, channel.period_s)
    twin = _own_twin(channel, index)
    if loop_s is None:
        reads = twin.gaussian(times[:, None] + plan.offsets_s[None, :])
    else:
        reads = _looped_reads(twin, times, plan.offsets_s, loop_s)
    g: FloatArray = reads[:, plan.first]
    g += reads[:, plan.second]
    g /= math.sqrt(_OWN_READS)  # independent reads: unit variance
    return g


def _mixed_noise(
    channel: NoiseChannel,
    index: int,
    tau: FloatArray,
    times: FloatArray,
    seeds: NDArray[np.int64],
    own_share: float,
    loop_s: float | None = None,
    spread: NDArray[np.intp] | None = None,
) -> FloatArray:
    """One channel's N for every leaf: shared at its wind time, own at its offset (T, M).

    `tau` holds the wind times, one column per leaf, or with `spread` one per distinct
    delay, leaf i reading column ``spread[i]``. With `loop_s`, both read looped (module
    notes, Loops); `tau` is then already wrapped.
    """

    def shared_gaussian() -> FloatArray:
        g = channel.gaussian(tau) if loop_s is None else loop_gaussian(channel, tau, loop_s)
        return g if spread is None else g[:, spread]

    if own_share == 0.0:
        g = shared_gaussian()  # exactly the shared channel: no own noise drawn
    else:
        g = _own_gaussian(channel, index, times, seeds, loop_s)
        if own_share < 1.0:
            g *= own_share
            shared = shared_gaussian()
            shared *= math.sqrt(1.0 - own_share * own_share)
            g += shared
    denominator = g * g
    denominator += SQUASH * SQUASH
    np.sqrt(denominator, out=denominator)
    noise: FloatArray = np.divide(g, denominator, out=denominator)
    return noise


def plant_poses(
    params: MotionParams,
    attach_cm: ArrayLike,
    seeds: ArrayLike,
    t_s: ArrayLike,
    coherent: CoherentWind | None = None,
    *,
    frames: ArrayLike | None = None,
    loop_s: float | None = None,
) -> LeafPose:
    """Every leaf's eq. (9)-(13) pose in one coherent wind, at every time (module docstring).

    Parameters
    ----------
    params : MotionParams
        W, D, a and the three channels (the shared wind's), and ``params.wind``: its
        direction (``azimuth_rad``, horizontal in plant coordinates), mean speed and gusts.
    attach_cm : array_like, shape (M, 3)
        Each leaf's petiole base in plant centimetres (``LeafPlacements.attach_cm``).
    seeds : array_like of int, shape (M,)
        Each leaf's seed (0 <= seed < 2**63), which picks its own noise.
    t_s : array_like, shape (T,)
        Times in seconds, >= 0.
    coherent : CoherentWind, optional
        The front speed, the own share and the lead (``CoherentWind()`` if omitted).
    frames : array_like, shape (M, 3, 3), keyword-only, optional
        The leaves' frames in the plant (``LeafPlacements.frames``). With them, each leaf
        leans along the wind's direction as seen in its own frame: swing ``delta w_x`` and
        flap ``-delta w_y``, ``(w_x, w_y, w_z) = frames_i^T w``, so wind along a petiole
        leans it nowhere. Without them every leaf leans as a lone leaf does in
        :func:`~leafstudio.motion.wind_pose` (psi read in the leaf's own X-Y plane); identity
        frames give the same.
    loop_s : float, keyword-only, optional
        Loop every leaf's motion with this period T in seconds (0.1-3600, module notes,
        Loops): ``pose(t + T) == pose(t)`` for every leaf (up to rounding), and no wind time
        is too early. None (default): the endless wind, bit for bit as without the argument.

    Returns
    -------
    LeafPose
        Arrays of shape (T, M) (transforms (T, M, 4, 4)), time first: the angles and shifts
        of eq. (9)-(13) and the channel values N that made them.

    Raises
    ------
    ValueError
        Naming the argument: a wrong shape, a non-finite value, a negative time or seed, a
        `loop_s` out of range, or (without a loop) a leaf so far downwind that its wind time
        ``t + lead_s - d / v`` is negative.

    Examples
    --------
    >>> attach = np.array([[0.0, 0.0, 10.0], [50.0, 0.0, 10.0]])
    >>> pose = plant_poses(MotionParams(), attach, np.array([1, 2]), np.arange(3) / 30)
    >>> pose.angle_x_rad.shape, pose.transform.shape
    ((3, 2), (3, 2, 4, 4))
    """
    coherent = CoherentWind() if coherent is None else coherent
    if not isinstance(params, MotionParams):
        raise ValueError(f"params: must be a MotionParams, got {params!r}")
    if not isinstance(coherent, CoherentWind):
        raise ValueError(f"coherent: must be a CoherentWind, got {coherent!r}")
    attach = _checked_array(attach_cm, "attach_cm", (-1, 3))
    m = attach.shape[0]
    seed_array = _checked_seeds(seeds, m)
    times = _checked_times(t_s)
    frame_array = None if frames is None else _checked_array(frames, "frames", (m, 3, 3))
    loop = None if loop_s is None else check_loop(loop_s)
    steps = _delay_steps(params.wind, attach, coherent)
    if loop is None:
        _check_reach(times, _delays_of(steps), coherent)
    # Leaves at one delay read one wind time: read each distinct delay once, then spread.
    dense = _dense_grid(steps)
    spread = None if dense is None else dense[1]
    tau = _wind_times(times, _delays_of(steps if dense is None else dense[0]), coherent, loop)
    s = coherent.own_share
    channels = (params.channel_x, params.channel_y, params.channel_roll)
    nx, ny, nr = (
        _mixed_noise(channel, i, tau, times, seed_array, s, loop, spread)
        for i, channel in enumerate(channels)
    )
    # Without gusts the response is the same at every wind time: compute it once, broadcast.
    response = wind_response(params.wind, tau if params.wind.gusts else tau[:1, :1], loop_s=loop)
    a, lean = response.scale, response.lean_rad
    if params.wind.gusts and spread is not None:
        a, lean = a[:, spread], lean[:, spread]
    psi = params.wind.azimuth_rad
    if frame_array is None:
        lean_x, lean_y = lean * math.cos(psi), lean * -math.sin(psi)
    else:  # the wind (cos psi, sin psi, 0) in each leaf's frame: F^T w
        seen_x = frame_array[:, 0, 0] * math.cos(psi) + frame_array[:, 1, 0] * math.sin(psi)
        seen_y = frame_array[:, 0, 1] * math.cos(psi) + frame_array[:, 1, 1] * math.sin(psi)
        lean_x = lean * seen_x[None, :]
        lean_y = -lean * seen_y[None, :]
    return scaled_pose(params, (nx, ny, nr), a, lean_x, lean_y)
