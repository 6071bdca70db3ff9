"""The strict plain-data reader shared by the motion codecs: errors, channels, numbers.

:class:`MotionDictError` is the one error of every motion plain-data form (the leaf's
MotionParams, the blade's DeformParams, the wind's WindParams): its message is
``"<path>: <reason>"``. :func:`channel_from_dict` reads one noise channel's object::

    {"hurst": float, "period_s": float, "phase_s": float, "seed": int,
     "method": "rmd" | "exact" | "spectral"}

(:data:`CHANNEL_SETTINGS`, in that key order; :func:`channel_to_dict` writes it), and
:func:`read_object`, :func:`read_real`, :func:`read_integer` check one value each. A missing
or unknown key, a wrong type (a boolean is not a number), NaN, infinity or a value out of
range raises MotionDictError naming the field's path. This module imports no other motion
module, so each codec can use it without an import cycle.
"""

from __future__ import annotations

import math
from typing import Any

from leafstudio._checks import brief_integer as _digits
from leafstudio._checks import json_path as _join
from leafstudio._checks import value_kind as _kind
from leafstudio.noise import METHODS, NoiseChannel

__all__ = [
    "CHANNEL_SETTINGS",
    "MAX_SEED",
    "MotionDictError",
    "channel_from_dict",
    "channel_to_dict",
    "read_integer",
    "read_object",
    "read_real",
]

#: A channel's five settings (NoiseChannel fields), in the order they are written.
CHANNEL_SETTINGS: tuple[str, ...] = ("hurst", "period_s", "phase_s", "seed", "method")

#: Largest seed a channel accepts (NoiseChannel: 0 <= seed < 2**63).
MAX_SEED = 2**63 - 1


class MotionDictError(ValueError):
    """Plain data that is not valid motion parameters; the message is ``"<where>: <reason>"``.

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


def channel_to_dict(channel: NoiseChannel) -> dict[str, Any]:
    """`channel`'s five settings, JSON-ready, in :data:`CHANNEL_SETTINGS` order."""
    return {setting: getattr(channel, setting) for setting in CHANNEL_SETTINGS}


def channel_from_dict(value: Any, where: str) -> NoiseChannel:
    """The channel whose object :func:`channel_to_dict` wrote at `where`, every setting checked.

    Raises
    ------
    MotionDictError
        Naming the setting's path (``motion.x.hurst: must be in (0, 1), got 1.5``), or the
        channel's path for its own bounds (``motion.x: period_s: must be in [0.1, 3600] ...``).
    """
    c = read_object(value, where, CHANNEL_SETTINGS)
    method = c["method"]
    if method not in METHODS:
        raise MotionDictError(
            f"{where}.method", f"must be one of {', '.join(METHODS)}, got {_kind(method)}"
        )
    hurst = read_real(c["hurst"], f"{where}.hurst")
    if not 0.0 < hurst < 1.0:
        raise MotionDictError(f"{where}.hurst", f"must be in (0, 1), got {c['hurst']!r}")
    period_s = read_real(c["period_s"], f"{where}.period_s", minimum=0.0, exclusive_minimum=True)
    phase_s = read_real(c["phase_s"], f"{where}.phase_s", minimum=0.0)
    seed = read_integer(c["seed"], f"{where}.seed", minimum=0, maximum=MAX_SEED)
    try:
        return NoiseChannel(hurst, period_s, phase_s, seed, method)
    except ValueError as error:  # the channel's own bounds, e.g. period 0.1-3600 s
        raise MotionDictError(where, str(error)) from error


def read_object(value: Any, where: str, required: tuple[str, ...]) -> dict[str, Any]:
    """`value` as a dict holding exactly the keys `required` (MotionDictError otherwise)."""
    if not isinstance(value, dict):
        raise MotionDictError(where, f"must be an object, got {_kind(value)}")
    for key in required:
        if key not in value:
            raise MotionDictError(_join(where, key), "missing")
    for key in value:
        if key not in required:
            raise MotionDictError(_join(where, str(key)), "unknown key (see docs/leaf-model.md)")
    return value


def read_real(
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


def read_integer(value: Any, where: str, *, minimum: int, maximum: int) -> int:
    """`value` as an int in [`minimum`, `maximum`] (booleans and floats refused)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise MotionDictError(where, f"must be an integer, got {_kind(value)}")
    if not minimum <= value <= maximum:
        raise MotionDictError(where, f"must be >= {minimum} and <= {maximum}, got {_digits(value)}")
    return value
