"""A leaf scan becomes a leaf model: the digitizer's stages put together.

read (:mod:`.read`) -> segment (:mod:`.segment`) -> scale (:mod:`.scale`) -> petiole and blade
(:mod:`.petiole`) -> outline polygon (:mod:`leafstudio.geometry.outline`) -> lamina mesh
(:mod:`leafstudio.geometry.mesh`) -> texture (:mod:`.texture`) -> :class:`~leafstudio.model.
LeafModel`, with measurements and the landmarks drawn over the scan.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.petiole import PetioleSplit, split_component, split_petiole
from leafstudio.digitize.read import Scan, read_scan, read_scan_previewed
from leafstudio.digitize.scale import ScaleEstimate, find_scale
from leafstudio.digitize.segment import (
    LeafRegion,
    NoLeafFoundError,
    coarse_factor,
    coarse_look,
    pick_region,
    segment_leaves,
)
from leafstudio.digitize.texture import leaf_texture, texture_coordinates
from leafstudio.geometry.mesh import triangulate_lamina
from leafstudio.geometry.outline import simplify_outline
from leafstudio.model import (
    LaminaMesh,
    Landmarks,
    LeafFrame,
    LeafModel,
    Measurements,
    Petiole,
    ScaleInfo,
    SourceScan,
    nominal_px_per_cm,
)
from leafstudio.motion import MotionParams

#: ``progress(fraction, stage)``: called as the stages of a build complete.
Progress = Callable[[float, str], None]

ScanInput = str | os.PathLike[str] | NDArray[Any] | Scan


def build_leaf(
    image_or_path: ScanInput,
    *,
    dpi: float | None = None,
    px_per_cm: float | None = None,
    pick: tuple[float, float] | None = None,
    tolerance_mm: float | None = None,
    motion: MotionParams | None = None,
    progress: Progress | None = None,
) -> LeafModel:
    """Build the leaf model of one leaf in a scan (paper section 1, automated).

    Parameters
    ----------
    image_or_path : path, ndarray or Scan
        The scan: a file (PNG, JPEG, TIFF 8/16-bit, BMP, WebP), an RGB array or a read Scan.
    dpi, px_per_cm : float, keyword-only, optional
        A scale the user knows; it wins over graph paper and the file's DPI tag.
    pick : (row, col), keyword-only, optional
        A point on (or near) the wanted leaf in a multi-leaf scan; default: the largest leaf.
    tolerance_mm : float, keyword-only, optional
        Polygon simplification tolerance in mm; default: the fewest vertices that keep
        IoU(polygon, mask) >= 0.99.
    motion : MotionParams, keyword-only, optional
        Motion parameters to store with the model (default: a gentle breeze).
    progress : callable, keyword-only, optional
        ``progress(fraction, stage)`` after each stage.

    Returns
    -------
    LeafModel

    Raises
    ------
    ScanError
        The file is missing, empty, not an image, truncated or too large.
    NoLeafFoundError
        No leaf was found in the image.
    ValueError
        For bad options (a non-positive dpi, ...).

    Notes
    -----
    The scale (:func:`~leafstudio.digitize.scale.find_scale`) is decided, and then the
    texture made, on a second thread while the petiole and the outline are found: OpenCV,
    NumPy and shapely release the GIL, so the two overlap on a two-core machine. Before
    that, a large JPEG is decoded on the second thread while the segmentation's coarse half
    is done on a copy of it decoded at a reduced scale
    (:func:`~leafstudio.digitize.read.read_scan_previewed`).

    Examples
    --------
    >>> from leafstudio.paths import samples_dir
    >>> model = build_leaf(samples_dir() / "cornus_sample_scan.png")
    >>> model.measurements.unit, model.petiole.present
    ('cm', True)
    """
    report = progress or _silent
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, regions = _read_and_segment(image_or_path, pool, report)
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        region = _pick_region(regions, pick)
        report(0.45, "segmented")
        # The scale is only needed once the petiole is found: decide it on a second core
        # (where the texture is made next, see _model_from_region).
        job = pool.submit(_scale_of, scan, regions, px_per_cm, dpi)

        def scale_now() -> ScaleEstimate:
            scale = job.result()
            report(0.55, "scale")
            return scale

        model = _model_from_region(
            scan, region, scale_now, pool, tolerance_mm=tolerance_mm, motion=motion
        )
    report(1.0, "built")
    return model


def build_leaves(
    image_or_path: ScanInput,
    *,
    dpi: float | None = None,
    px_per_cm: float | None = None,
    tolerance_mm: float | None = None,
    progress: Progress | None = None,
) -> list[LeafModel]:
    """Build a model of every leaf in a scan, largest first (see :func:`build_leaf`)."""
    report = progress or _silent
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, regions = _read_and_segment(image_or_path, pool, _silent)
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        scale = find_scale(scan, _union(regions), px_per_cm=px_per_cm, dpi=dpi)
        models = []
        for i, region in enumerate(regions):
            models.append(
                _model_from_region(
                    scan, region, lambda: scale, pool, tolerance_mm=tolerance_mm, motion=None
                )
            )
            report((i + 1) / len(regions), f"leaf {i + 1} of {len(regions)}")
    return models


def _silent(fraction: float, stage: str) -> None:
    del fraction, stage


def _read_and_segment(
    image_or_path: ScanInput, pool: ThreadPoolExecutor, report: Progress
) -> tuple[Scan, list[LeafRegion]]:
    """The scan and its leaves (:func:`segment_leaves`), ``report(0.15, "read")`` between.

    The coarse half of the segmentation of a large JPEG (bed colour, cuts, sure pixels,
    :func:`~leafstudio.digitize.segment.coarse_look`) is done here on a copy decoded at a
    reduced scale while the full picture is decoded in ``pool``
    (:func:`~leafstudio.digitize.read.read_scan_previewed`): the two overlap on two cores.
    """
    if not isinstance(image_or_path, str | os.PathLike):  # a Scan or an array (or a mistake)
        scan = image_or_path if isinstance(image_or_path, Scan) else read_scan(image_or_path)
        report(0.15, "read")
        return scan, segment_leaves(scan.rgb)
    scan, look = read_scan_previewed(image_or_path, coarse_factor, coarse_look, pool)
    report(0.15, "read")
    if look is not None and look.shape != scan.rgb.shape[:2]:  # (cannot happen: the header's)
        look = None
    return scan, segment_leaves(scan.rgb, look=look)


def _scale_of(
    scan: Scan, regions: list[LeafRegion], px_per_cm: float | None, dpi: float | None
) -> ScaleEstimate:
    """:func:`find_scale` of the scan with all its leaves masked (the mask made here too)."""
    return find_scale(scan, _union(regions), px_per_cm=px_per_cm, dpi=dpi)


def _union(regions: list[LeafRegion]) -> NDArray[np.bool_]:
    mask = np.zeros(regions[0].image_shape, dtype=bool)
    for region in regions:
        rows, cols = region.slices
        mask[rows, cols] |= region.crop_mask
    return mask


def _pick_region(regions: list[LeafRegion], pick: tuple[float, float] | None) -> LeafRegion:
    """:func:`pick_region`, after checking that the point lies in the image."""
    if pick is not None:
        row, col = (float(v) for v in pick)
        shape = regions[0].image_shape
        if not (0 <= row < shape[0] and 0 <= col < shape[1]):
            raise ValueError(f"pick: {pick!r} lies outside the {shape[1]}x{shape[0]} image")
    return pick_region(regions, pick)


def scale_info(estimate: ScaleEstimate, nominal_px_per_cm: float) -> ScaleInfo:
    """The model's scale record of a scale estimate (unknown -> nominal geometry)."""
    if estimate.px_per_cm is None:
        unknown = ScaleInfo.unknown(nominal_px_per_cm)
        return ScaleInfo(None, "none", f"{estimate.note} {unknown.note}".strip())
    return ScaleInfo(estimate.px_per_cm, estimate.source, estimate.note)


