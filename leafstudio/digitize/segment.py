"""Separate leaves from the scanner bed (or cloth, card, paper) they lie on.

The model, in the order the code applies it:

1. **Bed colour** (:func:`estimate_background`). Candidates are the colour modes of the
   image's border band, plus any light neutral mode of the whole image (a sheet of paper or a
   board that does not reach the border); the bed is the candidate that covers most of the
   image. Modes come from a coarse 3-D histogram in CIE Lab on a copy reduced to
   :data:`WORK_SIDE` pixels (made from the coarse copy of step 3 on a large scan, and
   sampled on a regular grid down to about 120 000 pixels), refined by the median of every
   sampled pixel near the peak. One colour, ``(L_bg, a_bg, b_bg)``, and its
   noise.
2. **Two distances per pixel** from that colour, built so that what a scanner or a lamp adds
   to a bed does not count as leaf:

   * *chroma distance* ``|(a, b) - (a_bg, b_bg)|``. On a saturated bed (a blue card, chroma
     >= 15) it is the distance from the segment of the bed's hue between 0.6 and 1.4 times its
     chroma instead: shadows, paler and more saturated patches of the bed keep its hue and
     stay bed;
   * *darkening* ``max(L_bg - L, 0)``. Brighter-than-bed pixels as neutral as the bed count
     for nothing: white paper round a grey lid, a scanner's white padding, labels, white tape
     on black cloth, a white reference square.

3. **The leaf rule.** A pixel is leaf if its chroma distance exceeds ``t_chroma`` or its
   darkening exceeds ``SHADOW_FRACTION * L_bg`` (so a soft grey shadow, which keeps more than
   about half the bed's lightness, never counts on its own, while a near-black leaf does); a
   pixel next to leaf (within ~0.07 % of the image) also counts if its darkening exceeds a
   *weak* cut placed half-way between bed and leaf (never below 0.3 ``L_bg``) — that puts the
   outline mid-edge, as a grey-level threshold such as ImageJ's would, without letting a
   shadow in. ``t_chroma`` is
   a few times the bed's chroma noise, at least :data:`MIN_CHROMA_THRESHOLD`, raised towards
   half the leaves' chroma distance when leaf and bed differ strongly in colour (a green leaf
   on a blue card: the outline then sits mid-edge rather than in the JPEG colour bleed).

   A large scan (longer than ``_COARSE_SIDE`` = 1000 px) is first classified on a copy
   box-averaged by an integer factor; only where that copy is in doubt — outlines, holes,
   spots, veins, dust — is the rule applied at full resolution. The leaves come out as if
   it were applied everywhere; at most a speck of a few pixels alone on the bed (dust, far
   below ``min_area_frac``) can be missed (see ``_Field``).
4. **Clean-up** at full resolution: runs of border rows/columns that are nearly all "leaf"
   (scanner-lid edges, tape, a black surround) are cleared; components smaller than
   ``min_area_frac`` of the image (dust) are dropped; a component's enclosed holes are
   filled when they are not bed-coloured on average (lesions, pale spots: mean chroma
   distance above the bed-noise cut, or mean darkening above the weak cut) or are pin-holes
   of noise (smaller than :data:`PINHOLE_FRACTION` of the image), while real holes — the bed
   showing through — stay holes.
5. **Shadows** (``drop_shadows``). On a leaf that is chromatic almost everywhere, a broad
   dark-but-neutral patch on its outline — thick (wider than ~3 % of the leaf), at least as
   dark as the leaf's own tissue and at least 2.5 % of its area — is a cast shadow and is cut
   off; thin ones (a dark petiole, the leaf's own edge) are kept. A near-black leaf is left
   alone. This is for photographs under a lamp; a flatbed's soft shadows never pass step 3.
6. **Distractors** (``drop_distractors``). Components that look manufactured rather than
   grown are dropped: near-perfect rectangles and straight strips (rulers, tape, paint-chip
   strips, colour-card patches, reference squares, labels), neutral stuff hugging the image
   border (a black surround, a lid edge), neutral discs (coins, washers) and colour charts
   (saturated patches of nearly every hue).

Known limits (the tests name the real scans each comes from): leaves that touch or overlap
come out as one region; a distractor that touches a leaf is merged with it (tape over a
leaf's tip); a near-black leaf is lost if the bed itself is black; white or grey parts of a
leaf (variegation) are indistinguishable from paper; a coloured, non-rectangular distractor
(a pen) is kept, and a leaf piece cut to a near-rectangle would be dropped (the distractor
rules are shape heuristics); a deep cast shadow in a photograph is only partly removed, and
one of a *dark neutral* leaf not at all; field photographs with vegetation round the board
keep that vegetation.

**Silhouettes.** An image of exactly two colours (a binary or palette mask, such as the
PetioleBorder silhouettes) has no bed colour to model: the level that does not hold most of
the image's border is leaf, and only the geometric steps apply (edge strips, dust, pin-holes
filled, the shape rules of step 6).

Pixels are classified on OpenCV's 8-bit Lab through lookup tables (one for L, one for the
a-b plane): a 15-megapixel scan segments in about 0.2 s on two cores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

__all__ = [
    "MIN_CHROMA_THRESHOLD",
    "PINHOLE_FRACTION",
    "SHADOW_FRACTION",
    "WORK_SIDE",
    "BackgroundModel",
    "CoarseLook",
    "LeafRegion",
    "NoLeafFoundError",
    "coarse_factor",
    "coarse_look",
    "estimate_background",
    "foreground_score",
    "is_two_level",
    "leaf_mask",
    "segment_leaves",
]

#: Longer side, in pixels, of the reduced copy the bed colour and the cuts are estimated on.
WORK_SIDE: Final[int] = 800
#: Smallest chroma distance (CIE Lab units) that makes a pixel leaf on its own.
MIN_CHROMA_THRESHOLD: Final[float] = 9.0
#: Darkening that makes a pixel leaf on its own, as a fraction of the bed's lightness L_bg.
#: Anything lighter than ``(1 - SHADOW_FRACTION) * L_bg`` — a soft shadow — is not leaf.
SHADOW_FRACTION: Final[float] = 0.45
#: Enclosed holes smaller than this fraction of the image are noise, and are filled.
PINHOLE_FRACTION: Final[float] = 2e-6

_WEAK_FLOOR: Final[float] = 0.30  # the weak darkness cut never goes below this * L_bg
_MAX_CHROMA_THRESHOLD: Final[float] = 25.0
_COLOURED_BED_CHROMA: Final[float] = 15.0  # a bed this saturated is measured by hue
_BED_SATURATION_RANGE: Final[tuple[float, float]] = (0.6, 1.4)  # bed chroma range, relative
_BED_SAMPLES: Final[int] = 120_000  # pixels the bed model is estimated from, at most
_BAND_FRACTION: Final[float] = 0.04  # width of the border band the bed colour comes from
_EDGE_BAND_FRACTION: Final[float] = 0.15  # how far in edge strips are looked for
_EDGE_ROW_FILL: Final[float] = 0.6  # a border row this full of "leaf" is an edge strip
_CHROMATIC_LEAF: Final[float] = 0.8  # a leaf this chromatic can have its shadow cut off
#: A scan longer than this (px) is first classified on a copy reduced by an integer factor
#: to at most about this size (see :class:`_Field`).
_COARSE_SIDE: Final[int] = 1000
_TILE_BLOCKS: Final[int] = 8  # side of a tile classified at full resolution, coarse px
_SURE_MARGIN: Final[float] = 1.25  # coarse leaf this far beyond a cut (x the cut) is sure
_SURE_RANGE: Final[int] = 40  # ... if no channel varies more than this in its neighbourhood


class NoLeafFoundError(ValueError):
    """No leaf-like region was found in the image."""


@dataclass(frozen=True)
class BackgroundModel:
    """The bed's colour in CIE Lab and how much it varies.

    Attributes
    ----------
    lab : tuple of float
        ``(L, a, b)``: L in [0, 100], a and b in about [-128, 127].
    chroma_noise : float
        Robust standard deviation of the chroma distance over bed pixels.
    lightness_noise : float
        Robust standard deviation of L over bed pixels.
    """

    lab: tuple[float, float, float]
    chroma_noise: float = 0.0
    lightness_noise: float = 0.0

    @property
    def chroma(self) -> float:
        """The bed's own chroma, ``hypot(a, b)``."""
        return float(np.hypot(self.lab[1], self.lab[2]))

    @property
    def is_neutral(self) -> bool:
        """True for a grey, white or black bed (chroma < 6)."""
        return self.chroma < 6.0


