"""The leaf-motion parameters: the paper's W, D, a and three channels, the blade, the wind.

The paper's section 2.2 (eq. 9-13) gives the rigid motion; :class:`MotionParams` adds the
blade's deformation (:class:`~leafstudio.motion.deform_params.DeformParams`) and the wind
(:class:`~leafstudio.motion.wind.WindParams`) of ``docs/motion-beyond.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from leafstudio._checks import check_finite
from leafstudio.motion.deform_params import DeformParams
from leafstudio.motion.wind import WindParams
from leafstudio.noise import NoiseChannel

__all__ = ["MAX_ANGLE_RAD", "MAX_HELIX_COUPLING", "MAX_SHIFT_CM", "MotionParams"]

#: Largest swing, flap or roll amplitude accepted, in radians (a quarter turn).
MAX_ANGLE_RAD = math.pi / 2
#: Largest displacement amplitude accepted, in centimetres.
MAX_SHIFT_CM = 100.0
#: Largest |a| accepted for the helix coupling of eq. (13).
MAX_HELIX_COUPLING = 5.0


def _default_x() -> NoiseChannel:
    return NoiseChannel(hurst=0.75, period_s=5.0, phase_s=0.0, seed=1)


def _default_y() -> NoiseChannel:
    return NoiseChannel(hurst=0.80, period_s=6.0, phase_s=1.3, seed=2)


def _default_roll() -> NoiseChannel:
    return NoiseChannel(hurst=0.70, period_s=4.0, phase_s=2.1, seed=3)


@dataclass(frozen=True)
class MotionParams:
    """Everything that drives one leaf's motion (paper eq. 9-13).

    ``MotionParams()`` is a gentle breeze on the paper's *Cornus walteri* leaf (blade ~10 cm):
    swings of up to 8 degrees, flaps of up to 12, rolls of up to 6, a few millimetres of
    displacement, and three channels with different H, period and phase (paper section 3 (2)).

    Parameters
    ----------
    max_angle_x_rad : float
        Wx of eq. (9): the largest swing toward +-X (rotation about the blade normal Y).
    max_angle_y_rad : float
        Wy of eq. (10): the largest flap toward +-Y (rotation about X).
    max_roll_rad : float
        WR of eq. (13): the largest roll about the petiole axis Z from its own noise.
    max_shift_x_cm, max_shift_y_cm : float
        Dx, Dy of eq. (11), (12): the largest displacement along X and Y.
    helix_coupling : float
        a of eq. (13): how much roll follows the swing, ``R = WR NR + a x`` (the paper's Fig. 2).
    channel_x, channel_y, channel_roll : NoiseChannel
        Nx, Ny, NR: each channel's H, period, phase, seed and generator.
    deform : DeformParams
        The blade's bend, fold and flutter; the default is the living blade (new leaves are
        not flat), ``DeformParams.rigid()`` the paper's flat rigid blade.
    wind : WindParams
        The wind the leaf is in; the default, the reference wind with gusts off, makes the
        rigid part of the motion exactly eq. (9)-(13).

    Raises
    ------
    ValueError
        Naming the field, for NaN or infinite values, negative amplitudes, angles above a
        quarter turn, shifts above 1 m, |a| > 5, a channel that is not a NoiseChannel, a
        deform that is not a DeformParams or a wind that is not a WindParams (each validates
        its own fields).
    """

    max_angle_x_rad: float = math.radians(8.0)
    max_angle_y_rad: float = math.radians(12.0)
    max_roll_rad: float = math.radians(6.0)
    max_shift_x_cm: float = 0.2
    max_shift_y_cm: float = 0.3
    helix_coupling: float = 0.5
    channel_x: NoiseChannel = field(default_factory=_default_x)
    channel_y: NoiseChannel = field(default_factory=_default_y)
    channel_roll: NoiseChannel = field(default_factory=_default_roll)
    deform: DeformParams = field(default_factory=DeformParams)
    wind: WindParams = field(default_factory=WindParams)

    def __post_init__(self) -> None:
        for name in ("max_angle_x_rad", "max_angle_y_rad", "max_roll_rad"):
            self._set(name, _amplitude(getattr(self, name), name, MAX_ANGLE_RAD))
        for name in ("max_shift_x_cm", "max_shift_y_cm"):
            self._set(name, _amplitude(getattr(self, name), name, MAX_SHIFT_CM))
        a = check_finite(self.helix_coupling, "helix_coupling")
        if abs(a) > MAX_HELIX_COUPLING:
            raise ValueError(
                f"helix_coupling: must be in [-{MAX_HELIX_COUPLING:g}, {MAX_HELIX_COUPLING:g}], "
                f"got {a!r}"
            )
        self._set("helix_coupling", a)
        for name in ("channel_x", "channel_y", "channel_roll"):
            if not isinstance(getattr(self, name), NoiseChannel):
                raise ValueError(f"{name}: must be a NoiseChannel, got {getattr(self, name)!r}")
        if not isinstance(self.deform, DeformParams):
            raise ValueError(f"deform: must be a DeformParams, got {self.deform!r}")
        if not isinstance(self.wind, WindParams):
            raise ValueError(f"wind: must be a WindParams, got {self.wind!r}")

    def _set(self, name: str, value: Any) -> None:
        object.__setattr__(self, name, value)

    def with_changes(self, **changes: Any) -> MotionParams:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        """Plain-data form keyed by field name: amplitudes as floats, the rest as dicts.

        The same as ``motion_to_dict(self, channel_keys="field")``
        (:mod:`leafstudio.motion.codec`, which also reads it back).
        """
        from leafstudio.motion.codec import motion_to_dict  # codec imports this module

        return motion_to_dict(self, channel_keys="field")


def _amplitude(value: float, name: str, maximum: float) -> float:
    result = check_finite(value, name)
    if result < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {result!r}")
    if result > maximum:
        raise ValueError(f"{name}: must be <= {maximum:g}, got {result!r}")
    return result
