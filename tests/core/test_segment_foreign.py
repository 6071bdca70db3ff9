"""Foreign parts touching a leaf (tape, a page edge) are cut off it, leaf-coloured parts kept."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest

from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import segment_leaves

BED = (238, 236, 230)
GREEN = (45, 110, 35)
DABASLER = "dabasler__167_12453_A.jpeg"


def ellipse(shape: tuple[int, int], centre: tuple[float, float], radii: tuple[float, float]):  # type: ignore[no-untyped-def]
    rr, cc = np.mgrid[: shape[0], : shape[1]]
    return ((rr - centre[0]) / radii[0]) ** 2 + ((cc - centre[1]) / radii[1]) ** 2 < 1


def painted(layers: list[tuple[np.ndarray, tuple[int, int, int]]], seed: int = 0) -> np.ndarray:
    """A noisy bed with ``(mask, colour)`` layers painted in order (the last on top)."""
    shape = layers[0][0].shape
    image = np.empty((*shape, 3), np.float64)
    image[:] = BED
    for mask, colour in layers:
        image[mask] = colour
    image += np.random.default_rng(seed).normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def test_a_grey_strip_at_the_border_touching_a_leaf_is_cut_off() -> None:
    shape = (300, 400)
    leaf = ellipse(shape, (150, 250), (60, 130))  # its tip lies over the strip
    strip = np.zeros(shape, bool)
    strip[40:260, 360:388] = True  # tape by the right border
    regions = segment_leaves(painted([(strip, (110, 110, 110)), (leaf, GREEN)]))
    assert len(regions) == 1
    found = regions[0].mask
    assert np.count_nonzero(found & strip & ~leaf) == 0
    assert np.count_nonzero(found & leaf) / np.count_nonzero(found | leaf) > 0.98


def test_a_cream_tape_strip_crossing_a_leaf_is_cut_off_on_both_sides() -> None:
    shape = (300, 400)
    leaf = ellipse(shape, (150, 200), (70, 120))
    tape = np.zeros(shape, bool)
    tape[20:280, 250:285] = True  # under the leaf, sticking out above and below
    regions = segment_leaves(painted([(tape, (222, 212, 170)), (leaf, GREEN)]))
    assert len(regions) == 1
    found = regions[0].mask
    assert np.count_nonzero(found & tape & ~leaf) < 0.002 * np.count_nonzero(leaf)
    assert np.count_nonzero(found & leaf) / np.count_nonzero(found | leaf) > 0.98


def test_a_straight_stalk_of_leaf_colour_stays() -> None:
    # A long straight petiole-like strip, green or pale green, is part of the leaf.
    shape = (300, 400)
    leaf = ellipse(shape, (150, 170), (70, 110))
    stalk = np.zeros(shape, bool)
    stalk[140:160, 270:392] = True
    for stalk_colour in (GREEN, (175, 195, 140)):  # the leaf's own green, a pale green
        regions = segment_leaves(painted([(leaf, GREEN), (stalk & ~leaf, stalk_colour)]))
        assert len(regions) == 1
        kept = np.count_nonzero(regions[0].mask & stalk & ~leaf)
        assert kept > 0.9 * np.count_nonzero(stalk & ~leaf)  # its blurred rim aside


# -- the real scan: a palmate leaf whose lobe tip crosses tape at the right border --------------


@cache
def dabasler_rgb(scans_dir: Path) -> np.ndarray:
    return read_scan(scans_dir / DABASLER).rgb


@pytest.mark.slow
def test_dabasler_leaf_area_matches_the_hand_mask_without_the_tape(
    scans_dir: Path, dabasler_hand_mask: np.ndarray
) -> None:
    rgb = dabasler_rgb(scans_dir)
    truth = dabasler_hand_mask
    regions = segment_leaves(rgb)
    assert len(regions) == 1
    found = regions[0].mask
    # Within 1 %: the rim of bed-light, leaf-tinted pixels round the edge is not leaf (rim.py).
    assert np.count_nonzero(found) == pytest.approx(np.count_nonzero(truth), rel=0.01)
    # The tape strip by the right border (columns 2445..2515, rows 1290..2350 away from
    # the lobe tip at rows 1600..1660) is not in the leaf.
    tape = np.zeros_like(found)
    tape[1290:2350, 2445:2515] = True
    tape[1560:1700] = False
    assert np.count_nonzero(found & tape) < 100


@pytest.mark.slow
def test_dabasler_leaf_has_no_tape_petiole(scans_dir: Path, dabasler_hand_mask: np.ndarray) -> None:
    from leafstudio.digitize.build import build_leaves

    (model,) = build_leaves(scans_dir / DABASLER)
    assert model.measurements.petiole_length <= 0.3
    area_cm2 = np.count_nonzero(dabasler_hand_mask) / (300 / 2.54) ** 2
    assert model.measurements.tissue_area == pytest.approx(area_cm2, rel=0.01)
