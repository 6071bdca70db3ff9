"""How many pixels make a centimetre: the user, a reference square, graph paper or the DPI tag.

:func:`find_scale` decides, in this order of trust:

1. **user** — a ``px_per_cm`` (or ``dpi``) the caller measured or knows.
2. **reference-square** — only when the caller gives ``reference_square_cm``, the side of a
   square of known size laid beside the leaves (white, black or grey card, not
   leaf-coloured): the square found by
   :func:`~leafstudio.digitize._reference_square.find_reference_square` gives
   ``side_px / reference_square_cm``. When the file also has a believable DPI tag (below)
   that disagrees by more than :data:`SCALE_CONFLICT_FRACTION`, the scale carries a
   ``scale_conflict`` warning with both figures. When no square is found, the scale is
   decided by the steps below and its note says so; if they give none either, it carries a
   ``no_scale`` warning.
3. **grid** — graph paper under the leaf, found in the background's spectrum by
   :func:`detect_grid`. Printed coordinate paper has thin lines every millimetre and heavier
   ones every 5 or 10 mm; the scale is trusted only when such heavier lines are seen at 5x or
   10x the minor period, and the minor squares are then **assumed to be 1 mm**. (Paper with
   2 mm squares and 1 cm majors, or 1/10-inch squares with inch majors, would be misread;
   when the file also carries a believable DPI tag, the minor size that agrees with it —
   1, 2 or 5 mm, 1/20, 1/10 or 1/4 inch — is used instead and the note says so.) A
   regular pattern without heavier lines (a plain grid, a ruler's ticks, scanner moire) is
   reported in the note but not used: its period in millimetres is unknown.
4. **dpi-tag** — the file's resolution tag, only when the picture looks like a flatbed scan:
   no camera exposure tags in the EXIF (a camera's "300 dpi" says nothing about the subject),
   not one of the 72/96 dpi screen defaults, within 72..1200 dpi, and a page size it implies
   between 2.5 inches and 17.5 inches a side (A3 is 16.5 in); the largest leaf must also
   come out between 0.5 and 60 cm long.
5. **unknown** — with a note saying why each of the above did not apply.

Graph-paper detection lives in :mod:`leafstudio.digitize._grid`, the DPI tag's checks in
:mod:`leafstudio.digitize._dpi_tag`, the reference square's search in
:mod:`leafstudio.digitize._reference_square`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Final, Literal

import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize._dpi_tag import CAMERA_EXIF_TAGS, _dpi_tag_believable, _dpi_text
from leafstudio.digitize._dpi_tag import CM_PER_INCH as CM_PER_INCH
from leafstudio.digitize._dpi_tag import DPI_RANGE as DPI_RANGE
from leafstudio.digitize._dpi_tag import LEAF_LENGTH_RANGE_CM as LEAF_LENGTH_RANGE_CM
from leafstudio.digitize._dpi_tag import PAGE_SIDE_RANGE_IN as PAGE_SIDE_RANGE_IN
from leafstudio.digitize._dpi_tag import SCREEN_DEFAULT_DPI as SCREEN_DEFAULT_DPI
from leafstudio.digitize._grid import GridDetection, _detect_grid
from leafstudio.digitize._reference_square import ReferenceSquare, find_reference_square
from leafstudio.digitize.read import Scan
from leafstudio.model.doubt import LeafWarning

__all__ = [
    "CAMERA_EXIF_TAGS",
    "SCALE_CONFLICT_FRACTION",
    "GridDetection",
    "ScaleEstimate",
    "ScaleSource",
    "detect_grid",
    "find_scale",
    "grid_period_px",
]

#: Minor square sizes considered when a DPI tag helps read the grid, in mm.
_MINOR_SIZES_MM: Final[tuple[tuple[float, str], ...]] = (
    (1.0, "1 mm"),
    (2.0, "2 mm"),
    (5.0, "5 mm"),
    (1.27, "1/20 inch"),
    (2.54, "1/10 inch"),
    (6.35, "1/4 inch"),
)

#: Largest relative difference between a reference square's scale and the DPI tag's that
#: passes without a ``scale_conflict`` warning.
SCALE_CONFLICT_FRACTION: Final[float] = 0.05

ScaleSource = Literal["user", "reference-square", "grid", "dpi-tag", "unknown"]


@dataclass(frozen=True)
class ScaleEstimate:
    """The scan's scale and where it came from.

    Attributes
    ----------
    px_per_cm : float or None
        Pixels per centimetre on the scanned page; None when unknown.
    source : {"user", "reference-square", "grid", "dpi-tag", "unknown"}
        Where the number came from (see the module notes for the order of trust).
    note : str
        One or two sentences for the user: what was found, what was assumed, or why the scale
        is unknown.
    warnings : tuple of LeafWarning, optional
        Doubts about the scale that every leaf of the scan carries (``scale_conflict``,
        ``no_scale``); empty when there are none.
    """

    px_per_cm: float | None
    source: ScaleSource
    note: str
    warnings: tuple[LeafWarning, ...] = ()

    @property
    def dpi(self) -> float | None:
        """The same scale in dots per inch."""
        return None if self.px_per_cm is None else self.px_per_cm * CM_PER_INCH


def find_scale(
    scan: Scan,
    mask: NDArray[np.bool_] | None = None,
    *,
    px_per_cm: float | None = None,
    dpi: float | None = None,
    mask_factor: int = 1,
    reference_square_cm: float | None = None,
) -> ScaleEstimate:
    """Decide the scan's scale: the user's, a reference square's, graph paper's or the DPI tag's.

    Parameters
    ----------
    scan : Scan
        The scan (:func:`leafstudio.digitize.read.read_scan`): its pixels, DPI tag and EXIF.
    mask : ndarray of bool, shape (H, W), optional
        The leaf (or leaves): kept out of the grid search and used to check that the DPI tag
        gives the leaf a believable size. None: the whole picture is background.
    px_per_cm : float, optional
        A scale the user knows; wins over everything (and over ``dpi``).
    dpi : float, optional
        A resolution the user knows (e.g. the scanner setting); wins over grid and tag.
    mask_factor : int, optional
        ``mask`` is given at the scan's scale reduced by this factor: shape
        ``(H // f, W // f)``, each of its pixels an ``f`` x ``f`` block of the scan's (the
        leaves found on a working copy, :mod:`leafstudio.digitize.work`).
    reference_square_cm : float, optional
        The side, in cm, of a reference square laid beside the leaves: it is looked for, and
        when found gives the scale (after the user's; see the module notes). None: no square
        is looked for.

    Returns
    -------
    ScaleEstimate

    Raises
    ------
    ValueError
        ``px_per_cm``, ``dpi`` or ``reference_square_cm`` is given but is not a finite
        positive number, or ``mask`` does not match the scan's shape.

    Examples
    --------
    >>> import numpy as np
    >>> from leafstudio.digitize.read import read_scan
    >>> scan = read_scan(np.full((100, 100, 3), 250, np.uint8))
    >>> find_scale(scan).source
    'unknown'
    >>> find_scale(scan, dpi=254).px_per_cm
    100.0
    """
    side_cm = None
    if reference_square_cm is not None:
        side_cm = _positive(reference_square_cm, "reference_square_cm")
    user = _user_scale(px_per_cm, dpi)
    if user is not None:
        return user
    leaf, f = _checked_mask(mask, scan.rgb.shape[:2], mask_factor)
    tag_ok, tag_why = _dpi_tag_believable(scan, leaf, f)
    tag_px_per_cm = float(np.mean(scan.dpi)) / CM_PER_INCH if tag_ok and scan.dpi else None
    if side_cm is None:
        return _found_scale(scan, leaf, f, tag_why, tag_px_per_cm)
    square = find_reference_square(scan.rgb, leaf, f)
    if square is not None:
        return _square_scale(square, side_cm, tag_px_per_cm)
    return _without_square(_found_scale(scan, leaf, f, tag_why, tag_px_per_cm), side_cm)


def _found_scale(
    scan: Scan,
    leaf: NDArray[np.bool_] | None,
    f: int,
    tag_why: str,
    tag_px_per_cm: float | None,
) -> ScaleEstimate:
    """The scale from graph paper, else the DPI tag (``tag_px_per_cm``, None if not believed)."""
    grid = _detect_grid(scan.rgb, leaf, f)
    if grid is not None and grid.major_multiple is not None:
        return _grid_scale(grid, grid.major_multiple, tag_px_per_cm)
    grid_why = _why_no_grid(grid)
    if tag_px_per_cm is not None and scan.dpi is not None:
        note = f"file's DPI tag {_dpi_text(scan.dpi)} ({tag_why}); {grid_why}"
        return ScaleEstimate(tag_px_per_cm, "dpi-tag", note)
    return ScaleEstimate(None, "unknown", f"scale unknown: {grid_why}; DPI tag not used: {tag_why}")


def _square_scale(
    square: ReferenceSquare, side_cm: float, tag_px_per_cm: float | None
) -> ScaleEstimate:
    """The scale a reference square gives, with a warning when the DPI tag disagrees."""
    value = square.side_px / side_cm
    note = (
        f"reference square of {side_cm:g} cm: {square.side_px:.2f} px a side -> {value:.4g} px/cm"
    )
    if tag_px_per_cm is None:
        return ScaleEstimate(value, "reference-square", note)
    off = value / tag_px_per_cm - 1.0
    if abs(off) <= SCALE_CONFLICT_FRACTION:
        return ScaleEstimate(
            value, "reference-square", f"{note}; the DPI tag agrees ({tag_px_per_cm:.4g} px/cm)"
        )
    detail = (
        f"reference square {value:.4g} px/cm, DPI tag {tag_px_per_cm * CM_PER_INCH:.4g} dpi "
        f"= {tag_px_per_cm:.4g} px/cm: {100 * off:+.1f} %; the square's is used"
    )
    return ScaleEstimate(
        value,
        "reference-square",
        f"{note}; the DPI tag says {tag_px_per_cm:.4g} px/cm ({100 * off:+.1f} %)",
        (LeafWarning.of("scale_conflict", detail),),
    )


def _without_square(found: ScaleEstimate, side_cm: float) -> ScaleEstimate:
    """``found`` when a reference square was asked for and none was found: the note says so.

    With no scale from elsewhere either, it carries a ``no_scale`` warning.
    """
    missing = f"no reference square of {side_cm:g} cm found"
    note = f"{missing}; {found.note}"
    if found.px_per_cm is not None:
        return ScaleEstimate(found.px_per_cm, found.source, note, found.warnings)
    return ScaleEstimate(
        None, found.source, note, (*found.warnings, LeafWarning.of("no_scale", missing))
    )


def _user_scale(px_per_cm: float | None, dpi: float | None) -> ScaleEstimate | None:
    """The scale the caller gave (``px_per_cm`` before ``dpi``), checked; None if neither."""
    if px_per_cm is not None:
        value = _positive(px_per_cm, "px_per_cm")
        return ScaleEstimate(value, "user", f"{value:.4g} px/cm, as given")
    if dpi is not None:
        value = _positive(dpi, "dpi")
        return ScaleEstimate(value / CM_PER_INCH, "user", f"{value:.4g} dpi, as given")
    return None


def _checked_mask(
    mask: NDArray[np.bool_] | None, shape: tuple[int, ...], mask_factor: int
) -> tuple[NDArray[np.bool_] | None, int]:
    """:func:`find_scale`'s ``mask`` as a bool array and its factor, checked against ``shape``.

    The factor ``f = int(mask_factor)`` must be at least 1 and the mask ``(H // f, W // f)``.
    """
    height, width = shape[:2]
    f = int(mask_factor)
    if f < 1:
        raise ValueError(f"mask_factor: must be a positive integer, got {mask_factor!r}")
    if mask is None:
        return None, f
    leaf = np.asarray(mask, dtype=bool)
    if leaf.shape != (height // f, width // f):
        raise ValueError(
            f"mask shape {leaf.shape} does not match the scan ({height}, {width})"
            + (f" reduced by {f}" if f > 1 else "")
        )
    return leaf, f


def _grid_scale(
    grid: GridDetection, major_multiple: int, tag_px_per_cm: float | None
) -> ScaleEstimate:
    """The scale of graph paper with heavier lines: 1 mm squares, or the size the tag agrees."""
    minor_mm, how = 1.0, "assumed 1 mm squares"
    if tag_px_per_cm is not None:
        tag_mm = grid.minor_period_px / (tag_px_per_cm / 10.0)
        matches = [(mm, name) for mm, name in _MINOR_SIZES_MM if abs(tag_mm / mm - 1) < 0.03]
        if matches:
            minor_mm, name = matches[0]
            how = f"{name} squares, as the DPI tag agrees"
    value = 10.0 * grid.minor_period_px / minor_mm
    note = (
        f"graph paper: lines every {grid.minor_period_px:.3f} px, heavier lines every "
        f"{major_multiple}; {how} -> {value:.4g} px/cm"
    )
    return ScaleEstimate(value, "grid", note)


def _why_no_grid(grid: GridDetection | None) -> str:
    """Why the grid (none, or a pattern without heavier lines) gave no scale."""
    if grid is None:
        return "no graph-paper grid in the background"
    return (
        f"a regular pattern every {grid.minor_period_px:.2f} px was found, but no heavier "
        "lines at 5x or 10x to show it is 1 mm graph paper"
    )


def grid_period_px(rgb: NDArray[Any], background_mask: NDArray[np.bool_] | None) -> float | None:
    """Minor period, in pixels, of graph-paper lines in the background, or None.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3) or (H, W)
        The scan.
    background_mask : ndarray of bool, shape (H, W), or None
        True where the background (paper) shows; the leaf should be False. None: everything.

    Returns
    -------
    float or None
        The spacing of the finest lines (:attr:`GridDetection.minor_period_px`), None if no
        strong periodic pattern is found.

    Examples
    --------
    >>> import numpy as np
    >>> paper = np.full((400, 400, 3), 245, np.uint8)
    >>> paper[:, 3::12] = paper[3::12, :] = (90, 170, 160)    # lines every 12 px
    >>> round(grid_period_px(paper, None), 2)
    12.0
    """
    found = detect_grid(rgb, background_mask)
    return None if found is None else found.minor_period_px


def detect_grid(
    rgb: NDArray[Any], background_mask: NDArray[np.bool_] | None
) -> GridDetection | None:
    """Find a graph-paper grid in the background from the spectra of its rows and columns.

    The darkest channel (a coloured line on white paper darkens at least one channel
    strongly) of up to 300 rows and 300 columns is taken; the leaf, and a rim of ~0.25 % of
    the image round it (its blurred edge), is replaced by the line's median background; each
    line is Hann-windowed and its power spectrum computed, and the spectra are averaged per
    axis. Peaks more than 12x above the spectrum's running median are the pattern's
    harmonics; their common fundamental (refined by least squares over all of them) is the
    pattern period. The minor line spacing is its 5th or 10th harmonic when that stands out
    as a tooth 3x above its neighbours (heavier lines every 5 or 10 minor lines), else the
    finest harmonic above which only its own multiples stay strong (a plain grid). A weak or
    lone peak is not a grid. Periods below 2.5 px are not searched, and the 16-, 8-, 5.33-,
    4-, 3.2-, 2.67- and 2.29-pixel periods of JPEG's 8x8 / 16x16 blocks are ignored (so a
    grid of exactly such a period is missed).

    All this runs only after a first look at 32 rows and 32 columns finds some spectral
    peak 6x above the median (a grid's peaks stand as high in a few lines as in many, only
    the noise floor is rougher): a plain background, the common case, costs only that look.
    When that finds no grid with heavier lines seen along both axes, a fallback search for
    faint graph paper sums evenly spaced rows' (then columns') spectra with their phases
    (:mod:`leafstudio.digitize._grid_coherent`) and believes a grid only where rows and
    columns agree on its period and tilt.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3) or (H, W)
        The scan.
    background_mask : ndarray of bool, shape (H, W), or None
        True where paper shows (see :func:`grid_period_px`).

    Returns
    -------
    GridDetection or None
    """
    if background_mask is None:
        return _detect_grid(rgb, None)
    usable = np.asarray(background_mask, dtype=bool)
    shape = np.shape(rgb)[:2]
    if usable.shape != shape:
        raise ValueError(f"background_mask shape {usable.shape} != image {shape}")
    return _detect_grid(rgb, ~usable)


# --------------------------------------------------------------------------------------------
# Helpers


def _positive(value: float, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number) or number <= 0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return number
