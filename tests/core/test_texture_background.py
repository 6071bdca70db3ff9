"""The texture's opaque texels are leaf: no bed colour at the margin, in holes, or in mipmaps.

A "blue" texel is judged here independently of the digitizer's own unmixing: by hue (the
saturated blue of a card bed and of that card in shadow, 185-260 deg, saturation > 0.35,
value > 0.1), where the leaves of the scans below lie at 130-175 deg.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray

from leafstudio.digitize._bed_colour import bed_share
from leafstudio.digitize.build import build_leaves
from leafstudio.digitize.texture import (
    BACKGROUND_MAX_FRACTION,
    background_warnings,
    leaf_texture,
    texture_parts,
)

LEAF = np.array([40, 110, 35], np.float64)
BED = np.array([30, 110, 200], np.float64)
BLUE_SCAN = "plimanimages__leaves2.jpg"


def blue(pixels: NDArray[np.uint8]) -> NDArray[np.bool_]:
    """Saturated blue: hue 185-260 deg, saturation > 0.35, value > 0.1."""
    hsv = cv2.cvtColor(pixels.reshape(-1, 1, 3), cv2.COLOR_RGB2HSV_FULL).reshape(-1, 3)
    hue = hsv[:, 0].astype(np.float64) * (360.0 / 256.0)
    out: NDArray[np.bool_] = (hue >= 185) & (hue <= 260) & (hsv[:, 1] > 0.35 * 255)
    return out & (hsv[:, 2] > 0.1 * 255)


def opaque_levels(rgba: NDArray[np.uint8]) -> list[NDArray[np.uint8]]:
    """The opaque texels' colours at full size and reduced 2x and 4x, alpha-weighted.

    What bilinear filtering with mipmaps shows of the blade (alpha >= 0.5 is kept).
    """
    alpha = rgba[:, :, 3].astype(np.float64) / 255.0
    weighted = rgba[:, :, :3].astype(np.float64) * alpha[:, :, np.newaxis]
    levels = [rgba[:, :, :3][alpha >= 0.5]]
    for f in (2, 4):
        h, w = (alpha.shape[0] // f) * f, (alpha.shape[1] // f) * f
        colour = weighted[:h, :w].reshape(h // f, f, w // f, f, 3).mean(axis=(1, 3))
        cover = alpha[:h, :w].reshape(h // f, f, w // f, f).mean(axis=(1, 3))
        kept = cover >= 0.5
        mean = colour[kept] / cover[kept][:, np.newaxis]
        levels.append(np.clip(np.rint(mean), 0, 255).astype(np.uint8))
    return levels


def blue_share(rgba: NDArray[np.uint8]) -> float:
    """The largest share of blue texels among the opaque ones of the levels."""
    return max(float(blue(level).mean()) for level in opaque_levels(rgba))


def disc_on_blue(grow_px: int = 0) -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """A green disc with two holes on a blue bed, its edge anti-aliased (a 1-px mixed rim).

    Coverage is the mean of 4 x 4 subsamples; the mask is coverage >= 1/2, grown by
    ``grow_px`` when asked (a mask larger than the leaf).
    """
    sub = 4
    yy, xx = (np.mgrid[: 180 * sub, : 220 * sub] + 0.5) / sub
    inside = (yy - 90) ** 2 + (xx - 105) ** 2 < 70**2
    inside &= (yy - 70) ** 2 + (xx - 120) ** 2 > 9**2
    inside &= (yy - 115) ** 2 + (xx - 80) ** 2 > 5**2
    cover = inside.reshape(180, sub, 220, sub).mean(axis=(1, 3))
    rng = np.random.default_rng(7)
    leaf = LEAF + rng.normal(0, 3, (180, 220, 1))
    bed = BED + rng.normal(0, 3, (180, 220, 1))
    rgb = cover[:, :, np.newaxis] * leaf + (1 - cover[:, :, np.newaxis]) * bed
    mask = cover >= 0.5
    if grow_px:
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow_px + 1,) * 2)
        mask = cv2.dilate(mask.view(np.uint8), disc) > 0
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8), mask


def test_the_mixed_rim_and_the_holes_show_no_bed() -> None:
    rgb, mask = disc_on_blue()
    assert blue(rgb[mask]).any()  # the scan's own rim is part bed
    rgba, (row0, col0) = leaf_texture(rgb, mask)
    h, w = rgba.shape[:2]
    crop = mask[row0 : row0 + h, col0 : col0 + w]
    # The alpha is the mask: opaque exactly on it (holes transparent).
    np.testing.assert_array_equal(rgba[:, :, 3] >= 128, crop)
    colour = rgba[:, :, :3]
    # No texel at all, opaque or not, is blue: filtering and mipmaps cannot pull bed in.
    assert not blue(colour).any()
    assert np.abs(colour.reshape(-1, 3).astype(np.float64) - LEAF).max() < 30
    assert blue_share(rgba) == 0.0
    assert background_warnings(texture_parts(rgb, mask)) == ()


def test_a_mask_larger_than_the_leaf_is_cut_back_to_it() -> None:
    rgb, leaf = disc_on_blue()
    _, grown = disc_on_blue(grow_px=3)
    parts = texture_parts(rgb, grown)
    rgba = parts.rgba()
    row0, col0 = parts.origin
    h, w = rgba.shape[:2]
    crop = leaf[row0 : row0 + h, col0 : col0 + w]
    opaque = rgba[:, :, 3] >= 128
    # The bed under the 3 px band (and in the holes it closed) is cut: what stays opaque is
    # the leaf, to within its one mixed pixel.
    near = cv2.dilate(crop.view(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert not np.any(opaque & ~near)
    assert np.count_nonzero(crop & ~opaque) <= 0.02 * np.count_nonzero(crop)
    assert blue_share(rgba) == 0.0
    assert background_warnings(parts) == ()


def test_bed_coloured_specks_it_cannot_cut_raise_the_warning() -> None:
    # Specks of the bed's colour, a pixel each, all over the tissue: each is too small to
    # be a hole, so the texture keeps them and says so.
    rgb, mask = disc_on_blue()
    specks = np.zeros(mask.shape, bool)
    specks[30:150:6, 40:170:6] = True
    specks &= cv2.erode(mask.view(np.uint8), np.ones((9, 9), np.uint8)) > 0
    rgb[specks] = BED.astype(np.uint8)
    parts = texture_parts(rgb, mask)
    expected = np.count_nonzero(specks) / np.count_nonzero(mask)
    assert expected > 2 * BACKGROUND_MAX_FRACTION
    assert parts.background_fraction == pytest.approx(expected, rel=0.05)
    (warning,) = background_warnings(parts)
    assert warning.code == "background_in_texture"
    assert f"{100 * parts.background_fraction:.1f} %" in warning.message


def test_the_unmixing_reads_shadow_and_mixed_pixels() -> None:
    leaf, bed = (40, 110, 35), (30, 110, 200)
    pixels = np.array([leaf, (20, 55, 17), bed, (12, 45, 85), (200, 60, 20)], np.uint8)
    share = bed_share(pixels, leaf, bed)
    assert share[0] == 0.0 and share[1] < 0.1  # the leaf, lit or shaded
    assert share[2] == 1.0 and share[3] > 0.9  # the bed, lit or in shadow
    assert share[4] == 0.0  # neither (a brown spot)
    assert not bed_share(pixels, leaf, (80, 220, 70)).any()  # a bed of the leaf's hue


def test_every_leaf_on_the_blue_bed_is_leaf(scans_dir: Path) -> None:
    models = build_leaves(scans_dir / BLUE_SCAN)
    assert len(models) >= 20
    for i, model in enumerate(models):
        share = blue_share(model.texture_rgba)
        assert share <= 0.005, (i, share)
        assert "background_in_texture" not in [w.code for w in model.warnings], i


def _clean_scans() -> tuple[str, ...]:
    path = Path(__file__).with_name("test_doubt.py")
    spec = importlib.util.spec_from_file_location("_doubt_for_clean_scans", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    names: tuple[str, ...] = module.CLEAN_SCANS
    return names


def _texture_codes(scans_dir: Path, name: str) -> list[tuple[int, str]]:
    return [
        (i, w.message)
        for i, model in enumerate(build_leaves(scans_dir / name))
        for w in model.warnings
        if w.code == "background_in_texture"
    ]


@pytest.mark.parametrize("name", ["leafarea__A1-01.jpeg", "leafarea__A2.jpeg"])
def test_clean_white_bed_scans_raise_no_texture_warning(scans_dir: Path, name: str) -> None:
    assert _texture_codes(scans_dir, name) == []


@pytest.mark.slow
def test_no_clean_scan_raises_the_texture_warning(scans_dir: Path) -> None:
    for name in _clean_scans():
        assert _texture_codes(scans_dir, name) == [], name
