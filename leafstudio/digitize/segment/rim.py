"""Colour bleed off a leaf's edge: outline pixels that are leaf by chroma alone, yet mostly bed.

On a flatbed scan a dark leaf is ringed by a pixel or three with nearly the bed's lightness
but much of the leaf's colour (light through the thin margin, colour channels not registered
to the pixel, JPEG's half-resolution colour). The chroma cut alone (half the leaves' typical
chroma, :func:`~leafstudio.digitize.segment.foreground._thresholds`) takes that rim in: on
dabasler 167 (300 dpi) it was 1.2 % of the leaf's area, pixels of lightness 56-75 against
the leaf's 24 and the bed's 87, a median 2 px outside a half-way lightness cut.

The rule that settles them unmixes each such pixel along the line from the bed's colour to the
colour of the leaf just inside: with ``p`` the pixel's Lab, ``q`` the bed's and ``r`` the mean
Lab of the tissue at least ``R`` px inside the outline within about ``3R`` px of it (on blocks
of ``R`` px: the pixel's block and three each way), the pixel's
leaf coverage is

    c = (p - q) . (r - q) / |r - q|^2

and the pixel stays leaf when ``c >= 1/2`` — as a pixel half covered by leaf would be, the
edge an ImageJ grey-level threshold or a careful hand trace puts mid-way. Only pixels within
``R`` px of the outside whose darkening is at or under the weak cut are looked at: a pixel
dark enough is leaf by lightness, whatever its colour, and a pale margin wider than the band
keeps its colour as its own ``r``. Tissue on the image border is kept: that the border cuts
the leaf there is what the "cut by the image border" warning reads. Pixels with little tissue
that deep near them (under :data:`WIDE_SHARE` of the window: a thin petiole, a fine tooth, a
fold) are left as they are, and so is a leaf told from the bed more by its colour than by
its lightness (its chroma outline is the better edge there). The step only removes pixels;
it never adds a shadow. Names with a leading underscore are for the other modules of
:mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.background import BackgroundModel
from leafstudio.digitize.segment.foreground import _Planes, _Thresholds

__all__ = ["HALF_COVERAGE", "WIDE_SHARE", "WINDOW_BLOCKS", "_bleed_reach", "_drop_colour_bleed"]

#: A pixel of the outline stays leaf when at least this share of it unmixes as leaf.
HALF_COVERAGE: Final[float] = 0.5
#: Only pixels whose window holds at least this share of deep tissue are unmixed.
WIDE_SHARE: Final[float] = 0.2
#: The window round a pixel reaches this many blocks of R x R px each way from its own.
WINDOW_BLOCKS: Final[int] = 3


def _bleed_reach(blur_sigma_px: float) -> int:
    """How far (px) colour bleeds past an edge: JPEG's chroma block and the planes' blur."""
    return 2 + int(np.ceil(2.0 * blur_sigma_px))


def _drop_colour_bleed(
    crop: NDArray[np.bool_],
    planes: _Planes,
    bed: BackgroundModel,
    cuts: _Thresholds,
    reach: int,
    cut_by: tuple[bool, bool, bool, bool] = (False, False, False, False),
) -> NDArray[np.bool_]:
    """``crop`` less its outline pixels that unmix as less than half leaf (module notes).

    Parameters
    ----------
    crop : ndarray of bool, shape (h, w)
        A component's tissue, inside its box (a margin of non-leaf around it is not needed).
    planes : _Planes
        The planes of the same box.
    bed : BackgroundModel
        The bed's colour.
    cuts : _Thresholds
        The leaf rule's cuts (the weak darkness cut says which pixels are leaf by lightness).
    reach : int
        ``R``, the band's depth in px (:func:`_bleed_reach`).
    cut_by : tuple of bool
        Whether the box's top, bottom, left and right sides lie on the image border: the
        tissue goes on past them, so they are not outline.

    Returns
    -------
    ndarray of bool
        ``crop`` itself when nothing is dropped, else a new mask.
    """
    height, width = crop.shape
    pad = reach + 1
    tissue = cv2.copyMakeBorder(
        crop.view(np.uint8), pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=0
    )
    top_cut, bottom_cut, left_cut, right_cut = cut_by
    # Past a side on the image border the tissue goes on as it reaches it (corners too).
    if top_cut:
        tissue[:pad] = tissue[pad]
    if bottom_cut:
        tissue[-pad:] = tissue[-pad - 1]
    if left_cut:
        tissue[:, :pad] = tissue[:, pad : pad + 1]
    if right_cut:
        tissue[:, -pad:] = tissue[:, -pad - 1 : -pad]
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    deep = np.asarray(cv2.erode(tissue, disc), dtype=np.uint8)[pad:-pad, pad:-pad]
    # The band: tissue within R px of the outside (sparse), and of it the pixels leaf by
    # chroma alone (darkening at or under the weak cut, compared as the leaf rule does).
    found = cv2.findNonZero(cv2.subtract(crop.view(np.uint8), deep))  # SIMD, unlike nonzero
    if found is None:
        return crop
    cols, rows = (np.asarray(found, dtype=np.intp).reshape(-1, 2)).T
    chroma_only = planes.dark[rows, cols] <= np.uint8(np.clip(np.floor(cuts.dark_weak), 0, 255))
    # Tissue on the image border stays: where the border cuts a leaf is what says it is cut.
    for side, on_side in zip(
        cut_by, (rows == 0, rows == height - 1, cols == 0, cols == width - 1), strict=True
    ):
        if side:
            chroma_only &= ~on_side
    rows, cols = rows[chroma_only], cols[chroma_only]
    if rows.size == 0:
        return crop
    # The deep tissue's mean Lab near each candidate: on blocks of R x R px, the sums over
    # the candidate's block and WINDOW_BLOCKS each way (7R x 7R px). Block means
    # of 8-bit planes, rounded to the unit: the window's mean is good to a fraction of one.
    lab = planes.lab
    k = reach
    grow_h, grow_w = -height % k, -width % k
    masked = cv2.bitwise_and(lab, lab, mask=deep)
    blocks_w, blocks_h = (width + grow_w) // k, (height + grow_h) // k
    pad_edge = cv2.BORDER_CONSTANT
    masked = cv2.copyMakeBorder(masked, 0, grow_h, 0, grow_w, pad_edge, value=(0, 0, 0))
    share = cv2.copyMakeBorder(deep * np.uint8(255), 0, grow_h, 0, grow_w, pad_edge, value=0)
    window = (2 * WINDOW_BLOCKS + 1, 2 * WINDOW_BLOCKS + 1)

    def summed(plane: NDArray[Any]) -> NDArray[np.float32]:
        means = cv2.resize(plane, (blocks_w, blocks_h), interpolation=cv2.INTER_AREA)
        out = cv2.boxFilter(
            means.astype(np.float32), -1, window, normalize=False, borderType=pad_edge
        )
        return np.asarray(out, dtype=np.float32)

    by, bx = rows // k, cols // k
    n = summed(share)[by, bx].astype(np.float64) / 255.0  # in blocks' worth of deep tissue
    # On a straight edge of a broad blade the deep tissue fills a quarter to a half of the
    # window; a petiole, a tooth or a fold narrower than 2R + 1 px has little or none, and
    # its pixels (blended by the blur, or its own paler colour) are left as they are.
    near = n >= WIDE_SHARE * window[0] * window[1]
    if not near.any():
        return crop
    rows, cols, by, bx, n = rows[near], cols[near], by[near], bx[near], n[near]
    leaf8 = summed(masked)[by, bx].astype(np.float64) / n[:, np.newaxis]
    pixel8 = lab[rows, cols].astype(np.float64)
    scale = np.array([100.0 / 255.0, 1.0, 1.0])
    offset = np.array([0.0, 128.0, 128.0])
    q = np.asarray(bed.lab, dtype=np.float64)
    r = leaf8 * scale - offset - q
    p = pixel8 * scale - offset - q
    spread = np.einsum("ij,ij->i", r, r)
    coverage = np.einsum("ij,ij->i", p, r) / np.maximum(spread, 1e-9)
    # Only where the leaf differs from the bed more in lightness than in colour is the sharp
    # lightness edge the better one; on a leaf told from the bed mainly by its colour, the
    # chroma cut's outline stands.
    by_lightness = np.abs(r[:, 0]) >= np.hypot(r[:, 1], r[:, 2])
    drop = (coverage < HALF_COVERAGE) & (spread > 1.0) & by_lightness
    if not drop.any():
        return crop
    out = crop.copy()
    out[rows[drop], cols[drop]] = False
    return out
