"""Synthetic leaf scans with exactly known truth, for testing the digitizer.

The paper's leaf (Lin & He 2007, §1) is a *Cornus walteri* leaf laid on graph paper and scanned;
its boundary is traced and the scan's texture is mapped onto the blade polygon. LeafStudio
extracts that boundary automatically, so it needs scans whose true outline, areas and lengths are
known exactly. :func:`synthesize_scan` makes them: the leaf is built as an analytic polygon in
centimetres, rasterised with exact anti-aliasing, textured, laid on a chosen background and put
through the defects a flatbed scanner adds (shadow, dust, blur, sensor noise, JPEG).

Geometry
--------
The leaf is built in its own frame, in cm: the midrib runs along +u from the junction (where the
petiole meets the blade, at the origin) to the tip at ``u = blade_length_cm``; v runs across the
blade (to the right of the midrib when looking from the junction to the tip). This is the
paper's local frame (§2.2) seen from above: u is its Z, v its X. The petiole continues from the
junction backwards (towards -u), bending with a constant signed curvature, to its free end, the
*base*.

On the page, ``ScanSpec.rotation_deg = 0`` puts the tip straight up; a positive rotation turns
the leaf counter-clockwise as seen on screen. So the direction from junction to tip has the
on-screen angle ``90 + rotation_deg`` degrees, counted counter-clockwise from the +column axis,
i.e. ``atan2(-(tip_row - junction_row), tip_col - junction_col)``.

Pixel convention
----------------
Images are indexed (row, col). Pixel (i, j) is the unit square centred on the point (i, j), so
the image covers ``[-0.5, H - 0.5] x [-0.5, W - 0.5]`` in pixel coordinates. All ``*_px``
outputs use these continuous coordinates. A ring is "counter-clockwise in image view" (as seen
on screen, rows growing downwards) exactly when its shoelace area computed on (row, col) pairs
taken as (x, y) is positive.

Truth
-----
Lengths and areas are exact: they come from the polygons (shapely), not from pixel counts. The
masks are the polygons' pixel coverage thresholded at one half, the coverage itself being exact
along columns and sampled on 16 sub-rows per pixel row (see ``_coverage``).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import cv2
import numpy as np
import shapely  # type: ignore[import-untyped, unused-ignore]
from numpy.typing import NDArray
from PIL import Image, PngImagePlugin
from shapely.geometry import Point, Polygon  # type: ignore[import-untyped, unused-ignore]
from shapely.geometry.polygon import orient  # type: ignore[import-untyped, unused-ignore]

__all__ = [
    "BACKGROUNDS",
    "COLOURS",
    "SHAPES",
    "LeafSpec",
    "ScanSpec",
    "SyntheticScan",
    "side_by_side",
    "synthesize_scan",
    "write_scan",
]

FloatArray = NDArray[np.float64]
Float32Array = NDArray[np.float32]
BoolArray = NDArray[np.bool_]
RGB = tuple[float, float, float]

#: Blade outlines :class:`LeafSpec` can draw.
SHAPES: Final = ("ovate", "elliptic", "lanceolate", "cordate", "lobed", "serrated-ovate")
#: Leaf colours :class:`LeafSpec` can paint.
COLOURS: Final = ("green", "yellow", "autumn-red", "brown", "near-black")
#: Backgrounds :class:`ScanSpec` can lay the leaf on.
BACKGROUNDS: Final = ("white", "offwhite", "light-grey", "graph-paper", "blue", "black")

CM_PER_INCH: Final = 2.54
MM_PER_INCH: Final = 25.4
#: Graph paper: a heavier line every 10 mm (and a medium one every 5 mm where that is a whole
#: number of minor cells), as on printed 1 mm coordinate paper.
GRID_MAJOR_MM: Final = 10.0
GRID_MID_MM: Final = 5.0

_SUBROWS: Final = 16  # sub-rows per pixel row in the coverage rasteriser
_OUTLINE_POINTS: Final = 1500  # points on each half of the blade outline
_ASYMMETRY: Final = 0.03  # the -v half is this much narrower than the +v half (real leaves are)


# ----------------------------------------------------------------------------------------------
# Specifications and result
# ----------------------------------------------------------------------------------------------


def _check_positive(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")


def _check_non_negative(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")


def _check_choice(value: str, name: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name}: must be one of {', '.join(choices)}; got {value!r}")


@dataclass(frozen=True)
class LeafSpec:
    """The true shape of a synthetic leaf, in centimetres.

    Parameters
    ----------
    blade_length_cm : float
        Junction to tip, along the (straight) midrib.
    blade_width_cm : float
        Widest extent of the blade perpendicular to the midrib.
    shape : str
        One of :data:`SHAPES`: ``"ovate"`` (widest below the middle, acuminate tip, like the
        paper's *Cornus walteri*), ``"elliptic"``, ``"lanceolate"``, ``"cordate"`` (basal lobes
        reaching back past the junction), ``"lobed"`` (palmate, five lobes, like a maple) or
        ``"serrated-ovate"`` (ovate with forward-pointing marginal teeth).
    petiole_length_cm : float
        Length of the petiole along its centreline; 0 means no petiole.
    petiole_width_cm : float
        Nominal petiole width (it flares a little where it joins the blade).
    petiole_curvature_per_cm : float
        Signed curvature of the petiole centreline, 1/cm (the reciprocal of its bend radius);
        positive bends it towards +v, i.e. to the right on screen when the tip points up
        (``rotation_deg = 0``).
    holes : int
        Number of round insect holes in the blade (placed at random, clear of the margin,
        the midrib and each other).
    colour : str
        One of :data:`COLOURS`.
    """

    blade_length_cm: float = 10.0
    blade_width_cm: float = 6.0
    shape: str = "ovate"
    petiole_length_cm: float = 4.0
    petiole_width_cm: float = 0.25
    petiole_curvature_per_cm: float = 0.0
    holes: int = 0
    colour: str = "green"

    def __post_init__(self) -> None:
        _check_positive(self.blade_length_cm, "blade_length_cm")
        _check_positive(self.blade_width_cm, "blade_width_cm")
        _check_choice(self.shape, "shape", SHAPES)
        _check_non_negative(self.petiole_length_cm, "petiole_length_cm")
        _check_positive(self.petiole_width_cm, "petiole_width_cm")
        kappa = self.petiole_curvature_per_cm
        if not (isinstance(kappa, int | float) and math.isfinite(kappa)):
            raise ValueError(f"petiole_curvature_per_cm: must be finite, got {kappa!r}")
        # The inner side of the flared petiole must not fold over itself.
        if abs(kappa) * 0.75 * self.petiole_width_cm >= 1.0:
            raise ValueError(
                "petiole_curvature_per_cm: the bend radius must exceed the petiole width "
                f"(|k| * 0.75 * width < 1); got k={kappa!r}, width={self.petiole_width_cm!r}"
            )
        if isinstance(self.holes, bool) or not isinstance(self.holes, int) or self.holes < 0:
            raise ValueError(f"holes: must be an integer >= 0, got {self.holes!r}")
        _check_choice(self.colour, "colour", COLOURS)


@dataclass(frozen=True)
class ScanSpec:
    """How the synthetic leaf is scanned.

    Parameters
    ----------
    dpi : float
        Scan resolution, dots per inch (``px_per_cm = dpi / 2.54``).
    background : str
        One of :data:`BACKGROUNDS`: ``"white"`` (scanner lid), ``"offwhite"`` (paper with a
        slight lighting gradient), ``"light-grey"`` (grey lid), ``"graph-paper"``, ``"blue"``
        (coloured card) or ``"black"`` (black cloth).
    grid_period_mm : float
        Graph paper only: the *minor* grid period. Heavier lines fall every 10 mm and medium
        ones every 5 mm wherever those are whole numbers of minor cells (otherwise a heavy line
        every fifth minor line), like printed 1 mm coordinate paper. The true period in pixels
        is reported as :attr:`SyntheticScan.grid_period_px`.
    rotation_deg : float
        Orientation of the leaf on the page: 0 = tip up, positive = counter-clockwise on
        screen.
    margin_cm : float
        Clear background around the leaf's bounding box on every side.
    blur_px : float
        Standard deviation of the optical Gaussian blur, pixels (0 = none).
    jpeg_quality : int or None
        JPEG quality (1-100) of a compression round trip, None for none.
    noise_std : float
        Standard deviation of the Gaussian sensor noise, 8-bit units.
    dust : int
        Number of dust specks and fibres scattered on the background (never on the leaf).
    shadow : bool
        Whether the leaf casts a soft drop shadow (down and to the right) on the background.
    """

    dpi: float = 150.0
    background: str = "white"
    grid_period_mm: float = 1.0
    rotation_deg: float = 0.0
    margin_cm: float = 2.0
    blur_px: float = 0.7
    jpeg_quality: int | None = None
    noise_std: float = 2.0
    dust: int = 0
    shadow: bool = False

    def __post_init__(self) -> None:
        _check_positive(self.dpi, "dpi")
        _check_choice(self.background, "background", BACKGROUNDS)
        _check_positive(self.grid_period_mm, "grid_period_mm")
        if not math.isfinite(self.rotation_deg):
            raise ValueError(f"rotation_deg: must be finite, got {self.rotation_deg!r}")
        _check_non_negative(self.margin_cm, "margin_cm")
        _check_non_negative(self.blur_px, "blur_px")
        quality = self.jpeg_quality
        if quality is not None and (
            isinstance(quality, bool) or not isinstance(quality, int) or not 1 <= quality <= 100
        ):
            raise ValueError(f"jpeg_quality: must be None or an integer 1-100, got {quality!r}")
        _check_non_negative(self.noise_std, "noise_std")
        if isinstance(self.dust, bool) or not isinstance(self.dust, int) or self.dust < 0:
            raise ValueError(f"dust: must be an integer >= 0, got {self.dust!r}")


@dataclass(frozen=True, eq=False)
class SyntheticScan:
    """A synthetic scan and the exact truth about the leaf in it.

    All ``*_px`` coordinates are continuous (row, col) pixel coordinates (pixel centres at
    integers); see the module docstring for the conventions.

    Attributes
    ----------
    image_rgb : ndarray of uint8, shape (H, W, 3)
        The scan.
    mask : ndarray of bool, shape (H, W)
        True leaf tissue (blade and petiole; insect holes are False): the pixels more than half
        covered by it. A pointed tip is thinner than a pixel near its end, so the mask stops
        short of it (at 150 dpi by 0.02-0.07 cm depending on the shape); the lengths below
        are the polygon's.
    blade_mask : ndarray of bool, shape (H, W)
        Blade tissue only (holes False, petiole False outside the blade outline).
    px_per_cm : float
        ``dpi / 2.54``.
    outline_px : ndarray, shape (N, 2)
        Outer boundary of blade and petiole together, counter-clockwise in image view, not
        closed (the first point is not repeated), starting at the vertex nearest the base.
    blade_outline_px : ndarray, shape (M, 2)
        The blade outline alone, counter-clockwise in image view, not closed, starting at the
        tip.
    petiole_centreline_px : ndarray, shape (K, 2)
        The petiole centreline from its free end (the base) to the junction; shape (0, 2)
        when there is no petiole.
    junction_px, base_px, tip_px : tuple of float
        Where the petiole meets the blade, the petiole's free end (the junction when there is
        no petiole) and the blade tip.
    tissue_area_cm2 : float
        Exact area of the tissue (blade + petiole, holes excluded).
    filled_area_cm2 : float
        Exact area inside :attr:`outline_px` (holes filled).
    blade_area_cm2 : float
        Exact area of the blade tissue (holes excluded).
    blade_length_cm, blade_width_cm, petiole_length_cm : float
        The true dimensions (equal to the :class:`LeafSpec`'s).
    grid_period_px : float or None
        True minor grid period in pixels on graph paper (the grid is aligned with the image
        axes), else None.
    holes_px : ndarray, shape (n_holes, 3)
        Each insect hole's centre row, centre col and mean radius, pixels.
    leaf, scan : LeafSpec, ScanSpec
        The specifications the scan was made from.
    """

    image_rgb: NDArray[np.uint8]
    mask: BoolArray
    blade_mask: BoolArray
    px_per_cm: float
    outline_px: FloatArray
    blade_outline_px: FloatArray
    petiole_centreline_px: FloatArray
    junction_px: tuple[float, float]
    base_px: tuple[float, float]
    tip_px: tuple[float, float]
    tissue_area_cm2: float
    filled_area_cm2: float
    blade_area_cm2: float
    blade_length_cm: float
    blade_width_cm: float
    petiole_length_cm: float
    grid_period_px: float | None
    holes_px: FloatArray
    leaf: LeafSpec
    scan: ScanSpec

    @property
    def dpi(self) -> float:
        """Scan resolution in dots per inch."""
        return self.px_per_cm * CM_PER_INCH

    def truth(self) -> dict[str, object]:
        """The scalar truth and the specs as plain JSON-able values.

        Returns
        -------
        dict
            Keys ``dpi``, ``px_per_cm``, ``tissue_area_cm2``, ``filled_area_cm2``,
            ``blade_area_cm2``, ``blade_length_cm``, ``blade_width_cm``,
            ``petiole_length_cm``, ``grid_period_px``, ``junction_px``, ``base_px``,
            ``tip_px``, ``holes_px``, ``leaf`` and ``scan`` (the specs as dicts).
        """
        return {
            "dpi": self.dpi,
            "px_per_cm": self.px_per_cm,
            "tissue_area_cm2": self.tissue_area_cm2,
            "filled_area_cm2": self.filled_area_cm2,
            "blade_area_cm2": self.blade_area_cm2,
            "blade_length_cm": self.blade_length_cm,
            "blade_width_cm": self.blade_width_cm,
            "petiole_length_cm": self.petiole_length_cm,
            "grid_period_px": self.grid_period_px,
            "junction_px": list(self.junction_px),
            "base_px": list(self.base_px),
            "tip_px": list(self.tip_px),
            "holes_px": self.holes_px.tolist(),
            "leaf": dict(vars(self.leaf)),
            "scan": dict(vars(self.scan)),
        }


_DEFAULT_LEAF: Final = LeafSpec()
_DEFAULT_SCAN: Final = ScanSpec()


# ----------------------------------------------------------------------------------------------
# Leaf geometry in the leaf frame (u along the midrib, v across), cm
# ----------------------------------------------------------------------------------------------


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


@dataclass(frozen=True)
class _LeafGeometry:
    """The leaf in its own frame (cm)."""

    blade: Polygon  # blade outline, no holes
    holes: list[Polygon]
    hole_circles: FloatArray  # (n, 3): u, v, mean radius
    petiole: Polygon | None
    centreline: FloatArray  # (K, 2) junction -> base, (0, 2) without petiole
    veins: list[tuple[Polygon, float]]
    tip: tuple[float, float]


def _blade_ring(leaf: LeafSpec) -> tuple[FloatArray, FloatArray, FloatArray]:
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
    if half[:, 0].max() > length * (1 + 1e-9):  # pragma: no cover - guards the shape design
        raise AssertionError("the blade tip is not the blade's furthest point along the midrib")
    plus = half * np.array([1.0, 1.0 + _ASYMMETRY])
    minus = half * np.array([1.0, -(1.0 - _ASYMMETRY)])
    ring = np.concatenate([plus, minus[-2:0:-1]])
    return ring, plus, lobe_tips * np.array([1.0, 1.0 + _ASYMMETRY])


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
    sides = (1.0, -(1.0 - _ASYMMETRY) / (1.0 + _ASYMMETRY))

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


def _leaf_geometry(leaf: LeafSpec, rng: np.random.Generator) -> _LeafGeometry:
    ring, plus_half, lobe_tips = _blade_ring(leaf)
    blade = Polygon(ring)
    if not blade.is_valid:  # pragma: no cover - guards the shape design
        raise AssertionError(f"the {leaf.shape} blade outline is not a simple polygon")
    petiole, centreline = _petiole(leaf, leaf.blade_length_cm)
    holes, circles = _place_holes(leaf, blade, rng)
    return _LeafGeometry(
        blade=blade,
        holes=holes,
        hole_circles=circles,
        petiole=petiole,
        centreline=centreline,
        veins=_veins(leaf, plus_half, lobe_tips),
        tip=(leaf.blade_length_cm, 0.0),
    )


# ----------------------------------------------------------------------------------------------
# Exact anti-aliased rasterisation
# ----------------------------------------------------------------------------------------------


def _coverage(
    rings: Sequence[FloatArray], shape: tuple[int, int], subrows: int = _SUBROWS
) -> Float32Array:
    """Fraction of each pixel covered by the region the rings bound (even-odd rule).

    Along each of ``subrows`` horizontal sample lines per pixel row, the region's spans are
    found exactly and each pixel receives the exact length of span inside it; the sample lines
    are then averaged. Rings are (n, 2) (row, col) arrays, closed implicitly.
    """
    height, width = shape
    ks: list[NDArray[np.int64]] = []
    xs: list[FloatArray] = []
    n_sub = height * subrows
    for ring in rings:
        r0, c0 = ring[:, 0], ring[:, 1]
        r1, c1 = np.roll(r0, -1), np.roll(c0, -1)
        lo, hi = np.minimum(r0, r1), np.maximum(r0, r1)
        # Sub-row k has its centre at row -0.5 + (k + 0.5) / subrows; an edge covers the
        # sub-rows whose centres lie in [lo, hi) (the half-open rule counts shared vertices once).
        k_lo = np.clip(np.ceil((lo + 0.5) * subrows - 0.5), 0, n_sub).astype(np.int64)
        k_hi = np.clip(np.ceil((hi + 0.5) * subrows - 0.5), 0, n_sub).astype(np.int64)
        counts = np.maximum(k_hi - k_lo, 0)
        total = int(counts.sum())
        if total == 0:
            continue
        edge = np.repeat(np.arange(len(r0)), counts)
        offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        k = k_lo[edge] + offsets
        y = -0.5 + (k + 0.5) / subrows
        t = (y - r0[edge]) / (r1[edge] - r0[edge])
        ks.append(k)
        xs.append(c0[edge] + t * (c1[edge] - c0[edge]))
    out = np.zeros((height, width), dtype=np.float32)
    if not ks:
        return out
    k = np.concatenate(ks)
    x = np.concatenate(xs)
    order = np.lexsort((x, k))
    k, x = k[order], x[order]
    k_a, x_a, x_b = k[0::2], x[0::2], x[1::2]
    # Exact 1-D coverage of each span [x_a, x_b] by a difference array: the part of pixel j
    # left of a point p is clip(p + 0.5 - j, 0, 1).
    stride = width + 2
    row = k_a // subrows
    idx_parts: list[NDArray[np.int64]] = []
    val_parts: list[FloatArray] = []
    for point, sign in ((x_b, 1.0), (x_a, -1.0)):
        p = np.clip(point, -0.5, width - 0.5) + 0.5
        j = np.floor(p).astype(np.int64)
        f = p - j
        idx_parts += [row * stride + j, row * stride + j + 1]
        val_parts += [sign * (f - 1.0), sign * -f]
    diff = np.bincount(
        np.concatenate(idx_parts),
        weights=np.concatenate(val_parts) / subrows,
        minlength=height * stride,
    ).reshape(height, stride)
    np.clip(np.cumsum(diff, axis=1)[:, :width], 0.0, 1.0, out=out)
    return out


def _polygon_rings(geometry: Polygon) -> list[FloatArray]:
    """Exterior and interior rings of a (multi)polygon as (n, 2) arrays, not closed."""
    rings: list[FloatArray] = []
    for part in getattr(geometry, "geoms", [geometry]):
        for ring in [part.exterior, *part.interiors]:
            rings.append(np.asarray(ring.coords, dtype=np.float64)[:-1])
    return rings


def _coverage_of(geometry: Polygon, shape: tuple[int, int]) -> Float32Array:
    return _coverage(_polygon_rings(geometry), shape)


def _max_coverage_windowed(
    geometries: Sequence[tuple[Polygon, float]], shape: tuple[int, int]
) -> Float32Array:
    """Maximum of many small polygons' weighted coverages, each rasterised in its own window."""
    out = np.zeros(shape, dtype=np.float32)
    height, width = shape
    for geometry, weight in geometries:
        min_r, min_c, max_r, max_c = geometry.bounds
        r0, c0 = max(0, math.floor(min_r) - 1), max(0, math.floor(min_c) - 1)
        r1, c1 = min(height, math.ceil(max_r) + 2), min(width, math.ceil(max_c) + 2)
        if r1 <= r0 or c1 <= c0:
            continue
        rings = [ring - np.array([r0, c0]) for ring in _polygon_rings(geometry)]
        tile = _coverage(rings, (r1 - r0, c1 - c0))
        np.maximum(out[r0:r1, c0:c1], weight * tile, out=out[r0:r1, c0:c1])
    return out


# ----------------------------------------------------------------------------------------------
# Textures
# ----------------------------------------------------------------------------------------------


def _smooth_noise(
    rng: np.random.Generator, shape: tuple[int, int], scale_px: float
) -> Float32Array:
    """Zero-mean, unit-std random field with features about ``scale_px`` across."""
    height, width = shape
    if scale_px <= 4.0:
        white = rng.standard_normal(shape, dtype=np.float32)
        field = cv2.GaussianBlur(white, (0, 0), max(scale_px / 2.0, 0.3))
    else:
        step = scale_px
        grid = rng.standard_normal(
            (math.ceil(height / step) + 4, math.ceil(width / step) + 4), dtype=np.float32
        )
        # Smooth on the coarse grid (cheap at any scale), then interpolate up.
        grid = np.asarray(cv2.GaussianBlur(grid, (0, 0), 0.8), dtype=np.float32)
        big = cv2.resize(
            grid,
            (round(grid.shape[1] * step), round(grid.shape[0] * step)),
            interpolation=cv2.INTER_CUBIC,
        )
        off = round(2 * step)
        field = big[off : off + height, off : off + width]
    field = field - field.mean()
    std = float(field.std())
    out: Float32Array = (field / std if std > 0 else field).astype(np.float32)
    return out


def _mix(a: Float32Array | RGB, b: Float32Array | RGB, t: Float32Array) -> Float32Array:
    """Per-pixel linear blend of two colours or colour images, ``t`` of shape (H, W)."""
    a_ = np.asarray(a, dtype=np.float32)
    b_ = np.asarray(b, dtype=np.float32)
    out: Float32Array = a_ + (b_ - a_) * t[..., None]
    return out


# Leaf colours, 8-bit sRGB: lamina, its mottled alternative, veins (paler: veins are
# thicker and less green than the lamina in scans), petiole, necrotic rims of holes.
_LEAF_PALETTES: Final[dict[str, dict[str, RGB]]] = {
    "green": {
        "blade": (50, 84, 40),
        "alt": (78, 106, 44),
        "vein": (150, 166, 92),
        "petiole": (112, 128, 62),
        "necrosis": (120, 92, 46),
    },
    "yellow": {
        "blade": (214, 184, 68),
        "alt": (196, 158, 48),
        "vein": (232, 214, 136),
        "petiole": (196, 168, 84),
        "necrosis": (140, 100, 50),
    },
    "autumn-red": {
        "blade": (166, 42, 32),
        "alt": (196, 86, 38),
        "vein": (214, 138, 82),
        "petiole": (150, 60, 36),
        "necrosis": (90, 50, 30),
    },
    "brown": {
        "blade": (124, 88, 52),
        "alt": (146, 108, 62),
        "vein": (172, 136, 92),
        "petiole": (110, 80, 48),
        "necrosis": (70, 50, 32),
    },
    "near-black": {
        "blade": (30, 26, 32),
        "alt": (44, 34, 38),
        "vein": (70, 58, 54),
        "petiole": (50, 42, 40),
        "necrosis": (90, 72, 54),
    },
}


def _leaf_texture(
    geometry_px: _PixelGeometry,
    cov_blade_filled: Float32Array,
    mask: BoolArray,
    leaf: LeafSpec,
    px_per_cm: float,
    rng: np.random.Generator,
) -> Float32Array:
    """The leaf's colour everywhere (only used where there is tissue)."""
    shape = mask.shape
    palette = _LEAF_PALETTES[leaf.colour]
    mottle = _smooth_noise(rng, shape, 0.7 * px_per_cm)
    patch = _smooth_noise(rng, shape, 0.18 * px_per_cm)
    grain = _smooth_noise(rng, shape, 1.2)
    reticulum = _smooth_noise(rng, shape, 0.09 * px_per_cm)

    blade = _mix(palette["blade"], palette["alt"], np.clip(0.35 + 0.16 * mottle, 0.0, 1.0))
    blade *= (1.0 + 0.03 * patch + 0.02 * grain)[..., None]
    # Fine vein network: the zero set of a band-limited random field looks like areoles.
    net = np.exp(-((reticulum / 0.22) ** 2)).astype(np.float32)
    blade = _mix(blade, palette["vein"], 0.1 * net)
    veins = _max_coverage_windowed(geometry_px.veins, shape) * cov_blade_filled
    blade = _mix(blade, palette["vein"], veins)
    # A pressed leaf is still folded slightly along its midrib, so its two halves catch the
    # scanner's light a little differently.
    rows, cols = np.mgrid[0 : shape[0], 0 : shape[1]].astype(np.float32)
    across = geometry_px.across
    v_cm = (
        (rows - geometry_px.junction[0]) * across[0] + (cols - geometry_px.junction[1]) * across[1]
    ) / px_per_cm
    blade *= (1.0 + 0.035 * np.tanh(v_cm / 0.4))[..., None]
    # A slightly darker rim where the lamina curls at the margin.
    inside = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    rim = np.exp(-inside / max(0.03 * px_per_cm, 0.8)).astype(np.float32)
    blade *= (1.0 - 0.14 * rim)[..., None]
    for row, col, radius in geometry_px.holes:
        r0, r1 = max(0, int(row - 2 * radius)), min(shape[0], int(row + 2 * radius) + 2)
        c0, c1 = max(0, int(col - 2 * radius)), min(shape[1], int(col + 2 * radius) + 2)
        rr, cc = np.mgrid[r0:r1, c0:c1]
        rho = np.hypot(rr - row, cc - col).astype(np.float32)
        ring = np.exp(-np.maximum(rho - radius, 0.0) / max(0.04 * px_per_cm, 0.7))
        blade[r0:r1, c0:c1] = _mix(blade[r0:r1, c0:c1], palette["necrosis"], 0.75 * ring)

    petiole = np.broadcast_to(np.asarray(palette["petiole"], np.float32), (*shape, 3)).copy()
    centreline = geometry_px.centreline
    if len(centreline) > 1:
        # Shade the petiole as a cylinder: lighter along its axis, darker at its sides.
        line = np.full(shape, 255, dtype=np.uint8)
        pts = np.round(centreline[:, ::-1] * 16).astype(np.int32)
        cv2.polylines(line, [pts], False, 0, 1, cv2.LINE_8, shift=4)
        axis_dist = cv2.distanceTransform(line, cv2.DIST_L2, 5)
        half = max(0.5 * leaf.petiole_width_cm * px_per_cm, 1.0)
        shade = 1.08 - 0.32 * np.clip(axis_dist / half, 0.0, 1.0) ** 2
        petiole *= (shade * (1.0 + 0.03 * grain))[..., None]
        petiole = _mix(petiole, palette["vein"], 0.2 * np.exp(-((axis_dist / half) ** 2) * 4))
    texture = _mix(petiole, blade, cov_blade_filled)
    return texture


def _line_coverage_1d(n: int, period: float, width: float, phase: float) -> Float32Array:
    """Coverage of pixels 0..n-1 by lines ``width`` wide centred at ``phase + k * period``."""
    j = np.arange(n, dtype=np.float64)
    nearest = np.round((j - phase) / period)
    cover = np.zeros(n)
    for dk in (-1.0, 0.0, 1.0):
        centre = phase + (nearest + dk) * period
        lo = np.maximum(j - 0.5, centre - width / 2)
        hi = np.minimum(j + 0.5, centre + width / 2)
        cover += np.maximum(hi - lo, 0.0)
    out: Float32Array = np.clip(cover, 0.0, 1.0).astype(np.float32)
    return out


def _graph_paper(
    shape: tuple[int, int], px_per_cm: float, period_mm: float, rng: np.random.Generator
) -> tuple[Float32Array, float]:
    """White paper printed with a light cyan-green grid; returns the image and minor period."""
    height, width = shape
    px_per_mm = px_per_cm / 10.0
    period = period_mm * px_per_mm
    ratio_major = GRID_MAJOR_MM / period_mm
    every_major = round(ratio_major) if abs(ratio_major - round(ratio_major)) < 1e-9 else 5
    ratio_mid = GRID_MID_MM / period_mm
    every_mid = round(ratio_mid) if abs(ratio_mid - round(ratio_mid)) < 1e-9 else 0
    if every_major < 2:
        every_major = 0
    if every_mid < 2 or (every_major and every_mid >= every_major):
        every_mid = 0
    # (period multiple, line width mm, ink opacity) for minor, medium and major lines
    styles = [(1, 0.09, 0.5)]
    if every_mid:
        styles.append((every_mid, 0.15, 0.62))
    if every_major:
        styles.append((every_major, 0.26, 0.78))
    alphas = []
    for axis_len in (height, width):
        phase = float(rng.uniform(0.0, period * max(every_major, 1)))
        alpha = np.zeros(axis_len, dtype=np.float32)
        for multiple, line_mm, opacity in styles:
            cover = _line_coverage_1d(
                axis_len, period * multiple, max(line_mm * px_per_mm, 0.05), phase
            )
            alpha = np.maximum(alpha, opacity * cover)
        alphas.append(alpha)
    alpha_rows, alpha_cols = alphas
    ink_alpha = 1.0 - (1.0 - alpha_rows[:, None]) * (1.0 - alpha_cols[None, :])
    ink_alpha *= 1.0 + 0.08 * _smooth_noise(rng, shape, 0.5 * px_per_cm)  # uneven printing
    paper = _plain(shape, (247.0, 247.0, 241.0), px_per_cm, rng, fibre=1.2, cloud=1.5)
    image = _mix(paper, (86.0, 168.0, 158.0), np.clip(ink_alpha, 0.0, 1.0))
    return image, period


def _plain(
    shape: tuple[int, int],
    colour: RGB,
    px_per_cm: float,
    rng: np.random.Generator,
    *,
    fibre: float,
    cloud: float,
) -> Float32Array:
    """A flat colour with fine fibre texture and faint large-scale unevenness."""
    texture = fibre * _smooth_noise(rng, shape, 1.3) + cloud * _smooth_noise(
        rng, shape, 3.0 * px_per_cm
    )
    base = np.asarray(colour, dtype=np.float32)
    out: Float32Array = base[None, None, :] + texture[..., None]
    return out


def _background(
    kind: str, shape: tuple[int, int], px_per_cm: float, period_mm: float, rng: np.random.Generator
) -> tuple[Float32Array, float | None]:
    """The page the leaf lies on, float 8-bit RGB, and the grid period (graph paper only)."""
    height, width = shape
    if kind == "graph-paper":
        image, period = _graph_paper(shape, px_per_cm, period_mm, rng)
    elif kind == "white":
        image, period = _plain(shape, (243, 244, 241), px_per_cm, rng, fibre=1.0, cloud=1.5), None
    elif kind == "offwhite":
        image = _plain(shape, (234, 228, 212), px_per_cm, rng, fibre=1.5, cloud=2.0)
        angle = rng.uniform(0, 2 * np.pi)
        rr, cc = np.mgrid[0:height, 0:width].astype(np.float32)
        ramp = (math.cos(angle) * cc / width + math.sin(angle) * rr / height) * 8.0
        image += (ramp - ramp.mean())[..., None]
        period = None
    elif kind == "light-grey":
        image = _plain(shape, (198, 200, 198), px_per_cm, rng, fibre=2.2, cloud=4.0)
        period = None
    elif kind == "blue":
        image = _plain(shape, (26, 72, 168), px_per_cm, rng, fibre=2.0, cloud=1.0)
        light = 1.0 + 0.06 * _smooth_noise(rng, shape, 4.0 * px_per_cm)
        image *= light[..., None]
        period = None
    elif kind == "black":
        # Black cloth: a faint weave plus fuzzy fibres and uneven pile.
        image = _plain(shape, (19, 19, 21), px_per_cm, rng, fibre=2.5, cloud=2.5)
        rr, cc = np.mgrid[0:height, 0:width].astype(np.float32)
        weave_px = max(0.045 * px_per_cm, 2.2)
        weave = np.sin(2 * np.pi * rr / weave_px) * np.sin(2 * np.pi * cc / weave_px)
        image += (1.6 * weave)[..., None]
        lint = np.maximum(_smooth_noise(rng, shape, 1.5) - 2.2, 0.0) * 10.0
        image += lint[..., None]
        period = None
    else:  # pragma: no cover - checked by ScanSpec
        raise ValueError(f"unknown background {kind!r}")
    # Flatbed scanners leave faint streaks along the scan direction (one CCD cell per column).
    image += (0.5 * rng.standard_normal(width).astype(np.float32))[None, :, None]
    return image, period


def _dust(
    image: Float32Array,
    keep_out: BoolArray,
    count: int,
    px_per_cm: float,
    rng: np.random.Generator,
) -> None:
    """Scatter dust specks and short fibres on the background, in place, clear of the leaf.

    Every speck or fibre stays at least 0.1 cm from the leaf, so the tissue's edge is clean.
    """
    height, width = keep_out.shape
    clearance = cv2.distanceTransform((~keep_out).astype(np.uint8), cv2.DIST_L2, 5)
    if count == 0 or float(clearance.max()) <= 0.2 * px_per_cm:
        return
    light_page = float(image.mean()) > 110.0
    dark = np.zeros((height, width), dtype=np.uint8)
    bright = np.zeros((height, width), dtype=np.uint8)
    placed = 0
    for _ in range(200 * count):
        if placed == count:
            break
        speck = rng.random() < 0.75
        length_px = 0.0 if speck else float(rng.uniform(0.1, 0.5)) * px_per_cm
        row, col = int(rng.integers(height)), int(rng.integers(width))
        if clearance[row, col] < length_px + 0.15 * px_per_cm:
            continue
        placed += 1
        layer = dark if (rng.random() < 0.85) == light_page else bright
        strength = int(rng.uniform(90, 230))
        if speck:
            radius = rng.uniform(0.4, 1.6) * max(px_per_cm / 59.0, 0.5)
            centre = (col * 16, row * 16)
            cv2.circle(layer, centre, max(1, round(radius * 16)), strength, -1, cv2.LINE_AA, 4)
        else:  # a hair or fibre: a thin, faint, gently wandering curve
            n = 12
            heading = rng.uniform(0, 2 * np.pi)
            pts = [(float(col), float(row))]
            for _ in range(n):
                heading += rng.normal(0, 0.25)
                x, y = pts[-1]
                pts.append(
                    (x + length_px / n * math.cos(heading), y + length_px / n * math.sin(heading))
                )
            poly = np.round(np.array(pts) * 16).astype(np.int32)
            cv2.polylines(layer, [poly], False, strength // 2, 1, cv2.LINE_AA, shift=4)
    d = dark.astype(np.float32) / 255.0
    b = bright.astype(np.float32) / 255.0
    image *= (1.0 - 0.75 * d)[..., None]
    image += ((230.0 - image) * 0.8 * b[..., None]).clip(min=0.0)


# ----------------------------------------------------------------------------------------------
# Leaf frame -> page
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _PixelGeometry:
    """The leaf geometry in (row, col) pixel coordinates."""

    tissue: Polygon
    blade: Polygon
    blade_tissue: Polygon
    petiole: Polygon | None
    centreline: FloatArray
    veins: list[tuple[Polygon, float]]
    holes: FloatArray
    tip: tuple[float, float]
    junction: tuple[float, float]
    across: tuple[float, float]  # unit (row, col) vector along +v


class _Placement:
    """Rigid map from the leaf frame (u, v cm) to continuous pixel coordinates (row, col)."""

    def __init__(self, rotation_deg: float, px_per_cm: float) -> None:
        alpha = math.radians(90.0 + rotation_deg)
        self.cos, self.sin = math.cos(alpha), math.sin(alpha)
        self.px_per_cm = px_per_cm
        self.offset = (0.0, 0.0)  # (row, col) of the leaf origin

    def page(self, uv: FloatArray) -> FloatArray:
        """Leaf frame -> page (x right, y up), cm."""
        u, v = uv[..., 0], uv[..., 1]
        # u points along angle alpha on screen, v 90 degrees clockwise from it.
        x = u * self.cos + v * self.sin
        y = u * self.sin - v * self.cos
        return np.stack([x, y], axis=-1)

    def to_px(self, uv: FloatArray) -> FloatArray:
        xy = self.page(uv)
        rows = self.offset[0] - xy[..., 1] * self.px_per_cm
        cols = self.offset[1] + xy[..., 0] * self.px_per_cm
        return np.stack([rows, cols], axis=-1)

    def polygon_px(self, polygon: Polygon) -> Polygon:
        return shapely.transform(polygon, self.to_px)


def _ring_start(ring: FloatArray, target: tuple[float, float]) -> FloatArray:
    """Rotate a ring so that it starts at the vertex nearest ``target``."""
    i = int(np.argmin(np.hypot(ring[:, 0] - target[0], ring[:, 1] - target[1])))
    return np.roll(ring, -i, axis=0)


def _exterior_ccw(polygon: Polygon) -> FloatArray:
    """Exterior ring, counter-clockwise in image view (positive (row, col) shoelace), open."""
    ring = np.asarray(orient(polygon, sign=1.0).exterior.coords, dtype=np.float64)[:-1]
    return ring


# ----------------------------------------------------------------------------------------------
# Public API
# ----------------------------------------------------------------------------------------------


def synthesize_scan(
    leaf: LeafSpec = _DEFAULT_LEAF,
    scan: ScanSpec = _DEFAULT_SCAN,
    *,
    rng: np.random.Generator | int | None = None,
) -> SyntheticScan:
    """Make a synthetic flatbed scan of a leaf whose geometry is known exactly.

    The blade is a dense analytic polygon (an ovate, elliptic, lanceolate, cordate, palmate
    or serrate outline, see :class:`LeafSpec`), the petiole a flat-ended band around a curved
    centreline; they are placed on the page (:class:`ScanSpec`), rasterised with exact pixel
    coverage (anti-aliased edges), textured (lamina colour and mottling, paler veins, a fine
    vein network, necrotic rims round the holes, a shaded petiole) and laid on the background.
    The scanner's defects follow in the order they arise: drop shadow, dust, optical blur,
    sensor noise, JPEG compression.

    Parameters
    ----------
    leaf : LeafSpec
        The leaf (defaults to a 10 x 6 cm ovate blade on a 4 cm petiole, the size of the
        paper's *Cornus walteri* leaf, Lin & He 2007 §1).
    scan : ScanSpec
        Resolution, background and defects.
    rng : numpy.random.Generator, int or None, keyword-only
        Source of randomness (hole positions, textures, grid phase, dust, noise), passed to
        :func:`numpy.random.default_rng`. The same seed gives the same scan.

    Returns
    -------
    SyntheticScan
        The image and the exact truth: masks, outlines, key points, areas and lengths.

    Raises
    ------
    ValueError
        If the holes cannot be fitted into the blade.

    Examples
    --------
    >>> s = synthesize_scan(LeafSpec(holes=2), ScanSpec(dpi=100, background="black"), rng=0)
    >>> s.image_rgb.dtype, s.mask.shape == s.image_rgb.shape[:2]
    (dtype('uint8'), True)
    >>> round(s.blade_length_cm, 6), round(s.px_per_cm, 3)
    (10.0, 39.37)
    """
    rng = np.random.default_rng(rng)
    px_per_cm = scan.dpi / CM_PER_INCH
    geometry = _leaf_geometry(leaf, rng)

    blade_tissue_cm = geometry.blade
    for hole in geometry.holes:
        blade_tissue_cm = blade_tissue_cm.difference(hole)
    tissue_cm = blade_tissue_cm
    if geometry.petiole is not None:
        tissue_cm = shapely.union(blade_tissue_cm, geometry.petiole)
    if tissue_cm.geom_type != "Polygon":  # pragma: no cover - guards the geometry design
        raise AssertionError("the petiole does not join the blade")

    # Lay the leaf on the page: bounding box plus margins.
    placement = _Placement(scan.rotation_deg, px_per_cm)
    page = placement.page(np.asarray(tissue_cm.exterior.coords))
    x_min, y_min = page.min(axis=0)
    x_max, y_max = page.max(axis=0)
    margin = scan.margin_cm
    height = math.ceil((y_max - y_min + 2 * margin) * px_per_cm) + 1
    width = math.ceil((x_max - x_min + 2 * margin) * px_per_cm) + 1
    placement.offset = ((y_max + margin) * px_per_cm, (margin - x_min) * px_per_cm)
    shape = (height, width)

    holes_px = np.zeros((len(geometry.hole_circles), 3))
    if len(geometry.hole_circles):
        holes_px[:, :2] = placement.to_px(geometry.hole_circles[:, :2])
        holes_px[:, 2] = geometry.hole_circles[:, 2] * px_per_cm
    junction = tuple(float(a) for a in placement.to_px(np.array([0.0, 0.0])))
    tip = tuple(float(a) for a in placement.to_px(np.asarray(geometry.tip)))
    centreline_px = placement.to_px(geometry.centreline)[::-1].copy()
    px = _PixelGeometry(
        tissue=placement.polygon_px(tissue_cm),
        blade=placement.polygon_px(geometry.blade),
        blade_tissue=placement.polygon_px(blade_tissue_cm),
        petiole=None if geometry.petiole is None else placement.polygon_px(geometry.petiole),
        centreline=centreline_px,
        veins=[(placement.polygon_px(v), w) for v, w in geometry.veins],
        holes=holes_px,
        tip=(tip[0], tip[1]),
        junction=(junction[0], junction[1]),
        # +v is (sin a, -cos a) on screen (x right, y up), i.e. (cos a, sin a) in (row, col).
        across=(placement.cos, placement.sin),
    )

    cov_tissue = _coverage_of(px.tissue, shape)
    cov_blade_tissue = _coverage_of(px.blade_tissue, shape)
    cov_blade_filled = _coverage_of(px.blade, shape)
    mask = cov_tissue > 0.5
    blade_mask = cov_blade_tissue > 0.5

    background, grid_period_px = _background(
        scan.background, shape, px_per_cm, scan.grid_period_mm, rng
    )
    if scan.shadow:
        shift = np.array([[1, 0, 0.05 * px_per_cm], [0, 1, 0.07 * px_per_cm]], dtype=np.float32)
        cast = cv2.warpAffine(cov_tissue, shift, (width, height))
        cast = cv2.GaussianBlur(cast, (0, 0), max(0.06 * px_per_cm, 0.5))
        background *= (1.0 - 0.32 * cast)[..., None]
    texture = _leaf_texture(px, cov_blade_filled, mask, leaf, px_per_cm, rng)
    image = _mix(background, texture, cov_tissue)
    if scan.dust:
        _dust(image, mask, scan.dust, px_per_cm, rng)
    if scan.blur_px > 0:
        image = np.asarray(cv2.GaussianBlur(image, (0, 0), scan.blur_px), dtype=np.float32)
    if scan.noise_std > 0:
        image += scan.noise_std * rng.standard_normal(image.shape, dtype=np.float32)
    image_u8 = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if scan.jpeg_quality is not None:
        buffer = io.BytesIO()
        Image.fromarray(image_u8, "RGB").save(buffer, "JPEG", quality=scan.jpeg_quality)
        buffer.seek(0)
        with Image.open(buffer) as decoded:
            image_u8 = np.asarray(decoded.convert("RGB")).copy()

    base = (
        (float(centreline_px[0, 0]), float(centreline_px[0, 1]))
        if len(centreline_px)
        else px.junction
    )
    return SyntheticScan(
        image_rgb=image_u8,
        mask=mask,
        blade_mask=blade_mask,
        px_per_cm=px_per_cm,
        outline_px=_ring_start(_exterior_ccw(px.tissue), base),
        blade_outline_px=_ring_start(_exterior_ccw(px.blade), px.tip),
        petiole_centreline_px=centreline_px,
        junction_px=px.junction,
        base_px=base,
        tip_px=px.tip,
        tissue_area_cm2=float(tissue_cm.area),
        filled_area_cm2=float(Polygon(tissue_cm.exterior).area),
        blade_area_cm2=float(blade_tissue_cm.area),
        blade_length_cm=float(leaf.blade_length_cm),
        blade_width_cm=float(leaf.blade_width_cm),
        petiole_length_cm=float(leaf.petiole_length_cm),
        grid_period_px=grid_period_px,
        holes_px=holes_px,
        leaf=leaf,
        scan=scan,
    )


def side_by_side(*scans: SyntheticScan) -> NDArray[np.uint8]:
    """The scans' pictures on one white page, left to right, top-aligned.

    Each leaf keeps its pixel coordinates shifted by the widths of the scans to its left
    (a multi-leaf page for :func:`~leafstudio.digitize.build.build_leaves` and ``pick``).
    """
    if not scans:
        raise ValueError("side_by_side: no scans")
    height = max(scan.image_rgb.shape[0] for scan in scans)
    columns = []
    for scan in scans:
        column = np.full((height, scan.image_rgb.shape[1], 3), 255, np.uint8)
        column[: scan.image_rgb.shape[0]] = scan.image_rgb
        columns.append(column)
    return np.concatenate(columns, axis=1)


def write_scan(
    scan: SyntheticScan,
    path: str | Path,
    *,
    dpi: float | None = None,
    jpeg_quality: int = 95,
    metadata: Mapping[str, str] | None = None,
) -> None:
    """Write a synthetic scan as an RGB PNG or JPEG with its DPI tag.

    Parameters
    ----------
    scan : SyntheticScan
        The scan to write.
    path : str or Path
        Destination; the suffix (``.png``, ``.jpg`` or ``.jpeg``) picks the format.
    dpi : float or None, keyword-only
        Resolution to record in the file (PNG ``pHYs``, JPEG JFIF density); None = the scan's
        own. Writing a different value makes a scan whose tag lies, as real ones sometimes do.
    jpeg_quality : int, keyword-only
        JPEG quality, 1-100 (JPEG only).
    metadata : mapping of str to str or None, keyword-only
        Text to embed: PNG text chunks, or a JPEG comment holding the mapping as JSON.

    Raises
    ------
    ValueError
        For an unsupported suffix or a non-positive dpi.

    Notes
    -----
    PNG stores resolution in whole pixels per metre and JFIF in whole dots per inch, so the
    tag reads back rounded (150 dpi -> 5906 px/m -> 150.01 dpi in PNG).
    """
    path = Path(path)
    dpi_value = scan.dpi if dpi is None else float(dpi)
    _check_positive(dpi_value, "dpi")
    image = Image.fromarray(np.ascontiguousarray(scan.image_rgb), "RGB")
    suffix = path.suffix.lower()
    if suffix == ".png":
        info = PngImagePlugin.PngInfo()
        for key, value in (metadata or {}).items():
            info.add_text(key, value)
        image.save(path, "PNG", dpi=(dpi_value, dpi_value), pnginfo=info, optimize=True)
    elif suffix in (".jpg", ".jpeg"):
        extra: dict[str, object] = {}
        if metadata:
            extra["comment"] = json.dumps(dict(metadata))
        image.save(path, "JPEG", dpi=(dpi_value, dpi_value), quality=jpeg_quality, **extra)
    else:
        raise ValueError(f"path: unsupported suffix {path.suffix!r} (use .png, .jpg or .jpeg)")
