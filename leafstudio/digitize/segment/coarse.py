"""Coarse-first classification of a large scan (package notes, step 3).

The leaf rule is applied to a box-averaged copy first; only where that copy is in doubt
(outlines, holes, spots, veins, dust) is it applied at full resolution (:class:`_Field`).
:func:`coarse_look` does the coarse half ahead of time, from a reduced copy alone
(:class:`CoarseLook`). Names with a leading underscore are for the other modules of
:mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.background import BackgroundModel
from leafstudio.digitize.segment.foreground import (
    _above,
    _bed_and_cuts,
    _blur_sigma,
    _edge_reach,
    _leaf_rule,
    _Planes,
    _Thresholds,
)
from leafstudio.digitize.segment.images import _border, _reduced_from, coarse_factor

__all__ = [
    "CoarseLook",
    "_Field",
    "_classify",
    "_refine",
    "coarse_look",
]

_TILE_BLOCKS: Final[int] = 8  # side of a tile classified at full resolution, coarse px
_SURE_MARGIN: Final[float] = 1.25  # coarse leaf this far beyond a cut (x the cut) is sure
_SURE_RANGE: Final[int] = 40  # ... if no channel varies more than this in its neighbourhood


@dataclass(frozen=True, eq=False)
class CoarseLook:
    """What the segmentation of a large scan needs from its coarse copy alone.

    Made by :func:`coarse_look`, before the scan itself is at hand; passed to
    :func:`segment_leaves` with the scan (``look=``).

    Attributes
    ----------
    shape : tuple of int
        ``(H, W)`` of the scan it is of.
    background : BackgroundModel
        The bed colour, estimated on the copy (or as given).
    """

    shape: tuple[int, int]
    background: BackgroundModel
    _cuts: _Thresholds = field(repr=False)
    _first: _CoarseField = field(repr=False)


def coarse_look(
    preview: NDArray[np.uint8],
    shape: tuple[int, int],
    *,
    background: BackgroundModel | None = None,
    factor: int | None = None,
) -> CoarseLook:
    """The coarse half of :func:`segment_leaves` of a large scan, from a reduced copy of it.

    The bed colour, the cuts of the leaf rule and the coarse classification (which pixels
    are surely leaf or surely bed, and which must be looked at in full) need only the copy
    reduced by the scan's :func:`coarse_factor`: they can be worked out while the scan is
    still being decoded (on another thread).

    Parameters
    ----------
    preview : ndarray of uint8, shape (H // f, W // f, 3)
        The scan reduced by its :func:`coarse_factor` ``f`` (at least 2): the average of each
        ``f`` x ``f`` block of its pixels. A JPEG decoded at ``1 / f`` scale is one to within
        a few levels (the regions come out the same, at most a few
        pixels differ).
    shape : tuple of int
        ``(H, W)`` of the scan.
    background : BackgroundModel, optional
        As for :func:`segment_leaves`.
    factor : int, optional
        The copy's reduction, if not the scan's :func:`coarse_factor` (a coarser copy is
        quicker to look at; more of the scan is then classified in full). When the copy is
        no longer than :data:`BED_ESTIMATE_SIDE_PX`, the bed and the cuts are estimated on it
        as it is.

    Returns
    -------
    CoarseLook

    Raises
    ------
    ValueError
        If ``preview`` is not the size of the scan reduced by the factor (or that is 1: a
        scan that small is classified in full).
    """
    height, width = int(shape[0]), int(shape[1])
    f = coarse_factor((height, width)) if factor is None else int(factor)
    if f < 2 or preview.dtype != np.uint8 or preview.shape != (height // f, width // f, 3):
        raise ValueError(
            f"preview: shape {preview.shape} is not the {width} x {height} px scan "
            f"reduced by its coarse factor {f} (at least 2), as uint8 RGB"
        )
    coarse = (np.ascontiguousarray(preview), f)
    bg, cuts = _bed_and_cuts(_reduced_from((height, width), coarse), background)
    first = _coarse_field((height, width), bg, cuts, coarse)
    return CoarseLook((height, width), bg, cuts, first)


@dataclass(frozen=True)
class _Field:
    """The leaf rule over a whole scan, and the planes a component's clean-up reads.

    Built by :func:`_classify`. On a small scan the planes are computed everywhere. On a
    large one (longer than :data:`_COARSE_SIDE` px) the rule is first applied to a copy
    reduced by an integer factor ``f`` (box average). A coarse pixel is *sure* when it and
    its neighbours two deep are: leaf — at least :data:`_SURE_MARGIN` times as dark or as
    coloured as the cuts, and uniform (no channel varies by more than :data:`_SURE_RANGE`
    over the 3 x 3 neighbourhood); or bed — within half the cuts of the bed colour. Its
    pixels are then all taken to be so; every other pixel (the leaves' outlines, holes,
    spots, veins, dust, the scan's last rows and columns past the coarse grid) is classified
    at full resolution, exactly as on a small scan, in runs of tiles of :data:`_TILE_BLOCKS`
    coarse pixels with margins for the blur and the weak cut. What a box average can hide
    is small: a hole large enough to count (:data:`PINHOLE_FRACTION` is about 1.4 coarse
    pixels) shifts some coarse pixel's colour far out of uniformity, so the leaf around it
    is in doubt; a dark speck of a few pixels alone on the bed can pass for bed, but it
    would be dust (its sure surroundings keep it apart from everything else). On the
    project's real scans the mask equals the full-resolution rule's, on most to the pixel
    (at worst a 2- or 3-pixel speck differs).

    The planes of a window (:meth:`window`) are exact in the classified tiles and the coarse
    pixel's values elsewhere (the inside of a leaf and of the bed): what the clean-up steps
    read there (mean colour of a large hole, the share of chromatic tissue, median colours)
    are averages, which the coarse values keep.
    """

    fg: NDArray[np.bool_]  # the leaf rule, full resolution (edge strips not yet cleared)
    factor: int  # f: full-resolution pixels per coarse pixel (1: everything exact)
    planes: _Planes | None  # factor 1: the full planes
    coarse: _Planes | None  # factor > 1: the coarse planes
    runs: NDArray[np.intp]  # (n, 5): y0, y1, x0, x1 of each classified run, and where
    run_planes: _Planes | None  # ... in these planes (one strip, the runs side by side) its
    run_row: int  # first pixel is: column runs[:, 4], row run_row
    bed: BackgroundModel  # the bed colour the planes are measured from

    @property
    def sigma(self) -> float:
        """Sigma (px) of the blur the planes saw the scan through."""
        return _blur_sigma(self.fg.shape)

    def window(self, rows: slice, cols: slice) -> _Planes:
        """The planes (exact or coarse, see the class notes) of ``image[rows, cols]``."""
        if self.planes is not None:
            return self.planes.window(rows, cols)
        assert self.coarse is not None and self.run_planes is not None
        f = self.factor
        y0, y1, x0, x1 = int(rows.start), int(rows.stop), int(cols.start), int(cols.stop)
        # Coarse values, nearest-upsampled (rows past the coarse grid repeat its last row;
        # they are all classified at full resolution).
        hc, wc = self.coarse.chroma.shape
        cy0, cx0 = min(y0 // f, hc - 1), min(x0 // f, wc - 1)
        need_h, need_w = -(-y1 // f) - cy0, -(-x1 // f) - cx0
        parts = []
        for plane in (self.coarse.lab, self.coarse.chroma, self.coarse.dark):
            crop: NDArray[np.uint8] = plane[cy0 : cy0 + need_h, cx0 : cx0 + need_w]
            if crop.shape[0] < need_h or crop.shape[1] < need_w:
                crop = _border(
                    crop,
                    0,
                    need_h - crop.shape[0],
                    0,
                    need_w - crop.shape[1],
                    cv2.BORDER_REPLICATE,
                )
            up = np.asarray(
                cv2.resize(crop, None, fx=f, fy=f, interpolation=cv2.INTER_NEAREST), np.uint8
            )
            dy, dx = y0 - cy0 * f, x0 - cx0 * f
            parts.append(np.ascontiguousarray(up[dy : dy + y1 - y0, dx : dx + x1 - x0]))
        lab, chroma, dark = parts
        # The classified runs, exact.
        runs = self.runs
        hit = (runs[:, 0] < y1) & (runs[:, 1] > y0) & (runs[:, 2] < x1) & (runs[:, 3] > x0)
        top = self.run_row
        for r0, r1, c0, c1, at in runs[hit].tolist():
            a0, a1, b0, b1 = max(r0, y0), min(r1, y1), max(c0, x0), min(c1, x1)
            src = (slice(top + a0 - r0, top + a1 - r0), slice(at + b0 - c0, at + b1 - c0))
            dst = (slice(a0 - y0, a1 - y0), slice(b0 - x0, b1 - x0))
            lab[dst] = self.run_planes.lab[src]
            chroma[dst] = self.run_planes.chroma[src]
            dark[dst] = self.run_planes.dark[src]
        return _Planes(lab=lab, chroma=chroma, dark=dark)


def _classify(
    image: NDArray[np.uint8],
    bg: BackgroundModel,
    cuts: _Thresholds,
    coarse_copy: tuple[NDArray[np.uint8], int],
) -> _Field:
    """The leaf rule over ``image`` (see :class:`_Field`), edge strips not yet cleared.

    ``coarse_copy`` is :func:`_coarse` of ``image``.
    """
    factor = coarse_copy[1]
    if factor == 1:
        reach = _edge_reach(image.shape)
        planes = _Planes.of(image, bg)
        rule = _leaf_rule(planes, cuts, reach)
        return _Field(rule, 1, planes, None, np.zeros((0, 5), np.intp), None, 0, bg)
    return _refine(image, bg, cuts, _coarse_field(image.shape[:2], bg, cuts, coarse_copy))


@dataclass(frozen=True)
class _CoarseField:
    """The first, coarse half of :func:`_classify` of a large scan (needs only its copy)."""

    sure_leaf: NDArray[np.bool_]  # coarse pixels surely leaf (the rest: bed or in doubt)
    factor: int
    coarse: _Planes
    runs: NDArray[np.intp]  # (n, 5): what is in doubt, see _doubt_runs
    halo: int


def _coarse_field(
    shape: tuple[int, ...],
    bg: BackgroundModel,
    cuts: _Thresholds,
    coarse_copy: tuple[NDArray[np.uint8], int],
) -> _CoarseField:
    """The sure pixels of a scan of ``shape`` from its coarse copy, and the runs in doubt."""
    height, width = shape[:2]
    reach = _edge_reach(shape)
    small, f = coarse_copy
    hc, wc = small.shape[:2]
    coarse = _Planes.of(small, bg, blur=False)
    spread = cv2.morphologyEx(small, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
    # No channel varies by more than _SURE_RANGE (one pass, not a 3-wide reduce).
    uniform = np.asarray(cv2.inRange(spread, (0, 0, 0), (_SURE_RANGE,) * 3)) > 0
    sure_leaf = uniform & (
        _above(coarse.dark, _SURE_MARGIN * cuts.dark_strong)
        | _above(coarse.chroma, _SURE_MARGIN * cuts.chroma)
    )
    dark_cut = min(cuts.dark_weak, cuts.dark_strong)
    sure_bed = ~(_above(coarse.chroma, 0.5 * cuts.chroma) | _above(coarse.dark, 0.5 * dark_cut))
    # Sure only with sure neighbours two coarse pixels deep: then nothing in doubt (an
    # outline, a speck) lies within the blur and the weak cut's reach of a sure pixel.
    margin = np.ones((5, 5), np.uint8)
    sure_leaf = cv2.erode(sure_leaf.view(np.uint8), margin, borderValue=1).view(bool)
    sure_bed = cv2.erode(sure_bed.view(np.uint8), margin, borderValue=1).view(bool)

    # Bands of _TILE_BLOCKS coarse rows; in each, the runs of coarse columns with any
    # doubt. The rows and columns past the coarse grid (fewer than f) are always in doubt.
    n = _TILE_BLOCKS
    bands = -(-height // (n * f))
    grid = np.zeros((bands * n, wc + 1), bool)
    grid[:hc, :wc] = ~(sure_leaf | sure_bed)
    grid[hc:, :] = height > hc * f
    grid[:, wc:] = width > wc * f
    doubt: NDArray[np.bool_] = np.asarray(grid.reshape(bands, n, wc + 1).any(axis=1))
    sigma = _blur_sigma(shape)
    halo = (round(sigma * 6 + 1) | 1) // 2 + reach + 1  # OpenCV's 8-bit Gaussian support
    runs = _doubt_runs(doubt, n * f, f, halo, height, width)
    return _CoarseField(sure_leaf, f, coarse, runs, halo)


def _refine(
    image: NDArray[np.uint8], bg: BackgroundModel, cuts: _Thresholds, first: _CoarseField
) -> _Field:
    """:func:`_classify` of a large scan, its coarse half done: the runs in doubt classified.

    Returns a new field (``first`` is left as it is).
    """
    height, width = image.shape[:2]
    reach = _edge_reach(image.shape)
    f, runs, halo = first.factor, first.runs.copy(), first.halo
    hc, wc = first.sure_leaf.shape
    fg = np.zeros((height, width), bool)
    fg[: hc * f, : wc * f] = cv2.resize(
        first.sure_leaf.view(np.uint8), None, fx=f, fy=f, interpolation=cv2.INTER_NEAREST
    ).view(bool)
    run_planes = _classify_runs(image, bg, cuts, runs, reach, halo, fg)
    return _Field(fg, first.factor, None, first.coarse, runs, run_planes, halo, bg)


def _doubt_runs(
    doubt: NDArray[np.bool_], band: int, f: int, halo: int, height: int, width: int
) -> NDArray[np.intp]:
    """Runs of doubtful coarse columns in each band, in pixels: ``(y0, y1, x0, x1, 0)``.

    Runs closer than their two margins are merged (classifying the gap costs less).
    """
    padded = np.zeros((doubt.shape[0], doubt.shape[1] + 2), np.int8)
    padded[:, 1:-1] = doubt
    step = np.diff(padded, axis=1)
    starts, ends = np.argwhere(step == 1), np.argwhere(step == -1)
    gap = -(-2 * halo // f)
    join = (starts[1:, 0] == ends[:-1, 0]) & (starts[1:, 1] - ends[:-1, 1] <= gap)
    first = np.concatenate([[True], ~join]) if len(starts) else np.zeros(0, bool)
    last = np.concatenate([~join, [True]]) if len(starts) else np.zeros(0, bool)
    starts, ends = starts[first], ends[last]
    runs = np.zeros((len(starts), 5), np.intp)
    runs[:, 0] = starts[:, 0] * band
    runs[:, 1] = np.minimum((starts[:, 0] + 1) * band, height)
    runs[:, 2] = starts[:, 1] * f
    runs[:, 3] = np.minimum(ends[:, 1] * f, width)
    keep = (runs[:, 0] < runs[:, 1]) & (runs[:, 2] < runs[:, 3])
    return runs[keep]


def _classify_runs(
    image: NDArray[np.uint8],
    bg: BackgroundModel,
    cuts: _Thresholds,
    runs: NDArray[np.intp],
    reach: int,
    halo: int,
    fg: NDArray[np.bool_],
) -> _Planes:
    """Apply the leaf rule at full resolution to ``runs`` (written into ``fg``).

    The runs, each with a ``halo`` for the blur and the weak cut (reflected at the image's
    edges, as the whole-image blur does), are laid side by side in one strip, so that each
    step runs once; the margins keep them from influencing each other. Returns the strip's
    planes, and sets the column of each run's first pixel in them (``runs[:, 4]``; its row
    is ``halo``).
    """
    height, width = image.shape[:2]
    tall = int((runs[:, 1] - runs[:, 0]).max(initial=1)) + 2 * halo
    if len(runs) == 0:  # nothing in doubt (e.g. a blank page): an empty strip
        empty = np.zeros((tall, 0), np.uint8)
        return _Planes(lab=np.zeros((tall, 0, 3), np.uint8), chroma=empty, dark=empty.copy())
    widths = runs[:, 3] - runs[:, 2] + 2 * halo
    runs[:, 4] = np.cumsum(widths) - widths + halo
    strip = np.empty((tall, int(widths.sum()), 3), np.uint8)
    for r0, _, c0, c1, at in runs.tolist():
        y0, y1, x0, x1 = r0 - halo, r0 - halo + tall, c0 - halo, c1 + halo
        a0, a1, b0, b1 = max(y0, 0), min(y1, height), max(x0, 0), min(x1, width)
        cell = image[a0:a1, b0:b1]
        if a0 > y0 or a1 < y1 or b0 > x0 or b1 < x1:
            cell = _border(cell, a0 - y0, y1 - a1, b0 - x0, x1 - b1, cv2.BORDER_REFLECT_101)
        strip[:, at - halo : at + c1 - c0 + halo] = cell
    planes = _Planes.of(strip, bg, sigma=_blur_sigma(image.shape))
    rule = _leaf_rule(planes, cuts, reach)
    for r0, r1, c0, c1, at in runs.tolist():
        fg[r0:r1, c0:c1] = rule[halo : halo + r1 - r0, at : at + c1 - c0]
    return planes
