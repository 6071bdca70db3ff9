"""find_scale: the user first, then graph paper, then a DPI tag that looks like a flatbed's."""

from __future__ import annotations

import io
import math
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest
from PIL import Image

from leafstudio import testing as synthetic
from leafstudio.digitize.read import Scan, read_scan
from leafstudio.digitize.scale import (
    GridDetection,
    ScaleEstimate,
    detect_grid,
    find_scale,
    grid_period_px,
)
from leafstudio.digitize.segment import segment_leaves

INK = np.array([86.0, 168.0, 158.0])  # the cyan-green of printed graph paper


def line_cover(n: int, period: float, width: float, phase: float) -> np.ndarray:
    """Fraction of each pixel 0..n-1 covered by lines ``width`` wide every ``period`` pixels."""
    j = np.arange(n, dtype=np.float64)
    nearest = np.round((j - phase) / period)
    cover = np.zeros(n)
    for dk in (-1.0, 0.0, 1.0):
        centre = phase + (nearest + dk) * period
        cover += np.clip(
            np.minimum(j + 0.5, centre + width / 2) - np.maximum(j - 0.5, centre - width / 2),
            0,
            None,
        )
    return np.clip(cover, 0.0, 1.0)


def graph_paper(
    shape: tuple[int, int],
    period: float,
    *,
    major: int | None = 10,
    seed: int = 0,
) -> np.ndarray:
    """Anti-aliased graph paper: light minor lines every ``period`` px, heavy every ``major``."""
    rng = np.random.default_rng(seed)
    alphas = []
    for n in shape:
        phase = rng.uniform(0, period * (major or 1))
        alpha = 0.45 * line_cover(n, period, max(0.08 * period, 0.6), phase)
        if major:
            heavy = 0.8 * line_cover(n, period * major, max(0.2 * period, 1.2), phase)
            alpha = np.maximum(alpha, heavy)
        alphas.append(alpha)
    ink = 1 - (1 - alphas[0][:, None]) * (1 - alphas[1][None, :])
    paper = np.array([247.0, 247.0, 241.0])
    image = paper * (1 - ink[..., None]) + INK * ink[..., None]
    image += rng.normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8)


