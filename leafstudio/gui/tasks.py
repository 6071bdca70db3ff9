"""What the worker process runs (see :mod:`leafstudio.gui.worker`); no Qt here.

Each task takes ``report(fraction, stage)`` first, then its arguments, all picklable.
"""

from __future__ import annotations

import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageOps

from leafstudio.digitize.build import build_leaf
from leafstudio.model import LeafModel
from leafstudio.model.corrections import Corrections

__all__ = [
    "PREVIEW_MAX_PX",
    "BuiltScan",
    "DigitizeSettings",
    "Report",
    "ScanPreview",
    "build_task",
    "clip_task",
    "scan_preview",
    "still_task",
]

Report = Callable[[float, str], None]

#: Largest side of the scan preview the scan panel shows (the panel is a few hundred pixels
#: wide; a bigger preview only costs the GUI thread time to draw when a leaf arrives).
PREVIEW_MAX_PX = 1280


@dataclass(frozen=True)
class ScanPreview:
    """A scan reduced for display, upright as the digitizer saw it.

    Parameters
    ----------
    rgb : ndarray, shape (h, w, 3), uint8
        The reduced image.
    full_shape : (rows, cols)
        The full image's size after EXIF orientation: the frame of the landmarks' pixels.
    """

    rgb: NDArray[np.uint8]
    full_shape: tuple[int, int]


def scan_preview(path: Path, max_px: int = PREVIEW_MAX_PX) -> ScanPreview:
    """Read `path` reduced to at most `max_px` a side (JPEGs decoded at reduced scale).

    Raises
    ------
    OSError
        When the file cannot be read as an image, or is not a regular file (a FIFO would
        block the open forever).
    """
    if not stat.S_ISREG(path.stat().st_mode):
        raise OSError("not a regular image file (a FIFO, device or socket)")
    with Image.open(path) as img:
        transposed = img.getexif().get(0x0112, 1) in (5, 6, 7, 8)  # EXIF rotates by 90 degrees
        cols, rows = img.size
        if transposed:
            rows, cols = cols, rows
        step = max(1, -(-max(rows, cols) // max_px))
        if step > 1:
            img.draft("RGB", (img.size[0] // step, img.size[1] // step))  # JPEG DCT scaling
        upright = ImageOps.exif_transpose(img).convert("RGB")
        if max(upright.size) > max_px:
            upright.thumbnail((max_px, max_px), Image.Resampling.BOX)
        return ScanPreview(np.asarray(upright, dtype=np.uint8), (rows, cols))


@dataclass(frozen=True)
class BuiltScan:
    """What a build sends back: the model, and the scan's preview for the scan panel."""

    model: LeafModel
    preview: ScanPreview | None


@dataclass(frozen=True)
class DigitizeSettings:
    """The user's digitizing settings (None: let the digitizer decide).

    Parameters
    ----------
    dpi, px_per_cm : float, optional
        A known scale; it wins over a ruler and the file's DPI tag.
    tolerance_mm : float, optional
        Outline simplification tolerance.
    pick : (row, col), optional
        A point on the wanted leaf of a multi-leaf scan.
    full_resolution : bool
        Work a scan over 12 Mpx at its own resolution too (see
        :mod:`leafstudio.digitize.work`).
    corrections : Corrections, optional
        The user's hand corrections of the leaf (brush strokes, exclusions, moved
        landmarks), made on this scan; compared by identity (a new correction is a new
        record).
    """

    dpi: float | None = None
    px_per_cm: float | None = None
    tolerance_mm: float | None = None
    pick: tuple[float, float] | None = None
    full_resolution: bool = False
    corrections: Corrections | None = None


def build_task(report: Report, path: Path, settings: DigitizeSettings) -> BuiltScan:
    """Digitize the scan at `path` (:func:`leafstudio.digitize.build.build_leaf`).

    Geometry only: the leaf's motion parameters are the window's, never sent here. The scan's
    display preview is made here too, so the GUI thread does not decode a large scan when the
    leaf arrives.
    """
    model = build_leaf(
        path,
        dpi=settings.dpi,
        px_per_cm=settings.px_per_cm,
        pick=settings.pick,
        tolerance_mm=settings.tolerance_mm,
        progress=report,
        full_resolution=settings.full_resolution,
        corrections=settings.corrections,
    )
    try:
        preview: ScanPreview | None = scan_preview(path)
    except OSError:
        preview = None
    return BuiltScan(model, preview)


def still_task(
    report: Report,
    model: LeafModel,
    path: Path,
    t_s: float,
    size: tuple[int, int],
    camera: Any,
    samples: int,
) -> Path:
    """Render the leaf at `t_s` seen by `camera` to a PNG file (own EGL context)."""
    from leafstudio.render.offscreen import render_still, write_png

    report(0.1, "Rendering still…")
    image = render_still(model, t_s, size, samples=samples, camera=camera)
    report(0.9, "Writing PNG…")
    return write_png(image, path)


def clip_task(
    report: Report,
    model: LeafModel,
    path: Path,
    seconds: float,
    fps: float,
    size: tuple[int, int],
    camera: Any,
    samples: int,
) -> Path:
    """Render `seconds` of the motion to an MP4 or GIF file, reporting each frame."""
    from leafstudio.render.offscreen import render_clip

    def frames(done: int, total: int) -> None:
        report(done / total, f"Rendering frame {done} of {total}")

    render_clip(model, seconds, fps, size, path, samples=samples, camera=camera, progress=frames)
    return Path(path)
