"""Blade triangulation and the petiole tube."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import shapely
from numpy.typing import NDArray
from PIL import Image
from shapely.geometry import Point, Polygon

from leafstudio.geometry import petiole_tube, simplify_outline, triangulate_lamina
from leafstudio.geometry.mesh import default_max_edge, triangle_areas


def serrated_leaf(n_teeth: int = 40) -> Polygon:
    """A concave, serrated, two-lobed outline with two holes (one touching another)."""
    t = np.linspace(0, 2 * np.pi, 8 * n_teeth, endpoint=False)
    r = 100 + 25 * np.cos(2 * t) + 6 * (np.arange(t.size) % 8 < 4)
    ring = np.stack([300 + 1.4 * r * np.sin(t), 300 + r * np.cos(t)], axis=1)
    hole_a = [(250, 250), (250, 280), (280, 280), (280, 250)]
    hole_b = [(280, 280), (300, 320), (320, 290)]  # touches hole_a at (280, 280)
    poly = Polygon(ring, [hole_a, hole_b])
    assert poly.is_valid
    return poly


def assert_tiles(poly: Polygon, v: NDArray[np.float64], t: NDArray[np.int32]) -> None:
    areas = triangle_areas(v, t)
    assert np.all(areas > 0), "every triangle counter-clockwise"
    assert areas.sum() == pytest.approx(poly.area, rel=1e-9)
    tris = shapely.polygons(v[t])
    union = shapely.union_all(tris)
    # No overlaps (the union is as large as the sum) and no gaps or spill (it is the polygon).
    assert union.area == pytest.approx(areas.sum(), rel=1e-9)
    assert union.symmetric_difference(poly).area < 1e-9 * poly.area
    # Every triangle lies inside the polygon (up to rounding) and none in a hole.
    assert np.all(shapely.contains(poly.buffer(1e-7 * math.sqrt(poly.area)), tris))
    centroids = shapely.points(v[t].mean(axis=1))
    for ring in poly.interiors:
        assert not np.any(shapely.contains(Polygon(ring), centroids))


def min_angles_deg(v: NDArray[np.float64], t: NDArray[np.int32]) -> NDArray[np.float64]:
    p = v[t]
    out = []
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.min(out, axis=0)


def test_serrated_leaf_with_touching_holes() -> None:
    poly = serrated_leaf()
    v, t = triangulate_lamina(poly)
    assert v.dtype == np.float64 and t.dtype == np.int32
    assert_tiles(poly, v, t)
    # Interior (Steiner) vertices exist, so the blade can bend.
    boundary = poly.boundary
    interior = [Point(p) for p in v if boundary.distance(Point(p)) > 1e-6]
    assert len(interior) > 300
    assert 500 <= len(v) <= 3000


def test_quality_and_size_bounds() -> None:
    poly = serrated_leaf()
    edge = 12.0
    v, t = triangulate_lamina(poly, max_edge=edge)
    assert_tiles(poly, v, t)
    assert triangle_areas(v, t).max() <= math.sqrt(3) / 4 * edge**2 * (1 + 1e-9)
    angles = min_angles_deg(v, t)
    # Triangle guarantees 30 degrees except next to the outline's own sharper corners.
    assert np.percentile(angles, 5) >= 29.9
    finer_v, _ = triangulate_lamina(poly, max_edge=edge / 2)
    assert len(finer_v) > 2 * len(v)


def test_default_size_is_scale_free() -> None:
    poly = serrated_leaf()
    scaled = shapely.affinity.scale(poly, 0.01, 0.01, origin=(0, 0))
    v1, _ = triangulate_lamina(poly)
    v2, _ = triangulate_lamina(scaled)
    assert abs(len(v1) - len(v2)) <= 0.05 * len(v1)
    assert default_max_edge(poly.area) == pytest.approx(100 * default_max_edge(scaled.area))


@pytest.mark.parametrize(
    "bad",
    [Polygon([(0, 0), (10, 10), (10, 0), (0, 10)]), Polygon(), "not a polygon"],
)
def test_bad_polygons(bad: object) -> None:
    with pytest.raises(ValueError, match="polygon_with_holes"):
        triangulate_lamina(bad)  # type: ignore[arg-type]


def test_bad_max_edge() -> None:
    with pytest.raises(ValueError, match="max_edge"):
        triangulate_lamina(serrated_leaf(), max_edge=-1.0)


@pytest.mark.parametrize("name", ["AcerCampestre", "Liquidambar_styraciflua", "GinkgoBiloba"])
def test_real_outlines(scans_dir: Path, name: str) -> None:
    path = scans_dir / f"petioleborder__{name}_mask.png"
    mask = np.asarray(Image.open(path).convert("L")) > 127
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=len)[:, 0, ::-1]
    poly = simplify_outline(contour, mask).polygon
    v, t = triangulate_lamina(poly)
    assert_tiles(poly, v, t)
    assert 500 <= len(v) <= 3000


# ---------------------------------------------------------------------------------------------
# petiole tube


def ring_view(a: NDArray[np.float64], stacks: int, slices: int) -> NDArray[np.float64]:
    return a.reshape(stacks + 1, slices, 3)


def test_straight_tapered_tube_matches_glu_cylinder() -> None:
    slices, stacks = 10, 4
    v, n, t = petiole_tube([[0, 0, 0], [0, 0, 1], [0, 0, 3]], 0.2, 0.1, slices, stacks)
    assert v.shape == n.shape == ((stacks + 1) * slices, 3)
    assert t.shape == (2 * stacks * slices, 3) and t.dtype == np.int32
    rings = ring_view(v, stacks, slices)
    z = np.linspace(0, 3, stacks + 1)
    assert np.allclose(rings[:, :, 2], z[:, None])  # equally spaced along the arc
    radius = np.hypot(rings[:, :, 0], rings[:, :, 1])
    assert np.allclose(radius, (0.2 - 0.1 * z / 3)[:, None])
    # The cone's normals: unit, outward, tilted forward by the taper (dr/ds = -1/30).
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    radial = v.copy()
    radial[:, 2] = 0.0
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    expected = radial + np.array([0.0, 0.0, 1.0 / 30.0])
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.allclose(n, expected)


def test_tube_triangles_face_outwards() -> None:
    line = np.stack([np.sin(np.linspace(0, 1.2, 30)), np.zeros(30), np.linspace(0, 2, 30)], 1)
    v, n, t = petiole_tube(line, 0.05, 0.05, 12, 24)
    p = v[t]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    outward = n[t].mean(axis=1)
    assert np.all(np.sum(face * outward, axis=1) > 0)


def test_curved_tube_follows_its_centreline_without_twist() -> None:
    # A quarter circle of radius 2 in the blade's plane (y = 0), like a curved petiole.
    a = np.linspace(0, np.pi / 2, 200)
    line = np.stack([2 - 2 * np.cos(a), np.zeros_like(a), 2 * np.sin(a)], axis=1)
    slices, stacks = 16, 32
    v, _n, _t = petiole_tube(line, 0.1, 0.1, slices, stacks)
    rings = ring_view(v, stacks, slices)
    centres = rings.mean(axis=1)
    # Ring centres lie on the arc (chords shorten the radius a little) ...
    assert np.allclose(np.hypot(centres[:, 0] - 2, centres[:, 2]), 2.0, atol=2e-3)
    # ... every vertex is one radius from its centre, in the plane across the tangent ...
    assert np.allclose(np.linalg.norm(rings - centres[:, None], axis=2), 0.1, atol=1e-9)
    tangent = np.gradient(centres, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    assert np.abs(np.einsum("skd,sd->sk", rings - centres[:, None], tangent)).max() < 1e-9
    # ... and the transported frame does not twist: vertex 0 stays on the plane's normal, +Y.
    first = rings[:, 0] - centres
    assert np.allclose(first / 0.1, [0.0, 1.0, 0.0], atol=1e-9)
    arc = np.linalg.norm(np.diff(centres, axis=0), axis=1).sum()
    assert arc == pytest.approx(np.pi, rel=1e-3)


@pytest.mark.parametrize(
    ("line", "r0", "r1", "slices", "stacks"),
    [
        ([[0, 0, 0]], 0.1, 0.1, 8, 4),
        ([[0, 0, 0], [0, 0, 0]], 0.1, 0.1, 8, 4),
        ([[0, 0, 0], [0, 0, 1]], -0.1, 0.1, 8, 4),
        ([[0, 0, 0], [0, 0, 1]], 0.0, 0.0, 8, 4),
        ([[0, 0, 0], [0, 0, 1]], 0.1, 0.1, 2, 4),
        ([[0, 0, 0], [0, 0, 1]], 0.1, 0.1, 8, 0),
        ([[0, 0], [0, 1]], 0.1, 0.1, 8, 4),
    ],
)
def test_tube_rejects_bad_input(
    line: object, r0: float, r1: float, slices: int, stacks: int
) -> None:
    with pytest.raises(ValueError):
        petiole_tube(line, r0, r1, slices, stacks)  # type: ignore[arg-type]