def with_leaf(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lay a green elliptic leaf in the middle; returns the image and the leaf mask."""
    height, width = image.shape[:2]
    rr, cc = np.mgrid[:height, :width]
    leaf = ((rr - height / 2) / (0.3 * height)) ** 2 + ((cc - width / 2) / (0.2 * width)) ** 2 < 1
    out = image.copy()
    out[leaf] = (45, 110, 35)
    return out, leaf


def scan_of(
    rgb: np.ndarray, dpi: tuple[float, float] | None = None, exif: dict[str, str] | None = None
) -> Scan:
    return Scan(
        rgb=rgb,
        path=None,
        dpi=dpi,
        size_px=(rgb.shape[1], rgb.shape[0]),
        sha256="",
        exif=MappingProxyType(exif or {}),
    )


def jpeg_round_trip(rgb: np.ndarray, quality: int) -> np.ndarray:
    buffer = io.BytesIO()
    Image.fromarray(rgb).save(buffer, format="JPEG", quality=quality)
    return np.asarray(Image.open(io.BytesIO(buffer.getvalue())).convert("RGB"))


# ---------------------------------------------------------------------------------------------
# The user's word


def test_user_scale_wins_over_grid_and_tag() -> None:
    rgb, leaf = with_leaf(graph_paper((900, 700), 11.811))
    scan = scan_of(rgb, dpi=(300.0, 300.0))
    estimate = find_scale(scan, leaf, px_per_cm=50.0)
    assert estimate == ScaleEstimate(50.0, "user", estimate.note) and "as given" in estimate.note
    by_dpi = find_scale(scan, leaf, dpi=254.0)
    assert by_dpi.source == "user" and by_dpi.px_per_cm == pytest.approx(100.0)
    assert by_dpi.dpi == pytest.approx(254.0)
    assert find_scale(scan, leaf, px_per_cm=20.0, dpi=254.0).px_per_cm == 20.0


@pytest.mark.parametrize("bad", [0.0, -3.0, math.nan, math.inf, "many"])
def test_user_scale_must_be_a_positive_number(bad: object) -> None:
    scan = scan_of(np.full((50, 50, 3), 250, np.uint8))
    with pytest.raises(ValueError):
        find_scale(scan, px_per_cm=bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        find_scale(scan, dpi=bad)  # type: ignore[arg-type]


def test_mask_must_match_the_scan() -> None:
    scan = scan_of(np.full((50, 60, 3), 250, np.uint8))
    with pytest.raises(ValueError, match="mask shape"):
        find_scale(scan, np.zeros((60, 50), bool))


# ---------------------------------------------------------------------------------------------
# Graph paper


@pytest.mark.parametrize(
    ("period", "major"),
    [(3.937, 10), (5.906, 10), (7.3, 5), (11.811, 10), (15.748, 10), (23.622, 5), (9.0, None)],
)
def test_grid_period_within_1_percent_with_the_leaf_masked(
    period: float, major: int | None
) -> None:
    rgb, leaf = with_leaf(graph_paper((1000, 800), period, major=major, seed=int(period * 10)))
    rgb = jpeg_round_trip(rgb, 90)
    found = detect_grid(rgb, ~leaf)
    assert isinstance(found, GridDetection)
    assert found.minor_period_px == pytest.approx(period, rel=0.01)
    assert found.major_multiple == major
    assert found.axes == "both"
    assert grid_period_px(rgb, ~leaf) == pytest.approx(period, rel=0.01)


def test_graph_paper_gives_the_scale_assuming_1_mm_squares() -> None:
    period = 11.811  # 1 mm at 300 dpi
    rgb, leaf = with_leaf(graph_paper((1200, 900), period))
    estimate = find_scale(scan_of(rgb), leaf)  # an array: no DPI tag at all
    assert estimate.source == "grid"
    assert estimate.px_per_cm == pytest.approx(10 * period, rel=0.01)
    assert "assumed 1 mm" in estimate.note


def test_grid_beats_a_wrong_dpi_tag() -> None:
    rgb, leaf = with_leaf(graph_paper((1200, 900), 11.811))
    estimate = find_scale(scan_of(rgb, dpi=(72.0, 72.0)), leaf)
    assert estimate.source == "grid" and estimate.px_per_cm == pytest.approx(118.11, rel=0.01)


def test_a_believable_dpi_tag_reads_2_mm_paper_right() -> None:
    # 2 mm squares with 1 cm majors (every 5) at 300 dpi: 23.62 px squares. Alone this is
    # read as 1 mm paper (a documented misreading); a flatbed DPI tag tells 2 mm apart.
    rgb, leaf = with_leaf(graph_paper((1200, 900), 23.622, major=5))
    alone = find_scale(scan_of(rgb), leaf)
    assert alone.source == "grid" and alone.px_per_cm == pytest.approx(236.2, rel=0.01)
    tagged = find_scale(scan_of(rgb, dpi=(300.0, 300.0)), leaf)
    assert tagged.source == "grid" and tagged.px_per_cm == pytest.approx(118.11, rel=0.01)
    assert "2 mm" in tagged.note


def test_plain_grid_without_heavier_lines_is_not_trusted() -> None:
    rgb, leaf = with_leaf(graph_paper((900, 700), 12.5, major=None))
    assert grid_period_px(rgb, ~leaf) == pytest.approx(12.5, rel=0.01)
    estimate = find_scale(scan_of(rgb), leaf)
    assert estimate.source == "unknown" and estimate.px_per_cm is None
    assert "no heavier lines" in estimate.note


@pytest.mark.parametrize("quality", [None, 75, 40])
def test_plain_paper_has_no_grid(quality: int | None) -> None:
    rng = np.random.default_rng(7)
    paper = np.clip(rng.normal(240, 3, (800, 600, 3)), 0, 255).astype(np.uint8)
    if quality is not None:  # JPEG's 8 x 8 blocks are periodic too: they must not count
        paper = jpeg_round_trip(paper, quality)
    rgb, leaf = with_leaf(paper)
    assert detect_grid(rgb, ~leaf) is None
    assert grid_period_px(rgb, None) is None  # not on the whole page
    assert grid_period_px(rgb, ~leaf) is None  # nor on the paper around the leaf


@pytest.mark.parametrize("dpi", [100, 150, 300, pytest.param(600, marks=pytest.mark.slow)])
def test_synthetic_graph_paper_scans(dpi: float, tmp_path: Path) -> None:
    spec = synthetic.ScanSpec(
        dpi=dpi, background="graph-paper", jpeg_quality=90, rotation_deg=25, margin_cm=1.5
    )
    small_leaf = synthetic.LeafSpec(
        blade_length_cm=4.0, blade_width_cm=2.5, petiole_length_cm=1.5, holes=1
    )
    made = synthetic.synthesize_scan(small_leaf, spec, rng=int(dpi))
    assert made.grid_period_px is not None
    period = grid_period_px(made.image_rgb, ~made.mask)
    assert period == pytest.approx(made.grid_period_px, rel=0.01)
    # The whole chain, as the app runs it: file (with a lying 72 dpi tag), read, segment, scale.
    path = tmp_path / "scan.png"
    synthetic.write_scan(made, path, dpi=72.0)
    scan = read_scan(path)
    leaf = segment_leaves(scan.rgb)[0].mask
    estimate = find_scale(scan, leaf)
    assert estimate.source == "grid"
    assert estimate.px_per_cm == pytest.approx(made.px_per_cm, rel=0.01)


# ---------------------------------------------------------------------------------------------
# DPI tag rules


def a4_page(dpi: float) -> tuple[np.ndarray, np.ndarray]:
    width, height = round(8.27 * dpi), round(11.69 * dpi)
    rng = np.random.default_rng(0)
    return with_leaf(np.clip(rng.normal(240, 2, (height, width, 3)), 0, 255).astype(np.uint8))


def test_flatbed_dpi_tag_is_used() -> None:
    rgb, leaf = a4_page(100)
    estimate = find_scale(scan_of(rgb, dpi=(100.0, 100.0), exif={"Model": "LiDE 200"}), leaf)
    assert estimate.source == "dpi-tag"
    assert estimate.px_per_cm == pytest.approx(100 / 2.54)
    assert "flatbed" in estimate.note


@pytest.mark.parametrize(
    ("dpi", "exif", "why"),
    [
        ((300.0, 300.0), {"Make": "NIKON", "ExposureTime": "0.033", "FNumber": "3.0"}, "camera"),
        ((72.0, 72.0), {}, "screen default"),
        ((96.0, 96.0), {}, "screen default"),
        ((1500.0, 1500.0), {}, "outside"),
        ((300.0, 600.0), {}, "differs between the axes"),
        ((20.0, 20.0), {}, "outside"),
        (None, {}, "no dpi tag"),
    ],
)
def test_untrustworthy_dpi_tags(
    dpi: tuple[float, float] | None, exif: dict[str, str], why: str
) -> None:
    rgb, leaf = a4_page(100)
    estimate = find_scale(scan_of(rgb, dpi=dpi, exif=exif), leaf)
    assert estimate.source == "unknown" and estimate.px_per_cm is None
    assert why in estimate.note.lower(), estimate.note


def test_dpi_tag_implying_an_impossible_page_or_leaf() -> None:
    rgb = np.full((2691, 1920, 3), 235, np.uint8)  # leafscanr's size...
    tiny_page = find_scale(scan_of(rgb, dpi=(1000.0, 1000.0)))  # ...at 1000 dpi: 1.9 x 2.7 in
    assert tiny_page.source == "unknown" and "page" in tiny_page.note
    big = np.full((6000, 6000, 3), 235, np.uint8)  # 20 x 20 in at 300 dpi: no flatbed
    assert find_scale(scan_of(big, dpi=(300.0, 300.0))).source == "unknown"
    rgb, _ = a4_page(100)
    speck = np.zeros(rgb.shape[:2], bool)
    speck[500:503, 400:403] = True  # a "leaf" 0.08 cm long at 100 dpi
    estimate = find_scale(scan_of(rgb, dpi=(100.0, 100.0)), speck)
    assert estimate.source == "unknown" and "leaf" in estimate.note


# ---------------------------------------------------------------------------------------------
# Real scans


def leaf_of(scan: Scan) -> np.ndarray:
    mask = np.zeros(scan.rgb.shape[:2], bool)
    for region in segment_leaves(scan.rgb):
        mask[region.slices] |= region.crop_mask
    return mask


@pytest.mark.parametrize(
    ("name", "source", "px_per_cm", "why"),
    [
        ("plantcvmulti__O_HLP_1_P_LEAF_2022-12-07_09_32_15.jpg", "unknown", None, "camera"),
        ("leafscanr__demo_image.jpg", "unknown", None, "2400 dpi"),
        ("plimanimages__leaf.jpg", "unknown", None, "screen default"),
        ("leafareavision__prepared_img1.jpg", "unknown", None, "no dpi tag"),
        ("leafareavision__raw_img1.jpg", "dpi-tag", 400 / 2.54, "flatbed"),
        ("datacarpentry__leaf.jpg", "dpi-tag", 300 / 2.54, "flatbed"),
        ("leafarea__A1-01.jpeg", "dpi-tag", 100 / 2.54, "flatbed"),
        ("leafarea__A300-2.jpeg", "dpi-tag", 100 / 2.54, "flatbed"),
    ],
)
def test_real_scans(
    scans_dir: Path, name: str, source: str, px_per_cm: float | None, why: str
) -> None:
    scan = read_scan(scans_dir / name)
    estimate = find_scale(scan, leaf_of(scan))
    assert estimate.source == source, estimate.note
    if px_per_cm is None:
        assert estimate.px_per_cm is None
    else:
        assert estimate.px_per_cm == pytest.approx(px_per_cm, abs=0.01)
    assert why in estimate.note.lower(), estimate.note
    assert "grid in the background" in estimate.note  # no graph paper under any of these


def test_leafarea_dpi_agrees_with_its_826_px_per_21_cm(scans_dir: Path) -> None:
    scan = read_scan(scans_dir / "leafarea__A2.jpeg")
    estimate = find_scale(scan, leaf_of(scan))
    assert estimate.px_per_cm == pytest.approx(39.37, abs=0.01)
    assert estimate.px_per_cm == pytest.approx(826 / 21, rel=0.002)
