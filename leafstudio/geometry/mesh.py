"""Meshes: the blade as a quality triangulation of its outline, the petiole as a tube.

The paper drew the blade as one GL polygon through the boundary points, which is only right
for a convex outline; a leaf's outline is concave, lobed and serrated, and it will bend. So
the blade is a *constrained conforming Delaunay* triangulation (Shewchuk's Triangle): every
triangle lies inside the outline, none in a hole, the triangles tile the polygon exactly,
and interior Steiner vertices keep the triangles well shaped (minimum angle) and small
(maximum area), so the mesh can later be bent smoothly.

The petiole is the paper's ``gluCylinder(base, top, height, slices, stacks)``, generalised
to follow a curved centreline with parallel-transport (rotation-minimising) frames.

Pure numpy + Triangle: no OpenCV, Qt or GL.
"""

from __future__ import annotations

import math

import numpy as np
import triangle
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import Polygon

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int32]

#: Interior vertex count the default ``max_edge`` aims at (boundary vertices come on top).
DEFAULT_TARGET_VERTICES = 1000
#: Triangle's minimum-angle quality bound (degrees); 30 is safe (Triangle guarantees
#: termination up to about 33.8 degrees).
DEFAULT_MIN_ANGLE_DEG = 30.0

__all__ = [
    "DEFAULT_MIN_ANGLE_DEG",
    "DEFAULT_TARGET_VERTICES",
    "default_max_edge",
    "petiole_tube",
    "triangle_areas",
    "triangulate_lamina",
]


def triangle_areas(vertices: ArrayLike, triangles: ArrayLike) -> FloatArray:
    """Signed areas (T,) of 2-D triangles; positive when counter-clockwise in their coordinates."""
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return np.asarray(
        0.5
        * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])),
        dtype=np.float64,
    )


def default_max_edge(area: float, target_vertices: int = DEFAULT_TARGET_VERTICES) -> float:
    """The ``max_edge`` that gives about `target_vertices` interior vertices over `area`.

    An equilateral mesh of edge L has about one vertex per ``sqrt(3)/2 L^2``; Triangle's
    refined triangles average roughly half of the maximum area allowed, hence the factor.
    """
    if not (area > 0.0 and target_vertices > 0):
        raise ValueError("area and target_vertices must be > 0")
    return math.sqrt(area / (target_vertices * math.sqrt(3.0) / 2.0) * 1.6)


def _rings(polygon: Polygon) -> list[FloatArray]:
    rings = [np.asarray(polygon.exterior.coords, dtype=np.float64)[:-1]]
    rings += [np.asarray(r.coords, dtype=np.float64)[:-1] for r in polygon.interiors]
    return rings


