"""Outline tracing and adaptive simplification."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image
from shapely.geometry import Polygon

from leafstudio.geometry import (
    mask_polygons_px,
    polygon_iou,
    ring_signed_area,
    simplify_outline,
)

SILHOUETTES = [
    "AcerCampestre",
    "Acer_platanoides",
    "GinkgoBiloba",
    "Hedera_helix",
    "Liquidambar_styraciflua",
]


def outer_contour(mask: NDArray[np.bool_]) -> NDArray[np.float64]:
    """OpenCV's outer contour of the largest component, as (row, col)."""
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return max(contours, key=len)[:, 0, ::-1].astype(np.float64)


def disc_mask(radius: float = 80.0, size: int = 200) -> NDArray[np.bool_]:
    yy, xx = np.mgrid[:size, :size]
    return (yy - size / 2) ** 2 + (xx - size / 2) ** 2 < radius**2


# ---------------------------------------------------------------------------------------------
# exact tracing


def test_single_pixel_and_square_polygons() -> None:
    pixel = np.zeros((3, 3), bool)
    pixel[1, 1] = True
    (poly,) = mask_polygons_px(pixel)
    assert poly.area == 1.0
    assert sorted(set(poly.exterior.coords)) == [(0.5, 0.5), (0.5, 1.5), (1.5, 0.5), (1.5, 1.5)]
    assert ring_signed_area(np.asarray(poly.exterior.coords)) > 0  # counter-clockwise
    block = np.zeros((10, 12), bool)
    block[2:7, 3:11] = True
    (poly,) = mask_polygons_px(block, offset_px=(100, 200))
    assert poly.area == 40.0
    assert poly.bounds == (101.5, 202.5, 106.5, 210.5)  # (row_min, col_min, row_max, col_max)
    assert len(poly.exterior.coords) == 5  # collinear corners dropped


def test_holes_are_clockwise_interiors() -> None:
    mask = np.zeros((30, 30), bool)
    mask[5:25, 5:25] = True
    mask[10:15, 10:18] = False
    (poly,) = mask_polygons_px(mask)
    assert poly.is_valid
    assert len(poly.interiors) == 1
    assert ring_signed_area(np.asarray(poly.interiors[0].coords)) < 0
    assert poly.area == mask.sum()


def test_diagonal_contacts_are_eight_connected_and_valid() -> None:
    mask = np.zeros((6, 6), bool)
    mask[1, 1] = mask[2, 2] = mask[3, 3] = True  # a diagonal chain
    mask[3, 1] = True  # and a pixel touching it only at a corner
    polys = mask_polygons_px(mask)
    assert len(polys) == 1
    assert polys[0].is_valid
    assert polys[0].area == pytest.approx(4.0, abs=1e-3)


@pytest.mark.parametrize("seed", range(6))
def test_random_masks_trace_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    noise = rng.random((60, 70)) < (0.45 + 0.05 * seed)  # many saddles, holes and islands
    polys = mask_polygons_px(noise)
    assert all(p.is_valid for p in polys)
    assert sum(p.area for p in polys) == pytest.approx(noise.sum(), rel=1e-4)
    assert all(ring_signed_area(np.asarray(p.exterior.coords)) > 0 for p in polys)


# ---------------------------------------------------------------------------------------------
# simplification


def test_disc_is_simplified_to_a_few_vertices() -> None:
    mask = disc_mask()
    contour = outer_contour(mask)
    out = simplify_outline(contour, mask)
    assert out.iou >= 0.99
    assert 8 <= out.n_vertices < len(contour) / 5
    assert out.polygon.is_valid
    assert ring_signed_area(out.exterior_px) > 0
    assert out.iou == pytest.approx(polygon_iou(out.polygon, mask_polygons_px(mask)[0]))
    # The bisection kept the largest tolerance that holds the target (to its 5 % step): one
    # 10 % looser (1 mm is 10 px here) misses it.
    looser = simplify_outline(contour, mask, tolerance_mm=out.tolerance_px * 1.1, px_per_cm=10.0)
    assert looser.iou < 0.99


