"""The living blade's and the wind's fields in the UI (beyond the paper, issue 16).

The :class:`~leafstudio.motion.deform_params.DeformParams` fields (``deform.*``: the blade's
bend, fold and flutter and their three noise channels) and the
:class:`~leafstudio.motion.wind.WindParams` fields (``wind.*``: direction, mean speed, gusts
and the leaf's response), each as a :class:`~leafstudio.gui.fieldspec.FieldSpec`. Ranges lie
inside the dataclasses' validation; the tooltips cite ``docs/motion-beyond.md``'s equations.
With the blade off, gusts off and the mean speed at the reference 3 m/s, the rigid motion is
the paper's eq. (9)-(13) exactly, as the tooltips of those three controls say.
"""

from __future__ import annotations

from leafstudio.gui.fieldspec import DEG, FieldSpec, channel_fields
from leafstudio.motion.deform_params import MAX_BEND_RAD, MAX_FLUTTER_CM, MAX_FOLD_RAD
from leafstudio.motion.wind import MAX_SPEED_M_S, REFERENCE_SPEED_M_S

__all__ = [
    "BLADE_TOGGLE",
    "DEFORM_FIELDS",
    "GUSTS_TOGGLE",
    "LIVING_CHANNELS",
    "LIVING_FIELDS",
    "WIND_MODEL_FIELDS",
]

#: The toggles that switch the blade's deformation and the gusts on and off.
BLADE_TOGGLE = "deform.enabled"
GUSTS_TOGGLE = "wind.gusts"

_V_REF = f"{REFERENCE_SPEED_M_S:g} m/s"
_EXACT = "the rigid motion is the paper's eq. (9)-(13) exactly"

#: The blade's three channels: (DeformParams path, title of their tab ``tab_<suffix>``).
LIVING_CHANNELS = (
    ("deform.channel_bend", "Bend Nb"),
    ("deform.channel_fold", "Fold Nf"),
    ("deform.channel_flutter", "Flutter Nr"),
)

#: Each channel's settings' short name and the weight it drives (tooltips).
_CHANNEL_WHERE = {
    "deform.channel_bend": ("Bend", "the bend θ(t) = bend·N_b(t) (docs/motion-beyond.md)"),
    "deform.channel_fold": ("Fold", "the fold alpha(t) = fold·N_f(t) (docs/motion-beyond.md)"),
    "deform.channel_flutter": (
        "Flutter",
        "the flutter f_s(t) = A·N_r(t), f_c(t) = A·N_r(t + P/4) (docs/motion-beyond.md)",
    ),
}


def _number(
    path: str,
    label: str,
    unit: str,
    span: tuple[float, float],
    tip: str,
    box_range: tuple[float, float] | None = None,
    *,
    decimals: int = 1,
    step: float = 0.1,
    scale: float = 1.0,
    enabled_by: str = "",
) -> FieldSpec:
    """A slider + spin box field; `span` is the slider's, `box_range` the box's when wider."""
    return FieldSpec(
        path,
        label,
        unit,
        scale,
        span[0],
        span[1],
        step,
        decimals,
        tip,
        box_range=box_range,
        enabled_by=enabled_by,
    )


_DEFORM_TOP = (
    FieldSpec(
        BLADE_TOGGLE,
        "Bend, fold and flutter",
        "",
        1.0,
        0.0,
        1.0,
        1.0,
        0,
        "On: the blade deforms, p(t) = p0 + Σ w_k(t)·D_k (bend, fold, flutter; "
        f"docs/motion-beyond.md). Off: a flat rigid blade; with gusts off at {_V_REF}, {_EXACT}.",
        kind="toggle",
    ),
    _number(
        "deform.bend_rad",
        "Bend amplitude",
        " °",
        (0.0, MAX_BEND_RAD * DEG),
        "Midrib bend θ(t) = bend·N_b(t): the tip's largest angle to its rest plane "
        "(+ curls the tip towards the scanned face).",
        step=0.5,
        scale=DEG,
        enabled_by=BLADE_TOGGLE,
    ),
    _number(
        "deform.fold_rad",
        "Fold amplitude",
        " °",
        (0.0, MAX_FOLD_RAD * DEG),
        "Lateral fold alpha(t) = fold·N_f(t): the edge's largest slope across the midrib, both "
        "halves alike (+ cups the blade towards the scanned face).",
        step=0.5,
        scale=DEG,
        enabled_by=BLADE_TOGGLE,
    ),
    _number(
        "deform.flutter_cm",
        "Flutter amplitude",
        " cm",
        (0.0, 0.5),
        "Edge flutter A: a ripple A·(f_s sin ku + f_c cos ku) travelling along the blade, "
        "f_s = A·N_r(t), f_c = A·N_r(t + P/4); its largest height at the widest point.",
        (0.0, MAX_FLUTTER_CM),
        decimals=3,
        step=0.005,
        enabled_by=BLADE_TOGGLE,
    ),
    _number(
        "deform.flutter_wavelength_cm",
        "Flutter wavelength",
        " cm",
        (0.5, 20.0),
        "Distance between the flutter's crests along the blade: k = 2π / wavelength.",
        (0.5, 100.0),
        enabled_by=BLADE_TOGGLE,
    ),
)

