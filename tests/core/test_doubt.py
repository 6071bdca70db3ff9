"""The digitiser says when it is unsure: a warning per doubtful leaf, none on clean scans.

Each kind of doubt is made to happen on a picture whose truth is known (a synthetic leaf cut
by the border, two synthetic leaves touching, a checkerboard, crossing lines) and must not
happen on the clean real scans and the synthetic matrix.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.doubt import (
    BORDER_CONTACT_MIN_PX,
    merged_parts,
    region_warnings,
    right_angle_corners,
)
from leafstudio.digitize.segment import segment_leaves
from leafstudio.model import WARNING_CODES, LeafWarning
from leafstudio.testing import SHAPES, LeafSpec, ScanSpec, synthesize_scan

pytestmark = pytest.mark.core


def codes(model: object) -> list[str]:
    return [w.code for w in model.warnings]  # type: ignore[attr-defined]


def _page(rows: int = 1200, cols: int = 900) -> np.ndarray:
    return np.full((rows, cols, 3), 245, np.uint8)


def checkerboard(colour: tuple[int, int, int]) -> np.ndarray:
    page = _page()
    for i in range(8):
        for j in range(8):
            if (i + j) % 2 == 0:
                page[200 + 60 * i : 260 + 60 * i, 200 + 60 * j : 260 + 60 * j] = colour
    return page


def crossing_lines(colour: tuple[int, int, int]) -> np.ndarray:
    page = _page()
    for start, end in (
        ((100, 100), (800, 1100)),
        ((800, 100), (100, 1100)),
        ((450, 80), (450, 1120)),
    ):
        cv2.line(page, start, end, colour, 12)
    return page


@pytest.fixture(scope="module")
def ovate() -> object:
    return synthesize_scan(
        LeafSpec(blade_length_cm=8, blade_width_cm=5, petiole_length_cm=2),
        ScanSpec(dpi=100, margin_cm=1.0),
        rng=3,
    )


def touching_pair(truth: object, overlap_px: int) -> np.ndarray:
    """Two copies of a scan's leaf side by side, overlapping by `overlap_px` at the widest row."""
    image, mask = truth.image_rgb, truth.mask  # type: ignore[attr-defined]
    cols = np.arange(mask.shape[1])
    rows = np.flatnonzero(mask.any(axis=1))
    right_edge = np.where(mask[rows], cols, -1).max(axis=1)
    left_edge = np.where(mask[rows], cols, mask.shape[1]).min(axis=1)
    shift = int((right_edge - left_edge).max()) + 1 - overlap_px
    page = np.full((image.shape[0], image.shape[1] + shift, 3), 255, np.uint8)
    page[:, : image.shape[1]] = image
    page[:, shift:] = np.minimum(page[:, shift:], image)
    return page


# -- the kinds of doubt, made to happen ---------------------------------------------------------


