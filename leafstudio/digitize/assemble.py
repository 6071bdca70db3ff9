"""The leaf model of one leaf, put together from the parts the digitizer's stages found.

:func:`~leafstudio.digitize.build.build_leaf` schedules the stages (on two threads); this
module only assembles what they give, with no threads, pools or I/O: the petiole/blade split
(:mod:`.petiole`), the leaf's outer contour and areas (:func:`leaf_outline`), the simplified
outline polygon (:func:`~leafstudio.geometry.outline.simplify_outline`) and its triangulation
(:func:`~leafstudio.geometry.mesh.triangulate_lamina`), the texture (:mod:`.texture`) and the
scale (:mod:`.scale`). All the parts but the texture are in the pixels of a box of the
working copy (:mod:`.work`: the scan reduced by ``factor``) whose first pixel is the working
copy's ``origin_px``; :func:`assemble_model` maps them into the scan's own pixels
(:func:`~leafstudio.digitize.work.to_scan_px`) and the leaf frame, measures the leaf and
draws its landmarks.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.petiole import PetioleSplit
from leafstudio.digitize.scale import ScaleEstimate
from leafstudio.digitize.segment import NoLeafFoundError
from leafstudio.digitize.texture import TextureParts, background_warnings, texture_coordinates
from leafstudio.digitize.work import to_scan_px
from leafstudio.geometry.outline import SimplifiedOutline
from leafstudio.model import (
    WARNING_CODES,
    LaminaMesh,
    Landmarks,
    LeafFrame,
    LeafModel,
    LeafWarning,
    Measurements,
    Petiole,
    ScaleInfo,
    SourceScan,
    nominal_px_per_cm,
)
from leafstudio.motion import MotionParams

__all__ = ["LeafOutline", "assemble_model", "geometric_px_per_cm", "leaf_outline"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LeafOutline:
    """The outer boundary and the areas of a leaf's tissue (blade and petiole), in pixels.

    Attributes
    ----------
    contour_px : ndarray, shape (N, 2)
        The longest outer contour, ``(row, col)`` pixel centres.
    tissue_area_px : float
        The tissue's pixel count.
    filled_area_px : float
        The pixel count inside all the outer contours (holes filled).
    """

    contour_px: FloatArray
    tissue_area_px: float
    filled_area_px: float


def leaf_outline(leaf: NDArray[np.bool_]) -> LeafOutline:
    """The :class:`LeafOutline` of a tissue mask, from one tracing of its outer contours.

    Raises
    ------
    NoLeafFoundError
        The mask is empty.
    """
    contours, _ = cv2.findContours(leaf.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoLeafFoundError("the leaf mask is empty")
    filled = np.zeros(leaf.shape, dtype=np.uint8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    longest = max(contours, key=len)
    return LeafOutline(
        contour_px=longest[:, 0, ::-1].astype(np.float64),
        tissue_area_px=float(np.count_nonzero(leaf)),
        filled_area_px=float(cv2.countNonZero(filled)),
    )


def geometric_px_per_cm(scale: ScaleEstimate, split: PetioleSplit, factor: int = 1) -> float:
    """The scan's px/cm, or a nominal one from the blade's length when it is unknown.

    ``split`` is in working pixels (the scan reduced by ``factor``); the result is in the
    scan's.
    """
    return scale.px_per_cm or nominal_px_per_cm(max(split.blade_length_px * factor, 1.0))


def assemble_model(
    *,
    split: PetioleSplit,
    outline: SimplifiedOutline,
    vertices_px: FloatArray,
    triangles: NDArray[np.int32],
    leaf: LeafOutline,
    texture: TextureParts,
    texture_rgba: NDArray[np.uint8],
    scale: ScaleEstimate,
    source: SourceScan,
    factor: int = 1,
    origin_px: tuple[int, int] = (0, 0),
    warnings: tuple[LeafWarning, ...] = (),
    motion: MotionParams | None = None,
) -> LeafModel:
    """The leaf model of one leaf's parts, with its measurements, landmarks and frame.

    Parameters
    ----------
    split : PetioleSplit
        The leaf's petiole and blade (:func:`~leafstudio.digitize.petiole.split_petiole`).
    outline : SimplifiedOutline
        The blade's outline polygon.
    vertices_px, triangles : ndarray
        The triangulation of ``outline.polygon``: ``(V, 2)`` points and ``(T, 3)`` indices.
    leaf : LeafOutline
        The outline and areas of the split's blade and petiole together.
    texture : TextureParts
        The texture's parts (:func:`~leafstudio.digitize.texture.texture_parts`), cut from
        the scan at its own resolution: ``texture.origin`` in the scan's pixels, counted from
        the box's first pixel (``factor * origin_px``).
    texture_rgba : ndarray of uint8, shape (h, w, 4)
        ``texture.rgba()``.
    scale : ScaleEstimate
        The scan's scale; an unknown one gives the blade a nominal length
        (:func:`geometric_px_per_cm`) and the measurements in pixels.
    source : SourceScan
        The scan's identity.
    factor : int, optional
        The working copy's reduction: every point, length and area above but the texture's
        is in working pixels, each ``factor`` x ``factor`` scan pixels.
    origin_px : (int, int), optional
        The working copy's ``(row, col)`` of the box's first pixel, the origin of the parts'
        points.
    warnings : tuple of LeafWarning, optional
        Why the leaf found may be wrong (:func:`~leafstudio.digitize.doubt.region_warnings`);
        the split's ``axis_uncertain`` doubt, if any, is added after them, and the
        texture's ``background_in_texture``
        (:func:`~leafstudio.digitize.texture.background_warnings`) last.
    motion : MotionParams, optional
        Stored with the model (default: a gentle breeze).

    Returns
    -------
    LeafModel
        In the scan's pixels and the leaf frame that :func:`geometric_px_per_cm` and the
        split's base and axis define.
    """
    offset = np.array(origin_px, dtype=np.float64)

    def scan_px(points: FloatArray) -> FloatArray:
        """Points of the box (working pixels) in the scan's pixels."""
        return to_scan_px(points + offset, factor)

    def scan_point(point: tuple[float, float]) -> tuple[float, float]:
        row, col = scan_px(np.asarray([point], dtype=np.float64))[0]
        return (float(row), float(col))

    px_per_cm = geometric_px_per_cm(scale, split, factor)
    frame = LeafFrame(scan_point(split.base_px), split.axis_px, px_per_cm)
    texture_origin = (
        texture.origin[0] + factor * origin_px[0],
        texture.origin[1] + factor * origin_px[1],
    )
    vertices = scan_px(vertices_px)
    mesh = LaminaMesh(
        frame.to_leaf_cm(vertices),
        texture_coordinates(vertices, texture_origin, texture_rgba.shape),
        triangles,
    )
    landmarks = Landmarks(
        contour_px=scan_px(leaf.contour_px),
        polygon_px=scan_px(outline.exterior_px),
        petiole_centreline_px=scan_px(split.centreline_px)
        if split.centreline_px.size
        else split.centreline_px,
        junction_px=scan_point(split.junction_px),
        base_px=frame.base_px,
        tip_px=scan_point(split.tip_px),
        midrib_px=scan_px(split.midrib_px),
        polygon_holes_px=tuple(scan_px(h) for h in outline.holes_px),
    )
    return LeafModel(
        outline_cm=frame.to_leaf_cm(scan_px(outline.exterior_px)),
        mesh=mesh,
        petiole=_petiole(split, frame, scan_px, factor),
        texture_rgba=texture_rgba,
        measurements=_measurements(split, leaf, scale, factor),
        scale=_scale_info(scale, px_per_cm),
        source=source,
        landmarks=landmarks,
        frame=frame,
        motion=MotionParams() if motion is None else motion,
        texture_origin_px=texture_origin,
        warnings=_in_order(
            warnings + _axis_warnings(split) + background_warnings(texture) + _no_scale(scale)
        ),
    )


