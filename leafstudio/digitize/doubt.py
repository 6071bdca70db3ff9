"""Doubt: signs that a found leaf may not be one whole leaf, measured from its region.

The digitiser is right or says that it is unsure. These checks look at a segmented region
(:class:`~leafstudio.digitize.segment.LeafRegion`) for the ways a confident result has been
seen to be wrong, and name each as a :class:`~leafstudio.model.LeafWarning`:

``touches_border``
    Tissue lies on the image's outermost rows or columns for at least
    :data:`BORDER_CONTACT_MIN_PX` pixels: the leaf runs off the picture and may be cut.
``merged``
    The region is two or more bodies, each at least :data:`MERGE_PART_MIN` of its area,
    joined by necks much narrower than they are: how touching leaves (or a leaf and a
    touching object) look. A lobe of one leaf joins the blade along a neck about as wide as
    itself. See :func:`merged_parts`.
``thin_lines``
    The region's widest point is under :data:`STROKE_MAX_RADIUS` of its size and it fills
    under :data:`STROKE_MAX_SOLIDITY` of its convex hull: strokes (a drawn frame, crossing
    lines), not a blade. A narrow linear leaf is thin but fills its hull.
``regular_pattern``
    Its outlines (outer and holes) have at least :data:`PATTERN_MIN_RIGHT_ANGLES` right-angle
    corners between long straight edges: a grid, a chart or a checkerboard. A leaf's outline has a
    few at most (deep lobes, straight cuts).

docs/digitize.md lists the thresholds' effect on real and synthetic scans.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment import LeafRegion
from leafstudio.model import LeafWarning

__all__ = [
    "BORDER_CONTACT_MIN_PX",
    "MERGE_OPENING_FRACTION",
    "MERGE_PART_MIN",
    "NECK_MAX_RATIO",
    "NECK_MIN_DEPTH",
    "PATTERN_MIN_RIGHT_ANGLES",
    "STROKE_MAX_RADIUS",
    "STROKE_MAX_SOLIDITY",
    "border_contact_px",
    "merged_parts",
    "narrowest_neck",
    "opened_parts",
    "region_warnings",
    "right_angle_corners",
    "stroke_measures",
]

#: Tissue pixels on the image's outer ring that make a leaf "touch the border".
BORDER_CONTACT_MIN_PX = 3
#: The opening disc's radius, as a fraction of the region's largest inscribed radius.
MERGE_OPENING_FRACTION = 0.25
#: Smallest share of the region's area that counts as a part of its own after the opening.
MERGE_PART_MIN = 0.15
#: Notches of the outline deeper than this fraction of sqrt(area) are where a neck may be.
NECK_MIN_DEPTH = 0.05
#: A neck shorter than this times sqrt(the smaller part's area) joins two bodies.
NECK_MAX_RATIO = 0.45
#: The deepest notches tried in pairs.
_MAX_NOTCHES = 12
#: Largest inscribed radius / sqrt(area) under which a region may be strokes.
STROKE_MAX_RADIUS = 0.08
#: Area / convex hull area under which a thin region is strokes.
STROKE_MAX_SOLIDITY = 0.2
#: Right-angle corners between long straight edges that make a region a made pattern.
PATTERN_MIN_RIGHT_ANGLES = 12
#: The merge and stroke checks look at the region reduced to at most this many pixels a side.
_CHECK_SIDE_PX = 600
#: Edges of the corner check: at least this fraction of sqrt(area) long, fitted within
#: this fraction of sqrt(area) (but at least 1 px).
_EDGE_MIN_FRACTION = 0.05
_EDGE_FIT_FRACTION = 0.01
#: |cos| of the angle between two edges under which their corner is a right angle (+-10 deg).
_RIGHT_ANGLE_COS = 0.17


def region_warnings(region: LeafRegion) -> tuple[LeafWarning, ...]:
    """The warnings of one segmented region, in the order of the module's list.

    Parameters
    ----------
    region : LeafRegion
        A region from :func:`~leafstudio.digitize.segment.segment_leaves`, in the pixels of
        the image it was found in.

    Returns
    -------
    tuple of LeafWarning
        Empty when nothing about the region is doubtful.
    """
    warnings: list[LeafWarning] = []
    contact = border_contact_px(region)
    if contact >= BORDER_CONTACT_MIN_PX:
        warnings.append(LeafWarning.of("touches_border", f"{contact} px of its edge on it"))
    parts = merged_parts(region)
    if len(parts) >= 2:
        shares = ", ".join(f"{100 * p:.0f} %" for p in parts)
        warnings.append(
            LeafWarning.of("merged", f"{len(parts)} parts joined by narrow necks: {shares}")
        )
    radius, solidity = stroke_measures(region)
    if radius < STROKE_MAX_RADIUS and solidity < STROKE_MAX_SOLIDITY:
        warnings.append(
            LeafWarning.of("thin_lines", f"it fills {100 * solidity:.0f} % of its convex hull")
        )
    corners = right_angle_corners(region)
    if corners >= PATTERN_MIN_RIGHT_ANGLES:
        warnings.append(LeafWarning.of("regular_pattern", f"{corners} right-angle corners"))
    return tuple(warnings)


def border_contact_px(region: LeafRegion) -> int:
    """How many tissue pixels lie on the outermost rows and columns of the image."""
    rows, cols = region.image_shape
    r0, c0, r1, c1 = region.bbox
    mask = region.crop_mask
    contact = 0
    if r0 == 0:
        contact += int(np.count_nonzero(mask[0]))
    if r1 == rows:
        contact += int(np.count_nonzero(mask[-1]))
    if c0 == 0:
        contact += int(np.count_nonzero(mask[:, 0]))
    if c1 == cols:
        contact += int(np.count_nonzero(mask[:, -1]))
    return contact


def merged_parts(region: LeafRegion) -> list[float]:
    """The shares of the region's area that look like bodies of their own, largest first.

    Two tests, either of which finds touching bodies: an opening (touching at a point or
    a short stretch, :func:`opened_parts`) and a short cut between two deep notches of the
    outline (touching along a stretch, :func:`narrowest_neck`).

    Returns
    -------
    list of float
        Two or more shares of at least :data:`MERGE_PART_MIN` of the area for a region that
        looks like several bodies; one (or none) for a region that is one.
    """
    parts = opened_parts(region)
    if len(parts) >= 2:
        return parts
    neck = narrowest_neck(region)
    if neck is not None and neck[0] < NECK_MAX_RATIO:
        return [1.0 - neck[1], neck[1]]
    return parts


def narrowest_neck(region: LeafRegion) -> tuple[float, float] | None:
    """The outline's narrowest neck: ``(cut length / sqrt(smaller part's area), its share)``.

    A cut joins the deepest points of two notches of the outline (convexity defects deeper
    than :data:`NECK_MIN_DEPTH` of sqrt(area)), runs inside the leaf and leaves at least
    :data:`MERGE_PART_MIN` of the area on each side. Touching leaves meet in a neck short
    against the parts it joins; a lobe meets its blade along a base about as wide as itself
    (docs/digitize.md gives the measured ratios of both).

    Returns
    -------
    tuple of float, or None
        None when no such cut exists.
    """
    filled = _Outline.of(region).filled
    contours, _ = cv2.findContours(filled, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    contour = max(contours, key=len)
    area = abs(float(cv2.contourArea(contour)))
    if len(contour) < 8 or area <= 0.0:
        return None
    hull = cv2.convexHull(contour, returnPoints=False)
    try:
        defects = cv2.convexityDefects(contour, hull)
    except cv2.error:  # a self-touching contour OpenCV will not take
        return None
    if defects is None:
        return None
    defects = defects.reshape(-1, 4)
    deep = defects[defects[:, 3] / 256.0 >= NECK_MIN_DEPTH * np.sqrt(area)]
    notches = sorted(deep[np.argsort(-deep[:, 3])][:_MAX_NOTCHES, 2].tolist())
    points = contour[:, 0, :].astype(np.float64)
    x, y = points[:, 0], points[:, 1]
    # Cumulative shoelace sums: the area cut off between contour indices i < j in O(1).
    running = np.concatenate([[0.0], np.cumsum(x * np.roll(y, -1) - np.roll(x, -1) * y)])
    along = np.linspace(0.1, 0.9, 17)
    best: tuple[float, float] | None = None
    for a, i in enumerate(notches):
        for j in notches[a + 1 :]:
            part = 0.5 * abs(running[j] - running[i] + x[j] * y[i] - x[i] * y[j])
            smaller = min(part, area - part)
            if smaller < MERGE_PART_MIN * area:
                continue
            p, q = points[i], points[j]
            cols = np.rint(p[0] + along * (q[0] - p[0])).astype(int)
            rows = np.rint(p[1] + along * (q[1] - p[1])).astype(int)
            if filled[rows, cols].mean() < 0.9:  # the cut leaves the leaf
                continue
            ratio = float(np.hypot(*(p - q))) / np.sqrt(smaller)
            if best is None or ratio < best[0]:
                best = (ratio, smaller / area)
    return best


def opened_parts(region: LeafRegion) -> list[float]:
    """The shares of the region's area that an opening splits off as parts of their own.

    The disc's radius is :data:`MERGE_OPENING_FRACTION` of the region's largest inscribed
    radius.

    Returns
    -------
    list of float
        Largest first, only the parts of at least :data:`MERGE_PART_MIN` of the area.
    """
    outline = _Outline.of(region)
    if outline.area == 0:
        return []
    radius = MERGE_OPENING_FRACTION * float(outline.inside.max())
    if radius < 1.0:
        return [1.0]
    # The opening by a disc of `radius`: the pixels within `radius` of the eroded core.
    core = outline.inside > radius
    if not core.any():
        return []
    reach = cv2.distanceTransform((~core).view(np.uint8), cv2.DIST_L2, 5)
    opened = np.asarray((reach <= radius) & (outline.filled > 0), dtype=np.uint8)
    count, _labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    area = outline.area
    shares = sorted((float(a) / area for a in stats[1:count, cv2.CC_STAT_AREA]), reverse=True)
    return [s for s in shares if s >= MERGE_PART_MIN]


def stroke_measures(region: LeafRegion) -> tuple[float, float]:
    """``(largest inscribed radius / sqrt(area), area / convex hull area)`` of the outline."""
    outline = _Outline.of(region)
    if outline.area == 0:
        return 0.0, 0.0
    radius = float(outline.inside.max()) / np.sqrt(outline.area)
    contours, _ = cv2.findContours(outline.filled, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    hull = cv2.convexHull(np.concatenate(contours))
    # The hull joins pixel centres: half a pixel all round is outside it, as in a pixel count.
    hull_area = float(cv2.contourArea(hull)) + 0.5 * float(cv2.arcLength(hull, True)) + 1.0
    return radius, min(1.0, outline.area / hull_area)


def right_angle_corners(region: LeafRegion) -> int:
    """Corners of about 90 degrees between long straight edges, on every outline ring.

    The rings (the outer boundary and each hole's) are fitted with polygons to within
    1 % of the region's size; a corner counts when both its edges are at least 5 % of that
    size long and meet at 80-100 degrees.
    """
    mask = np.pad(region.crop_mask, 1).view(np.uint8)
    size = float(np.sqrt(np.count_nonzero(region.crop_filled)))
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    corners = 0
    for contour in contours:
        if cv2.arcLength(contour, True) < 4 * _EDGE_MIN_FRACTION * size:
            continue
        polygon = cv2.approxPolyDP(contour, max(1.0, _EDGE_FIT_FRACTION * size), True)
        vertices = polygon[:, 0, :].astype(np.float64)
        if len(vertices) < 3:
            continue
        edges = np.roll(vertices, -1, axis=0) - vertices
        lengths = np.linalg.norm(edges, axis=1)
        long_edge = lengths >= _EDGE_MIN_FRACTION * size
        before, after = np.roll(edges, 1, axis=0), edges
        both = long_edge & np.roll(long_edge, 1)
        cosine = np.abs(np.sum(before * after, axis=1)) / np.maximum(
            np.roll(lengths, 1) * lengths, 1e-12
        )
        corners += int(np.count_nonzero(both & (cosine < _RIGHT_ANGLE_COS)))
    return corners


@dataclass(frozen=True)
class _Outline:
    """A region's outline interior reduced for the checks, padded by 1, and its distances."""

    filled: NDArray[np.uint8]  # 0/1, padded by one pixel all round
    inside: NDArray[np.float32]  # distance of each pixel to the nearest outside pixel
    area: float  # pixels of `filled`

    @classmethod
    def of(cls, region: LeafRegion) -> _Outline:
        cached = region._cache.get("doubt_outline")
        if isinstance(cached, _Outline):
            return cached
        filled = np.pad(_reduced(region.crop_filled), 1).view(np.uint8)
        inside = np.asarray(cv2.distanceTransform(filled, cv2.DIST_L2, 5), dtype=np.float32)
        outline = cls(filled, inside, float(cv2.countNonZero(filled)))
        region._cache["doubt_outline"] = outline
        return outline


def _reduced(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """`mask` reduced by area averaging to at most :data:`_CHECK_SIDE_PX` a side."""
    side = max(mask.shape)
    if side <= _CHECK_SIDE_PX:
        return mask
    scale = _CHECK_SIDE_PX / side
    size = (max(1, round(mask.shape[1] * scale)), max(1, round(mask.shape[0] * scale)))
    small = cv2.resize(mask.view(np.uint8) * np.uint8(255), size, interpolation=cv2.INTER_AREA)
    return np.asarray(small >= 128)
