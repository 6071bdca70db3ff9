"""Exact anti-aliased rasterisation of polygons: the pixel coverage behind every truth mask.

Rings are (n, 2) arrays of continuous (row, col) pixel coordinates, pixel (i, j) being the
unit square centred on (i, j) (see :mod:`leafstudio.testing`). Coverage is exact along columns
and sampled on ``subrows`` horizontal lines per pixel row (16 by default).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Final

import numpy as np
from numpy.typing import NDArray
from shapely.geometry import Polygon  # type: ignore[import-untyped, unused-ignore]

__all__ = ["coverage", "coverage_of", "max_coverage_windowed"]

FloatArray = NDArray[np.float64]
Float32Array = NDArray[np.float32]

_SUBROWS: Final = 16  # sub-rows per pixel row in the coverage rasteriser


def coverage(
    rings: Sequence[FloatArray], shape: tuple[int, int], subrows: int = _SUBROWS
) -> Float32Array:
    """Fraction of each pixel covered by the region the rings bound (even-odd rule).

    Along each of ``subrows`` horizontal sample lines per pixel row, the region's spans are
    found exactly and each pixel receives the exact length of span inside it; the sample lines
    are then averaged. Rings are (n, 2) (row, col) arrays, closed implicitly.
    """
    height, width = shape
    ks: list[NDArray[np.int64]] = []
    xs: list[FloatArray] = []
    n_sub = height * subrows
    for ring in rings:
        r0, c0 = ring[:, 0], ring[:, 1]
        r1, c1 = np.roll(r0, -1), np.roll(c0, -1)
        lo, hi = np.minimum(r0, r1), np.maximum(r0, r1)
        # Sub-row k has its centre at row -0.5 + (k + 0.5) / subrows; an edge covers the
        # sub-rows whose centres lie in [lo, hi) (the half-open rule counts shared vertices once).
        k_lo = np.clip(np.ceil((lo + 0.5) * subrows - 0.5), 0, n_sub).astype(np.int64)
        k_hi = np.clip(np.ceil((hi + 0.5) * subrows - 0.5), 0, n_sub).astype(np.int64)
        counts = np.maximum(k_hi - k_lo, 0)
        total = int(counts.sum())
        if total == 0:
            continue
        edge = np.repeat(np.arange(len(r0)), counts)
        offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
        k = k_lo[edge] + offsets
        y = -0.5 + (k + 0.5) / subrows
        t = (y - r0[edge]) / (r1[edge] - r0[edge])
        ks.append(k)
        xs.append(c0[edge] + t * (c1[edge] - c0[edge]))
    out = np.zeros((height, width), dtype=np.float32)
    if not ks:
        return out
    k = np.concatenate(ks)
    x = np.concatenate(xs)
    order = np.lexsort((x, k))
    k, x = k[order], x[order]
    k_a, x_a, x_b = k[0::2], x[0::2], x[1::2]
    # Exact 1-D coverage of each span [x_a, x_b] by a difference array: the part of pixel j
    # left of a point p is clip(p + 0.5 - j, 0, 1).
    stride = width + 2
    row = k_a // subrows
    idx_parts: list[NDArray[np.int64]] = []
    val_parts: list[FloatArray] = []
    for point, sign in ((x_b, 1.0), (x_a, -1.0)):
        p = np.clip(point, -0.5, width - 0.5) + 0.5
        j = np.floor(p).astype(np.int64)
        f = p - j
        idx_parts += [row * stride + j, row * stride + j + 1]
        val_parts += [sign * (f - 1.0), sign * -f]
    diff = np.bincount(
        np.concatenate(idx_parts),
        weights=np.concatenate(val_parts) / subrows,
        minlength=height * stride,
    ).reshape(height, stride)
    np.clip(np.cumsum(diff, axis=1)[:, :width], 0.0, 1.0, out=out)
    return out


def _polygon_rings(geometry: Polygon) -> list[FloatArray]:
    """Exterior and interior rings of a (multi)polygon as (n, 2) arrays, not closed."""
    rings: list[FloatArray] = []
    for part in getattr(geometry, "geoms", [geometry]):
        for ring in [part.exterior, *part.interiors]:
            rings.append(np.asarray(ring.coords, dtype=np.float64)[:-1])
    return rings


def coverage_of(geometry: Polygon, shape: tuple[int, int]) -> Float32Array:
    """Fraction of each pixel covered by a (multi)polygon in (row, col) pixel coordinates.

    Parameters
    ----------
    geometry : shapely Polygon or MultiPolygon
        The region; its interior rings are holes.
    shape : tuple of int
        ``(height, width)`` of the image.

    Returns
    -------
    ndarray of float32, shape ``shape``
        Coverage in [0, 1], as :func:`coverage` computes it.
    """
    return coverage(_polygon_rings(geometry), shape)


def max_coverage_windowed(
    geometries: Sequence[tuple[Polygon, float]], shape: tuple[int, int]
) -> Float32Array:
    """Maximum of many small polygons' weighted coverages, each rasterised in its own window."""
    out = np.zeros(shape, dtype=np.float32)
    height, width = shape
    for geometry, weight in geometries:
        min_r, min_c, max_r, max_c = geometry.bounds
        r0, c0 = max(0, math.floor(min_r) - 1), max(0, math.floor(min_c) - 1)
        r1, c1 = min(height, math.ceil(max_r) + 2), min(width, math.ceil(max_c) + 2)
        if r1 <= r0 or c1 <= c0:
            continue
        rings = [ring - np.array([r0, c0]) for ring in _polygon_rings(geometry)]
        tile = coverage(rings, (r1 - r0, c1 - c0))
        np.maximum(out[r0:r1, c0:c1], weight * tile, out=out[r0:r1, c0:c1])
    return out
