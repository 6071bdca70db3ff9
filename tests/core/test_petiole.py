"""Petiole / blade split: real silhouettes (measured by hand), synthetic leaves of known shape."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from leafstudio.digitize.petiole import PetioleSplit, split_petiole

PX_PER_CM_300DPI = 300 / 2.54
PX_PER_MM_300DPI = 300 / 25.4

# Hand measurements on the five 300-dpi PetioleBorder silhouettes (leaf white).
# * junction: read by eye on 4x zooms with a 10-px grid (where the blade's edges leave the
#   petiole's sides; for Ginkgo, whose wedge-shaped base widens gradually, where the
#   petiole's left edge starts to curve away; for Acer platanoides, the apex of the two
#   narrow notches beside the petiole).
# * length: the petiole's centre traced row by row (midpoint of its tissue run in each
#   image row, smoothed over 3 rows) from that junction to the free end (for Hedera, the
#   end of the upper of the two torn flaps; the lower strand is about as long).
# Tolerances: 0.3 cm on the length (the junction is uncertain by about 2 mm where the
# transition is gradual, the ragged torn ends by about 1 mm), 30 px (2.5 mm) on the junction.
# ratio: bound on width(1 mm before the junction) / width(3 mm after it, along the
# midrib); the Ginkgo wedge widens slowly, so its bound is looser.
REAL_CASES = {
    "AcerCampestre": {"length_cm": 8.09, "junction": (793, 563), "ratio": 0.35},
    "Acer_platanoides": {"length_cm": 7.80, "junction": (1308, 850), "ratio": 0.35},
    "GinkgoBiloba": {"length_cm": 6.41, "junction": (815, 688), "ratio": 0.60},
    "Hedera_helix": {"length_cm": 11.55, "junction": (1067, 630), "ratio": 0.35},
    "Liquidambar_styraciflua": {"length_cm": 12.10, "junction": (2029, 1250), "ratio": 0.35},
}
LENGTH_TOLERANCE_CM = 0.3
JUNCTION_TOLERANCE_PX = 30.0


def load_silhouette(scans_dir: Path, name: str) -> NDArray[np.bool_]:
    path = scans_dir / f"petioleborder__{name}_mask.png"
    return np.asarray(Image.open(path).convert("L")) > 127


@pytest.fixture(scope="module")
def real_splits(scans_dir: Path) -> dict[str, tuple[NDArray[np.bool_], PetioleSplit]]:
    out = {}
    for name in REAL_CASES:
        mask = load_silhouette(scans_dir, name)
        out[name] = (mask, split_petiole(mask, px_per_cm=PX_PER_CM_300DPI))
    return out


def _width_at(dist: NDArray[np.float32], point: NDArray[np.float64]) -> float:
    r, c = (round(v) for v in point)
    return float(2.0 * dist[r, c] - 1.0)


def _along(line: NDArray[np.float64], s_px: float) -> NDArray[np.float64]:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    return np.array([np.interp(s_px, s, line[:, 0]), np.interp(s_px, s, line[:, 1])])


@pytest.mark.parametrize("name", list(REAL_CASES))
def test_real_petiole_length_and_junction(real_splits, name: str) -> None:
    mask, split = real_splits[name]
    case = REAL_CASES[name]
    assert split.present
    assert split.length_cm == pytest.approx(case["length_cm"], abs=LENGTH_TOLERANCE_CM)
    assert split.length_cm == pytest.approx(split.length_px / PX_PER_CM_300DPI)
    d_junction = math.dist(split.junction_px, case["junction"])
    assert d_junction <= JUNCTION_TOLERANCE_PX, (name, split.junction_px)
    # The scans show the petiole hanging down to the bottom edge and the blade above it.
    rows = mask.shape[0]
    assert split.base_px[0] > 0.9 * rows
    assert split.tip_px[0] < 0.1 * rows
    # Plausible petiole widths: 0.5 to 3 mm.
    assert 0.5 <= split.mean_width_px / PX_PER_MM_300DPI <= 3.0


@pytest.mark.parametrize("name", list(REAL_CASES))
def test_real_junction_is_on_the_narrow_to_wide_transition(real_splits, name: str) -> None:
    mask, split = real_splits[name]
    dist = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    # The widest local width within 1 mm of a probe point (the ridge near it).
    r = round(PX_PER_MM_300DPI)
    ridge = cv2.dilate(dist, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1)))
    line = split.centreline_px
    before = _width_at(dist, _along(line, split.length_px - PX_PER_MM_300DPI))
    junction = np.asarray(split.junction_px)
    midrib = np.asarray(split.tip_px) - junction
    midrib /= np.linalg.norm(midrib)
    after = _width_at(ridge, junction + 3 * PX_PER_MM_300DPI * midrib)
    assert before < REAL_CASES[name]["ratio"] * after, (name, before, after)
    # ... and 1 mm before the junction the tissue is still petiole-narrow.
    assert before < 2.5 * float(np.median(split.width_profile_px))


@pytest.mark.parametrize("name", list(REAL_CASES))
def test_real_masks_partition_the_leaf(real_splits, name: str) -> None:
    mask, split = real_splits[name]
    _n, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    leaf = labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    assert not np.any(split.blade_mask & split.petiole_mask)
    assert np.array_equal(split.blade_mask | split.petiole_mask, leaf)
    # The petiole is a small part of the leaf, and one piece of blade remains.
    assert 0.001 < split.petiole_mask.sum() / leaf.sum() < 0.1
    n_blade, _ = cv2.connectedComponents(split.blade_mask.astype(np.uint8), connectivity=8)
    assert n_blade == 2
    # The centreline runs through the petiole mask.
    pts = np.rint(split.centreline_px[1:-3]).astype(int)
    assert split.petiole_mask[pts[:, 0], pts[:, 1]].mean() > 0.95
    # The midrib joins junction and tip; the tip is on the blade.
    assert np.allclose(split.midrib_px, [split.junction_px, split.tip_px])
    assert split.blade_length_px == pytest.approx(math.dist(split.junction_px, split.tip_px))
    tr, tc = (round(v) for v in split.tip_px)
    assert split.blade_mask[max(tr - 1, 0) : tr + 2, max(tc - 1, 0) : tc + 2].any()


@pytest.mark.parametrize("name", ["Hedera_helix", "AcerCampestre"])
def test_real_split_does_not_depend_on_orientation(real_splits, name: str) -> None:
    mask, split = real_splits[name]
    for turned in (np.rot90(mask), mask[:, ::-1]):
        other = split_petiole(turned)
        assert other.present
        assert other.length_px == pytest.approx(split.length_px, rel=0.02)


# ---------------------------------------------------------------------------------------------
# synthetic leaves


def curved_petiole_leaf(
    thickness: int, amplitude: float
) -> tuple[NDArray[np.uint8], float, NDArray[np.float64], float]:
    """An elliptic blade and a sine-curved petiole drawn with OpenCV.

    Returns the mask, the petiole's true length (arc length outside the blade plus the
    round cap OpenCV puts on thick lines), the true junction (where the curve leaves the
    ellipse) and the leaf's length.
    """
    img = np.zeros((900, 600), np.uint8)
    centre_rc, semi_rc = (260.0, 300.0), (200.0, 150.0)
    cv2.ellipse(img, (300, 260), (150, 200), 0, 0, 360, 1, -1)
    t = np.linspace(0.0, 400.0, 4001)
    rows = 420.0 + t
    cols = 300.0 + amplitude * np.sin(np.pi * t / 400.0)
    cv2.polylines(
        img,
        [np.round(np.stack([cols, rows], 1) * 16).astype(np.int32)],
        False,
        1,
        thickness,
        cv2.LINE_8,
        4,
    )
    inside = ((rows - centre_rc[0]) / semi_rc[0]) ** 2 + ((cols - centre_rc[1]) / semi_rc[1]) ** 2
    k = int(np.nonzero(inside > 1.0)[0][0])
    curve = np.stack([rows, cols], axis=1)
    arc = float(np.hypot(*np.diff(curve[k:], axis=0).T).sum())
    leaf_length = rows[-1] + thickness / 2 - (centre_rc[0] - semi_rc[0])
    return img, arc + thickness / 2, curve[k], leaf_length


@pytest.mark.parametrize(
    ("thickness", "amplitude"), [(9, 60.0), (15, 100.0), (5, 0.0), (11, -80.0)]
)
def test_synthetic_curved_petiole(thickness: int, amplitude: float) -> None:
    mask, true_length, true_junction, leaf_length = curved_petiole_leaf(thickness, amplitude)
    split = split_petiole(mask, px_per_cm=50.0)
    assert split.present
    assert split.length_px == pytest.approx(true_length, rel=0.05)
    assert math.dist(split.junction_px, true_junction) <= 0.02 * leaf_length
    assert split.length_cm == pytest.approx(split.length_px / 50.0)
    # The free end is the bottom of the drawn curve, the tip on the top of the ellipse (the
    # rounded apex is flat there, so the tip may slide along it when the petiole is tilted).
    assert math.dist(split.base_px, (820.0 + thickness / 2, 300.0)) < 0.02 * leaf_length
    assert split.tip_px[0] == pytest.approx(60.0, abs=5.0)
    assert split.tip_px[1] == pytest.approx(300.0, abs=40.0)
    # Centreline samples about every pixel, base first, ending at the junction.
    steps = np.hypot(*np.diff(split.centreline_px, axis=0).T)
    assert steps[1:].max() < 1.5
    assert np.allclose(split.centreline_px[0], split.base_px)
    assert np.allclose(split.centreline_px[-1], split.junction_px)
    assert split.width_profile_px.shape == (split.centreline_px.shape[0],)
    assert split.mean_width_px == pytest.approx(thickness, abs=3.0)


def test_synthetic_petiole_ignores_specks() -> None:
    mask, _true_length, _, _ = curved_petiole_leaf(9, 60.0)
    clean = split_petiole(mask)
    rng = np.random.default_rng(0)
    noisy = mask.copy()
    for r, c in rng.integers(0, [900, 600], size=(40, 2)):
        if not mask[max(r - 6, 0) : r + 7, max(c - 6, 0) : c + 7].any():
            noisy[r : r + 3, c : c + 3] = 1
    split = split_petiole(noisy)
    assert split.length_px == pytest.approx(clean.length_px, rel=1e-9)
    assert not np.any((split.blade_mask | split.petiole_mask) & ~mask.astype(bool))


def _no_petiole_masks() -> dict[str, NDArray[np.uint8]]:
    ellipse = np.zeros((600, 500), np.uint8)
    cv2.ellipse(ellipse, (250, 300), (120, 220), 20, 0, 360, 1, -1)
    disc = np.zeros((600, 600), np.uint8)
    cv2.circle(disc, (300, 300), 200, 1, -1)
    star = np.zeros((600, 600), np.uint8)
    angle = np.linspace(0, 2 * np.pi, 11)[:-1]
    radius = np.where(np.arange(10) % 2 == 0, 250, 100)
    pts = np.stack([300 + radius * np.sin(angle), 300 - radius * np.cos(angle)], 1)
    cv2.fillPoly(star, [pts.astype(np.int32)], 1)
    yy, xx = np.mgrid[:800, :400]
    lanceolate = ((xx + 100) ** 2 + (yy - 400) ** 2 < 380**2) & (
        (xx - 500) ** 2 + (yy - 400) ** 2 < 380**2
    )
    return {
        "ellipse": ellipse,
        "disc": disc,
        "star": star,
        "lanceolate": lanceolate.astype(np.uint8),
    }


@pytest.mark.parametrize("name", ["ellipse", "disc", "star", "lanceolate"])
def test_no_petiole_is_reported_not_invented(name: str) -> None:
    mask = _no_petiole_masks()[name]
    split = split_petiole(mask, px_per_cm=40.0)
    assert not split.present
    assert split.length_px == 0.0 and split.length_cm == 0.0
    assert split.centreline_px.shape == (0, 2)
    assert not split.petiole_mask.any()
    assert np.array_equal(split.blade_mask, mask.astype(bool))
    assert split.junction_px == split.base_px
    # Base and tip are opposite ends of the blade, base lower in the image.
    assert split.base_px[0] > split.tip_px[0]
    assert split.blade_length_px > 0.8 * np.ptp(np.nonzero(mask)[0])


def test_no_petiole_ellipse_axis() -> None:
    split = split_petiole(_no_petiole_masks()["ellipse"])
    # cv2's 20-degree ellipse: its major axis is 20 degrees off the image's vertical.
    d_row, d_col = split.axis_px
    assert abs(math.degrees(math.atan2(-d_col, -d_row))) == pytest.approx(20.0, abs=2.0)
    assert split.blade_length_px == pytest.approx(440.0, abs=4.0)
    assert split.blade_width_px == pytest.approx(240.0, abs=6.0)


def test_split_without_scale_has_no_cm() -> None:
    mask, _, _, _ = curved_petiole_leaf(9, 60.0)
    split = split_petiole(mask)
    assert split.px_per_cm is None
    assert split.length_cm is None and split.mean_width_cm is None
    assert split.blade_length_cm is None


@pytest.mark.parametrize(
    "bad", [np.zeros((10, 10, 3), np.uint8), np.zeros((20, 20), np.uint8), np.zeros((0, 5))]
)
def test_split_rejects_bad_masks(bad: NDArray[np.generic]) -> None:
    with pytest.raises(ValueError, match="mask"):
        split_petiole(bad)


def test_split_rejects_bad_scale() -> None:
    mask, _, _, _ = curved_petiole_leaf(9, 60.0)
    with pytest.raises(ValueError, match="px_per_cm"):
        split_petiole(mask, px_per_cm=-1.0)
