"""Blade outlines in the leaf frame: the pinnate profiles, the palmate lobes, serrate teeth.

The leaf frame is the one described in :mod:`leafstudio.testing`: u (cm) along the midrib from
the junction (origin) to the tip, v (cm) across it. :func:`blade_ring` turns a
:class:`~leafstudio.testing.specs.LeafSpec` into the blade's closed outline; its -v half is
:data:`ASYMMETRY` narrower than its +v half, as real leaves are.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from numpy.typing import NDArray

from leafstudio.testing.specs import LeafSpec

__all__ = ["ASYMMETRY", "blade_ring"]

FloatArray = NDArray[np.float64]

_OUTLINE_POINTS: Final = 1500  # points on each half of the blade outline
#: The -v half of the blade is this much narrower than the +v half (real leaves are).
ASYMMETRY: Final = 0.03


def _cosine_spacing(n: int) -> FloatArray:
    """``n`` parameters in [0, 1], denser at both ends (where outlines curve most).

    Half uniform, half cosine spacing: steps never fall below ``1 / (2 n)``.
    """
    t = np.linspace(0.0, 1.0, n)
    s: FloatArray = 0.5 * t + 0.25 - 0.25 * np.cos(np.pi * t)
    return s


def _pinnate_profile(s: FloatArray, base_exp: float, tip_exp: float, drip: float) -> FloatArray:
    """Half-width ``s**a (1 - s)**b`` along the midrib, with an optional drip tip."""
    h = s**base_exp * (1.0 - s) ** tip_exp
    if drip > 0:
        # Narrows the last few per cent into an acuminate ("drip") tip.
        h = h * (1.0 - np.exp(-(1.0 - s) / drip))
    out: FloatArray = h / h.max()
    return out


def _half_outline_unit(shape: str) -> tuple[FloatArray, FloatArray]:
    """Half the blade outline, junction -> tip over the +v side, tip at u = 1, max v = 1.

    Returns the (n, 2) (u, v) points and the (m, 2) lobe tips (palmate leaves only, else
    empty) that the main veins run to.
    """
    n = _OUTLINE_POINTS
    s = _cosine_spacing(n)
    no_lobes = np.zeros((0, 2))
    if shape in ("ovate", "serrated-ovate"):
        h = _pinnate_profile(s, 0.8, 1.0, 0.025)
        return np.column_stack([s, h]), no_lobes
    if shape == "elliptic":
        h = _pinnate_profile(s, 0.8, 0.9, 0.015)
        return np.column_stack([s, h]), no_lobes
    if shape == "lanceolate":
        h = _pinnate_profile(s, 0.6, 1.3, 0.015)
        return np.column_stack([s, h]), no_lobes
    if shape == "cordate":
        h = _pinnate_profile(s, 0.5, 1.1, 0.025)
        # Sweep the base backwards: the basal lobes reach behind the junction, which stays in
        # the sinus at the origin.
        u = s - 0.3 * h * (1.0 - s) ** 3.0
        return np.column_stack([u, h]), no_lobes
    if shape == "lobed":
        return _palmate_half_unit(n)
    raise ValueError(f"unknown shape {shape!r}")  # pragma: no cover - checked by LeafSpec


def _palmate_half_unit(n: int) -> tuple[FloatArray, FloatArray]:
    """A five-lobed palmate blade (maple-like), in polar form about a point on the midrib."""
    centre = 0.16  # polar centre on the midrib; the junction (origin) sits in the basal sinus
    lobe_angle = np.array([0.0, 1.0, 2.05])  # central, upper lateral and basal lobes (rad)
    lobe_length = np.array([1.0, 0.92, 0.62])
    phi = np.pi * (1.0 - _cosine_spacing(n))  # from pi (junction) to 0 (tip)
    d = np.abs(phi[:, None] - lobe_angle[None, :])
    # Each lobe: a broad body (Gaussian in angle) with a pointed apex (exponential cusp).
    lobes = lobe_length[None, :] * (0.3 * np.exp(-d / 0.3) + 0.7 * np.exp(-((d / 0.55) ** 2)))
    candidates = np.concatenate([lobes, np.full((n, 1), 0.3)], axis=1)  # 0.3: sinus depth
    temperature = 0.04  # smooth maximum of the lobes: rounded sinuses
    r = temperature * np.log(np.sum(np.exp(candidates / temperature), axis=1))
    # Blend r towards `centre` at phi = pi so the outline passes through the origin, with the
    # basal lobes bulging back past it (an open basal sinus).
    r = r + (centre - r[0]) * ((1.0 - np.cos(phi)) / 2.0) ** 10
    u = centre + r * np.cos(phi)
    v = r * np.sin(phi)
    u[0], v[0], v[-1] = 0.0, 0.0, 0.0
    tips_idx = np.argmin(np.abs(lobe_angle[:, None] - phi[None, :]), axis=1)
    tips = np.column_stack([u[tips_idx], v[tips_idx]])
    scale = np.array([1.0 / u[-1], 1.0 / v.max()])
    return np.column_stack([u, v]) * scale, tips * scale


def _smoothstep(e0: float, e1: float, x: FloatArray) -> FloatArray:
    t = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    out: FloatArray = t * t * (3.0 - 2.0 * t)
    return out


def _add_teeth(half: FloatArray, amplitude_cm: float, period_cm: float) -> FloatArray:
    """Forward-pointing serrate teeth: an asymmetric sawtooth pushed out along the normal."""
    seg = np.diff(half, axis=0)
    sigma = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    total = sigma[-1]
    n_teeth = max(6, round(total / period_cm))
    x = (sigma / (total / n_teeth)) % 1.0
    # Slow rise towards the tooth's apex (on its tip-ward side), then a quick drop.
    tooth = np.where(x < 0.82, (x / 0.82) ** 1.6, (1.0 - x) / 0.18)
    envelope = _smoothstep(0.06 * total, 0.16 * total, sigma) * (
        1.0 - _smoothstep(0.9 * total, 0.975 * total, sigma)
    )
    tangent = np.gradient(half, sigma, axis=0)
    tangent /= np.hypot(tangent[:, 0], tangent[:, 1])[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])  # outward on the +v half
    out: FloatArray = half + (amplitude_cm * tooth * envelope)[:, None] * normal
    return out


def _cuneate_base(half: FloatArray, angle_deg: float, start_cm: float) -> FloatArray:
    """The +v half (cm) with a wedge base: ``v = start_cm + u tan(angle)`` up to the outline.

    The wedge replaces the outline from the junction to where the outline is last wider
    than it; a wedge start above 0 makes the base a short truncate edge on ``u = 0`` from
    the junction ``(0, 0)`` out to ``(0, start_cm)``, hidden under the petiole.

    Raises
    ------
    ValueError
        If the wedge would cut into the blade's widest part (too narrow an angle).
    """
    u, v = half[:, 0], half[:, 1]
    wedge = start_cm + u * math.tan(math.radians(angle_deg))
    wider = np.flatnonzero(v >= wedge)
    if wider.size == 0:  # the wedge is wider than the outline everywhere: nothing to cut
        return half
    last = int(wider[-1])
    if last >= int(np.argmax(v)):
        raise ValueError(
            f"cuneate_base_deg: {angle_deg!r} is too narrow a wedge for this blade "
            "(it would cut its widest part)"
        )
    out = half.copy()
    out[: last + 1, 1] = wedge[: last + 1]
    if start_cm > 0:
        out = np.vstack([[[0.0, 0.0]], out])
    return out


def blade_ring(leaf: LeafSpec) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Blade ring (junction -> +v side -> tip -> -v side), its +v half, and the lobe tips."""
    half, lobe_tips = _half_outline_unit(leaf.shape)
    length, half_width = leaf.blade_length_cm, leaf.blade_width_cm / 2.0
    scale = np.array([length / half[-1, 0], half_width / half[:, 1].max()])
    half = half * scale
    lobe_tips = lobe_tips * scale
    if leaf.shape == "serrated-ovate":
        size = math.sqrt(length * leaf.blade_width_cm)  # ~7.7 cm for a 10 x 6 cm blade
        half = _add_teeth(half, amplitude_cm=0.018 * size, period_cm=0.06 * size)
        half[:, 0] *= length / half[-1, 0]
        half[:, 1] *= half_width / half[:, 1].max()
    if leaf.cuneate_base_deg > 0:
        flared_cm = 1.5 * leaf.petiole_width_cm if leaf.petiole_length_cm > 0 else 0.0
        half = _cuneate_base(half, leaf.cuneate_base_deg, flared_cm / 2.0)
    if half[:, 0].max() > length * (1 + 1e-9):  # pragma: no cover - guards the shape design
        raise AssertionError("the blade tip is not the blade's furthest point along the midrib")
    plus = half * np.array([1.0, 1.0 + ASYMMETRY])
    minus = half * np.array([1.0, -(1.0 - ASYMMETRY)])
    ring = np.concatenate([plus, minus[-2:0:-1]])
    return ring, plus, lobe_tips * np.array([1.0, 1.0 + ASYMMETRY])
