"""Wind presets: built-in (calm, breeze, gusty, storm) and the user's own, kept in QSettings.

A user preset is stored as the JSON text of ``motion_to_dict(params, channel_keys="field")``
(:mod:`leafstudio.motion.codec`): the form :meth:`MotionParams.as_dict` has always given, so
presets saved by earlier versions load, and these load in them.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from PySide6.QtCore import QSettings

from leafstudio.motion import MotionParams, motion_from_dict, motion_to_dict
from leafstudio.noise import NoiseChannel

__all__ = [
    "BUILTIN_PRESETS",
    "delete_user_preset",
    "params_from_dict",
    "params_to_dict",
    "save_user_preset",
    "user_presets",
]

_SETTINGS_GROUP = "presets"


def _preset(strength: float, hurst_shift: float, tempo: float) -> MotionParams:
    """The default breeze with amplitudes x `strength`, H + `hurst_shift`, periods / `tempo`."""
    base = MotionParams()
    changes: dict[str, Any] = {
        "max_angle_x_rad": min(math.pi / 2, base.max_angle_x_rad * strength),
        "max_angle_y_rad": min(math.pi / 2, base.max_angle_y_rad * strength),
        "max_roll_rad": min(math.pi / 2, base.max_roll_rad * strength),
        "max_shift_x_cm": base.max_shift_x_cm * strength,
        "max_shift_y_cm": base.max_shift_y_cm * strength,
    }
    for name in ("channel_x", "channel_y", "channel_roll"):
        channel: NoiseChannel = getattr(base, name)
        changes[name] = dataclasses.replace(
            channel,
            hurst=min(0.95, max(0.05, channel.hurst + hurst_shift)),
            period_s=channel.period_s / tempo,
        )
    return base.with_changes(**changes)


#: The built-in presets, by name: larger amplitudes, rougher (smaller H) and faster winds.
BUILTIN_PRESETS: dict[str, MotionParams] = {
    "calm": _preset(0.35, 0.1, 0.7),
    "breeze": MotionParams(),
    "gusty": _preset(2.0, -0.2, 1.5),
    "storm": _preset(4.0, -0.35, 2.5),
}


def params_to_dict(params: MotionParams) -> dict[str, Any]:
    """The stored form of a preset: :func:`leafstudio.motion.motion_to_dict`, field-keyed."""
    return motion_to_dict(params, channel_keys="field")


def params_from_dict(data: Any) -> MotionParams:
    """Inverse of :func:`params_to_dict` (and of :meth:`MotionParams.as_dict`).

    A preset stored before the living blade (no ``deform`` and ``wind``) loads with the
    defaults ``DeformParams()`` and ``WindParams()``.

    Raises
    ------
    leafstudio.motion.MotionDictError
        A ValueError naming the field (``preset.channel_x.hurst: ...``) when a value is
        missing, unknown, of the wrong type or out of range.
    """
    return motion_from_dict(data, "preset", channel_keys="field", living="optional")


def user_presets() -> dict[str, MotionParams]:
    """The user's saved presets (unreadable ones are skipped)."""
    settings = QSettings()
    settings.beginGroup(_SETTINGS_GROUP)
    out: dict[str, MotionParams] = {}
    for key in settings.childKeys():
        try:
            out[key] = params_from_dict(json.loads(str(settings.value(key))))
        except ValueError:
            continue
    settings.endGroup()
    return out


def save_user_preset(name: str, params: MotionParams) -> None:
    """Store `params` as the user preset `name` (replacing one of that name)."""
    settings = QSettings()
    settings.setValue(f"{_SETTINGS_GROUP}/{name}", json.dumps(params_to_dict(params)))
    settings.sync()


def delete_user_preset(name: str) -> None:
    """Forget the user preset `name`."""
    settings = QSettings()
    settings.remove(f"{_SETTINGS_GROUP}/{name}")
    settings.sync()