@dataclass(frozen=True, eq=False, repr=False)
class LeafRegion:
    """One leaf (or several that touch) as found in a scan.

    The masks are stored cropped to :attr:`bbox`; :attr:`mask` and :attr:`filled_mask`
    expand them to the full image on each access (so a scan with many leaves does not hold
    many full-size masks). Use :attr:`crop_mask` with :attr:`slices` for work near the leaf.

    Attributes
    ----------
    crop_mask : ndarray of bool
        Leaf tissue inside :attr:`bbox`; holes in the blade are False.
    crop_filled : ndarray of bool
        :attr:`crop_mask` with every enclosed hole filled (the outline's interior).
    bbox : tuple of int
        ``(min_row, min_col, max_row, max_col)``, max exclusive (scikit-image's convention).
    image_shape : tuple of int
        ``(H, W)`` of the image the region was found in.
    area_px : int
        Tissue pixels (holes excluded).
    label : int
        1 for the largest region of an image, 2 for the next, ...
    """

    crop_mask: NDArray[np.bool_]
    crop_filled: NDArray[np.bool_]
    bbox: tuple[int, int, int, int]
    image_shape: tuple[int, int]
    area_px: int
    label: int
    _cache: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def mask(self) -> NDArray[np.bool_]:
        """Full-size ``(H, W)`` tissue mask (holes False); a new array on each access."""
        return self._expand(self.crop_mask)

    @property
    def filled_mask(self) -> NDArray[np.bool_]:
        """Full-size ``(H, W)`` mask with the blade's holes filled; a new array each access."""
        return self._expand(self.crop_filled)

    @property
    def filled_area_px(self) -> int:
        """Pixels inside the outline, holes included."""
        return int(np.count_nonzero(self.crop_filled))

    @property
    def slices(self) -> tuple[slice, slice]:
        """``(rows, cols)`` slices of :attr:`bbox`, for ``image[region.slices]``."""
        r0, c0, r1, c1 = self.bbox
        return slice(r0, r1), slice(c0, c1)

    @property
    def centroid(self) -> tuple[float, float]:
        """``(row, col)`` centre of the tissue pixels."""
        if "centroid" not in self._cache:
            rows, cols = np.nonzero(self.crop_mask)
            self._cache["centroid"] = (
                float(rows.mean() + self.bbox[0]),
                float(cols.mean() + self.bbox[1]),
            )
        centroid: tuple[float, float] = self._cache["centroid"]
        return centroid

    @property
    def is_one_piece(self) -> bool:
        """Whether :attr:`crop_mask` is one 8-connected component (labelled once, then kept)."""
        if "one_piece" not in self._cache:
            count = cv2.connectedComponents(self.crop_mask.view(np.uint8), connectivity=8)[0]
            self._cache["one_piece"] = count == 2
        one: bool = self._cache["one_piece"]
        return one

    def distance_to(self, row: float, col: float) -> float:
        """Distance in pixels from ``(row, col)`` to the nearest tissue pixel (0 on it)."""
        r0, c0, r1, c1 = self.bbox
        ri, ci = round(row), round(col)
        if r0 <= ri < r1 and c0 <= ci < c1 and self.crop_mask[ri - r0, ci - c0]:
            return 0.0
        if "outline" not in self._cache:
            contours, _ = cv2.findContours(
                self.crop_mask.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE
            )
            points = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(np.float64)
            self._cache["outline"] = points + np.array([c0, r0], dtype=np.float64)
        outline: NDArray[np.float64] = self._cache["outline"]
        return float(np.hypot(outline[:, 1] - row, outline[:, 0] - col).min())

    def _expand(self, crop: NDArray[np.bool_]) -> NDArray[np.bool_]:
        full = np.zeros(self.image_shape, dtype=bool)
        full[self.slices] = crop
        return full

    def __repr__(self) -> str:
        return (
            f"LeafRegion(label={self.label}, bbox={self.bbox}, area_px={self.area_px}, "
            f"image_shape={self.image_shape})"
        )


# --------------------------------------------------------------------------------------------
# Public functions


def segment_leaves(
    rgb: NDArray[Any],
    *,
    min_area_frac: float = 5e-4,
    drop_distractors: bool = True,
    drop_shadows: bool = True,
    background: BackgroundModel | None = None,
    look: CoarseLook | None = None,
) -> list[LeafRegion]:
    """Find every leaf in a scan, largest first.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan: uint8, uint16 or float in [0, 1]; (H, W) grey and (H, W, 4) are accepted
        (alpha is ignored).
    min_area_frac : float, optional
        Regions smaller than this fraction of the image are dust or crumbs and are dropped
        (the default, 5e-4, is 0.3 cm^2 of an A4 page).
    drop_distractors : bool, optional
        Drop components that look manufactured rather than grown: rectangles and straight
        strips (rulers, tape, paint chips, colour-card patches, reference squares, labels),
        neutral stuff along the image border, neutral discs (coins, washers), colour charts.
    drop_shadows : bool, optional
        Cut broad dark-neutral patches (cast shadows) off the outline of chromatic leaves.
    background : BackgroundModel, optional
        The bed colour, if already known; estimated with :func:`estimate_background` if not.
        Not used for a two-level image (a silhouette; see Notes).
    look : CoarseLook, optional
        The coarse half of the work, done already (:func:`coarse_look`) from a reduced copy
        of this scan; ``background`` is then the one it was made with.

    Returns
    -------
    list of LeafRegion
        Largest first, ``label`` 1, 2, ...; empty when nothing leaf-like is found.

    Raises
    ------
    ValueError
        For a bad ``min_area_frac``, an unusable image, or a ``look`` of another size.

    See Also
    --------
    leaf_mask : the one leaf to build a model from.

    Notes
    -----
    The method and its known limits are described in the module docstring
    (:mod:`leafstudio.digitize.segment`). An image of exactly two colours (a binary
    silhouette) is segmented by level: leaf is the level that does not hold most of the
    image's border, whatever the colours; shadows and the colour-based distractor rules do
    not apply to it.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((120, 160, 3), 235, np.uint8)      # an off-white bed
    >>> rr, cc = np.mgrid[:120, :160]
    >>> scan[((rr - 60) / 40) ** 2 + ((cc - 50) / 25) ** 2 < 1] = (40, 110, 30)
    >>> scan[((rr - 60) / 20) ** 2 + ((cc - 120) / 15) ** 2 < 1] = (60, 120, 40)
    >>> leaves = segment_leaves(scan)
    >>> [leaf.label for leaf in leaves], leaves[0].bbox
    ([1, 2], (21, 26, 100, 75))
    """
    if not 0.0 <= min_area_frac < 1.0:
        raise ValueError(f"min_area_frac must be in [0, 1), got {min_area_frac}")
    image = _as_rgb_uint8(rgb)
    if look is not None and look.shape != image.shape[:2]:
        raise ValueError(
            f"look: made for a {look.shape[1]} x {look.shape[0]} px scan, not this "
            f"{image.shape[1]} x {image.shape[0]} px one"
        )
    return _segment(image, look, min_area_frac, drop_distractors, drop_shadows, background)


