"""Seamless loops: a noise channel made periodic in a clip length T, its statistics kept.

A clip of ``T`` seconds loops when the frame after the last (``t = T``) equals the first
(``t = 0``). :func:`loop_gaussian` builds, from a channel's endless Gaussian core G (unit
variance, :meth:`~leafstudio.noise.NoiseChannel.gaussian`), the periodic signal

::

    s = (t mod T) / T
    G_T(t) = (cos(pi s / 2) G(t mod T + T) + sin(pi s / 2) G(t mod T)) / sqrt(1 + rho(T) sin(pi s))

At ``s = 0`` it reads ``G(T)``, and as ``s -> 1`` it tends to ``G(T)`` again, so ``G_T`` is
continuous and periodic. It is the channel's own cross-fade (``docs/noise.md``, step 3) over
one clip instead of one period: the squared weights sum to one, so the variance is one
wherever the two blended stretches, ``T`` apart, are independent (``rho(T) = 0``: always
when ``T >= 2`` periods, since two samples that far apart read disjoint segments); for a
shorter clip the measured correlation ``rho(T)`` (:func:`lag_correlation`) is divided out.
Between frames the blend moves its weights by at most ``pi dt / (2 T)``, far slower than the
signal, so the increments, hence H, are the channel's (``docs/motion-beyond.md`` gives the
measured figures). The bounded signal is squashed as the channel squashes
(``N = G / sqrt(K**2 + G**2)``, :func:`loop_sample`).

Every motion signal of LeafStudio is built from channels and gusts, so sampling each through
:func:`sample_channel` with the same `loop_s` (and gusts wrapped modulo T,
:mod:`leafstudio.motion.wind`) loops the whole animation: the pose, every deformation mode
and the wind.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_positive
from leafstudio.noise import NoiseChannel
from leafstudio.noise.channel import SQUASH

__all__ = [
    "MAX_LOOP_S",
    "MIN_LOOP_S",
    "check_loop",
    "lag_correlation",
    "loop_frame_times",
    "loop_gaussian",
    "loop_sample",
    "sample_channel",
    "wrap_times",
]

FloatArray = NDArray[np.float64]

#: Shortest clip accepted, in seconds.
MIN_LOOP_S = 0.1
#: Longest clip accepted, in seconds (an hour, as a channel's phase).
MAX_LOOP_S = 3600.0
#: Segments of the fixed-seed reference channel that measure rho(T) (lag_correlation).
_CORRELATION_PERIODS = 512
#: Samples per period of that reference channel.
_CORRELATION_RATE = 16


def check_loop(loop_s: float) -> float:
    """`loop_s` as a float in [MIN_LOOP_S, MAX_LOOP_S], or ValueError naming ``loop_s``."""
    value = check_positive(loop_s, "loop_s")
    if not MIN_LOOP_S <= value <= MAX_LOOP_S:
        raise ValueError(f"loop_s: must be in [{MIN_LOOP_S:g}, {MAX_LOOP_S:g}], got {value!r}")
    return value


def wrap_times(t: ArrayLike, loop_s: float) -> FloatArray:
    """Times folded into one clip, ``t mod loop_s`` in [0, loop_s) (t >= 0, finite)."""
    times = np.asarray(t, dtype=np.float64)
    if not np.all(np.isfinite(times)):
        raise ValueError("t: must be finite")
    if times.size and times.min() < 0.0:
        raise ValueError(f"t: must be >= 0, got {times.min()!r}")
    return np.asarray(np.mod(times, check_loop(loop_s)), dtype=np.float64)


def loop_frame_times(loop_s: float, fps: float) -> FloatArray:
    """The frame times ``i / fps`` of a looping clip, ``i = 0 .. n - 1`` with ``n = T fps``.

    The frame after the last is at ``t = n / fps = T``: the first frame again. `loop_s`
    times `fps` must be a whole number of frames (to 1e-9), so the loop closes on a frame.
    """
    loop = check_loop(loop_s)
    rate = check_positive(fps, "fps")
    frames = loop * rate
    n = round(frames)
    if n < 1 or abs(frames - n) > 1e-9 * max(1.0, frames):
        raise ValueError(
            f"loop_s * fps: must be a whole number of frames, got {loop:g} * {rate:g} = {frames:g}"
        )
    return np.arange(n, dtype=np.float64) / rate


@lru_cache(maxsize=256)
def _lag_correlation(method: str, hurst: float, lag_periods: float) -> float:
    """Correlation of G(t) and G(t + lag) for lag < 2 periods, measured on a reference channel.

    The channel's correlation at a lag depends on the lag in periods, H and the method (not
    the seed or the period's length, up to the grid), so it is measured once on a channel of
    period 1 s and a fixed seed, at :data:`_CORRELATION_RATE` samples per period over
    :data:`_CORRELATION_PERIODS` periods (standard error about 0.03).
    """
    reference = NoiseChannel(hurst, 1.0, 0.0, 2**40 + 7, method)  # type: ignore[arg-type]
    t = np.arange(_CORRELATION_PERIODS * _CORRELATION_RATE) / _CORRELATION_RATE
    a = reference.gaussian(t)
    b = reference.gaussian(t + lag_periods)
    return float(np.clip(np.mean(a * b) / math.sqrt(np.mean(a * a) * np.mean(b * b)), -0.9, 0.9))


def lag_correlation(channel: NoiseChannel, lag_s: float) -> float:
    """rho: the correlation of the channel's G(t) and G(t + `lag_s`), averaged over t.

    Exactly 0 from two periods on (the two samples read disjoint, independent segments);
    below, measured on a fixed-seed reference channel of the same H and method (cached).
    """
    lag = float(lag_s)
    periods = lag / channel.period_s
    if periods >= 2.0:
        return 0.0
    return _lag_correlation(channel.method, channel.hurst, round(periods, 6))


def loop_gaussian(channel: NoiseChannel, t: ArrayLike, loop_s: float) -> FloatArray:
    """The channel's Gaussian core made periodic in `loop_s` (module docstring), at times `t`.

    Parameters
    ----------
    channel : NoiseChannel
        The endless channel to loop (its H, period, phase, seed and method are kept).
    t : array_like of float
        Times in seconds, >= 0, any shape; any t, read modulo `loop_s`.
    loop_s : float
        The clip's length T in seconds (0.1-3600).

    Returns
    -------
    ndarray
        Of the shape of `t`: ``G_T(t)``, with ``G_T(t + T) = G_T(t)`` and unit variance.
    """
    loop = check_loop(loop_s)
    u = wrap_times(t, loop)
    s = u / loop
    rho = lag_correlation(channel, loop)
    later = channel.gaussian(u + loop)
    now = channel.gaussian(u)
    blend = np.cos(0.5 * np.pi * s) * later + np.sin(0.5 * np.pi * s) * now
    if rho != 0.0:
        blend = blend / np.sqrt(1.0 + rho * np.sin(np.pi * s))
    return np.asarray(blend, dtype=np.float64)


def loop_sample(channel: NoiseChannel, t: ArrayLike, loop_s: float) -> FloatArray:
    """The looped channel N_T(t) in (-1, 1): :func:`loop_gaussian` squashed as the channel is."""
    g = loop_gaussian(channel, t, loop_s)
    return np.asarray(g / np.sqrt(SQUASH * SQUASH + g * g), dtype=np.float64)


def sample_channel(channel: NoiseChannel, t: ArrayLike, loop_s: float | None = None) -> FloatArray:
    """N(t) of `channel`: endless (``loop_s=None``, :meth:`NoiseChannel.sample`) or looped.

    The one place the motion signals sample their channels, so one `loop_s` loops them all.
    With ``loop_s=None`` the result is the channel's own ``sample(t)``, bit for bit.
    """
    if loop_s is None:
        return np.asarray(channel.sample(np.asarray(t, dtype=np.float64)), dtype=np.float64)
    return loop_sample(channel, t, loop_s)
