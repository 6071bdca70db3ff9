"""The user's moved landmarks applied to a petiole split (issue 15: tip, junction, base).

:func:`moved_split` returns a :class:`~leafstudio.digitize.petiole.PetioleSplit` with the
landmarks of :attr:`Corrections.landmarks_px <leafstudio.model.corrections.Corrections>`
put where the user dragged them, and what follows from them made again:

* **tip**: the midrib runs junction -> tip; the blade's length is that distance and its
  width the blade outline's extent across it.
* **base**: the petiole's centreline starts there, joined straight to the nearest point of
  the centreline found (the part before it dropped); without a petiole the base is the
  blade's base, and the junction moves with it (a stub, a petiole shorter than
  :data:`STUB_FRACTION` of the blade, is dropped: it was found where the base is not; a
  longer petiole keeps its junction).
* **junction**: the centreline ends there, cut at (or extended straight from) its nearest
  point; without a petiole, a straight petiole from the base to it is made.

Widths along a made or extended piece are the tissue's local width (twice its distance to
the background); where the line runs off the tissue (a landmark dropped beside a thin
petiole) it keeps the width next to that stretch. The axis doubt is cleared: the user has
placed the axis. Points come in scan pixels and are mapped to the split's own (the working
copy's neighbourhood box).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize._landmarks import _boundary_points, _length_width
from leafstudio.digitize.petiole import PetioleSplit
from leafstudio.digitize.work import to_working_px

__all__ = ["STUB_FRACTION", "moved_split", "to_split_px"]

FloatArray = NDArray[np.float64]

#: A petiole shorter than this fraction of the blade's length is dropped when its base moves.
STUB_FRACTION = 0.1


def to_split_px(
    point_scan: tuple[float, float], factor: int, origin_px: tuple[int, int]
) -> FloatArray:
    """A scan ``(row, col)`` in the split's pixels: the working copy's, less the box's origin."""
    return to_working_px(point_scan, factor) - np.asarray(origin_px, dtype=np.float64)


def _straight(a: FloatArray, b: FloatArray) -> FloatArray:
    """Points from `a` to `b` about one pixel apart, both ends included."""
    n = max(2, int(np.ceil(float(np.hypot(*(b - a))))) + 1)
    return np.linspace(a, b, n)


def _local_widths(points: FloatArray, tissue: NDArray[np.bool_]) -> FloatArray:
    """Twice the distance from each point to the background (0 off the tissue)."""
    distance = cv2.distanceTransform(tissue.view(np.uint8), cv2.DIST_L2, 3)
    rows = np.clip(np.rint(points[:, 0]).astype(int), 0, tissue.shape[0] - 1)
    cols = np.clip(np.rint(points[:, 1]).astype(int), 0, tissue.shape[1] - 1)
    return np.asarray(2.0 * distance[rows, cols], dtype=np.float64)


def _bridged(widths: FloatArray) -> FloatArray:
    """Widths with the points off the tissue given their neighbours' (1 px if all are off).

    A base or junction dropped a little off the petiole (a thin stalk is hard to hit) makes
    a stretch of line over the background, of width 0; the petiole keeps the width it has
    on either side of that stretch instead.
    """
    on = widths > 0
    if on.all():
        return widths
    if not on.any():
        return np.ones_like(widths)
    at = np.arange(len(widths), dtype=np.float64)
    return np.interp(at, at[on], widths[on])


def _arc(points: FloatArray) -> float:
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T))) if len(points) > 1 else 0.0


def _nearest(points: FloatArray, p: FloatArray) -> int:
    return int(np.argmin(np.hypot(*(points - p).T)))


def _petiole(
    split: PetioleSplit, base: FloatArray, junction: FloatArray, tissue: NDArray[np.bool_]
) -> tuple[FloatArray, FloatArray]:
    """The centreline from `base` to `junction` and its widths, keeping the found stretch."""
    line = np.asarray(split.centreline_px, dtype=np.float64)
    widths = np.asarray(split.width_profile_px, dtype=np.float64)
    if not split.present or len(line) < 2:
        path = _straight(base, junction)
        return path, _local_widths(path, tissue)
    start, end = _nearest(line, base), _nearest(line, junction)
    if end <= start:  # the junction put before the base along the petiole: a straight one
        path = _straight(base, junction)
        return path, _local_widths(path, tissue)
    head = _straight(base, line[start])[:-1]
    tail = _straight(line[end], junction)[1:]
    path = np.concatenate([head, line[start : end + 1], tail])
    found = widths[start : end + 1]
    return path, np.concatenate([_local_widths(head, tissue), found, _local_widths(tail, tissue)])


def moved_split(
    split: PetioleSplit,
    landmarks_scan: dict[str, tuple[float, float]],
    factor: int,
    origin_px: tuple[int, int],
) -> PetioleSplit:
    """`split` with the user's landmarks (scan pixels, by name) and what follows from them.

    Parameters
    ----------
    split : PetioleSplit
        As found, in the pixels of the working copy's box at `origin_px`.
    landmarks_scan : dict of str to (row, col)
        ``"tip"``, ``"junction"``, ``"base"`` (any of them) in scan pixels.
    factor : int
        The working copy's reduction from the scan.
    origin_px : (row, col)
        The box's first pixel in the working copy.

    Returns
    -------
    PetioleSplit
        `split` itself when no landmark was moved.
    """
    if not landmarks_scan:
        return split

    def moved(name: str, old: tuple[float, float]) -> FloatArray:
        if name in landmarks_scan:
            return to_split_px(landmarks_scan[name], factor, origin_px)
        return np.asarray(old, dtype=np.float64)

    tip = moved("tip", split.tip_px)
    base = moved("base", split.base_px)
    stub = not split.present or split.length_px < STUB_FRACTION * split.blade_length_px
    if "junction" in landmarks_scan or not stub or "base" not in landmarks_scan:
        junction = moved("junction", split.junction_px)
    else:  # no petiole, or a stub found at the wrong end: the base is the blade's
        junction = base
    tissue = split.blade_mask | split.petiole_mask
    has_petiole = bool(np.hypot(*(junction - base)) >= 1.0)
    if has_petiole:
        line, widths = _petiole(split, base, junction, tissue)
        widths = _bridged(widths)
        n = len(widths)
        k = max(1, round(0.15 * n))
        base_w, top_w = float(np.median(widths[:k])), float(np.median(widths[-k:]))
        mean_w = float(np.mean(widths))
    else:
        line, widths = np.zeros((0, 2)), np.zeros(0)
        base_w = top_w = mean_w = 0.0
    axis = tip - junction
    norm = float(np.hypot(*axis))
    axis = axis / norm if norm > 0 else np.array([-1.0, 0.0])
    boundary = _boundary_points(split.blade_mask)
    blade_length, blade_width = _length_width(boundary, junction, tip, axis)

    def frozen(a: FloatArray) -> FloatArray:
        out = np.array(a, dtype=np.float64)
        out.flags.writeable = False
        return out

    return dataclasses.replace(
        split,
        present=has_petiole,
        base_px=(float(base[0]), float(base[1])),
        junction_px=(float(junction[0]), float(junction[1])),
        tip_px=(float(tip[0]), float(tip[1])),
        centreline_px=frozen(line),
        width_profile_px=frozen(widths),
        length_px=_arc(line),
        mean_width_px=mean_w,
        base_width_px=base_w,
        top_width_px=top_w,
        midrib_px=frozen(np.stack([junction, tip])),
        blade_length_px=blade_length,
        blade_width_px=blade_width,
        axis_doubt=None,
    )
