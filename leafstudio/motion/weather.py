"""Weather presets from calm to storm: a wind and the blade's deformation amplitudes.

Each preset is a :class:`WeatherPreset`: a :class:`~leafstudio.motion.wind.WindParams` and
the bend, fold and flutter amplitudes of :class:`~leafstudio.motion.deform_params.DeformParams`
that look right in that wind (the wind's ``deform_scale`` multiplies them further in gusts).
:func:`apply_preset` puts a preset's amplitudes on a leaf's own DeformParams, keeping its
channels and wavelength. ``"breeze"`` is the reference wind: the leaf's MotionParams exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

from leafstudio.motion.deform_params import DeformParams
from leafstudio.motion.wind import REFERENCE_SPEED_M_S, WindParams

__all__ = ["WEATHER_PRESETS", "WeatherPreset", "apply_preset"]


@dataclass(frozen=True)
class WeatherPreset:
    """A named wind with the deformation amplitudes that go with it.

    Attributes
    ----------
    label : str
        The name shown to the user.
    wind : WindParams
        Direction, mean speed, gusts and the leaf's response.
    bend_rad, fold_rad, flutter_cm : float
        The deformation amplitudes (see :class:`DeformParams`).
    """

    label: str
    wind: WindParams
    bend_rad: float
    fold_rad: float
    flutter_cm: float


#: The presets, calmest first.
WEATHER_PRESETS: dict[str, WeatherPreset] = {
    "calm": WeatherPreset("Calm", WindParams(speed_m_s=0.8), 0.10, 0.08, 0.02),
    "breeze": WeatherPreset(
        "Gentle breeze", WindParams(speed_m_s=REFERENCE_SPEED_M_S), 0.25, 0.15, 0.06
    ),
    "gusty": WeatherPreset(
        "Gusty breeze",
        WindParams(
            speed_m_s=4.0,
            gusts=True,
            gust_interval_s=6.0,
            gust_min_m_s=1.5,
            gust_max_m_s=4.0,
            gust_rise_s=1.2,
            gust_fall_s=2.5,
        ),
        0.25,
        0.15,
        0.06,
    ),
    "windy": WeatherPreset(
        "Windy",
        WindParams(
            speed_m_s=7.0,
            gusts=True,
            gust_interval_s=4.0,
            gust_min_m_s=2.0,
            gust_max_m_s=6.0,
            gust_rise_s=0.8,
            gust_fall_s=2.0,
            fluctuation_power=0.75,
        ),
        0.22,
        0.12,
        0.05,
    ),
    "storm": WeatherPreset(
        "Storm",
        WindParams(
            speed_m_s=14.0,
            gusts=True,
            gust_interval_s=3.0,
            gust_min_m_s=4.0,
            gust_max_m_s=12.0,
            gust_rise_s=0.5,
            gust_fall_s=1.5,
            lean_rad=0.6,
            fluctuation_power=0.5,
        ),
        0.18,
        0.10,
        0.04,
    ),
}


def apply_preset(preset: WeatherPreset, deform: DeformParams | None = None) -> DeformParams:
    """`deform` (default DeformParams()) with the preset's amplitudes, enabled."""
    base = deform if deform is not None else DeformParams()
    return base.with_changes(
        bend_rad=preset.bend_rad,
        fold_rad=preset.fold_rad,
        flutter_cm=preset.flutter_cm,
        enabled=True,
    )