def coarse_factor(shape: tuple[int, ...]) -> int:
    """The integer factor a scan of ``shape`` is first classified at (1: not reduced).

    A scan longer than about 1000 px is classified on a copy box-averaged by this factor
    first (see the module notes, step 3); :func:`coarse_look` takes that copy made another
    way (a JPEG decoded at a reduced scale).
    """
    return max(1, max(shape[:2]) // _COARSE_SIDE)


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
        a few levels (on the project's scans the regions come out the same, at most a few
        pixels differ).
    shape : tuple of int
        ``(H, W)`` of the scan.
    background : BackgroundModel, optional
        As for :func:`segment_leaves`.
    factor : int, optional
        The copy's reduction, if not the scan's :func:`coarse_factor` (a coarser copy is
        quicker to look at; more of the scan is then classified in full). When the copy is
        no longer than :data:`WORK_SIDE`, the bed and the cuts are estimated on it as it is.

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


def _bed_and_cuts(
    small: NDArray[np.uint8], background: BackgroundModel | None
) -> tuple[BackgroundModel, _Thresholds]:
    """The bed model (unless given) and the cuts, from the reduced copy ``small``."""
    bg = _estimate_background(small) if background is None else background
    return bg, _thresholds(_Planes.of(small, bg, blur=False), bg)


def _segment(
    image: NDArray[np.uint8],
    look: CoarseLook | None,
    min_area_frac: float,
    drop_distractors: bool,
    drop_shadows: bool,
    background: BackgroundModel | None,
) -> list[LeafRegion]:
    """:func:`segment_leaves` of ``image`` (contiguous uint8 RGB), its coarse look if known."""
    height, width = image.shape[:2]
    min_area = max(4, round(min_area_frac * height * width))
    pinhole = max(2, round(PINHOLE_FRACTION * height * width))
    levels = _two_levels(image)
    field: _Field | None = None
    cuts: _Thresholds | None = None
    if levels is not None:  # a silhouette: the level that does not hold the border is leaf
        fg = np.asarray(cv2.inRange(image, levels[0], levels[0]), dtype=np.uint8) > 0
        factor = coarse_factor(image.shape)
    else:
        if look is None:
            coarse = _coarse(image)
            bg, cuts = _bed_and_cuts(_reduced(image, coarse), background)
            field = _classify(image, bg, cuts, coarse)
        else:
            cuts = look._cuts
            field = _refine(image, look.background, cuts, look._first)
        fg, factor = field.fg, field.factor
    _clear_edge_strips(fg)
    components = _components(fg, factor, min_area)
    del fg
    found: list[tuple[NDArray[np.bool_], NDArray[np.bool_], tuple[int, int, int, int], bool]] = []
    charts: list[tuple[int, int, int, int]] = []
    for crop, y, x in components:
        if field is None or cuts is None:  # no colours: only pin-holes are filled
            planes = None
            crop, filled = _fill_pinholes(crop, pinhole)
        else:
            planes = field.window(slice(y, y + crop.shape[0]), slice(x, x + crop.shape[1]))
            crop, filled = _fill_false_holes(crop, planes.chroma, planes.dark, cuts, pinhole)
        one_piece = True  # a component, holes filled
        if drop_shadows and planes is not None and cuts is not None:
            cut = _drop_shadow_fringe(crop, planes.chroma, planes.dark, cuts, min_area)
            if cut is not crop:
                if not cut.any():
                    continue
                crop, (r0, c0) = _tight(cut)
                y, x = y + r0, x + c0
                rows, cols = slice(r0, r0 + crop.shape[0]), slice(c0, c0 + crop.shape[1])
                planes = planes.window(rows, cols)
                filled = _fill_holes(crop)
                one_piece = False
        box = (y, x, y + crop.shape[0], x + crop.shape[1])
        if drop_distractors:
            reason = _distractor_reason(
                crop,
                filled,
                box,
                None if planes is None else planes.lab,
                (height, width),
                one_piece=one_piece,
            )
            if reason == "colour chart":
                charts.append(box)
            if reason is not None:
                continue
        found.append((crop, filled, box, one_piece))
    # Patches that came loose from a colour chart lie inside its bounding box.
    found = [item for item in found if not any(_inside(item[2], chart) for chart in charts)]
    areas = [int(np.count_nonzero(item[0])) for item in found]
    order = sorted(range(len(found)), key=lambda i: -areas[i])
    return [
        LeafRegion(
            crop_mask=found[i][0],
            crop_filled=found[i][1],
            bbox=found[i][2],
            image_shape=(height, width),
            area_px=areas[i],
            label=number,
            # Known to be one 8-connected component (see LeafRegion.is_one_piece).
            _cache={"one_piece": True} if found[i][3] else {},
        )
        for number, i in enumerate(order, start=1)
    ]


def leaf_mask(
    rgb: NDArray[Any],
    *,
    pick: tuple[float, float] | None = None,
    min_area_frac: float = 5e-4,
    drop_distractors: bool = True,
    drop_shadows: bool = True,
    background: BackgroundModel | None = None,
) -> LeafRegion:
    """The one leaf to build a model from: the largest, or the one at a picked point.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan (see :func:`segment_leaves`).
    pick : tuple of float, optional
        ``(row, col)`` of a point on (or near) the wanted leaf, e.g. where the user clicked.
        The leaf under it is returned or, if it falls on background, the nearest leaf.
        None (the default) returns the largest leaf.
    min_area_frac, drop_distractors, drop_shadows, background
        As for :func:`segment_leaves`.

    Returns
    -------
    LeafRegion

    Raises
    ------
    NoLeafFoundError
        Nothing leaf-like was found.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((100, 100, 3), 240, np.uint8)
    >>> rr, cc = np.mgrid[:100, :100]
    >>> scan[((rr - 40) / 22) ** 2 + ((cc - 35) / 12) ** 2 < 1] = (50, 120, 40)
    >>> scan[((rr - 80) / 10) ** 2 + ((cc - 75) / 18) ** 2 < 1] = (50, 120, 40)
    >>> leaf_mask(scan).label, leaf_mask(scan, pick=(95, 95)).bbox
    (1, (71, 58, 90, 93))
    """
    regions = segment_leaves(
        rgb,
        min_area_frac=min_area_frac,
        drop_distractors=drop_distractors,
        drop_shadows=drop_shadows,
        background=background,
    )
    if not regions:
        raise NoLeafFoundError("no leaf found: nothing in the image stands out from its bed")
    return pick_region(regions, pick)


def pick_region(regions: list[LeafRegion], pick: tuple[float, float] | None) -> LeafRegion:
    """The region under (or nearest to) ``pick = (row, col)``; the first (largest) if None."""
    if pick is None:
        return regions[0]
    row, col = float(pick[0]), float(pick[1])
    best, best_distance = regions[0], np.inf
    for region in regions:
        distance = region.distance_to(row, col)
        if distance < best_distance:
            best, best_distance = region, distance
        if distance == 0.0:
            break
    return best


def estimate_background(rgb: NDArray[Any]) -> BackgroundModel:
    """Estimate the bed colour (see the module notes, step 1).

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan (any dtype :func:`segment_leaves` accepts).

    Returns
    -------
    BackgroundModel

    Examples
    --------
    >>> import numpy as np
    >>> card = np.full((60, 80, 3), (30, 60, 230), np.uint8)    # a blue card
    >>> card[20:40, 30:50] = (50, 120, 40)                       # a leaf on it
    >>> model = estimate_background(card)
    >>> model.is_neutral, round(model.lab[0])
    (False, 36)
    """
    return _estimate_background(_reduced(_as_rgb_uint8(rgb)))


def foreground_score(
    rgb: NDArray[Any],
    background: BackgroundModel | None = None,
) -> NDArray[np.float32]:
    """How leaf-like each pixel is: its distance from the bed in units of the leaf cuts.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan.
    background : BackgroundModel, optional
        The bed colour; estimated with :func:`estimate_background` if not given.

    Returns
    -------
    ndarray of float32, shape (H, W)
        ``max(chroma distance / t_chroma, darkening / (SHADOW_FRACTION * L_bg))``: a pixel
        is leaf on its own where this exceeds 1 (the weak edge cut and the clean-up steps of
        :func:`segment_leaves` are not included). Useful as a display of what the segmenter
        sees.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((10, 10, 3), 240, np.uint8)
    >>> scan[:, 7:] = (40, 110, 30)
    >>> score = foreground_score(scan)
    >>> bool(score[0, 0] < 1 < score[0, 9])
    True
    """
    image = _as_rgb_uint8(rgb)
    small = _reduced(image)
    bg = _estimate_background(small) if background is None else background
    cuts = _thresholds(_Planes.of(small, bg, blur=False), bg)
    planes = _Planes.of(image, bg, blur=False)
    chroma = planes.chroma.astype(np.float32) * np.float32(1.0 / cuts.chroma)
    dark = planes.dark.astype(np.float32) * np.float32(1.0 / cuts.dark_strong)
    score: NDArray[np.float32] = np.maximum(chroma, dark)
    return score


# --------------------------------------------------------------------------------------------
# Bed colour


def _estimate_background(small: NDArray[np.uint8]) -> BackgroundModel:
    """The bed model of the reduced copy ``small``, from at most about :data:`_BED_SAMPLES`.

    A larger copy is sampled on a regular grid (every ``step``-th row and column): the
    modes, medians and noise of a few hundred thousand pixels are those of a hundred
    thousand to well within a Lab unit, and sampling (unlike averaging) keeps the noise.
    """
    height, width = small.shape[:2]
    step = max(1, math.ceil(math.sqrt(height * width / _BED_SAMPLES)))
    if step > 1:
        small = np.ascontiguousarray(small[::step, ::step])
    lab = _lab_float(small)
    height, width = lab.shape[:2]
    band = max(1, min(round(_BAND_FRACTION * min(height, width)), min(height, width) // 2))
    ring = np.zeros((height, width), bool)
    ring[:band] = ring[-band:] = True
    ring[:, :band] = ring[:, -band:] = True
    flat = lab.reshape(-1, 3)
    columns = _LabColumns.of(flat)
    bins = _histogram_bins(columns)
    candidates = _histogram_peaks(bins[ring.ravel()], 0.15)
    candidates += [
        c for c in _histogram_peaks(bins, 0.15) if c[0] > 50.0 and np.hypot(c[1], c[2]) < 12.0
    ]
    centre: NDArray[np.floating[Any]] = _best_supported(columns, candidates)
    for radius_l, radius_c in ((10.0, 8.0), (6.0, 5.0)):
        near = columns.near(centre, radius_l, radius_c)
        if near.size < 16:
            break
        centre = columns.median(near)
    near = columns.near(centre, 12.0, 10.0)
    bed = columns.take(near) if near.size >= 16 else columns
    chroma = np.hypot(bed.a - centre[1], bed.b - centre[2])
    l_noise = 1.4826 * float(np.median(np.abs(bed.lightness - centre[0])))
    c_noise = float(np.median(chroma)) / 1.1774  # median of a Rayleigh -> its sigma
    return BackgroundModel(
        lab=(float(centre[0]), float(centre[1]), float(centre[2])),
        chroma_noise=c_noise,
        lightness_noise=l_noise,
    )


@dataclass(frozen=True)
class _LabColumns:
    """Float Lab samples as three contiguous columns (fast to scan, same values and types)."""

    lightness: NDArray[np.float32]
    a: NDArray[np.float32]
    b: NDArray[np.float32]
    _bands: dict[tuple[float, str, float], NDArray[np.intp]] = field(
        default_factory=dict, compare=False
    )

    @classmethod
    def of(cls, flat: NDArray[np.float32]) -> _LabColumns:
        lightness, a, b = (np.ascontiguousarray(flat[:, i]) for i in range(3))
        return cls(lightness, a, b)

    def near(
        self, centre: NDArray[np.floating[Any]], radius_l: float, radius_c: float
    ) -> NDArray[np.intp]:
        """Indices of the samples within ``radius_l`` in L and ``radius_c`` in (a, b).

        Computed in the centre's precision (float64 for a histogram peak, float32 for a
        median), as ``|L - L0| < radius_l`` and ``hypot(a - a0, b - b0) < radius_c``.
        """
        key = (float(centre[0]), centre.dtype.str, radius_l)
        close = self._bands.get(key)
        if close is None:  # the L band is shared by candidates of one lightness
            close = np.flatnonzero(np.abs(self.lightness - centre[0]) < radius_l)
            self._bands[key] = close
        da = self.a[close] - centre[1]
        db = self.b[close] - centre[2]
        # hypot(da, db) < radius_c, by the squares (3x faster); hypot decides the few
        # samples whose squared distance is within rounding of the radius's square.
        squared = da * da + db * db
        limit = radius_c * radius_c
        inside = squared < limit
        tolerance = 64.0 * float(np.finfo(squared.dtype).eps) * limit
        doubt = np.flatnonzero(np.abs(squared - limit) <= tolerance)
        if doubt.size:
            inside[doubt] = np.hypot(da[doubt], db[doubt]) < radius_c
        index: NDArray[np.intp] = close[inside]
        return index

    def take(self, index: NDArray[np.intp]) -> _LabColumns:
        return _LabColumns(self.lightness[index], self.a[index], self.b[index])

    def median(self, index: NDArray[np.intp]) -> NDArray[np.float32]:
        """Per-channel median of the samples ``index`` (float32, as ``np.median`` gives)."""
        return np.array(
            [np.median(column[index]) for column in (self.lightness, self.a, self.b)],
            dtype=np.float32,
        )


def _histogram_bins(samples: _LabColumns) -> NDArray[np.intp]:
    """Bin of each Lab sample in the coarse histogram of :func:`_histogram_peaks`."""
    idx_l = np.clip(np.rint(samples.lightness / 4.0).astype(np.intp), 0, 25)
    idx_a = np.clip(np.rint(samples.a / 4.0).astype(np.intp) + 32, 0, 64)
    idx_b = np.clip(np.rint(samples.b / 4.0).astype(np.intp) + 32, 0, 64)
    bins: NDArray[np.intp] = (idx_l * 65 + idx_a) * 65 + idx_b
    return bins


def _histogram_peaks(bins: NDArray[np.intp], min_ratio: float) -> list[NDArray[np.float64]]:
    """Lab modes of samples: local maxima of a coarse, smoothed 3-D histogram.

    ``bins`` are the samples' :func:`_histogram_bins`.
    Bins are 4 Lab units wide and centred on a = b = 0, so a neutral bed is one bin. Peaks
    below ``min_ratio`` of the highest are ignored; at most six are returned, highest first.
    """
    hist = np.bincount(bins, minlength=26 * 65 * 65).astype(np.float64).reshape(26, 65, 65)
    hist = ndimage.uniform_filter(hist, size=3, mode="constant")
    top = ndimage.maximum_filter(hist, size=5, mode="constant")
    peaks = np.argwhere((hist == top) & (hist >= min_ratio * hist.max()) & (hist > 0))
    order = np.argsort(-hist[tuple(peaks.T)])
    return [np.array([p[0] * 4.0, (p[1] - 32) * 4.0, (p[2] - 32) * 4.0]) for p in peaks[order][:6]]


def _support(columns: _LabColumns, centre: NDArray[np.float64]) -> float:
    """Fraction of pixels within (10 L, 6 chroma) units of ``centre``."""
    return float(columns.near(centre, 10.0, 6.0).size) / max(columns.lightness.size, 1)


def _best_supported(
    columns: _LabColumns, candidates: list[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """The candidate of greatest :func:`_support` (the first of equals).

    Counted on every 4th sample first; only candidates within 10 % of the best there are
    counted on all of them.
    """
    if len(candidates) == 1:
        return candidates[0]
    sparse = _LabColumns(columns.lightness[::4], columns.a[::4], columns.b[::4])
    rough = [_support(sparse, c) for c in candidates]
    close = [i for i, r in enumerate(rough) if r >= 0.9 * max(rough)]
    if len(close) == 1:
        return candidates[close[0]]
    return max((candidates[i] for i in close), key=lambda c: _support(columns, c))


# --------------------------------------------------------------------------------------------
# Distances and cuts


@dataclass(frozen=True)
class _Planes:
    """Per-pixel 8-bit Lab plus the two distances from the bed, as uint8 Lab units."""

    lab: NDArray[np.uint8]  # OpenCV 8-bit Lab (L * 255/100, a + 128, b + 128)
    chroma: NDArray[np.uint8]  # chroma distance from the bed (see _chroma_table)
    dark: NDArray[np.uint8]  # darkening below the bed, max(L_bg - L, 0)

    @classmethod
    def of(
        cls,
        image: NDArray[np.uint8],
        bg: BackgroundModel,
        *,
        blur: bool = True,
        sigma: float | None = None,
    ) -> _Planes:
        """The planes of ``image``, blurred by ``sigma`` (default: :func:`_blur_sigma`)."""
        lab = np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2LAB), dtype=np.uint8)
        if blur:
            # A light blur, scaled to the image, keeps JPEG speckle from fraying the outline.
            sigma = _blur_sigma(image.shape) if sigma is None else sigma
            lab = np.asarray(cv2.GaussianBlur(lab, (0, 0), sigma), dtype=np.uint8)
        lab = np.ascontiguousarray(lab)
        lightness = np.asarray(cv2.extractChannel(lab, 0), dtype=np.uint8)
        dark: NDArray[np.uint8] = np.asarray(cv2.LUT(lightness, _dark_table(bg)), dtype=np.uint8)
        # Each pixel's a and b bytes, read together as a big-endian 16-bit number, are the
        # chroma table's index a8 * 256 + b8 (no planes split out and combined again).
        height, width = lab.shape[:2]
        pairs = np.ndarray(
            (height, width), dtype=">u2", buffer=lab, offset=1, strides=(lab.strides[0], 3)
        )
        chroma: NDArray[np.uint8] = np.take(_chroma_table(bg), pairs)
        return cls(lab=lab, chroma=chroma, dark=dark)

    def window(self, rows: slice, cols: slice) -> _Planes:
        """The planes of a sub-window (views)."""
        return _Planes(self.lab[rows, cols], self.chroma[rows, cols], self.dark[rows, cols])


def _blur_sigma(shape: tuple[int, ...]) -> float:
    """Sigma (px) of the blur the leaf rule sees the scan through."""
    return max(0.6, min(shape[:2]) / 2500.0)


def _dark_table(bg: BackgroundModel) -> NDArray[np.uint8]:
    lightness = np.arange(256) * (100.0 / 255.0)
    table: NDArray[np.uint8] = np.clip(np.rint(bg.lab[0] - lightness), 0, 255).astype(np.uint8)
    return table


def _chroma_table(bg: BackgroundModel) -> NDArray[np.uint8]:
    """Chroma distance for every 8-bit (a, b), flattened as ``a8 * 256 + b8``."""
    a = (np.arange(256, dtype=np.float64) - 128.0)[:, np.newaxis]
    b = (np.arange(256, dtype=np.float64) - 128.0)[np.newaxis, :]
    _, a_bg, b_bg = bg.lab
    chroma = bg.chroma
    if chroma < _COLOURED_BED_CHROMA:
        distance = np.hypot(a - a_bg, b - b_bg)
    else:
        # A coloured bed (a blue card) varies in saturation and lightness but not in hue:
        # its shadows and its paler or more saturated patches lie along the line from grey
        # through the bed colour, within 0.6..1.4 times its chroma. Measure the distance from
        # that segment instead. (Not from grey: a leaf's edge blended with the card passes
        # near grey when leaf and card are complementary colours, and must not count as bed.)
        ua, ub = a_bg / chroma, b_bg / chroma
        along = a * ua + b * ub
        across = np.abs(a * ub - b * ua)
        low, high = _BED_SATURATION_RANGE
        beyond = np.maximum(low * chroma - along, 0.0) + np.maximum(along - high * chroma, 0.0)
        distance = np.hypot(across, beyond)
    table: NDArray[np.uint8] = np.clip(np.rint(distance), 0, 255).astype(np.uint8).ravel()
    return table


@dataclass(frozen=True)
class _Thresholds:
    """The cuts of the leaf rule, in Lab units (see the module notes, step 3)."""

    chroma: float  # chroma distance that makes a pixel leaf on its own
    dark_strong: float  # darkening that makes a pixel leaf on its own (beyond any shadow)
    dark_weak: float  # darkening that makes a pixel leaf next to leaf (its outer edge)
    chroma_base: float  # chroma distance beyond bed noise (what a hole may not exceed)


def _thresholds(small: _Planes, bg: BackgroundModel) -> _Thresholds:
    """Place the cuts half-way between bed and leaves, within shadow-safe limits.

    Rough leaf pixels from the base cuts on the reduced image set the chroma cut to half
    their 20th-percentile chroma distance (never below the base, at most 25) and the weak
    darkness cut to half their median darkening (between 0.3 and SHADOW_FRACTION of L_bg).
    """
    base_chroma = max(MIN_CHROMA_THRESHOLD, 4.0 * bg.chroma_noise)
    strong = max(SHADOW_FRACTION * bg.lab[0], 6.0 * bg.lightness_noise, 8.0)
    floor = max(_WEAK_FLOOR * bg.lab[0], 6.0 * bg.lightness_noise, 8.0)
    chroma = small.chroma
    dark = small.dark
    coloured = chroma > base_chroma
    fg = coloured | (dark > 0.4 * bg.lab[0])
    t_chroma = base_chroma
    if np.count_nonzero(coloured) >= 32:
        typical = float(np.percentile(chroma[coloured], 20))
        t_chroma = float(np.clip(0.5 * typical, base_chroma, _MAX_CHROMA_THRESHOLD))
    weak = strong
    darker = fg & (dark > 0)
    if np.count_nonzero(darker) >= 32:
        weak = float(np.clip(0.5 * np.median(dark[darker]), floor, strong))
    return _Thresholds(
        chroma=t_chroma, dark_strong=strong, dark_weak=min(weak, strong), chroma_base=base_chroma
    )


def _above(plane: NDArray[np.uint8], cut: float) -> NDArray[np.bool_]:
    """``plane > cut`` for a uint8 plane, compared in uint8 (x > t  <=>  x > floor(t))."""
    level = int(np.clip(np.floor(cut), 0, 255))
    out: NDArray[np.bool_] = plane > np.uint8(level)
    return out


# --------------------------------------------------------------------------------------------
# Foreground


def _edge_reach(shape: tuple[int, ...]) -> int:
    """How far (px) from leaf the weak darkness cut applies (~0.07 % of the image)."""
    return max(1, round(max(shape[:2]) / 1500.0))


def _leaf_rule(planes: _Planes, cuts: _Thresholds, reach: int) -> NDArray[np.bool_]:
    """The leaf rule (module notes, step 3) on the planes, with the weak cut ``reach`` px."""
    fg = _above(planes.chroma, cuts.chroma)
    fg |= _above(planes.dark, cuts.dark_strong)
    if cuts.dark_weak < cuts.dark_strong:
        # The outer part of a leaf's edge: darker than the weak cut and right next to leaf.
        # A shadow is wider than this band, so only its innermost pixel or two can join.
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
        near = np.asarray(cv2.dilate(fg.view(np.uint8), kernel), dtype=np.uint8).view(bool)
        near &= _above(planes.dark, cuts.dark_weak)
        fg |= near
    return fg


# --------------------------------------------------------------------------------------------
# Large scans: a coarse look first, full resolution where the leaf rule is in doubt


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
        return _Field(rule, 1, planes, None, np.zeros((0, 5), np.intp), None, 0)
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
    return _Field(fg, first.factor, None, first.coarse, runs, run_planes, halo)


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


def _components(
    fg: NDArray[np.bool_], factor: int, min_area: int
) -> list[tuple[NDArray[np.bool_], int, int]]:
    """The 8-connected components of ``fg`` of at least ``min_area`` pixels.

    Each as ``(crop, row, col)``: its pixels in its bounding box, and the box's corner; in
    the order of their first pixel in raster order. On a large scan (``factor`` > 1) the
    components are first found on a copy reduced by ``factor`` ("any pixel set"), whose
    components each hold whole full-resolution ones: the many too small to keep (dust) are
    dropped there, and only the rest is labelled at full resolution.
    """
    height, width = fg.shape
    found: list[tuple[NDArray[np.bool_], int, int]] = []
    if factor == 1:
        return _labelled(fg.view(np.uint8), min_area)
    f = factor
    # Block maxima: a dilation by the block anchored at its corner, every f-th pixel.
    block = np.ones((f, f), np.uint8)
    pooled = np.ascontiguousarray(cv2.dilate(fg.view(np.uint8), block, anchor=(0, 0))[::f, ::f])
    count, labels, stats, _ = cv2.connectedComponentsWithStats(pooled, connectivity=8)
    for index in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[index])
        if area * f * f < min_area:
            continue  # fewer pixels than min_area even if every one were set
        y0, y1, x0, x1 = y * f, min((y + h) * f, height), x * f, min((x + w) * f, width)
        footprint = cv2.resize(
            (labels[y : y + h, x : x + w] == index).view(np.uint8),
            None,
            fx=f,
            fy=f,
            interpolation=cv2.INTER_NEAREST,
        )[: y1 - y0, : x1 - x0]
        sub = np.asarray(cv2.bitwise_and(fg[y0:y1, x0:x1].view(np.uint8), footprint), np.uint8)
        for crop, sy, sx in _labelled(sub, min_area):
            found.append((crop, y0 + sy, x0 + sx))
    # Raster order of each component's first pixel, as a full-resolution labelling gives.
    found.sort(key=lambda item: (item[1], item[2] + int(np.argmax(item[0][0]))))
    return found


def _clear_edge_strips(fg: NDArray[np.bool_]) -> None:
    """Clear scanner-lid edges, tape and frames: border rows/columns almost all "leaf".

    From each edge inwards (at most :data:`_EDGE_BAND_FRACTION` of the image), the run of
    rows whose fill — smoothed over ~0.5 % of the image, so a thin bright seam does not stop
    the scan — exceeds :data:`_EDGE_ROW_FILL` is cleared, if it starts at the edge. A leaf
    that merely touches the border covers far less of the border rows than that.
    """
    height, width = fg.shape
    depth_r = max(1, round(_EDGE_BAND_FRACTION * height))
    depth_c = max(1, round(_EDGE_BAND_FRACTION * width))

    def count(band: NDArray[np.bool_], axis: int) -> NDArray[np.int32]:
        """Pixels set along each row (axis 1) or column (axis 0) of ``band``."""
        view = np.ascontiguousarray(band).view(np.uint8)
        counts = cv2.reduce(view, axis, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
        return np.asarray(counts, dtype=np.int32).ravel()

    sides = (
        (count(fg[:depth_r], 1) / width, height, "top"),
        (count(fg[-depth_r:], 1)[::-1] / width, height, "bottom"),
        (count(fg[:, :depth_c], 0) / height, width, "left"),
        (count(fg[:, -depth_c:], 0)[::-1] / height, width, "right"),
    )
    for fill, extent, side in sides:
        window = max(3, round(0.005 * extent))
        smooth = ndimage.uniform_filter1d(fill.astype(np.float64), window, mode="nearest")
        over = (fill > _EDGE_ROW_FILL) | (smooth > _EDGE_ROW_FILL)
        start = max(2, round(0.01 * extent))
        if not over[:start].any():
            continue
        first = int(np.argmax(over))
        below = np.flatnonzero(~over[first:])
        last = len(over) if below.size == 0 else first + int(below[0])
        if side == "top":
            fg[:last] = False
        elif side == "bottom":
            fg[height - last :] = False
        elif side == "left":
            fg[:, :last] = False
        else:
            fg[:, width - last :] = False


def _labelled(mask: NDArray[np.uint8], min_area: int) -> list[tuple[NDArray[np.bool_], int, int]]:
    """The 8-connected components of at least ``min_area`` pixels: ``(crop, row, col)``.

    Labelling with statistics costs several times labelling alone; with few components
    (a leaf and a speck or two next to it), each is measured on its own instead.
    """
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    out: list[tuple[NDArray[np.bool_], int, int]] = []
    if n > 8:
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        for k in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[k])
            if area >= min_area:
                out.append((labels[y : y + h, x : x + w] == k, y, x))
        return out
    for k in range(1, n):
        one = (labels == k).view(np.uint8) if n > 2 else mask
        if cv2.countNonZero(one) >= min_area:
            x, y, w, h = cv2.boundingRect(one)
            out.append((one[y : y + h, x : x + w] > 0, y, x))
    return out


def _fill_false_holes(
    crop: NDArray[np.bool_],
    chroma: NDArray[np.uint8],
    dark: NDArray[np.uint8],
    cuts: _Thresholds,
    max_pinhole: int,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Fill a component's enclosed "holes" that are not bed-coloured, and its pin-holes.

    A real hole in a blade shows the bed through it. An enclosed patch that is clearly not
    bed colour on average — a lesion, a pale spot, a vein just under the chroma cut — is leaf.
    Returns the component and its outline's interior (every hole filled).
    """
    filled = _fill_holes(crop)
    holes = filled ^ crop  # crop lies in filled
    pixels = np.flatnonzero(holes)
    if pixels.size == 0:
        return crop, filled
    count, labels = cv2.connectedComponents(holes.view(np.uint8), connectivity=4)  # bed: 4-conn.
    which = np.asarray(labels, dtype=np.intp).ravel()[pixels]
    sizes = np.bincount(which, minlength=count).astype(np.float64)
    sizes[0] = 1.0
    mean_chroma = np.bincount(which, weights=chroma.ravel()[pixels], minlength=count) / sizes
    mean_dark = np.bincount(which, weights=dark.ravel()[pixels], minlength=count) / sizes
    fill = (mean_chroma > cuts.chroma_base) | (mean_dark > cuts.dark_weak) | (sizes <= max_pinhole)
    fill[0] = False
    out = crop.copy()
    out.ravel()[pixels[fill[which]]] = True
    return out, filled


def _fill_pinholes(
    crop: NDArray[np.bool_], max_pinhole: int
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """:func:`_fill_false_holes` without colours: only the pin-holes are filled.

    Holes of ``max_pinhole`` pixels or fewer; a silhouette's other holes are real.
    """
    filled = _fill_holes(crop)
    holes = filled ^ crop
    pixels = np.flatnonzero(holes)
    if pixels.size == 0:
        return crop, filled
    count, labels = cv2.connectedComponents(holes.view(np.uint8), connectivity=4)
    which = np.asarray(labels, dtype=np.intp).ravel()[pixels]
    small = np.bincount(which, minlength=count) <= max_pinhole
    small[0] = False
    out = crop.copy()
    out.ravel()[pixels[small[which]]] = True
    return out, filled


def is_two_level(rgb: NDArray[np.uint8]) -> bool:
    """Whether ``rgb`` (uint8 RGB) is a binary silhouette, segmented by level (not colour).

    See the Notes of :func:`segment_leaves`. A photograph or scan is told at once, from a
    sample of its pixels.
    """
    return _two_levels(np.ascontiguousarray(rgb)) is not None


def _two_levels(image: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], NDArray[np.uint8]] | None:
    """``(leaf, bed)`` colours of a two-level image (a binary silhouette), else None.

    Only images of exactly two colours qualify (a bilevel, palette or thresholded PNG; not a
    JPEG of one, whose compression noise makes it a photograph). The bed is the level that
    holds most of the image's border (on a tie, most of the image). A sample of the pixels
    rules out the common case, a photograph or a scan, at once.
    """
    height, width = image.shape[:2]
    step = max(1, math.isqrt(height * width // 20_000))
    sample = np.ascontiguousarray(image[::step, ::step]).reshape(-1, 3)
    packed = (sample[:, 0].astype(np.uint32) << 16) | (sample[:, 1].astype(np.uint32) << 8)
    values, first = np.unique(packed | sample[:, 2], return_index=True)
    if values.size > 2:
        return None
    colours = [sample[i].copy() for i in first.tolist()]
    if values.size == 1:  # the sample missed the other level, if there is one
        other = np.flatnonzero(cv2.inRange(image, colours[0], colours[0]).ravel() == 0)
        if other.size == 0:
            return None  # one level: a blank page
        colours.append(image.reshape(-1, 3)[other[0]].copy())
    counts = [cv2.countNonZero(cv2.inRange(image, c, c)) for c in colours]
    if sum(counts) != height * width:
        return None
    border = np.concatenate([image[0], image[-1], image[:, 0], image[:, -1]])
    on_border = [int(np.count_nonzero((border == c).all(axis=1))) for c in colours]
    bed = int(np.argmax(on_border)) if on_border[0] != on_border[1] else int(np.argmax(counts))
    return colours[1 - bed], colours[bed]


def _fill_holes(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """``mask`` with every hole filled (background not 4-connected to the border)."""
    h, w = mask.shape
    padded = np.zeros((h + 2, w + 2), np.uint8)
    padded[1:-1, 1:-1] = mask
    cv2.floodFill(padded, np.zeros((h + 4, w + 4), np.uint8), (0, 0), 2, flags=4)
    filled: NDArray[np.bool_] = padded[1:-1, 1:-1] != 2
    return filled


def _tight(crop: NDArray[np.bool_]) -> tuple[NDArray[np.bool_], tuple[int, int]]:
    """``crop`` trimmed to its True pixels, and the (row, col) offset of the trim."""
    rows = np.flatnonzero(crop.any(axis=1))
    cols = np.flatnonzero(crop.any(axis=0))
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    return crop[r0:r1, c0:c1], (r0, c0)


# --------------------------------------------------------------------------------------------
# Shadows and distractors


def _drop_shadow_fringe(
    crop: NDArray[np.bool_],
    chroma: NDArray[np.uint8],
    dark: NDArray[np.uint8],
    cuts: _Thresholds,
    min_area: int,
) -> NDArray[np.bool_]:
    """Cut broad dark-but-neutral patches off the outline of a chromatic leaf.

    A leaf that is chromatic almost everywhere (>= :data:`_CHROMATIC_LEAF` of its pixels)
    may have a cast shadow attached: a neutral patch on its outline that is thick (wider
    than ~3 % of the leaf's size, so a dark petiole or the leaf's own edge stays) and at
    least as dark as the leaf's chromatic tissue (a dull, paler margin of the leaf is
    lighter than the rest of the leaf; a shadow deep enough to pass the darkness cut is
    not) and covering at least 2.5 % of the leaf. Such patches are removed; what remains is
    the largest piece plus any piece at least a fifth of its size.
    """
    area = int(np.count_nonzero(crop))
    chromatic = crop & _above(chroma, cuts.chroma)
    if np.count_nonzero(chromatic) < _CHROMATIC_LEAF * area:
        return crop
    neutral = crop & ~chromatic
    if np.count_nonzero(neutral) < max(16, 0.01 * area):
        return crop
    padded = np.pad(neutral, 1)
    distance = cv2.distanceTransform(padded.view(np.uint8), cv2.DIST_L2, 3)[1:-1, 1:-1]
    thick = max(2.0, 0.015 * np.sqrt(area))
    core = distance > thick
    if not core.any():
        return crop
    # Neutral patches that reach the outside of the leaf and have a thick core.
    outside = np.pad(~_fill_holes(crop), 1, constant_values=True)
    outside = cv2.dilate(outside.view(np.uint8), np.ones((3, 3), np.uint8)).view(bool)[1:-1, 1:-1]
    patches, count = ndimage.label(neutral, structure=np.ones((3, 3), bool))
    touching = np.zeros(count + 1, bool)
    touching[np.unique(patches[outside & neutral])] = True
    has_core = np.zeros(count + 1, bool)
    has_core[np.unique(patches[core])] = True
    tissue_dark = float(np.median(dark[chromatic]))
    index = np.arange(count + 1)
    patch_dark = np.asarray(ndimage.median(dark, patches, index), dtype=np.float64)
    patch_size = np.bincount(patches.ravel(), minlength=count + 1)
    shadow = touching & has_core & (patch_dark >= tissue_dark)
    shadow &= patch_size >= 0.025 * area
    shadow[0] = False
    if not shadow.any():
        return crop
    kept: NDArray[np.bool_] = crop & ~shadow[patches]
    pieces, n = ndimage.label(kept, structure=np.ones((3, 3), bool))
    if n == 0:
        return kept
    sizes = np.bincount(pieces.ravel(), minlength=n + 1)
    sizes[0] = 0
    keep = (sizes >= 0.2 * sizes.max()) & (sizes >= min_area)
    out: NDArray[np.bool_] = np.asarray(keep[pieces], dtype=bool)
    return out


def _distractor_reason(
    crop: NDArray[np.bool_],
    filled: NDArray[np.bool_],
    box: tuple[int, int, int, int],
    lab: NDArray[np.uint8] | None,
    shape: tuple[int, int],
    *,
    one_piece: bool = False,
) -> str | None:
    """Why a component looks manufactured rather than grown, or None if it looks a leaf.

    ``lab`` None (a silhouette, no colours): only the shape rules apply. ``one_piece``:
    ``filled`` is known to be one 8-connected component (its outline is then read from its
    rows' end pixels, which have the same convex hull, instead of traced).
    """
    outline = _hull(filled) if one_piece else _largest_outline(filled)
    if outline is None:
        return "empty"
    (_, _), (rect_w, rect_h), _ = cv2.minAreaRect(outline)
    rect_w, rect_h = rect_w + 1.0, rect_h + 1.0  # contour runs through pixel centres
    filled_area = float(cv2.countNonZero(filled.view(np.uint8)))
    rect_fill = filled_area / max(rect_w * rect_h, 1.0)
    long_side, short_side = max(rect_w, rect_h), max(min(rect_w, rect_h), 1.0)
    aspect = long_side / short_side
    height, width = shape
    colours = None if lab is None else _ColourStats.of(lab, crop)
    # Without colours nothing is known to be neutral: the colour rules below do not apply.
    median_chroma = np.inf if colours is None else colours.median_chroma
    if rect_fill > 0.87:
        return "rectangle"  # colour-card patches, reference squares, labels, paint chips
    if rect_fill > 0.80 and aspect > 3.0:
        return "straight strip"  # tape, rulers, paint-chip strips, scanner-lid edges
    if short_side < 0.008 * max(height, width) and aspect > 8.0:
        return "hair-thin"  # a scratch, a fibre, a lid edge
    thin = _thinner_than(filled, 0.01 * min(height, width))
    if median_chroma < 8.0 or thin:
        along_border = _border_fraction(crop, box, shape)
        if median_chroma < 8.0 and along_border > 0.6:
            return "neutral, along the border"  # a black surround, a frame, a lid shadow
        if thin and along_border > 0.5:
            return "thin, along the border"  # what is left of tape or a frame after clearing
    (_, _), radius = cv2.minEnclosingCircle(outline)
    radius += 0.5
    if median_chroma < 12.0 and filled_area / max(np.pi * radius * radius, 1.0) > 0.75:
        return "neutral disc"  # coins, washers
    if colours is None:
        return None
    sextants = colours.sextants
    if colours.rich > 50 and np.count_nonzero(sextants >= 0.03 * sextants.sum()) >= 5:
        return "colour chart"  # saturated patches of (nearly) every hue
    return None


def _largest_outline(filled: NDArray[np.bool_]) -> NDArray[np.int32] | None:
    """The outer contour of largest area of ``filled``, or None if it is empty."""
    contours, _ = cv2.findContours(
        filled.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    if not contours:
        return None
    outline = max(contours, key=cv2.contourArea)
    return np.asarray(outline, dtype=np.int32)


def _hull(mask: NDArray[np.bool_]) -> NDArray[np.int32] | None:
    """Convex hull of a mask with a pixel in every row (its rows' first and last pixels)."""
    if mask.size == 0:
        return None
    rows = np.arange(mask.shape[0], dtype=np.int32)
    first = np.argmax(mask, axis=1).astype(np.int32)
    last = (mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)).astype(np.int32)
    points = np.concatenate([np.stack([first, rows], 1), np.stack([last, rows], 1)])
    return np.asarray(cv2.convexHull(points), dtype=np.int32)


@dataclass(frozen=True)
class _ColourStats:
    """Colour statistics of a component's pixels, from their 2-D (a, b) histogram.

    The same numbers as computed pixel by pixel (every pixel with the same 8-bit (a, b) has
    the same chroma and hue), at the cost of one masked histogram.
    """

    median_chroma: float
    rich: int  # pixels with chroma > 15
    sextants: NDArray[np.int64]  # their count per 60-degree hue sextant

    @classmethod
    def of(cls, lab: NDArray[np.uint8], mask: NDArray[np.bool_]) -> _ColourStats:
        hist = cv2.calcHist(
            [np.ascontiguousarray(lab)],
            [1, 2],
            np.ascontiguousarray(mask).view(np.uint8),
            [256, 256],
            [0, 256, 0, 256],
        )
        counts = np.rint(hist).astype(np.int64).ravel()  # index a8 * 256 + b8
        a_b = _AB_CHROMA
        order = _AB_ORDER
        total = int(counts.sum())
        if total == 0:
            return cls(0.0, 0, np.zeros(6, np.int64))
        cumulative = np.cumsum(counts[order])
        # np.median: the middle value, or the mean of the two middle ones (in float32).
        lo = a_b[order[np.searchsorted(cumulative, (total - 1) // 2 + 1)]]
        hi = a_b[order[np.searchsorted(cumulative, total // 2 + 1)]]
        median = float((lo + hi) / np.float32(2.0))
        rich = a_b > 15.0
        sextants = np.bincount(_AB_SEXTANT[rich], weights=counts[rich], minlength=6)[:6]
        return cls(median, int(counts[rich].sum()), np.rint(sextants).astype(np.int64))


def _ab_tables() -> tuple[NDArray[np.float32], NDArray[np.intp], NDArray[np.intp]]:
    """Chroma and hue sextant of every 8-bit (a, b), and the (a, b) in order of chroma.

    Indexed ``a8 * 256 + b8``, in float32 as the per-pixel formulas have them.
    """
    a = np.repeat(np.arange(256, dtype=np.float32) - np.float32(128.0), 256)
    b = np.tile(np.arange(256, dtype=np.float32) - np.float32(128.0), 256)
    chroma = np.hypot(a, b)
    hue = np.degrees(np.arctan2(b, a)) % np.float32(360.0)
    sextant = (hue // np.float32(60.0)).astype(np.intp)
    return chroma, sextant, np.argsort(chroma, kind="stable")


_AB_CHROMA, _AB_SEXTANT, _AB_ORDER = _ab_tables()


def _inside(box: tuple[int, int, int, int], outer: tuple[int, int, int, int]) -> bool:
    """Whether ``box`` lies within ``outer`` grown by a tenth of its size on every side."""
    grow_r = 0.1 * (outer[2] - outer[0])
    grow_c = 0.1 * (outer[3] - outer[1])
    return (
        box[0] >= outer[0] - grow_r
        and box[1] >= outer[1] - grow_c
        and box[2] <= outer[2] + grow_r
        and box[3] <= outer[3] + grow_c
    )


def _half_width(mask: NDArray[np.bool_]) -> float:
    """Radius of the largest disc inside ``mask`` (its thickest point), in pixels."""
    padded = np.pad(mask, 1).view(np.uint8)
    return float(cv2.distanceTransform(padded, cv2.DIST_L2, 3).max())


def _thinner_than(mask: NDArray[np.bool_], limit: float) -> bool:
    """Whether :func:`_half_width` of ``mask`` is below ``limit``.

    Decided on blocks of 4 x 4 pixels first when the mask is large: a block-level distance
    D (from a full block to the nearest block that is not full) guarantees a disc of about
    4 (D - 1) pixels, so only masks that are not clearly thicker than the limit need the
    full-resolution transform.
    """
    k = 4
    if min(mask.shape) >= 16 * k:
        full = cv2.erode(mask.view(np.uint8), np.ones((k, k), np.uint8), anchor=(0, 0))
        blocks = np.pad(np.ascontiguousarray(full[::k, ::k]), 1)
        depth = float(cv2.distanceTransform(blocks, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).max())
        if k * (depth - 1.5) >= limit:
            return False
    return _half_width(mask) < limit


def _border_fraction(
    crop: NDArray[np.bool_], box: tuple[int, int, int, int], shape: tuple[int, int]
) -> float:
    """Fraction of the component's pixels within 10 % of the image's shorter side of an edge."""
    height, width = shape
    reach = 0.10 * min(height, width)
    total = cv2.countNonZero(crop.view(np.uint8))
    # Pixels at distance >= reach from every edge: rows and columns in [ceil(reach),
    # size - 1 - ceil(reach)] (distance d = min(r, H - 1 - r, c, W - 1 - c), integer).
    edge = math.ceil(reach)
    r0, r1 = max(edge - box[0], 0), min(height - edge - box[0], crop.shape[0])
    c0, c1 = max(edge - box[1], 0), min(width - edge - box[1], crop.shape[1])
    inner = 0
    if r1 > r0 and c1 > c0:
        inner = cv2.countNonZero(np.ascontiguousarray(crop[r0:r1, c0:c1]).view(np.uint8))
    return float(total - inner) / max(total, 1)


# --------------------------------------------------------------------------------------------
# Helpers


def _as_rgb_uint8(rgb: NDArray[Any]) -> NDArray[np.uint8]:
    """Any accepted image array as contiguous (H, W, 3) uint8."""
    array = np.asarray(rgb)
    if array.ndim == 2:
        array = np.repeat(array[:, :, np.newaxis], 3, axis=2)
    if array.ndim != 3 or array.shape[2] not in (3, 4):
        raise ValueError(f"expected an (H, W, 3) image, got shape {array.shape}")
    if array.shape[0] < 2 or array.shape[1] < 2:
        raise ValueError(f"image too small to segment: {array.shape[1]} x {array.shape[0]} px")
    array = array[:, :, :3]
    out: NDArray[np.uint8]
    if array.dtype == np.uint8:
        out = np.ascontiguousarray(array)
    elif array.dtype == np.uint16:
        out = np.rint(array.astype(np.float32) * np.float32(255.0 / 65535.0)).astype(np.uint8)
    elif array.dtype == np.bool_:
        out = np.ascontiguousarray(array.astype(np.uint8) * np.uint8(255))
    elif np.issubdtype(array.dtype, np.floating):
        out = np.rint(np.clip(array, 0.0, 1.0) * 255.0).astype(np.uint8)
    else:
        raise ValueError(f"unsupported image dtype {array.dtype}")
    return out


def _border(
    image: NDArray[np.uint8], top: int, bottom: int, left: int, right: int, kind: int
) -> NDArray[np.uint8]:
    """``image`` padded by OpenCV's border of ``kind`` (``cv2.BORDER_*``)."""
    return np.asarray(cv2.copyMakeBorder(image, top, bottom, left, right, kind), np.uint8)


def _coarse(image: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], int]:
    """The scan box-averaged by an integer factor ``f``, and ``f``.

    ``f`` (:func:`coarse_factor`) brings the longer side to at most about
    :data:`_COARSE_SIDE` px; rows and columns past a multiple of ``f`` are left out. A scan
    that small already is returned as it is.
    """
    height, width = image.shape[:2]
    f = coarse_factor(image.shape)
    if f == 1:
        return image, 1
    hc, wc = height // f, width // f
    coarse = cv2.resize(image[: hc * f, : wc * f], (wc, hc), interpolation=cv2.INTER_AREA)
    return np.asarray(coarse, dtype=np.uint8), f


def _reduced(
    image: NDArray[np.uint8], coarse: tuple[NDArray[np.uint8], int] | None = None
) -> NDArray[np.uint8]:
    """The copy of :data:`WORK_SIDE` px the bed and the cuts are estimated on.

    Made from the coarse copy (:func:`_coarse`, passed in when already made), which costs
    a fraction of reducing the whole scan again and is the same box average to within
    rounding.
    """
    height, width = image.shape[:2]
    if max(height, width) <= WORK_SIDE:
        return image
    return _reduced_from((height, width), _coarse(image) if coarse is None else coarse)


def _reduced_from(
    shape: tuple[int, ...], coarse: tuple[NDArray[np.uint8], int]
) -> NDArray[np.uint8]:
    """:func:`_reduced` of a scan of ``shape`` (longer than :data:`WORK_SIDE`), from ``coarse``."""
    height, width = shape[:2]
    scale = WORK_SIDE / max(height, width)
    source, _ = coarse
    if max(source.shape[:2]) <= WORK_SIDE:  # the coarse copy is small enough itself
        return source
    size = (max(2, round(width * scale)), max(2, round(height * scale)))
    small = np.asarray(cv2.resize(source, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    return small


def _lab_float(image: NDArray[np.uint8]) -> NDArray[np.float32]:
    lab = cv2.cvtColor(image.astype(np.float32) * np.float32(1.0 / 255.0), cv2.COLOR_RGB2Lab)
    return np.asarray(lab, dtype=np.float32)
