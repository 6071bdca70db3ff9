"""Overlays of what the digitizer found, drawn on the scan, and contact sheets of many scans.

Colours: contour white-on-black, polygon vertices orange, petiole centreline magenta, midrib
cyan, junction yellow, tip red, base blue.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.build import build_leaves
from leafstudio.digitize.read import read_scan
from leafstudio.model import LeafModel

__all__ = [
    "BASE",
    "CENTRELINE",
    "CONTOUR",
    "JUNCTION",
    "MIDRIB",
    "SHEET_SUFFIXES",
    "TIP",
    "VERTEX",
    "Colour",
    "SheetLine",
    "check_sheet_path",
    "contact_sheet",
    "draw_overlay",
]

Colour = tuple[int, int, int]
CONTOUR: Colour = (255, 255, 255)
VERTEX: Colour = (255, 140, 0)
CENTRELINE: Colour = (230, 0, 230)
MIDRIB: Colour = (0, 220, 255)
JUNCTION: Colour = (255, 230, 0)
TIP: Colour = (255, 30, 30)
BASE: Colour = (40, 90, 255)

#: Image types a contact sheet is written as (by OpenCV), by suffix.
SHEET_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp")


class SheetLine(NamedTuple):
    """One scan's line in the report of :func:`contact_sheet`.

    Attributes
    ----------
    text : str
        What was found (``NAME: 1 leaf(s); ...``), or the error, naming the scan as given.
    ok : bool
        False when the scan could not be digitized (its tile is grey).
    """

    text: str
    ok: bool


def check_sheet_path(out_path: str | os.PathLike[str]) -> Path:
    """Check that a contact sheet can be written at `out_path`, before any scan is read.

    Parameters
    ----------
    out_path : path-like
        The image to write: one of :data:`SHEET_SUFFIXES`, in a folder that exists.

    Returns
    -------
    Path
        `out_path` as a :class:`~pathlib.Path`.

    Raises
    ------
    ValueError
        For an unknown suffix or a missing folder, naming `out_path`.
    """
    target = Path(out_path)
    suffix = target.suffix.lower()
    if suffix not in SHEET_SUFFIXES:
        raise ValueError(
            f"{target}: unknown output type {suffix or '(none)'!r}: use {', '.join(SHEET_SUFFIXES)}"
        )
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise ValueError(f"{target}: folder {folder} does not exist")
    return target


def _xy(points_rc: NDArray[np.float64], scale: float) -> NDArray[np.int32]:
    return np.round(points_rc[:, ::-1] * scale).astype(np.int32).reshape(-1, 1, 2)


def draw_overlay(
    rgb: NDArray[np.uint8], models: Sequence[LeafModel], *, max_side_px: int = 900
) -> NDArray[np.uint8]:
    """The scan, shrunk to `max_side_px`, with each model's landmarks drawn over it."""
    scale = min(1.0, max_side_px / max(rgb.shape[:2]))
    size = (max(1, round(rgb.shape[1] * scale)), max(1, round(rgb.shape[0] * scale)))
    canvas: NDArray[np.uint8] = np.ascontiguousarray(
        cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), dtype=np.uint8
    )
    thick = max(1, round(max(size) / 450))
    for model in models:
        marks = model.landmarks
        cv2.polylines(canvas, [_xy(marks.contour_px, scale)], True, (0, 0, 0), thick + 2)
        cv2.polylines(canvas, [_xy(marks.contour_px, scale)], True, CONTOUR, thick)
        for hole in marks.polygon_holes_px:
            cv2.polylines(canvas, [_xy(hole, scale)], True, VERTEX, 1)
        for x, y in _xy(marks.polygon_px, scale)[:, 0]:
            cv2.circle(canvas, (int(x), int(y)), thick + 1, VERTEX, -1)
        if marks.petiole_centreline_px.size:
            cv2.polylines(
                canvas, [_xy(marks.petiole_centreline_px, scale)], False, CENTRELINE, thick + 1
            )
        cv2.polylines(canvas, [_xy(marks.midrib_px, scale)], False, MIDRIB, thick)
        for point, colour in (
            (marks.base_px, BASE),
            (marks.junction_px, JUNCTION),
            (marks.tip_px, TIP),
        ):
            x, y = _xy(np.array([point]), scale)[0, 0]
            cv2.circle(canvas, (int(x), int(y)), 3 * thick + 2, (0, 0, 0), -1)
            cv2.circle(canvas, (int(x), int(y)), 3 * thick, colour, -1)
    return canvas


