"""The petiole's centreline and mask at full resolution, from a working-resolution candidate.

:func:`_ridge` smooths the candidate's path, snaps it onto the distance ridge of a window of
the leaf around it (:func:`_snap_to_ridge`), resamples it every pixel and reads the widths
and the junction there (refined to the corner where the blade's margins leave the petiole's,
:func:`_corner_junction`). :func:`_base_line` extends the path's free end straight to the
tissue's edge (the **base**). :func:`_petiole_cut` cuts the petiole's tissue off the blade:
the tissue connected to the centreline inside generous discs along it, behind the line
across the centreline at the junction, plus the scraps the cut leaves hanging from it. All
points are crop ``(row, col)`` pixels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.optimize import least_squares

from leafstudio.digitize._skeleton import (
    SKELETON_MAX_SIDE_PX,
    _arc_length,
    _Candidate,
    _petiole_section,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: The corner fit of the junction (:func:`_corner_junction`) starts this many petiole widths
#: before the estimate ...
CORNER_BEFORE_WIDTHS = 1.0
#: ... and ends where the width has grown this many times the estimate's width, or ...
CORNER_GROWTH = 2.5
#: ... this many petiole widths after the window's start, whichever comes first.
CORNER_SPAN_WIDTHS = 8.0
#: The width profile is a corner's when the fit's rms residual of the half-width (px) is at
#: most this (a digital mask's widths are good to about a pixel) ...
CORNER_NOISE_PX = 0.375
#: ... or at most this many times that of a cubic, as many parameters, over the same window.
CORNER_FIT_RATIO = 1.5
#: Smallest rise of the half-width's slope at the corner (the sine of the margin's angle to
#: the centreline, from the petiole's side to the blade's edge).
CORNER_MIN_TURN = 0.1

__all__ = [
    "_Centreline",
    "_Ridge",
    "_base_line",
    "_petiole_cut",
    "_ridge",
]


@dataclass(frozen=True, eq=False)
class _Ridge:
    """The candidate's path on the full-resolution distance ridge, in a window of the crop."""

    path: FloatArray  # (n, 2) crop points, free end first, one per pixel of arc
    half: FloatArray  # the ridge's distance to the background at each point
    widths: FloatArray  # the tissue's width ``2 d - 1`` (at least 1) at each point
    junction: int  # index of the junction along `path` (at least 1)
    window: NDArray[np.uint8]  # the filled leaf inside [lo, hi), padded by one pixel
    lo: IntArray  # (row, col) of the window's first pixel in the crop
    hi: IntArray  # (row, col) one past its last pixel


@dataclass(frozen=True, eq=False)
class _Centreline:
    """The petiole's centreline, base to junction, with its widths."""

    line: FloatArray  # (K, 2) crop points: the base, then the path up to the junction
    prof: FloatArray  # (K,) width at each point
    radius: FloatArray  # (K,) ridge distance at each point
    back: int  # points over which the end directions are taken
    w_med: float  # median width from the path's start to the junction


def _ridge(crop: NDArray[np.uint8], filled: NDArray[np.uint8], candidate: _Candidate) -> _Ridge:
    """The candidate's path snapped, smoothed and measured at full resolution."""
    h, w = crop.shape
    n_work = candidate.path_crop.shape[0]
    smooth = 2.0 if n_work > 10 else 0.0
    path = ndimage.gaussian_filter1d(candidate.path_crop, smooth, axis=0, mode="nearest")
    path = _resample(path, 1.0)

    # Full-resolution widths in a window around the path (margin: the widths that matter).
    margin = math.ceil(candidate.wide_crop / 2.0) + 4
    lo = np.maximum(np.floor(path.min(axis=0)).astype(np.int64) - margin, 0)
    hi = np.minimum(np.ceil(path.max(axis=0)).astype(np.int64) + margin + 1, [h, w])
    window = np.pad(filled[lo[0] : hi[0], lo[1] : hi[1]], 1)
    dist = np.asarray(
        cv2.distanceTransform(window, cv2.DIST_L2, cv2.DIST_MASK_PRECISE), dtype=np.float32
    )
    # The working skeleton wanders up to a working pixel off the ridge (more in a flared
    # end): snap the path onto the distance ridge, then smooth it over half a petiole width.
    reach = max(1, math.ceil(max(h, w) / SKELETON_MAX_SIDE_PX))
    est = candidate.section.median_width / candidate.scale
    path = _snap_to_ridge(path, dist, lo - 1, min(margin - 2, reach + math.ceil(est)))
    path = ndimage.gaussian_filter1d(path, max(2.0, 0.5 * est), axis=0, mode="nearest")
    path = _resample(path, 1.0)
    idx = np.rint(path - lo + 1).astype(int)
    idx[:, 0] = np.clip(idx[:, 0], 0, window.shape[0] - 1)
    idx[:, 1] = np.clip(idx[:, 1], 0, window.shape[1] - 1)
    ridge = cv2.dilate(dist, np.ones((3, 3), np.uint8))
    half = ridge[idx[:, 0], idx[:, 1]].astype(np.float64)
    widths = np.maximum(2.0 * half - 1.0, 1.0)
    s = _arc_length(path)
    sec = _petiole_section(widths, s, candidate.wide_crop, smooth=max(1.5, 0.25 * est))
    if sec is not None:
        j = sec.junction
    else:  # the full-resolution profile is ambiguous: keep the working resolution's junction
        j = int(np.argmin(np.abs(s - candidate.section.length / candidate.scale)))
    j = max(_corner_junction(widths, s, j), 1)
    return _Ridge(path=path, half=half, widths=widths, junction=j, window=window, lo=lo, hi=hi)


