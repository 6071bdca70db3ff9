"""The blade's deformation in time: each mode's amplitude, its noise channel, its weights.

The blade bends in three modes (:mod:`leafstudio.geometry.deform` builds their per-vertex
fields); each mode's size at time t is its amplitude times its own channel's N(t):

- midrib bend, ``theta(t) = bend_rad N_b(t)``: the tip's angle to its rest plane (+ curls the
  tip towards +Y, the scanned face; - droops it);
- lateral fold, ``alpha(t) = fold_rad N_f(t)``: the slope angle of the blade's edge across
  the midrib, both halves alike (+ cups the blade towards +Y);
- edge flutter, a ripple travelling along the blade: ``f_s(t) = flutter_cm N_r(t)`` and
  ``f_c(t) = flutter_cm N_r(t + lag)`` with ``lag = FLUTTER_LAG_PERIODS`` periods of the
  channel, the sine and cosine parts of ``A (f_s sin k u + f_c cos k u)``: as the pair turns,
  the crests move along the blade.

The deformed blade is linear in the fields: ``p(t) = p0 + sum_k w_k(t) D_k``, with the six
weights of :data:`FIELD_NAMES` (``theta, theta**2, alpha, alpha**2, f_s, f_c``): the squared
weights carry the second-order terms that keep the bend and the fold near-isometric (an arc,
not a shear). So the renderer needs six per-vertex fields and six uniforms, and glTF six morph
targets with animated weights.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_finite
from leafstudio.motion.channel_dict import MotionDictError, channel_from_dict, channel_to_dict
from leafstudio.motion.channel_dict import read_real as _read_real
from leafstudio.motion.loop import sample_channel, wrap_times
from leafstudio.motion.wind import WindParams, wind_response
from leafstudio.noise import NoiseChannel

__all__ = [
    "DEFORM_AMPLITUDES",
    "DEFORM_CHANNELS",
    "FIELD_NAMES",
    "FLUTTER_LAG_PERIODS",
    "MAX_BEND_RAD",
    "MAX_FLUTTER_CM",
    "MAX_FOLD_RAD",
    "DeformParams",
    "DeformWeights",
    "deform_from_dict",
    "deform_to_dict",
    "deform_weights",
]

FloatArray = NDArray[np.float64]

#: The fields' names, in the order of :attr:`DeformWeights.stacked`'s last axis.
FIELD_NAMES: tuple[str, ...] = ("bend", "bend2", "fold", "fold2", "flutter_sin", "flutter_cos")
#: The flutter's cosine part reads its channel this many periods later than the sine part.
FLUTTER_LAG_PERIODS = 0.25
#: Largest amplitudes accepted.
MAX_BEND_RAD = math.pi / 4.0
MAX_FOLD_RAD = math.pi / 4.0
MAX_FLUTTER_CM = 2.0
#: The amplitude fields (with their maxima), in the order they are written.
DEFORM_AMPLITUDES: tuple[tuple[str, float], ...] = (
    ("bend_rad", MAX_BEND_RAD),
    ("fold_rad", MAX_FOLD_RAD),
    ("flutter_cm", MAX_FLUTTER_CM),
)
#: The three channels: (plain-data key, field name).
DEFORM_CHANNELS: tuple[tuple[str, str], ...] = (
    ("bend", "channel_bend"),
    ("fold", "channel_fold"),
    ("flutter", "channel_flutter"),
)


def _default_bend() -> NoiseChannel:
    return NoiseChannel(hurst=0.80, period_s=3.0, phase_s=0.7, seed=11)


def _default_fold() -> NoiseChannel:
    return NoiseChannel(hurst=0.80, period_s=4.5, phase_s=1.9, seed=12)


def _default_flutter() -> NoiseChannel:
    return NoiseChannel(hurst=0.55, period_s=0.6, phase_s=0.3, seed=13)


@dataclass(frozen=True)
class DeformParams:
    """The blade's deformation modes: amplitudes, flutter wavelength, channels, on/off.

    ``DeformParams()`` is a gentle breeze's living blade: a bend of up to 0.25 rad (14
    degrees at the tip), a fold of up to 0.15 rad (9 degrees) at the edge, a flutter of up to
    0.6 mm at the edge with crests 5 cm apart, each mode driven by its own channel (the bend
    and fold slow and smooth, the flutter quick and rough). At these amplitudes no edge of the
    project's meshes stretches by more than 3 % (``docs/motion-beyond.md``).

    Parameters
    ----------
    bend_rad : float
        Midrib bend amplitude: the tip's largest angle, 0 to pi/4.
    fold_rad : float
        Lateral fold amplitude: the edge's largest slope angle across the midrib, 0 to pi/4.
    flutter_cm : float
        Edge flutter amplitude at the blade's widest point, 0-2 cm.
    flutter_wavelength_cm : float
        Distance between the ripple's crests along the blade, 0.5-100 cm.
    channel_bend, channel_fold, channel_flutter : NoiseChannel
        Each mode's noise channel.
    enabled : bool
        False: every weight is 0, the blade rigid and flat exactly as today.

    Raises
    ------
    ValueError
        Naming the field, for a wrong type, NaN, infinity or a value out of range.
    """

    bend_rad: float = 0.25
    fold_rad: float = 0.15
    flutter_cm: float = 0.06
    flutter_wavelength_cm: float = 5.0
    channel_bend: NoiseChannel = field(default_factory=_default_bend)
    channel_fold: NoiseChannel = field(default_factory=_default_fold)
    channel_flutter: NoiseChannel = field(default_factory=_default_flutter)
    enabled: bool = True

    def __post_init__(self) -> None:
        limits = (*DEFORM_AMPLITUDES, ("flutter_wavelength_cm", 100.0))
        for name, maximum in limits:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name}: must be a number, got {value!r}")
            value = check_finite(float(value), name)
            low = 0.5 if name == "flutter_wavelength_cm" else 0.0
            if not low <= value <= maximum:
                raise ValueError(f"{name}: must be in [{low:g}, {maximum:g}], got {value!r}")
            object.__setattr__(self, name, value)
        for _, name in DEFORM_CHANNELS:
            if not isinstance(getattr(self, name), NoiseChannel):
                raise ValueError(f"{name}: must be a NoiseChannel, got {getattr(self, name)!r}")
        if not isinstance(self.enabled, bool):
            raise ValueError(f"enabled: must be a boolean, got {self.enabled!r}")

    @classmethod
    def rigid(cls) -> DeformParams:
        """The paper's rigid blade: the defaults, switched off."""
        return cls(enabled=False)

    def with_changes(self, **changes: Any) -> DeformParams:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain-data form (:func:`deform_to_dict`)."""
        return deform_to_dict(self)


def deform_to_dict(params: DeformParams) -> dict[str, Any]:
    """JSON-ready form: ``enabled``, the amplitudes, ``flutter_wavelength_cm``, the channels.

    The channels are keyed ``bend``, ``fold``, ``flutter``, each the five settings of
    :data:`~leafstudio.motion.channel_dict.CHANNEL_SETTINGS` (the motion codec's channel
    form).
    """
    out: dict[str, Any] = {"enabled": params.enabled}
    for name, _ in DEFORM_AMPLITUDES:
        out[name] = getattr(params, name)
    out["flutter_wavelength_cm"] = params.flutter_wavelength_cm
    for key, name in DEFORM_CHANNELS:
        out[key] = channel_to_dict(getattr(params, name))
    return out


_DEFORM_KEYS = (
    "enabled",
    *(name for name, _ in DEFORM_AMPLITUDES),
    "flutter_wavelength_cm",
    *(key for key, _ in DEFORM_CHANNELS),
)


def deform_from_dict(data: Any, where: str = "deform") -> DeformParams:
    """The DeformParams that :func:`deform_to_dict` wrote, every value checked.

    Raises
    ------
    MotionDictError
        Naming the path of the first problem (``deform.flutter.hurst: must be in (0, 1)``).
    """
    prefix = f"{where}." if where else ""
    if not isinstance(data, dict):
        raise MotionDictError(where, f"must be an object, got {type(data).__name__}")
    for key in _DEFORM_KEYS:
        if key not in data:
            raise MotionDictError(prefix + key, "missing")
    for key in data:
        if key not in _DEFORM_KEYS:
            raise MotionDictError(prefix + str(key), "unknown key (see docs/motion-beyond.md)")
    values: dict[str, Any] = {"enabled": data["enabled"]}
    for name in (*(n for n, _ in DEFORM_AMPLITUDES), "flutter_wavelength_cm"):
        values[name] = _read_real(data[name], prefix + name)
    for key, name in DEFORM_CHANNELS:
        values[name] = channel_from_dict(data[key], prefix + key)
    try:
        return DeformParams(**values)
    except ValueError as error:
        name, _, reason = str(error).partition(":")
        raise MotionDictError(prefix + name, reason.strip()) from error


@dataclass(frozen=True)
class DeformWeights:
    """The modes' sizes at some times (arrays of the times' shape).

    Attributes
    ----------
    bend_rad : ndarray
        theta(t), the tip's bend angle.
    fold_rad : ndarray
        alpha(t), the edge's fold angle.
    flutter_sin_cm, flutter_cos_cm : ndarray
        f_s(t), f_c(t), the flutter's two parts.
    """

    bend_rad: FloatArray
    fold_rad: FloatArray
    flutter_sin_cm: FloatArray
    flutter_cos_cm: FloatArray

    @property
    def stacked(self) -> FloatArray:
        """The six field weights, shape ``times + (6,)``, in :data:`FIELD_NAMES` order."""
        theta, alpha = self.bend_rad, self.fold_rad
        return np.stack(
            [theta, theta * theta, alpha, alpha * alpha, self.flutter_sin_cm, self.flutter_cos_cm],
            axis=-1,
        )


def deform_weights(
    params: DeformParams,
    t: ArrayLike,
    *,
    wind: WindParams | None = None,
    loop_s: float | None = None,
) -> DeformWeights:
    """The modes' sizes at times `t` (seconds, >= 0, any shape).

    Parameters
    ----------
    params : DeformParams
        Amplitudes and channels; all weights are exactly 0 when ``params.enabled`` is False.
    t : array_like of float
        Times.
    wind : WindParams, keyword-only, optional
        Scale every amplitude by the wind's ``deform_scale`` (1 in the reference wind).
    loop_s : float, keyword-only, optional
        Loop the channels (and the wind's gusts) with this period.
    """
    times = np.asarray(t, dtype=np.float64)
    if loop_s is not None:
        times = wrap_times(times, loop_s)  # t = T reads exactly as t = 0, lag included
    if not params.enabled:
        zero = np.zeros(times.shape)
        return DeformWeights(zero, zero.copy(), zero.copy(), zero.copy())
    scale: FloatArray | float = 1.0
    if wind is not None:
        scale = wind_response(wind, times, loop_s=loop_s).deform_scale
    lag = FLUTTER_LAG_PERIODS * params.channel_flutter.period_s
    return DeformWeights(
        bend_rad=params.bend_rad * sample_channel(params.channel_bend, times, loop_s) * scale,
        fold_rad=params.fold_rad * sample_channel(params.channel_fold, times, loop_s) * scale,
        flutter_sin_cm=params.flutter_cm
        * sample_channel(params.channel_flutter, times, loop_s)
        * scale,
        flutter_cos_cm=params.flutter_cm
        * sample_channel(params.channel_flutter, times + lag, loop_s)
        * scale,
    )
