"""The synthetic scan generator: its truth must be the truth, or the digitizer tests lie."""

from __future__ import annotations

import json
import math
from functools import cache
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from leafstudio.testing import (
    BACKGROUNDS,
    COLOURS,
    SHAPES,
    LeafSpec,
    ScanSpec,
    SyntheticScan,
    synthesize_scan,
    write_scan,
)
from leafstudio.testing.raster import coverage as _coverage

CLEAN = ScanSpec(blur_px=0.0, noise_std=0.0)


@cache
def scan_of(leaf: LeafSpec, scan: ScanSpec = CLEAN, seed: int = 0) -> SyntheticScan:
    return synthesize_scan(leaf, scan, rng=seed)


def polyline_length(points: np.ndarray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum())


def shoelace(ring: np.ndarray) -> float:
    r, c = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.sum(r * np.roll(c, -1) - np.roll(r, -1) * c))


def midrib_frame(s: SyntheticScan) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Junction, unit vector junction -> tip, and the unit vector across, in (row, col)."""
    junction = np.array(s.junction_px)
    along = np.array(s.tip_px) - junction
    along /= np.hypot(*along)
    return junction, along, np.array([-along[1], along[0]])


# ---------------------------------------------------------------------------------------------
# Rasteriser


def test_coverage_is_exact_for_an_axis_aligned_rectangle() -> None:
    # rows 1.25..3.75, cols 0.6..2.1: every pixel's covered fraction is known in closed form
    ring = np.array([[1.25, 0.6], [1.25, 2.1], [3.75, 2.1], [3.75, 0.6]])
    cover = _coverage([ring], (5, 4), subrows=4)
    rows = np.array([0.0, 0.25, 1.0, 1.0, 0.25])  # 4 sub-rows per row: 1 of 4 inside at the ends
    cols = np.array([0.0, 0.9, 0.6, 0.0])  # pixel j spans [j - 0.5, j + 0.5]
    np.testing.assert_allclose(cover, np.outer(rows, cols), atol=1e-6)
    assert cover.sum() == pytest.approx(2.5 * 1.5, rel=1e-6)


def test_coverage_even_odd_rule_cuts_holes() -> None:
    outer = np.array([[0.0, 0.0], [0.0, 20.0], [20.0, 20.0], [20.0, 0.0]]) - 0.5
    inner = np.array([[5.0, 5.0], [5.0, 10.0], [10.0, 10.0], [10.0, 5.0]]) - 0.5
    cover = _coverage([outer, inner], (20, 20))
    assert cover.sum() == pytest.approx(400 - 25, rel=1e-6)
    assert cover[7, 7] == 0.0 and cover[15, 15] == 1.0


# ---------------------------------------------------------------------------------------------
# Areas, lengths, outlines


@pytest.mark.parametrize("shape", SHAPES)
def test_mask_area_matches_the_exact_tissue_area(shape: str) -> None:
    s = scan_of(LeafSpec(shape=shape, holes=2, petiole_curvature_per_cm=0.1))
    assert s.px_per_cm == pytest.approx(150 / 2.54)
    assert s.mask.sum() / s.px_per_cm**2 == pytest.approx(s.tissue_area_cm2, rel=0.005)
    assert s.blade_mask.sum() / s.px_per_cm**2 == pytest.approx(s.blade_area_cm2, rel=0.005)
    assert not np.any(s.blade_mask & ~s.mask)
    # the petiole is a real part of the tissue, the holes a real part of the filled area
    petiole_area = s.tissue_area_cm2 - s.blade_area_cm2
    assert 0.8 * 4.0 * 0.25 < petiole_area < 1.6 * 4.0 * 0.25
    assert s.filled_area_cm2 > s.tissue_area_cm2


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("rotation_deg", [0.0, 37.0])
def test_blade_length_and_width_measured_from_the_outline(shape: str, rotation_deg: float) -> None:
    leaf = LeafSpec(blade_length_cm=8.0, blade_width_cm=5.0, shape=shape)
    s = scan_of(leaf, ScanSpec(rotation_deg=rotation_deg, blur_px=0, noise_std=0))
    junction, along, across = midrib_frame(s)
    rel = s.blade_outline_px - junction
    length = (rel @ along).max() / s.px_per_cm
    width = np.ptp(rel @ across) / s.px_per_cm
    assert length == pytest.approx(8.0, rel=0.01)
    assert width == pytest.approx(5.0, rel=0.01)
    assert (s.blade_length_cm, s.blade_width_cm) == (8.0, 5.0)
    # tip and junction lie on the outline
    for point in (s.tip_px, s.junction_px):
        assert np.hypot(*(s.blade_outline_px - point).T).min() < 0.05
    assert np.hypot(*(np.array(s.tip_px) - junction)) / s.px_per_cm == pytest.approx(8.0)


@pytest.mark.parametrize("shape", ["ovate", "lobed", "cordate"])
def test_outlines_are_ccw_in_image_view_and_bound_the_masks(shape: str) -> None:
    s = scan_of(LeafSpec(shape=shape, petiole_curvature_per_cm=-0.2))
    for ring in (s.outline_px, s.blade_outline_px):
        assert ring.ndim == 2 and ring.shape[1] == 2 and len(ring) > 500
        assert shoelace(ring) > 0  # counter-clockwise as seen on screen
        steps = np.hypot(*np.diff(np.vstack([ring, ring[:1]]), axis=0).T)
        assert steps.min() > 1e-3 and np.median(steps) < 1.0  # open, dense, no duplicates
    assert shoelace(s.outline_px) / s.px_per_cm**2 == pytest.approx(s.filled_area_cm2, rel=1e-9)
    assert np.hypot(*(s.outline_px[0] - np.array(s.base_px))) < 0.3 * s.px_per_cm
    assert np.allclose(s.blade_outline_px[0], s.tip_px)
    # the masks agree with the outlines, pixel by pixel, away from the edges
    contour = s.outline_px[:, ::-1].astype(np.float32).reshape(-1, 1, 2)  # (x, y) for OpenCV
    rng = np.random.default_rng(0)
    rows = rng.uniform(0, s.mask.shape[0] - 1, 400)
    cols = rng.uniform(0, s.mask.shape[1] - 1, 400)
    for r, c in zip(np.rint(rows), np.rint(cols), strict=True):
        d = cv2.pointPolygonTest(contour, (float(c), float(r)), True)
        if abs(d) > 1.0:
            assert s.mask[int(r), int(c)] == (d > 0)


@pytest.mark.parametrize("curvature", [0.0, 0.15, -0.3])
def test_petiole_length_and_centreline(curvature: float) -> None:
    leaf = LeafSpec(petiole_length_cm=4.0, petiole_curvature_per_cm=curvature)
    s = scan_of(leaf)
    line = s.petiole_centreline_px
    assert s.petiole_length_cm == pytest.approx(4.0, rel=0.01)
    assert polyline_length(line) / s.px_per_cm == pytest.approx(4.0, rel=0.01)
    assert np.allclose(line[0], s.base_px) and np.allclose(line[-1], s.junction_px)
    # a circular arc of curvature k and length L has the chord 2 sin(k L / 2) / k
    chord = np.hypot(*(line[-1] - line[0])) / s.px_per_cm
    expected = 4.0 if curvature == 0 else 2 * math.sin(curvature * 2.0) / curvature
    assert chord == pytest.approx(expected, rel=1e-3)
    # positive curvature bends the petiole to the right on screen when the tip points up
    assert np.sign(line[0, 1] - line[-1, 1]) == np.sign(curvature)
    # the centreline runs inside the tissue, and its base is the far end from the blade
    inner = np.rint(line[5:-5]).astype(int)
    assert s.mask[inner[:, 0], inner[:, 1]].all()
    assert not s.blade_mask[inner[: len(inner) // 2, 0], inner[: len(inner) // 2, 1]].any()


def test_no_petiole() -> None:
    s = scan_of(LeafSpec(petiole_length_cm=0.0))
    assert s.petiole_centreline_px.shape == (0, 2)
    assert s.base_px == s.junction_px
    assert s.petiole_length_cm == 0.0
    assert s.tissue_area_cm2 == pytest.approx(s.blade_area_cm2)
    assert np.array_equal(s.mask, s.blade_mask)


def test_holes_are_holes() -> None:
    s = scan_of(LeafSpec(holes=4))
    assert s.holes_px.shape == (4, 3)
    rr, cc = np.mgrid[0 : s.mask.shape[0], 0 : s.mask.shape[1]]
    hole_area = 0.0
    for row, col, radius in s.holes_px:
        rho = np.hypot(rr - row, cc - col)
        assert not s.mask[rho < 0.8 * radius].any()
        assert not s.blade_mask[rho < 0.8 * radius].any()
        ring = (rho > 1.15 * radius + 1.5) & (rho < 1.15 * radius + 4)
        assert s.mask[ring].all() and s.blade_mask[ring].all()
        hole_area += math.pi * (radius / s.px_per_cm) ** 2
    assert s.filled_area_cm2 - s.tissue_area_cm2 == pytest.approx(hole_area, rel=0.03)
    # the background shows through a hole: a hole is brighter than the leaf around it
    row, col, radius = s.holes_px[0]
    inside = s.image_rgb[int(row) - 1 : int(row) + 2, int(col) - 1 : int(col) + 2].mean()
    assert inside > 200 > s.image_rgb[s.blade_mask].mean()


def test_impossible_holes_are_refused() -> None:
    with pytest.raises(ValueError, match="holes"):
        synthesize_scan(LeafSpec(blade_length_cm=1.0, blade_width_cm=0.4, holes=30), rng=0)


# ---------------------------------------------------------------------------------------------
# Page, background, scanner


@pytest.mark.parametrize("rotation_deg", [0.0, 30.0, -75.0, 180.0, 123.4])
def test_rotation_turns_the_leaf_counter_clockwise_on_screen(rotation_deg: float) -> None:
    s = scan_of(LeafSpec(), ScanSpec(rotation_deg=rotation_deg, dpi=60, noise_std=0))
    d_row, d_col = np.array(s.tip_px) - np.array(s.junction_px)
    angle = math.degrees(math.atan2(-d_row, d_col))
    assert (angle - (90.0 + rotation_deg) + 180.0) % 360.0 - 180.0 == pytest.approx(0, abs=0.5)
    # the tissue's pixels turn with it: their principal axis follows the midrib
    rows, cols = np.nonzero(s.blade_mask)
    cov = np.cov(np.vstack([cols, -rows]))
    _, evecs = np.linalg.eigh(cov)
    axis = math.degrees(math.atan2(evecs[1, 1], evecs[0, 1]))
    assert (axis - (90.0 + rotation_deg) + 90.0) % 180.0 - 90.0 == pytest.approx(0, abs=2.0)


def test_margins_keep_the_leaf_off_the_edges() -> None:
    s = scan_of(LeafSpec(petiole_curvature_per_cm=0.2), ScanSpec(margin_cm=1.5, noise_std=0))
    margin_px = 1.5 * s.px_per_cm
    height, width = s.mask.shape
    lo, hi = s.outline_px.min(axis=0), s.outline_px.max(axis=0)
    assert lo == pytest.approx([margin_px, margin_px], abs=1e-6)
    assert [height - 1 - hi[0], width - 1 - hi[1]] == pytest.approx([margin_px] * 2, abs=1.5)
    # the mask stays inside the outline's box (the acuminate tip is thinner than half a pixel
    # over its last half millimetre, so the mask's extent falls a little short there)
    rows, cols = np.nonzero(s.mask)
    assert lo[0] - 0.5 <= rows.min() <= lo[0] + 0.07 * s.px_per_cm
    assert lo[1] - 0.5 <= cols.min() <= lo[1] + 1 and hi[1] - 1 <= cols.max() <= hi[1] + 0.5


def background_pixels(s: SyntheticScan) -> np.ndarray:
    far = cv2.dilate(s.mask.astype(np.uint8), np.ones((41, 41), np.uint8)) == 0
    return s.image_rgb[far].astype(float)


@pytest.mark.parametrize(
    ("background", "check"),
    [
        ("white", lambda m: m.min() > 220),
        ("offwhite", lambda m: m.min() > 200 and m[0] > m[2] + 12),
        ("light-grey", lambda m: m.min() > 180 and m.max() < 215),
        ("graph-paper", lambda m: m.min() > 200),
        ("blue", lambda m: m[2] > 140 and m[2] > m[0] + 100),
        ("black", lambda m: m.max() < 40),
    ],
)
def test_background_statistics(background: str, check: object) -> None:
    s = scan_of(LeafSpec(), ScanSpec(background=background))
    mean = background_pixels(s).mean(axis=0)
    assert callable(check) and check(mean), (background, mean)
    assert (s.grid_period_px is not None) == (background == "graph-paper")


def test_every_background_and_colour_separates_leaf_from_page() -> None:
    assert len(BACKGROUNDS) == 6 and len(COLOURS) == 5
    for i, (background, colour) in enumerate(zip(BACKGROUNDS, [*COLOURS, "green"], strict=True)):
        s = scan_of(LeafSpec(colour=colour), ScanSpec(background=background, dpi=60), seed=i)
        leaf = s.image_rgb[cv2.erode(s.mask.astype(np.uint8), np.ones((5, 5))) > 0].mean(0)
        page = background_pixels(s).mean(axis=0)
        assert np.abs(leaf - page).max() > 40, (background, colour, leaf, page)


@pytest.mark.parametrize(("period_mm", "dpi"), [(1.0, 150.0), (5.0, 150.0), (2.0, 96.0)])
def test_graph_paper_period_is_the_spectral_peak(period_mm: float, dpi: float) -> None:
    spec = ScanSpec(background="graph-paper", grid_period_mm=period_mm, dpi=dpi, shadow=True)
    s = scan_of(LeafSpec(), spec)
    assert s.grid_period_px == pytest.approx(period_mm * dpi / 25.4)
    margin_rows = int(spec.margin_cm * s.px_per_cm) - 5
    rows = s.image_rgb[3:margin_rows, :, 0].astype(float)  # the top margin, clear of the leaf
    rows -= rows.mean(axis=1, keepdims=True)
    n = 16 * rows.shape[1]  # zero padding: fine frequency steps
    power = (np.abs(np.fft.rfft(rows * np.hanning(rows.shape[1]), n=n, axis=1)) ** 2).mean(0)
    freq = np.fft.rfftfreq(n)
    band = (freq > 3.0 / rows.shape[1]) & (freq < 1 / 2.2)
    peak_period = 1.0 / freq[band][np.argmax(power[band])]
    assert peak_period == pytest.approx(s.grid_period_px, rel=0.01)


def test_same_seed_same_scan_other_seed_other_scan() -> None:
    leaf, spec = LeafSpec(holes=2), ScanSpec(background="graph-paper", dust=5, shadow=True)
    a = synthesize_scan(leaf, spec, rng=7)
    b = synthesize_scan(leaf, spec, rng=7)
    c = synthesize_scan(leaf, spec, rng=8)
    assert np.array_equal(a.image_rgb, b.image_rgb) and np.array_equal(a.mask, b.mask)
    assert np.array_equal(a.holes_px, b.holes_px)
    assert not np.array_equal(a.image_rgb, c.image_rgb)
    assert not np.array_equal(a.holes_px, c.holes_px)
    generator = np.random.default_rng(7)
    assert np.array_equal(synthesize_scan(leaf, spec, rng=generator).image_rgb, a.image_rgb)


def test_blur_noise_and_jpeg_change_the_image_not_the_truth() -> None:
    clean = synthesize_scan(LeafSpec(), CLEAN, rng=3)
    rough = synthesize_scan(LeafSpec(), ScanSpec(blur_px=1.5, noise_std=4.0), rng=3)
    jpeg = synthesize_scan(LeafSpec(), ScanSpec(jpeg_quality=40), rng=3)
    for other in (rough, jpeg):
        assert np.array_equal(clean.mask, other.mask)
        assert clean.tissue_area_cm2 == other.tissue_area_cm2
        assert not np.array_equal(clean.image_rgb, other.image_rgb)

    def pixel_noise(s: SyntheticScan) -> float:  # std of the difference of neighbouring pixels
        page = background_pixels_mask(s)
        grey = s.image_rgb.astype(float).mean(axis=2)
        step = np.diff(grey, axis=1)[page[:, 1:] & page[:, :-1]]
        return float(step.std() / math.sqrt(2))

    # sensor noise of 4 per channel, after blur: about 4 / sqrt(3) in the channel mean
    assert pixel_noise(rough) == pytest.approx(4 / math.sqrt(3), rel=0.2)
    assert pixel_noise(clean) < 1.0

    # blur softens the leaf edge: the mean gradient along the outline drops
    def edge_gradient(s: SyntheticScan) -> float:
        grey = s.image_rgb.mean(axis=2)
        gy, gx = np.gradient(grey)
        edge = cv2.morphologyEx(s.mask.astype(np.uint8), cv2.MORPH_GRADIENT, np.ones((3, 3)))
        return float(np.hypot(gx, gy)[edge > 0].mean())

    assert edge_gradient(rough) < 0.8 * edge_gradient(clean)


def test_dust_lands_on_the_background_only() -> None:
    leaf = LeafSpec()
    clean = synthesize_scan(leaf, ScanSpec(noise_std=0, blur_px=0), rng=5)
    dusty = synthesize_scan(leaf, ScanSpec(noise_std=0, blur_px=0, dust=60), rng=5)
    page = ~cv2.dilate(clean.mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    dark_clean = (clean.image_rgb.min(axis=2) < 200) & page
    dark_dusty = (dusty.image_rgb.min(axis=2) < 200) & page
    assert dark_clean.sum() == 0 and dark_dusty.sum() > 30
    assert np.array_equal(clean.mask, dusty.mask)
    # no speck comes within 0.07 cm (4 px) of the leaf: the tissue's edge stays clean
    near = cv2.dilate(clean.mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert np.array_equal(clean.image_rgb[near], dusty.image_rgb[near])


def test_shadow_darkens_the_page_below_right_of_the_leaf() -> None:
    plain = synthesize_scan(LeafSpec(), ScanSpec(noise_std=0), rng=2)
    shaded = synthesize_scan(LeafSpec(), ScanSpec(noise_std=0, shadow=True), rng=2)
    ring = cv2.dilate(plain.mask.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    ring &= ~cv2.dilate(plain.mask.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    diff = plain.image_rgb.astype(float).mean(2) - shaded.image_rgb.astype(float).mean(2)
    assert diff[ring].max() > 20
    assert abs(diff[background_pixels_mask(plain)]).max() < 1


def background_pixels_mask(s: SyntheticScan) -> np.ndarray:
    return cv2.dilate(s.mask.astype(np.uint8), np.ones((41, 41), np.uint8)) == 0


# ---------------------------------------------------------------------------------------------
# Files and validation


@pytest.mark.parametrize("suffix", [".png", ".jpg"])
def test_written_file_round_trips_with_its_dpi(tmp_path: Path, suffix: str) -> None:
    s = scan_of(LeafSpec(), ScanSpec(dpi=150))
    path = tmp_path / f"scan{suffix}"
    write_scan(s, path, dpi=150.0, metadata={"truth": json.dumps(s.truth())})
    with Image.open(path) as image:
        assert image.mode == "RGB" and image.size == (s.image_rgb.shape[1], s.image_rgb.shape[0])
        dpi_x, dpi_y = image.info["dpi"]
        assert dpi_x == pytest.approx(150.0, abs=0.05) and dpi_y == pytest.approx(150.0, abs=0.05)
        pixels = np.asarray(image)
        if suffix == ".png":
            assert np.array_equal(pixels, s.image_rgb)
            truth = json.loads(image.info["truth"])
        else:
            assert np.abs(pixels.astype(int) - s.image_rgb).mean() < 3
            truth = json.loads(json.loads(image.info["comment"])["truth"])
    assert truth["tissue_area_cm2"] == pytest.approx(s.tissue_area_cm2)
    assert truth["leaf"]["shape"] == "ovate"


def test_written_dpi_can_disagree_with_the_scan(tmp_path: Path) -> None:
    s = scan_of(LeafSpec(), ScanSpec(dpi=60))
    write_scan(s, tmp_path / "a.png")
    write_scan(s, tmp_path / "b.jpeg", dpi=300)
    with Image.open(tmp_path / "a.png") as a, Image.open(tmp_path / "b.jpeg") as b:
        assert a.info["dpi"][0] == pytest.approx(60, abs=0.05)
        assert b.info["dpi"][0] == pytest.approx(300)
    with pytest.raises(ValueError, match="suffix"):
        write_scan(s, tmp_path / "c.bmp")


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: LeafSpec(blade_length_cm=0), "blade_length_cm"),
        (lambda: LeafSpec(blade_width_cm=-1), "blade_width_cm"),
        (lambda: LeafSpec(shape="round"), "shape"),
        (lambda: LeafSpec(colour="purple"), "colour"),
        (lambda: LeafSpec(petiole_length_cm=-1), "petiole_length_cm"),
        (lambda: LeafSpec(petiole_curvature_per_cm=10.0), "petiole_curvature_per_cm"),
        (lambda: LeafSpec(holes=-1), "holes"),
        (lambda: ScanSpec(dpi=0), "dpi"),
        (lambda: ScanSpec(background="plaid"), "background"),
        (lambda: ScanSpec(jpeg_quality=0), "jpeg_quality"),
        (lambda: ScanSpec(noise_std=-1), "noise_std"),
        (lambda: ScanSpec(dust=-2), "dust"),
        (lambda: ScanSpec(rotation_deg=math.nan), "rotation_deg"),
    ],
)
def test_bad_specs_are_refused(factory: object, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        assert callable(factory)
        factory()


def test_sample_scan_is_shipped_with_its_truth() -> None:
    from leafstudio.paths import samples_dir

    path = samples_dir() / "cornus_sample_scan.png"
    assert path.is_file() and path.stat().st_size < 1.5e6
    with Image.open(path) as image:
        assert image.mode == "RGB"
        dpi = image.info["dpi"][0]
        truth = json.loads(image.info["truth"])
        size = image.size
    assert dpi == pytest.approx(truth["dpi"], abs=0.05)
    assert truth["leaf"]["shape"] == "ovate" and truth["scan"]["background"] == "graph-paper"
    assert 6 <= truth["blade_length_cm"] <= 13 and 3 <= truth["blade_width_cm"] <= 9
    assert 2 <= truth["petiole_length_cm"] <= 6.5  # Cornus walteri, paper section 1
    # the recorded truth is what the generator makes from the recorded specs
    leaf = LeafSpec(**truth["leaf"])
    scan = ScanSpec(**truth["scan"])
    s = synthesize_scan(leaf, scan, rng=truth["seed"])
    assert (s.image_rgb.shape[1], s.image_rgb.shape[0]) == size
    assert s.tissue_area_cm2 == pytest.approx(truth["tissue_area_cm2"], rel=1e-9)
