"""Split a leaf mask into petiole and blade; find the junction, the tip and the midrib.

The petiole is a thin, elongated, roughly constant-width protrusion of the tissue. It is
found on the medial axis of the leaf with its holes filled (holes do not change the outline,
and specks of background inside the tissue would pinch the distance transform): a skeleton
(computed on a copy at most :data:`SKELETON_MAX_SIDE_PX` pixels a side, for speed) is turned
into a graph, and from every free end of the skeleton the path towards the blade's centre
(the skeleton point farthest from the background) is followed while the local width
``2 d - 1`` (``d`` = Euclidean distance to the background, pixel-centre convention) stays
below ``max_width_ratio`` times the blade's widest inscribed disc. Along that path:

* the **junction** is where the narrow-to-wide transition starts: from the last point no
  wider than 3 x the section's median width before the path turns blade-wide, walk back
  while the width still rises steeply (slope ``dw/ds`` of at least :data:`JUNCTION_SLOPE`);
* the section from the free end to the junction is a **petiole** only if it is elongated
  (length >= ``min_elongation`` x its median width), does not taper like a lobe or a leaf
  tip (its width slope over the middle of its length is below :data:`MAX_TAPER_SLOPE`), is
  a strip of roughly constant width (:data:`MIN_UNIFORMITY`) and keeps its width to its free
  end (:data:`MIN_END_RATIO`, unlike an acuminate tip). The longest such section wins; a leaf
  without one is reported as such (``present=False``), none is invented.

The winner is refined at full resolution: the path is snapped onto the distance ridge,
smoothed over half a petiole width and resampled every pixel, the widths are read from the
full-resolution distance transform, and the skeleton's end is extended straight along the
petiole to the tissue's edge to give the **base** (the free end). The **petiole mask** is
the tissue connected to the centreline inside generous discs along it (1.5 x the local
half-width), behind the line across the centreline at the junction, plus any scrap of
tissue the cut leaves hanging from it; the **blade mask** is the rest of the leaf.

The **tip** is the blade point farthest from the junction along the blade's main axis,
taken between the petiole's direction at the junction and the direction from the junction
to the blade's centroid (weighted 1 : 2), so the basal lobes of cordate leaves (which lie
behind the junction) and the side lobes of palmate ones (which lie off the axis) do not
win. The **midrib** is the segment junction -> tip. Without a petiole, the blade's principal
axis is used, with the base at the end lower in the image (scans are usually laid tip-up).

Limits: a silhouette cannot tell a petiole from a long, narrow tip of constant width (a
curled drip tip at 100 dpi passes every test above), nor see a petiole shorter than
``min_elongation`` widths, which is then reported absent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage, sparse
from scipy.sparse import csgraph
from skimage.morphology import skeletonize

from leafstudio.digitize.imaging import fill_holes

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Longest side (px) of the reduced copy of a leaf its skeleton is computed on (a larger
#: tissue image over twice that is first searched for its leaf on a copy this size).
SKELETON_MAX_SIDE_PX = 800
#: Width (relative to the blade's widest inscribed disc) above which tissue is blade.
DEFAULT_MAX_WIDTH_RATIO = 0.2
#: A petiole is at least this many times as long as it is wide.
DEFAULT_MIN_ELONGATION = 4.0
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

__all__ = [
    "DEFAULT_MAX_WIDTH_RATIO",
    "DEFAULT_MIN_ELONGATION",
    "JUNCTION_SLOPE",
    "MAX_TAPER_SLOPE",
    "MIN_END_RATIO",
    "MIN_UNIFORMITY",
    "SKELETON_MAX_SIDE_PX",
    "PetioleSplit",
    "split_component",
    "split_petiole",
]


@dataclass(frozen=True, eq=False)
class PetioleSplit:
    """Petiole and blade of one leaf mask, with the landmarks that place the leaf frame.

    All points are image ``(row, col)`` pixels (pixel centres at integers), all lengths
    pixels unless named ``_cm``.

    Attributes
    ----------
    present : bool
        Whether a petiole was found.
    base_px : tuple of float
        The petiole's free end; without a petiole, the blade's base.
    junction_px : tuple of float
        Where the petiole meets the blade (equal to `base_px` without a petiole).
    tip_px : tuple of float
        The blade's tip.
    centreline_px : ndarray, shape (K, 2)
        Base to junction, about one point per pixel of arc; empty without a petiole.
    width_profile_px : ndarray, shape (K,)
        The tissue's local width at each centreline point (the base's is the next point's).
    length_px : float
        Arc length of the centreline (0 without a petiole).
    mean_width_px, base_width_px, top_width_px : float
        Mean width along the petiole, and its median width over the first and the last 15 %
        of it (the tube's two radii are half of these).
    midrib_px : ndarray, shape (2, 2)
        Junction and tip.
    blade_length_px : float
        Junction (or base) to tip.
    blade_width_px : float
        The blade's extent across the midrib.
    blade_mask, petiole_mask : ndarray of bool
        Same shape as the input; disjoint; their union is the leaf's tissue (its largest
        8-connected component: specks elsewhere in the mask are ignored).
    px_per_cm : float or None
        The scale passed in, for the ``_cm`` properties.
    """

    present: bool
    base_px: tuple[float, float]
    junction_px: tuple[float, float]
    tip_px: tuple[float, float]
    centreline_px: FloatArray
    width_profile_px: FloatArray
    length_px: float
    mean_width_px: float
    base_width_px: float
    top_width_px: float
    midrib_px: FloatArray
    blade_length_px: float
    blade_width_px: float
    blade_mask: BoolArray
    petiole_mask: BoolArray
    px_per_cm: float | None = None

    def _cm(self, value_px: float) -> float | None:
        return None if self.px_per_cm is None else value_px / self.px_per_cm

    @property
    def length_cm(self) -> float | None:
        """Petiole length in cm (None without a scale)."""
        return self._cm(self.length_px)

    @property
    def mean_width_cm(self) -> float | None:
        """Petiole mean width in cm (None without a scale)."""
        return self._cm(self.mean_width_px)

    @property
    def blade_length_cm(self) -> float | None:
        """Blade length in cm (None without a scale)."""
        return self._cm(self.blade_length_px)

    @property
    def axis_px(self) -> tuple[float, float]:
        """Unit ``(d_row, d_col)`` for the leaf frame's +Z: the petiole's chord, else the midrib."""
        b = np.asarray(self.base_px)
        far = np.asarray(self.junction_px) if self.present else np.asarray(self.tip_px)
        d = far - b
        if float(np.hypot(*d)) < 1e-9:
            d = np.asarray(self.tip_px) - b
        n = float(np.hypot(*d))
        return (float(d[0] / n), float(d[1] / n)) if n > 0 else (-1.0, 0.0)


# ---------------------------------------------------------------------------------------------
# helpers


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
    return _Section(
        junction=j,
        median_width=median,
        length=float(s[j] - s[0]),
        taper=taper,
        uniform=float(np.mean(near)),
        end_ratio=float(np.median(free_end)) / max(median, 1e-9),
    )


def _is_petiole(section: _Section | None, min_elongation: float) -> bool:
    return (
        section is not None
        and section.length >= min_elongation * max(section.median_width, 1.0)
        and abs(section.taper) <= MAX_TAPER_SLOPE
        and section.uniform >= MIN_UNIFORMITY
        and section.end_ratio >= MIN_END_RATIO
    )


# ---------------------------------------------------------------------------------------------
# the split


def split_petiole(
    mask: ArrayLike,
    *,
    px_per_cm: float | None = None,
    max_width_ratio: float = DEFAULT_MAX_WIDTH_RATIO,
    min_elongation: float = DEFAULT_MIN_ELONGATION,
) -> PetioleSplit:
    """Find the petiole (if any), the junction, the tip and the midrib of a leaf mask.

    Parameters
    ----------
    mask : array_like, shape (rows, cols)
        Leaf tissue (nonzero / True); holes are False. Only its largest 8-connected
        component is analysed.
    px_per_cm : float, optional
        The scan's scale; only used for the ``_cm`` properties of the result.
    max_width_ratio : float
        Tissue narrower than this fraction of the blade's widest inscribed disc can be
        petiole.
    min_elongation : float
        Shortest petiole, in multiples of its median width.

    Returns
    -------
    PetioleSplit
        The petiole's centreline, length and widths, the junction, base and tip, the midrib
        and the blade and petiole masks.

    Raises
    ------
    ValueError
        If the mask is not 2-D or holds no tissue, or for a bad parameter.

    Examples
    --------
    >>> import cv2
    >>> leaf = np.zeros((400, 300), np.uint8)
    >>> _ = cv2.ellipse(leaf, (150, 130), (80, 110), 0, 0, 360, 1, -1)
    >>> _ = cv2.line(leaf, (150, 230), (150, 380), 1, 7)  # leaves the blade at row 240
    >>> split = split_petiole(leaf, px_per_cm=40.0)
    >>> split.present, abs(split.length_px - 143.5) < 5, abs(split.junction_px[0] - 240) < 6
    (True, True, True)
    """
    image = np.asarray(mask)
    if image.ndim != 2:
        raise ValueError(f"mask: must be 2-D, got shape {image.shape}")
    if image.size == 0:
        raise ValueError("mask: holds no tissue")
    if px_per_cm is not None and not (float(px_per_cm) > 0.0 and math.isfinite(px_per_cm)):
        raise ValueError(f"px_per_cm: must be finite and > 0, got {px_per_cm!r}")
    if not 0.0 < float(max_width_ratio) <= 1.0:
        raise ValueError(f"max_width_ratio: must be in (0, 1], got {max_width_ratio!r}")
    if not float(min_elongation) > 0.0:
        raise ValueError(f"min_elongation: must be > 0, got {min_elongation!r}")
    crop, origin = _leaf_crop((image != 0).view(np.uint8), pad=2)
    # Widths and the skeleton are measured on the leaf with its holes filled: a petiole is a
    # protrusion of the outline, and specks of background inside the tissue (glare, JPEG
    # noise, herbivory) would otherwise pinch the distance transform and fork the skeleton.
    filled = fill_holes(crop.view(np.bool_)).view(np.uint8)
    return _split(crop, filled, origin, image.shape, px_per_cm, max_width_ratio, min_elongation)


def split_component(
    component: NDArray[np.bool_],
    filled: NDArray[np.bool_],
    origin: tuple[int, int],
    shape: tuple[int, int],
) -> PetioleSplit:
    """:func:`split_petiole` of a leaf already known to be one component, with defaults.

    The same result as ``split_petiole(mask)`` for a ``mask`` of shape ``shape`` holding
    ``component`` (one 8-connected component, tight in its bounding box) at ``origin``
    (its first pixel's ``(row, col)``) and nothing else, without labelling the mask again
    or filling its holes: ``filled`` is ``component`` with every hole filled (background
    not 4-connected to the outside), as :class:`~leafstudio.digitize.segment.LeafRegion`
    holds them.

    Parameters
    ----------
    component, filled : ndarray of bool, shape (h, w)
        The leaf's tissue and its outline's interior.
    origin : tuple of int
        ``(row, col)`` of ``component[0, 0]`` in the mask.
    shape : tuple of int
        ``(rows, cols)`` of the mask the returned masks and points refer to.

    Returns
    -------
    PetioleSplit
    """
    if component.ndim != 2 or component.shape != filled.shape or not component.any():
        raise ValueError("component: must be a non-empty 2-D mask the shape of filled")
    crop = np.pad(component, 2).view(np.uint8)
    holes_filled = np.pad(filled, 2).view(np.uint8)
    at = (origin[0] - 2, origin[1] - 2)
    return _split(
        crop, holes_filled, at, shape, None, DEFAULT_MAX_WIDTH_RATIO, DEFAULT_MIN_ELONGATION
    )


def _split(
    crop: NDArray[np.uint8],
    filled: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    px_per_cm: float | None,
    max_width_ratio: float,
    min_elongation: float,
) -> PetioleSplit:
    """The split of the leaf ``crop`` (0/1, 2 px of background round it), holes ``filled``."""
    candidate = _find_petiole(filled, max_width_ratio, min_elongation)
    if candidate is None:
        return _no_petiole(crop, origin, shape, px_per_cm)
    return _with_petiole(crop, filled, origin, shape, candidate, px_per_cm)


def _leaf_crop(tissue: NDArray[np.uint8], pad: int) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """The largest 8-connected component, cropped to its bounding box plus `pad` zeros.

    Returns the crop (0/1) and the image position ``(row, col)`` of its first pixel.
    """
    tissue = np.ascontiguousarray(tissue)
    if cv2.connectedComponents(tissue, connectivity=8)[0] == 2:  # one component: no stats
        x, y, bw, bh = cv2.boundingRect(tissue)
        return np.pad(tissue[y : y + bh, x : x + bw] > 0, pad).view(np.uint8), (y - pad, x - pad)
    h, w = tissue.shape
    r0, r1, c0, c1 = 0, h, 0, w
    if max(h, w) > 2 * SKELETON_MAX_SIDE_PX:
        # Locate the leaf on a coarse copy first ("any tissue" keeps connectivity), so the
        # full-resolution labelling only runs over the leaf's box.
        f = SKELETON_MAX_SIDE_PX / max(h, w)
        size = (max(1, round(w * f)), max(1, round(h * f)))
        coarse = (cv2.resize(tissue, size, interpolation=cv2.INTER_AREA) > 0).view(np.uint8)
        n, _, stats, _ = cv2.connectedComponentsWithStats(coarse, connectivity=8)
        if n > 1:
            k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
            x, y, bw, bh = (int(v) for v in stats[k, :4])
            sy, sx = h / size[1], w / size[0]
            r0, r1 = max(0, math.floor(y * sy) - 2), min(h, math.ceil((y + bh) * sy) + 2)
            c0, c1 = max(0, math.floor(x * sx) - 2), min(w, math.ceil((x + bw) * sx) + 2)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(
        np.ascontiguousarray(tissue[r0:r1, c0:c1]), connectivity=8
    )
    if n <= 1:
        raise ValueError("mask: holds no tissue")
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    x, y, bw, bh = (int(v) for v in stats[k, :4])
    leaf = (labels[y : y + bh, x : x + bw] == k).view(np.uint8)
    return np.pad(leaf, pad), (r0 + y - pad, c0 + x - pad)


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
        for end in ends.tolist():
            path = self.path_from(end)
            pts = self.points(path)
            sec = _petiole_section(self.width[path], _arc_length(pts), self.wide, smooth=1.0)
            if (
                sec is not None
                and _is_petiole(sec, min_elongation)
                and (best is None or sec.length > best[0])
            ):
                best = (sec.length, path, sec)
        return None if best is None else (best[1], best[2])


#: Depth (working px) kept beyond the deepest tissue a petiole's path is read in (see
#: :func:`_skeleton_of_rim`).
RIM_MARGIN_PX = 18.0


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


def _with_petiole(
    crop: NDArray[np.uint8],
    filled: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    candidate: _Candidate,
    px_per_cm: float | None,
) -> PetioleSplit:
    r0, c0 = origin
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
    tissue_win = crop[lo[0] : hi[0], lo[1] : hi[1]] > 0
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
    j = max(j, 1)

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
    length = float(_arc_length(line)[-1])
    k = max(1, math.ceil(0.15 * prof.size))
    base_width = float(np.median(prof[:k]))
    top_width = float(np.median(prof[-k:]))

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
    blade_crop = (crop > 0) & ~petiole_crop

    offset = np.array([r0, c0], dtype=np.float64)
    blade_mask = _uncrop(blade_crop, shape, origin)
    petiole_mask = _uncrop(petiole_crop, shape, origin)
    junction_full = junction + offset
    axis = _blade_axis(blade_crop, junction, tangent)
    tip, blade_len, blade_wid = _tip(blade_crop, junction, axis)
    return PetioleSplit(
        present=True,
        base_px=_pt(line[0] + offset),
        junction_px=_pt(junction_full),
        tip_px=_pt(tip + offset),
        centreline_px=_frozen(line + offset),
        width_profile_px=_frozen(prof),
        length_px=length,
        mean_width_px=float(np.mean(prof)),
        base_width_px=base_width,
        top_width_px=top_width,
        midrib_px=_frozen(np.stack([junction_full, tip + offset])),
        blade_length_px=blade_len,
        blade_width_px=blade_wid,
        blade_mask=blade_mask,
        petiole_mask=petiole_mask,
        px_per_cm=None if px_per_cm is None else float(px_per_cm),
    )


def _no_petiole(
    crop: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    px_per_cm: float | None,
) -> PetioleSplit:
    r0, c0 = origin
    # The principal axis, from the central second moments (rows first, as (row, col)).
    m = cv2.moments(crop, binaryImage=True)
    centroid = np.array([m["m01"] / m["m00"], m["m10"] / m["m00"]])
    cov = np.array([[m["mu02"], m["mu11"]], [m["mu11"], m["mu20"]]]) / m["m00"]
    if m["m00"] <= 2:
        cov = np.eye(2)
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, int(np.argmax(evals))]
    if major[0] < 0 or (abs(major[0]) < 1e-12 and major[1] > 0):
        major = -major  # point down the image (towards larger rows) / towards the left
    blade = crop.view(bool)
    boundary = _boundary_points(blade)
    base = boundary[int(np.argmax((boundary - centroid) @ major))]
    axis = centroid - base
    axis = axis / max(float(np.hypot(*axis)), 1e-9)
    tip, blade_len, blade_wid = _tip(blade, base, axis)
    offset = np.array([r0, c0], dtype=np.float64)
    return PetioleSplit(
        present=False,
        base_px=_pt(base + offset),
        junction_px=_pt(base + offset),
        tip_px=_pt(tip + offset),
        centreline_px=_frozen(np.zeros((0, 2))),
        width_profile_px=_frozen(np.zeros(0)),
        length_px=0.0,
        mean_width_px=0.0,
        base_width_px=0.0,
        top_width_px=0.0,
        midrib_px=_frozen(np.stack([base + offset, tip + offset])),
        blade_length_px=blade_len,
        blade_width_px=blade_wid,
        blade_mask=_uncrop(blade, shape, origin),
        petiole_mask=np.zeros(shape, dtype=bool),
        px_per_cm=None if px_per_cm is None else float(px_per_cm),
    )


def _boundary_points(blade: BoolArray) -> FloatArray:
    contours, _ = cv2.findContours(blade.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    pts = np.concatenate([c[:, 0, ::-1] for c in contours]).astype(np.float64)
    return pts


def _centroid(mask: BoolArray) -> FloatArray:
    """``(row, col)`` mean of a non-empty mask's pixels (its image moments m01, m10 / m00).

    From the pixel counts of its rows and of its columns (two reductions, a tenth of the
    cost of ``cv2.moments``); the sums are of integers, exact in float64, so the result is
    the same to the last bit.
    """
    pixels = np.ascontiguousarray(mask).view(np.uint8)
    per_row = cv2.reduce(pixels, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.float64)
    per_col = cv2.reduce(pixels, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel().astype(np.float64)
    count = float(per_row.sum())
    m01 = float(np.arange(per_row.size, dtype=np.float64) @ per_row)
    m10 = float(np.arange(per_col.size, dtype=np.float64) @ per_col)
    return np.array([m01 / count, m10 / count])


def _blade_axis(blade: BoolArray, junction: FloatArray, tangent: FloatArray) -> FloatArray:
    centroid = _centroid(blade)
    to_centroid = centroid - junction
    n = float(np.hypot(*to_centroid))
    # The centroid's direction counts twice: a curved petiole can arrive at the blade at a
    # slant that the midrib does not follow.
    axis = tangent + (2.0 * to_centroid / n if n > 0 else 0.0)
    m = float(np.hypot(*axis))
    return axis / m if m > 1e-9 else tangent


def _tip(blade: BoolArray, start: FloatArray, axis: FloatArray) -> tuple[FloatArray, float, float]:
    """The blade point farthest along `axis` from `start`; blade length and width."""
    boundary = _boundary_points(blade)
    proj = (boundary - start) @ axis
    tip = boundary[int(np.argmax(proj))]
    mid = tip - start
    length = float(np.hypot(*mid))
    across = np.array([-mid[1], mid[0]]) / length if length > 0 else np.array([-axis[1], axis[0]])
    side = (boundary - start) @ across
    return tip, length, float(side.max() - side.min())


def _uncrop(part: BoolArray, shape: tuple[int, ...], origin: tuple[int, int]) -> BoolArray:
    out = np.zeros(shape, dtype=bool)
    r0, c0 = origin
    h, w = part.shape
    rs, cs = max(0, -r0), max(0, -c0)
    re, ce = min(h, shape[0] - r0), min(w, shape[1] - c0)
    out[r0 + rs : r0 + re, c0 + cs : c0 + ce] = part[rs:re, cs:ce]
    return out


def _pt(p: FloatArray) -> tuple[float, float]:
    return (float(p[0]), float(p[1]))


def _frozen(a: FloatArray) -> FloatArray:
    out = np.array(a, dtype=np.float64)
    out.flags.writeable = False
    return out
