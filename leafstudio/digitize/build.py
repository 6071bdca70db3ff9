"""A leaf scan becomes a leaf model: the digitizer's stages, scheduled on two threads.

read (:mod:`.read`) -> segment (:mod:`.segment`) -> scale (:mod:`.scale`) -> petiole and blade
(:mod:`.petiole`) -> outline polygon (:mod:`leafstudio.geometry.outline`) -> lamina mesh
(:mod:`leafstudio.geometry.mesh`) -> texture (:mod:`.texture`) -> :class:`~leafstudio.model.
LeafModel`, with measurements and the landmarks drawn over the scan. This module decides what
runs where (the build's second thread takes the scale and the texture); the model itself is
put together from the stages' parts by :func:`~leafstudio.digitize.assemble.assemble_model`.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Generic, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.assemble import assemble_model, geometric_px_per_cm, leaf_outline
from leafstudio.digitize.corrections import (
    corrected_region,
    edited_outline,
    with_blade_outline,
)
from leafstudio.digitize.doubt import region_warnings
from leafstudio.digitize.landmark_moves import moved_split
from leafstudio.digitize.petiole import split_component, split_petiole
from leafstudio.digitize.read import Scan, read_scan, read_scan_staged
from leafstudio.digitize.scale import ScaleEstimate, find_scale
from leafstudio.digitize.segment import (
    CoarseLook,
    LeafRegion,
    NoLeafFoundError,
    coarse_factor,
    coarse_look,
    is_two_level,
    pick_region,
    segment_leaves,
)
from leafstudio.digitize.texture import TextureParts, texture_parts
from leafstudio.digitize.work import reduced, to_working_px, work_factor
from leafstudio.geometry.mesh import triangulate_lamina
from leafstudio.geometry.outline import simplify_outline
from leafstudio.model import Corrections, LeafModel, SourceScan
from leafstudio.motion import MotionParams

__all__ = ["Progress", "ScanInput", "build_leaf", "build_leaves"]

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
    full_resolution: bool = False,
    reference_square_cm: float | None = None,
    corrections: Corrections | None = None,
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
    full_resolution : bool, keyword-only, optional
        Segment, split and outline a scan over
        :data:`~leafstudio.digitize.work.WORKING_COPY_MAX_PIXELS` at its own resolution
        too, not on a reduced working copy (:mod:`~leafstudio.digitize.work`; slower, and
        the same to a fraction of a percent on the project's scans).
    reference_square_cm : float, keyword-only, optional
        The side, in cm, of a reference square laid beside the leaves: when it is found it
        gives the scale, after ``dpi`` / ``px_per_cm`` and before graph paper and the DPI tag
        (:func:`~leafstudio.digitize.scale.find_scale`); its warnings (``scale_conflict``,
        ``no_scale``) are the leaf's too.
    corrections : Corrections, keyword-only, optional
        The user's hand corrections of this leaf (:mod:`leafstudio.model.corrections`),
        made on this scan: its brush strokes and exclusion regions are applied to the leaf
        found as hard constraints (:func:`~leafstudio.digitize.corrections.corrected_region`),
        and the model keeps them.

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
    is done on a copy of it decoded at a reduced scale, and a scan over
    :data:`~leafstudio.digitize.work.WORKING_COPY_MAX_PIXELS` is segmented on its working copy
    (:func:`~leafstudio.digitize.read.read_scan_staged`).

    Examples
    --------
    >>> from leafstudio.paths import samples_dir
    >>> model = build_leaf(samples_dir() / "cornus_sample_scan.png")
    >>> model.measurements.unit, model.petiole.present
    ('cm', True)
    """
    report = progress or _silent
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, factor, regions = _read_and_segment(
            image_or_path, pool, report, _factor_rule(full_resolution)
        )
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        region = _pick_region(regions, pick, (scan.height, scan.width), factor)
        if corrections is not None:
            corrections.check_fits((scan.height, scan.width), scan.name)
            try:
                region = corrected_region(region, corrections, factor)
            except NoLeafFoundError as error:
                raise NoLeafFoundError(f"{scan.name}: {error}") from None
        report(0.45, "segmented")

        # The scale is only needed at the end: it is decided on the second core (queued by
        # _model_from_region before the texture) while the petiole and the outline are
        # found here.
        def scale_job() -> _Stealable[ScaleEstimate]:
            return _Stealable(
                pool, _scale_of, scan, factor, regions, px_per_cm, dpi, reference_square_cm
            )

        model = _model_from_region(
            scan,
            factor,
            region,
            scale_job,
            pool,
            tolerance_mm=tolerance_mm,
            motion=motion,
            landmarks_scan=None if corrections is None else corrections.landmarks_px,
            outline_scan=None if corrections is None else corrections.outline_px,
        )
        report(0.9, "model")
    report(1.0, "built")
    if corrections is not None:
        model = dataclasses.replace(model, corrections=corrections)
    return model