def triangulate_lamina(
    polygon_with_holes: Polygon,
    *,
    max_edge: float | None = None,
    min_angle_deg: float = DEFAULT_MIN_ANGLE_DEG,
) -> tuple[FloatArray, IntArray]:
    """Quality triangulation of a (concave, lobed, serrated) outline with holes.

    Parameters
    ----------
    polygon_with_holes : shapely.Polygon
        A valid polygon, in any 2-D coordinates (typically image ``(row, col)`` px). Its
        interiors are holes: no triangle is made inside them.
    max_edge : float, optional
        Edge length of the largest triangle allowed, in the polygon's units: the area bound
        passed to Triangle is that of an equilateral triangle of this edge. Default:
        :func:`default_max_edge` of the polygon's area (about a thousand interior vertices).
    min_angle_deg : float
        Minimum angle for Triangle's quality refinement (``q``); at most 34.

    Returns
    -------
    vertices2d : ndarray, shape (V, 2), float64
        The polygon's vertices first-come (deduplicated), plus Steiner points on segments and
        in the interior.
    triangles : ndarray, shape (T, 3), int32
        Counter-clockwise in the input coordinates (positive signed area). For ``(row, col)``
        input that is counter-clockwise seen from the leaf frame's +Y.

    Raises
    ------
    ValueError
        For an empty, invalid or non-polygonal input or a bad parameter.

    Notes
    -----
    Triangle is called with ``p`` (triangulate the segments, eat the triangles outside them
    and in the holes), ``q<min_angle>``, ``a<max area>`` and ``Q`` (quiet). Steiner points
    added on boundary segments lie on them, so the triangles tile the polygon: their total
    area equals the polygon's to rounding.

    Examples
    --------
    >>> from shapely.geometry import Polygon
    >>> square = Polygon([(0, 0), (10, 0), (10, 10), (0, 10)], [[(4, 4), (4, 6), (6, 6), (6, 4)]])
    >>> v, t = triangulate_lamina(square, max_edge=2.0)
    >>> round(float(triangle_areas(v, t).sum()), 9)
    96.0
    """
    if not isinstance(polygon_with_holes, Polygon) or polygon_with_holes.is_empty:
        raise ValueError("polygon_with_holes: must be a non-empty shapely Polygon")
    if not polygon_with_holes.is_valid:
        raise ValueError("polygon_with_holes: must be valid (no self-intersection)")
    if not (0.0 < float(min_angle_deg) <= 34.0):
        raise ValueError(f"min_angle_deg: must be in (0, 34], got {min_angle_deg!r}")
    area = float(polygon_with_holes.area)
    edge = default_max_edge(area) if max_edge is None else float(max_edge)
    if not (edge > 0.0 and math.isfinite(edge)):
        raise ValueError(f"max_edge: must be finite and > 0, got {max_edge!r}")
    max_area = math.sqrt(3.0) / 4.0 * edge * edge

    rings = _rings(polygon_with_holes)
    points = np.concatenate(rings)
    segments = []
    base = 0
    for ring in rings:
        k = ring.shape[0]
        i = np.arange(k) + base
        segments.append(np.stack([i, np.roll(i, -1)], axis=1))
        base += k
    # Holes may touch the exterior (or each other) at a vertex: Triangle needs unique points.
    unique, inverse = np.unique(points, axis=0, return_inverse=True)
    seg = inverse.reshape(-1)[np.concatenate(segments)]
    seg = seg[seg[:, 0] != seg[:, 1]]
    seg = np.unique(np.sort(seg, axis=1), axis=0)
    pslg: dict[str, FloatArray | NDArray[np.int64]] = {"vertices": unique, "segments": seg}
    hole_points = [Polygon(r).representative_point() for r in rings[1:]]
    if hole_points:
        pslg["holes"] = np.array([[p.x, p.y] for p in hole_points], dtype=np.float64)

    out = triangle.triangulate(pslg, f"pq{float(min_angle_deg):.6g}a{max_area:.17g}Q")
    vertices = np.ascontiguousarray(out["vertices"], dtype=np.float64)
    tris = np.ascontiguousarray(out["triangles"], dtype=np.int32)
    flip = triangle_areas(vertices, tris) < 0
    tris[flip] = tris[flip][:, ::-1]
    return vertices, tris