def contact_sheet(
    paths: Sequence[str | os.PathLike[str]],
    out_path: str | os.PathLike[str],
    *,
    tile_px: int = 420,
    columns: int = 5,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[SheetLine]:
    """Digitize every scan and write one image of their overlays, one tile per scan.

    Parameters
    ----------
    paths : sequence of path-like
        The scans.
    out_path : path-like
        The sheet to write (:func:`check_sheet_path`: checked before any scan is read).
    tile_px, columns : int, keyword-only
        Side of a tile in pixels; tiles per row.
    progress : callable, keyword-only, optional
        Called as ``progress(done, total, name)`` after each scan.

    Returns
    -------
    list of SheetLine
        One per scan: what was found, or the error naming the scan (such a tile is left grey
        with "no model"). Scans that fail never stop the sheet.

    Raises
    ------
    ValueError
        For an output path that cannot be written (:func:`check_sheet_path`).
    OSError
        When writing the sheet fails.
    """
    target = check_sheet_path(out_path)
    tiles: list[NDArray[np.uint8]] = []
    lines: list[SheetLine] = []
    for i, path in enumerate(paths):
        name = Path(path).name
        tile = np.full((tile_px, tile_px, 3), 60, np.uint8)
        try:
            scan = read_scan(path)
            models = build_leaves(scan)
            overlay = draw_overlay(scan.rgb, models, max_side_px=tile_px - 30)
            h, w = overlay.shape[:2]
            top, left = 26 + (tile_px - 30 - h) // 2, (tile_px - w) // 2
            tile[top : top + h, left : left + w] = overlay
            m = models[0].measurements
            doubts = sorted({w.code for model in models for w in model.warnings})
            line = SheetLine(
                f"{name}: {len(models)} leaf(s); largest {m.tissue_area:.4g} {m.unit}^2, "
                f"petiole {'yes' if models[0].petiole.present else 'no'}, "
                f"scale {models[0].scale.source}"
                + (f"; warnings: {', '.join(doubts)}" if doubts else ""),
                True,
            )
            if doubts:  # the tile says it is unsure, in the bottom line
                cv2.putText(
                    tile,
                    f"warning: {', '.join(doubts)}"[:56],
                    (6, tile_px - 8),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.45,
                    (255, 200, 80),
                    1,
                )
        except (ValueError, OSError, MemoryError) as error:
            message = (str(error) or type(error).__name__).splitlines()[0]
            line = SheetLine(message if name in message else f"{path}: {message}", False)
            cv2.putText(
                tile,
                "no model",
                (10, tile_px // 2),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.8,
                (255, 120, 120),
                2,
            )
        cv2.putText(tile, name[:48], (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1)
        tiles.append(tile)
        lines.append(line)
        if progress is not None:
            progress(i + 1, len(paths), name)
    rows = max(1, math.ceil(len(tiles) / columns))
    sheet = np.full((rows * tile_px, columns * tile_px, 3), 30, np.uint8)
    for i, tile in enumerate(tiles):
        r, c = divmod(i, columns)
        sheet[r * tile_px : (r + 1) * tile_px, c * tile_px : (c + 1) * tile_px] = tile
    if not cv2.imwrite(str(target), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
        raise OSError(f"{target}: could not write the contact sheet")
    return lines
