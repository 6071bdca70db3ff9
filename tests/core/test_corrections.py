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
