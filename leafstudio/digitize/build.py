"""A leaf scan becomes a leaf model: the digitizer's stages, scheduled on two threads.

read (:mod:`.read`) -> segment (:mod:`.segment`) -> scale (:mod:`.scale`) -> petiole and blade
(:mod:`.petiole`) -> outline polygon (:mod:`leafstudio.geometry.outline`) -> lamina mesh
(:mod:`leafstudio.geometry.mesh`) -> texture (:mod:`.texture`) -> :class:`~leafstudio.model.
LeafModel`, with measurements and the landmarks drawn over the scan. This module decides what
runs where (the build's second thread, :func:`~leafstudio.digitize.threads.second_thread`,
takes the scale and the texture); the model itself is put together from the stages' parts by
:func:`~leafstudio.digitize.assemble.assemble_model`.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections.abc import Callable
from concurrent.futures import Executor
from typing import Any

import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize._region_model import Stealable, model_from_region
from leafstudio.digitize._stage_keys import StageMemo, mask_key, source_key
from leafstudio.digitize.corrections import corrected_region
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
from leafstudio.digitize.threads import second_thread
from leafstudio.digitize.work import reduced, to_working_px, work_factor
from leafstudio.model import Corrections, LeafModel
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
    (:func:`~leafstudio.digitize.read.read_scan_staged`). Inside
    :func:`~leafstudio.digitize.threads.one_thread` (a batch job's budget) the "second
    thread" is this one: each of its stages is made when it is queued, with the same result
    (OpenCV, on one thread there, may differ in a float's last bits:
    :mod:`~leafstudio.digitize.threads`).

    Examples
    --------
    >>> from leafstudio.paths import samples_dir
    >>> model = build_leaf(samples_dir() / "cornus_sample_scan.png")
    >>> model.measurements.unit, model.petiole.present
    ('cm', True)
    """
    return _build_leaf(
        image_or_path,
        _Options(dpi, px_per_cm, pick, tolerance_mm, full_resolution, reference_square_cm),
        motion=motion,
        progress=progress,
        corrections=corrections,
        memo=None,
    )


@dataclasses.dataclass(frozen=True)
class _Options:
    """:func:`build_leaf`'s options that decide its geometry (motion and progress aside)."""

    dpi: float | None = None
    px_per_cm: float | None = None
    pick: tuple[float, float] | None = None
    tolerance_mm: float | None = None
    full_resolution: bool = False
    reference_square_cm: float | None = None


def _build_leaf(
    image_or_path: ScanInput,
    options: _Options,
    *,
    motion: MotionParams | None,
    progress: Progress | None,
    corrections: Corrections | None,
    memo: StageMemo | None,
) -> LeafModel:
    """:func:`build_leaf`, keeping its stages in `memo` and taking what it holds for them.

    The stages are keyed by what they depend on: the file (its path, identity, size and
    modification time) and the working factor's rule for reading and segmenting, then the
    pick and the brush strokes and exclusions for the region, the scale's options for the
    scale, and the edited outline and tolerance inside :func:`model_from_region`. An array
    or a read :class:`Scan` is never kept.
    """
    report = progress or _silent
    memo = StageMemo() if memo is None else memo
    source = source_key(image_or_path, options.full_resolution)
    o = options
    with second_thread() as pool:
        seen = memo.look("segmented", source)
        if seen is None:
            seen = _read_and_segment(image_or_path, pool, report, _factor_rule(o.full_resolution))
            memo.keep("segmented", source, seen)
        else:
            report(0.15, "read")
        scan, factor, regions = seen
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        region_key = None if source is None else (source, o.pick, mask_key(corrections))
        region = memo.look("region", region_key)
        if region is None:
            region = _corrected(scan, factor, regions, o.pick, corrections)
            memo.keep("region", region_key, region)
        elif corrections is not None:
            corrections.check_fits((scan.height, scan.width), scan.name)
        report(0.45, "segmented")
        scale_key = None if source is None else (source, o.px_per_cm, o.dpi, o.reference_square_cm)

        # The scale is only needed at the end: it is decided on the second core (queued by
        # model_from_region before the texture) while the petiole and the outline are
        # found here.
        jobs: list[Stealable[ScaleEstimate]] = []

        def scale_job() -> Stealable[ScaleEstimate]:
            kept: ScaleEstimate | None = memo.look("scale", scale_key)
            job = (
                Stealable.done(kept)
                if kept is not None
                else Stealable(
                    pool,
                    _scale_of,
                    scan,
                    factor,
                    regions,
                    o.px_per_cm,
                    o.dpi,
                    o.reference_square_cm,
                )
            )
            jobs.append(job)
            return job

        model = model_from_region(
            scan,
            factor,
            region,
            scale_job,
            pool,
            tolerance_mm=o.tolerance_mm,
            motion=motion,
            landmarks_scan=None if corrections is None else corrections.landmarks_px,
            outline_scan=None if corrections is None else corrections.outline_px,
            memo=memo,
            key=region_key,
        )
        report(0.9, "model")
    for job in jobs:  # (done: the model needed it)
        memo.keep("scale", scale_key, job.result())
    report(1.0, "built")
    if corrections is not None:
        model = dataclasses.replace(model, corrections=corrections)
    return model


def _corrected(
    scan: Scan,
    factor: int,
    regions: list[LeafRegion],
    pick: tuple[float, float] | None,
    corrections: Corrections | None,
) -> LeafRegion:
    """The picked region, with the user's strokes and exclusions applied."""
    region = _pick_region(regions, pick, (scan.height, scan.width), factor)
    if corrections is None:
        return region
    corrections.check_fits((scan.height, scan.width), scan.name)
    try:
        return corrected_region(region, corrections, factor)
    except NoLeafFoundError as error:
        raise NoLeafFoundError(f"{scan.name}: {error}") from None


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
    with second_thread() as pool:
        scan, factor, regions = _read_and_segment(
            image_or_path, pool, _silent, _factor_rule(full_resolution)
        )
        if not regions:
            raise NoLeafFoundError(f"{scan.name}: no leaf found in the image")
        scale = Stealable.done(
            _scale_of(scan, factor, regions, px_per_cm, dpi, reference_square_cm)
        )
        models = []
        for i, region in enumerate(regions):
            models.append(
                model_from_region(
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
    pool: Executor,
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
    at_row, at_col = to_working_px((row, col), factor)
    return pick_region(regions, (float(at_row), float(at_col)))
