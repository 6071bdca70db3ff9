"""What the scanner sees: the leaf's colours and texture, the page, dust and the drop shadow.

All images here are float32 8-bit RGB of shape (H, W, 3) (values may stray a little outside
0-255 until the scan is quantised), in the pixel convention of :mod:`leafstudio.testing`.
Every random feature is drawn from the ``rng`` passed in, in a fixed order, so a seed fixes
the picture.
"""

from __future__ import annotations

import math
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.testing.placement import PixelGeometry
from leafstudio.testing.raster import max_coverage_windowed
from leafstudio.testing.specs import LeafSpec

__all__ = [
    "GRID_MAJOR_MM",
    "GRID_MID_MM",
    "cast_shadow",
    "mix",
    "paint_background",
    "paint_leaf",
    "scatter_dust",
]

Float32Array = NDArray[np.float32]
BoolArray = NDArray[np.bool_]
RGB = tuple[float, float, float]

#: Graph paper: a heavier line every 10 mm (and a medium one every 5 mm where that is a whole
#: number of minor cells), as on printed 1 mm coordinate paper.
GRID_MAJOR_MM: Final = 10.0
GRID_MID_MM: Final = 5.0

# Graph paper's ink and paper colours (8-bit sRGB), by :data:`~leafstudio.testing.specs.GRID_INKS`.
_GRID_COLOURS: Final[dict[str, tuple[RGB, RGB]]] = {
    "cyan-green": ((86.0, 168.0, 158.0), (247.0, 247.0, 241.0)),
    "light-blue": ((200.0, 215.0, 235.0), (225.0, 225.0, 222.0)),
}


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


def mix(a: Float32Array | RGB, b: Float32Array | RGB, t: Float32Array) -> Float32Array:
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


def paint_leaf(
    geometry_px: PixelGeometry,
    cov_blade_filled: Float32Array,
    mask: BoolArray,
    leaf: LeafSpec,
    px_per_cm: float,
    rng: np.random.Generator,
) -> Float32Array:
    """The leaf's colour everywhere (only used where there is tissue).

    Parameters
    ----------
    geometry_px : PixelGeometry
        The leaf in pixel coordinates (veins, holes, petiole centreline, midrib frame).
    cov_blade_filled : ndarray of float32, shape (H, W)
        Pixel coverage of the blade outline with its holes filled: blade colour where 1,
        petiole colour where 0.
    mask : ndarray of bool, shape (H, W)
        The tissue mask; the lamina darkens towards its edge.
    leaf : LeafSpec
        Gives the palette (``colour``) and the petiole's width.
    px_per_cm : float
        Scan resolution (texture scales are in cm).
    rng : numpy.random.Generator
        Source of the mottling, patches, grain and fine vein network.

    Returns
    -------
    ndarray of float32, shape (H, W, 3)
        The leaf's colour, 8-bit units.
    """
    shape = mask.shape
    palette = _LEAF_PALETTES[leaf.colour]
    mottle = _smooth_noise(rng, shape, 0.7 * px_per_cm)
    patch = _smooth_noise(rng, shape, 0.18 * px_per_cm)
    grain = _smooth_noise(rng, shape, 1.2)
    reticulum = _smooth_noise(rng, shape, 0.09 * px_per_cm)

    blade = mix(palette["blade"], palette["alt"], np.clip(0.35 + 0.16 * mottle, 0.0, 1.0))
    blade *= (1.0 + 0.03 * patch + 0.02 * grain)[..., None]
    # Fine vein network: the zero set of a band-limited random field looks like areoles.
    net = np.exp(-((reticulum / 0.22) ** 2)).astype(np.float32)
    blade = mix(blade, palette["vein"], 0.1 * net)
    veins = max_coverage_windowed(geometry_px.veins, shape) * cov_blade_filled
    blade = mix(blade, palette["vein"], veins)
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
        blade[r0:r1, c0:c1] = mix(blade[r0:r1, c0:c1], palette["necrosis"], 0.75 * ring)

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
        petiole = mix(petiole, palette["vein"], 0.2 * np.exp(-((axis_dist / half) ** 2) * 4))
    texture = mix(petiole, blade, cov_blade_filled)
    return texture


def _line_coverage_1d(n: int, period: float, width: float, phase: float) -> Float32Array:
    """Coverage of pixels 0..n-1 by lines ``width`` wide centred at ``phase + k * period``."""
    return _line_coverage(np.arange(n, dtype=np.float64), period, width, phase)


