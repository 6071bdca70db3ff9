"""How each MotionParams field appears in the UI: label, user unit, range and tooltip.

The object names in ``ui/params_panel.ui`` are derived from the field paths here
(``channel_x.hurst`` -> ``label_channel_x__hurst``, ``spin_channel_x__hurst``,
``slider_channel_x__hurst``; ``deform.enabled`` -> ``check_deform__enabled``), so the binding
helper (:mod:`leafstudio.gui.binding`) needs no hand-written slot per control.

This module is the one source of each field's label, unit, ranges, step, decimals and
tooltip, and of the channel group and tab titles: the ``.ui`` file holds the layout and the
object names only, and :func:`leafstudio.gui.params_panel.show_field_specs` gives the widgets
these values when the panel is made. The paper's fields (eq. 9-13) are listed here, the living
blade's and the wind's in :mod:`leafstudio.gui.fields_living`; :data:`FIELDS` holds them all.
"""

from __future__ import annotations

from leafstudio.gui.fields_living import LIVING_CHANNELS, LIVING_FIELDS
from leafstudio.gui.fieldspec import DEG, METHOD_CHOICES, SLIDER_STEPS, FieldSpec, channel_fields
from leafstudio.motion.params import MAX_SHIFT_CM

__all__ = [
    "CHANNELS",
    "DEG",
    "FIELDS",
    "LIVING_CHANNELS",
    "LIVING_FIELDS",
    "METHOD_CHOICES",
    "PAPER_FIELDS",
    "SLIDER_STEPS",
    "FieldSpec",
]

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

#: The paper's fields (eq. 9-13), in the order the panel shows them.
PAPER_FIELDS: tuple[FieldSpec, ...] = _TOP + tuple(
    spec
    for channel, title in CHANNELS
    for spec in channel_fields(channel, title.split(" ")[0], "eq. (9)-(13)")
)

#: Every field, in the order the panel shows them: the paper's, then the blade's and the wind's.
FIELDS: tuple[FieldSpec, ...] = PAPER_FIELDS + LIVING_FIELDS