def model_from_region(
    scan: Scan,
    region: LeafRegion,
    scale: ScaleEstimate,
    *,
    tolerance_mm: float | None = None,
    motion: MotionParams | None = None,
) -> LeafModel:
    """The leaf model of one segmented leaf (the stages after segmentation and scale)."""
    with ThreadPoolExecutor(max_workers=1) as pool:
        return _model_from_region(
            scan, region, lambda: scale, pool, tolerance_mm=tolerance_mm, motion=motion
        )


def _model_from_region(
    scan: Scan,
    region: LeafRegion,
    scale_of: Callable[[], ScaleEstimate],
    pool: ThreadPoolExecutor,
    *,
    tolerance_mm: float | None,
    motion: MotionParams | None,
) -> LeafModel:
    """:func:`model_from_region`, with the scale asked for (``scale_of()``) only when needed.

    The texture is made in ``pool`` meanwhile when the region is one piece (it needs only
    the leaf's tissue, which is then all of the region).
    """
    # Work on the leaf's neighbourhood, not the whole page.
    pad = 8
    rows, cols = region.image_shape
    r0, c0, r1, c1 = region.bbox
    r0, c0, r1, c1 = max(0, r0 - pad), max(0, c0 - pad), min(rows, r1 + pad), min(cols, c1 + pad)
    offset = np.array([r0, c0], dtype=np.float64)
    tissue = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    rr, cc = region.slices
    tissue[rr.start - r0 : rr.stop - r0, cc.start - c0 : cc.stop - c0] = region.crop_mask
    rgb = scan.rgb[r0:r1, c0:c1]

    # The texture needs only the leaf's tissue (the split's blade and petiole together, i.e.
    # the region's largest component): when the region is one piece that is all of it.
    one_piece = region.is_one_piece
    texture = pool.submit(leaf_texture, rgb, tissue) if one_piece else None
    # (The split's _cm properties are not used here.)
    if one_piece:  # the region is the leaf: no need to label it again or fill its holes
        origin = (rr.start - r0, cc.start - c0)
        split = split_component(region.crop_mask, region.crop_filled, origin, tissue.shape)
    else:
        split = split_petiole(tissue)
    leaf = split.blade_mask | split.petiole_mask
    scale = scale_of()
    geometric_px_per_cm = scale.px_per_cm or nominal_px_per_cm(max(split.blade_length_px, 1.0))
    frame = LeafFrame(_shift(split.base_px, offset), split.axis_px, geometric_px_per_cm)
    outline = simplify_outline(
        _outer_contour(split.blade_mask),
        split.blade_mask,
        tolerance_mm=tolerance_mm,
        px_per_cm=None if tolerance_mm is None else geometric_px_per_cm,
    )
    vertices_local, triangles = triangulate_lamina(outline.polygon)
    petiole = _petiole(split, frame, offset)
    leaf_contour, filled_area_px = _outline_and_filled_area(leaf)
    # Only the mesh's texture coordinates wait for the texture (made on the other thread).
    rgba, origin_local = leaf_texture(rgb, leaf) if texture is None else texture.result()
    mesh = LaminaMesh(
        frame.to_leaf_cm(vertices_local + offset),
        texture_coordinates(vertices_local, origin_local, rgba.shape),
        triangles,
    )
    measurements = Measurements.from_px(
        blade_length_px=split.blade_length_px,
        blade_width_px=split.blade_width_px,
        tissue_area_px=float(np.count_nonzero(leaf)),
        filled_area_px=filled_area_px,
        perimeter_px=_perimeter_px(leaf_contour),
        petiole_length_px=split.length_px,
        px_per_cm=scale.px_per_cm,
    )
    landmarks = Landmarks(
        contour_px=leaf_contour + offset,
        polygon_px=outline.exterior_px + offset,
        petiole_centreline_px=split.centreline_px + offset
        if split.centreline_px.size
        else split.centreline_px,
        junction_px=_shift(split.junction_px, offset),
        base_px=_shift(split.base_px, offset),
        tip_px=_shift(split.tip_px, offset),
        midrib_px=split.midrib_px + offset,
        polygon_holes_px=tuple(h + offset for h in outline.holes_px),
    )
    return LeafModel(
        outline_cm=frame.to_leaf_cm(outline.exterior_px + offset),
        mesh=mesh,
        petiole=petiole,
        texture_rgba=rgba,
        measurements=measurements,
        scale=scale_info(scale, geometric_px_per_cm),
        source=SourceScan(None if scan.path is None else str(scan.path), (rows, cols), scan.sha256),
        landmarks=landmarks,
        frame=frame,
        motion=MotionParams() if motion is None else motion,
        texture_origin_px=(origin_local[0] + r0, origin_local[1] + c0),
    )


