"""The petiole's search on the leaf's medial axis (working resolution).

The leaf's skeleton, on a copy at most :data:`SKELETON_MAX_SIDE_PX` pixels a side, becomes a
graph (:func:`_skeleton_graph`); :class:`_Tree` holds the shortest path from every node to
the blade's centre, and from every free end the path is read while the tissue stays narrow.
:func:`_petiole_section` measures the petiole-like start of such a path's width profile and
:func:`_is_petiole` applies the tests of :mod:`leafstudio.digitize.petiole`;
:func:`_find_petiole` returns the longest section that passes them (a :class:`_Candidate`),
which :mod:`leafstudio.digitize._centreline` refines at full resolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph
from skimage.morphology import skeletonize

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Longest side (px) of the reduced copy of a leaf its skeleton is computed on (a larger
#: tissue image over twice that is first searched for its leaf on a copy this size).
SKELETON_MAX_SIDE_PX = 800
#: Width slope dw/ds (dimensionless) that marks the blade's widening at the junction.
JUNCTION_SLOPE = 0.3
#: Largest width slope of a petiole (over the middle of its length); lobes and leaf tips
#: taper faster.
MAX_TAPER_SLOPE = 0.1
#: Smallest fraction of a petiole's length whose width is within 0.5-1.6 x its median: a
#: petiole is a strip of roughly constant width, not a flap hanging from a narrow neck.
MIN_UNIFORMITY = 0.7
#: Smallest width of a petiole's first fifth (from its free end) relative to its median: a
#: petiole is cut or broken off, or swells into a pulvinus, at its free end, while an
#: acuminate or drip tip, as narrow and as long, narrows to its point.
MIN_END_RATIO = 0.75

#: Width resolution (px) of a profile read off the distance transform (``2 d - 1`` moves in
#: steps of about 2 px on a thin strip): a petiole at most :data:`THIN_WIDTH_PX` wide may
#: change by this much over its length, and narrow by it at its end, without tapering.
WIDTH_STEP_PX = 2.0
#: Widest petiole (working px) whose taper and end tests allow for :data:`WIDTH_STEP_PX`.
THIN_WIDTH_PX = 6.0
#: A *stub* (a petiole too short for ``min_elongation``: a few mm of stalk left on the leaf)
#: is at least this many times as long as wide, counting the half width to its cut end...
STUB_MIN_ELONGATION = 1.2
#: ... is at most this fraction of the blade-width threshold wide ...
STUB_MAX_WIDTH_RATIO = 0.5
#: ... keeps its width (:attr:`_Section.uniform`) along at least this fraction of it ...
STUB_MIN_UNIFORMITY = 0.9
#: ... and the blade widens from it at a width slope of at least this (its margins leave the
#: stalk at a clear angle, unlike a leaf tip or a lobe that widens all along).
STUB_MIN_SHOULDER = 1.0

#: Depth (working px) kept beyond the deepest tissue a petiole's path is read in (see
#: :func:`_skeleton_of_rim`).
RIM_MARGIN_PX = 18.0

__all__ = [
    "JUNCTION_SLOPE",
    "MAX_TAPER_SLOPE",
    "MIN_END_RATIO",
    "MIN_UNIFORMITY",
    "RIM_MARGIN_PX",
    "SKELETON_MAX_SIDE_PX",
    "_Candidate",
    "_Section",
    "_arc_length",
    "_find_petiole",
    "_is_petiole",
    "_petiole_section",
]


def _largest_component(mask: NDArray[np.uint8]) -> NDArray[np.uint8]:
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return np.zeros_like(mask)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return np.asarray(labels == k, dtype=np.uint8)


def _skeleton_graph(
    skeleton: BoolArray,
) -> tuple[NDArray[np.intp], NDArray[np.intp], sparse.csr_matrix]:
    rr, cc = np.nonzero(skeleton)
    index = np.full(skeleton.shape, -1, dtype=np.int64)
    index[rr, cc] = np.arange(rr.size)
    src, dst, weight = [], [], []
    h, w = skeleton.shape
    for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
        r2, c2 = rr + dr, cc + dc
        ok = (r2 >= 0) & (r2 < h) & (c2 >= 0) & (c2 < w)
        j = np.full(rr.size, -1, dtype=np.int64)
        j[ok] = index[r2[ok], c2[ok]]
        good = j >= 0
        src.append(np.nonzero(good)[0])
        dst.append(j[good])
        weight.append(np.full(int(good.sum()), math.hypot(dr, dc)))
    s, d, wt = np.concatenate(src), np.concatenate(dst), np.concatenate(weight)
    graph = sparse.coo_matrix((wt, (s, d)), shape=(rr.size, rr.size)).tocsr()
    return rr, cc, (graph + graph.T).tocsr()


def _arc_length(points: FloatArray) -> FloatArray:
    seg = np.hypot(*np.diff(points, axis=0).T) if points.shape[0] > 1 else np.zeros(0)
    return np.concatenate([[0.0], np.cumsum(seg)])


@dataclass(frozen=True)
class _Section:
    junction: int  # index along the path
    median_width: float
    length: float  # arc length, free end to junction
    taper: float  # robust width slope over the middle of the section
    uniform: float  # fraction of the section whose width is near the median
    end_ratio: float  # median width of the first fifth (at the free end) / median width
    shoulder: float = 0.0  # mean width slope over 1.5 median widths past the junction


def _petiole_section(
    widths: FloatArray, s: FloatArray, wide: float, smooth: float
) -> _Section | None:
    """The petiole-like start of a width profile measured from a free end, if any."""
    w = ndimage.gaussian_filter1d(widths, smooth, mode="nearest") if smooth > 0 else widths
    over = np.nonzero(w > wide)[0]
    end = int(over[0]) if over.size else w.size
    if end < 4:
        return None
    median = float(np.median(w[:end]))
    high = min(wide, 3.0 * median)
    below = np.nonzero(w[:end] <= high)[0]
    j = int(below[-1])
    slope = np.gradient(w, s) if w.size > 1 else np.zeros_like(w)
    while j > 0 and slope[j] >= JUNCTION_SLOPE:
        j -= 1
    if j < 3:
        return None
    median = float(np.median(w[: j + 1]))
    # Taper: the change of the median width from the 20-50 % stretch of the section to the
    # 50-80 % one, per unit length (a lobe's or a tip's width ramps up all along; a
    # petiole's may flare at its ends, which this ignores).
    k = np.searchsorted(s, s[0] + (s[j] - s[0]) * np.array([0.2, 0.5, 0.8]))
    first, second = w[k[0] : max(k[1], k[0] + 1)], w[k[1] : max(k[2], k[1] + 1)]
    run = max(float(s[k[2]] - s[k[0]]) / 2.0, 1e-9)
    taper = (float(np.median(second)) - float(np.median(first))) / run
    near = (w[: j + 1] >= 0.5 * median) & (w[: j + 1] <= 1.6 * median)
    free_end = w[: max(2, round(0.2 * (j + 1)))]
    past = int(np.searchsorted(s, s[j] + 1.5 * median))
    past = min(max(past, j + 1), w.size - 1)
    shoulder = float(w[past] - w[j]) / max(float(s[past] - s[j]), 1e-9) if past > j else 0.0
    return _Section(
        junction=j,
        median_width=median,
        length=float(s[j] - s[0]),
        taper=taper,
        uniform=float(np.mean(near)),
        end_ratio=float(np.median(free_end)) / max(median, 1e-9),
        shoulder=shoulder,
    )


def _is_petiole(section: _Section | None, min_elongation: float) -> bool:
    """Whether a section passes the petiole tests (:mod:`leafstudio.digitize.petiole`).

    On a thin one (median width at most :data:`THIN_WIDTH_PX`) the taper and the free
    end's width are allowed one :data:`WIDTH_STEP_PX` step of the width's resolution.
    """
    if section is None:
        return False
    width = max(section.median_width, 1.0)
    taper, end_ratio = MAX_TAPER_SLOPE, MIN_END_RATIO
    if width <= THIN_WIDTH_PX:
        taper += WIDTH_STEP_PX / max(0.3 * section.length, 1e-9)
        end_ratio -= WIDTH_STEP_PX / width
    return (
        section.length >= min_elongation * width
        and abs(section.taper) <= taper
        and section.uniform >= MIN_UNIFORMITY
        and section.end_ratio >= end_ratio
    )


def _is_stub(section: _Section | None, wide: float) -> bool:
    """Whether a section that is too short for a petiole is a stub of one.

    A stalk cut a few mm from the blade: no wider than :data:`STUB_MAX_WIDTH_RATIO` of the
    blade-width threshold ``wide``, :data:`STUB_MIN_ELONGATION` times as long as wide
    (with the half width between the skeleton's end and the cut), of uniform width (a stub
    is too short for a taper to mean anything), not narrowing to its end, and met by the
    blade at a shoulder (:data:`STUB_MIN_SHOULDER`).
    """
    if section is None:
        return False
    width = max(section.median_width, 1.0)
    return (
        width <= STUB_MAX_WIDTH_RATIO * wide
        and section.length + 0.5 * width >= STUB_MIN_ELONGATION * width
        and section.uniform >= STUB_MIN_UNIFORMITY
        and section.end_ratio >= 0.5
        and section.shoulder >= STUB_MIN_SHOULDER
    )


@dataclass(frozen=True)
class _Candidate:
    path_crop: FloatArray  # (n, 2) crop coordinates, free end first, into the blade
    wide_crop: float  # blade-width threshold in crop px
    section: _Section  # at working resolution
    scale: float  # working px per crop px


def _find_petiole(
    crop: NDArray[np.uint8], max_width_ratio: float, min_elongation: float
) -> _Candidate | None:
    """The longest petiole-like path of the crop's working copy's skeleton, if any.

    Every free end of the skeleton is followed towards the blade's centre (:class:`_Tree`);
    the longest path whose width profile passes :func:`_is_petiole` wins.
    """
    h, w = crop.shape
    small = _skeleton_copy(crop)
    sy, sx = small.shape[0] / h, small.shape[1] / w
    if small.sum() < 16:
        return None
    dist = cv2.distanceTransform(small.view(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    skeleton, core_depth = _skeleton_of_rim(small, dist, max_width_ratio)
    rr, cc, graph = _skeleton_graph(skeleton)
    if rr.size < 8:
        return None
    tree = _Tree.of(rr, cc, graph, dist, core_depth, max_width_ratio)
    if tree is None:
        return None
    best = tree.longest_petiole(min_elongation)
    if best is None:
        return None
    path, sec = best
    pts = tree.points(path)
    # Working pixel (i, j) covers crop pixels around ((i + 0.5) / s - 0.5).
    path_crop = np.stack([(pts[:, 0] + 0.5) / sy - 0.5, (pts[:, 1] + 0.5) / sx - 0.5], axis=1)
    scale = min(sy, sx)
    return _Candidate(path_crop=path_crop, wide_crop=tree.wide / scale, section=sec, scale=scale)


def _skeleton_copy(crop: NDArray[np.uint8]) -> BoolArray:
    """The crop the skeleton is found on: at most :data:`SKELETON_MAX_SIDE_PX` a side.

    A larger crop is reduced (area average cut at one half) and its largest component kept.
    """
    h, w = crop.shape
    scale = min(1.0, SKELETON_MAX_SIDE_PX / max(h, w))
    if scale >= 1.0:
        return crop.view(bool)
    size = (max(1, round(w * scale)), max(1, round(h * scale)))
    small = cv2.resize(crop * np.uint8(255), size, interpolation=cv2.INTER_AREA) > 127
    return _largest_component(small.view(np.uint8)).view(bool)


@dataclass(frozen=True)
class _Tree:
    """The skeleton's nodes and the shortest path from each to the blade's centre."""

    rr: NDArray[np.intp]  # node rows
    cc: NDArray[np.intp]  # node columns
    width: FloatArray  # the tissue's width ``2 d - 1`` at each node
    degree: NDArray[np.intp]  # neighbours of each node in the skeleton
    pred: NDArray[np.int32]  # each node's next node towards the centre (< 0: none)
    centre: int  # the centre's node (``rr.size``: an extra node, see `through_core`)
    through_core: bool  # the rim's skeleton: the centre stands for the removed core
    wide: float  # width (working px) above which tissue is blade

    @classmethod
    def of(
        cls,
        rr: NDArray[np.intp],
        cc: NDArray[np.intp],
        graph: sparse.csr_matrix,
        dist: NDArray[Any],
        core_depth: float | None,
        max_width_ratio: float,
    ) -> _Tree | None:
        """The tree of a skeleton graph (:func:`_skeleton_of_rim`'s ``core_depth``).

        None when the rim's skeleton has no node next to the removed core.
        """
        node_width = np.asarray(2.0 * dist[rr, cc] - 1.0, dtype=np.float64)
        degree = np.diff(graph.indptr)
        if core_depth is None:  # the whole skeleton: its widest point is the blade's centre
            centre = int(np.argmax(node_width))
            wide = max_width_ratio * float(node_width[centre])
        else:
            # The rim's skeleton: every node next to the removed core stands for the centre
            # (one extra node joined to them all).
            wide = max_width_ratio * (2.0 * float(dist.max()) - 1.0)
            centre = rr.size
            inner = np.flatnonzero(dist[rr, cc] >= core_depth)
            if inner.size == 0:
                return None
            link = sparse.csr_matrix(
                (np.full(inner.size, 1e-9), (inner, np.full(inner.size, centre))),
                shape=(rr.size + 1, rr.size + 1),
            )
            graph = sparse.block_diag([graph, sparse.csr_matrix((1, 1))], format="csr")
            graph = (graph + link + link.T).tocsr()
        _, pred = csgraph.dijkstra(graph, indices=centre, return_predecessors=True)
        return cls(
            rr, cc, node_width, degree, pred[: rr.size], centre, core_depth is not None, wide
        )

    def points(self, path: list[int]) -> FloatArray:
        """The ``(row, col)`` points of the nodes ``path``."""
        return np.stack([self.rr[path], self.cc[path]], axis=1).astype(np.float64)

    def path_from(self, end: int) -> list[int]:
        """The nodes from ``end`` towards the centre, until 8 of them are blade-wide."""
        path = [end]
        node = end
        beyond = 0
        while beyond < 8:
            node = int(self.pred[node])
            if node == self.centre and self.through_core:
                break
            path.append(node)
            if node == self.centre:
                break
            if self.width[node] > self.wide:
                beyond += 1
        return path

    def longest_petiole(self, min_elongation: float) -> tuple[list[int], _Section] | None:
        """The path from a free end whose start is the longest petiole, and that section."""
        ends = np.nonzero((self.degree == 1) & (self.pred >= 0))[0]
        best: tuple[float, list[int], _Section] | None = None
        stub: tuple[float, list[int], _Section] | None = None
        for end in ends.tolist():
            path = self.path_from(end)
            pts = self.points(path)
            sec = _petiole_section(self.width[path], _arc_length(pts), self.wide, smooth=1.0)
            if sec is None:
                continue
            if _is_petiole(sec, min_elongation):
                if best is None or sec.length > best[0]:
                    best = (sec.length, path, sec)
            elif _is_stub(sec, self.wide) and (stub is None or sec.shoulder > stub[0]):
                stub = (sec.shoulder, path, sec)
        found = best if best is not None else stub
        return None if found is None else (found[1], found[2])


def _skeleton_of_rim(
    small: BoolArray, dist: NDArray[Any], max_width_ratio: float
) -> tuple[BoolArray, float | None]:
    """The skeleton of ``small`` where a petiole's path can run, and the depth of its core.

    A petiole's path is only read where the tissue is at most ``wide`` wide (its depth, the
    distance to the background, at most ``d = (wide + 1) / 2``) and a few nodes beyond. The
    thinning that finds the skeleton peels the shape one layer per pass, so a broad blade's
    deep core costs most of the passes and none of it is read. So the core deeper than
    ``T = 2 d + 2 m`` (``m`` = :data:`RIM_MARGIN_PX`) is cut out and the rim left is thinned:
    its skeleton is the leaf's wherever the depth is well under ``T / 2`` (a medial point is
    decided by the outline within its own depth, and the hole is farther away than that),
    which covers the path up to ``m - 2`` px of depth past ``d``. The rim's skeleton closes
    round the hole at depth ~``T / 2``; nodes at least ``T / 2 - 2`` deep stand for the
    centre (the returned depth). When the blade is not that much deeper than a petiole
    could be wide, the whole shape is thinned (depth None).
    """
    deepest = float(dist.max())
    wide = max_width_ratio * (2.0 * deepest - 1.0)
    core = (wide + 1.0) + 2.0 * RIM_MARGIN_PX
    if deepest <= core + 4.0:
        whole: BoolArray = skeletonize(small)  # type: ignore[no-untyped-call]
        return whole, None
    rim = small & (dist <= core)
    skeleton: BoolArray = skeletonize(rim)  # type: ignore[no-untyped-call]
    return skeleton, 0.5 * core - 2.0