def _no_scale(scale: ScaleEstimate) -> tuple[LeafWarning, ...]:
    """``no_scale`` when nothing gave the scan a scale (its measurements are in pixels)."""
    if scale.px_per_cm is not None:
        return ()
    return (LeafWarning.of("no_scale", scale.note) if scale.note else LeafWarning.of("no_scale"),)


def _in_order(warnings: tuple[LeafWarning, ...]) -> tuple[LeafWarning, ...]:
    """One warning of each code, the first given, in the order of :data:`WARNING_CODES`."""
    first: dict[str, LeafWarning] = {}
    for warning in warnings:
        first.setdefault(warning.code, warning)
    rank = {code: i for i, code in enumerate(WARNING_CODES)}
    return tuple(sorted(first.values(), key=lambda w: rank.get(w.code, len(rank))))


def _axis_warnings(split: PetioleSplit) -> tuple[LeafWarning, ...]:
    """``axis_uncertain`` when the split doubts its tip-base axis, else nothing."""
    if split.axis_doubt is None:
        return ()
    return (LeafWarning.of("axis_uncertain", split.axis_doubt),)


def _measurements(
    split: PetioleSplit, leaf: LeafOutline, scale: ScaleEstimate, factor: int
) -> Measurements:
    """The leaf's measurements, in cm when the scale is known (else scan pixels)."""
    area = float(factor * factor)
    return Measurements.from_px(
        blade_length_px=split.blade_length_px * factor,
        blade_width_px=split.blade_width_px * factor,
        tissue_area_px=leaf.tissue_area_px * area,
        filled_area_px=leaf.filled_area_px * area,
        perimeter_px=_perimeter_px(leaf.contour_px) * factor,
        petiole_length_px=split.length_px * factor,
        px_per_cm=scale.px_per_cm,
    )


