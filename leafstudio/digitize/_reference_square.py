"""A reference square of known side laid beside the leaves (for :mod:`.scale`).

:func:`find_reference_square` looks for the kind of calibration object ImageJ, pliman and
LeafMachine2 users put on the bed: a square of paper or card, white, black or grey, uniform,
not leaf-coloured, not touching the image border. In three steps:

1. **Candidates**, on every k-th pixel of every k-th row (about :data:`_WORK_PIXELS` in
   all). The bed's colour is the median of what is not leaf (the segmentation's ``leaf``
   mask, when given); pixels whose largest channel difference from it exceeds each of
   :data:`_LEVELS` are outlined (leaf pixels left out), and an outline is kept when its
   minimum-area rectangle is near square (sides within :data:`MAX_SIDE_RATIO`), filled
   (:data:`MIN_FILL`), a convex quadrilateral (``approxPolyDP``), off the image border and
   at least :data:`MIN_SIDE_PX` a side.
2. **Refinement** at the scan's resolution, in the candidate's neighbourhood: the square's
   colour (median inside) and the bed's (median of a ring round it) must differ by
   :data:`MIN_CONTRAST`; the inside must be uniform (:data:`MIN_UNIFORM` of it near the
   square's colour) and not green; and the square must lie on bed: :data:`MIN_BED` of what
   is round it, out to half its side, bed-coloured, leaves left out (a patch of a colour
   chart, whose neighbours are other patches, is no reference). Each pixel is projected on
   the line from bed to square colour and cut half-way (the mid-edge, whatever the blur);
   the piece under the candidate's centre is the square.
3. **Sides**: a line is fitted to each side of that piece's outline (its corners' rounding
   left out) and the four lines intersected; the quadrilateral is then grown by the offset
   that makes its area the piece's pixel count (an outline runs through the centres of the
   edge pixels, half a pixel inside the edge). The side is the mean of the four, to a fraction
   of a pixel.

The best candidate (the most square and the fullest) wins. Everything is in the scan's
pixels; corners are ``(row, col)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MAX_SIDE_RATIO",
    "MIN_BED",
    "MIN_CONTRAST",
    "MIN_FILL",
    "MIN_SIDE_PX",
    "MIN_UNIFORM",
    "ReferenceSquare",
    "find_reference_square",
]

#: Most pixels the candidates are looked for on.
_WORK_PIXELS: Final[int] = 300_000
#: Largest-channel differences from the bed colour at which candidates are outlined.
_LEVELS: Final[tuple[int, ...]] = (40, 80, 140)
#: Smallest side of a square found, in the scan's pixels.
MIN_SIDE_PX: Final[float] = 16.0
#: Largest ratio of a square's longest side to its shortest (a print, a slanted camera).
MAX_SIDE_RATIO: Final[float] = 1.15
#: Least fraction of its quadrilateral a square's outline fills.
MIN_FILL: Final[float] = 0.9
#: Least distance between the square's colour and the bed's, in 8-bit RGB units.
MIN_CONTRAST: Final[float] = 50.0
#: Least fraction of the square's inside within a quarter of the contrast of its colour.
MIN_UNIFORM: Final[float] = 0.95
#: Least fraction of the bed round a square (out to its own size away) of the bed's colour.
MIN_BED: Final[float] = 0.9
#: Largest side of a square, as a fraction of the image's shorter side.
_MAX_SIDE_FRACTION: Final[float] = 0.5


@dataclass(frozen=True)
class ReferenceSquare:
    """A reference square found in a scan.

    Attributes
    ----------
    side_px : float
        The mean of its four sides, in the scan's pixels.
    sides_px : tuple of 4 floats
        Each side, in order round the square.
    corners_px : ndarray, shape (4, 2)
        Its corners, ``(row, col)`` in the scan's pixels, in order round the square.
    colour : tuple of 3 floats
        Its median RGB colour (8-bit units).
    contrast : float
        The distance between its colour and the bed's round it (8-bit RGB units).
    """

    side_px: float
    sides_px: tuple[float, float, float, float]
    corners_px: NDArray[np.float64]
    colour: tuple[float, float, float]
    contrast: float


def find_reference_square(
    rgb: NDArray[np.uint8],
    leaf: NDArray[np.bool_] | None = None,
    mask_factor: int = 1,
) -> ReferenceSquare | None:
    """The best reference square in a scan, or None (see the module notes).

    Parameters
    ----------
    rgb : ndarray of uint8, shape (H, W, 3)
        The scan.
    leaf : ndarray of bool, shape (H // f, W // f), optional
        The leaves found in it, at the scan's scale reduced by ``mask_factor``: kept out of
        the search and of the bed's colour.
    mask_factor : int, optional
        ``f`` above.

    Returns
    -------
    ReferenceSquare or None

    Examples
    --------
    >>> import numpy as np
    >>> bed = np.full((300, 400, 3), (40, 90, 200), np.uint8)
    >>> bed[100:180, 150:230] = 245                       # an 80 px white square
    >>> round(find_reference_square(bed).side_px, 1)
    80.0
    """
    image = np.asarray(rgb)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"rgb: must be an (H, W, 3) uint8 image, got {image.shape} {image.dtype}")
    height, width = image.shape[:2]
    k = max(1, math.ceil(math.sqrt(height * width / _WORK_PIXELS)))
    small = np.ascontiguousarray(image[::k, ::k])
    small_leaf = _leaf_at(leaf, mask_factor, k, small.shape[:2])
    best: tuple[float, ReferenceSquare] | None = None
    for box in _candidates(small, small_leaf, max(MIN_SIDE_PX / k, 6.0)):
        found = _refined(image, box * k, leaf, mask_factor, k)
        if found is not None and (best is None or found[0] > best[0]):
            best = found
    return None if best is None else best[1]


def _leaf_at(
    leaf: NDArray[np.bool_] | None, factor: int, k: int, shape: tuple[int, ...]
) -> NDArray[np.bool_]:
    """The leaf mask (the scan reduced by ``factor``) at every ``k``-th pixel of the scan.

    All False when there is none.
    """
    if leaf is None:
        return np.zeros(shape[:2], dtype=bool)
    mask = np.asarray(leaf, dtype=bool)
    rows = np.minimum(np.arange(shape[0]) * k // factor, mask.shape[0] - 1)
    cols = np.minimum(np.arange(shape[1]) * k // factor, mask.shape[1] - 1)
    return np.ascontiguousarray(mask[np.ix_(rows, cols)])


def _candidates(
    small: NDArray[np.uint8], leaf: NDArray[np.bool_], min_side_px: float
) -> list[NDArray[np.float64]]:
    """Near-square quadrilaterals standing out from the bed: their corners, ``(x, y)``.

    One per place (a square outlined at several levels is kept once).
    """
    bed_pixels = small[::3, ::3][~leaf[::3, ::3]]
    if len(bed_pixels) < 16:
        return []
    levels = np.arange(256, dtype=np.int16)[:, None]
    table = np.abs(levels - np.round(np.median(bed_pixels, axis=0))).astype(np.uint8)
    channels = cv2.split(cv2.LUT(small, table.reshape(1, 256, 3)))
    distance = cv2.max(cv2.max(channels[0], channels[1]), channels[2])
    distance = cv2.bitwise_and(distance, distance, mask=(~leaf).view(np.uint8))
    max_side = _MAX_SIDE_FRACTION * min(small.shape[:2])
    found: list[NDArray[np.float64]] = []
    centres: list[tuple[float, float, float]] = []
    for level in _LEVELS:
        _, mask = cv2.threshold(distance, level, 1, cv2.THRESH_BINARY)
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        for contour in contours:
            if cv2.contourArea(contour) < min_side_px**2:
                continue
            quad = _square_quad(contour, small.shape[:2], min_side_px, max_side)
            if quad is None:
                continue
            cx, cy = quad.mean(axis=0)
            side = float(np.linalg.norm(quad[1] - quad[0]))
            if any(math.hypot(cx - x, cy - y) < 0.25 * s for x, y, s in centres):
                continue
            centres.append((cx, cy, side))
            found.append(quad)
    return found


def _square_quad(
    contour: NDArray[Any],
    shape: tuple[int, ...],
    min_side_px: float,
    max_side_px: float,
) -> NDArray[np.float64] | None:
    """The corners ``(x, y)`` of an outline that passes for a square off the border, or None."""
    x, y, w, h = cv2.boundingRect(contour)
    if x <= 0 or y <= 0 or x + w >= shape[1] or y + h >= shape[0]:
        return None
    (_, _), (side_a, side_b), _ = cv2.minAreaRect(contour)
    short, long = sorted((side_a, side_b))
    if short < min_side_px or long > max_side_px or long > MAX_SIDE_RATIO * short:
        return None
    # (The outline runs through edge pixels' centres: its rectangle is a pixel short.)
    if cv2.contourArea(contour) < MIN_FILL * short * long:
        return None
    quad = cv2.approxPolyDP(contour, 0.04 * cv2.arcLength(contour, True), True)
    if len(quad) != 4 or not cv2.isContourConvex(quad):
        return None
    return np.asarray(quad[:, 0], dtype=np.float64)


def _refined(
    image: NDArray[np.uint8],
    quad_xy: NDArray[np.float64],
    leaf: NDArray[np.bool_] | None,
    mask_factor: int,
    k: int = 1,
) -> tuple[float, ReferenceSquare] | None:
    """The square a candidate is, with its score; or None.

    ``quad_xy`` are the candidate's corners ``(x, y)`` in ``image``, found on every ``k``-th
    pixel (so to about ``k`` pixels).
    """
    side = float(np.mean(np.linalg.norm(quad_xy - np.roll(quad_xy, 1, axis=0), axis=1)))
    colours = _colours(image, quad_xy, side, leaf, mask_factor)
    if colours is None:
        return None
    inside, outside = colours
    step = inside - outside
    contrast = float(np.linalg.norm(step))
    weights = step / contrast**2  # t = (colour - outside) . weights: 0 bed, 1 square
    # The square's outline, cut half-way from bed to square, in a box a little larger.
    y0, y1, x0, x1 = _box(quad_xy, math.ceil(0.1 * side) + 2 * k + 4, image.shape)
    t = image[y0:y1, x0:x1].reshape(-1, 3).astype(np.float32) @ weights
    cut = (t > 0.5 + float(outside @ weights)).reshape(y1 - y0, x1 - x0)
    piece = _piece(cut, quad_xy - (x0, y0))
    sides = None if piece is None else _sides(piece)
    if sides is None:
        return None
    corners_xy, sides_px, fill = sides
    if max(sides_px) > MAX_SIDE_RATIO * min(sides_px):
        return None
    square = ReferenceSquare(
        side_px=float(np.mean(sides_px)),
        sides_px=sides_px,
        corners_px=corners_xy[:, ::-1] + (y0, x0),
        colour=(float(inside[0]), float(inside[1]), float(inside[2])),
        contrast=contrast,
    )
    return fill * min(sides_px) / max(sides_px), square


def _box(
    quad_xy: NDArray[np.float64], pad: int, shape: tuple[int, ...]
) -> tuple[int, int, int, int]:
    """The box ``(y0, y1, x0, x1)`` round a quadrilateral grown by ``pad``, in the image."""
    x0, y0 = (int(v) - pad for v in np.floor(quad_xy.min(axis=0)))
    x1, y1 = (int(v) + pad + 1 for v in np.ceil(quad_xy.max(axis=0)))
    return max(y0, 0), min(y1, shape[0]), max(x0, 0), min(x1, shape[1])


def _colours(
    image: NDArray[np.uint8],
    quad_xy: NDArray[np.float64],
    side: float,
    leaf: NDArray[np.bool_] | None,
    mask_factor: int,
) -> tuple[NDArray[np.float32], NDArray[np.float32]] | None:
    """A candidate's colour and the bed's round it, when it passes for a reference square.

    That is: they differ by :data:`MIN_CONTRAST`, the candidate is not green, its middle is
    uniform (:data:`MIN_UNIFORM`) and the bed round it out to half its side is bed-coloured
    (:data:`MIN_BED`, leaf left out). Sampled on a grid of about 50 x 50 per square.
    """
    y0, y1, x0, x1 = _box(quad_xy, math.ceil(0.6 * side) + 4, image.shape)
    n = max(1, round(side / 50))
    sample = image[y0:y1:n, x0:x1:n]
    leaf_sample = _leaf_box(leaf, mask_factor, (y0, y1, x0, x1))[::n, ::n]
    middle, ring, wide = _zones(sample.shape[:2], (quad_xy - (x0, y0)) / n, leaf_sample)
    inside, outside = _median(sample, middle), _median(sample, ring)
    if inside is None or outside is None:
        return None
    step = inside - outside
    contrast = float(np.linalg.norm(step))
    if contrast < MIN_CONTRAST or _leaf_coloured(inside):
        return None
    if not _uniform((sample[middle].astype(np.float32) - outside) @ (step / contrast**2)):
        return None
    if _bed_fraction(sample[wide], outside, contrast) < MIN_BED:
        return None
    return inside, outside


def _leaf_box(
    leaf: NDArray[np.bool_] | None, factor: int, box: tuple[int, int, int, int]
) -> NDArray[np.bool_]:
    """The leaf mask (at the scan's scale reduced by ``factor``) over a box of the scan's."""
    y0, y1, x0, x1 = box
    out = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    if leaf is None:
        return out
    r0, c0 = y0 // factor, x0 // factor
    part = leaf[r0 : -(-y1 // factor), c0 : -(-x1 // factor)]
    up = np.repeat(np.repeat(part, factor, axis=0), factor, axis=1)
    up = up[y0 - r0 * factor : y1 - r0 * factor, x0 - c0 * factor : x1 - c0 * factor]
    out[: up.shape[0], : up.shape[1]] = up
    return out


def _scaled(quad_xy: NDArray[np.float64], factor: float) -> NDArray[np.int32]:
    """A quadrilateral scaled about its centre, as an OpenCV polygon."""
    centre = quad_xy.mean(axis=0)
    polygon: NDArray[np.int32] = np.round(centre + factor * (quad_xy - centre)).astype(np.int32)
    return polygon.reshape(-1, 1, 2)


def _zones(
    shape: tuple[int, ...], quad_xy: NDArray[np.float64], leaf: NDArray[np.bool_]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
    """A candidate's middle, the ring round it and a wider ring, leaf left out of the rings.

    The middle is the quadrilateral shrunk to 0.7 of its size about its centre; the ring lies
    between 1.15 and 1.5 times it; the wide ring between 1.2 and 2 times.
    """

    def within(factor: float) -> NDArray[np.bool_]:
        mask = np.zeros(shape[:2], np.uint8)
        cv2.fillPoly(mask, [_scaled(quad_xy, factor)], 1)
        return mask.view(bool)

    inner, near, wide = within(1.15), within(1.5), within(2.0)
    return within(0.7), near & ~inner & ~leaf, wide & ~within(1.2) & ~leaf


def _median(sample: NDArray[np.uint8], zone: NDArray[np.bool_]) -> NDArray[np.float32] | None:
    """The median colour of a zone of ``sample``; None when it has too few pixels."""
    pixels = sample[zone]
    return None if len(pixels) < 16 else np.median(pixels, axis=0).astype(np.float32)


def _bed_fraction(pixels: NDArray[np.uint8], bed: NDArray[np.float32], contrast: float) -> float:
    """The fraction of ``pixels`` within 0.3 of the contrast of the bed's colour (1 if none)."""
    if len(pixels) == 0:
        return 1.0
    off = pixels.astype(np.float32) - bed
    return float(np.mean(np.einsum("ij,ij->i", off, off) < (0.3 * contrast) ** 2))


def _leaf_coloured(colour: NDArray[np.float32]) -> bool:
    """Whether a colour is green like a leaf (green clearly above red and blue)."""
    r, g, b = (float(c) for c in colour)
    return g > max(r, b) + max(12.0, 0.1 * g)


def _uniform(t: NDArray[np.float32]) -> bool:
    """Whether a candidate's middle is of one colour: its ``t`` near 1, the square's."""
    return t.size > 0 and float(np.mean(np.abs(t - 1.0) < 0.25)) >= MIN_UNIFORM


def _piece(mask: NDArray[np.bool_], quad_xy: NDArray[np.float64]) -> NDArray[np.bool_] | None:
    """The connected piece of ``mask`` under a candidate's centre, if it is the candidate's size.

    (A piece much larger or smaller than the candidate has run into something else.)
    """
    count, labels = cv2.connectedComponents(mask.view(np.uint8), connectivity=4)
    cx, cy = np.round(quad_xy.mean(axis=0)).astype(int)
    label = labels[cy, cx] if count > 1 else 0
    if label == 0:
        return None
    piece: NDArray[np.bool_] = np.asarray(labels) == label
    area = float(cv2.contourArea(quad_xy.astype(np.float32)))
    if not 0.8 * area <= np.count_nonzero(piece) <= 1.25 * area + 4 * math.sqrt(area):
        return None
    return piece


def _sides(
    piece: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], tuple[float, float, float, float], float] | None:
    """The corners ``(x, y)`` and sides of a square piece, and how full its quadrilateral is.

    A line is fitted to each side's outline points (their ends, near the corners, left out)
    and the lines intersected; the quadrilateral is grown by the offset that gives it the
    piece's pixel count (see the module notes).
    """
    contours, _ = cv2.findContours(piece.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = max(contours, key=len)
    quad = cv2.approxPolyDP(outline, 0.04 * cv2.arcLength(outline, True), True)
    if len(quad) != 4 or not cv2.isContourConvex(quad):
        return None
    points = outline[:, 0].astype(np.float64)
    ends = [int(np.argmin(np.sum((points - q) ** 2, axis=1))) for q in quad[:, 0]]
    lines = []
    for i in range(4):
        run = _between(points, ends[i], ends[(i + 1) % 4])
        if len(run) < 4:
            return None
        lines.append(_fitted_line(run))
    corners = np.array([_crossing(lines[i - 1], lines[i]) for i in range(4)])
    if not np.all(np.isfinite(corners)):
        return None
    lengths = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
    area = _polygon_area(corners)
    perimeter = float(lengths.sum())
    pixels = float(np.count_nonzero(piece))
    grow = (-perimeter + math.sqrt(max(perimeter**2 + 16.0 * (pixels - area), 0.0))) / 8.0
    mean = float(lengths.mean())
    centre = corners.mean(axis=0)
    corners = centre + (corners - centre) * (mean + 2.0 * grow) / mean
    grown = lengths + 2.0 * grow
    sides = (float(grown[0]), float(grown[1]), float(grown[2]), float(grown[3]))
    fill = min(pixels / _polygon_area(corners), 1.0)
    return corners, sides, fill


def _between(points: NDArray[np.float64], start: int, stop: int) -> NDArray[np.float64]:
    """The outline's points from index ``start`` to ``stop`` (wrapping), a sixth cut each end."""
    n = len(points)
    run = points[np.arange(start, start + (stop - start) % n + 1) % n]
    cut = len(run) // 6
    return run[cut : len(run) - cut]


def _fitted_line(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The least-squares line through points: a point on it and its direction."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    return centre, vt[0]


def _crossing(
    a: tuple[NDArray[np.float64], NDArray[np.float64]],
    b: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> NDArray[np.float64]:
    """Where two lines (point, direction) cross; not finite when they are parallel."""
    (p, u), (q, v) = a, b
    det = u[0] * -v[1] - u[1] * -v[0]
    if abs(det) < 1e-9:
        return np.full(2, np.nan)
    d = q - p
    s = (d[0] * -v[1] - d[1] * -v[0]) / det
    return np.asarray(p + s * u, dtype=np.float64)


def _polygon_area(corners: NDArray[np.float64]) -> float:
    """The area of a simple polygon (shoelace)."""
    x, y = corners[:, 0], corners[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
