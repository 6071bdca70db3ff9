"""Wind presets: built-in (calm, breeze, gusty, windy, storm) and the user's own, in QSettings.

A built-in preset is a weather of :data:`~leafstudio.motion.weather.WEATHER_PRESETS` (its
wind, gusts and the blade's bend, fold and flutter amplitudes) on the default leaf, with the
paper's channels made rougher (smaller H) and faster the stronger the wind. The paper's
amplitudes W and D stay the default's: the wind's speed already scales the fluctuations
(``a(q) = q^p``), so scaling W and D as well would count the wind twice. ``"breeze"``, the
reference wind, is ``MotionParams()`` exactly.

A user preset is stored as the JSON text of ``motion_to_dict(params, channel_keys="field")``
(:mod:`leafstudio.motion.codec`): the form :meth:`MotionParams.as_dict` has always given, so
presets saved by earlier versions load, and these load in them.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any

from PySide6.QtCore import QSettings

from leafstudio.motion import MotionParams, motion_from_dict, motion_to_dict
from leafstudio.motion.weather import WEATHER_PRESETS, WeatherPreset, apply_preset
from leafstudio.noise import NoiseChannel

__all__ = [
    "BUILTIN_PRESETS",
    "PRESET_CHANNEL_CHANGES",
    "delete_user_preset",
    "params_from_dict",
    "params_to_dict",
    "save_user_preset",
    "user_presets",
]

_SETTINGS_GROUP = "presets"


#: Each built-in preset's change to the paper's channels: (H shift, tempo).
PRESET_CHANNEL_CHANGES: dict[str, tuple[float, float]] = {
    "calm": (0.1, 0.7),
    "breeze": (0.0, 1.0),
    "gusty": (-0.2, 1.5),
    "windy": (-0.3, 2.0),
    "storm": (-0.35, 2.5),
}


def _preset(weather: WeatherPreset, hurst_shift: float, tempo: float) -> MotionParams:
    """The default leaf in `weather`: its wind and blade amplitudes, H + shift, periods / tempo.

    The paper's amplitudes W and D and the blade's channels stay the default's.
    """
    base = MotionParams()
    changes: dict[str, Any] = {
        "wind": weather.wind,
        "deform": apply_preset(weather, base.deform),
    }
    for name in ("channel_x", "channel_y", "channel_roll"):
        channel: NoiseChannel = getattr(base, name)
        changes[name] = dataclasses.replace(
            channel,
            hurst=min(0.95, max(0.05, channel.hurst + hurst_shift)),
            period_s=channel.period_s / tempo,
        )
    return base.with_changes(**changes)


#: The built-in presets, calmest first: stronger, gustier winds, rougher and faster channels.
BUILTIN_PRESETS: dict[str, MotionParams] = {
    name: _preset(WEATHER_PRESETS[name], *changes)
    for name, changes in PRESET_CHANNEL_CHANGES.items()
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