def _scale_info(estimate: ScaleEstimate, nominal_px_per_cm: float) -> ScaleInfo:
    """The model's scale record of a scale estimate (unknown -> nominal geometry)."""
    if estimate.px_per_cm is None:
        unknown = ScaleInfo.unknown(nominal_px_per_cm)
        return ScaleInfo(None, "none", f"{estimate.note} {unknown.note}".strip())
    return ScaleInfo(estimate.px_per_cm, estimate.source, estimate.note)


def _petiole(
    split: PetioleSplit,
    frame: LeafFrame,
    scan_px: Callable[[FloatArray], FloatArray],
    factor: int,
) -> Petiole:
    """The petiole's tube in the leaf frame (its widths from the split's working pixels)."""
    if not split.present:
        return Petiole.absent()
    line = frame.to_leaf_cm(scan_px(split.centreline_px))
    s = frame.px_per_cm / factor  # working px per cm
    return Petiole(
        True,
        float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum()),
        split.base_width_px / 2 / s,
        split.top_width_px / 2 / s,
        line,
        stacks=min(64, max(8, round(split.length_px / max(split.mean_width_px, 1.0)))),
    )


def _perimeter_px(contour_px: FloatArray) -> float:
    """Perimeter of the outer boundary, from the pixel-centre contour smoothed over 3 points.

    A raw 8-connected pixel contour overstates a smooth edge's length by about 4 %
    (its staircase); a running mean over 3 contour points removes that bias and keeps sharp
    points (a tip, a marginal tooth) better than a wider one. ImageJ's traced perimeter
    follows the staircase with a corner correction and reads 3-8 % more on the same leaf
    (docs/digitize.md).
    """
    n = contour_px.shape[0]
    if n < 3:
        return 0.0
    kernel = np.ones(3) / 3.0
    padded = np.concatenate([contour_px[-1:], contour_px, contour_px[:1]])
    smooth = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(2)], axis=1)
    closed = np.concatenate([smooth, smooth[:1]])
    return float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum())