def test_a_leaf_cut_by_the_border_says_so(ovate) -> None:  # type: ignore[no-untyped-def]
    whole = build_leaf(ovate.image_rgb, dpi=100)
    assert codes(whole) == []
    rows = np.flatnonzero(ovate.mask.any(axis=1))
    cut = ovate.image_rgb[rows[0] + (rows[-1] - rows[0]) // 5 :]  # the top fifth (the tip) gone
    model = build_leaf(cut, dpi=100)
    assert codes(model) == ["touches_border"]
    assert "px of its edge" in model.warnings[0].message
    # A leaf one pixel short of the border does not touch it.
    clear = np.full((cut.shape[0] + 2, cut.shape[1], 3), 255, np.uint8)
    clear[2:] = cut
    assert "touches_border" not in codes(build_leaf(clear, dpi=100))


def test_the_border_contact_is_counted_in_pixels(ovate) -> None:  # type: ignore[no-untyped-def]
    rows = np.flatnonzero(ovate.mask.any(axis=1))
    cut_at = rows[0] + (rows[-1] - rows[0]) // 5
    region = segment_leaves(ovate.image_rgb[cut_at:])[0]
    on_edge = int(np.count_nonzero(region.mask[0]))
    assert on_edge >= BORDER_CONTACT_MIN_PX
    assert f"{on_edge} px" in region_warnings(region)[0].message


@pytest.mark.parametrize("overlap_px", [1, 4])
def test_two_touching_leaves_taken_as_one_say_so(ovate, overlap_px: int) -> None:  # type: ignore[no-untyped-def]
    page = touching_pair(ovate, overlap_px)
    regions = segment_leaves(page)
    assert len(regions) == 1, "the two leaves touch: the segmenter sees one region"
    parts = merged_parts(regions[0])
    assert len(parts) == 2 and all(0.4 < p < 0.6 for p in parts)
    model = build_leaf(page, dpi=100)
    assert "merged" in codes(model)
    assert "2 parts" in next(w.message for w in model.warnings if w.code == "merged")


@pytest.mark.parametrize("colour", [(20, 20, 20), (40, 140, 40)], ids=["black", "green"])
def test_a_checkerboard_is_not_taken_for_a_leaf_without_a_word(colour) -> None:  # type: ignore[no-untyped-def]
    model = build_leaf(checkerboard(colour), dpi=100)
    assert "regular_pattern" in codes(model)
    region = segment_leaves(checkerboard(colour))[0]
    assert right_angle_corners(region) >= 50  # 8 x 8 squares: over a hundred


@pytest.mark.parametrize("colour", [(20, 20, 20), (40, 140, 40)], ids=["black", "green"])
def test_crossing_lines_are_not_taken_for_a_leaf_without_a_word(colour) -> None:  # type: ignore[no-untyped-def]
    assert "thin_lines" in codes(build_leaf(crossing_lines(colour), dpi=100))


# -- and not happening on clean leaves ----------------------------------------------------------


@pytest.mark.parametrize("shape", SHAPES)
def test_clean_synthetic_leaves_of_every_shape_have_no_warnings(shape: str) -> None:
    for seed, (background, petiole_cm, holes) in enumerate(
        (("white", 3.0, 0), ("graph-paper", 0.0, 3), ("blue", 2.0, 1))
    ):
        truth = synthesize_scan(
            LeafSpec(shape=shape, petiole_length_cm=petiole_cm, holes=holes),
            ScanSpec(dpi=100, background=background),
            rng=seed,
        )
        model = build_leaf(truth.image_rgb, dpi=100)
        assert codes(model) == [], (shape, background, [w.message for w in model.warnings])


#: Real scans whose leaves are whole, apart and leaves: no warning on any of them.
CLEAN_SCANS = (
    "leafarea__A1-01.jpeg",
    "leafarea__A1-02.jpeg",
    "leafarea__A123-01.jpeg",
    "leafarea__A123-02.jpeg",
    "leafarea__A2.jpeg",
    "leafarea__A300-1.jpeg",
    "leafarea__A300-2.jpeg",
    "leafareavision__raw_img1.jpg",
    "leafareavision__prepared_img1.jpg",
    "citrusleafarea__IMG_001.jpg",
    "datacarpentry__leaf.jpg",
    "dabasler__24_1419_51_A.jpeg",
    "plantcvmulti__O_HLP_1_P_LEAF_2022-12-07_09_32_15.jpg",
    "plimanimages__leaves2.jpg",
    "leafmachine2__LM_Validate_LowRes_2.jpg",
    "leafmachine2__LM_Validate_LowRes_8.jpg",
    "leafmachine2__LM_Validate_LowRes_10.jpg",
    "petioleborder__AcerCampestre_mask.png",
    "petioleborder__Acer_platanoides_mask.png",
    "petioleborder__GinkgoBiloba_mask.png",
    "petioleborder__Hedera_helix_mask.png",
    "petioleborder__Liquidambar_styraciflua_mask.png",
)


@pytest.mark.slow
def test_clean_real_scans_have_no_warnings(scans_dir: Path) -> None:
    leaves = 0
    for name in CLEAN_SCANS:
        for i, model in enumerate(build_leaves(scans_dir / name)):
            # No doubt about the leaf; "no scale" exactly when the scan has none.
            unscaled = ["no_scale"] if model.scale.px_per_cm is None else []
            assert codes(model) == unscaled, (name, i + 1, [w.message for w in model.warnings])
            leaves += 1
    assert leaves >= 80  # 84 today: 13 LeafArea leaves, 22 pliman, 15 PlantCV, ...


@pytest.mark.parametrize(
    ("name", "leaf", "code"),
    [
        # The beech leaf at the top right runs off the top edge (its tip is cut).
        ("leafscanr__demo_image.jpg", 0, "touches_border"),
        # The soybean leaflet touches the top and bottom of the photo.
        ("plimanimages__leaf.jpg", 0, "touches_border"),
        # Brown oak and maple leaves lying over each other, found as one region.
        ("leafmachine2__LM_Validate_LowRes_12.jpg", 0, "merged"),
    ],
)
def test_doubtful_real_scans_say_why(scans_dir: Path, name: str, leaf: int, code: str) -> None:
    models = build_leaves(scans_dir / name)
    assert code in codes(models[leaf])
    # The other leaves are sure (bar "no scale", on a scan without one).
    others = [[c for c in codes(m) if c != "no_scale"] for i, m in enumerate(models) if i != leaf]
    assert all(c == [] for c in others), others


# -- the warning itself -------------------------------------------------------------------------


def test_every_known_code_has_a_message_and_bad_warnings_are_refused() -> None:
    for code, text in WARNING_CODES.items():
        assert LeafWarning.of(code).message == text
        assert LeafWarning.of(code, "3 px").message == f"{text} (3 px)"
    with pytest.raises(ValueError, match="code"):
        LeafWarning.of("no_such_doubt")
    with pytest.raises(ValueError, match="message"):
        LeafWarning("merged", "")
    with pytest.raises(ValueError, match="one line"):
        LeafWarning("merged", "two\nlines")
    with pytest.raises(ValueError, match="one line"):
        LeafWarning("x" * 65, "too long a code")


def test_no_scale_is_said_and_a_given_scale_clears_it() -> None:
    image = synthesize_scan(LeafSpec(), ScanSpec(dpi=100), rng=2).image_rgb  # no DPI tag
    unscaled = build_leaf(image)
    assert unscaled.scale.px_per_cm is None and unscaled.measurements.unit == "px"
    assert codes(unscaled) == ["no_scale"]
    assert "in pixels" in unscaled.warnings[0].message
    scaled = build_leaf(image, dpi=100)
    assert scaled.measurements.unit == "cm" and codes(scaled) == []
