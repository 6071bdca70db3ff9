"""The bed's colour in a leaf texture: which texels show the bed, cutting them, the share kept.

A leaf's mask can hold pixels of the bed it lies on: its shadow along a raised margin,
found dark enough to be tissue; the bed seen through a small hole the segmentation filled;
the mixed pixels of the edge. The texture (:mod:`.texture`) must show none of that. Every
texel's colour is unmixed into the leaf's colour and the bed's (:func:`bed_share`, in linear
light, each under its own shading, so the bed in shadow is still the bed), and
:func:`trimmed_tissue` cuts from the tissue the texels mostly of the bed: the patches
reaching in from the outside deeper than the mixed edge (which the texture recolours)
and the enclosed ones of :data:`HOLE_MIN_PX` or more (holes). What is left is counted
(:meth:`BedCut.kept_fraction`) for the ``background_in_texture`` warning.

The two colours come from the texture's own crop: the bed's is the median of the pixels
well outside the tissue, the leaf's the median of its interior. Only a coloured bed (a blue
card, a green cloth) is told from the leaf by colour (:data:`BED_MIN_CHROMA`); on a white,
grey or black one nothing is cut or counted.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "BED_MIN_CHROMA",
    "BED_SHARE_MIN",
    "EDGE_DEPTH_PX",
    "HOLE_MIN_PX",
    "BedCut",
    "bed_share",
    "trimmed_tissue",
]

#: Bed share (:func:`bed_share`) from which a texel counts as showing the bed.
BED_SHARE_MIN: Final[float] = 0.5
#: Smallest enclosed patch of bed-coloured texels (px) cut out as a hole.
HOLE_MIN_PX: Final[int] = 4
#: Least CIE Lab chroma of a bed whose colour is told from the leaf's. A white, grey or
#: black bed is not: a pale or glossy patch of tissue is as close to it as the bed's
#: mixed pixels (the texture's fringe fill keeps it off the edge there).
BED_MIN_CHROMA: Final[float] = 15.0
#: The crop's frame may read this much less chroma than the bed round the leaf and still be
#: looked at closely (:func:`_frame_chroma`).
_FRAME_CHROMA_SLACK: Final[float] = 5.0
#: Least angle between the leaf's and the bed's colour (linear light, radians) for the
#: unmixing of :func:`bed_share` to be trusted (a green bed under green leaves is not).
_MIN_ANGLE: Final[float] = 0.25
#: Pixels of the bed and of the interior the colours are taken from, at least.
_MIN_SAMPLES: Final[int] = 32
#: Pixels of the crop the colours' medians are taken over, about (a regular grid).
_SAMPLES: Final[int] = 10_000
#: Distance (px) from the tissue beyond which a crop pixel is bed (past the mixed edge).
_BED_GAP_PX: Final[int] = 2
#: Depth (px) of a scan's mixed edge (anti-aliasing, JPEG): a bed-coloured patch from
#: outside the tissue is cut only when it reaches deeper than this and than the fringe.
EDGE_DEPTH_PX: Final[float] = 2.0

#: sRGB (0..255) to linear light (0..1): the IEC 61966-2-1 transfer function.
_LINEAR: Final[NDArray[np.float32]] = np.where(
    np.arange(256) <= 10,
    np.arange(256) / (255.0 * 12.92),
    ((np.arange(256) / 255.0 + 0.055) / 1.055) ** 2.4,
).astype(np.float32)


@dataclass(frozen=True, eq=False)
class BedCut:
    """What :func:`trimmed_tissue` cut, and the bed-coloured texels it left.

    Attributes
    ----------
    cut_px : int
        Tissue texels cut (they show the bed).
    left : ndarray of bool, shape (h, w)
        Bed-coloured texels left in the tissue: the fringe's (whose colour the texture
        replaces) and enclosed patches too small to be holes.
    """

    cut_px: int
    left: NDArray[np.bool_]

    def kept_fraction(self, tissue: NDArray[np.uint8], interior: NDArray[np.bool_]) -> float:
        """The share of ``tissue``'s texels that keep a bed colour: those left in ``interior``.

        ``tissue`` is the cut mask and ``interior`` the part of it that keeps the scan's own
        colour (the texture's fringe takes the interior's).
        """
        total = cv2.countNonZero(tissue)
        return int(np.count_nonzero(self.left & interior)) / total if total else 0.0


def bed_share(
    pixels: NDArray[np.uint8],
    leaf_rgb: ArrayLike,
    bed_rgb: ArrayLike,
    *,
    max_residual: float = 0.25,
) -> NDArray[np.float32]:
    """How much of each pixel's light the bed's colour explains, beside the leaf's.

    Each pixel ``x`` (in linear light) is fitted, least squares over its three channels, as
    ``p * leaf + q * bed`` with ``p, q >= 0``: a mix of the two colours, each under its own
    shading (``q`` is small for the bed in shadow, seen through a hole). Its bed share is
    ``q * sum(bed) / (p * sum(leaf) + q * sum(bed))``, the fraction of its light in the bed's
    term: 0 for the leaf's colour at any brightness, 1 for the bed's, in between for a pixel
    on both. Pixels the mix explains badly (a residual over ``max_residual`` of the pixel's
    own norm: a brown spot, a glint on a coloured bed) and black ones share 0.

    Parameters
    ----------
    pixels : ndarray of uint8, shape (..., 3)
        sRGB samples.
    leaf_rgb, bed_rgb : array_like, shape (3,)
        The two colours, sRGB 0..255. When they are nearly proportional (less than
        0.25 rad apart in linear light) the fit is ill-determined and every share is 0.
    max_residual : float
        The relative residual above which a pixel counts as neither.

    Returns
    -------
    ndarray of float32, shape (...)
        In [0, 1].

    Examples
    --------
    >>> leaf, bed = (40, 120, 30), (40, 120, 200)
    >>> px = np.array([leaf, (20, 60, 15), bed, (20, 60, 100), (200, 60, 20)], np.uint8)
    >>> bed_share(px, leaf, bed).round(1).tolist()
    [0.0, 0.0, 1.0, 1.0, 0.0]
    """
    shape = np.shape(pixels)[:-1]
    lin = _LINEAR[np.asarray(pixels, dtype=np.uint8).reshape(-1, 3)]
    two = np.stack([np.asarray(leaf_rgb, np.float64), np.asarray(bed_rgb, np.float64)])
    basis = _LINEAR[np.clip(np.rint(two), 0, 255).astype(np.uint8)].astype(np.float64)
    gram = basis @ basis.T
    det = float(gram[0, 0] * gram[1, 1] - gram[0, 1] ** 2)
    if not det > np.sin(_MIN_ANGLE) ** 2 * float(gram[0, 0] * gram[1, 1]):
        return np.zeros(shape, np.float32)
    # The unconstrained fit; where a term comes out negative, the other alone.
    pq = lin @ (np.linalg.inv(gram) @ basis).T.astype(np.float32)
    alone = lin @ (basis / np.diag(gram)[:, np.newaxis]).T.astype(np.float32)
    p = np.where(pq[:, 1] < 0, alone[:, 0], np.maximum(pq[:, 0], 0.0))
    q = np.where(pq[:, 0] < 0, alone[:, 1], np.maximum(pq[:, 1], 0.0))
    p, q = np.maximum(p, 0.0), np.maximum(q, 0.0)
    b32 = basis.astype(np.float32)
    residual = lin - p[:, np.newaxis] * b32[0] - q[:, np.newaxis] * b32[1]
    misfit = np.einsum("ij,ij->i", residual, residual) > np.float32(
        max_residual * max_residual
    ) * np.einsum("ij,ij->i", lin, lin)
    light_bed = q * b32[1].sum()
    total = p * b32[0].sum() + light_bed
    share = np.where((total > 0) & ~misfit, light_bed / np.maximum(total, 1e-12), 0.0)
    return np.asarray(share, dtype=np.float32).reshape(shape)


def _colours(
    crop_rgb: NDArray[np.uint8], tissue: NDArray[np.uint8], interior: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The leaf's and the bed's colour in a crop (medians).

    None with too few samples of either, or when the bed is not coloured enough
    (:data:`BED_MIN_CHROMA`).
    """
    if _frame_chroma(crop_rgb, tissue) < BED_MIN_CHROMA - _FRAME_CHROMA_SLACK:
        return None  # a white, grey or black bed, seen round the crop's frame: no dilation
    gap = 2 * _BED_GAP_PX + 1
    near = cv2.dilate(tissue, np.ones((gap, gap), np.uint8), borderType=cv2.BORDER_CONSTANT)
    bed = _samples(crop_rgb, near == 0)
    if len(bed) < _MIN_SAMPLES:
        return None
    bed_rgb = np.median(bed, axis=0)
    lab = cv2.cvtColor(bed_rgb.astype(np.float32).reshape(1, 1, 3) / 255.0, cv2.COLOR_RGB2Lab)
    if float(np.hypot(lab[0, 0, 1], lab[0, 0, 2])) < BED_MIN_CHROMA:
        return None
    leaf = _samples(crop_rgb, interior)
    if len(leaf) < _MIN_SAMPLES:
        return None
    return np.median(leaf, axis=0), bed_rgb


