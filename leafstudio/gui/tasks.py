"""What the worker process runs (see :mod:`leafstudio.gui.worker`); no Qt here.

Each task takes ``report(fraction, stage)`` first, then its arguments, all picklable.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from leafstudio.digitize.build import build_leaf
from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams

Report = Callable[[float, str], None]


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
    """

    dpi: float | None = None
    px_per_cm: float | None = None
    tolerance_mm: float | None = None
    pick: tuple[float, float] | None = None


def build_task(
    report: Report, path: Path, settings: DigitizeSettings, motion: MotionParams | None
) -> LeafModel:
    """Digitize the scan at `path` (:func:`leafstudio.digitize.build.build_leaf`)."""
    return build_leaf(
        path,
        dpi=settings.dpi,
        px_per_cm=settings.px_per_cm,
        pick=settings.pick,
        tolerance_mm=settings.tolerance_mm,
        motion=motion,
        progress=report,
    )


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
