"""MotionParams as plain data (JSON-ready dicts) and back, every value checked on the way in.

This is the one description of the motion parameters' plain-data form. It serves the leaf
model file's ``"motion"`` object (``docs/leaf-model.md``), the GUI's wind presets and
:meth:`MotionParams.as_dict`. The form is::

    {"max_angle_x_rad": float, "max_angle_y_rad": float, "max_roll_rad": float,
     "max_shift_x_cm": float, "max_shift_y_cm": float, "helix_coupling": float,
     "x": CHANNEL, "y": CHANNEL, "roll": CHANNEL}

    CHANNEL = {"hurst": float, "period_s": float, "phase_s": float, "seed": int,
               "method": "rmd" | "exact" | "spectral"}

in that key order. With ``channel_keys="field"`` the channels are keyed by their MotionParams
field names instead (``channel_x``, ``channel_y``, ``channel_roll``): the form of
:meth:`MotionParams.as_dict` and of the presets every LeafStudio version has saved.

Reading is strict: a missing or unknown key, a wrong type (booleans are not numbers), NaN,
infinity or a value out of range raises :class:`MotionDictError`, whose message names the
path of the field, e.g. ``motion.x.hurst: must be in (0, 1), got 1.5``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from leafstudio._checks import brief_integer as _digits
from leafstudio._checks import json_path as _join
from leafstudio._checks import value_kind as _kind
from leafstudio.motion.params import MotionParams
from leafstudio.noise import METHODS, NoiseChannel

__all__ = [
    "AMPLITUDE_FIELDS",
    "CHANNELS",
    "CHANNEL_SETTINGS",
    "ChannelKeys",
    "MotionDictError",
    "motion_from_dict",
    "motion_to_dict",
]

#: How the three channels are keyed: ``"short"`` (x, y, roll: the leaf model file) or
#: ``"field"`` (channel_x, channel_y, channel_roll: as_dict and the GUI presets).
ChannelKeys = Literal["short", "field"]

#: The MotionParams fields that are plain numbers, in the order they are written.
AMPLITUDE_FIELDS: tuple[str, ...] = (
    "max_angle_x_rad",
    "max_angle_y_rad",
    "max_roll_rad",
    "max_shift_x_cm",
    "max_shift_y_cm",
    "helix_coupling",
)

#: The three noise channels: (short key, MotionParams field), in the order they are written.
CHANNELS: tuple[tuple[str, str], ...] = (
    ("x", "channel_x"),
    ("y", "channel_y"),
    ("roll", "channel_roll"),
)

#: A channel's five settings (NoiseChannel fields), in the order they are written.
CHANNEL_SETTINGS: tuple[str, ...] = ("hurst", "period_s", "phase_s", "seed", "method")

#: Largest seed a channel accepts (NoiseChannel: 0 <= seed < 2**63).
_MAX_SEED = 2**63 - 1


class MotionDictError(ValueError):
    """Plain data that is not a valid MotionParams; the message is ``"<where>: <reason>"``.

    Parameters
    ----------
    where : str
        The path of the offending field, e.g. ``"motion.x.hurst"`` (may be empty).
    reason : str
        What is wrong with it, e.g. ``"must be in (0, 1), got 1.5"``.
    """

    def __init__(self, where: str, reason: str) -> None:
        super().__init__(f"{where}: {reason}" if where else reason)
        self.where = where
        self.reason = reason

    def __reduce__(self) -> tuple[type[MotionDictError], tuple[str, str]]:
        return type(self), (self.where, self.reason)


def motion_to_dict(params: MotionParams, *, channel_keys: ChannelKeys = "short") -> dict[str, Any]:
    """The plain-data form of `params` (JSON-ready: floats, ints and strings only).

    Parameters
    ----------
    params : MotionParams
        The parameters.
    channel_keys : {"short", "field"}, keyword-only
        Key the channels ``x``, ``y``, ``roll`` (the leaf model file) or by their field names
        ``channel_x``, ``channel_y``, ``channel_roll`` (presets, :meth:`MotionParams.as_dict`).

    Returns
    -------
    dict
        The six amplitudes, then the three channels of five settings each, in the module
        docstring's fixed key order (so a serialised form is byte-stable).
    """
    out: dict[str, Any] = {name: getattr(params, name) for name in AMPLITUDE_FIELDS}
    for key, field_name in _channel_keys(channel_keys):
        channel = getattr(params, field_name)
        out[key] = {setting: getattr(channel, setting) for setting in CHANNEL_SETTINGS}
    return out


def motion_from_dict(
    data: Any, where: str = "motion", *, channel_keys: ChannelKeys = "short"
) -> MotionParams:
    """The MotionParams that :func:`motion_to_dict` wrote as `data`, checking every value.

    Parameters
    ----------
    data : Any
        Parsed JSON: a dict in the module docstring's form.
    where : str
        The path of `data` itself, prefixed to every error's field path (``"motion"`` gives
        ``motion.x.hurst``; ``""`` gives ``x.hurst``).
    channel_keys : {"short", "field"}, keyword-only
        How the channels are keyed, as for :func:`motion_to_dict`.

    Returns
    -------
    MotionParams

    Raises
    ------
    MotionDictError
        For the first problem found, naming its path: not an object, a missing or unknown key,
        a value of the wrong type (a boolean is not a number), NaN, infinity, or a value out of
        the range MotionParams and NoiseChannel accept (periods and phases as
        ``motion.x: period_s: must be in [0.1, 3600], got ...``).
    """
    keys = _channel_keys(channel_keys)
    m = _object(data, where, (*AMPLITUDE_FIELDS, *(key for key, _ in keys)))
    values: dict[str, Any] = {name: _real(m[name], _join(where, name)) for name in AMPLITUDE_FIELDS}
    for key, field_name in keys:
        values[field_name] = _channel(m[key], _join(where, key))
    try:
        return MotionParams(**values)
    except ValueError as error:
        field, _, rest = str(error).partition(":")
        raise MotionDictError(_join(where, field), (rest or field).strip()) from error


def _channel_keys(style: ChannelKeys) -> tuple[tuple[str, str], ...]:
    """(key, MotionParams field) of each channel for the key `style`."""
    if style == "short":
        return CHANNELS
    if style == "field":
        return tuple((field_name, field_name) for _, field_name in CHANNELS)
    raise ValueError(f'channel_keys: must be "short" or "field", got {style!r}')


def _channel(value: Any, where: str) -> NoiseChannel:
    """One channel's object at `where`, checked setting by setting, as a NoiseChannel."""
    c = _object(value, where, CHANNEL_SETTINGS)
    method = c["method"]
    if method not in METHODS:
        raise MotionDictError(
            f"{where}.method", f"must be one of {', '.join(METHODS)}, got {_kind(method)}"
        )
    hurst = _real(c["hurst"], f"{where}.hurst")
    if not 0.0 < hurst < 1.0:
        raise MotionDictError(f"{where}.hurst", f"must be in (0, 1), got {c['hurst']!r}")
    period_s = _real(c["period_s"], f"{where}.period_s", minimum=0.0, exclusive_minimum=True)
    phase_s = _real(c["phase_s"], f"{where}.phase_s", minimum=0.0)
    seed = _integer(c["seed"], f"{where}.seed", minimum=0, maximum=_MAX_SEED)
    try:
        return NoiseChannel(hurst, period_s, phase_s, seed, method)
    except ValueError as error:  # the channel's own bounds, e.g. period 0.1-3600 s
        raise MotionDictError(where, str(error)) from error


