"""The shortcuts of the digitizer's speed work give the same results as the long way round."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from leafstudio.digitize.petiole import split_component, split_petiole
from leafstudio.digitize.segment import segment_leaves


def _leaf_on_bed(with_hole: bool) -> np.ndarray:
    """An off-white bed with a green blade, a petiole and (optionally) a hole in the blade."""
    scan = np.full((420, 320, 3), 235, np.uint8)
    mask = np.zeros(scan.shape[:2], np.uint8)
    cv2.ellipse(mask, (160, 140), (80, 110), 0, 0, 360, 1, -1)
    cv2.line(mask, (160, 240), (160, 395), 1, 7)
    if with_hole:
        cv2.circle(mask, (150, 120), 12, 0, -1)
    scan[mask > 0] = (50, 120, 40)
    return scan


@pytest.mark.parametrize("with_hole", [False, True])
def test_split_component_matches_split_petiole(with_hole: bool) -> None:
    region = segment_leaves(_leaf_on_bed(with_hole))[0]
    assert region.is_one_piece
    mask = region.mask
    long_way = split_petiole(mask)
    (r0, c0), shape = region.bbox[:2], region.image_shape
    short = split_component(region.crop_mask, region.crop_filled, (r0, c0), shape)
    assert short.present and long_way.present
    assert short.base_px == long_way.base_px
    assert short.junction_px == long_way.junction_px
    assert short.tip_px == long_way.tip_px
    assert short.length_px == long_way.length_px
    np.testing.assert_array_equal(short.centreline_px, long_way.centreline_px)
    np.testing.assert_array_equal(short.blade_mask, long_way.blade_mask)
    np.testing.assert_array_equal(short.petiole_mask, long_way.petiole_mask)


def test_is_one_piece_agrees_with_a_labelling() -> None:
    scan = _leaf_on_bed(False)
    scan[20:60, 250:300] = (60, 130, 40)  # a second leaf
    for region in segment_leaves(scan):
        count = cv2.connectedComponents(region.crop_mask.view(np.uint8), connectivity=8)[0]
        assert region.is_one_piece == (count == 2)


def test_split_component_rejects_mismatched_masks() -> None:
    with pytest.raises(ValueError):
        split_component(np.ones((4, 4), bool), np.ones((5, 4), bool), (0, 0), (10, 10))