def _base_line(crop: NDArray[np.uint8], ridge: _Ridge) -> _Centreline:
    """The centreline from the base (the path's end run out to the tissue's edge) to junction."""
    path, widths, half, j = ridge.path, ridge.widths, ridge.half, ridge.junction
    # The base: the skeleton forks into the corners of a blunt end, so step back by half
    # the end's width and extend straight along the petiole to the tissue's edge.
    w_med = float(np.median(widths[: j + 1]))
    lead = max(1, min(j // 2, round(w_med)))
    cut = min(j // 4, round(0.5 * float(widths[: lead + 1].max())))
    back = min(j - cut, max(2, round(w_med)))
    direction = path[cut] - path[cut + back]
    norm = float(np.hypot(*direction))
    if norm > 0:
        direction = direction / norm
        base = path[cut] + _exit_distance(crop, path[cut], direction) * direction
        line = np.vstack([base, path[cut : j + 1]])
        prof = np.concatenate([[widths[cut]], widths[cut : j + 1]])
        radius = np.concatenate([[half[cut]], half[cut : j + 1]])
    else:
        line, prof, radius = path[: j + 1], widths[: j + 1], half[: j + 1]
    return _Centreline(line=line, prof=prof, radius=radius, back=back, w_med=w_med)


def _stalk(ridge: _Ridge, centre: _Centreline) -> tuple[FloatArray, FloatArray, BoolArray]:
    """The junction, the unit tangent there, and the stalk's tissue in the window (unpadded)."""
    line, radius, back, w_med = centre.line, centre.radius, centre.back, centre.w_med
    lo, hi, window = ridge.lo, ridge.hi, ridge.window
    # Petiole = the tissue connected to the centreline within generous discs around it
    # (1.5 x a robust local half-width, + 2 px: noisy masks have holes and ragged edges
    # that make the distance transform underestimate the width), behind the cut across the
    # centreline at the junction. Connectivity keeps out tissue beyond a gap, such as the
    # basal lobes that hug the petiole of many cordate and palmate leaves.
    junction = line[-1]
    tangent = line[-1] - line[max(0, line.shape[0] - 1 - back)]
    tangent = tangent / max(float(np.hypot(*tangent)), 1e-9)
    span = 2 * max(1, round(0.5 * w_med)) + 1
    robust = np.maximum(radius, ndimage.median_filter(radius, size=span, mode="nearest"))
    discs = np.zeros((hi[0] - lo[0], hi[1] - lo[1]), np.uint8)
    for (pr, pc), rad in zip(line - lo, robust, strict=True):
        cv2.circle(discs, (round(pc), round(pr)), math.ceil(1.5 * rad) + 2, 1, -1)
    gr = np.arange(lo[0], hi[0], dtype=np.float64)[:, None] - junction[0]
    gc = np.arange(lo[1], hi[1], dtype=np.float64)[None, :] - junction[1]
    behind = gr * tangent[0] + gc * tangent[1] <= 0.0
    near = ((discs > 0) & behind & (window[1:-1, 1:-1] > 0)).view(np.uint8)
    _, near_labels = cv2.connectedComponents(near, connectivity=8)
    on_line = np.rint(line - lo).astype(int)
    on_line[:, 0] = np.clip(on_line[:, 0], 0, near.shape[0] - 1)
    on_line[:, 1] = np.clip(on_line[:, 1], 0, near.shape[1] - 1)
    keep = np.zeros(int(near_labels.max()) + 1, dtype=bool)
    keep[near_labels[on_line[:, 0], on_line[:, 1]]] = True
    keep[0] = False
    stalk = keep[near_labels]
    return junction, tangent, stalk


def _petiole_cut(
    crop: NDArray[np.uint8], ridge: _Ridge, centre: _Centreline
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """The junction, the unit tangent there, and the petiole's tissue (crop-shaped mask)."""
    junction, tangent, stalk = _stalk(ridge, centre)
    lo, hi, window = ridge.lo, ridge.hi, ridge.window
    tissue_win = crop[lo[0] : hi[0], lo[1] : hi[1]] > 0
    # The cut only changes the window: tissue left there that does not reach the window's
    # edge (where the rest of the leaf is) is a scrap of the stalk, not blade.
    rest = (window[1:-1, 1:-1] > 0) & ~stalk
    n, found = cv2.connectedComponents(rest.view(np.uint8), connectivity=8)
    labels = np.asarray(found, dtype=np.intp)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    reaches = np.zeros(n, dtype=bool)
    reaches[edge] = True
    reaches[0] = False
    if not reaches.any() and n > 1:  # the whole leaf is in the window: keep the largest
        reaches[1 + int(np.argmax(np.bincount(labels.ravel(), minlength=n)[1:]))] = True
    petiole_win = (window[1:-1, 1:-1] > 0) & ~reaches[labels] & tissue_win
    petiole_crop = np.zeros(crop.shape, dtype=bool)
    petiole_crop[lo[0] : hi[0], lo[1] : hi[1]] = petiole_win
    return junction, tangent, petiole_crop


def _corner_half_width(
    x_px: FloatArray, r0_px: float, side_rad: float, edge_rad: float
) -> FloatArray:
    """Distance to the margin from the centreline ``x_px`` past the corner of a blade base.

    Each margin is the petiole's side, at ``side_rad`` to the centreline, up to the corner
    ``r0_px`` off the centreline at ``x = 0``, then the blade's edge at ``edge_rad``: the
    distance follows the side, then the corner itself (an arc: the inscribed disc touches
    the corner, whatever the blade's outline), then the edge.
    """
    on_side = r0_px * math.cos(side_rad) + x_px * math.sin(side_rad)
    on_edge = r0_px * math.cos(edge_rad) + x_px * math.sin(edge_rad)
    at_corner = np.sqrt(r0_px * r0_px + x_px * x_px)
    out: FloatArray = np.where(
        x_px <= r0_px * math.tan(side_rad),
        on_side,
        np.where(x_px >= r0_px * math.tan(edge_rad), on_edge, at_corner),
    )
    return out


def _corner_window(widths: FloatArray, s: FloatArray, c: int, w_pet: float) -> tuple[int, int]:
    """The stretch of the profile the corner fit around index ``c`` reads: ``[a, b]``."""
    a = int(np.searchsorted(s, s[c] - CORNER_BEFORE_WIDTHS * w_pet))
    grown = np.flatnonzero(widths[a:] >= CORNER_GROWTH * float(widths[c]))
    b = a + int(grown[0]) if grown.size else widths.size - 1
    b = min(b, int(np.searchsorted(s, s[a] + CORNER_SPAN_WIDTHS * w_pet)), widths.size - 1)
    return a, b


def _corner_fit(x: FloatArray, half: FloatArray, starts: list[FloatArray]) -> FloatArray | None:
    """Least-squares corner ``(s0, r0, side, edge)`` of a half-width profile; None if poor.

    Poor: the rms residual is over both :data:`CORNER_NOISE_PX` and
    :data:`CORNER_FIT_RATIO` times a cubic's (the widening is smooth, not a corner), or the
    edge does not leave the side by :data:`CORNER_MIN_TURN`, or the corner is at the end of
    the window.
    """
    best: Any = None
    for p0 in starts:
        r_start = float(p0[1])
        lower = [x[0], 0.2 * r_start, -0.6, -0.2]
        upper = [x[-1], 3.0 * r_start + 1.0, 1.2, 1.5]
        fit = least_squares(
            lambda p: _corner_half_width(x - p[0], p[1], p[2], p[3]) - half,
            np.clip(p0, lower, upper),
            bounds=(lower, upper),
        )
        if best is None or fit.cost < best.cost:
            best = fit
    rms = math.sqrt(2.0 * float(best.cost) / x.size)
    centred = x - x.mean()
    cubic = np.polyval(np.polyfit(centred, half, 3), centred) - half
    smooth = rms > max(CORNER_NOISE_PX, CORNER_FIT_RATIO * float(np.sqrt(np.mean(cubic**2))))
    s0, _, side, edge = (float(v) for v in best.x)
    no_turn = math.sin(edge) - math.sin(side) < CORNER_MIN_TURN
    if smooth or no_turn or not x[1] <= s0 <= x[-2]:
        return None
    return np.asarray(best.x, dtype=np.float64)


def _corner_junction(widths: FloatArray, s: FloatArray, j: int) -> int:
    """The junction refined to the corner where the blade's margins leave the petiole's.

    Seen along the centreline, the inscribed disc's half-width follows the petiole's sides,
    then turns round the corner (an arc about it, of its distance ``r0`` to the centreline),
    then follows the blade's edges: :func:`_corner_half_width`, fitted by least squares over
    a window from :data:`CORNER_BEFORE_WIDTHS` petiole widths before ``j`` to where the
    width has grown :data:`CORNER_GROWTH` times. The fit is repeated once on the window
    around its own corner, so the result is the profile's, not where ``j`` fell on it. A wedge
    (cuneate) base and the steep margin of a rounded one both meet the petiole at a corner;
    a base that curves away gradually has none (the fit is poor, see :func:`_corner_fit`),
    and then ``j`` is kept, as it is when the window is too short to fit.

    The widths are read off the distance map dilated by a pixel, which reads a rising
    profile about a pixel ahead: the corner found is moved one pixel on along the path.
    """
    w_pet = float(np.median(widths[: j + 1]))
    c, p, s0 = j, None, float(s[j])
    for _ in range(2):
        a, b = _corner_window(widths, s, c, w_pet)
        if b - a < 8:
            return j
        x, half = s[a : b + 1], (widths[a : b + 1] + 1.0) / 2.0
        if p is None:
            at = x[0] + np.array([0.35, 0.65]) * (x[-1] - x[0])
            starts = [np.array([t, np.interp(t, x, half), 0.1, 0.6]) for t in at]
        else:
            starts = [p]
        p = _corner_fit(x, half, starts)
        if p is None:
            return j
        s0 = float(p[0])
        c = int(np.argmin(np.abs(s - s0)))
    return int(np.argmin(np.abs(s - (s0 + 1.0))))


def _resample(points: FloatArray, step: float) -> FloatArray:
    s = _arc_length(points)
    if s[-1] <= 0:
        return points[:1]
    t = np.arange(0.0, s[-1] + 1e-9, step)
    return np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)


def _snap_to_ridge(
    path: FloatArray, dist: NDArray[np.floating[Any]], offset: NDArray[np.integer[Any]], radius: int
) -> FloatArray:
    """Move each point across the path to the distance maximum of its own tissue run."""
    if path.shape[0] < 3 or radius < 1:
        return path
    tangent = np.gradient(path, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    steps = np.arange(-radius, radius + 1, dtype=np.float64)
    probe = path[:, None, :] + steps[None, :, None] * normal[:, None, :]
    idx = np.rint(probe - offset).astype(np.int64)
    idx[..., 0] = np.clip(idx[..., 0], 0, dist.shape[0] - 1)
    idx[..., 1] = np.clip(idx[..., 1], 0, dist.shape[1] - 1)
    values = dist[idx[..., 0], idx[..., 1]].astype(np.float64)
    inside = values > 0
    # Only the tissue run through the point itself: never jump a gap into a nearby lobe.
    right = np.cumprod(inside[:, radius:], axis=1).astype(bool)
    left = np.cumprod(inside[:, radius::-1], axis=1).astype(bool)[:, ::-1]
    run = np.concatenate([left[:, :-1], right], axis=1)
    score = np.where(run, values - 1e-3 * np.abs(steps)[None, :], -np.inf)
    best = steps[np.argmax(score, axis=1)]
    best[~inside[:, radius]] = 0.0
    return np.asarray(path + best[:, None] * normal, dtype=np.float64)


def _exit_distance(tissue: NDArray[np.uint8], start: FloatArray, direction: FloatArray) -> float:
    """How far from `start` along `direction` the tissue ends (to the pixel edge)."""
    h, w = tissue.shape
    t_inside = 0.0
    for t in np.arange(0.5, 4096.0, 0.5):
        r, c = np.rint(start + t * direction).astype(int)
        if not (0 <= r < h and 0 <= c < w) or not tissue[r, c]:
            break
        t_inside = float(t)
    return t_inside + 0.5
