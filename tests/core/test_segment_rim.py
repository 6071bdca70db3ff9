"""The outline's colour bleed (``segment/rim.py``): a rim that is mostly bed is not leaf.

Painted scans: a dark leaf whose edge is ringed by pixels with the bed's lightness and some of
the leaf's colour (what a scanner shows round a dark leaf: the +1.2 % rim of dabasler 167).
"""

from __future__ import annotations

import numpy as np
import pytest

from leafstudio.digitize.segment import segment_leaves

BED = (240, 238, 232)
DARK_GREEN = (30, 80, 25)  # L 30: told from the bed mainly by its lightness
PALE_GREEN = (150, 200, 120)  # L 76: told from the bed mainly by its colour
HALO = (200, 225, 170)  # L 87 (bed 94), chroma 30: a quarter leaf along bed -> dark green
DEEP_EDGE = (80, 110, 65)  # L 43: darker than the weak cut, leaf by lightness


def disc(shape: tuple[int, int], centre: tuple[float, float], radius: float) -> np.ndarray:
    rr, cc = np.mgrid[: shape[0], : shape[1]]
    return np.asarray(np.hypot(rr - centre[0], cc - centre[1]) < radius)


def painted(layers: list[tuple[np.ndarray, tuple[int, int, int]]]) -> np.ndarray:
    """A bed with ``(mask, colour)`` layers painted in order, and a little noise."""
    image = np.empty((*layers[0][0].shape, 3), np.float64)
    image[:] = BED
    for mask, colour in layers:
        image[mask] = colour
    image += np.random.default_rng(3).normal(0, 1.5, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def ringed(colour: tuple[int, int, int], ring: tuple[int, int, int], centre=(200.0, 200.0)):  # type: ignore[no-untyped-def]
    shape = (400, 400)
    leaf = disc(shape, centre, 120.0)
    halo = disc(shape, centre, 122.5) & ~leaf  # a 2-3 px rim round it
    return painted([(halo, ring), (leaf, colour)]), leaf, halo


def test_a_halo_round_a_dark_leaf_is_not_leaf() -> None:
    image, leaf, halo = ringed(DARK_GREEN, HALO)
    (region,) = segment_leaves(image)
    assert np.count_nonzero(region.mask & halo) < 0.02 * np.count_nonzero(halo)
    assert np.count_nonzero(region.mask & leaf) > 0.999 * np.count_nonzero(leaf)
    assert region.area_px == pytest.approx(np.count_nonzero(leaf), rel=0.003)


def test_an_edge_dark_enough_stays_leaf() -> None:
    image, _, halo = ringed(DARK_GREEN, DEEP_EDGE)
    (region,) = segment_leaves(image)
    assert np.count_nonzero(region.mask & halo) > 0.95 * np.count_nonzero(halo)


def test_a_leaf_told_from_the_bed_by_colour_keeps_its_chroma_outline() -> None:
    # On a pale leaf the chroma cut's outline stands: the halo, over half-way from the bed
    # to the leaf in colour, is leaf by that cut (all but its blurred outer edge), and is
    # not unmixed by lightness as round a dark leaf.
    image, _, halo = ringed(PALE_GREEN, HALO)
    (region,) = segment_leaves(image)
    assert np.count_nonzero(region.mask & halo) > 0.8 * np.count_nonzero(halo)


def test_tissue_on_the_image_border_is_kept() -> None:
    # The leaf runs off the bottom of the scan: its last row is where the border cuts it.
    image, leaf, halo = ringed(DARK_GREEN, HALO, centre=(330.0, 200.0))
    (region,) = segment_leaves(image)
    assert region.bbox[2] == image.shape[0]
    bottom = np.flatnonzero(region.mask[-1])
    in_leaf = np.flatnonzero(leaf[-1] | halo[-1])
    assert bottom.min() == in_leaf.min() and bottom.max() == in_leaf.max()


def test_a_thin_stalk_of_halo_colour_is_left_alone() -> None:
    # A 3 px petiole, pale as the halo: no deep tissue beside it, so it is not unmixed
    # against the blade's colour (only its first few pixels, inside the blade's band).
    shape = (400, 400)
    leaf = disc(shape, (200.0, 170.0), 110.0)
    stalk = np.zeros(shape, bool)
    stalk[199:202, 270:390] = True
    stalk &= ~leaf
    (region,) = segment_leaves(painted([(stalk, HALO), (leaf, DARK_GREEN)]))
    kept = np.count_nonzero(region.mask & stalk)
    assert kept > 0.9 * np.count_nonzero(stalk)
