"""How each MotionParams field appears in the UI: label, user unit, range and tooltip.

The object names in ``ui/params_panel.ui`` are derived from the field paths here
(``channel_x.hurst`` -> ``label_channel_x__hurst``, ``spin_channel_x__hurst``,
``slider_channel_x__hurst``), so the binding helper (:mod:`leafstudio.gui.binding`) needs no
hand-written slot per control.

This module is the one source of each field's label, unit, ranges, step, decimals and
tooltip, and of the channel group titles: the ``.ui`` file holds the layout and the object
names only, and :func:`leafstudio.gui.params_panel.show_field_specs` gives the widgets these
values when the panel is made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from leafstudio.motion.params import MAX_SHIFT_CM
from leafstudio.noise.channel import MAX_PERIOD_S, MAX_PHASE_S, METHODS, MIN_PERIOD_S

__all__ = ["CHANNELS", "DEG", "FIELDS", "METHOD_CHOICES", "SLIDER_STEPS", "FieldSpec"]


@dataclass(frozen=True)
class FieldSpec:
    """One editable field of MotionParams.

    Parameters
    ----------
    path : str
        Field path, e.g. ``"max_angle_x_rad"`` or ``"channel_x.hurst"``.
    label : str
        What the user reads.
    unit : str
        Suffix in the spin box, in user units (degrees, cm, s).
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
        The paper's equation the field enters.
    kind : str
        ``"number"`` (slider + spin box), ``"integer"`` (spin box) or ``"choice"`` (combo).
    channel : str
        The noise channel's short name (``"Nx"``) for a channel setting, else "".
    box_range : tuple of float, optional
        The spin box's (minimum, maximum) in user units when it is wider than the slider's
        span: every value the model can hold (shifts to 100 cm, periods and phases to an
        hour), so that the box shows each one as it is.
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


DEG = 180.0 / math.pi

_TOP = (
    FieldSpec(
        "max_angle_x_rad",
        "Wx swing",
        " °",
        DEG,
        0.0,
        90.0,
        0.5,
        1,
        "Wx, eq. (9): x(t) = Wx·Nx(t), the largest swing toward ±X (about the blade normal).",
    ),
    FieldSpec(
        "max_angle_y_rad",
        "Wy flap",
        " °",
        DEG,
        0.0,
        90.0,
        0.5,
        1,
        "Wy, eq. (10): y(t) = Wy·Ny(t), the largest flap toward ±Y (about X).",
    ),
    FieldSpec(
        "max_roll_rad",
        "WR roll",
        " °",
        DEG,
        0.0,
        90.0,
        0.5,
        1,
        "WR, eq. (13): R(t) = WR·NR(t) + a·x(t), the largest roll from the roll noise.",
    ),
    FieldSpec(
        "max_shift_x_cm",
        "Dx shift",
        " cm",
        1.0,
        0.0,
        20.0,
        0.05,
        2,
        "Dx, eq. (11): Sx(t) = Dx·Nx(t), the largest displacement along X.",
        box_range=(0.0, MAX_SHIFT_CM),
    ),
    FieldSpec(
        "max_shift_y_cm",
        "Dy shift",
        " cm",
        1.0,
        0.0,
        20.0,
        0.05,
        2,
        "Dy, eq. (12): Sy(t) = Dy·Ny(t), the largest displacement along Y.",
        box_range=(0.0, MAX_SHIFT_CM),
    ),
    FieldSpec(
        "helix_coupling",
        "a helix",
        "",
        1.0,
        -5.0,
        5.0,
        0.05,
        2,
        "a, eq. (13): R(t) = WR·NR(t) + a·x(t): how much roll follows the swing (Fig. 2).",
    ),
)

#: The three channels: (MotionParams field, title of their group box ``group_<field>``).
CHANNELS = (
    ("channel_x", "Nx (swing, eq. 9 and 11)"),
    ("channel_y", "Ny (flap, eq. 10 and 12)"),
    ("channel_roll", "NR (roll, eq. 13)"),
)


def _channel_fields(channel: str, title: str) -> tuple[FieldSpec, ...]:
    name = title.split(" ")[0]
    return (
        FieldSpec(
            f"{channel}.hurst",
            "H",
            "",
            1.0,
            0.01,
            0.99,
            0.01,
            2,
            f"Hurst exponent of {name}: fBm with spectrum 1/f^(2H+1); larger H is smoother "
            "(section 2.1; enters eq. (9)-(13) through the channel).",
            channel=name,
        ),
        FieldSpec(
            f"{channel}.period_s",
            "period",
            " s",
            1.0,
            0.1,
            120.0,
            0.1,
            1,
            f"Time scale of {name}: N(t) = noise((t + phase)/period) in eq. (9)-(13).",
            channel=name,
            box_range=(MIN_PERIOD_S, MAX_PERIOD_S),
        ),
        FieldSpec(
            f"{channel}.phase_s",
            "phase",
            " s",
            1.0,
            0.0,
            120.0,
            0.1,
            1,
            f"Time offset of {name}: N(t) = noise((t + phase)/period) in eq. (9)-(13).",
            channel=name,
            box_range=(0.0, MAX_PHASE_S),
        ),
        FieldSpec(
            f"{channel}.seed",
            "seed",
            "",
            1.0,
            0.0,
            float(2**63 - 1),
            1.0,
            0,
            f"Random seed of {name}: same seed, same wind (eq. (9)-(13)).",
            kind="integer",
            channel=name,
        ),
        FieldSpec(
            f"{channel}.method",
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
        ),
    )


#: Every field, in the order the panel shows them.
FIELDS: tuple[FieldSpec, ...] = _TOP + tuple(
    spec for channel, title in CHANNELS for spec in _channel_fields(channel, title)
)

#: The generator names offered in the method combo boxes.
METHOD_CHOICES: tuple[str, ...] = tuple(METHODS)

#: Steps of every slider (a slider is an integer control; the spin box holds the value).
SLIDER_STEPS = 1000
