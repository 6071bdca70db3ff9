"""What one editable MotionParams field is in the UI (:class:`FieldSpec`), and the channels' specs.

:mod:`leafstudio.gui.fields` (the paper's fields) and :mod:`leafstudio.gui.fields_living` (the
living blade's and the wind's) list the specs; this module holds what both need, so that
neither imports the other's list.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from leafstudio.noise.channel import MAX_PERIOD_S, MAX_PHASE_S, METHODS, MIN_PERIOD_S

__all__ = ["DEG", "KINDS", "METHOD_CHOICES", "SLIDER_STEPS", "FieldSpec", "channel_fields"]

#: Degrees per radian: the ``scale`` of an angle kept in radians and shown in degrees.
DEG = 180.0 / math.pi

#: The generator names offered in the method combo boxes.
METHOD_CHOICES: tuple[str, ...] = tuple(METHODS)

#: Steps of every slider (a slider is an integer control; the spin box holds the value).
SLIDER_STEPS = 1000

#: The kinds of control a field can have.
KINDS = ("number", "integer", "choice", "toggle")


@dataclass(frozen=True)
class FieldSpec:
    """One editable field of MotionParams.

    Parameters
    ----------
    path : str
        Field path, e.g. ``"max_angle_x_rad"``, ``"channel_x.hurst"`` or
        ``"deform.channel_bend.hurst"``.
    label : str
        What the user reads.
    unit : str
        Suffix in the spin box, in user units (degrees, cm, s, m/s).
    scale : float
        ``ui_value = stored_value * scale`` (180/pi for angles kept in radians).
    minimum, maximum : float
        The slider's span in user units (the useful range), and the spin box's range unless
        `box_range` widens it.
    step : float
        The spin box's single step in user units.
    decimals : int
        Decimals the spin box shows; 0 for the integer seed box (which shows every digit).
    tooltip : str
        What the field does, with the equation it enters.
    kind : str
        ``"number"`` (slider ``slider_<suffix>`` + spin box ``spin_<suffix>``), ``"integer"``
        (seed box ``spin_<suffix>``), ``"choice"`` (combo ``combo_<suffix>``) or ``"toggle"``
        (check box ``check_<suffix>``, which shows the label itself: no ``label_<suffix>``).
    channel : str
        The noise channel's short name (``"Nx"``, ``"Bend"``) for a channel setting, else "".
    box_range : tuple of float, optional
        The spin box's (minimum, maximum) in user units when it is wider than the slider's
        span: every value the model can hold (shifts to 100 cm, periods and phases to an
        hour), so that the box shows each one as it is.
    enabled_by : str
        Path of the toggle whose being off greys this field's controls out (it has no effect
        then), or "" when they are always enabled.
    """

    path: str
    label: str
    unit: str
    scale: float
    minimum: float
    maximum: float
    step: float
    decimals: int
    tooltip: str
    kind: str = "number"
    channel: str = ""
    box_range: tuple[float, float] | None = None
    enabled_by: str = ""

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"{self.path}: kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def spin_range(self) -> tuple[float, float]:
        """The spin box's (minimum, maximum) in user units: `box_range`, else the slider's."""
        return self.box_range if self.box_range is not None else (self.minimum, self.maximum)

    @property
    def name(self) -> str:
        """The field as the user calls it, e.g. ``"Wx swing"`` or ``"Nx H"`` (undo texts)."""
        return f"{self.channel} {self.label}" if self.channel else self.label

    @property
    def object_suffix(self) -> str:
        """The Designer object-name suffix: the path with ``.`` spelled ``__``."""
        return self.path.replace(".", "__")


def channel_fields(
    path: str, name: str, where: str, *, enabled_by: str = ""
) -> tuple[FieldSpec, ...]:
    """The five settings (H, period, phase, seed, method) of the noise channel at `path`.

    Parameters
    ----------
    path : str
        The channel's field path (``"channel_x"``, ``"deform.channel_bend"``).
    name : str
        Its short name, the prefix of its settings' names (``"Nx"`` -> ``"Nx H"``).
    where : str
        The equations the channel enters, as the tooltips cite them (``"eq. (9)-(13)"``).
    enabled_by : str
        The toggle that enables its controls (:attr:`FieldSpec.enabled_by`).
    """
    time_tip = "N(t) = noise((t + phase)/period) in " + where
    return (
        FieldSpec(
            f"{path}.hurst",
            "H",
            "",
            1.0,
            0.01,
            0.99,
            0.01,
            2,
            f"Hurst exponent of {name}: fBm with spectrum 1/f^(2H+1); larger H is smoother "
            f"(section 2.1; enters {where} through the channel).",
            channel=name,
            enabled_by=enabled_by,
        ),
        FieldSpec(
            f"{path}.period_s",
            "period",
            " s",
            1.0,
            0.1,
            120.0,
            0.1,
            1,
            f"Time scale of {name}: {time_tip}.",
            channel=name,
            box_range=(MIN_PERIOD_S, MAX_PERIOD_S),
            enabled_by=enabled_by,
        ),
        FieldSpec(
            f"{path}.phase_s",
            "phase",
            " s",
            1.0,
            0.0,
            120.0,
            0.1,
            1,
            f"Time offset of {name}: {time_tip}.",
            channel=name,
            box_range=(0.0, MAX_PHASE_S),
            enabled_by=enabled_by,
        ),
        FieldSpec(
            f"{path}.seed",
            "seed",
            "",
            1.0,
            0.0,
            float(2**63 - 1),
            1.0,
            0,
            f"Random seed of {name}: same seed, same wind ({where}).",
            kind="integer",
            channel=name,
            enabled_by=enabled_by,
        ),
        FieldSpec(
            f"{path}.method",
            "method",
            "",
            1.0,
            0.0,
            0.0,
            0.0,
            0,
            f"Generator of {name}: the paper's random midpoint displacement ('rmd'), exact "
            "Davies-Harte fBm or inverse-FFT spectral synthesis.",
            kind="choice",
            channel=name,
            enabled_by=enabled_by,
        ),
    )
