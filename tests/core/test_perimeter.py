"""Perimeter against truth: exact synthetic outlines, and ImageJ's figures with its convention.

LeafStudio measures the outer boundary along the pixel-centre contour smoothed over 3 px.
ImageJ (the LeafArea reference CSV) reports the *traced* perimeter: the crack polygon along
pixel edges, less ``2 - sqrt(2)`` per counted corner. That rule still follows the staircase
of a smooth edge: a digital disc comes out 5 % long. So the two conventions differ by a few
per cent on the same mask, and this file tests both the difference and that ImageJ's rule,
applied to the masks LeafStudio finds, gives ImageJ's own figures.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import segment_leaves
from leafstudio.testing import SHAPES, LeafSpec, ScanSpec, synthesize_scan

pytestmark = pytest.mark.core

#: LeafArea's ImageJ run: 826 px = 21 cm.
LEAFAREA_PX_PER_CM = 826 / 21


def true_perimeter_px(outline_px: NDArray[np.float64]) -> float:
    closed = np.vstack([outline_px, outline_px[:1]])
    return float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum())


#: (shape, dpi) -> allowed relative error of the measured perimeter against the exact outline.
#: Smooth outlines within 1 %; the serrated leaf's teeth are sharper than a pixel at low
#: resolution, so the smoothed contour cuts their points: bounds by resolution.
SMOOTH = [s for s in SHAPES if s != "serrated-ovate"]
BOUNDS = {100: (-0.055, 0.01), 150: (-0.035, 0.01), 300: (-0.015, 0.01)}


@pytest.mark.parametrize("dpi", [100, 150, 300])
@pytest.mark.parametrize("shape", SHAPES)
def test_perimeter_of_every_synthetic_shape_within_its_bound(shape: str, dpi: int) -> None:
    truth = synthesize_scan(LeafSpec(shape=shape), ScanSpec(dpi=dpi), rng=1)
    model = build_leaf(truth.image_rgb, dpi=dpi)
    error = (
        model.measurements.perimeter / (true_perimeter_px(truth.outline_px) / truth.px_per_cm) - 1
    )
    low, high = (-0.01, 0.01) if shape in SMOOTH else BOUNDS[dpi]
    assert low <= error <= high, f"{shape} at {dpi} dpi: {100 * error:+.2f} %"


def test_a_disc_measures_its_circumference() -> None:
    rr, cc = np.mgrid[:500, :500]
    disc = (rr - 250) ** 2 + (cc - 250) ** 2 < 150**2
    page = np.full((500, 500, 3), 245, np.uint8)
    page[disc] = (40, 120, 40)
    ours = build_leaf(page).measurements.perimeter  # in px: no scale
    assert ours == pytest.approx(2 * math.pi * 150, rel=0.01)
    assert imagej_traced_perimeter(disc) == pytest.approx(2 * math.pi * 150 * 1.053, rel=0.01)


# -- ImageJ's convention ------------------------------------------------------------------------


def _crack_polygon(mask: NDArray[np.bool_]) -> NDArray[np.int64]:
    """The outer boundary of `mask` (holes filled) along pixel edges: corners (x, y), clockwise."""
    padded = np.pad(mask.astype(bool), 1)
    contours, _ = cv2.findContours(padded.view(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    filled = np.zeros(padded.shape, np.uint8)
    cv2.drawContours(filled, [max(contours, key=len)], -1, 1, thickness=cv2.FILLED)
    inside = filled.astype(bool)
    following: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for r, c in zip(*(a.tolist() for a in np.nonzero(inside)), strict=True):
        if not inside[r - 1, c]:
            following.setdefault((c, r), []).append((c + 1, r))
        if not inside[r, c + 1]:
            following.setdefault((c + 1, r), []).append((c + 1, r + 1))
        if not inside[r + 1, c]:
            following.setdefault((c + 1, r + 1), []).append((c, r + 1))
        if not inside[r, c - 1]:
            following.setdefault((c, r + 1), []).append((c, r))
    start = min(following)
    path, used = [start], set()
    previous, current = start, start
    while True:
        options = [p for p in following[current] if (current, p) not in used]
        if len(options) > 1:  # two pixels touching at a corner: keep them together (turn right)
            d = (current[0] - previous[0], current[1] - previous[1])
            right = (-d[1], d[0])
            options.sort(key=lambda p: (p[0] - current[0], p[1] - current[1]) != right)
        step = options[0]
        used.add((current, step))
        previous, current = current, step
        if current == start:
            break
        path.append(current)
    points = np.array(path)
    turns = np.any(points - np.roll(points, 1, axis=0) != np.roll(points, -1, axis=0) - points, 1)
    return points[turns]


def imagej_traced_perimeter(mask: NDArray[np.bool_]) -> float:
    """ImageJ's ``PolygonRoi.getTracedPerimeter`` of the mask's traced outline, in px."""
    polygon = _crack_polygon(mask)
    xs, ys = polygon[:, 0].tolist(), polygon[:, 1].tolist()
    n = len(xs)
    sum_dx = sum_dy = corners = 0
    dx1, dy1 = xs[0] - xs[n - 1], ys[0] - ys[n - 1]
    side1, corner = abs(dx1) + abs(dy1), False
    for i in range(n):
        j = (i + 1) % n
        dx2, dy2 = xs[j] - xs[i], ys[j] - ys[i]
        sum_dx += abs(dx1)
        sum_dy += abs(dy1)
        if side1 > 1 or not corner:
            corner, corners = True, corners + 1
        else:
            corner = False
        dx1, dy1, side1 = dx2, dy2, abs(dx2) + abs(dy2)
    return sum_dx + sum_dy - corners * (2.0 - math.sqrt(2.0))


def leafarea_reference(scans_dir: Path) -> dict[str, list[tuple[float, float]]]:
    rows: dict[str, list[tuple[float, float]]] = {}
    with (scans_dir / "leafarea__reference_areas.csv").open() as handle:
        for row in csv.DictReader(line for line in handle if not line.startswith("#")):
            rows.setdefault(row["image"], []).append(
                (float(row["area_cm2"]), float(row["perimeter_cm"]))
            )
    return rows


@pytest.mark.slow
def test_imagejs_perimeter_is_its_convention_applied_to_our_masks(scans_dir: Path) -> None:
    leaves = 0
    for image, rows in leafarea_reference(scans_dir).items():
        scan = read_scan(scans_dir / image)
        regions = segment_leaves(scan.rgb)
        models = build_leaves(scan, px_per_cm=LEAFAREA_PX_PER_CM)
        for area_cm2, imagej_cm in rows:
            region = min(regions, key=lambda r: abs(r.area_px / LEAFAREA_PX_PER_CM**2 - area_cm2))
            model = min(models, key=lambda m: abs(m.measurements.tissue_area - area_cm2))
            # ImageJ's rule on our mask gives ImageJ's figure (its own mask differs a little) ...
            traced_cm = imagej_traced_perimeter(region.crop_mask) / LEAFAREA_PX_PER_CM
            assert traced_cm == pytest.approx(imagej_cm, rel=0.03), image
            # ... and ours is below it by the staircase the smoothing removes.
            below = 1 - model.measurements.perimeter / traced_cm
            assert 0.03 < below < 0.08, (image, below)
            leaves += 1
    assert leaves == 13
