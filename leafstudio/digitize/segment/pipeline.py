"""The segmentation as a whole: :func:`segment_leaves` and :func:`pick_leaf`.

Runs the stages of the other modules in the order of the package notes: bed colour and
cuts, the leaf rule (coarse first on a large scan), clean-up, shadows, distractors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.background import BackgroundModel
from leafstudio.digitize.segment.board import _board_of, _is_stroke, _off_board_border
from leafstudio.digitize.segment.cleanup import (
    PINHOLE_FRACTION,
    _clear_edge_strips,
    _components,
    _fill_false_holes,
    _fill_holes,
    _fill_pinholes,
    _tight,
)
from leafstudio.digitize.segment.coarse import CoarseLook, _classify, _Field, _refine
from leafstudio.digitize.segment.distractors import _distractor_reason, _inside
from leafstudio.digitize.segment.foreground import _bed_and_cuts, _Planes, _Thresholds
from leafstudio.digitize.segment.foreign import _drop_foreign_parts
from leafstudio.digitize.segment.images import _as_rgb_uint8, _coarse, _reduced, coarse_factor
from leafstudio.digitize.segment.regions import LeafRegion, NoLeafFoundError, pick_region
from leafstudio.digitize.segment.rim import _bleed_reach, _drop_colour_bleed
from leafstudio.digitize.segment.shadows import _drop_shadow_fringe
from leafstudio.digitize.segment.silhouette import _two_levels

__all__ = [
    "pick_leaf",
    "segment_leaves",
]


def segment_leaves(
    rgb: NDArray[Any],
    *,
    min_area_frac: float = 5e-4,
    drop_distractors: bool = True,
    drop_shadows: bool = True,
    background: BackgroundModel | None = None,
    look: CoarseLook | None = None,
) -> list[LeafRegion]:
    """Find every leaf in a scan, largest first.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan: uint8, uint16 or float in [0, 1]; (H, W) grey and (H, W, 4) are accepted
        (alpha is ignored).
    min_area_frac : float, optional
        Regions smaller than this fraction of the image are dust or crumbs and are dropped
        (the default, 5e-4, is 0.3 cm^2 of an A4 page).
    drop_distractors : bool, optional
        Drop components that look manufactured rather than grown: rectangles and straight
        strips (rulers, tape, paint chips, colour-card patches, reference squares, labels),
        neutral stuff along the image border, neutral discs (coins, washers), colour charts;
        cut bed-coloured or grey strips (tape, a page edge) off the leaves they touch
        (:mod:`.foreign`); on a board in a photograph, drop strokes (a drawn frame).
    drop_shadows : bool, optional
        Cut broad dark-neutral patches (cast shadows) off the outline of chromatic leaves.
    background : BackgroundModel, optional
        The bed colour, if already known; estimated with :func:`estimate_background` if not.
        Not used for a two-level image (a silhouette; see Notes).
    look : CoarseLook, optional
        The coarse half of the work, done already (:func:`coarse_look`) from a reduced copy
        of this scan; ``background`` is then the one it was made with.

    Returns
    -------
    list of LeafRegion
        Largest first, ``label`` 1, 2, ...; empty when nothing leaf-like is found.

    Raises
    ------
    ValueError
        For a bad ``min_area_frac``, an unusable image, or a ``look`` of another size.

    See Also
    --------
    pick_leaf : the one leaf to build a model from.

    Notes
    -----
    The method and its known limits are described in the package docstring
    (:mod:`leafstudio.digitize.segment`). An image of exactly two colours (a binary
    silhouette) is segmented by level: leaf is the level that does not hold most of the
    image's border, whatever the colours; shadows and the colour-based distractor rules do
    not apply to it.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((120, 160, 3), 235, np.uint8)      # an off-white bed
    >>> rr, cc = np.mgrid[:120, :160]
    >>> scan[((rr - 60) / 40) ** 2 + ((cc - 50) / 25) ** 2 < 1] = (40, 110, 30)
    >>> scan[((rr - 60) / 20) ** 2 + ((cc - 120) / 15) ** 2 < 1] = (60, 120, 40)
    >>> leaves = segment_leaves(scan)
    >>> [leaf.label for leaf in leaves], leaves[0].bbox
    ([1, 2], (21, 26, 100, 75))
    """
    if not 0.0 <= min_area_frac < 1.0:
        raise ValueError(f"min_area_frac must be in [0, 1), got {min_area_frac}")
    image = _as_rgb_uint8(rgb)
    if look is not None and look.shape != image.shape[:2]:
        raise ValueError(
            f"look: made for a {look.shape[1]} x {look.shape[0]} px scan, not this "
            f"{image.shape[1]} x {image.shape[0]} px one"
        )
    return _segment(image, look, min_area_frac, drop_distractors, drop_shadows, background)


@dataclass(frozen=True, eq=False)
class _Piece:
    """One cleaned component, kept unless it proves a distractor."""

    crop: NDArray[np.bool_]  # its tissue inside its box
    filled: NDArray[np.bool_]  # the same with every enclosed hole filled
    box: tuple[int, int, int, int]  # (min_row, min_col, max_row, max_col), max exclusive
    one_piece: bool  # known to be one 8-connected component (see LeafRegion.is_one_piece)
    rim: NDArray[np.bool_] | None  # its colour bleed (rim.py), not tissue; None: none


def _segment(
    image: NDArray[np.uint8],
    look: CoarseLook | None,
    min_area_frac: float,
    drop_distractors: bool,
    drop_shadows: bool,
    background: BackgroundModel | None,
) -> list[LeafRegion]:
    """:func:`segment_leaves` of ``image`` (contiguous uint8 RGB), its coarse look if known."""
    height, width = image.shape[:2]
    min_area = max(4, round(min_area_frac * height * width))
    pinhole = max(2, round(PINHOLE_FRACTION * height * width))
    fg, factor, field, cuts, on_board = _leaf_pixels(image, look, background)
    _clear_edge_strips(fg)
    components = _components(fg, factor, min_area)
    del fg
    found: list[_Piece] = []
    charts: list[tuple[int, int, int, int]] = []
    for crop, y, x in components:
        drops = (drop_shadows, drop_distractors)
        cleaned = _clean_component(
            crop, (y, x), field, cuts, pinhole, min_area, drops, (height, width)
        )
        if cleaned is None:
            continue
        piece, lab = cleaned
        reason = _drop_reason(piece, lab, (height, width), on_board) if drop_distractors else None
        if reason == "colour chart":
            charts.append(piece.box)
        if reason is None:
            found.append(piece)
    # Patches that came loose from a colour chart lie inside its bounding box.
    found = [piece for piece in found if not any(_inside(piece.box, chart) for chart in charts)]
    return _regions(found, (height, width))


def _drop_reason(
    piece: _Piece, lab: NDArray[np.uint8] | None, shape: tuple[int, int], on_board: bool
) -> str | None:
    """Why a piece is a distractor (:func:`_distractor_reason`), or strokes on a board."""
    reason = _distractor_reason(
        piece.crop, piece.filled, piece.box, lab, shape, one_piece=piece.one_piece
    )
    if reason is None and on_board and _is_stroke(piece.filled):
        reason = "strokes"  # a frame drawn on the board, handwriting
    return reason


def _leaf_pixels(
    image: NDArray[np.uint8], look: CoarseLook | None, background: BackgroundModel | None
) -> tuple[NDArray[np.bool_], int, _Field | None, _Thresholds | None, bool]:
    """The leaf rule over ``image``, edge strips not yet cleared.

    Returns the mask, the factor its components are found at (:func:`_components`), the
    field and cuts the clean-up reads colours from (both None for a silhouette, which has
    no colours to read), and whether the bed is a board in a photograph (:mod:`.board`:
    the mask is then kept to the board, and strokes are not leaves).
    """
    levels = _two_levels(image)
    if levels is not None:  # a silhouette: the level that does not hold the border is leaf
        fg = np.asarray(cv2.inRange(image, levels[0], levels[0]), dtype=np.uint8) > 0
        return fg, coarse_factor(image.shape), None, None, False
    if look is not None and _off_board_border(image, look.background, look._cuts):
        background, look = look.background, None  # a board: its cuts are not the look's
    board = None
    if look is None:
        coarse = _coarse(image)
        small = _reduced(image, coarse)
        bg, cuts = _bed_and_cuts(small, background)
        board = _board_of(small, bg, cuts)
        cuts = cuts if board is None else board.cuts
        field = _classify(image, bg, cuts, coarse)
    else:
        cuts = look._cuts
        field = _refine(image, look.background, cuts, look._first)
    if board is not None:  # the mask, in place (the field is frozen, not its arrays)
        np.logical_and(field.fg, board.interior(field.fg.shape), out=field.fg)
    return field.fg, field.factor, field, cuts, board is not None


def _clean_component(
    crop: NDArray[np.bool_],
    corner: tuple[int, int],
    field: _Field | None,
    cuts: _Thresholds | None,
    pinhole: int,
    min_area: int,
    drops: tuple[bool, bool],
    shape: tuple[int, int],
) -> tuple[_Piece, NDArray[np.uint8] | None] | None:
    """A component, false holes filled, cast shadow and foreign parts cut off, and its Lab.

    ``corner`` is the ``(row, col)`` of ``crop`` in the image of ``shape``; ``drops`` says
    whether to cut off the shadow and the foreign parts (:mod:`.foreign`). Without colours
    (``field`` None: a silhouette) only pin-holes are filled and the Lab is None. None if
    the cuts leave nothing.
    """
    y, x = corner
    planes: _Planes | None
    if field is None or cuts is None:  # no colours: only pin-holes are filled
        planes = None
        crop, filled = _fill_pinholes(crop, pinhole)
    else:
        planes = field.window(slice(y, y + crop.shape[0]), slice(x, x + crop.shape[1]))
        crop, filled = _fill_false_holes(crop, planes.chroma, planes.dark, cuts, pinhole)
    one_piece = True  # a component, holes filled
    if planes is not None and cuts is not None:
        trimmed = _cut_off(crop, planes, (y, x), cuts, drops, shape, min_area)
        if trimmed is None:
            return None
        if trimmed[0] is not crop:
            crop, planes, (y, x) = trimmed
            filled = _fill_holes(crop)
            one_piece = False
    box = (y, x, y + crop.shape[0], x + crop.shape[1])
    rim = None
    if planes is not None and cuts is not None and field is not None:
        rim = _rim_of(crop, planes, field, cuts, box, shape)
    return _Piece(crop, filled, box, one_piece, rim), None if planes is None else planes.lab


def _rim_of(
    crop: NDArray[np.bool_],
    planes: _Planes,
    field: _Field,
    cuts: _Thresholds,
    box: tuple[int, int, int, int],
    shape: tuple[int, int],
) -> NDArray[np.bool_] | None:
    """The colour bleed round a cleaned component (:mod:`.rim`), or None if there is none."""
    y0, x0, y1, x1 = box
    on_border = (y0 == 0, y1 == shape[0], x0 == 0, x1 == shape[1])
    reach = _bleed_reach(field.sigma)
    tissue = _drop_colour_bleed(crop, planes, field.bed, cuts, reach, on_border)
    if tissue is crop or not tissue.any():
        return None
    rim: NDArray[np.bool_] = crop & ~tissue
    return rim


def _cut_off(
    crop: NDArray[np.bool_],
    planes: _Planes,
    corner: tuple[int, int],
    cuts: _Thresholds,
    drops: tuple[bool, bool],
    shape: tuple[int, int],
    min_area: int,
) -> tuple[NDArray[np.bool_], _Planes, tuple[int, int]] | None:
    """The component with its cast shadow and then its foreign parts cut off (if ``drops``).

    Returns ``crop``, ``planes`` and ``corner`` themselves when nothing is cut, the trimmed
    component, its planes and corner when something is, and None when nothing is left.
    """
    drop_shadows, drop_foreign = drops
    for stage, wanted in (("shadow", drop_shadows), ("foreign", drop_foreign)):
        if not wanted:
            continue
        if stage == "shadow":
            cut = _drop_shadow_fringe(crop, planes.chroma, planes.dark, cuts, min_area)
        else:
            cut = _drop_foreign_parts(crop, planes, corner, shape, min_area)
        if cut is crop:
            continue
        if not cut.any():
            return None
        crop, planes, corner = _trimmed(cut, planes, corner)
    return crop, planes, corner


def _trimmed(
    cut: NDArray[np.bool_], planes: _Planes, corner: tuple[int, int]
) -> tuple[NDArray[np.bool_], _Planes, tuple[int, int]]:
    """``cut`` (not empty) trimmed to its pixels, with its planes and corner moved along."""
    crop, (r0, c0) = _tight(cut)
    rows, cols = slice(r0, r0 + crop.shape[0]), slice(c0, c0 + crop.shape[1])
    return crop, planes.window(rows, cols), (corner[0] + r0, corner[1] + c0)


def _regions(found: list[_Piece], shape: tuple[int, int]) -> list[LeafRegion]:
    """The kept pieces as regions of an image of ``shape``, largest first, labelled 1, 2...

    A piece's tissue is its pixels less its rim; its shape (the piece as the leaf rule found
    it) stays with the region, for the petiole and the axis.
    """
    parts = [_tissue_of(piece) for piece in found]
    areas = [int(np.count_nonzero(tissue)) for tissue, _, _ in parts]
    order = sorted(range(len(found)), key=lambda i: -areas[i])
    return [
        LeafRegion(
            crop_mask=parts[i][0],
            crop_filled=parts[i][1],
            bbox=found[i].box,
            image_shape=shape,
            area_px=areas[i],
            label=number,
            crop_rim=found[i].rim,
            _cache=parts[i][2],
        )
        for number, i in enumerate(order, start=1)
    ]


def _tissue_of(
    piece: _Piece,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
    """A piece's tissue, its outline's interior, and what its region knows already."""
    if piece.rim is None:
        # Known to be one 8-connected component (see LeafRegion.is_one_piece).
        return piece.crop, piece.filled, {"one_piece": True} if piece.one_piece else {}
    known: dict[str, Any] = {"structure": piece.crop, "structure_filled": piece.filled}
    if piece.one_piece:
        known["structure_one_piece"] = True
    tissue = piece.crop & ~piece.rim
    return tissue, _fill_holes(tissue), known


def pick_leaf(
    rgb: NDArray[Any],
    *,
    pick: tuple[float, float] | None = None,
    min_area_frac: float = 5e-4,
    drop_distractors: bool = True,
    drop_shadows: bool = True,
    background: BackgroundModel | None = None,
) -> LeafRegion:
    """The one leaf to build a model from: the largest, or the one at a picked point.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan (see :func:`segment_leaves`).
    pick : tuple of float, optional
        ``(row, col)`` of a point on (or near) the wanted leaf, e.g. where the user clicked.
        The leaf under it is returned or, if it falls on background, the nearest leaf.
        None (the default) returns the largest leaf.
    min_area_frac, drop_distractors, drop_shadows, background
        As for :func:`segment_leaves`.

    Returns
    -------
    LeafRegion

    Raises
    ------
    NoLeafFoundError
        Nothing leaf-like was found.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((100, 100, 3), 240, np.uint8)
    >>> rr, cc = np.mgrid[:100, :100]
    >>> scan[((rr - 40) / 22) ** 2 + ((cc - 35) / 12) ** 2 < 1] = (50, 120, 40)
    >>> scan[((rr - 80) / 10) ** 2 + ((cc - 75) / 18) ** 2 < 1] = (50, 120, 40)
    >>> pick_leaf(scan).label, pick_leaf(scan, pick=(95, 95)).bbox
    (1, (71, 58, 90, 93))
    """
    regions = segment_leaves(
        rgb,
        min_area_frac=min_area_frac,
        drop_distractors=drop_distractors,
        drop_shadows=drop_shadows,
        background=background,
    )
    if not regions:
        raise NoLeafFoundError("no leaf found: nothing in the image stands out from its bed")
    return pick_region(regions, pick)
