"""Separate leaves from the scanner bed (or cloth, card, paper) they lie on.

The model, in the order the code applies it:

1. **Bed colour** (:func:`estimate_background`). Candidates are the colour modes of the
   image's border band, plus any light neutral mode of the whole image (a sheet of paper or a
   board that does not reach the border); the bed is the candidate that covers most of the
   image. Modes come from a coarse 3-D histogram in CIE Lab on a copy reduced to
   :data:`WORK_SIDE` pixels, refined by the median of every pixel near the peak. One colour,
   ``(L_bg, a_bg, b_bg)``, and its noise.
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

Pixels are classified on OpenCV's 8-bit Lab through lookup tables (one for L, one for the
a-b plane): a 15-megapixel scan segments in under a second on two cores.
"""

from __future__ import annotations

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
    "LeafRegion",
    "NoLeafFoundError",
    "estimate_background",
    "foreground_score",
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
_BAND_FRACTION: Final[float] = 0.04  # width of the border band the bed colour comes from
_EDGE_BAND_FRACTION: Final[float] = 0.15  # how far in edge strips are looked for
_EDGE_ROW_FILL: Final[float] = 0.6  # a border row this full of "leaf" is an edge strip
_CHROMATIC_LEAF: Final[float] = 0.8  # a leaf this chromatic can have its shadow cut off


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

    Returns
    -------
    list of LeafRegion
        Largest first, ``label`` 1, 2, ...; empty when nothing leaf-like is found.

    See Also
    --------
    leaf_mask : the one leaf to build a model from.

    Notes
    -----
    The method and its known limits are described in the module docstring
    (:mod:`leafstudio.digitize.segment`).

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
    small = _reduced(image)
    bg = _estimate_background(small) if background is None else background
    planes = _Planes.of(image, bg)
    cuts = _thresholds(_Planes.of(small, bg, blur=False), bg)
    fg = _foreground_mask(planes, bg, cuts)
    height, width = fg.shape
    min_area = max(4, round(min_area_frac * height * width))
    pinhole = max(2, round(PINHOLE_FRACTION * height * width))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(fg.view(np.uint8), connectivity=8)
    del fg
    found: list[tuple[NDArray[np.bool_], NDArray[np.bool_], tuple[int, int, int, int]]] = []
    charts: list[tuple[int, int, int, int]] = []
    for index in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[index])
        if area < min_area:
            continue
        window = (slice(y, y + h), slice(x, x + w))
        crop = labels[window] == index
        crop = _fill_false_holes(crop, planes.chroma[window], planes.dark[window], cuts, pinhole)
        if drop_shadows:
            crop = _drop_shadow_fringe(
                crop, planes.chroma[window], planes.dark[window], cuts, min_area
            )
            if not crop.any():
                continue
            crop, (r0, c0) = _tight(crop)
            y, x = y + r0, x + c0
            window = (slice(y, y + crop.shape[0]), slice(x, x + crop.shape[1]))
        filled = _fill_holes(crop)
        box = (y, x, y + crop.shape[0], x + crop.shape[1])
        if drop_distractors:
            reason = _distractor_reason(crop, filled, box, planes.lab[window], (height, width))
            if reason == "colour chart":
                charts.append(box)
            if reason is not None:
                continue
        found.append((crop, filled, box))
    # Patches that came loose from a colour chart lie inside its bounding box.
    found = [item for item in found if not any(_inside(item[2], chart) for chart in charts)]
    found.sort(key=lambda item: -int(np.count_nonzero(item[0])))
    return [
        LeafRegion(
            crop_mask=crop,
            crop_filled=filled,
            bbox=box,
            image_shape=(height, width),
            area_px=int(np.count_nonzero(crop)),
            label=number,
        )
        for number, (crop, filled, box) in enumerate(found, start=1)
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
    lab = _lab_float(small)
    height, width = lab.shape[:2]
    band = max(1, min(round(_BAND_FRACTION * min(height, width)), min(height, width) // 2))
    ring = np.zeros((height, width), bool)
    ring[:band] = ring[-band:] = True
    ring[:, :band] = ring[:, -band:] = True
    flat = lab.reshape(-1, 3)
    candidates = _histogram_peaks(lab[ring], 0.15)
    candidates += [
        c for c in _histogram_peaks(flat, 0.15) if c[0] > 50.0 and np.hypot(c[1], c[2]) < 12.0
    ]
    centre = max(candidates, key=lambda c: _support(flat, c))
    for radius_l, radius_c in ((10.0, 8.0), (6.0, 5.0)):
        near = _near(flat, centre, radius_l, radius_c)
        if np.count_nonzero(near) < 16:
            break
        centre = np.median(flat[near], axis=0)
    near = _near(flat, centre, 12.0, 10.0)
    bed = flat[near] if np.count_nonzero(near) >= 16 else flat
    chroma = np.hypot(bed[:, 1] - centre[1], bed[:, 2] - centre[2])
    l_noise = 1.4826 * float(np.median(np.abs(bed[:, 0] - centre[0])))
    c_noise = float(np.median(chroma)) / 1.1774  # median of a Rayleigh -> its sigma
    return BackgroundModel(
        lab=(float(centre[0]), float(centre[1]), float(centre[2])),
        chroma_noise=c_noise,
        lightness_noise=l_noise,
    )


def _near(
    flat: NDArray[np.float32], centre: NDArray[np.float64], radius_l: float, radius_c: float
) -> NDArray[np.bool_]:
    near: NDArray[np.bool_] = (np.abs(flat[:, 0] - centre[0]) < radius_l) & (
        np.hypot(flat[:, 1] - centre[1], flat[:, 2] - centre[2]) < radius_c
    )
    return near


def _histogram_peaks(samples: NDArray[np.float32], min_ratio: float) -> list[NDArray[np.float64]]:
    """Lab modes of ``samples``: local maxima of a coarse, smoothed 3-D histogram.

    Bins are 4 Lab units wide and centred on a = b = 0, so a neutral bed is one bin. Peaks
    below ``min_ratio`` of the highest are ignored; at most six are returned, highest first.
    """
    idx_l = np.clip(np.rint(samples[:, 0] / 4.0).astype(np.intp), 0, 25)
    idx_a = np.clip(np.rint(samples[:, 1] / 4.0).astype(np.intp) + 32, 0, 64)
    idx_b = np.clip(np.rint(samples[:, 2] / 4.0).astype(np.intp) + 32, 0, 64)
    hist = np.zeros((26, 65, 65), np.float64)
    np.add.at(hist, (idx_l, idx_a, idx_b), 1.0)
    hist = ndimage.uniform_filter(hist, size=3, mode="constant")
    top = ndimage.maximum_filter(hist, size=5, mode="constant")
    peaks = np.argwhere((hist == top) & (hist >= min_ratio * hist.max()) & (hist > 0))
    order = np.argsort(-hist[tuple(peaks.T)])
    return [np.array([p[0] * 4.0, (p[1] - 32) * 4.0, (p[2] - 32) * 4.0]) for p in peaks[order][:6]]


def _support(flat: NDArray[np.float32], centre: NDArray[np.float64]) -> float:
    """Fraction of pixels within (10 L, 6 chroma) units of ``centre``."""
    return float(np.count_nonzero(_near(flat, centre, 10.0, 6.0))) / max(len(flat), 1)


# --------------------------------------------------------------------------------------------
# Distances and cuts


@dataclass(frozen=True)
class _Planes:
    """Per-pixel 8-bit Lab plus the two distances from the bed, as uint8 Lab units."""

    lab: NDArray[np.uint8]  # OpenCV 8-bit Lab (L * 255/100, a + 128, b + 128)
    chroma: NDArray[np.uint8]  # chroma distance from the bed (see _chroma_table)
    dark: NDArray[np.uint8]  # darkening below the bed, max(L_bg - L, 0)

    @classmethod
    def of(cls, image: NDArray[np.uint8], bg: BackgroundModel, *, blur: bool = True) -> _Planes:
        lab = np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2LAB), dtype=np.uint8)
        if blur:
            # A light blur, scaled to the image, keeps JPEG speckle from fraying the outline.
            sigma = max(0.6, min(image.shape[:2]) / 2500.0)
            lab = np.asarray(cv2.GaussianBlur(lab, (0, 0), sigma), dtype=np.uint8)
        lightness, a8, b8 = (np.asarray(plane, dtype=np.uint8) for plane in cv2.split(lab))
        dark: NDArray[np.uint8] = np.asarray(cv2.LUT(lightness, _dark_table(bg)), dtype=np.uint8)
        index = a8.astype(np.uint16)
        index <<= 8
        index |= b8
        chroma: NDArray[np.uint8] = np.take(_chroma_table(bg), index)
        return cls(lab=lab, chroma=chroma, dark=dark)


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


def _foreground_mask(planes: _Planes, bg: BackgroundModel, cuts: _Thresholds) -> NDArray[np.bool_]:
    """Full-resolution leaf mask before components are taken apart and cleaned."""
    fg = _above(planes.chroma, cuts.chroma)
    fg |= _above(planes.dark, cuts.dark_strong)
    height, width = fg.shape
    if cuts.dark_weak < cuts.dark_strong:
        # The outer part of a leaf's edge: darker than the weak cut and right next to leaf.
        # A shadow is wider than this band, so only its innermost pixel or two can join.
        reach = max(1, round(max(height, width) / 1500.0))
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
        near = np.asarray(cv2.dilate(fg.view(np.uint8), kernel), dtype=np.uint8).view(bool)
        near &= _above(planes.dark, cuts.dark_weak)
        fg |= near
        del near
    _clear_edge_strips(fg)
    return fg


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
    sides = (
        (np.count_nonzero(fg[:depth_r], axis=1) / width, height, "top"),
        (np.count_nonzero(fg[-depth_r:], axis=1)[::-1] / width, height, "bottom"),
        (np.count_nonzero(fg[:, :depth_c], axis=0) / height, width, "left"),
        (np.count_nonzero(fg[:, -depth_c:], axis=0)[::-1] / height, width, "right"),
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


def _fill_false_holes(
    crop: NDArray[np.bool_],
    chroma: NDArray[np.uint8],
    dark: NDArray[np.uint8],
    cuts: _Thresholds,
    max_pinhole: int,
) -> NDArray[np.bool_]:
    """Fill a component's enclosed "holes" that are not bed-coloured, and its pin-holes.

    A real hole in a blade shows the bed through it. An enclosed patch that is clearly not
    bed colour on average — a lesion, a pale spot, a vein just under the chroma cut — is leaf.
    """
    holes = _fill_holes(crop) & ~crop
    if not holes.any():
        return crop
    labels, count = ndimage.label(holes)  # 4-connected, as background should be
    flat = labels.ravel()
    sizes = np.bincount(flat, minlength=count + 1).astype(np.float64)
    mean_chroma = np.bincount(flat, weights=chroma.ravel(), minlength=count + 1) / sizes
    mean_dark = np.bincount(flat, weights=dark.ravel(), minlength=count + 1) / sizes
    fill = (mean_chroma > cuts.chroma_base) | (mean_dark > cuts.dark_weak) | (sizes <= max_pinhole)
    fill[0] = False
    out: NDArray[np.bool_] = crop | fill[labels]
    return out


def _fill_holes(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    filled: NDArray[np.bool_] = ndimage.binary_fill_holes(mask)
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
    lab: NDArray[np.uint8],
    shape: tuple[int, int],
) -> str | None:
    """Why a component looks manufactured rather than grown, or None if it looks a leaf."""
    contours, _ = cv2.findContours(
        filled.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE
    )
    if not contours:
        return "empty"
    contour = max(contours, key=cv2.contourArea)
    (_, _), (rect_w, rect_h), _ = cv2.minAreaRect(contour)
    rect_w, rect_h = rect_w + 1.0, rect_h + 1.0  # contour runs through pixel centres
    filled_area = float(np.count_nonzero(filled))
    rect_fill = filled_area / max(rect_w * rect_h, 1.0)
    long_side, short_side = max(rect_w, rect_h), max(min(rect_w, rect_h), 1.0)
    aspect = long_side / short_side
    height, width = shape
    a = lab[..., 1][crop].astype(np.float32) - 128.0
    b = lab[..., 2][crop].astype(np.float32) - 128.0
    chroma = np.hypot(a, b)
    median_chroma = float(np.median(chroma))
    if rect_fill > 0.87:
        return "rectangle"  # colour-card patches, reference squares, labels, paint chips
    if rect_fill > 0.80 and aspect > 3.0:
        return "straight strip"  # tape, rulers, paint-chip strips, scanner-lid edges
    if short_side < 0.008 * max(height, width) and aspect > 8.0:
        return "hair-thin"  # a scratch, a fibre, a lid edge
    thin = _half_width(filled) < 0.01 * min(height, width)
    if median_chroma < 8.0 or thin:
        along_border = _border_fraction(crop, box, shape)
        if median_chroma < 8.0 and along_border > 0.6:
            return "neutral, along the border"  # a black surround, a frame, a lid shadow
        if thin and along_border > 0.5:
            return "thin, along the border"  # what is left of tape or a frame after clearing
    (_, _), radius = cv2.minEnclosingCircle(contour)
    radius += 0.5
    if median_chroma < 12.0 and filled_area / max(np.pi * radius * radius, 1.0) > 0.75:
        return "neutral disc"  # coins, washers
    rich = chroma > 15.0
    if np.count_nonzero(rich) > 50:
        hue = np.degrees(np.arctan2(b[rich], a[rich])) % 360.0
        sextants = np.bincount((hue // 60.0).astype(np.intp), minlength=6)[:6]
        if np.count_nonzero(sextants >= 0.03 * sextants.sum()) >= 5:
            return "colour chart"  # saturated patches of (nearly) every hue
    return None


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


def _border_fraction(
    crop: NDArray[np.bool_], box: tuple[int, int, int, int], shape: tuple[int, int]
) -> float:
    """Fraction of the component's pixels within 10 % of the image's shorter side of an edge."""
    height, width = shape
    reach = 0.10 * min(height, width)
    rows, cols = np.nonzero(crop)
    rows = rows + box[0]
    cols = cols + box[1]
    distance = np.minimum(np.minimum(rows, height - 1 - rows), np.minimum(cols, width - 1 - cols))
    return float(np.count_nonzero(distance < reach)) / max(len(rows), 1)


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


def _reduced(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    height, width = image.shape[:2]
    scale = WORK_SIDE / max(height, width)
    if scale >= 1.0:
        return image
    size = (max(2, round(width * scale)), max(2, round(height * scale)))
    small = np.asarray(cv2.resize(image, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    return small


def _lab_float(image: NDArray[np.uint8]) -> NDArray[np.float32]:
    lab = cv2.cvtColor(image.astype(np.float32) * np.float32(1.0 / 255.0), cv2.COLOR_RGB2Lab)
    return np.asarray(lab, dtype=np.float32)
