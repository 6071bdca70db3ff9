"""What the user corrected by hand on a scan: :class:`Corrections`, kept as data in the model.

No digitizer is right on every scan; the user fixes what it found (moves a landmark, edits
the outline, paints "leaf" or "not leaf", excludes a colour card), and the fixes are stored
with the model so that a fresh digitization of the same scan, by this version or a later
one, can apply them again (:func:`leafstudio.digitize.corrections.apply_to_mask` and the
``--corrections`` option of ``leafstudio digitize``).

Everything is in the scan's own pixels, ``(row, col)`` like
:class:`~leafstudio.model.records.Landmarks`, and belongs to a scan of one size
(:attr:`Corrections.scan_size_px`): corrections made on another image size are refused by
:meth:`Corrections.check_fits`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from leafstudio.model._arrays import FloatArray, finite_points, image_point

__all__ = [
    "LANDMARK_NAMES",
    "MAX_CORRECTION_ITEMS",
    "MAX_POLYGON_POINTS",
    "STROKE_KINDS",
    "Corrections",
    "CorrectionsMismatchError",
    "Stroke",
]

#: The landmarks a user may move: the blade's tip, the blade-petiole junction and the
#: petiole's free end (the base).
LANDMARK_NAMES: tuple[str, ...] = ("tip", "junction", "base")
#: What a brush stroke says of the pixels under it.
STROKE_KINDS: tuple[str, ...] = ("leaf", "not_leaf")
#: Most strokes, or exclusion regions, one model holds (a file can't hold a novel here).
MAX_CORRECTION_ITEMS = 10_000
#: Most points of one polygon (a stroke's outline, an exclusion region, the outline).
MAX_POLYGON_POINTS = 100_000


class CorrectionsMismatchError(ValueError):
    """Corrections made on a scan of another size than the one they are applied to."""


def _polygon(value: ArrayLike, name: str) -> FloatArray:
    points = finite_points(value, name, 2, min_rows=3)
    if points.shape[0] > MAX_POLYGON_POINTS:
        raise ValueError(f"{name}: at most {MAX_POLYGON_POINTS} points, got {points.shape[0]}")
    return points


@dataclass(frozen=True, eq=False)
class Stroke:
    """One brush stroke: the area it painted, as a polygon in scan pixels ``(row, col)``.

    Parameters
    ----------
    kind : {"leaf", "not_leaf"}
        ``"leaf"`` adds the pixels to the leaf (a torn margin, a pale patch); ``"not_leaf"``
        takes them out of every leaf (tape, a label, a shadow, a touching object).
    polygon_px : ndarray, shape (N, 2), N >= 3
        The painted area's outline.
    """

    kind: Literal["leaf", "not_leaf"]
    polygon_px: FloatArray

    def __post_init__(self) -> None:
        if self.kind not in STROKE_KINDS:
            raise ValueError(f"kind: must be one of {list(STROKE_KINDS)}, got {self.kind!r}")
        object.__setattr__(self, "polygon_px", _polygon(self.polygon_px, "polygon_px"))

    def same_as(self, other: Stroke) -> bool:
        """Whether `other` paints the same pixels the same way (arrays compared exactly)."""
        return self.kind == other.kind and np.array_equal(self.polygon_px, other.polygon_px)


@dataclass(frozen=True, eq=False)
class Corrections:
    """The hand corrections of one leaf of one scan.

    Parameters
    ----------
    scan_size_px : (rows, cols)
        The size of the scan they were made on.
    landmarks_px : dict of str to (row, col), optional
        Moved landmarks, by name in :data:`LANDMARK_NAMES`; the digitizer's own are kept for
        the others.
    strokes : tuple of Stroke, optional
        Brush strokes, in the order they were painted (a later stroke wins where two overlap).
    exclusions_px : tuple of ndarray, optional
        Regions (polygons, ``(N, 2)`` row/col) that are never leaf in any build of this scan:
        a colour card, a ruler, a label block.
    outline_px : ndarray, shape (M, 2), optional
        The outer outline as the user edited it (vertices dragged, inserted or deleted);
        ``None`` keeps the digitizer's.
    """

    scan_size_px: tuple[int, int]
    landmarks_px: dict[str, tuple[float, float]] = field(default_factory=dict)
    strokes: tuple[Stroke, ...] = ()
    exclusions_px: tuple[FloatArray, ...] = ()
    outline_px: FloatArray | None = None

    def __post_init__(self) -> None:
        size = tuple(self.scan_size_px)
        if (
            len(size) != 2
            or not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) for n in size)
            or min(size) < 1
        ):
            raise ValueError(f"scan_size_px: must be two positive integers, got {size!r}")
        object.__setattr__(self, "scan_size_px", (int(size[0]), int(size[1])))
        landmarks = dict(self.landmarks_px)
        for name in landmarks:
            if name not in LANDMARK_NAMES:
                raise ValueError(f"landmarks_px: unknown landmark {name!r}")
            landmarks[name] = image_point(landmarks[name], f"landmarks_px.{name}")
        object.__setattr__(self, "landmarks_px", landmarks)
        strokes = tuple(self.strokes)
        if not all(isinstance(s, Stroke) for s in strokes):
            raise ValueError("strokes: must be Stroke records")
        exclusions = tuple(
            _polygon(p, f"exclusions_px[{i}]") for i, p in enumerate(self.exclusions_px)
        )
        for name, items in (("strokes", strokes), ("exclusions_px", exclusions)):
            if len(items) > MAX_CORRECTION_ITEMS:
                raise ValueError(f"{name}: at most {MAX_CORRECTION_ITEMS}, got {len(items)}")
        object.__setattr__(self, "strokes", strokes)
        object.__setattr__(self, "exclusions_px", exclusions)
        if self.outline_px is not None:
            object.__setattr__(self, "outline_px", _polygon(self.outline_px, "outline_px"))

    @property
    def empty(self) -> bool:
        """Whether nothing was corrected."""
        return not (self.landmarks_px or self.strokes or self.exclusions_px) and (
            self.outline_px is None
        )

    @property
    def changes_mask(self) -> bool:
        """Whether the corrections change which pixels are leaf (strokes or exclusions)."""
        return bool(self.strokes or self.exclusions_px)

    def check_fits(self, size_px: tuple[int, int], source: str) -> None:
        """Raise :class:`CorrectionsMismatchError` unless they were made on a scan of `size_px`.

        Parameters
        ----------
        size_px : (rows, cols)
            The size of the scan they are to be applied to.
        source : str
            Where the corrections come from (a file name), for the message.
        """
        if tuple(size_px) != self.scan_size_px:
            made = f"{self.scan_size_px[1]} x {self.scan_size_px[0]} px"
            here = f"{size_px[1]} x {size_px[0]} px"
            raise CorrectionsMismatchError(
                f"{source}: the corrections were made on a {made} scan, this one is {here}"
            )

    def same_as(self, other: Corrections) -> bool:
        """Whether `other` holds the same corrections (arrays compared exactly)."""

        def same_arrays(a: tuple[FloatArray, ...], b: tuple[FloatArray, ...]) -> bool:
            return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))

        outlines = (self.outline_px is None) == (other.outline_px is None) and (
            self.outline_px is None
            or other.outline_px is None
            or np.array_equal(self.outline_px, other.outline_px)
        )
        return (
            self.scan_size_px == other.scan_size_px
            and self.landmarks_px == other.landmarks_px
            and len(self.strokes) == len(other.strokes)
            and all(a.same_as(b) for a, b in zip(self.strokes, other.strokes, strict=True))
            and same_arrays(self.exclusions_px, other.exclusions_px)
            and outlines
        )
