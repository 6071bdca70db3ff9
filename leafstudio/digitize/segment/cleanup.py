"""Clean-up of the leaf rule's mask (package notes, step 4).

Edge strips cleared, components found (dust below the minimum area dropped), and holes
filled that are not bed-coloured or are pin-holes of noise. Names with a leading underscore
are for the other modules of :mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from leafstudio.digitize.imaging import fill_holes as _fill_holes
from leafstudio.digitize.segment.foreground import _Thresholds

__all__ = [
    "PINHOLE_FRACTION",
    "_clear_edge_strips",
    "_components",
    "_fill_false_holes",
    "_fill_holes",
    "_fill_pinholes",
    "_tight",
]

#: Enclosed holes smaller than this fraction of the image are noise, and are filled.
PINHOLE_FRACTION: Final[float] = 2e-6

_EDGE_BAND_FRACTION: Final[float] = 0.15  # how far in edge strips are looked for
_EDGE_ROW_FILL: Final[float] = 0.6  # a border row this full of "leaf" is an edge strip


def _clear_edge_strips(fg: NDArray[np.bool_]) -> None:
    """Clear scanner-lid edges, tape and frames: border rows/columns almost all "leaf".

    From each edge inwards (at most :data:`_EDGE_BAND_FRACTION` of the image), the run of
    rows whose fill — smoothed over ~0.5 % of the image, so a thin bright seam does not stop
    the scan — exceeds :data:`_EDGE_ROW_FILL` is cleared, if it starts at the edge. A leaf
    that merely touches the border covers far less of the border rows than that.
    """
    height, width = fg.shape
    depth_r = max(1, round(_EDGE_BAND_FRACTION * height))
    depth_c = max(1, round(_EDGE_BAND_FRACTION * width))

    def count(band: NDArray[np.bool_], axis: int) -> NDArray[np.int32]:
        """Pixels set along each row (axis 1) or column (axis 0) of ``band``."""
        view = np.ascontiguousarray(band).view(np.uint8)
        counts = cv2.reduce(view, axis, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
        return np.asarray(counts, dtype=np.int32).ravel()

    sides = (
        (count(fg[:depth_r], 1) / width, height, "top"),
        (count(fg[-depth_r:], 1)[::-1] / width, height, "bottom"),
        (count(fg[:, :depth_c], 0) / height, width, "left"),
        (count(fg[:, -depth_c:], 0)[::-1] / height, width, "right"),
    )
    for fill, extent, side in sides:
        window = max(3, round(0.005 * extent))
        smooth = ndimage.uniform_filter1d(fill.astype(np.float64), window, mode="nearest")
        over = (fill > _EDGE_ROW_FILL) | (smooth > _EDGE_ROW_FILL)
        start = max(2, round(0.01 * extent))
        if not over[:start].any():
            continue
        first = int(np.argmax(over))
        below = np.flatnonzero(~over[first:])
        last = len(over) if below.size == 0 else first + int(below[0])
        if side == "top":
            fg[:last] = False
        elif side == "bottom":
            fg[height - last :] = False
        elif side == "left":
            fg[:, :last] = False
        else:
            fg[:, width - last :] = False


def _components(
    fg: NDArray[np.bool_], factor: int, min_area: int
) -> list[tuple[NDArray[np.bool_], int, int]]:
    """The 8-connected components of ``fg`` of at least ``min_area`` pixels.

    Each as ``(crop, row, col)``: its pixels in its bounding box, and the box's corner; in
    the order of their first pixel in raster order. On a large scan (``factor`` > 1) the
    components are first found on a copy reduced by ``factor`` ("any pixel set"), whose
    components each hold whole full-resolution ones: the many too small to keep (dust) are
    dropped there, and only the rest is labelled at full resolution.
    """
    height, width = fg.shape
    found: list[tuple[NDArray[np.bool_], int, int]] = []
    if factor == 1:
        return _labelled(fg.view(np.uint8), min_area)
    f = factor
    # Block maxima: a dilation by the block anchored at its corner, every f-th pixel.
    block = np.ones((f, f), np.uint8)
    pooled = np.ascontiguousarray(cv2.dilate(fg.view(np.uint8), block, anchor=(0, 0))[::f, ::f])
    count, labels, stats, _ = cv2.connectedComponentsWithStats(pooled, connectivity=8)
    for index in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[index])
        if area * f * f < min_area:
            continue  # fewer pixels than min_area even if every one were set
        y0, y1, x0, x1 = y * f, min((y + h) * f, height), x * f, min((x + w) * f, width)
        footprint = cv2.resize(
            (labels[y : y + h, x : x + w] == index).view(np.uint8),
            None,
            fx=f,
            fy=f,
            interpolation=cv2.INTER_NEAREST,
        )[: y1 - y0, : x1 - x0]
        sub = np.asarray(cv2.bitwise_and(fg[y0:y1, x0:x1].view(np.uint8), footprint), np.uint8)
        for crop, sy, sx in _labelled(sub, min_area):
            found.append((crop, y0 + sy, x0 + sx))
    # Raster order of each component's first pixel, as a full-resolution labelling gives.
    found.sort(key=lambda item: (item[1], item[2] + int(np.argmax(item[0][0]))))
    return found


def _labelled(mask: NDArray[np.uint8], min_area: int) -> list[tuple[NDArray[np.bool_], int, int]]:
    """The 8-connected components of at least ``min_area`` pixels: ``(crop, row, col)``.

    Labelling with statistics costs several times labelling alone; with few components
    (a leaf and a speck or two next to it), each is measured on its own instead.
    """
    n, labels = cv2.connectedComponents(mask, connectivity=8)
    out: list[tuple[NDArray[np.bool_], int, int]] = []
    if n > 8:
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        for k in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[k])
            if area >= min_area:
                out.append((labels[y : y + h, x : x + w] == k, y, x))
        return out
    for k in range(1, n):
        one = (labels == k).view(np.uint8) if n > 2 else mask
        if cv2.countNonZero(one) >= min_area:
            x, y, w, h = cv2.boundingRect(one)
            out.append((one[y : y + h, x : x + w] > 0, y, x))
    return out


def _fill_false_holes(
    crop: NDArray[np.bool_],
    chroma: NDArray[np.uint8],
    dark: NDArray[np.uint8],
    cuts: _Thresholds,
    max_pinhole: int,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Fill a component's enclosed "holes" that are not bed-coloured, and its pin-holes.

    A real hole in a blade shows the bed through it. An enclosed patch that is clearly not
    bed colour on average — a lesion, a pale spot, a vein just under the chroma cut — is leaf.
    Returns the component and its outline's interior (every hole filled).
    """
    filled = _fill_holes(crop)
    holes = filled ^ crop  # crop lies in filled
    pixels = np.flatnonzero(holes)
    if pixels.size == 0:
        return crop, filled
    count, labels = cv2.connectedComponents(holes.view(np.uint8), connectivity=4)  # bed: 4-conn.
    which = np.asarray(labels, dtype=np.intp).ravel()[pixels]
    sizes = np.bincount(which, minlength=count).astype(np.float64)
    sizes[0] = 1.0
    mean_chroma = np.bincount(which, weights=chroma.ravel()[pixels], minlength=count) / sizes
    mean_dark = np.bincount(which, weights=dark.ravel()[pixels], minlength=count) / sizes
    fill = (mean_chroma > cuts.chroma_base) | (mean_dark > cuts.dark_weak) | (sizes <= max_pinhole)
    fill[0] = False
    out = crop.copy()
    out.ravel()[pixels[fill[which]]] = True
    return out, filled


def _fill_pinholes(
    crop: NDArray[np.bool_], max_pinhole: int
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """:func:`_fill_false_holes` without colours: only the pin-holes are filled.

    Holes of ``max_pinhole`` pixels or fewer; a silhouette's other holes are real.
    """
    filled = _fill_holes(crop)
    holes = filled ^ crop
    pixels = np.flatnonzero(holes)
    if pixels.size == 0:
        return crop, filled
    count, labels = cv2.connectedComponents(holes.view(np.uint8), connectivity=4)
    which = np.asarray(labels, dtype=np.intp).ravel()[pixels]
    small = np.bincount(which, minlength=count) <= max_pinhole
    small[0] = False
    out = crop.copy()
    out.ravel()[pixels[small[which]]] = True
    return out, filled


def _tight(crop: NDArray[np.bool_]) -> tuple[NDArray[np.bool_], tuple[int, int]]:
    """``crop`` trimmed to its True pixels, and the (row, col) offset of the trim."""
    rows = np.flatnonzero(crop.any(axis=1))
    cols = np.flatnonzero(crop.any(axis=0))
    r0, r1, c0, c1 = int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1
    return crop[r0:r1, c0:c1], (r0, c0)