#: The blade's fields, in the order the panel shows them.
DEFORM_FIELDS: tuple[FieldSpec, ...] = _DEFORM_TOP + tuple(
    spec
    for path, _title in LIVING_CHANNELS
    for spec in channel_fields(path, *_CHANNEL_WHERE[path], enabled_by=BLADE_TOGGLE)
)


_SPEEDS = (0.0, 30.0)
_SPEED_BOX = (0.0, MAX_SPEED_M_S)

#: The wind's fields, in the order the panel shows them.
WIND_MODEL_FIELDS: tuple[FieldSpec, ...] = (
    _number(
        "wind.azimuth_rad",
        "Wind direction",
        " °",
        (-180.0, 180.0),
        "ψ: where the wind pushes the blade in the leaf's X-Y plane, from +X towards +Y; the "
        "lean adds x += δ·cos ψ (eq. 9) and y -= δ·sin ψ (eq. 10).",
        (-360.0, 360.0),
        step=5.0,
        scale=DEG,
    ),
    _number(
        "wind.speed_m_s",
        "Wind speed",
        " m/s",
        _SPEEDS,
        f"Mean wind speed v_mean. W and D are the leaf's motion at v_ref = {_V_REF}; "
        "q = v_leaf / v_ref scales the fluctuations by a(q) = q^p and leans the leaf by "
        f"δ(q) = lean·tanh(0.25 (q² - 1)). At {_V_REF} with gusts off, a = 1 and δ = 0: "
        f"{_EXACT}.",
        _SPEED_BOX,
    ),
    FieldSpec(
        GUSTS_TOGGLE,
        "Gusts",
        "",
        1.0,
        0.0,
        1.0,
        1.0,
        0,
        "On: gusts blow on top of the mean, v(t) = v_mean + Σ g_j(t - t_j) (Poisson arrivals, "
        f"raised-cosine envelopes). Off: the speed is the mean; at {_V_REF}, {_EXACT}.",
        kind="toggle",
    ),
    _number(
        "wind.gust_interval_s",
        "Gust interval",
        " s",
        (0.5, 60.0),
        "Mean time between gust arrivals t_j (a Poisson process).",
        (0.5, 3600.0),
        step=0.5,
        enabled_by=GUSTS_TOGGLE,
    ),
    _number(
        "wind.gust_min_m_s",
        "Gust peak min",
        " m/s",
        _SPEEDS,
        "Smallest peak A of a gust above the mean (A uniform in [min, max]); at most the max.",
        _SPEED_BOX,
        enabled_by=GUSTS_TOGGLE,
    ),
    _number(
        "wind.gust_max_m_s",
        "Gust peak max",
        " m/s",
        _SPEEDS,
        "Largest peak A of a gust above the mean (A uniform in [min, max]); at least the min.",
        _SPEED_BOX,
        enabled_by=GUSTS_TOGGLE,
    ),
    _number(
        "wind.gust_rise_s",
        "Gust rise",
        " s",
        (0.05, 10.0),
        "How long a gust takes to reach its peak: g(u) = A (1 - cos(π u / rise)) / 2.",
        (0.05, 600.0),
        decimals=2,
        step=0.05,
        enabled_by=GUSTS_TOGGLE,
    ),
    _number(
        "wind.gust_fall_s",
        "Gust fall",
        " s",
        (0.05, 10.0),
        "How long a gust takes to die away: g(u) = A (1 + cos(π (u - rise) / fall)) / 2.",
        (0.05, 600.0),
        decimals=2,
        step=0.05,
        enabled_by=GUSTS_TOGGLE,
    ),
    FieldSpec(
        "wind.gust_seed",
        "Gust seed",
        "",
        1.0,
        0.0,
        float(2**63 - 1),
        1.0,
        0,
        "Random seed of the gusts' arrivals and peaks: same seed, same gusts.",
        kind="integer",
        enabled_by=GUSTS_TOGGLE,
    ),
    _number(
        "wind.response_s",
        "Response time",
        " s",
        (0.0, 10.0),
        "τ of the leaf's lag τ·v_leaf' + v_leaf = v: a heavy leaf follows the wind late "
        "(0: at once).",
        (0.0, 60.0),
        decimals=2,
        step=0.05,
    ),
    _number(
        "wind.lean_rad",
        "Lean",
        " °",
        (0.0, 90.0),
        "Largest leeward lean: δ(q) = lean·tanh(0.25 (q² - 1)), 0 at v_ref, along ψ.",
        step=0.5,
        scale=DEG,
    ),
    _number(
        "wind.fluctuation_power",
        "Fluctuation power",
        "",
        (0.0, 4.0),
        "p of a(q) = q^p, the scale of eq. (9)-(13)'s fluctuations in the wind "
        "(0: the wind changes only the lean).",
        decimals=2,
        step=0.05,
    ),
)

#: The living blade's and the wind's fields, in the order the panel shows them.
LIVING_FIELDS: tuple[FieldSpec, ...] = DEFORM_FIELDS + WIND_MODEL_FIELDS