def test_stricter_target_keeps_more_vertices() -> None:
    mask = disc_mask()
    contour = outer_contour(mask)
    loose = simplify_outline(contour, mask)
    strict = simplify_outline(contour, mask, min_iou=0.999)
    assert strict.iou >= 0.999
    assert strict.n_vertices > loose.n_vertices
    assert strict.tolerance_px < loose.tolerance_px


def test_fixed_tolerance_in_mm() -> None:
    mask = disc_mask()
    contour = outer_contour(mask)
    fine = simplify_outline(contour, mask, tolerance_mm=0.1, px_per_cm=50.0)
    coarse = simplify_outline(contour, mask, tolerance_mm=1.0, px_per_cm=50.0)
    assert fine.tolerance_px == pytest.approx(0.5)
    assert coarse.tolerance_px == pytest.approx(5.0)
    assert coarse.n_vertices < fine.n_vertices
    assert coarse.iou < fine.iou
    with pytest.raises(ValueError, match="px_per_cm"):
        simplify_outline(contour, mask, tolerance_mm=1.0)


def test_holes_kept_and_small_holes_dropped() -> None:
    mask = disc_mask(90.0, 220)
    yy, xx = np.mgrid[:220, :220]
    mask &= (yy - 110) ** 2 + (xx - 80) ** 2 > 25**2  # a big hole
    mask[150, 140] = False  # a one-pixel hole
    out = simplify_outline(outer_contour(mask), mask)
    assert out.iou >= 0.99
    assert len(out.holes_px) == 1
    hole = out.holes_px[0]
    assert ring_signed_area(hole) < 0  # holes run clockwise
    assert Polygon(hole).area == pytest.approx(math.pi * 25**2, rel=0.05)
    assert Polygon(hole).contains(Polygon([(108, 78), (108, 82), (112, 82), (112, 78)]))


def test_contour_picks_its_component() -> None:
    mask = np.zeros((100, 200), bool)
    mask[10:60, 10:60] = True
    mask[20:90, 110:190] = True
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    for contour in contours:  # OpenCV's (N, 1, 2) (x, y) layout, swapped to (row, col)
        out = simplify_outline(contour[:, :, ::-1], mask)
        assert out.polygon.area in (2500.0, 5600.0)
        assert Polygon(contour[:, 0, ::-1]).buffer(1.0).contains(out.polygon)


def test_without_mask_the_contour_is_the_shape() -> None:
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    contour = np.stack([100 + 60 * np.sin(t), 100 + 40 * np.cos(t)], axis=1)
    out = simplify_outline(contour[::-1])  # clockwise input comes back counter-clockwise
    assert out.iou >= 0.99
    assert out.n_vertices < 60
    assert ring_signed_area(out.exterior_px) > 0
    assert out.reference_vertices == 720


@pytest.mark.parametrize(
    ("contour", "message"),
    [(np.zeros((2, 2)), "contour_px"), (np.full((5, 2), np.nan), "contour_px")],
)
def test_bad_contours(contour: NDArray[np.float64], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        simplify_outline(contour, disc_mask())


def test_bad_min_iou() -> None:
    mask = disc_mask()
    with pytest.raises(ValueError, match="min_iou"):
        simplify_outline(outer_contour(mask), mask, min_iou=1.5)


@pytest.mark.parametrize("name", SILHOUETTES)
def test_real_silhouettes(scans_dir: Path, name: str) -> None:
    path = scans_dir / f"petioleborder__{name}_mask.png"
    mask = np.asarray(Image.open(path).convert("L")) > 127
    contour = outer_contour(mask)
    out = simplify_outline(contour, mask)
    assert out.iou >= 0.99
    assert out.polygon.is_valid  # simple: no self-intersection
    assert out.n_vertices < len(contour) / 10
    assert ring_signed_area(out.exterior_px) > 0
    assert all(ring_signed_area(h) < 0 for h in out.holes_px)
    # The exact reference has the mask's area (pixel count) and the polygon is close to it.
    assert out.polygon.area == pytest.approx(mask_polygons_px(mask)[0].area, rel=0.02)