def build_leaves(
    image_or_path: ScanInput,
    *,
    dpi: float | None = None,
    px_per_cm: float | None = None,
    tolerance_mm: float | None = None,
    progress: Progress | None = None,
    full_resolution: bool = False,
    reference_square_cm: float | None = None,
) -> list[LeafModel]:
    """Build a model of every leaf in a scan, largest first (see :func:`build_leaf`).

    The reference square (``reference_square_cm``), which the segmentation leaves out as a
    made object, is never one of them.
    """
    report = progress or _silent
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, factor, regions = _read_and_segment(
            image_or_path, pool, _silent, _factor_rule(full_resolution)
        )
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        scale = _Stealable.done(
            _scale_of(scan, factor, regions, px_per_cm, dpi, reference_square_cm)
        )
        models = []
        for i, region in enumerate(regions):
            models.append(
                _model_from_region(
                    scan,
                    factor,
                    region,
                    lambda: scale,
                    pool,
                    tolerance_mm=tolerance_mm,
                    motion=None,
                )
            )
            report((i + 1) / len(regions), f"leaf {i + 1} of {len(regions)}")
    return models


def _silent(fraction: float, stage: str) -> None:
    del fraction, stage


def _factor_rule(full_resolution: bool) -> Callable[[tuple[int, ...]], int]:
    """The working factor of a scan's shape: :func:`work_factor`, or 1 at full resolution."""
    return (lambda shape: 1) if full_resolution else work_factor


def _read_and_segment(
    image_or_path: ScanInput,
    pool: ThreadPoolExecutor,
    report: Progress,
    factor_of: Callable[[tuple[int, ...]], int] = work_factor,
) -> tuple[Scan, int, list[LeafRegion]]:
    """The scan, its working factor and its leaves, ``report(0.15, "read")`` between.

    The leaves (:func:`segment_leaves`) are found on the working copy
    (:mod:`~leafstudio.digitize.work`): their regions are in its pixels. A large JPEG is
    looked at while the full picture is decoded in ``pool``
    (:func:`~leafstudio.digitize.read.read_scan_staged`), the two overlapping on two
    cores: one past :data:`~leafstudio.digitize.work.WORKING_COPY_MAX_PIXELS` is decoded at its
    working scale and segmented; a smaller one decoded at its coarse scale and given the
    segmentation's coarse half (:func:`~leafstudio.digitize.segment.coarse_look`).
    """
    if not isinstance(image_or_path, str | os.PathLike):  # a Scan or an array (or a mistake)
        scan = image_or_path if isinstance(image_or_path, Scan) else read_scan(image_or_path)
        report(0.15, "read")
        return (scan, *_segmented(scan, factor_of))
    scan, seen = read_scan_staged(
        image_or_path,
        functools.partial(_preview_factors, factor_of=factor_of),
        functools.partial(_preview_look, factor_of=factor_of),
        pool,
    )
    report(0.15, "read")
    if seen is None or seen[0] != scan.rgb.shape[:2]:  # (the shape cannot differ: the header's)
        return (scan, *_segmented(scan, factor_of))
    _, factor, look, regions = seen
    if regions is not None:
        return scan, factor, regions
    return scan, 1, segment_leaves(scan.rgb, look=look)