def _frame_chroma(crop_rgb: NDArray[np.uint8], tissue: NDArray[np.uint8]) -> float:
    """Lab chroma of the median off-tissue colour along the crop's 2-px frame (inf if none).

    A cheap first look at the bed: the crop is the leaf's box grown by a margin, so its
    frame is mostly bed.
    """
    strips = (np.s_[:2, :], np.s_[-2:, :], np.s_[2:-2, :2], np.s_[2:-2, -2:])
    bed = np.concatenate(
        [crop_rgb[strip].reshape(-1, 3)[tissue[strip].ravel() == 0] for strip in strips]
    )
    if len(bed) < _MIN_SAMPLES:
        return float("inf")
    rgb = np.median(bed, axis=0).astype(np.float32).reshape(1, 1, 3) / 255.0
    lab = cv2.cvtColor(rgb, cv2.COLOR_RGB2Lab)
    return float(np.hypot(lab[0, 0, 1], lab[0, 0, 2]))


def _samples(rgb: NDArray[np.uint8], where: NDArray[np.bool_]) -> NDArray[np.uint8]:
    """The pixels of ``rgb`` where ``where``, on a regular grid of about :data:`_SAMPLES`."""
    step = max(1, int(np.sqrt(where.size / _SAMPLES)))
    out: NDArray[np.uint8] = rgb[::step, ::step][where[::step, ::step]]
    return out


