"""One found region becomes a leaf model, stage by stage, reusing what a rebuild leaves as is.

:func:`model_from_region` runs the stages after segmentation on the leaf's neighbourhood:
the petiole split, the user's moved landmarks and edited outline, the outline polygon, the
lamina mesh and the texture, then :func:`~leafstudio.digitize.assemble.assemble_model`. Given
a :class:`StageMemo` and a key naming its inputs, it keeps what it made and takes it again
on the next call with the same key: a user who drags a landmark changes only the split's
landmarks and what follows from them (:func:`~leafstudio.digitize.landmark_moves.
moved_split` leaves the masks as they are), so the split as found, the outline, the mesh and
the texture are the last build's. Every value reused is the one the same call would make.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Hashable
from concurrent.futures import Executor, Future
from typing import Generic, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize._stage_keys import StageMemo, array_key
from leafstudio.digitize.assemble import (
    LeafOutline,
    assemble_model,
    geometric_px_per_cm,
    leaf_outline,
)
from leafstudio.digitize.corrections import edited_outline, with_blade_outline
from leafstudio.digitize.doubt import region_warnings
from leafstudio.digitize.landmark_moves import moved_split
from leafstudio.digitize.petiole import PetioleSplit, split_component, split_petiole
from leafstudio.digitize.read import Scan
from leafstudio.digitize.scale import ScaleEstimate
from leafstudio.digitize.segment import LeafRegion, NoLeafFoundError
from leafstudio.digitize.texture import TextureParts, texture_parts
from leafstudio.digitize.work import to_working_px
from leafstudio.geometry.mesh import triangulate_lamina
from leafstudio.geometry.outline import SimplifiedOutline, simplify_outline
from leafstudio.model import LeafModel, SourceScan
from leafstudio.motion import MotionParams

__all__ = ["Stealable", "model_from_region"]

_T = TypeVar("_T")


class Stealable(Generic[_T]):
    """A call queued on the build's second thread, made here instead if it has not started.

    (A thread that would otherwise wait takes the work on: :meth:`steal`.)
    """

    def __init__(self, pool: Executor | None, fn: Callable[..., _T], *args: object) -> None:
        self._fn, self._args = fn, args
        self._future: Future[_T] | None = None if pool is None else pool.submit(fn, *args)
        self._value: tuple[_T] | None = None

    @classmethod
    def done(cls, value: _T) -> Stealable[_T]:
        """A job whose result is known already."""
        job: Stealable[_T] = cls(None, lambda: value)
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


def _outer_contour(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The longest outer contour of a mask, as (row, col) points."""
    contours, _ = cv2.findContours(mask.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise NoLeafFoundError("the leaf mask is empty")
    longest = max(contours, key=len)
    return longest[:, 0, ::-1].astype(np.float64)


def _neighbourhood(
    region: LeafRegion, pad: int = 8
) -> tuple[tuple[int, int, int, int], NDArray[np.bool_], NDArray[np.bool_]]:
    """A region's box grown by ``pad``, ``(r0, c0, r1, c1)``; its tissue and shape there.

    The shape is the tissue and its rim (:attr:`LeafRegion.crop_structure`).
    """
    rows, cols = region.image_shape
    r0, c0, r1, c1 = region.bbox
    r0, c0, r1, c1 = max(0, r0 - pad), max(0, c0 - pad), min(rows, r1 + pad), min(cols, c1 + pad)
    rr, cc = region.slices
    inner = (slice(rr.start - r0, rr.stop - r0), slice(cc.start - c0, cc.stop - c0))
    tissue = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    tissue[inner] = region.crop_mask
    structure = tissue
    if region.crop_rim is not None:
        structure = np.zeros_like(tissue)
        structure[inner] = region.crop_structure
    return (r0, c0, r1, c1), tissue, structure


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


@dataclasses.dataclass(frozen=True)
class _Shaped:
    """The split's masks after the user's outline, and what is made from them alone."""

    blade_mask: NDArray[np.bool_]
    petiole_mask: NDArray[np.bool_]
    leaf: LeafOutline
    parts: TextureParts
    rgba: NDArray[np.uint8]


def model_from_region(
    scan: Scan,
    factor: int,
    region: LeafRegion,
    scale_job: Callable[[], Stealable[ScaleEstimate]],
    pool: Executor,
    *,
    tolerance_mm: float | None,
    motion: MotionParams | None,
    landmarks_scan: dict[str, tuple[float, float]] | None = None,
    outline_scan: NDArray[np.float64] | None = None,
    memo: StageMemo | None = None,
    key: Hashable | None = None,
) -> LeafModel:
    """The leaf model of one region found at working ``factor``: its stages, scheduled.

    The stages after segmentation run on the leaf's neighbourhood, and
    :func:`~leafstudio.digitize.assemble.assemble_model` puts their parts together. The scale
    comes from ``scale_job()``, asked for before the texture is queued in ``pool`` (made
    there when the region is one piece: it needs only the leaf's tissue, which is then all of
    the region); what the other thread has not started when this one is done with the
    geometry is made here (:meth:`Stealable.steal`). ``landmarks_scan`` are landmarks the
    user moved (scan pixels, :func:`~leafstudio.digitize.landmark_moves.moved_split`),
    ``outline_scan`` the outer outline as the user edited it (it replaces the simplified one:
    :func:`~leafstudio.digitize.corrections.edited_outline`). With a `memo`, `key` names the
    scan, its working factor and `region` (``None``: nothing is kept): the split as found,
    the masks, texture, outline and mesh are kept there and taken again by a call with the
    same key, outline and tolerance.
    """
    memo = StageMemo() if memo is None else memo
    # Work on the leaf's neighbourhood, not the whole page.
    reach = _reach_px(region, outline_scan, factor)
    (r0, c0, r1, c1), tissue, structure = _neighbourhood(region, reach)
    # The texture is cut from the scan itself (at the working copy's box).
    rgb = scan.rgb[factor * r0 : factor * r1, factor * c0 : factor * c1]

    def parts_of(leaf: NDArray[np.bool_]) -> TextureParts:
        return texture_parts(rgb, leaf, factor)

    found_key = None if key is None else (key, array_key(outline_scan))
    scale_queued = scale_job()
    kept: tuple[PetioleSplit, _Shaped] | None = memo.look("found", found_key)
    if kept is None:
        found, colour = _split_found(
            region, (tissue, structure), (r0, c0), pool, parts_of, outline_scan
        )
    else:
        found, colour = kept[0], None
    split = _user_split(found, kept, landmarks_scan, outline_scan, factor, (r0, c0))
    scale: ScaleEstimate | None = None
    if tolerance_mm is not None:  # the tolerance is in mm: the scale is needed now
        scale = scale_queued.result()
    px_per_cm = None if scale is None else geometric_px_per_cm(scale, split, factor) / factor
    outline_key = None if found_key is None else (found_key, tolerance_mm, px_per_cm)
    outline, vertices_px, triangles = _outline_stage(
        memo, outline_key, split, tolerance_mm, px_per_cm, outline_scan, factor, (r0, c0)
    )
    shaped = kept[1] if kept is not None else None
    # What the other thread has not started yet is done here.
    if not scale_queued.steal() and colour is not None:
        colour[1].steal()
    if scale is None:
        scale = scale_queued.result()
    if shaped is None:
        shaped = _shaped(split, parts_of, colour)
        memo.keep("found", found_key, (found, shaped))
    return assemble_model(
        split=split,
        outline=outline,
        vertices_px=vertices_px,
        triangles=triangles,
        leaf=shaped.leaf,
        texture=shaped.parts,
        texture_rgba=shaped.rgba,
        scale=scale,
        source=SourceScan(
            None if scan.path is None else str(scan.path), (scan.height, scan.width), scan.sha256
        ),
        factor=factor,
        origin_px=(r0, c0),
        warnings=region_warnings(region) + scale.warnings,
        motion=motion,
    )


def _user_split(
    found: PetioleSplit,
    kept: tuple[PetioleSplit, _Shaped] | None,
    landmarks_scan: dict[str, tuple[float, float]] | None,
    outline_scan: NDArray[np.float64] | None,
    factor: int,
    origin: tuple[int, int],
) -> PetioleSplit:
    """The split as found with the user's landmarks and outline (its masks as `kept`)."""
    split = moved_split(found, landmarks_scan or {}, factor, origin)
    if kept is not None:  # (the masks after the outline do not depend on the landmarks)
        return dataclasses.replace(
            split, blade_mask=kept[1].blade_mask, petiole_mask=kept[1].petiole_mask
        )
    if outline_scan is not None:
        split = with_blade_outline(split, outline_scan, factor, origin)
    return split


def _shaped(
    split: PetioleSplit,
    parts_of: Callable[[NDArray[np.bool_]], TextureParts],
    colour: tuple[Future[TextureParts], Stealable[NDArray[np.uint8]]] | None,
) -> _Shaped:
    """The split's masks, the leaf's outline and areas, and its texture (queued, or made)."""
    leaf = split.blade_mask | split.petiole_mask
    outer = leaf_outline(leaf)
    # Only the texture, made on the other thread, is waited for.
    if colour is None:
        parts = parts_of(leaf)
        rgba = parts.rgba()
    else:
        parts, rgba = colour[0].result(), colour[1].result()
    if rgba.base is not None:
        rgba = rgba.copy()
    # Read-only and its own: every model made from it (each rebuild) shares it, uncopied.
    rgba.flags.writeable = False
    return _Shaped(split.blade_mask, split.petiole_mask, outer, parts, rgba)


def _outline_stage(
    memo: StageMemo,
    key: Hashable | None,
    split: PetioleSplit,
    tolerance_mm: float | None,
    px_per_cm: float | None,
    outline_scan: NDArray[np.float64] | None,
    factor: int,
    origin: tuple[int, int],
) -> tuple[SimplifiedOutline, NDArray[np.float64], NDArray[np.int32]]:
    """The blade's outline polygon (the user's, if edited) and its mesh, kept under `key`."""
    shape = memo.look("outline", key)
    if shape is None:
        outline = simplify_outline(
            _outer_contour(split.blade_mask),
            split.blade_mask,
            tolerance_mm=tolerance_mm,
            px_per_cm=px_per_cm,
        )
        if outline_scan is not None:
            outline = edited_outline(outline, outline_scan, factor, origin)
        shape = (outline, *triangulate_lamina(outline.polygon))
        memo.keep("outline", key, shape)
    outline, vertices_px, triangles = shape
    return outline, vertices_px, triangles


def _split_found(
    region: LeafRegion,
    masks: tuple[NDArray[np.bool_], NDArray[np.bool_]],
    origin: tuple[int, int],
    pool: Executor,
    parts_of: Callable[[NDArray[np.bool_]], TextureParts],
    outline_scan: NDArray[np.float64] | None,
) -> tuple[PetioleSplit, tuple[Future[TextureParts], Stealable[NDArray[np.uint8]]] | None]:
    """The petiole split as found, the texture of a one-piece region queued in `pool` first.

    ``masks`` are the region's tissue and its shape (tissue and rim) in the neighbourhood at
    `origin`. The split reads the shape, as the leaf rule found it; its blade and petiole
    are then the tissue's (the rim is not leaf). The other thread decides the scale (while
    this one thins the petiole's skeleton, which leaves it the interpreter), then makes the
    texture: it needs only the leaf's tissue (the split's blade and petiole together, i.e.
    the region's largest component), and when the region is one piece that is all of it. Its
    alpha comes last, unless this thread is free first and takes that on. (An edited outline
    changes the tissue after the split: its texture is made after.)
    """
    tissue, structure = masks
    r0, c0 = origin
    one_piece = region.is_one_piece and region.structure_is_one_piece
    colour: tuple[Future[TextureParts], Stealable[NDArray[np.uint8]]] | None = None
    if one_piece and outline_scan is None:
        parts = pool.submit(parts_of, tissue)
        colour = (parts, Stealable(pool, lambda: parts.result().rgba()))
    # (The split's _cm properties are not used here.)
    if region.structure_is_one_piece:  # no need to label it again or fill its holes
        rr, cc = region.slices
        at = (rr.start - r0, cc.start - c0)
        split = split_component(
            region.crop_structure, region.crop_structure_filled, at, structure.shape
        )
    else:
        split = split_petiole(structure)
    if structure is not tissue:
        split = dataclasses.replace(
            split, blade_mask=split.blade_mask & tissue, petiole_mask=split.petiole_mask & tissue
        )
    return split, colour