def _resample(line: FloatArray, n: int) -> tuple[FloatArray, FloatArray]:
    """`n` points equally spaced in arc length along a polyline, and their arc lengths."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 0])
    line, s = line[keep], s[keep]
    target = np.linspace(0.0, s[-1], n)
    pts = np.stack([np.interp(target, s, line[:, k]) for k in range(3)], axis=1)
    return pts, target


def _tangents(pts: FloatArray) -> FloatArray:
    t = np.gradient(pts, axis=0)
    return np.asarray(t / np.linalg.norm(t, axis=1, keepdims=True), dtype=np.float64)


def _parallel_transport(pts: FloatArray, tangents: FloatArray) -> FloatArray:
    """Rotation-minimising normals by the double-reflection method (Wang et al. 2008)."""
    t0 = tangents[0]
    # Start the frame on +Y (the blade's normal in the leaf frame), or +X for a tube that
    # starts along Y.
    helper = np.array([0.0, 1.0, 0.0]) if abs(t0[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    r = helper - float(helper @ t0) * t0
    r /= np.linalg.norm(r)
    normals = np.empty_like(pts)
    normals[0] = r
    for i in range(pts.shape[0] - 1):
        v1 = pts[i + 1] - pts[i]
        c1 = float(v1 @ v1)
        if c1 <= 0.0:
            normals[i + 1] = normals[i]
            continue
        r_l = normals[i] - (2.0 / c1) * float(v1 @ normals[i]) * v1
        t_l = tangents[i] - (2.0 / c1) * float(v1 @ tangents[i]) * v1
        v2 = tangents[i + 1] - t_l
        c2 = float(v2 @ v2)
        r_next = r_l - (2.0 / c2) * float(v2 @ r_l) * v2 if c2 > 1e-24 else r_l
        # Remove round-off drift: keep the normal exactly perpendicular and of unit length.
        r_next = r_next - float(r_next @ tangents[i + 1]) * tangents[i + 1]
        normals[i + 1] = r_next / np.linalg.norm(r_next)
    return normals


def petiole_tube(
    centreline: ArrayLike,
    base_radius: float,
    top_radius: float,
    slices: int = 12,
    stacks: int = 16,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """A tapered tube along a polyline: ``gluCylinder`` that follows a curved petiole.

    Parameters
    ----------
    centreline : array_like, shape (K, 3)
        From the base (the free end) to the top (the junction with the blade), K >= 2,
        positive length.
    base_radius, top_radius : float
        Radii at the two ends (>= 0, not both 0); the radius varies linearly with arc
        length, as gluCylinder's varies with height.
    slices : int
        Subdivisions around the tube (>= 3).
    stacks : int
        Subdivisions along it (>= 1): the centreline is resampled to ``stacks + 1`` rings
        equally spaced in arc length (linear interpolation between its points).

    Returns
    -------
    vertices : ndarray, shape ((stacks + 1) * slices, 3)
        Ring after ring from base to top; vertex ``j`` of a ring is at angle
        ``2 pi j / slices`` from the ring's transported normal towards its binormal
        (``tangent x normal``). The first ring's normal is +Y (the blade's normal in the leaf
        frame) made perpendicular to the tube, or +X if the tube starts along Y.
    normals : ndarray, same shape
        Unit outward normals of the cone surface (tilted by the taper).
    triangles : ndarray, shape (2 * stacks * slices, 3), int32
        Counter-clockwise seen from outside (``(v1 - v0) x (v2 - v0)`` points outward).
        The ends are open, like gluCylinder's.

    Notes
    -----
    The frames are parallel-transported (double reflection), so the tube does not twist
    around its centreline: a straight centreline gives the same frame on every ring.

    Examples
    --------
    >>> v, n, t = petiole_tube([[0, 0, 0], [0, 0, 2]], 0.1, 0.05, slices=8, stacks=4)
    >>> v.shape, n.shape, t.shape
    ((40, 3), (40, 3), (64, 3))
    """
    line = np.asarray(centreline, dtype=np.float64)
    if line.ndim != 2 or line.shape[1] != 3 or line.shape[0] < 2:
        raise ValueError(f"centreline: must have shape (K, 3) with K >= 2, got {line.shape}")
    if not np.all(np.isfinite(line)):
        raise ValueError("centreline: contains NaN or infinite values")
    length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
    if length <= 0.0:
        raise ValueError("centreline: has zero length")
    r0, r1 = float(base_radius), float(top_radius)
    if not (math.isfinite(r0) and math.isfinite(r1) and r0 >= 0.0 and r1 >= 0.0 and r0 + r1 > 0):
        raise ValueError("radii: must be finite, >= 0 and not both 0")
    if int(slices) < 3 or int(stacks) < 1:
        raise ValueError(f"slices >= 3 and stacks >= 1 needed, got {slices}, {stacks}")
    n_slices, n_stacks = int(slices), int(stacks)

    centres, s = _resample(line, n_stacks + 1)
    tangents = _tangents(centres)
    normals_n = _parallel_transport(centres, tangents)
    binormals = np.cross(tangents, normals_n)
    radius = r0 + (r1 - r0) * s / length
    slope = (r1 - r0) / length

    theta = 2.0 * np.pi * np.arange(n_slices) / n_slices
    rho = (
        np.cos(theta)[None, :, None] * normals_n[:, None, :]
        + np.sin(theta)[None, :, None] * binormals[:, None, :]
    )
    vertices = centres[:, None, :] + radius[:, None, None] * rho
    # The cone's normal is perpendicular to both the ring tangent and the generator
    # T + r' rho: n ~ rho - r' T.
    normals = rho - slope * tangents[:, None, :]
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)

    i = np.arange(n_stacks)[:, None]
    j = np.arange(n_slices)[None, :]
    a = i * n_slices + j
    b = i * n_slices + (j + 1) % n_slices
    c = a + n_slices
    d = b + n_slices
    tris = np.concatenate(
        [np.stack([a, b, c], axis=-1).reshape(-1, 3), np.stack([b, d, c], axis=-1).reshape(-1, 3)]
    ).astype(np.int32)
    return vertices.reshape(-1, 3), normals.reshape(-1, 3), tris