def _line_coverage(
    j: NDArray[np.float64], period: float, width: float, phase: float
) -> Float32Array:
    """Coverage of unit pixels centred at positions ``j`` by lines ``width`` wide (any shape).

    The lines are centred at ``phase + k * period`` along the axis ``j`` is measured on.
    """
    nearest = np.round((j - phase) / period)
    cover = np.zeros(j.shape)
    for dk in (-1.0, 0.0, 1.0):
        centre = phase + (nearest + dk) * period
        lo = np.maximum(j - 0.5, centre - width / 2)
        hi = np.minimum(j + 0.5, centre + width / 2)
        cover += np.maximum(hi - lo, 0.0)
    out: Float32Array = np.clip(cover, 0.0, 1.0).astype(np.float32)
    return out


def _graph_paper(
    shape: tuple[int, int],
    px_per_cm: float,
    period_mm: float,
    rng: np.random.Generator,
    grid: tuple[str, float, float] = ("cyan-green", 1.0, 0.0),
) -> tuple[Float32Array, float]:
    """Paper printed with a grid; returns the image and the minor period (across the lines).

    ``grid`` is ``(ink, contrast, rotation_deg)`` (see
    :class:`~leafstudio.testing.specs.ScanSpec`'s ``grid_*`` fields): the ink and paper
    colours, the ink's opacity relative to full strength, and the grid's tilt.
    """
    ink_name, contrast, rotation_deg = grid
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
    if rotation_deg == 0.0:
        positions: list[NDArray[np.float64]] = [
            np.arange(height, dtype=np.float64)[:, None],
            np.arange(width, dtype=np.float64)[None, :],
        ]
    else:  # each pixel's position across either family of tilted lines
        turn = math.radians(rotation_deg)
        rr, cc = np.mgrid[0:height, 0:width].astype(np.float64)
        positions = [
            rr * math.cos(turn) + cc * math.sin(turn),
            cc * math.cos(turn) - rr * math.sin(turn),
        ]
    alphas = []
    for position in positions:
        phase = float(rng.uniform(0.0, period * max(every_major, 1)))
        alpha = np.zeros(position.shape, dtype=np.float32)
        for multiple, line_mm, opacity in styles:
            cover = _line_coverage(
                position, period * multiple, max(line_mm * px_per_mm, 0.05), phase
            )
            alpha = np.maximum(alpha, opacity * contrast * cover)
        alphas.append(alpha)
    alpha_rows, alpha_cols = alphas
    ink_alpha = 1.0 - (1.0 - alpha_rows) * (1.0 - alpha_cols)
    ink_alpha *= 1.0 + 0.08 * _smooth_noise(rng, shape, 0.5 * px_per_cm)  # uneven printing
    ink, paper_colour = _GRID_COLOURS[ink_name]
    paper = _plain(shape, paper_colour, px_per_cm, rng, fibre=1.2, cloud=1.5)
    image = mix(paper, ink, np.clip(ink_alpha, 0.0, 1.0))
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


def paint_background(
    kind: str,
    shape: tuple[int, int],
    px_per_cm: float,
    period_mm: float,
    rng: np.random.Generator,
    *,
    grid: tuple[str, float, float] = ("cyan-green", 1.0, 0.0),
) -> tuple[Float32Array, float | None]:
    """The page the leaf lies on, float 8-bit RGB, and the grid period (graph paper only).

    ``grid`` is graph paper's ``(ink, contrast, rotation_deg)``, as the ``grid_ink``,
    ``grid_contrast`` and ``grid_rotation_deg`` of
    :class:`~leafstudio.testing.specs.ScanSpec`; the period is measured across the lines.
    """
    height, width = shape
    if kind == "graph-paper":
        image, period = _graph_paper(shape, px_per_cm, period_mm, rng, grid)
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


def scatter_dust(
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


def cast_shadow(background: Float32Array, cov_tissue: Float32Array, px_per_cm: float) -> None:
    """Darken the page, in place, with the leaf's soft drop shadow (down and to the right).

    Parameters
    ----------
    background : ndarray of float32, shape (H, W, 3)
        The page, modified in place.
    cov_tissue : ndarray of float32, shape (H, W)
        The tissue's pixel coverage; the shadow is it shifted by (0.07, 0.05) cm (down,
        right), blurred by 0.06 cm, and takes off up to 32 % of the light.
    px_per_cm : float
        Scan resolution.
    """
    height, width = cov_tissue.shape
    shift = np.array([[1, 0, 0.05 * px_per_cm], [0, 1, 0.07 * px_per_cm]], dtype=np.float32)
    cast = cv2.warpAffine(cov_tissue, shift, (width, height))
    cast = cv2.GaussianBlur(cast, (0, 0), max(0.06 * px_per_cm, 0.5))
    background *= (1.0 - 0.32 * cast)[..., None]
