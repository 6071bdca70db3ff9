"""Separate leaves from the scanner bed (or cloth, card, paper) they lie on.

The model, in the order the code applies it:

1. **Bed colour** (:func:`estimate_background`). Candidates are the colour modes of the
   image's border band, plus any light neutral mode of the whole image (a sheet of paper or a
   board that does not reach the border); the bed is the candidate that covers most of the
   image. Modes come from a coarse 3-D histogram in CIE Lab on a copy reduced to
   :data:`BED_ESTIMATE_SIDE_PX` pixels (made from the coarse copy of step 3 on a large scan, and
   sampled on a regular grid down to about 120 000 pixels), refined by the median of every
   sampled pixel near the peak. One colour, ``(L_bg, a_bg, b_bg)``, and its
   noise. When that colour holds almost none of the border band (a field photograph of a
   board on soil), the bed is a **board** (:mod:`.board`): the largest patch of its colour,
   as a convex hull. The leaf search is then kept to the board's interior, the darkness cut
   is Otsu's between board and leaves, and strokes (a drawn frame) are not leaves.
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
   **Foreign parts** (with ``drop_distractors``, :mod:`.foreign`): a thick part of a
   component nearer the bed's colour (or grey) than the body's, on its outline, shaped as a
   straight strip or lying against the image border — tape or a page edge touching a leaf —
   is cut off it.
   **The rim** (:mod:`.rim`). Round a leaf darker than the bed, the pixels that are leaf by
   chroma alone within a few px of the outline are unmixed along the line from the bed's
   colour to the leaf's colour just inside; those under half leaf (colour bleed: JPEG's
   half-resolution colour, the scanner's colour fringes, light through a thin margin) are
   the region's ``crop_rim``, not tissue. The leaf's shape — its petiole, junction and axis —
   is still read from the leaf rule's pixels (``crop_structure``); its area, outline and
   texture are the tissue's.
6. **Distractors** (``drop_distractors``). Components that look manufactured rather than
   grown are dropped: near-perfect rectangles and straight strips (rulers, tape, paint-chip
   strips, colour-card patches, reference squares, labels), neutral stuff hugging the image
   border (a black surround, a lid edge), neutral discs (coins, washers) and colour charts
   (saturated patches of nearly every hue).

Known limits (the tests name the real scans each comes from): leaves that touch or overlap
come out as one region; a distractor that touches a leaf is merged with it unless it is
a strip or border block of a bed-like or grey colour (a leaf-coloured paint chip touching a
leaf stays merged); a near-black leaf is lost if the bed itself is black; white or grey parts of a
leaf (variegation) are indistinguishable from paper; a coloured, non-rectangular distractor
(a pen) is kept, and a leaf piece cut to a near-rectangle would be dropped (the distractor
rules are shape heuristics); a deep cast shadow in a photograph is only partly removed, and
one of a *dark neutral* leaf not at all; a field photograph whose bed colour reaches the
image border (a board filling the picture, with vegetation in its corners) keeps that
vegetation.

**Silhouettes.** An image of exactly two colours (a binary or palette mask, such as the
PetioleBorder silhouettes) has no bed colour to model: the level that does not hold most of
the image's border is leaf, and only the geometric steps apply (edge strips, dust, pin-holes
filled, the shape rules of step 6).

Pixels are classified on OpenCV's 8-bit Lab through lookup tables (one for L, one for the
a-b plane): a 15-megapixel scan segments in about 0.2 s on two cores.
"""

from __future__ import annotations

from leafstudio.digitize.segment.background import (
    BackgroundModel,
    estimate_background,
)
from leafstudio.digitize.segment.background import (
    _estimate_background as _estimate_background,
)
from leafstudio.digitize.segment.cleanup import PINHOLE_FRACTION
from leafstudio.digitize.segment.coarse import CoarseLook, coarse_look
from leafstudio.digitize.segment.coarse import _classify as _classify
from leafstudio.digitize.segment.foreground import (
    MIN_CHROMA_THRESHOLD,
    SHADOW_FRACTION,
    foreground_score,
)
from leafstudio.digitize.segment.foreground import _edge_reach as _edge_reach
from leafstudio.digitize.segment.foreground import _leaf_rule as _leaf_rule
from leafstudio.digitize.segment.foreground import _Planes as _Planes
from leafstudio.digitize.segment.foreground import _thresholds as _thresholds
from leafstudio.digitize.segment.images import BED_ESTIMATE_SIDE_PX, coarse_factor
from leafstudio.digitize.segment.images import _coarse as _coarse
from leafstudio.digitize.segment.images import _reduced as _reduced
from leafstudio.digitize.segment.pipeline import pick_leaf, segment_leaves
from leafstudio.digitize.segment.regions import LeafRegion, NoLeafFoundError, pick_region
from leafstudio.digitize.segment.silhouette import is_two_level

__all__ = [
    "BED_ESTIMATE_SIDE_PX",
    "MIN_CHROMA_THRESHOLD",
    "PINHOLE_FRACTION",
    "SHADOW_FRACTION",
    "BackgroundModel",
    "CoarseLook",
    "LeafRegion",
    "NoLeafFoundError",
    "coarse_factor",
    "coarse_look",
    "estimate_background",
    "foreground_score",
    "is_two_level",
    "pick_leaf",
    "pick_region",
    "segment_leaves",
]