def _segmented(
    scan: Scan, factor_of: Callable[[tuple[int, ...]], int]
) -> tuple[int, list[LeafRegion]]:
    """The working factor of a read scan and the leaves of its working copy.

    A binary silhouette is segmented by level at its own resolution (that costs little).
    """
    factor = 1 if is_two_level(scan.rgb) else factor_of(scan.rgb.shape)
    return factor, segment_leaves(reduced(scan.rgb, factor))


def _preview_factors(
    shape: tuple[int, int], *, factor_of: Callable[[tuple[int, ...]], int]
) -> tuple[int, int]:
    """The scales a JPEG of ``shape`` is decoded at first: its coarse look's, its working one.

    A worked scan large enough for a coarse look of its own (its :func:`coarse_factor` at
    least 2) takes it at twice that factor (1/8 of a 400 dpi A4 page worked at 1/2: 22 ms
    quicker, for more of the working copy classified in full; the regions of the project's
    three large scans come out the same), when that is a scale a JPEG decodes at; else the
    working copy is the first look.
    """
    factor = factor_of(shape)
    if factor == 1:
        return coarse_factor(shape), 1
    own = coarse_factor((shape[0] // factor, shape[1] // factor))
    coarse = 2 * own * factor
    return (coarse if own >= 2 and coarse in (4, 8) else factor), factor


_Seen = tuple[tuple[int, int], int, CoarseLook | None, list[LeafRegion] | None]


def _preview_look(
    copy: NDArray[np.uint8],
    working: Callable[[], NDArray[np.uint8] | None],
    shape: tuple[int, int],
    *,
    factor_of: Callable[[tuple[int, ...]], int],
) -> _Seen | None:
    """What is done with a JPEG's reduced copies while the picture itself is decoded.

    A scan worked at its own resolution gets the segmentation's coarse half from its coarse
    copy. A larger one is segmented on its working copy (decoded meanwhile on the other
    thread), its coarse half from the coarse copy when there is one.
    """
    factor = factor_of(shape)
    if factor == 1:
        return shape, 1, coarse_look(copy, shape), None
    work_shape = (shape[0] // factor, shape[1] // factor)
    f = work_shape[0] // copy.shape[0] if copy.shape[0] < work_shape[0] else 1
    look = coarse_look(copy, work_shape, factor=f) if f > 1 else None
    work = working()  # decoded meanwhile
    if work is None:
        return None
    return shape, factor, None, segment_leaves(work, look=look)


_T = TypeVar("_T")


class _Stealable(Generic[_T]):
    """A call queued on the build's second thread, made here instead if it has not started.

    (A thread that would otherwise wait takes the work on: :meth:`steal`.)
    """

    def __init__(
        self, pool: ThreadPoolExecutor | None, fn: Callable[..., _T], *args: object
    ) -> None:
        self._fn, self._args = fn, args
        self._future: Future[_T] | None = None if pool is None else pool.submit(fn, *args)
        self._value: tuple[_T] | None = None

    @classmethod
    def done(cls, value: _T) -> _Stealable[_T]:
        """A job whose result is known already."""
        job: _Stealable[_T] = cls(None, lambda: value)
        job._value = (value,)
        return job

    def steal(self) -> bool:
        """Make the call here if the other thread has not started it; whether it was."""
        if self._value is not None or self._future is None or not self._future.cancel():
            return False
        self._value = (self._fn(*self._args),)
        return True

    def result(self) -> _T:
        """The call's result, made here if it had not been started."""
        if self._value is None:
            self.steal()
        if self._value is not None:
            return self._value[0]
        assert self._future is not None
        return self._future.result()


def _scale_of(
    scan: Scan,
    factor: int,
    regions: list[LeafRegion],
    px_per_cm: float | None,
    dpi: float | None,
    reference_square_cm: float | None = None,
) -> ScaleEstimate:
    """:func:`find_scale` of the scan with all its leaves masked (the mask made here too)."""
    if px_per_cm is not None or dpi is not None:  # the user's: no mask needed
        return find_scale(
            scan, px_per_cm=px_per_cm, dpi=dpi, reference_square_cm=reference_square_cm
        )
    return find_scale(
        scan,
        _union(regions),
        px_per_cm=px_per_cm,
        dpi=dpi,
        mask_factor=factor,
        reference_square_cm=reference_square_cm,
    )


def _union(regions: list[LeafRegion]) -> NDArray[np.bool_]:
    """The tissue of all the leaves, in the image they were found in."""
    mask = np.zeros(regions[0].image_shape, dtype=bool)
    for region in regions:
        rows, cols = region.slices
        mask[rows, cols] |= region.crop_mask
    return mask


def _pick_region(
    regions: list[LeafRegion],
    pick: tuple[float, float] | None,
    shape: tuple[int, int],
    factor: int,
) -> LeafRegion:
    """:func:`pick_region` of a scan point, after checking that it lies in the scan."""
    if pick is None:
        return pick_region(regions, None)
    row, col = (float(v) for v in pick)
    if not (0 <= row < shape[0] and 0 <= col < shape[1]):
        raise ValueError(f"pick: {pick!r} lies outside the {shape[1]}x{shape[0]} image")
    half = 0.5 * (factor - 1)
    return pick_region(regions, ((row - half) / factor, (col - half) / factor))


def _model_from_region(
    scan: Scan,
    factor: int,
    region: LeafRegion,
    scale_job: Callable[[], _Stealable[ScaleEstimate]],
    pool: ThreadPoolExecutor,
    *,
    tolerance_mm: float | None,
    motion: MotionParams | None,
    landmarks_scan: dict[str, tuple[float, float]] | None = None,
    outline_scan: NDArray[np.float64] | None = None,
) -> LeafModel:
    """The leaf model of one region found at working ``factor``: its stages, scheduled.

    The stages after segmentation run on the leaf's neighbourhood, and
    :func:`~leafstudio.digitize.assemble.assemble_model` puts their parts together. The scale
    comes from ``scale_job()``, asked for before the texture is queued in ``pool`` (made
    there when the region is one piece: it needs only the leaf's tissue, which is then all of
    the region); what the other thread has not started when this one is done with the
    geometry is made here (:meth:`_Stealable.steal`). ``landmarks_scan`` are landmarks the
    user moved (scan pixels, :func:`~leafstudio.digitize.landmark_moves.moved_split`),
    ``outline_scan`` the outer outline as the user edited it (it replaces the simplified one:
    :func:`~leafstudio.digitize.corrections.edited_outline`).
    """
    # Work on the leaf's neighbourhood, not the whole page.
    (r0, c0, r1, c1), tissue = _neighbourhood(region, _reach_px(region, outline_scan, factor))
    # The texture is cut from the scan itself (at the working copy's box).
    rgb = scan.rgb[factor * r0 : factor * r1, factor * c0 : factor * c1]

    def parts_of(leaf: NDArray[np.bool_]) -> TextureParts:
        return texture_parts(rgb, leaf, factor)

    # The other thread decides the scale (while this one thins the petiole's skeleton,
    # which leaves it the interpreter), then makes the texture: it needs only the leaf's
    # tissue (the split's blade and petiole together, i.e. the region's largest component),
    # and when the region is one piece that is all of it. Its alpha comes last, unless this
    # thread is free first and takes that on.
    one_piece = region.is_one_piece
    scale_queued = scale_job()
    # (An edited outline changes the tissue after the split: its texture is made after.)
    colour = pool.submit(parts_of, tissue) if one_piece and outline_scan is None else None
    texture = None if colour is None else _Stealable(pool, lambda: colour.result().rgba())
    # (The split's _cm properties are not used here.)
    if one_piece:  # the region is the leaf: no need to label it again or fill its holes
        rr, cc = region.slices
        origin = (rr.start - r0, cc.start - c0)
        split = split_component(region.crop_mask, region.crop_filled, origin, tissue.shape)
    else:
        split = split_petiole(tissue)
    if landmarks_scan:
        split = moved_split(split, landmarks_scan, factor, (r0, c0))
    if outline_scan is not None:
        split = with_blade_outline(split, outline_scan, factor, (r0, c0))
    leaf = split.blade_mask | split.petiole_mask
    scale: ScaleEstimate | None = None
    if tolerance_mm is not None:  # the tolerance is in mm: the scale is needed now
        scale = scale_queued.result()
    outline = simplify_outline(
        _outer_contour(split.blade_mask),
        split.blade_mask,
        tolerance_mm=tolerance_mm,
        px_per_cm=None if scale is None else geometric_px_per_cm(scale, split, factor) / factor,
    )
    if outline_scan is not None:
        outline = edited_outline(outline, outline_scan, factor, (r0, c0))
    vertices_px, triangles = triangulate_lamina(outline.polygon)
    outer = leaf_outline(leaf)
    # What the other thread has not started yet is done here.
    if not scale_queued.steal() and texture is not None:
        texture.steal()
    if scale is None:
        scale = scale_queued.result()
    # Only the texture, made on the other thread, is waited for.
    if colour is None or texture is None:
        parts = parts_of(leaf)
        rgba = parts.rgba()
    else:
        parts, rgba = colour.result(), texture.result()
    return assemble_model(
        split=split,
        outline=outline,
        vertices_px=vertices_px,
        triangles=triangles,
        leaf=outer,
        texture=parts,
        texture_rgba=rgba,
        scale=scale,
        source=SourceScan(
            None if scan.path is None else str(scan.path), (scan.height, scan.width), scan.sha256
        ),
        factor=factor,
        origin_px=(r0, c0),
        warnings=region_warnings(region) + scale.warnings,
        motion=motion,
    )


def _reach_px(region: LeafRegion, outline_scan: NDArray[np.float64] | None, factor: int) -> int:
    """The neighbourhood's margin: 8 working px, more when an edited outline reaches out."""
    if outline_scan is None:
        return 8
    points = to_working_px(outline_scan, factor)
    r0, c0, r1, c1 = region.bbox
    beyond = max(
        r0 - points[:, 0].min(),
        points[:, 0].max() - r1,
        c0 - points[:, 1].min(),
        points[:, 1].max() - c1,
        0.0,
    )
    return 8 + int(np.ceil(beyond))


def _neighbourhood(
    region: LeafRegion, pad: int = 8
) -> tuple[tuple[int, int, int, int], NDArray[np.bool_]]:
    """The box ``(r0, c0, r1, c1)`` of a region grown by ``pad`` (in its image), its tissue."""
    rows, cols = region.image_shape
    r0, c0, r1, c1 = region.bbox
    r0, c0, r1, c1 = max(0, r0 - pad), max(0, c0 - pad), min(rows, r1 + pad), min(cols, c1 + pad)
    tissue = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    rr, cc = region.slices
    tissue[rr.start - r0 : rr.stop - r0, cc.start - c0 : cc.stop - c0] = region.crop_mask
    return (r0, c0, r1, c1), tissue


def _outer_contour(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The longest outer contour of a mask, as (row, col) points."""
    contours, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoLeafFoundError("the leaf mask is empty")
    longest = max(contours, key=len)
    return longest[:, 0, ::-1].astype(np.float64)
