"""The leaf texture: crop, anti-aliased alpha, colour bled from the tissue (no halo), UVs."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from leafstudio.digitize.texture import leaf_texture, texture_coordinates

GREEN = np.array([40, 120, 30])
WHITE = np.array([250, 250, 250])


def synthetic_scan() -> tuple[NDArray[np.uint8], NDArray[np.bool_]]:
    """A green disc leaf with a hole, on white, with the scanner's pale fringe at its edge."""
    yy, xx = np.mgrid[:160, :200]
    mask = ((yy - 80) ** 2 + (xx - 90) ** 2 < 60**2) & ((yy - 70) ** 2 + (xx - 100) ** 2 > 12**2)
    rgb = np.empty((160, 200, 3), np.uint8)
    rgb[:] = WHITE
    # Interior with some texture, so "kept exactly" is a real check.
    shade = (xx % 7 + yy % 5).astype(np.int64)
    rgb[mask] = np.clip(GREEN + shade[mask][:, None], 0, 255)
    inside = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    fringe = mask & (inside <= 1.0)
    rgb[fringe] = (0.5 * GREEN + 0.5 * WHITE).astype(np.uint8)  # half background
    return rgb, mask


def first_ring_outside(alpha: NDArray[np.uint8]) -> NDArray[np.bool_]:
    seen = cv2.dilate((alpha > 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    return seen & (alpha == 0)


def test_crop_and_offset() -> None:
    rgb, mask = synthetic_scan()
    rgba, (row0, col0) = leaf_texture(rgb, mask, pad_px=5)
    rows, cols = np.nonzero(mask)
    assert (row0, col0) == (rows.min() - 5, cols.min() - 5)
    assert rgba.shape == (np.ptp(rows) + 11, np.ptp(cols) + 11, 4)
    assert rgba.dtype == np.uint8


def test_alpha_is_the_mask_with_a_soft_edge() -> None:
    rgb, mask = synthetic_scan()
    rgba, (row0, col0) = leaf_texture(rgb, mask)
    h, w = rgba.shape[:2]
    crop = mask[row0 : row0 + h, col0 : col0 + w]
    alpha = rgba[:, :, 3]
    inside = cv2.distanceTransform(crop.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    outside = cv2.distanceTransform((~crop).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    assert np.all(alpha[inside >= 3] == 255)
    assert np.all(alpha[outside >= 3] == 0)  # outside and in the hole
    edge = alpha[(inside <= 1) & crop]
    ring = alpha[(outside <= 1) & ~crop]
    assert edge.min() >= 128 and edge.max() < 255  # anti-aliased, ~1 px ramp
    assert 0 < ring.max() < 128
    # Half coverage lies on the pixel edges: alpha >= 0.5 exactly on the tissue.
    assert np.array_equal(alpha >= 128, crop)


def test_no_background_halo() -> None:
    rgb, mask = synthetic_scan()
    rgba, (row0, col0) = leaf_texture(rgb, mask)
    colour = rgba[:, :, :3].astype(np.int64)
    alpha = rgba[:, :, 3]
    # Wherever the texture is (semi-)transparent, and in the first ring of fully transparent
    # texels, the colour is the tissue's, never the white background or the pale fringe.
    for region in (alpha <= 127, (alpha > 0) & (alpha < 255), first_ring_outside(alpha)):
        assert region.any()
        d_tissue = np.abs(colour[region] - GREEN).max(axis=1)
        assert d_tissue.max() <= 12
    # Everything, even far outside, is tissue-coloured (mipmaps average it in).
    assert np.abs(colour - GREEN).max() <= 12
    # Interior texels keep the scan's colour exactly.
    h, w = rgba.shape[:2]
    crop_mask = mask[row0 : row0 + h, col0 : col0 + w]
    inside = cv2.distanceTransform(crop_mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    deep = inside > 2
    assert np.array_equal(rgba[deep, :3], rgb[row0 : row0 + h, col0 : col0 + w][deep])


def test_bleed_zero_keeps_the_fringe() -> None:
    rgb, mask = synthetic_scan()
    rgba, (row0, col0) = leaf_texture(rgb, mask, bleed_px=0)
    h, w = rgba.shape[:2]
    crop = mask[row0 : row0 + h, col0 : col0 + w]
    assert np.array_equal(rgba[crop, :3], rgb[row0 : row0 + h, col0 : col0 + w][crop])


def test_leaf_touching_the_border_keeps_its_padding() -> None:
    rgb, mask = synthetic_scan()
    rgba, (_row0, col0) = leaf_texture(rgb[:, 60:], mask[:, 60:], pad_px=4)
    assert col0 == -4 and rgba.shape[1] == mask[:, 60:].any(axis=0).nonzero()[0].max() + 1 + 8
    assert np.all(rgba[:, :3, 3] == 0) and rgba[:, 3, 3].max() < 128
    assert np.abs(rgba[:, :4, :3].astype(int) - GREEN).max() <= 12


def test_input_types() -> None:
    rgb, mask = synthetic_scan()
    a, off_a = leaf_texture(rgb, mask)
    b, off_b = leaf_texture(rgb.astype(np.float64) / 255.0, mask.astype(np.uint8))
    c, _ = leaf_texture(np.dstack([rgb, np.full(mask.shape, 255, np.uint8)]), mask)
    assert off_a == off_b
    assert np.array_equal(a, b) and np.array_equal(a, c)
    grey, _ = leaf_texture(rgb[:, :, 1], mask)
    assert np.all(grey[:, :, 0] == grey[:, :, 1])


def test_bad_input() -> None:
    rgb, mask = synthetic_scan()
    with pytest.raises(ValueError, match="mask"):
        leaf_texture(rgb, mask[1:])
    with pytest.raises(ValueError, match="tissue"):
        leaf_texture(rgb, np.zeros_like(mask))


def test_texture_coordinates() -> None:
    rgb, mask = synthetic_scan()
    rgba, offset = leaf_texture(rgb, mask)
    h, w = rgba.shape[:2]
    rows, cols = np.nonzero(mask)
    pts = np.stack([rows, cols], axis=1).astype(float)
    uv = texture_coordinates(pts, offset, rgba.shape)
    assert uv.shape == (pts.shape[0], 2)
    assert uv.min() >= 0.0 and uv.max() <= 1.0
    # u runs along columns, v along rows from the first row; a texel centre maps to it.
    texel = np.stack([uv[:, 1] * h - 0.5, uv[:, 0] * w - 0.5], axis=1)
    assert np.allclose(texel + offset, pts)
    assert np.all(rgba[texel[:, 0].astype(int), texel[:, 1].astype(int), 3] >= 128)
    # The texture's corners and points outside it clamp to [0, 1].
    corners = [[offset[0] - 0.5, offset[1] - 0.5], [offset[0] + h - 0.5, offset[1] + w - 0.5]]
    assert np.allclose(texture_coordinates(corners, offset, rgba.shape), [[0, 0], [1, 1]])
    assert np.allclose(texture_coordinates([[-1e6, 1e6]], offset, rgba.shape), [[1.0, 0.0]])


def test_real_scan_has_no_halo(scans_dir: Path) -> None:
    scan = scans_dir / "leafareavision__prepared_img1.jpg"
    tool = scans_dir / "leafareavision__prepared_img1_toolmask.jpg"
    rgb = np.asarray(Image.open(scan).convert("RGB"))
    raw = (np.asarray(Image.open(tool).convert("L")) > 127).astype(np.uint8)
    _n, labels, stats, _ = cv2.connectedComponentsWithStats(raw, connectivity=8)
    mask = labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    rgba, (row0, col0) = leaf_texture(rgb, mask)
    h, w = rgba.shape[:2]
    crop_mask = mask[row0 : row0 + h, col0 : col0 + w]
    crop_rgb = rgb[row0 : row0 + h, col0 : col0 + w].astype(np.float64)
    inside = cv2.distanceTransform(crop_mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    brightness = rgba[:, :, :3].astype(np.float64).mean(axis=2)
    tissue = float(np.median(crop_rgb[inside > 5].mean(axis=1)))
    background = float(np.median(crop_rgb[~crop_mask].mean(axis=1)))
    assert background - tissue > 100  # a dark leaf on a light scanner lid
    alpha = rgba[:, :, 3]
    for region in (alpha <= 127, first_ring_outside(alpha)):
        halfway = (tissue + background) / 2
        assert np.mean(brightness[region] < halfway) > 0.999
    # The scan's own pixels just outside the leaf would have failed that check.
    assert (
        np.mean(crop_rgb[first_ring_outside(alpha)].mean(axis=1) < (tissue + background) / 2) < 0.9
    )