def _shift(point: tuple[float, float], offset: NDArray[np.float64]) -> tuple[float, float]:
    return (float(point[0] + offset[0]), float(point[1] + offset[1]))


def _petiole(split: PetioleSplit, frame: LeafFrame, offset: NDArray[np.float64]) -> Petiole:
    if not split.present:
        return Petiole.absent()
    line = frame.to_leaf_cm(split.centreline_px + offset)
    s = frame.px_per_cm
    return Petiole(
        True,
        float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum()),
        split.base_width_px / 2 / s,
        split.top_width_px / 2 / s,
        line,
        stacks=min(64, max(8, round(split.length_px / max(split.mean_width_px, 1.0)))),
    )


def _outer_contour(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The longest outer contour of a mask, as (row, col) points."""
    contours, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoLeafFoundError("the leaf mask is empty")
    longest = max(contours, key=len)
    return longest[:, 0, ::-1].astype(np.float64)


def _outline_and_filled_area(mask: NDArray[np.bool_]) -> tuple[NDArray[np.float64], float]:
    """The longest outer contour and the pixel count of the outline's interior.

    As :func:`_outer_contour`, and the pixels inside all outer contours (holes filled), from
    one tracing.
    """
    contours, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoLeafFoundError("the leaf mask is empty")
    filled = np.zeros(mask.shape, dtype=np.uint8)
    cv2.drawContours(filled, contours, -1, 1, thickness=cv2.FILLED)
    longest = max(contours, key=len)
    return longest[:, 0, ::-1].astype(np.float64), float(cv2.countNonZero(filled))


def _perimeter_px(contour_px: NDArray[np.float64]) -> float:
    """Perimeter of the outer boundary, from the pixel-centre contour smoothed over 3 px.

    A raw 8-connected pixel contour overstates a smooth edge's length by up to ~8 %
    (staircase); a light smoothing along the contour removes most of that bias.
    """
    n = contour_px.shape[0]
    if n < 3:
        return 0.0
    kernel = np.ones(5) / 5.0
    padded = np.concatenate([contour_px[-2:], contour_px, contour_px[:2]])
    smooth = np.stack([np.convolve(padded[:, i], kernel, mode="valid") for i in range(2)], axis=1)
    closed = np.concatenate([smooth, smooth[:1]])
    return float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum())
