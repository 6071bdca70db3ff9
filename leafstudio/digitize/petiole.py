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
  end (:data:`MIN_END_RATIO`, unlike an acuminate tip); a thin one (a few px) is allowed
  the width's 2-px resolution in the last two tests. The longest such section wins. Failing
  one, a *stub* (a stalk cut a few mm from the blade, too short for ``min_elongation``:
  narrow, uniform, not pointed, and met by the blade at a clear shoulder) is taken; a leaf
  with neither is reported as such (``present=False``), none is invented. On a palmately
  lobed blade (:func:`~leafstudio.digitize._landmarks._deep_sinuses`) a stub is kept only
  in the basal sinus, the one that opens widest; one in another sinus (a fold of the
  margin) is blade, and the basal sinus's deepest point is the base. When no sinus opens
  clearly widest the stub is kept but the axis carries ``axis_doubt``.

The junction is then refined at full resolution to the corner where the blade's margins
leave the petiole's sides, fitted to the width profile around it (the inscribed disc turns
round that corner, see :func:`~leafstudio.digitize._centreline._corner_junction`); a base
that curves away from the petiole without a corner keeps the estimate.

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
axis is used, with the base at the end lower in the image (scans are usually laid tip-up);
a near-round or lobed blade (elongation under :data:`ROUND_ELONGATION`) uses its clear
mirror line instead, with base and tip on it (a notched tip: the notch), and one too round
for either carries ``axis_doubt`` (the model's ``axis_uncertain`` warning).

Limits: a silhouette cannot tell a petiole from a long, narrow tip of constant width (a
curled drip tip at 100 dpi passes every test above), nor see a stub without a shoulder
(a petiole shorter than ``min_elongation`` widths that merges smoothly into the blade),
which is then reported absent.

The skeleton search lives in :mod:`leafstudio.digitize._skeleton`, the full-resolution
centreline and cut in :mod:`leafstudio.digitize._centreline`, the tip and the blade's axis
in :mod:`leafstudio.digitize._landmarks`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.digitize._centreline import _base_line, _petiole_cut, _ridge
from leafstudio.digitize._landmarks import (
    _blade_axis,
    _boundary_points,
    _deep_sinuses,
    _frozen,
    _length_width,
    _on_axis,
    _pt,
    _Sinuses,
    _symmetry_axis,
    _tip,
    _uncrop,
)
from leafstudio.digitize._landmarks import _centroid as _centroid
from leafstudio.digitize._skeleton import (
    JUNCTION_SLOPE,
    MAX_TAPER_SLOPE,
    MIN_END_RATIO,
    MIN_UNIFORMITY,
    SKELETON_MAX_SIDE_PX,
    _arc_length,
    _Candidate,
    _find_petiole,
    _is_petiole,
)
from leafstudio.digitize._skeleton import RIM_MARGIN_PX as RIM_MARGIN_PX
from leafstudio.digitize.imaging import fill_holes

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Width (relative to the blade's widest inscribed disc) above which tissue is blade.
DEFAULT_MAX_WIDTH_RATIO = 0.2
#: A petiole is at least this many times as long as it is wide.
DEFAULT_MIN_ELONGATION = 4.0
#: A blade without a petiole whose principal axes differ less than this in length (ratio of
#: the standard deviations) is near-round or lobed: its axis is its mirror line.
ROUND_ELONGATION = 1.4
#: Smallest mirror-symmetry score (IoU of the blade and its mirror image) of a mirror line
#: taken for the axis ...
MIN_SYMMETRY = 0.8
#: ... and its smallest lead over the best line 30 degrees or more away from it.
MIN_SYMMETRY_LEAD = 0.04
#: Below this elongation a blade without a petiole or a clear mirror line is round enough
#: for its principal axis to say nothing: its axis is doubtful.
DOUBT_ELONGATION = 1.15
#: A stub on a palmately lobed blade is its petiole if its junction is within this fraction
#: of the square root of the blade's area from the blade's basal sinus.
STUB_SINUS_REACH = 0.15

__all__ = [
    "DEFAULT_MAX_WIDTH_RATIO",
    "DEFAULT_MIN_ELONGATION",
    "DOUBT_ELONGATION",
    "JUNCTION_SLOPE",
    "MAX_TAPER_SLOPE",
    "MIN_END_RATIO",
    "MIN_SYMMETRY",
    "MIN_SYMMETRY_LEAD",
    "MIN_UNIFORMITY",
    "ROUND_ELONGATION",
    "SKELETON_MAX_SIDE_PX",
    "STUB_SINUS_REACH",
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
    axis_doubt : str or None
        Why the tip-base axis may be wrong (None when it is not in doubt): no petiole, and
        a blade too round for its principal axis and without a clear mirror line; or a
        stub on a palmately lobed blade none of whose sinuses is clearly the basal one.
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
    axis_doubt: str | None = None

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
    if not _is_petiole(candidate.section, min_elongation):  # a stub: is it at the base?
        sinuses = _deep_sinuses(filled.view(np.bool_))
        if sinuses.lobed:
            return _stub_of_lobed(crop, filled, origin, shape, candidate, px_per_cm, sinuses)
    return _with_petiole(crop, filled, origin, shape, candidate, px_per_cm)


def _stub_of_lobed(
    crop: NDArray[np.uint8],
    filled: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    candidate: _Candidate,
    px_per_cm: float | None,
    sinuses: _Sinuses,
) -> PetioleSplit:
    """The split of a palmately lobed blade with a stub: the stub if it is at the base.

    A palmately lobed blade's petiole is attached in its basal sinus, the one that opens
    widest (:meth:`~leafstudio.digitize._landmarks._Sinuses.basal`). A stub whose junction
    is within :data:`STUB_SINUS_REACH` of it is kept; one elsewhere (a fold of the margin or
    a torn scrap lodged in another sinus) is blade, and the base is the basal sinus's deepest
    point, with no petiole. Without a basal sinus that clearly opens widest the stub is
    kept, but the axis is in doubt.
    """
    basal = sinuses.basal()
    if basal is None:
        split = _with_petiole(crop, filled, origin, shape, candidate, px_per_cm)
        doubt = (
            f"a petiole stub on a palmately lobed blade ({sinuses.angles_deg.size} deep "
            f"sinuses), none of which opens clearly widest: the stub may be a fold of the "
            f"margin, and the tip-base direction a guess"
        )
        return replace(split, axis_doubt=doubt)
    junction = candidate.path_crop[candidate.section.junction]
    if float(np.hypot(*(junction - basal))) <= STUB_SINUS_REACH * sinuses.size_px:
        return _with_petiole(crop, filled, origin, shape, candidate, px_per_cm)
    return _no_petiole(crop, origin, shape, px_per_cm, base=basal)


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


def _with_petiole(
    crop: NDArray[np.uint8],
    filled: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    candidate: _Candidate,
    px_per_cm: float | None,
) -> PetioleSplit:
    r0, c0 = origin
    ridge = _ridge(crop, filled, candidate)
    centre = _base_line(crop, ridge)
    line, prof = centre.line, centre.prof
    length = float(_arc_length(line)[-1])
    k = max(1, math.ceil(0.15 * prof.size))
    base_width = float(np.median(prof[:k]))
    top_width = float(np.median(prof[-k:]))
    junction, tangent, petiole_crop = _petiole_cut(crop, ridge, centre)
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
    base: FloatArray | None = None,
) -> PetioleSplit:
    """The split of a blade without a petiole; its base is ``base`` (crop px) if given.

    A given base (a palmately lobed blade's basal sinus) is aimed from at the blade's
    centroid for the tip (:func:`~leafstudio.digitize._landmarks._tip`).
    """
    if base is not None:
        blade = crop.view(bool)
        axis = _centroid(blade) - base
        axis = axis / max(float(np.hypot(*axis)), 1e-9)
        tip, blade_len, blade_wid = _tip(blade, base, axis)
        return _blade_only(crop, origin, shape, px_per_cm, (base, tip, blade_len, blade_wid))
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
    doubt, ends = None, boundary
    elongation = math.sqrt(float(evals.max()) / max(float(evals.min()), 1e-12))
    if elongation < ROUND_ELONGATION:
        # Near-round or lobed: the principal axis means little; a clear mirror line does.
        mirror, score, runner = _symmetry_axis(blade, centroid)
        if score >= MIN_SYMMETRY and score - runner >= MIN_SYMMETRY_LEAD:
            major, ends = mirror, _on_axis(boundary, centroid, mirror)
        elif elongation < DOUBT_ELONGATION:
            doubt = (
                f"no petiole, and the blade is round (elongation "
                f"{elongation:.2f}) with no clear mirror line (best {score:.2f}, next "
                f"{runner:.2f}): its tip-base direction is a guess"
            )
    base = ends[int(np.argmax((ends - centroid) @ major))]
    axis = centroid - base
    axis = axis / max(float(np.hypot(*axis)), 1e-9)
    if ends is boundary:
        tip, blade_len, blade_wid = _tip(blade, base, axis)
    else:  # base and tip both on the mirror line (a notched tip: the notch)
        tip = ends[int(np.argmax((ends - base) @ axis))]
        blade_len, blade_wid = _length_width(boundary, base, tip, axis)
    return _blade_only(crop, origin, shape, px_per_cm, (base, tip, blade_len, blade_wid), doubt)


def _blade_only(
    crop: NDArray[np.uint8],
    origin: tuple[int, int],
    shape: tuple[int, ...],
    px_per_cm: float | None,
    marks: tuple[FloatArray, FloatArray, float, float],
    doubt: str | None = None,
) -> PetioleSplit:
    """The split of a blade without a petiole: ``marks`` = base, tip (crop px), length, width."""
    base, tip, blade_len, blade_wid = marks
    blade = crop.view(bool)
    offset = np.array(origin, dtype=np.float64)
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
        axis_doubt=doubt,
    )
