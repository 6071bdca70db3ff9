"""Cast shadows cut off the outline of chromatic leaves (package notes, step 5).

Names with a leading underscore are for the other modules of
:mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from leafstudio.digitize.segment.cleanup import _fill_holes
from leafstudio.digitize.segment.foreground import _above, _Thresholds

__all__ = [
    "_drop_shadow_fringe",
]

_CHROMATIC_LEAF: Final[float] = 0.8  # a leaf this chromatic can have its shadow cut off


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
    patch_size = np.bincount(patches.ravel(), minlength=count + 1)
    shadow = touching & has_core & (patch_size >= 0.025 * area)
    shadow[0] = False
    if not shadow.any():  # (no patch left to weigh by its darkness)
        return crop
    # The darkness of the patches still in question only (each patch's median is its own).
    index = np.flatnonzero(shadow)
    tissue_dark = float(np.median(dark[chromatic]))
    patch_dark = np.asarray(ndimage.median(dark, patches, index), dtype=np.float64)
    shadow[index] = patch_dark >= tissue_dark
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
