"""What the worker process runs (see :mod:`leafstudio.gui.worker`); no Qt here.

Each task takes ``report(fraction, stage)`` first, then its arguments, all picklable.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageOps

from leafstudio.digitize.rebuild import Rebuilder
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
    """What a build sends back: the model, and the scan's preview for the scan panel.

    Parameters
    ----------
    model : LeafModel
        The leaf; when `texture_sent` is false its texture is a 1 x 1 stand-in, and the
        texture is the one sent earlier under `texture_key` (the window keeps it).
    preview : ScanPreview or None
        The scan's preview, when one was asked for.
    texture_key : str
        Names the texture in this worker: equal keys, equal textures.
    texture_sent : bool
        Whether ``model.texture_rgba`` is the texture itself.
    """

    model: LeafModel
    preview: ScanPreview | None
    texture_key: str = ""
    texture_sent: bool = True

    def with_texture(self, rgba: NDArray[np.uint8]) -> LeafModel:
        """The model with its texture put back (the one kept under :attr:`texture_key`)."""
        return (
            self.model if self.texture_sent else dataclasses.replace(self.model, texture_rgba=rgba)
        )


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


#: The worker's builds: a rebuild of the same scan after an edit redoes only what it changes.
_REBUILDER = Rebuilder()
#: The last texture sent back, under its key (a window that holds it is not sent it again).
_sent_texture: tuple[str, NDArray[np.uint8]] | None = None
_texture_keys = itertools.count(1)
#: What a model carries in place of a texture the window has already.
_NO_TEXTURE = np.zeros((1, 1, 4), dtype=np.uint8)


def build_task(
    report: Report,
    path: Path,
    settings: DigitizeSettings,
    with_preview: bool = True,
    texture_key: str = "",
) -> BuiltScan:
    """Digitize the scan at `path` (:func:`leafstudio.digitize.build.build_leaf`).

    Geometry only: the leaf's motion parameters are the window's, never sent here. The scan's
    display preview is made here too when `with_preview` (the window has none of this scan
    yet), so the GUI thread does not decode a large scan when the leaf arrives. The builds
    are the worker's :class:`~leafstudio.digitize.rebuild.Rebuilder`'s: digitizing the scan
    again with a moved landmark takes tens of milliseconds, not a whole build. The texture
    (tens of MB from a large scan) is not sent back when it is the one last sent, under
    `texture_key`, which the window says it holds (:class:`BuiltScan`).
    """
    model = _REBUILDER.build_leaf(
        path,
        dpi=settings.dpi,
        px_per_cm=settings.px_per_cm,
        pick=settings.pick,
        tolerance_mm=settings.tolerance_mm,
        progress=report,
        full_resolution=settings.full_resolution,
        corrections=settings.corrections,
    )
    preview: ScanPreview | None = None
    if with_preview:
        try:
            preview = scan_preview(path)
        except OSError:
            preview = None
    global _sent_texture
    rgba = model.texture_rgba
    if (
        texture_key
        and _sent_texture is not None
        and _sent_texture[0] == texture_key
        and _same_pixels(_sent_texture[1], rgba)
    ):
        bare = dataclasses.replace(model, texture_rgba=_NO_TEXTURE)
        return BuiltScan(bare, preview, texture_key, texture_sent=False)
    _sent_texture = (f"{os.getpid()}-{next(_texture_keys)}", rgba)
    return BuiltScan(model, preview, _sent_texture[0])


def _same_pixels(a: NDArray[np.uint8], b: NDArray[np.uint8]) -> bool:
    """Whether two textures are the same image (compared 8 bytes at a time)."""
    if a is b:
        return True
    if a.shape != b.shape:
        return False
    if a.size % 8 or not (a.flags.c_contiguous and b.flags.c_contiguous):
        return bool(np.array_equal(a, b))
    return bool(np.array_equal(a.reshape(-1).view(np.uint64), b.reshape(-1).view(np.uint64)))


def still_task(
    report: Report,
    model: LeafModel,
    path: Path,
    t_s: float,
    size: tuple[int, int],
    camera: Any,
    samples: int,
) -> Path:
    """Render the leaf at `t_s` seen by `camera` to a PNG file (own EGL context).

    The blade bends and the leaf moves in its wind as the view shows it (the model's own
    ``deform`` and ``wind``, :func:`~leafstudio.render_cli.living_options`).
    """
    from leafstudio.render.offscreen import render_still, write_png
    from leafstudio.render_cli import living_options

    report(0.1, "Rendering still…")
    living = living_options(model, seconds=1.0, fps=1.0, loop=False)
    image = render_still(
        model,
        t_s,
        size,
        samples=samples,
        camera=camera,
        deform=living["deform"],
        wind=living["wind"],
    )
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
    loop: bool = False,
) -> Path:
    """Render `seconds` of the motion to an MP4 or GIF file, reporting each frame.

    As the view shows it (the model's own ``deform`` and ``wind``); with `loop`, a seamless
    loop of `seconds` (``seconds * fps`` whole frames).
    """
    from leafstudio.render.offscreen import render_clip
    from leafstudio.render_cli import living_options

    def frames(done: int, total: int) -> None:
        report(done / total, f"Rendering frame {done} of {total}")

    living = living_options(model, seconds=seconds, fps=fps, loop=loop)
    render_clip(
        model,
        seconds,
        fps,
        size,
        path,
        samples=samples,
        camera=camera,
        progress=frames,
        deform=living["deform"],
        wind=living["wind"],
        loop_s=living["loop_s"],
    )
    return Path(path)
