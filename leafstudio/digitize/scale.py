"""How many pixels make a centimetre: from the user, graph paper under the leaf, or the DPI tag.

:func:`find_scale` decides, in this order of trust:

1. **user** — a ``px_per_cm`` (or ``dpi``) the caller measured or knows.
2. **grid** — graph paper under the leaf, found in the background's spectrum by
   :func:`detect_grid`. Printed coordinate paper has thin lines every millimetre and heavier
   ones every 5 or 10 mm; the scale is trusted only when such heavier lines are seen at 5x or
   10x the minor period, and the minor squares are then **assumed to be 1 mm**. (Paper with
   2 mm squares and 1 cm majors, or 1/10-inch squares with inch majors, would be misread;
   when the file also carries a believable DPI tag, the minor size that agrees with it —
   1, 2 or 5 mm, 1/20, 1/10 or 1/4 inch — is used instead and the note says so.) A
   regular pattern without heavier lines (a plain grid, a ruler's ticks, scanner moire) is
   reported in the note but not used: its period in millimetres is unknown.
3. **dpi-tag** — the file's resolution tag, only when the picture looks like a flatbed scan:
   no camera exposure tags in the EXIF (a camera's "300 dpi" says nothing about the subject),
   not one of the 72/96 dpi screen defaults, within 72..1200 dpi, and a page size it implies
   between 2.5 inches and 17.5 inches a side (A3 is 16.5 in); the largest leaf must also
   come out between 0.5 and 60 cm long.
4. **unknown** — with a note saying why each of the above did not apply.

Graph-paper detection lives in :mod:`leafstudio.digitize._grid`, the DPI tag's checks in
:mod:`leafstudio.digitize._dpi_tag`.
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
from leafstudio.digitize.read import Scan

__all__ = [
    "CAMERA_EXIF_TAGS",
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

ScaleSource = Literal["user", "grid", "dpi-tag", "unknown"]


@dataclass(frozen=True)
class ScaleEstimate:
    """The scan's scale and where it came from.

    Attributes
    ----------
    px_per_cm : float or None
        Pixels per centimetre on the scanned page; None when unknown.
    source : {"user", "grid", "dpi-tag", "unknown"}
        Where the number came from (see the module notes for the order of trust).
    note : str
        One or two sentences for the user: what was found, what was assumed, or why the scale
        is unknown.
    """

    px_per_cm: float | None
    source: ScaleSource
    note: str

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
) -> ScaleEstimate:
    """Decide the scan's scale, trusting the user, then graph paper, then the DPI tag.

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

    Returns
    -------
    ScaleEstimate

    Raises
    ------
    ValueError
        ``px_per_cm`` or ``dpi`` is given but is not a finite positive number, or ``mask``
        does not match the scan's shape.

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
    user = _user_scale(px_per_cm, dpi)
    if user is not None:
        return user
    leaf, f = _checked_mask(mask, scan.rgb.shape[:2], mask_factor)
    tag_ok, tag_why = _dpi_tag_believable(scan, leaf, f)
    tag_px_per_cm = float(np.mean(scan.dpi)) / CM_PER_INCH if tag_ok and scan.dpi else None

    grid = _detect_grid(scan.rgb, leaf, f)
    if grid is not None and grid.major_multiple is not None:
        return _grid_scale(grid, grid.major_multiple, tag_px_per_cm)
    grid_why = _why_no_grid(grid)
    if tag_ok and tag_px_per_cm is not None and scan.dpi is not None:
        note = f"file's DPI tag {_dpi_text(scan.dpi)} ({tag_why}); {grid_why}"
        return ScaleEstimate(tag_px_per_cm, "dpi-tag", note)
    return ScaleEstimate(None, "unknown", f"scale unknown: {grid_why}; DPI tag not used: {tag_why}")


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
