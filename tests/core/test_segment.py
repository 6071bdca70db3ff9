"""segment_leaves / pick_leaf: leaves, not beds, shadows, dust or rulers; holes stay holes."""

from __future__ import annotations

import csv
import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from leafstudio import testing as synthetic
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import (
    BackgroundModel,
    LeafRegion,
    NoLeafFoundError,
    estimate_background,
    foreground_score,
    pick_leaf,
    segment_leaves,
)

GREEN = (45, 110, 35)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return np.count_nonzero(a & b) / max(int(np.count_nonzero(a | b)), 1)


def ellipse(
    shape: tuple[int, int], centre: tuple[float, float], radii: tuple[float, float]
) -> np.ndarray:
    rr, cc = np.mgrid[: shape[0], : shape[1]]
    inside = ((rr - centre[0]) / radii[0]) ** 2 + ((cc - centre[1]) / radii[1]) ** 2 < 1
    return np.asarray(inside, dtype=bool)


def scene(
    bed: tuple[int, int, int] = (238, 236, 230),
    leaf: tuple[int, int, int] = GREEN,
    shape: tuple[int, int] = (240, 320),
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """A noisy bed with one elliptic leaf (slightly blurred edge); returns image and truth."""
    rng = np.random.default_rng(seed)
    truth = ellipse(shape, (120, 150), (80, 45))
    image = np.empty((*shape, 3), np.float64)
    image[:] = bed
    image[truth] = leaf
    image += rng.normal(0, 2.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8), truth


# ---------------------------------------------------------------------------------------------
# Beds and leaf colours


@pytest.mark.parametrize(
    ("bed", "leaf"),
    [
        ((245, 245, 245), GREEN),  # white lid, green leaf
        ((232, 228, 215), (200, 180, 40)),  # off-white, yellow leaf
        ((238, 236, 230), (150, 60, 30)),  # red-brown autumn leaf
        ((238, 236, 230), (28, 24, 30)),  # near-black leaf
        ((200, 200, 200), GREEN),  # light grey lid
        ((20, 60, 230), GREEN),  # saturated blue card
        ((20, 60, 230), (120, 80, 40)),  # brown leaf on blue (complementary colours)
        ((25, 22, 24), (120, 160, 80)),  # black cloth, pale green leaf
        ((25, 22, 24), (190, 170, 60)),  # black cloth, chlorotic leaf
    ],
)
def test_one_leaf_on_each_kind_of_bed(
    bed: tuple[int, int, int], leaf: tuple[int, int, int]
) -> None:
    image, truth = scene(bed, leaf)
    regions = segment_leaves(image)
    assert len(regions) == 1
    assert iou(regions[0].mask, truth) > 0.97


def test_bed_colour_is_the_border_mode() -> None:
    image, _ = scene((20, 60, 230))
    model = estimate_background(image)
    assert isinstance(model, BackgroundModel)
    assert not model.is_neutral and model.chroma > 50
    white = estimate_background(scene((245, 245, 245))[0])
    assert white.is_neutral and white.lab[0] > 90


def test_white_paper_round_a_grey_lid_is_background() -> None:
    # leafscanr-style: a light grey lid with pure-white padded regions and a white patch.
    image, truth = scene((200, 200, 198))
    image[:, 260:] = 255
    image[180:, 200:] = 255
    image[20:60, 20:70] = 252
    regions = segment_leaves(image)
    assert len(regions) == 1 and iou(regions[0].mask, truth) > 0.97


def test_vignetted_blue_card_stays_background() -> None:
    image, truth = scene((20, 60, 230))
    rr, cc = np.mgrid[:240, :320]
    shade = 0.65 + 0.35 * np.clip(1 - ((rr - 120) ** 2 + (cc - 160) ** 2) / 200.0**2, 0, 1)
    image = np.clip(image * shade[..., None], 0, 255).astype(np.uint8)
    regions = segment_leaves(image)
    assert len(regions) == 1 and iou(regions[0].mask, truth) > 0.95


# ---------------------------------------------------------------------------------------------
# Shadows, dust, holes


def test_soft_grey_shadow_is_not_leaf() -> None:
    image, truth = scene((240, 240, 238))
    shadow = np.roll(np.roll(truth, 8, axis=0), 8, axis=1) & ~truth
    soft = image.astype(np.float64)
    soft[shadow] *= 0.78  # a soft grey shadow: 22 % darker, same hue
    image = np.clip(soft, 0, 255).astype(np.uint8)
    region = pick_leaf(image)
    assert iou(region.mask, truth) > 0.97
    assert np.count_nonzero(region.mask & shadow) < 0.05 * np.count_nonzero(shadow)


def test_dust_specks_are_removed() -> None:
    image, truth = scene()
    rng = np.random.default_rng(1)
    for row, col in rng.integers(0, (240, 320), (40, 2)):
        if not truth[max(row - 3, 0) : row + 3, max(col - 3, 0) : col + 3].any():
            image[row : row + 2, col : col + 2] = (60, 50, 40)
    regions = segment_leaves(image)
    assert len(regions) == 1 and iou(regions[0].mask, truth) > 0.97


def test_holes_that_show_the_bed_stay_holes_and_lesions_do_not() -> None:
    image, truth = scene()
    hole = ellipse(truth.shape, (100, 140), (9, 9))
    lesion = ellipse(truth.shape, (160, 160), (8, 8))
    image[hole] = (238, 236, 230)
    image[lesion] = (110, 70, 45)  # a brown lesion: not bed colour, so tissue
    region = pick_leaf(image)
    assert not region.mask[hole].any()
    assert region.filled_mask[hole].all()
    assert region.mask[lesion].mean() > 0.95
    assert region.area_px < region.filled_area_px
    assert abs(region.filled_area_px - region.area_px - np.count_nonzero(hole)) < 20


# ---------------------------------------------------------------------------------------------
# Many leaves, picking, distractors


def test_several_leaves_largest_first_and_pick() -> None:
    shape = (200, 300)
    image = np.full((*shape, 3), 240, np.uint8)
    big = ellipse(shape, (100, 70), (70, 40))
    small = ellipse(shape, (60, 220), (30, 20))
    medium = ellipse(shape, (150, 220), (35, 30))
    for leaf in (big, small, medium):
        image[leaf] = GREEN
    regions = segment_leaves(image)
    assert [r.label for r in regions] == [1, 2, 3]
    assert [r.area_px for r in regions] == sorted((r.area_px for r in regions), reverse=True)
    assert iou(regions[0].mask, big) > 0.98 and iou(regions[2].mask, small) > 0.97
    assert pick_leaf(image).label == 1
    assert iou(pick_leaf(image, pick=(60, 220)).mask, small) > 0.97  # on the leaf
    assert iou(pick_leaf(image, pick=(5, 299)).mask, small) > 0.97  # nearest to a corner
    assert iou(pick_leaf(image, pick=(199, 240)).mask, medium) > 0.97


def test_rulers_tape_squares_and_coins_are_not_leaves() -> None:
    shape = (300, 400)
    image = np.full((*shape, 3), 242, np.uint8)
    leaf = ellipse(shape, (170, 200), (80, 45))
    image[leaf] = GREEN
    image[20:45, 30:370] = (215, 190, 120)  # a wooden ruler
    image[260:290, 300:330] = (30, 30, 30)  # a black reference square
    image[ellipse(shape, (80, 340), (22, 22))] = (150, 150, 145)  # a coin
    image[60:250, 5:20] = (225, 215, 170)  # tape along the left edge
    regions = segment_leaves(image)
    assert len(regions) == 1 and iou(regions[0].mask, leaf) > 0.97
    assert len(segment_leaves(image, drop_distractors=False)) >= 4


def test_no_leaf() -> None:
    blank = np.full((50, 60, 3), 240, np.uint8)
    assert segment_leaves(blank) == []
    with pytest.raises(NoLeafFoundError):
        pick_leaf(blank)


# ---------------------------------------------------------------------------------------------
# Inputs and the region object


def test_any_dtype_and_grey_input() -> None:
    image, truth = scene()
    for variant in (image.astype(np.uint16) * 257, image / 255.0, image.astype(np.float32) / 255):
        assert iou(pick_leaf(variant).mask, truth) > 0.97
    dark, truth_dark = scene(leaf=(30, 30, 30))
    assert iou(pick_leaf(dark[..., 0]).mask, truth_dark) > 0.97  # (H, W) grey
    rgba = np.dstack([image, np.full(truth.shape, 255, np.uint8)])
    assert iou(pick_leaf(rgba).mask, truth) > 0.97


@pytest.mark.parametrize("bad", [np.zeros((5, 5, 5)), np.zeros((1, 5, 3)), np.zeros(5)])
def test_bad_input_shapes(bad: np.ndarray) -> None:
    with pytest.raises(ValueError):
        segment_leaves(bad)


def test_bad_min_area_frac() -> None:
    with pytest.raises(ValueError, match="min_area_frac"):
        segment_leaves(scene()[0], min_area_frac=1.5)


def test_region_crops_and_full_masks_agree() -> None:
    image, truth = scene()
    region = pick_leaf(image)
    assert isinstance(region, LeafRegion)
    assert region.image_shape == truth.shape
    assert region.mask.shape == truth.shape and region.mask.dtype == bool
    r0, c0, r1, c1 = region.bbox
    np.testing.assert_array_equal(region.mask[r0:r1, c0:c1], region.crop_mask)
    assert not region.mask[:r0].any() and not region.mask[r1:].any()
    assert region.crop_mask[0].any() and region.crop_mask[-1].any()  # the box is tight
    assert region.area_px == np.count_nonzero(region.mask)
    assert region.centroid == pytest.approx((120, 150), abs=1.0)
    assert region.distance_to(120, 150) == 0.0
    assert region.distance_to(120, 150 + 45 + 20) == pytest.approx(20, abs=1.5)
    assert "LeafRegion(label=1" in repr(region)


def test_foreground_score_marks_leaf_above_one() -> None:
    image, truth = scene()
    score = foreground_score(image)
    assert score.shape == truth.shape and score.dtype == np.float32
    inner = ellipse(truth.shape, (120, 150), (70, 35))
    assert np.median(score[inner]) > 1.5 and np.median(score[~truth]) < 0.5


# ---------------------------------------------------------------------------------------------
# The synthetic scan generator's truth


#: Every bed and colour, but a near-black leaf on black cloth: a known limit (strict xfail).
BED_AND_COLOUR = [
    pytest.param(
        background,
        colour,
        marks=pytest.mark.xfail(
            strict=True,
            reason="known limit: a near-black leaf on black cloth is not told from the cloth",
        ),
    )
    if (background, colour) == ("black", "near-black")
    else (background, colour)
    for background in synthetic.BACKGROUNDS
    for colour in synthetic.COLOURS
]


@cache
def synthetic_scan(background: str, colour: str, shadow: bool) -> object:
    leaf = synthetic.LeafSpec(colour=colour, holes=2)
    spec = synthetic.ScanSpec(
        dpi=100, background=background, shadow=shadow, dust=15, jpeg_quality=90
    )
    return synthetic.synthesize_scan(leaf, spec, rng=3)


@pytest.mark.parametrize("shadow", [False, True])
@pytest.mark.parametrize(("background", "colour"), BED_AND_COLOUR)
def test_synthetic_scans_every_bed_and_colour(background: str, colour: str, shadow: bool) -> None:
    scan = synthetic_scan(background, colour, shadow)
    regions = segment_leaves(scan.image_rgb)  # type: ignore[attr-defined]
    assert len(regions) == 1, "dust and graph-paper lines must not become leaves"
    assert iou(regions[0].mask, scan.mask) > 0.98  # type: ignore[attr-defined]
    area_error = regions[0].area_px / np.count_nonzero(scan.mask) - 1  # type: ignore[attr-defined]
    assert abs(area_error) < 0.015


def _rule_everywhere_and_coarse_first(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from leafstudio.digitize import segment

    coarse = segment._coarse(image)
    small = segment._reduced(image, coarse)
    bed = segment._estimate_background(small)
    cuts = segment._thresholds(segment._Planes.of(small, bed, blur=False), bed)
    everywhere = segment._leaf_rule(
        segment._Planes.of(image, bed), cuts, segment._edge_reach(image.shape)
    )
    return everywhere, segment._classify(image, bed, cuts, coarse).fg


@pytest.mark.parametrize(("background", "colour"), [("white", "green"), ("black", "yellow")])
def test_large_scans_classified_coarse_first_as_at_full_resolution(
    background: str, colour: str
) -> None:
    # A large scan is classified on a reduced copy, and at full resolution only where that
    # is in doubt: the mask must be the leaf rule applied everywhere, pixel for pixel.
    spec = synthetic.ScanSpec(
        dpi=600, background=background, shadow=True, dust=30, jpeg_quality=90, margin_cm=0.3
    )
    made = synthetic.synthesize_scan(synthetic.LeafSpec(colour=colour, holes=3), spec, rng=4)
    assert max(made.image_rgb.shape) > 2000  # so the coarse copy is used
    everywhere, coarse_first = _rule_everywhere_and_coarse_first(made.image_rgb)
    assert np.array_equal(coarse_first, everywhere)


def test_real_large_scan_classified_coarse_first_as_at_full_resolution(scans_dir: Path) -> None:
    raw = read_scan(scans_dir / "leafareavision__raw_img1.jpg").rgb  # 3307 x 4677
    everywhere, coarse_first = _rule_everywhere_and_coarse_first(raw)
    assert np.array_equal(coarse_first, everywhere)


# ---------------------------------------------------------------------------------------------
# Real scans


@cache
def regions_of(path: Path) -> list[LeafRegion]:
    return segment_leaves(read_scan(path).rgb)


def leafarea_reference(scans_dir: Path) -> dict[str, list[float]]:
    rows = (line for line in (scans_dir / "leafarea__reference_areas.csv").open() if line[0] != "#")
    areas: dict[str, list[float]] = {}
    for record in csv.DictReader(rows):
        areas.setdefault(record["image"], []).append(float(record["area_cm2"]))
    return areas


#: LeafArea's ImageJ run: 826 px = 21 cm, and the canvas shrunk by 20 px "Bottom-Center"
#: (20 rows off the top, 10 columns off each side) before thresholding.
LEAFAREA_PX_PER_CM = 826 / 21
LEAFAREA_IMAGES = [
    "leafarea__A1-01.jpeg",
    "leafarea__A1-02.jpeg",
    "leafarea__A123-01.jpeg",
    "leafarea__A123-02.jpeg",
    "leafarea__A2.jpeg",
    "leafarea__A300-1.jpeg",
    "leafarea__A300-2.jpeg",
]


@pytest.mark.parametrize("name", LEAFAREA_IMAGES)
def test_leafarea_areas_within_3_percent_of_imagej(scans_dir: Path, name: str) -> None:
    reference = leafarea_reference(scans_dir)[name]
    regions = regions_of(scans_dir / name)
    assert len(regions) == len(reference), "one region per leaf: dust, lid edges dropped"
    width = regions[0].image_shape[1]
    ours = sorted(
        (np.count_nonzero(r.mask[20:, 10 : width - 10]) / LEAFAREA_PX_PER_CM**2 for r in regions),
        reverse=True,
    )
    # ImageJ's particle order is not spatially documented: match leaves by area rank.
    expected = sorted(reference, reverse=True)
    errors = [100 * (got / ref - 1) for got, ref in zip(ours, expected, strict=True)]
    report = ", ".join(f"{ref:.1f} cm2 {e:+.2f} %" for ref, e in zip(expected, errors, strict=True))
    print(f"{name}: {report}")
    assert max(abs(e) for e in errors) < 3.0, report


def test_leafareavision_matches_its_tool_mask(scans_dir: Path) -> None:
    prepared = read_scan(scans_dir / "leafareavision__prepared_img1.jpg").rgb
    tool = np.asarray(Image.open(scans_dir / "leafareavision__prepared_img1_toolmask.jpg")) > 127
    region = pick_leaf(prepared)
    assert iou(region.mask, tool) >= 0.95
    raw = read_scan(scans_dir / "leafareavision__raw_img1.jpg").rgb  # 3307 x 4677
    regions = segment_leaves(raw)  # its speed: benchmarks/bench_segment.py
    assert len(regions) == 1
    # Same leaf as the prepared crop (cropped ~30 px per side): same area within 0.5 %.
    assert regions[0].area_px == pytest.approx(region.area_px, rel=0.005)


@pytest.mark.parametrize(
    ("name", "min_iou"),
    [("leafimgseg__apple_healthy.JPG", 0.90), ("leafimgseg__apple_black_rot.JPG", 0.93)],
)
def test_photos_on_grey_card_against_tool_masks(scans_dir: Path, name: str, min_iou: float) -> None:
    # The tool's output is the photo with the background blacked out; dark leaf pixels are
    # near black too, so threshold low. Both photos have deep cast shadows, partly cut off.
    rgb = read_scan(scans_dir / name).rgb
    tool_image = np.asarray(Image.open(scans_dir / name.replace(".JPG", "_toolmask.JPG")))
    tool = tool_image.max(axis=2) > 20
    assert iou(pick_leaf(rgb).mask, tool) >= min_iou


def test_leaf_on_saturated_blue_touching_the_border(scans_dir: Path) -> None:
    regions = regions_of(scans_dir / "plimanimages__leaf.jpg")
    assert len(regions) == 1
    leaf = regions[0]
    assert leaf.bbox[2] == leaf.image_shape[0]  # petiole runs off the bottom edge
    assert 0.50 < leaf.filled_area_px / np.prod(leaf.image_shape) < 0.65
    assert leaf.filled_area_px - leaf.area_px < 0.01 * leaf.area_px  # lesions are tissue


def test_many_leaves_on_blue_with_a_white_reference_square(scans_dir: Path) -> None:
    regions = regions_of(scans_dir / "plimanimages__leaves2.jpg")
    assert len(regions) == 22
    # the white 5 x 5 cm square (rows ~485-565, cols ~440-520 of 887 x 1135) is not a leaf
    assert not any(r.mask[525, 480] for r in regions)


def test_near_black_leaf_on_white(scans_dir: Path) -> None:
    regions = regions_of(scans_dir / "datacarpentry__leaf.jpg")
    assert len(regions) == 1, "the black reference square is not a leaf"
    assert regions[0].bbox[0] > 1200  # the leaf, in the lower half; the square is top-left


def test_six_leaves_on_grey_lid_with_white_padding(scans_dir: Path) -> None:
    regions = regions_of(scans_dir / "leafscanr__demo_image.jpg")
    assert len(regions) == 6
    areas = [r.area_px for r in regions]
    # leafscanr's own areas span 14.5 .. 23.2 cm2 (ratio 1.6)
    assert max(areas) / min(areas) < 1.8


def test_camera_photo_of_many_leaves_on_black_cloth(scans_dir: Path) -> None:
    name = "plantcvmulti__O_HLP_1_P_LEAF_2022-12-07_09_32_15.jpg"
    rgb = read_scan(scans_dir / name).rgb  # 4608 x 3456
    regions = segment_leaves(rgb)  # its speed: benchmarks/bench_segment.py
    tool = json.loads((scans_dir / name.replace(".jpg", "_toolresults.json")).read_text())
    leaves = [v for k, v in tool["observations"].items() if k.startswith("default") and "area" in v]
    assert len(leaves) == 15 and len(regions) == 15  # the colour card and tape are dropped
    for leaf in leaves:
        col, row = leaf["center_of_mass"]["value"]
        mine = min(regions, key=lambda r: np.hypot(r.centroid[0] - row, r.centroid[1] - col))
        assert np.hypot(mine.centroid[0] - row, mine.centroid[1] - col) < 20
        # PlantCV's outlines are 1-2 px tighter than ours (it drops the leaves' dark rims):
        # +1..+4 % on large leaves, up to +8 % on small ones (+34 % on a 2 x 2 cm leaf whose
        # dark necrotic tip PlantCV leaves out).
        if leaf["area"]["value"] > 100_000:
            assert mine.area_px == pytest.approx(leaf["area"]["value"], rel=0.05)


@pytest.mark.parametrize(
    ("name", "count"),
    [
        ("citrusleafarea__IMG_001.jpg", 5),
        ("dabasler__24_1419_51_A.jpeg", 2),  # near-black leaves; paint chips and tape dropped
        ("dabasler__167_12453_A.jpeg", 1),  # lobed leaf at the border; chips and tape dropped
        ("leafmachine2__LM_Validate_LowRes_2.jpg", 5),
        ("leafmachine2__LM_Validate_LowRes_8.jpg", 6),  # red/orange autumn and pale leaves
        ("leafmachine2__LM_Validate_LowRes_10.jpg", 8),  # coins and washer dropped
    ],
)
def test_leaf_counts_on_other_real_scans(scans_dir: Path, name: str, count: int) -> None:
    assert len(regions_of(scans_dir / name)) == count


SILHOUETTES = [
    "AcerCampestre",
    "Acer_platanoides",
    "GinkgoBiloba",
    "Hedera_helix",
    "Liquidambar_styraciflua",
]


@pytest.mark.parametrize("name", SILHOUETTES)
def test_binary_silhouettes_are_one_leaf_each(scans_dir: Path, name: str) -> None:
    # Palette PNGs, white leaf on black: the level that does not hold the border is leaf.
    rgb = read_scan(scans_dir / f"petioleborder__{name}_mask.png").rgb
    white = np.count_nonzero(rgb[..., 0] > 127)
    regions = segment_leaves(rgb)
    assert len(regions) == 1
    assert regions[0].area_px == pytest.approx(white, rel=0.005)


def test_two_level_images_either_way_round() -> None:
    truth = ellipse((200, 150), (100, 70), (70, 40))
    truth[95:100, 65:75] = False  # a real hole (bed level), kept
    truth[60, 70] = False  # a pin-hole, filled
    white_on_black = np.where(truth[..., None], 255, 0).astype(np.uint8).repeat(3, axis=2)
    black_on_white = 255 - white_on_black
    for image in (white_on_black, black_on_white, truth):  # RGB, inverted, bool (H, W)
        (region,) = segment_leaves(image)
        expected = truth.copy()
        expected[60, 70] = True
        assert np.array_equal(region.mask, expected)
        assert np.array_equal(region.filled_mask, ellipse((200, 150), (100, 70), (70, 40)))


@pytest.mark.xfail(strict=True, reason="known limit: overlapping leaves come out as one region")
def test_overlapping_leaves_are_separated(scans_dir: Path) -> None:
    assert len(regions_of(scans_dir / "leafmachine2__LM_Validate_LowRes_12.jpg")) >= 6


@pytest.mark.slow
def test_field_photo_on_a_board(scans_dir: Path) -> None:
    # Once a known limit (the soil and vegetation round the board were kept); the box
    # matching itself is tests/core/test_segment_board.py.
    coco = json.loads((scans_dir / "roboflowleafarea___annotations.coco.json").read_text())
    boxes = [a for a in coco["annotations"] if a["image_id"] == 4]
    assert len(regions_of(scans_dir / "roboflowleafarea__4-GI-P5-C-ALPHIN.jpg")) == len(boxes)


@pytest.mark.parametrize("rows", [4, 40])
def test_a_blank_strip_of_a_large_image_says_no_leaf(tmp_path: Path, rows: int) -> None:
    # Wide enough for the coarse-first path, and nothing in doubt anywhere: it used to
    # crash in OpenCV on an empty strip instead of saying what is wrong.
    from PIL import Image

    from leafstudio.digitize.build import build_leaf
    from leafstudio.digitize.segment import NoLeafFoundError

    path = tmp_path / "blank_strip.jpg"
    Image.fromarray(np.full((rows, 4000, 3), 250, dtype=np.uint8)).save(path, quality=95)
    with pytest.raises(NoLeafFoundError, match=r"blank_strip\.jpg: no leaf"):
        build_leaf(path)
