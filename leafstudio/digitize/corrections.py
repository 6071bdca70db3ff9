"""Applying the user's hand corrections (:class:`~leafstudio.model.corrections.Corrections`).

The brush strokes and exclusion regions are hard constraints on which pixels are leaf:
:func:`corrected_region` takes a found region and returns it with the exclusions and "not
leaf" strokes cut out and the "leaf" strokes added, in the order they were painted.
:func:`stroke_polygon` turns a brush drag (a polyline and a radius) into the polygon a
:class:`~leafstudio.model.corrections.Stroke` stores. Coordinates are scan pixels
``(row, col)``; a region found on a reduced working copy (:mod:`~leafstudio.digitize.work`)
is corrected at its own resolution by dividing them by the working factor.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import shapely
import shapely.geometry
from numpy.typing import ArrayLike, NDArray

from leafstudio.digitize.imaging import fill_holes
from leafstudio.digitize.petiole import PetioleSplit
from leafstudio.digitize.segment.regions import LeafRegion, NoLeafFoundError
from leafstudio.digitize.work import to_working_px
from leafstudio.geometry.outline import SimplifiedOutline
from leafstudio.model.corrections import Corrections

__all__ = [
    "corrected_mask",
    "corrected_region",
    "edited_outline",
    "polygon_mask",
    "stroke_polygon",
    "with_blade_outline",
]

#: Fixed-point bits OpenCV's polygon fill is given (sub-pixel vertices, 1/16 px).
_SHIFT = 4


def polygon_mask(
    polygon_px: ArrayLike, shape: tuple[int, int], factor: int = 1
) -> NDArray[np.bool_]:
    """The pixels of an ``(H, W)`` image whose centres lie in a ``(row, col)`` polygon.

    Parameters
    ----------
    polygon_px : array_like, shape (N, 2)
        In scan pixels; pixel ``(r, c)`` has its centre at ``(r, c)``.
    shape : (H, W)
        The image the mask is for, ``factor`` times smaller than the scan each way.
    factor : int, optional
        The image's reduction from the scan.

    Returns
    -------
    ndarray of bool, shape (H, W)
    """
    points = np.asarray(polygon_px, dtype=np.float64)
    # A reduced image's pixel (r, c) covers scan pixels r*f .. r*f + f - 1: its centre is
    # at scan row r*f + (f - 1) / 2.
    scaled = to_working_px(points, factor)
    fixed = np.rint(scaled[:, ::-1] * (1 << _SHIFT)).astype(np.int32)
    out = np.zeros(shape, np.uint8)
    cv2.fillPoly(out, [fixed.reshape(-1, 1, 2)], 1, lineType=cv2.LINE_8, shift=_SHIFT)
    mask: NDArray[np.bool_] = out.view(np.bool_)
    return mask


def corrected_mask(
    mask: NDArray[np.bool_], corrections: Corrections, factor: int = 1
) -> NDArray[np.bool_]:
    """`mask` (``(H, W)`` leaf tissue) with the exclusions and strokes applied, a new array.

    The exclusions first, then the strokes in the order they were painted. (An edited
    outline is the blade's, applied after the petiole is split off: :func:`with_blade_outline`.)
    """
    out = mask.copy()
    for region in corrections.exclusions_px:
        out &= ~polygon_mask(region, out.shape, factor)
    for stroke in corrections.strokes:
        painted = polygon_mask(stroke.polygon_px, out.shape, factor)
        if stroke.kind == "leaf":
            out |= painted
        else:
            out &= ~painted
    return out


def corrected_region(region: LeafRegion, corrections: Corrections, factor: int = 1) -> LeafRegion:
    """`region` with the user's strokes and exclusions applied as hard constraints.

    What is left of the leaf is its largest 8-connected piece together with every piece a
    "leaf" stroke touches (the user said those are leaf); holes enclosed by the result are
    the blade's holes.

    Parameters
    ----------
    region : LeafRegion
        As found by :func:`~leafstudio.digitize.segment.segment_leaves`, in the pixels of an
        image `factor` times smaller than the scan.
    corrections : Corrections
    factor : int, optional

    Returns
    -------
    LeafRegion
        `region` itself when the corrections do not change the mask.

    Raises
    ------
    NoLeafFoundError
        When the corrections leave no leaf pixel.
    """
    if not corrections.changes_mask:
        return region
    mask = corrected_mask(region.mask, corrections, factor)
    shape = mask
    if region.crop_rim is not None:  # the leaf's shape (tissue and rim), corrected alike
        structure = np.zeros(region.image_shape, dtype=bool)
        structure[region.slices] = region.crop_structure
        shape = corrected_mask(structure, corrections, factor) | mask
    added = np.zeros_like(mask)
    for stroke in corrections.strokes:
        if stroke.kind == "leaf":
            added |= polygon_mask(stroke.polygon_px, mask.shape, factor)
    count, found, stats, _ = cv2.connectedComponentsWithStats(shape.view(np.uint8), connectivity=8)
    labels = np.asarray(found, dtype=np.int32)
    if count < 2 or not mask.any():
        raise NoLeafFoundError("the corrections leave no leaf pixel")
    keep = np.zeros(count, bool)
    keep[1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))] = True
    keep[np.unique(labels[added & shape])] = True
    keep[0] = False
    kept = keep[labels]
    tissue = kept & mask
    rows, cols = np.nonzero(kept)
    bbox = (int(rows.min()), int(cols.min()), int(rows.max()) + 1, int(cols.max()) + 1)
    box = (slice(bbox[0], bbox[2]), slice(bbox[1], bbox[3]))
    crop = np.ascontiguousarray(tissue[box])
    rim = np.ascontiguousarray(kept[box] & ~crop)
    return LeafRegion(
        crop_mask=crop,
        crop_filled=fill_holes(crop),
        bbox=bbox,
        image_shape=region.image_shape,
        area_px=int(np.count_nonzero(crop)),
        label=region.label,
        crop_rim=rim if rim.any() else None,
    )


def stroke_polygon(points_px: ArrayLike, radius_px: float) -> NDArray[np.float64]:
    """The area a round brush of `radius_px` paints along a ``(row, col)`` polyline.

    Parameters
    ----------
    points_px : array_like, shape (N, 2), N >= 1
        The brush centre's path in scan pixels.
    radius_px : float
        The brush radius, > 0.

    Returns
    -------
    ndarray, shape (M, 2)
        The painted area's outer outline (no repeated closing point), ``(row, col)``.
    """
    points = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    if points.shape[0] == 0 or not np.all(np.isfinite(points)):
        raise ValueError("points_px: needs at least one finite (row, col) point")
    if not np.isfinite(radius_px) or radius_px <= 0:
        raise ValueError(f"radius_px: must be positive, got {radius_px!r}")
    path = shapely.Point(points[0]) if len(points) == 1 else shapely.LineString(points)
    area = path.buffer(float(radius_px), quad_segs=8)
    ring = np.asarray(area.exterior.coords, dtype=np.float64)[:-1]
    return ring


def edited_outline(
    outline: SimplifiedOutline, outline_scan: ArrayLike, factor: int, origin_px: tuple[int, int]
) -> SimplifiedOutline:
    """`outline` with its exterior replaced by the user's edited one (scan pixels).

    The holes of `outline` that lie inside the new exterior are kept; the ring is oriented
    counter-clockwise like the digitizer's.

    Parameters
    ----------
    outline : SimplifiedOutline
        The digitizer's, in the pixels of the working copy's box at `origin_px`.
    outline_scan : array_like, shape (M, 2)
        The edited exterior, ``(row, col)`` scan pixels, no repeated closing point.
    factor : int
        The working copy's reduction from the scan.
    origin_px : (row, col)
        The box's first pixel in the working copy.

    Raises
    ------
    ValueError
        When the edited outline crosses itself or encloses no area.
    """
    points = np.asarray(outline_scan, dtype=np.float64)
    local = to_working_px(points, factor) - np.asarray(origin_px, dtype=np.float64)
    exterior = shapely.Polygon(local)
    if not exterior.is_valid or exterior.area <= 0:
        raise ValueError("the edited outline crosses itself or encloses no area")
    holes = [ring for ring in outline.holes_px if exterior.contains(shapely.Polygon(ring))]
    polygon = shapely.geometry.polygon.orient(shapely.Polygon(local, holes), 1.0)
    return dataclasses.replace(
        outline,
        polygon=polygon,
        exterior_px=np.asarray(polygon.exterior.coords, dtype=np.float64)[:-1],
        holes_px=tuple(
            np.asarray(ring.coords, dtype=np.float64)[:-1] for ring in polygon.interiors
        ),
    )


def with_blade_outline(
    split: PetioleSplit, outline_scan: ArrayLike, factor: int, origin_px: tuple[int, int]
) -> PetioleSplit:
    """`split` whose blade is what the user's edited outline encloses (less its holes).

    The petiole stays the digitizer's (less what the outline now takes in), so editing the
    blade's outline never loses the petiole.

    Parameters
    ----------
    split : PetioleSplit
        In the pixels of the working copy's box at `origin_px`.
    outline_scan : array_like, shape (M, 2)
        The edited outer outline of the blade, ``(row, col)`` scan pixels.
    factor : int
        The working copy's reduction from the scan.
    origin_px : (row, col)
        The box's first pixel in the working copy.
    """
    points = np.asarray(outline_scan, dtype=np.float64) - factor * np.asarray(origin_px)
    inside = polygon_mask(points, split.blade_mask.shape, factor)
    holes = fill_holes(split.blade_mask) & ~split.blade_mask
    blade = inside & ~holes
    if not blade.any():
        raise ValueError("the edited outline encloses no leaf pixel")
    return dataclasses.replace(split, blade_mask=blade, petiole_mask=split.petiole_mask & ~inside)