def _farther_than(tissue: NDArray[np.uint8], distance_px: float) -> NDArray[np.bool_]:
    """Tissue farther than ``distance_px`` from the rest (an erosion by that disc).

    Outside the array counts as tissue, as in the texture's own interior.
    """
    r = int(np.floor(distance_px))
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disc = (yy * yy + xx * xx <= distance_px * distance_px).astype(np.uint8)
    eroded = cv2.erode(tissue, disc, borderType=cv2.BORDER_CONSTANT, borderValue=255)
    out: NDArray[np.bool_] = np.asarray(eroded) > 0
    return out


def _reaching_in(
    patches: NDArray[np.bool_], deep: NDArray[np.bool_], edge_px: float
) -> NDArray[np.bool_]:
    """The deep part of ``patches`` and what of them lies within ``2 edge_px`` of it.

    A patch reaching in from outside is the bed under the leaf's margin (its shadow):
    cut where it is deep, and out to the outside through the mixed edge (grown inside the
    patch, so the rest of a bed-coloured fringe ring joined to it stays).
    """
    core = (patches & deep).view(np.uint8)
    r = max(1, round(edge_px))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    grown = core
    for _ in range(2):
        grown = cv2.dilate(grown, disc) & patches.view(np.uint8)
    out: NDArray[np.bool_] = grown > 0
    return out


def trimmed_tissue(
    crop_rgb: NDArray[np.uint8],
    tissue: NDArray[np.uint8],
    interior: NDArray[np.bool_],
    fringe_px: float,
) -> tuple[NDArray[np.uint8], BedCut]:
    """``tissue`` less the texels that show the bed, and what was cut and kept.

    Parameters
    ----------
    crop_rgb : ndarray of uint8, shape (h, w, 3)
        The scan under the texture.
    tissue : ndarray of uint8, shape (h, w)
        The leaf's mask (any non-zero value is tissue); returned itself when nothing is cut.
    interior : ndarray of bool, shape (h, w)
        The tissue farther than ``fringe_px`` from its edge (whose colours the leaf's is
        taken from).
    fringe_px : float
        The edge's depth whose colour the texture replaces: a bed-coloured patch reaching in
        from outside the tissue is cut only when it reaches deeper (and deeper than
        :data:`EDGE_DEPTH_PX`).

    Returns
    -------
    tissue : ndarray of uint8, shape (h, w)
        The mask with the cut texels zero (same values as ``tissue`` elsewhere).
    cut : BedCut
        The texels cut and the bed-coloured ones left. Without enough bed or interior in
        the crop to take the colours from, nothing is cut or found.
    """
    colours = _colours(crop_rgb, tissue, interior)
    inside = tissue > 0
    none = BedCut(0, np.zeros(tissue.shape, bool))
    if colours is None:
        return tissue, none
    bedlike = np.zeros(tissue.shape, np.uint8)
    bedlike[inside] = bed_share(crop_rgb[inside], *colours) >= BED_SHARE_MIN
    count, found, stats, _ = cv2.connectedComponentsWithStats(bedlike, connectivity=8)
    if count == 1:
        return tissue, none
    labels = np.asarray(found, dtype=np.int32)
    area = np.asarray(stats, dtype=np.int32)[:, cv2.CC_STAT_AREA]
    on = bedlike > 0
    edge_px = max(fringe_px, EDGE_DEPTH_PX)
    deep = _farther_than(tissue, edge_px)
    edge = cv2.dilate((~inside).view(np.uint8), np.ones((3, 3), np.uint8)) > 0
    touching = np.bincount(labels[edge & on], minlength=count) > 0
    reaching = touching & (np.bincount(labels[deep & on], minlength=count) > 0)
    holes = ~touching & (area >= HOLE_MIN_PX)
    holes[0] = reaching[0] = False
    cut = holes[labels]
    if reaching.any():
        cut |= _reaching_in(reaching[labels], deep, edge_px)
    cut_px = int(np.count_nonzero(cut))
    if cut_px == 0:
        return tissue, BedCut(0, on)
    trimmed = tissue.copy()
    trimmed[cut] = 0
    return trimmed, BedCut(cut_px, on & ~cut)
