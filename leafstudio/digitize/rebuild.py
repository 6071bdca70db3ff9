"""Rebuilding one scan's leaf after each edit, redoing only what the edit changes.

The application digitizes a scan again after every correction (a moved landmark, a brush
stroke, an edited outline) and every changed setting. :class:`Rebuilder` is
:func:`~leafstudio.digitize.build.build_leaf` with a memory of its last build: the scan as
read and segmented, the region picked and corrected, the scale, the petiole split as found,
the outline, mesh and texture are kept under the inputs they came from, and a rebuild takes
what it can. A moved tip, junction or base changes only the landmarks and what follows from
them (the axis, the lengths, the frame and the petiole), so its rebuild skips reading,
segmenting, the scale, the split, the outline and the texture. The model is the one
:func:`build_leaf` makes of the same inputs, to the bit.
"""

from __future__ import annotations

import threading

from leafstudio.digitize._stage_keys import StageMemo
from leafstudio.digitize.build import Progress, ScanInput, _build_leaf, _Options
from leafstudio.model import Corrections, LeafModel
from leafstudio.motion import MotionParams

__all__ = ["Rebuilder"]


class Rebuilder:
    """:func:`~leafstudio.digitize.build.build_leaf` that keeps its last build's stages.

    It holds the last scan read (its pixels, a few bytes per pixel), until :meth:`forget`.
    A file is known again by its path, identity, size and modification time: one changed
    on disk is read again. Arrays and read :class:`~leafstudio.digitize.read.Scan` objects
    are built afresh each time. Thread-safe: builds are made one at a time.

    Examples
    --------
    >>> from leafstudio.paths import samples_dir
    >>> rebuild = Rebuilder()
    >>> first = rebuild.build_leaf(samples_dir() / "cornus_sample_scan.png")
    >>> again = rebuild.build_leaf(samples_dir() / "cornus_sample_scan.png")  # reused
    >>> bool((first.mesh.vertices_cm == again.mesh.vertices_cm).all())
    True
    """

    def __init__(self) -> None:
        self._memo = StageMemo()
        self._lock = threading.Lock()

    def build_leaf(
        self,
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
        """:func:`~leafstudio.digitize.build.build_leaf` with the same arguments and result."""
        options = _Options(dpi, px_per_cm, pick, tolerance_mm, full_resolution, reference_square_cm)
        with self._lock:
            # (A build that fails keeps the stages it finished: each is whole, and right for
            # its own key.)
            return _build_leaf(
                image_or_path,
                options,
                motion=motion,
                progress=progress,
                corrections=corrections,
                memo=self._memo,
            )

    def forget(self) -> None:
        """Drop what the last build kept (the scan's pixels among it)."""
        with self._lock:
            self._memo.clear()
