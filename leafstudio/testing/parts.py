"""The rest of the leaf in its frame: petiole, veins, insect holes, and the whole geometry.

:func:`leaf_geometry` assembles a leaf from its :class:`~leafstudio.testing.specs.LeafSpec`:
the blade outline (:func:`~leafstudio.testing.shapes.blade_ring`), a flat-ended petiole around
a curved centreline, the vein bands the painter lightens, and round insect holes placed at
random. Everything is in the leaf frame (u along the midrib, v across, cm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely  # type: ignore[import-untyped, unused-ignore]
from numpy.typing import NDArray
from shapely.geometry import Point, Polygon  # type: ignore[import-untyped, unused-ignore]

from leafstudio.testing.shapes import ASYMMETRY, blade_ring
from leafstudio.testing.specs import LeafSpec

__all__ = ["LeafGeometry", "leaf_geometry", "tissue_of"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LeafGeometry:
    """The leaf in its own frame (cm)."""

    blade: Polygon  # blade outline, no holes
    holes: list[Polygon]
    hole_circles: FloatArray  # (n, 3): u, v, mean radius
    petiole: Polygon | None
    centreline: FloatArray  # (K, 2) junction -> base, (0, 2) without petiole
    veins: list[tuple[Polygon, float]]
    tip: tuple[float, float]


def _petiole(leaf: LeafSpec, blade_length_cm: float) -> tuple[Polygon | None, FloatArray]:
    """The petiole polygon (flat-ended, flaring into the blade) and its centreline."""
    length = leaf.petiole_length_cm
    if length <= 0:
        return None, np.zeros((0, 2))
    # Heading measured from +u towards +v; it starts at pi (towards -u), and a positive
    # curvature must bend the petiole towards +v, so the heading decreases along the arc.
    kappa = -leaf.petiole_curvature_per_cm
    k = max(64, math.ceil(length / 0.01) + 1)
    s = np.linspace(0.0, length, k)
    heading0 = math.pi  # leaves the junction towards -u

    def centre(arc: FloatArray) -> tuple[FloatArray, FloatArray]:
        if abs(kappa) < 1e-12:
            return arc * math.cos(heading0), arc * math.sin(heading0)
        theta = heading0 + kappa * arc
        return (
            (np.sin(theta) - math.sin(heading0)) / kappa,
            -(np.cos(theta) - math.cos(heading0)) / kappa,
        )

    cu, cv = centre(s)
    centreline = np.column_stack([cu, cv])
    # The polygon also runs a little way into the blade along the midrib, so that blade and
    # petiole overlap and their union is one piece.
    inside = min(0.4, 0.05 * blade_length_cm)
    s_in = np.linspace(-inside, 0.0, 12, endpoint=False)
    arc = np.concatenate([s_in, s])
    pu = np.concatenate([s_in * math.cos(heading0), cu])
    pv = np.concatenate([np.zeros_like(s_in), cv])
    heading = np.where(arc < 0, heading0, heading0 + kappa * np.maximum(arc, 0.0))
    normal = np.column_stack([-np.sin(heading), np.cos(heading)])
    width = leaf.petiole_width_cm * (
        1.0 + 0.5 * np.exp(-np.maximum(arc, 0.0) / 0.25) + 0.12 * np.exp(-(length - arc) / 0.15)
    )
    centre_pts = np.column_stack([pu, pv])
    left = centre_pts + normal * (width / 2)[:, None]
    right = centre_pts - normal * (width / 2)[:, None]
    poly = Polygon(np.concatenate([left, right[::-1]]))
    if not poly.is_valid:
        poly = poly.buffer(0)
    return poly, centreline


def _band(centre: FloatArray, width: FloatArray) -> Polygon:
    """A tapered band (a vein) around a centreline."""
    tangent = np.gradient(centre, axis=0)
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    left = centre + normal * (width / 2)[:, None]
    right = centre - normal * (width / 2)[:, None]
    return Polygon(np.concatenate([left, right[::-1]]))


def _half_width_at(half: FloatArray, u: float) -> float:
    """Largest v of the +v half outline where it crosses the line ``u = const``."""
    u0, u1 = half[:-1, 0], half[1:, 0]
    crossing = (np.minimum(u0, u1) <= u) & (np.maximum(u0, u1) > u)
    if not np.any(crossing):
        return 0.0
    t = (u - u0[crossing]) / (u1[crossing] - u0[crossing])
    v = half[:-1, 1][crossing] + t * (half[1:, 1][crossing] - half[:-1, 1][crossing])
    return float(v.max())


def _veins(
    leaf: LeafSpec, plus_half: FloatArray, lobe_tips: FloatArray
) -> list[tuple[Polygon, float]]:
    """Midrib and secondary veins (pinnate), or main and side veins (palmate), with strengths."""
    length = leaf.blade_length_cm
    if leaf.petiole_length_cm > 0:
        w_main = float(np.clip(0.55 * leaf.petiole_width_cm, 0.05, 0.2))
    else:
        w_main = float(np.clip(0.012 * length, 0.05, 0.2))
    veins: list[tuple[Polygon, float]] = []
    t = np.linspace(0.0, 1.0, 48)[:, None]
    sides = (1.0, -(1.0 - ASYMMETRY) / (1.0 + ASYMMETRY))

    def bezier(p0: FloatArray, p1: FloatArray, p2: FloatArray) -> FloatArray:
        out: FloatArray = (1 - t) ** 2 * p0 + 2 * t * (1 - t) * p1 + t**2 * p2
        return out

    if leaf.shape == "lobed":
        origin = np.array([0.02 * length, 0.0])
        for tip in lobe_tips:
            for side in sides if tip[1] > 1e-9 else (1.0,):
                end = tip * np.array([1.0, side])
                end_u, end_v = origin + 0.94 * (end - origin)
                main = np.column_stack(
                    [np.linspace(origin[0], end_u, 48), np.linspace(origin[1], end_v, 48)]
                )
                veins.append((_band(main, np.linspace(w_main * 0.9, 0.015, 48)), 0.75))
                direction = (end - origin) / np.hypot(*(end - origin))
                span = float(np.hypot(*(end - origin)))
                for frac in (0.3, 0.5, 0.68):
                    start = origin + frac * (end - origin)
                    for turn in (0.8, -0.8):
                        c, s_ = math.cos(turn), math.sin(turn)
                        d = np.array(
                            [
                                c * direction[0] - s_ * direction[1],
                                s_ * direction[0] + c * direction[1],
                            ]
                        )
                        p2 = start + 0.28 * span * (1 - frac) * d + 0.1 * span * direction
                        p1 = start + 0.15 * span * (1 - frac) * d
                        side_vein = _band(
                            bezier(start, p1, p2), np.linspace(0.35 * w_main, 0.01, 48)
                        )
                        veins.append((side_vein, 0.45))
        return veins

    # Pinnate: a tapering midrib and arcuate secondaries curving towards the apex.
    mid_u = np.linspace(-0.02 * length, 0.975 * length, 96)
    midrib = np.column_stack([mid_u, np.zeros_like(mid_u)])
    veins.append((_band(midrib, w_main + (0.012 - w_main) * np.clip(mid_u / length, 0, 1)), 0.8))
    n_pairs = {"lanceolate": 9, "elliptic": 6, "cordate": 5}.get(leaf.shape, 6)
    for side_index, side in enumerate(sides):
        starts = length * np.linspace(0.08, 0.7, n_pairs) + side_index * 0.035 * length
        for k, u0 in enumerate(starts):
            frac = k / max(1, n_pairs - 1)
            u_end = min(u0 + length * (0.36 - 0.14 * frac), 0.94 * length)
            v_end = 0.82 * _half_width_at(plus_half, u_end)
            if v_end <= 0.05:
                continue
            beta = math.radians(50 - 10 * frac)  # angle to the midrib at the start
            p0 = np.array([u0, 0.0])
            # The control point sits well out towards the margin, so the vein arches round
            # towards the apex (arcuate venation, as in Cornus).
            reach = 0.85 * v_end
            p1 = p0 + reach * np.array([1.0 / math.tan(beta), 1.0])
            p2 = np.array([u_end, v_end])
            curve = bezier(p0, p1, p2) * np.array([1.0, side])
            w0 = 0.4 * (w_main + (0.012 - w_main) * u0 / length)
            veins.append((_band(curve, np.linspace(w0, 0.008, 48)), 0.55))
    return veins


def _place_holes(
    leaf: LeafSpec, blade: Polygon, rng: np.random.Generator
) -> tuple[list[Polygon], FloatArray]:
    """Round insect holes inside the blade, clear of the margin, midrib, base and each other."""
    if leaf.holes == 0:
        return [], np.zeros((0, 3))
    size = math.sqrt(leaf.blade_length_cm * leaf.blade_width_cm)
    min_u, min_v, max_u, max_v = blade.bounds
    boundary = blade.exterior
    placed: list[tuple[float, float, float]] = []
    polygons: list[Polygon] = []
    gap = 0.12
    for _ in range(4000 * leaf.holes):
        if len(placed) == leaf.holes:
            break
        radius = float(rng.uniform(0.012, 0.035) * size)
        u = float(rng.uniform(min_u, max_u))
        v = float(rng.uniform(min_v, max_v))
        if u < 0.1 * leaf.blade_length_cm or abs(v) < radius + gap:
            continue
        centre = Point(u, v)
        if not blade.contains(centre) or boundary.distance(centre) < 1.1 * radius + gap:
            continue
        if any(math.hypot(u - a, v - b) < 1.1 * (radius + r) + gap for a, b, r in placed):
            continue
        # Not quite circular: chewed holes wobble a little.
        angle = np.linspace(0.0, 2.0 * np.pi, 96, endpoint=False)
        wobble = np.zeros_like(angle)
        for harmonic in (2, 3, 5):
            wobble += rng.uniform(-0.025, 0.025) * np.cos(
                harmonic * angle + rng.uniform(0, 2 * np.pi)
            )
        rho = radius * (1.0 + wobble)
        polygons.append(
            Polygon(np.column_stack([u + rho * np.cos(angle), v + rho * np.sin(angle)]))
        )
        placed.append((u, v, radius))
    if len(placed) < leaf.holes:
        raise ValueError(
            f"holes: could not fit {leaf.holes} holes in a "
            f"{leaf.blade_length_cm} x {leaf.blade_width_cm} cm {leaf.shape} blade"
        )
    return polygons, np.array(placed, dtype=np.float64)


def leaf_geometry(leaf: LeafSpec, rng: np.random.Generator) -> LeafGeometry:
    """The leaf described by ``leaf``, in its own frame (cm).

    Parameters
    ----------
    leaf : LeafSpec
        The leaf's shape, size, petiole and number of holes.
    rng : numpy.random.Generator
        Places the holes (the only random part of the geometry).

    Returns
    -------
    LeafGeometry
        Blade outline (without holes), holes, petiole and its centreline, veins and tip.

    Raises
    ------
    ValueError
        If the holes cannot be fitted into the blade.
    """
    ring, plus_half, lobe_tips = blade_ring(leaf)
    blade = Polygon(ring)
    if not blade.is_valid:  # pragma: no cover - guards the shape design
        raise AssertionError(f"the {leaf.shape} blade outline is not a simple polygon")
    petiole, centreline = _petiole(leaf, leaf.blade_length_cm)
    holes, circles = _place_holes(leaf, blade, rng)
    return LeafGeometry(
        blade=blade,
        holes=holes,
        hole_circles=circles,
        petiole=petiole,
        centreline=centreline,
        veins=_veins(leaf, plus_half, lobe_tips),
        tip=(leaf.blade_length_cm, 0.0),
    )


def tissue_of(geometry: LeafGeometry) -> tuple[Polygon, Polygon]:
    """The leaf's tissue: the blade with its holes cut out, and that joined to the petiole.

    Parameters
    ----------
    geometry : LeafGeometry
        The leaf in its own frame (cm).

    Returns
    -------
    blade_tissue_cm, tissue_cm : shapely Polygon
        Blade tissue alone, and blade plus petiole tissue (one polygon), leaf frame, cm.
    """
    blade_tissue_cm = geometry.blade
    for hole in geometry.holes:
        blade_tissue_cm = blade_tissue_cm.difference(hole)
    tissue_cm = blade_tissue_cm
    if geometry.petiole is not None:
        tissue_cm = shapely.union(blade_tissue_cm, geometry.petiole)
    if tissue_cm.geom_type != "Polygon":  # pragma: no cover - guards the geometry design
        raise AssertionError("the petiole does not join the blade")
    return blade_tissue_cm, tissue_cm