def _object(value: Any, where: str, required: tuple[str, ...]) -> dict[str, Any]:
    """`value` as a dict holding exactly the keys `required`."""
    if not isinstance(value, dict):
        raise MotionDictError(where, f"must be an object, got {_kind(value)}")
    for key in required:
        if key not in value:
            raise MotionDictError(_join(where, key), "missing")
    for key in value:
        if key not in required:
            raise MotionDictError(_join(where, key), "unknown key (see docs/leaf-model.md)")
    return value


def _real(
    value: Any, where: str, *, minimum: float | None = None, exclusive_minimum: bool = False
) -> float:
    """`value` as a finite float (ints accepted, booleans not), at least `minimum`."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MotionDictError(where, f"must be a number, got {_kind(value)}")
    try:
        result = float(value)
    except OverflowError:  # an integer of hundreds of digits
        raise MotionDictError(where, f"must be finite, got {_digits(int(value))}") from None
    if not math.isfinite(result):
        raise MotionDictError(where, f"must be finite, got {value!r}")
    if minimum is not None and (result < minimum or (exclusive_minimum and result == minimum)):
        relation = ">" if exclusive_minimum else ">="
        raise MotionDictError(where, f"must be {relation} {minimum:g}, got {value!r}")
    return result


def _integer(value: Any, where: str, *, minimum: int, maximum: int) -> int:
    """`value` as an int in [`minimum`, `maximum`] (booleans and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise MotionDictError(where, f"must be an integer, got {_kind(value)}")
    if not minimum <= value <= maximum:
        raise MotionDictError(where, f"must be >= {minimum} and <= {maximum}, got {_digits(value)}")
    return value
