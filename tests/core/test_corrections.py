"""Hand corrections as data (issue 15): the record, and applying it to a found leaf."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from leafstudio.digitize.corrections import (
    corrected_region,
    polygon_mask,
    stroke_polygon,
)
from leafstudio.digitize.imaging import fill_holes
from leafstudio.digitize.segment.regions import LeafRegion, NoLeafFoundError
from leafstudio.model.corrections import Corrections, CorrectionsMismatchError, Stroke


def region_of(mask: np.ndarray) -> LeafRegion:
    rows, cols = np.nonzero(mask)
    bbox = (int(rows.min()), int(cols.min()), int(rows.max()) + 1, int(cols.max()) + 1)
    crop = mask[bbox[0] : bbox[2], bbox[1] : bbox[3]]
    return LeafRegion(crop, fill_holes(crop), bbox, mask.shape, int(crop.sum()), 1)


def disc_with_strip(shape: tuple[int, int] = (200, 300)) -> tuple[np.ndarray, np.ndarray]:
    """A leaf-like disc and the same disc with a 12 px strip touching it and the border."""
    disc = np.zeros(shape, np.uint8)
    cv2.circle(disc, (120, 100), 60, 1, -1)
    merged = disc.copy()
    merged[94:106, 175:300] = 1  # a tape strip from the disc's edge to the right border
    return disc.astype(bool), merged.astype(bool)


def rect(r0: float, c0: float, r1: float, c1: float) -> np.ndarray:
    return np.array([[r0, c0], [r0, c1], [r1, c1], [r1, c0]], float)


def test_records_are_validated() -> None:
    with pytest.raises(ValueError, match="scan_size_px"):
        Corrections((0, 10))
    with pytest.raises(ValueError, match="unknown landmark"):
        Corrections((10, 10), landmarks_px={"apex": (1.0, 2.0)})
    with pytest.raises(ValueError, match=r"landmarks_px\.tip"):
        Corrections((10, 10), landmarks_px={"tip": (np.nan, 2.0)})
    with pytest.raises(ValueError, match="kind"):
        Stroke("maybe", rect(0, 0, 2, 2))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="at least 3"):
        Stroke("leaf", np.array([[0.0, 0.0], [1.0, 1.0]]))
    with pytest.raises(ValueError, match="exclusions_px"):
        Corrections((10, 10), exclusions_px=(np.array([[0.0, 0.0], [1.0, np.inf], [2, 2]]),))
    assert Corrections((10, 10)).empty and not Corrections((10, 10)).changes_mask


def test_corrections_for_another_size_are_refused_naming_the_file() -> None:
    corrections = Corrections((100, 200), landmarks_px={"tip": (5.0, 6.0)})
    corrections.check_fits((100, 200), "old.json")
    with pytest.raises(CorrectionsMismatchError, match=r"old\.json.*200 x 100 px.*300 x 100"):
        corrections.check_fits((100, 300), "old.json")


@pytest.mark.parametrize("factor", [1, 2, 3])
def test_polygon_mask_covers_the_pixel_centres_inside(factor: int) -> None:
    shape = (300 // factor, 300 // factor)
    square = rect(29.5, 59.5, 149.5, 239.5)  # scan pixels 30..149 x 60..239
    mask = polygon_mask(square, shape, factor)
    expected = 120 * 180 / factor**2
    assert abs(int(mask.sum()) - expected) <= 2 * (120 + 180) / factor
    rows, cols = np.nonzero(mask)
    assert rows.min() * factor >= 29 - factor and (rows.max() + 1) * factor <= 151 + factor
    assert cols.min() * factor >= 59 - factor and (cols.max() + 1) * factor <= 241 + factor


def test_not_leaf_stroke_cuts_off_a_touching_strip() -> None:
    disc, merged = disc_with_strip()
    stroke = Stroke("not_leaf", stroke_polygon([[80.0, 190.0], [120.0, 190.0]], 6.0))
    fixed = corrected_region(region_of(merged), Corrections(merged.shape, strokes=(stroke,)))
    # The strip beyond the stroke is a separate piece now, and not the largest: dropped.
    assert not fixed.mask[:, 200:].any()
    assert abs(fixed.area_px - disc.sum()) <= 0.01 * disc.sum()


def test_leaf_stroke_adds_a_separate_piece_the_user_says_is_leaf() -> None:
    disc, _ = disc_with_strip()
    lobe = Stroke("leaf", rect(20, 250, 40, 290))
    fixed = corrected_region(region_of(disc), Corrections(disc.shape, strokes=(lobe,)))
    assert fixed.mask[30, 270] and fixed.area_px > disc.sum()


def test_later_strokes_win_and_exclusions_hold() -> None:
    disc, _ = disc_with_strip()
    erase = Stroke("not_leaf", rect(60, 80, 140, 160))
    repaint = Stroke("leaf", rect(90, 110, 110, 130))
    card = rect(40, 40, 70, 200)
    fixed = corrected_region(
        region_of(disc), Corrections(disc.shape, strokes=(erase, repaint), exclusions_px=(card,))
    )
    assert fixed.mask[100, 120] and not fixed.mask[65, 120]
    assert not fixed.mask[75, 100]  # erased, not repainted
    assert not fixed.crop_mask[100 - fixed.bbox[0], 90 - fixed.bbox[1]]


def test_erasing_everything_is_a_clear_error() -> None:
    disc, _ = disc_with_strip()
    everything = Stroke("not_leaf", rect(-1, -1, 201, 301))
    with pytest.raises(NoLeafFoundError, match="no leaf pixel"):
        corrected_region(region_of(disc), Corrections(disc.shape, strokes=(everything,)))


def test_stroke_polygon_is_the_brushed_area() -> None:
    poly = stroke_polygon([[10.0, 10.0], [10.0, 110.0]], 5.0)
    x, y = poly[:, 1], poly[:, 0]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert abs(area - (100 * 10 + np.pi * 25)) < 0.01 * area
    with pytest.raises(ValueError, match="radius_px"):
        stroke_polygon([[0.0, 0.0]], 0.0)


# -- moved landmarks, through the whole build --------------------------------------------------


@pytest.fixture(scope="module")
def sample_build():  # type: ignore[no-untyped-def]
    from leafstudio.digitize.build import build_leaf
    from leafstudio.paths import samples_dir

    path = samples_dir() / "cornus_sample_scan.png"
    return path, build_leaf(path)


def test_a_moved_tip_sets_the_midrib_and_the_blade_length(sample_build) -> None:  # type: ignore[no-untyped-def]
    from leafstudio.digitize.build import build_leaf

    path, plain = sample_build
    junction = np.asarray(plain.landmarks.junction_px)
    tip = np.asarray(plain.landmarks.tip_px)
    new_tip = junction + 0.7 * (tip - junction) + np.array([5.0, -8.0])
    moved = build_leaf(
        path, corrections=Corrections(plain.source.size_px, landmarks_px={"tip": tuple(new_tip)})
    )
    assert np.allclose(moved.landmarks.tip_px, new_tip, atol=1e-6)
    expected_cm = float(np.hypot(*(new_tip - np.asarray(moved.landmarks.junction_px))))
    expected_cm /= moved.scale.px_per_cm
    assert moved.measurements.blade_length == pytest.approx(expected_cm, rel=1e-6)
    assert moved.measurements.blade_length < 0.75 * plain.measurements.blade_length
    # The rest of the leaf is the digitizer's: the same tissue, petiole and junction.
    assert moved.measurements.tissue_area == plain.measurements.tissue_area
    assert moved.measurements.petiole_length == pytest.approx(plain.measurements.petiole_length)


def test_a_moved_junction_and_base_make_the_petiole(sample_build) -> None:  # type: ignore[no-untyped-def]
    from leafstudio.digitize.build import build_leaf

    path, plain = sample_build
    line = np.asarray(plain.landmarks.petiole_centreline_px)
    assert len(line) > 20
    # The junction put back a quarter of the way down the petiole: the petiole is shorter
    # by about that stretch of its centreline.
    quarter = len(line) * 3 // 4
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    moved = build_leaf(
        path,
        corrections=Corrections(
            plain.source.size_px, landmarks_px={"junction": tuple(line[quarter])}
        ),
    )
    expected_cm = arc[quarter] / plain.scale.px_per_cm
    assert moved.measurements.petiole_length == pytest.approx(expected_cm, abs=0.05)
    assert np.allclose(moved.landmarks.junction_px, line[quarter], atol=1e-6)
    # The base moved to the junction: no petiole left.
    flat = build_leaf(
        path,
        corrections=Corrections(
            plain.source.size_px,
            landmarks_px={"base": plain.landmarks.junction_px},
        ),
    )
    assert not flat.petiole.present and flat.measurements.petiole_length == 0.0


def test_moving_the_axis_clears_its_doubt(scans_dir) -> None:  # type: ignore[no-untyped-def]
    """The palmate dabasler leaf: the user sets base and tip where the veins say."""
    from leafstudio.digitize.build import build_leaf

    path = scans_dir / "dabasler__167_12453_A.jpeg"
    plain = build_leaf(path)
    base, tip = (1833.0, 650.0), (1630.0, 2505.0)  # read by hand from the scan
    fixed = build_leaf(
        path, corrections=Corrections(plain.source.size_px, landmarks_px={"base": base, "tip": tip})
    )
    assert "axis_uncertain" not in [w.code for w in fixed.warnings]
    axis = np.asarray(fixed.frame.axis_px)
    hand = np.subtract(tip, base) / np.hypot(*np.subtract(tip, base))
    assert float(axis @ hand) > np.cos(np.radians(1.0))
    assert fixed.measurements.blade_length == pytest.approx(
        float(np.hypot(*np.subtract(tip, base))) / fixed.scale.px_per_cm, rel=1e-3
    )


def test_an_edited_outline_is_the_blade_outline(sample_build) -> None:  # type: ignore[no-untyped-def]
    from leafstudio.digitize.build import build_leaf
    from leafstudio.geometry.mesh import triangle_areas

    path, plain = sample_build
    polygon = np.asarray(plain.landmarks.polygon_px)
    # Delete three vertices (one every third of the way round) and pull one out by 15 px.
    keep = np.ones(len(polygon), bool)
    keep[[len(polygon) // 6, len(polygon) // 2, 5 * len(polygon) // 6]] = False
    edited = polygon[keep].copy()
    centre = edited.mean(axis=0)
    away = edited[3] - centre
    edited[3] += 15.0 * away / np.hypot(*away)
    moved = build_leaf(path, corrections=Corrections(plain.source.size_px, outline_px=edited))
    assert len(moved.landmarks.polygon_px) == len(polygon) - 3
    # The petiole is not the blade's outline: it stays.
    assert moved.measurements.petiole_length == pytest.approx(
        plain.measurements.petiole_length, rel=0.02
    )
    assert np.allclose(np.sort(moved.landmarks.polygon_px, axis=0), np.sort(edited, axis=0))
    # A valid mesh: every triangle has area, every vertex is used, interior vertices kept.
    areas = triangle_areas(moved.mesh.vertices_cm[:, [0, 2]], moved.mesh.triangles)
    before = triangle_areas(plain.mesh.vertices_cm[:, [0, 2]], plain.mesh.triangles)
    assert np.abs(areas).min() > 0
    assert np.all(np.sign(areas) == np.sign(before[0]))  # none flipped
    assert np.unique(moved.mesh.triangles).size == len(moved.mesh.vertices_cm)
    assert len(moved.mesh.vertices_cm) > 4 * len(edited)
    # The texture's alpha follows the new outline: the pulled-out vertex is now opaque leaf.
    row, col = np.rint(edited[3] - 0.3 * 15.0 * away / np.hypot(*away)).astype(int)
    r0, c0 = moved.texture_origin_px
    assert moved.texture_rgba[row - r0, col - c0, 3] > 127
    with pytest.raises(ValueError, match="crosses itself"):
        bowtie = edited.copy()
        bowtie[[2, 10]] = bowtie[[10, 2]]
        build_leaf(path, corrections=Corrections(plain.source.size_px, outline_px=bowtie))
