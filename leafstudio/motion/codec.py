"""MotionParams as plain data (JSON-ready dicts) and back, every value checked on the way in.

This is the one description of the motion parameters' plain-data form. It serves the leaf
model file's ``"motion"`` object (``docs/leaf-model.md``), the GUI's wind presets and
:meth:`MotionParams.as_dict`. The form is::

    {"max_angle_x_rad": float, "max_angle_y_rad": float, "max_roll_rad": float,
     "max_shift_x_cm": float, "max_shift_y_cm": float, "helix_coupling": float,
     "x": CHANNEL, "y": CHANNEL, "roll": CHANNEL,
     "deform": DEFORM, "wind": WIND}

    CHANNEL = {"hurst": float, "period_s": float, "phase_s": float, "seed": int,
               "method": "rmd" | "exact" | "spectral"}

in that key order; DEFORM is :func:`~leafstudio.motion.deform_params.deform_to_dict`'s form
and WIND :func:`~leafstudio.motion.wind.wind_to_dict`'s (``docs/leaf-model.md`` lists
both). With ``channel_keys="field"`` the three paper channels are keyed by their MotionParams
field names instead (``channel_x``, ``channel_y``, ``channel_roll``): the form of
:meth:`MotionParams.as_dict` and of the GUI presets. Forms written before the living blade
(leaf model format 1-3, presets of LeafStudio 0.1) lack ``deform`` and ``wind``: `living`
says how :func:`motion_from_dict` treats them.

Reading is strict: a missing or unknown key, a wrong type (booleans are not numbers), NaN,
infinity or a value out of range raises :class:`MotionDictError`, whose message names the
path of the field, e.g. ``motion.x.hurst: must be in (0, 1), got 1.5`` or
``motion.deform.bend_rad: must be in [0, 0.785398], got 2.0``.
"""

from __future__ import annotations

from typing import Any, Literal

from leafstudio._checks import json_path as _join
from leafstudio.motion.channel_dict import (
    CHANNEL_SETTINGS,
    MotionDictError,
    channel_from_dict,
    channel_to_dict,
)
from leafstudio.motion.channel_dict import read_object as _object
from leafstudio.motion.channel_dict import read_real as _real
from leafstudio.motion.deform_params import DeformParams, deform_from_dict, deform_to_dict
from leafstudio.motion.params import MotionParams
from leafstudio.motion.wind import WindParams, wind_from_dict, wind_to_dict

__all__ = [
    "AMPLITUDE_FIELDS",
    "CHANNELS",
    "CHANNEL_SETTINGS",
    "LIVING_KEYS",
    "ChannelKeys",
    "Living",
    "MotionDictError",
    "motion_from_dict",
    "motion_to_dict",
]

#: How the three channels are keyed: ``"short"`` (x, y, roll: the leaf model file) or
#: ``"field"`` (channel_x, channel_y, channel_roll: as_dict and the GUI presets).
ChannelKeys = Literal["short", "field"]

#: How :func:`motion_from_dict` treats the ``deform`` and ``wind`` keys: ``"required"``
#: (leaf model format 4), ``"rigid"`` (formats 1-3: the keys are unknown, and the motion is
#: today's rigid leaf in the reference wind, ``DeformParams.rigid()`` and ``WindParams()``) or
#: ``"optional"`` (presets: both or neither; neither gives the defaults ``DeformParams()``
#: and ``WindParams()``).
Living = Literal["required", "rigid", "optional"]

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

#: The keys of the blade's deformation and of the wind, written after the channels.
LIVING_KEYS: tuple[str, ...] = ("deform", "wind")


def motion_to_dict(params: MotionParams, *, channel_keys: ChannelKeys = "short") -> dict[str, Any]:
    """The plain-data form of `params` (JSON-ready: floats, ints, booleans and strings only).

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
        The six amplitudes, the three channels of five settings each, then ``deform`` and
        ``wind``, in the module docstring's fixed key order (so a serialised form is
        byte-stable).
    """
    out: dict[str, Any] = {name: getattr(params, name) for name in AMPLITUDE_FIELDS}
    for key, field_name in _channel_keys(channel_keys):
        out[key] = channel_to_dict(getattr(params, field_name))
    out["deform"] = deform_to_dict(params.deform)
    out["wind"] = wind_to_dict(params.wind)
    return out


def motion_from_dict(
    data: Any,
    where: str = "motion",
    *,
    channel_keys: ChannelKeys = "short",
    living: Living = "required",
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
    living : {"required", "rigid", "optional"}, keyword-only
        How the ``deform`` and ``wind`` keys are read (:data:`Living`).

    Returns
    -------
    MotionParams

    Raises
    ------
    MotionDictError
        For the first problem found, naming its path: not an object, a missing or unknown key,
        a value of the wrong type (a boolean is not a number), NaN, infinity, or a value out of
        the range MotionParams, NoiseChannel, DeformParams and WindParams accept (periods and
        phases as ``motion.x: period_s: must be in [0.1, 3600], got ...``).
    """
    keys = _channel_keys(channel_keys)
    required = (*AMPLITUDE_FIELDS, *(key for key, _ in keys))
    if living == "required" or (
        living == "optional" and isinstance(data, dict) and any(key in data for key in LIVING_KEYS)
    ):
        required = (*required, *LIVING_KEYS)
    elif living not in ("rigid", "optional"):
        raise ValueError(f'living: must be "required", "rigid" or "optional", got {living!r}')
    m = _object(data, where, required)
    values: dict[str, Any] = {name: _real(m[name], _join(where, name)) for name in AMPLITUDE_FIELDS}
    for key, field_name in keys:
        values[field_name] = channel_from_dict(m[key], _join(where, key))
    if "deform" in required:
        values["deform"] = deform_from_dict(m["deform"], _join(where, "deform"))
        values["wind"] = wind_from_dict(m["wind"], _join(where, "wind"))
    elif living == "rigid":
        values["deform"] = DeformParams.rigid()
        values["wind"] = WindParams()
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
