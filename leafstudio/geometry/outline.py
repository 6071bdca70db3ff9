"""From a tissue mask to a simple, adaptively simplified outline polygon with holes.

The reference shape is the mask's *exact* pixel-edge boundary (the union of the tissue's
unit pixel squares, traced along pixel edges), so its area is the pixel count and the IoU
between a polygon and the mask is computed exactly with shapely, without rasterising.

Coordinates are image ``(row, col)`` with pixel centres on integers (see
:mod:`leafstudio.model`), so the traced vertices sit on half-integers. Rings are oriented
with shapely's ``orient(sign=1.0)`` applied to ``(row, col)``: the exterior has a positive
shoelace area with row as the first coordinate, which is counter-clockwise as the scanner's
viewer sees the scan, i.e. counter-clockwise seen from +Y in the leaf frame; holes run the
other way.

Pure numpy + shapely: no OpenCV here.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage
from shapely.geometry import LinearRing, MultiPolygon, Polygon
from shapely.geometry.polygon import orient

FloatArray = NDArray[np.float64]

#: IoU the default simplification keeps with the mask.
DEFAULT_MIN_IOU = 0.99

# The tolerance search stops when the bracket's ratio is below this (5 %: the vertex
# count hardly changes within it).
_TOLERANCE_RATIO_STOP = 1.05
# Smallest tolerance tried (px): below a quarter pixel nothing is worth removing.
_TOLERANCE_FLOOR_PX = 0.25
# Largest tolerance tried, relative to sqrt(area): 2 % of a disc's radius-ish scale.
_TOLERANCE_CEILING = 0.02
# Tolerance of the working copy the search runs on (px): half a pixel (it only straightens
# the staircase of pixel edges), up to a whole pixel for a large outline, where the search's
# tolerances are many pixels (a sixteenth of its ceiling, see simplify_outline).
_WORK_TOLERANCE_PX = 0.5
_WORK_TOLERANCE_MAX_PX = 1.0

__all__ = [
    "DEFAULT_MIN_IOU",
    "SimplifiedOutline",
    "mask_polygons_px",
    "polygon_iou",
    "ring_signed_area",
    "simplify_outline",
]


@dataclass(frozen=True, eq=False)
class SimplifiedOutline:
    """The outcome of :func:`simplify_outline`.

    Attributes
    ----------
    polygon : shapely.Polygon
        Valid, in ``(row, col)`` px; exterior counter-clockwise (positive area), holes
        clockwise.
    exterior_px : ndarray, shape (M, 2)
        The exterior ring without its repeated closing point.
    holes_px : tuple of ndarray
        The holes' rings, likewise open.
    tolerance_px : float
        The Douglas-Peucker tolerance that was used.
    iou : float
        IoU between `polygon` and the reference shape (the mask's component, or the
        contour when no mask was given).
    reference_vertices : int
        Vertex count (exterior and holes) of the reference shape before simplification.
    """

    polygon: Polygon
    exterior_px: FloatArray
    holes_px: tuple[FloatArray, ...]
    tolerance_px: float
    iou: float
    reference_vertices: int

    @property
    def n_vertices(self) -> int:
        """Vertices in the exterior and all holes."""
        return int(self.exterior_px.shape[0] + sum(h.shape[0] for h in self.holes_px))


def ring_signed_area(ring: ArrayLike) -> float:
    """Shoelace area of a ring (N, 2); positive when counter-clockwise in its coordinates.

    For ``(row, col)`` image rings, positive means counter-clockwise as the viewer sees the
    scan. A repeated closing point is harmless.

    Examples
    --------
    >>> ring_signed_area([[0, 0], [1, 0], [1, 1], [0, 1]])
    1.0
    """
    p = np.asarray(ring, dtype=np.float64).reshape(-1, 2)
    x, y = p[:, 0], p[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def polygon_iou(a: Polygon | MultiPolygon, b: Polygon | MultiPolygon) -> float:
    """Intersection over union of two areal shapely geometries (1.0 for two empty ones)."""
    inter = float(a.intersection(b).area)
    union = float(a.area) + float(b.area) - inter
    if union <= 0.0:
        return 1.0
    return inter / union


# ---------------------------------------------------------------------------------------------
# exact pixel-edge tracing


#: How far (px) a ring's vertex at a saddle corner is pushed into the background pixel it
#: turns around, so that rings meeting there never touch (each push adds ~1e-4 px^2).
_SADDLE_NUDGE_PX = 1e-4
_DIRECTION_VECTORS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.float64)


def _trace_rings(tissue: NDArray[np.bool_]) -> tuple[list[FloatArray], list[tuple[int, int]]]:
    """Closed simple pixel-edge rings of a boolean image, tissue on each ring's left.

    Returns the rings as corner coordinates ``(row, col)`` (pixel centres at integers, so
    corners at half-integers), with collinear vertices dropped, and for each ring one
    tissue pixel next to it (to tell which component it bounds). Outer boundaries come out
    counter-clockwise (positive area in (row, col)), hole boundaries clockwise.

    At a saddle (two tissue pixels touching only at a corner) the trace turns right, i.e.
    tissue is 8-connected as in OpenCV's and scikit-image's default labelling, and the
    vertex is pushed by :data:`_SADDLE_NUDGE_PX` into the background pixel it turns around.
    Pixel-edge rings can only meet at saddle corners, so after the push every ring is
    simple and no two rings touch: the polygons are valid by construction (a diagonal
    contact becomes a neck, a diagonal gap a channel, each 0.0003 px wide).
    """
    m = np.pad(np.asarray(tissue, dtype=bool), 1)
    cols = m.shape[1]
    stride = cols + 1  # corner (i, j) of the padded image has id i * stride + j
    inner = m[1:-1, 1:-1]
    # Only pixels with a background 4-neighbour have edges: find those first (raster order,
    # so each direction's edges below come out in the same order as a full scan would give).
    edge_pixels = inner & ~(m[:-2, 1:-1] & m[2:, 1:-1] & m[1:-1, :-2] & m[1:-1, 2:])
    br, bc = np.divmod(np.flatnonzero(edge_pixels), cols - 2)  # (faster than np.nonzero)
    br += 1
    bc += 1

    starts: list[NDArray[np.int64]] = []
    ends: list[NDArray[np.int64]] = []
    dirs: list[NDArray[np.int64]] = []
    owner: list[NDArray[np.int64]] = []
    # (neighbour offset, start corner offset, end corner offset, direction code); direction
    # codes 0..3 are +row, +col, -row, -col, so a right turn is code - 1 (mod 4). Derived so
    # that the tissue pixel lies on the left of each directed edge in (row, col).
    specs = (
        ((0, -1), (0, 0), (1, 0), 0),  # background on the left (col - 1): edge goes +row
        ((1, 0), (1, 0), (1, 1), 1),  # background below (row + 1): edge goes +col
        ((0, 1), (1, 1), (0, 1), 2),  # background on the right: edge goes -row
        ((-1, 0), (0, 1), (0, 0), 3),  # background above: edge goes -col
    )
    for (dr, dc), (sr, sc), (er, ec), code in specs:
        open_side = ~m[br + dr, bc + dc]
        r, c = br[open_side].astype(np.int64), bc[open_side].astype(np.int64)
        starts.append((r + sr) * stride + (c + sc))
        ends.append((r + er) * stride + (c + ec))
        dirs.append(np.full(r.shape, code, dtype=np.int64))
        owner.append((r - 1) * (cols - 2) + (c - 1))
    start = np.concatenate(starts)
    end = np.concatenate(ends)
    direction = np.concatenate(dirs)
    pixel = np.concatenate(owner)
    n = start.size
    if n == 0:
        return [], []

    order = np.argsort(start, kind="stable")
    sorted_start = start[order]
    first = np.searchsorted(sorted_start, end, side="left")
    count = np.searchsorted(sorted_start, end, side="right") - first
    succ = order[np.minimum(first, n - 1)]
    corner = np.stack([start // stride - 1.5, start % stride - 1.5], axis=1)
    saddle = np.nonzero(count == 2)[0]
    if saddle.size:
        a = order[first[saddle]]
        b = order[first[saddle] + 1]
        want = (direction[saddle] - 1) % 4  # turn right
        succ[saddle] = np.where(direction[a] == want, a, b)
        nxt = succ[saddle]
        corner[nxt] += _SADDLE_NUDGE_PX * (
            _DIRECTION_VECTORS[direction[nxt]] - _DIRECTION_VECTORS[direction[saddle]]
        )

    succ_list = succ.tolist()
    visited = bytearray(n)
    rings: list[FloatArray] = []
    seeds: list[tuple[int, int]] = []
    for e0 in range(n):
        if visited[e0]:
            continue
        cycle = []
        e = e0
        while not visited[e]:
            visited[e] = 1
            cycle.append(e)
            e = succ_list[e]
        idx = np.asarray(cycle, dtype=np.int64)
        keep = idx[direction[idx] != direction[np.roll(idx, 1)]]
        rings.append(corner[keep])
        p = int(pixel[e0])
        seeds.append((p // (cols - 2), p % (cols - 2)))
    return rings, seeds


def _polygons_in(geom: object) -> list[Polygon]:
    if isinstance(geom, Polygon):
        return [geom] if geom.area > 0 else []
    out: list[Polygon] = []
    for part in getattr(geom, "geoms", []):
        out.extend(_polygons_in(part))
    return out


def _valid(poly: Polygon) -> Polygon:
    """`poly`, or its largest part after ``make_valid`` (rare pixel configurations)."""
    if poly.is_valid:
        return poly
    parts = _polygons_in(shapely.make_valid(poly))
    if not parts:
        raise ValueError("the outline has no area")
    return orient(max(parts, key=lambda p: p.area), sign=1.0)


def _assemble(rings: list[FloatArray], shift: FloatArray) -> list[Polygon]:
    """Polygons from the simple rings of one component: CCW rings are shells, CW holes."""
    shells = [r + shift for r in rings if ring_signed_area(r) > 0]
    holes = [r + shift for r in rings if ring_signed_area(r) < 0]
    if not shells:
        return []
    if len(shells) == 1:
        return [_valid(orient(Polygon(shells[0], holes), sign=1.0))]
    # Several shells (parts touching at a corner, islands in holes): each hole goes to the
    # smallest shell around it.
    shell_polys = sorted((Polygon(s) for s in shells), key=lambda p: p.area)
    assigned: list[list[FloatArray]] = [[] for _ in shell_polys]
    for hole in holes:
        probe = Polygon(hole).representative_point()
        for k, shell in enumerate(shell_polys):
            if shell.contains(probe):
                assigned[k].append(hole)
                break
    return [
        _valid(orient(Polygon(shell.exterior, assigned[k]), sign=1.0))
        for k, shell in enumerate(shell_polys)
    ]


def mask_polygons_px(mask: ArrayLike, *, offset_px: tuple[int, int] = (0, 0)) -> list[Polygon]:
    """The exact pixel-edge polygons of a mask's 8-connected components, largest first.

    Parameters
    ----------
    mask : array_like of bool, shape (rows, cols)
        True = tissue; False inside a component's outline = a hole.
    offset_px : tuple of int
        ``(row, col)`` added to every coordinate (the mask's position in a larger image).

    Returns
    -------
    list of shapely.Polygon
        Valid polygons in ``(row, col)`` px, exterior counter-clockwise and holes clockwise;
        each one's area is its pixel count, plus about 1e-4 px^2 for each pair of pixels
        that touch only at a corner (the tracing turns such a contact into a hairline neck
        or gap, so that no two rings touch). Tissue is 8-connected.

    Examples
    --------
    >>> square = np.zeros((4, 4), bool); square[1:3, 1:3] = True
    >>> [p.area for p in mask_polygons_px(square)]
    [4.0]
    """
    tissue = np.asarray(mask, dtype=bool)
    if tissue.ndim != 2:
        raise ValueError(f"mask: must be 2-D, got shape {tissue.shape}")
    shift = np.array(offset_px, dtype=np.float64)
    labels, _n_labels = ndimage.label(tissue, structure=np.ones((3, 3), dtype=bool))
    rings, seeds = _trace_rings(tissue)
    by_label: dict[int, list[FloatArray]] = {}
    for ring, (r, c) in zip(rings, seeds, strict=True):
        by_label.setdefault(int(labels[r, c]), []).append(ring)
    out = [p for group in by_label.values() for p in _assemble(group, shift)]
    out.sort(key=lambda p: -p.area)
    return out


def _component_polygon(component: NDArray[np.bool_], shift: FloatArray) -> Polygon:
    """The polygon of a mask holding one 8-connected component (its largest part)."""
    rings, _ = _trace_rings(component)
    polys = _assemble(rings, shift)
    if not polys:
        raise ValueError("mask: the component has no area")
    return max(polys, key=lambda p: p.area)


# ---------------------------------------------------------------------------------------------
# simplification


def _as_contour(contour_px: ArrayLike) -> FloatArray:
    c = np.asarray(contour_px, dtype=np.float64)
    if c.ndim == 3 and c.shape[1] == 1:  # OpenCV's (N, 1, 2) layout
        c = c[:, 0, :]
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 3:
        raise ValueError(f"contour_px: must have shape (N, 2) with N >= 3, got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("contour_px: contains NaN or infinite values")
    return c


def _reference(contour: FloatArray, mask: ArrayLike | None) -> Polygon:
    if mask is None:
        poly = _valid(Polygon(contour))
        return orient(poly, sign=1.0)
    tissue = np.asarray(mask, dtype=bool)
    if tissue.ndim != 2:
        raise ValueError(f"mask: must be 2-D, got shape {tissue.shape}")
    rows, cols = tissue.shape
    r0 = max(math.floor(contour[:, 0].min()) - 2, 0)
    r1 = min(math.ceil(contour[:, 0].max()) + 3, rows)
    c0 = max(math.floor(contour[:, 1].min()) - 2, 0)
    c1 = min(math.ceil(contour[:, 1].max()) + 3, cols)
    if r1 <= r0 or c1 <= c0:
        raise ValueError("contour_px: lies outside the mask")
    sub = tissue[r0:r1, c0:c1]
    pr = np.clip(np.rint(contour[:, 0]).astype(np.int64) - r0, 0, r1 - r0 - 1)
    pc = np.clip(np.rint(contour[:, 1]).astype(np.int64) - c0, 0, c1 - c0 - 1)
    shift = np.array([r0, c0], dtype=np.float64)
    if sub[pr, pc].any():
        # One outer ring in the box means one component (each 8-connected component has
        # exactly one): then the contour traces it, and no labelling is needed.
        rings, _ = _trace_rings(sub)
        if sum(1 for ring in rings if ring_signed_area(ring) > 0) == 1:
            return _assemble(rings, shift)[0]
    labels, n_labels = ndimage.label(sub, structure=np.ones((3, 3), dtype=bool))
    if n_labels == 0:
        raise ValueError("mask: no tissue inside the contour's bounding box")
    # The component the contour traces: the most common label under its points.
    hits = np.bincount(labels[pr, pc], minlength=n_labels + 1)
    hits[0] = 0
    label = int(np.argmax(hits))
    if hits[label] == 0:  # a contour not on tissue pixels: the component it covers most
        inside = _valid(Polygon(contour))
        candidates = mask_polygons_px(sub, offset_px=(r0, c0))
        best = max(candidates, key=lambda p: float(p.intersection(inside).area))
        if float(best.intersection(inside).area) <= 0.0:
            raise ValueError("contour_px: encloses no tissue of the mask")
        return best
    return _component_polygon(labels == label, shift)


def _simplified(reference: Polygon, tolerance_px: float) -> Polygon | None:
    """Douglas-Peucker at `tolerance_px` (topology kept), holes below the tolerance dropped.

    A hole whose area is below the tolerance's disc (``pi * tol^2``) is finer than the
    outline's resolution; it is dropped before simplifying (which also saves the work).
    """
    if tolerance_px <= 0.0:
        return reference
    min_hole = math.pi * tolerance_px * tolerance_px
    holes = [
        ring
        for ring in reference.interiors
        if abs(ring_signed_area(np.asarray(ring.coords))) >= min_hole
    ]
    base = (
        Polygon(reference.exterior, holes) if len(holes) < len(reference.interiors) else reference
    )
    simple = base.simplify(tolerance_px, preserve_topology=True)
    if not isinstance(simple, Polygon) or simple.is_empty:
        return None
    poly = simple
    if not poly.is_valid:  # rings simplified into contact: repair (the polygon is small now)
        parts = _polygons_in(shapely.make_valid(poly))
        if not parts:
            return None
        poly = max(parts, key=lambda p: p.area)
    poly = orient(poly, sign=1.0)
    return poly if len(poly.exterior.coords) >= 4 else None


def _count_vertices(poly: Polygon) -> int:
    return int(len(poly.exterior.coords) - 1 + sum(len(r.coords) - 1 for r in poly.interiors))


def simplify_outline(
    contour_px: ArrayLike,
    mask: ArrayLike | None = None,
    *,
    tolerance_mm: float | None = None,
    px_per_cm: float | None = None,
    min_iou: float = DEFAULT_MIN_IOU,
) -> SimplifiedOutline:
    """Simplify a leaf's outline to a simple polygon with holes, keeping it faithful.

    Parameters
    ----------
    contour_px : array_like, shape (N, 2)
        The leaf's outer boundary in ``(row, col)`` px (e.g. OpenCV's contour with its
        columns swapped; the ``(N, 1, 2)`` layout is accepted too). With a `mask` it picks
        the mask component to outline (the one under most contour points); without one it
        *is* the shape.
    mask : array_like of bool, optional
        True = tissue. The outline is traced along the component's pixel edges, so interior
        holes become polygon holes and the IoU is exact.
    tolerance_mm : float, optional
        Douglas-Peucker tolerance in millimetres (needs `px_per_cm`). When omitted the
        tolerance is chosen adaptively: the largest one whose polygon keeps
        ``IoU >= min_iou`` with the reference (a bracket search in log-tolerance, see
        ``_largest_tolerance``), i.e. the fewest
        vertices at that fidelity.
    px_per_cm : float, optional
        Scale, only needed with `tolerance_mm`.
    min_iou : float
        Fidelity target of the adaptive tolerance, in (0, 1].

    Returns
    -------
    SimplifiedOutline
        The polygon (valid: no self-intersection), its rings, the tolerance and the IoU.

    Raises
    ------
    ValueError
        For malformed input, a `tolerance_mm` without `px_per_cm`, or a contour that
        encloses no tissue.

    Notes
    -----
    Simplification is shapely's ``simplify(tolerance, preserve_topology=True)`` (Douglas-
    Peucker that never lets rings cross); holes whose area is below the tolerance's disc
    (``pi * tol^2``) are dropped, they are finer than the outline's resolution (the texture's
    alpha still shows them). The IoU of the result is not monotone in the tolerance in
    general, so the search returns the largest tolerance it *verified*.

    Examples
    --------
    >>> yy, xx = np.mgrid[:200, :200]
    >>> disc = (yy - 100) ** 2 + (xx - 100) ** 2 < 80**2
    >>> ring = np.array([[100 + 80 * np.sin(t), 100 + 80 * np.cos(t)]
    ...                  for t in np.linspace(0, 2 * np.pi, 400, endpoint=False)])
    >>> out = simplify_outline(ring, disc)
    >>> out.iou >= 0.99 and out.n_vertices < 100
    True
    """
    contour = _as_contour(contour_px)
    if not (0.0 < float(min_iou) <= 1.0):
        raise ValueError(f"min_iou: must be in (0, 1], got {min_iou!r}")
    reference = _reference(contour, mask)
    n_ref = _count_vertices(reference)

    if tolerance_mm is not None:
        if px_per_cm is None:
            raise ValueError("tolerance_mm needs px_per_cm")
        if not (float(tolerance_mm) >= 0.0 and float(px_per_cm) > 0.0):
            raise ValueError("tolerance_mm must be >= 0 and px_per_cm > 0")
        tol = float(tolerance_mm) * float(px_per_cm) / 10.0
        poly = _simplified(reference, tol)
        if poly is None:
            raise ValueError(f"tolerance_mm={tolerance_mm} collapses the outline")
        return _result(poly, reference, tol, n_ref)

    # Search on a lightly simplified copy (half a pixel to a pixel: it only straightens the
    # staircase of pixel edges) so each overlay is cheap, then verify against the exact
    # reference.
    ceiling = max(2.0 * _TOLERANCE_FLOOR_PX, _TOLERANCE_CEILING * math.sqrt(reference.area))
    work_tol = min(_WORK_TOLERANCE_MAX_PX, max(_WORK_TOLERANCE_PX, ceiling / 16.0))
    work = _simplified(reference, work_tol) or reference

    def iou_at(tol: float) -> tuple[float, Polygon | None]:
        poly = _simplified(work, tol)
        return (polygon_iou(poly, work), poly) if poly is not None else (0.0, None)

    best_tol, found = _largest_tolerance(iou_at, _TOLERANCE_FLOOR_PX, ceiling, float(min_iou))
    best_poly = reference if found is None else found
    # The exact check; the half-pixel copy can cost a little IoU, so back off if needed.
    iou = polygon_iou(best_poly, reference)
    while best_tol > 0.0 and iou < min_iou:
        best_tol = best_tol / 1.25 if best_tol / 1.25 >= _TOLERANCE_FLOOR_PX else 0.0
        best_poly = (_simplified(reference, best_tol) if best_tol > 0 else None) or reference
        iou = polygon_iou(best_poly, reference)
    return _result(best_poly, reference, best_tol, n_ref, iou)


def _largest_tolerance(
    iou_at: Callable[[float], tuple[float, Polygon | None]],
    floor: float,
    ceiling: float,
    min_iou: float,
) -> tuple[float, Polygon | None]:
    """The largest tolerance in ``[floor, ceiling]`` found to keep ``IoU >= min_iou``.

    A bracket search in log-tolerance: it ends when a verified tolerance and a failing one
    are within :data:`_TOLERANCE_RATIO_STOP` of each other, and returns the verified one
    and its polygon, or ``(0.0, None)`` when even `floor` fails. The next tolerance tried is
    where a power law through the bracket's ends meets the target (the IoU deficit
    ``1 - IoU`` of a Douglas-Peucker outline grows about as a power of the tolerance), kept
    at least half the stopping ratio from either end; without a verified end yet, the law
    is extrapolated down from the failing ones (deficit proportional to the tolerance at
    first). That takes about four overlays where plain bisection from the floor takes nine,
    and it never needs the floor's (the costliest) unless the answer lies there.
    """
    stop = math.log(_TOLERANCE_RATIO_STOP)
    target = math.log(max(1.0 - min_iou, 1e-12))
    lo_floor = math.log(floor)

    iou, poly = iou_at(ceiling)
    if iou >= min_iou and poly is not None:
        return ceiling, poly
    passed: tuple[float, float, Polygon] | None = None  # (log tol, log deficit, polygon)
    failed = [(math.log(ceiling), _log_deficit(iou))]  # failing points, the lowest last
    while True:
        lo = passed[0] if passed is not None else lo_floor
        if failed[-1][0] - lo <= stop:
            break
        guess = _next_log_tolerance(passed, failed, lo_floor, target, stop)
        iou, poly = iou_at(math.exp(guess))
        if iou >= min_iou and poly is not None:
            passed = (guess, _log_deficit(iou), poly)
        elif guess <= lo_floor:
            return 0.0, None  # not even the floor keeps the target
        else:
            failed.append((guess, _log_deficit(iou)))
    if passed is None:
        iou, poly = iou_at(floor)
        return (floor, poly) if iou >= min_iou and poly is not None else (0.0, None)
    return math.exp(passed[0]), passed[2]


def _log_deficit(iou: float) -> float:
    """``log(1 - iou)``, with the deficit floored at ``1e-12``."""
    return math.log(max(1.0 - iou, 1e-12))


def _next_log_tolerance(
    passed: tuple[float, float, Polygon] | None,
    failed: list[tuple[float, float]],
    lo_floor: float,
    target: float,
    stop: float,
) -> float:
    """The next log-tolerance to try in :func:`_largest_tolerance`'s bracket search.

    `passed` is the verified end ``(log tol, log deficit, polygon)`` or None, `failed` the
    failing ``(log tol, log deficit)`` points with the lowest last, `lo_floor` the log of
    the floor, `target` the log of the deficit allowed and `stop` the log of the stopping
    ratio. The guess is where the power law through the bracket's ends meets `target`
    (slope clamped to ``[0.25, 4]``), kept half of `stop` inside the bracket; without a
    verified end, a guess within half of `stop` of the floor is the floor itself.
    """
    hi, d_hi = failed[-1]
    lo = passed[0] if passed is not None else lo_floor
    if passed is not None and passed[1] < d_hi:
        slope = (d_hi - passed[1]) / (hi - passed[0])
    elif len(failed) > 1 and failed[-2][1] > d_hi:
        slope = (failed[-2][1] - d_hi) / (failed[-2][0] - hi)
    else:
        slope = 1.0
    guess = hi - (d_hi - target) / min(max(slope, 0.25), 4.0)
    if passed is None and guess <= lo_floor + 0.5 * stop:
        return lo_floor  # the law says the answer is at the floor: try the floor itself
    return min(max(guess, lo + 0.5 * stop), hi - 0.5 * stop)


def _open_ring(ring: LinearRing) -> FloatArray:
    coords = np.asarray(ring.coords, dtype=np.float64)
    return np.ascontiguousarray(coords[:-1])


def _result(
    poly: Polygon, reference: Polygon, tol: float, n_ref: int, iou: float | None = None
) -> SimplifiedOutline:
    poly = orient(poly, sign=1.0)
    return SimplifiedOutline(
        polygon=poly,
        exterior_px=_open_ring(poly.exterior),
        holes_px=tuple(_open_ring(r) for r in poly.interiors),
        tolerance_px=float(tol),
        iou=polygon_iou(poly, reference) if iou is None else iou,
        reference_vertices=n_ref,
    )
