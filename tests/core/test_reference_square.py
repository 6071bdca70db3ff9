"""A reference square of known side beside the leaves gives the scan's scale."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.batch import check_options
from leafstudio.cli import main
from leafstudio.digitize._reference_square import find_reference_square
from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.scale import find_scale
from leafstudio.io import load_leaf, save_leaf
from leafstudio.model import SCALE_SOURCES, LeafModel

CM_PER_INCH = 2.54
#: pliman's leaf_area vignette: the 5 cm square of leaves2.jpg calibrates to ~50.8 dpi.
PLIMAN_PX_PER_CM = 50.8 / CM_PER_INCH
LEAF_GREEN = (40, 120, 35)


def scene(
    side_px: float,
    angle_deg: float,
    *,
    centre_xy: tuple[float, float] = (560.2, 300.4),
    square: tuple[int, int, int] = (250, 250, 250),
    bed: tuple[int, int, int] = (60, 70, 160),
    shape: tuple[int, int] = (600, 800),
) -> np.ndarray:
    """A bed with a green leaf-like ellipse and a square of ``side_px`` turned by ``angle_deg``.

    Drawn 8x larger and box-averaged (edges anti-aliased to 1/8 px), blurred a little and
    given a little noise, as a scanner would.
    """
    ss = 8
    height, width = shape
    big = np.empty((height * ss, width * ss, 3), np.uint8)
    big[:] = bed
    cv2.ellipse(big, (200 * ss, 300 * ss), (150 * ss, 60 * ss), 30, 0, 360, LEAF_GREEN, -1)
    a = math.radians(angle_deg)
    turn = np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    h = side_px / 2
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) @ turn + centre_xy
    cv2.fillPoly(big, [np.round(corners * ss).astype(np.int32)], square)
    image = cv2.GaussianBlur(
        cv2.resize(big, (width, height), interpolation=cv2.INTER_AREA), (0, 0), 1.0
    )
    noise = np.random.default_rng(0).normal(0.0, 3.0, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def centre_inside(model: LeafModel, point_rc: np.ndarray) -> bool:
    """Whether a (row, col) point lies inside the leaf's outline."""
    contour = model.landmarks.contour_px[:, ::-1].astype(np.float32).reshape(-1, 1, 2)
    return cv2.pointPolygonTest(contour, (float(point_rc[1]), float(point_rc[0])), False) >= 0


# --------------------------------------------------------------------------------------------
# real scans


def test_plimans_white_square_gives_its_calibration_and_is_no_leaf(scans_dir: Path) -> None:
    path = scans_dir / "plimanimages__leaves2.jpg"
    models = build_leaves(path, reference_square_cm=5)
    assert len(models) >= 20
    for model in models:
        assert model.scale.source == "reference-square"
        assert model.scale.px_per_cm == pytest.approx(PLIMAN_PX_PER_CM, rel=0.03)
        assert not {w.code for w in model.warnings} & {"no_scale", "scale_conflict"}
    square = find_reference_square(read_scan(path).rgb)
    assert square is not None
    assert not any(centre_inside(m, square.corners_px.mean(axis=0)) for m in models)


def test_datacarpentrys_black_inch_conflicts_with_the_dpi_tag(scans_dir: Path) -> None:
    path = scans_dir / "datacarpentry__leaf.jpg"
    model = build_leaf(path, reference_square_cm=CM_PER_INCH)
    assert model.scale.source == "reference-square"
    assert model.scale.px_per_cm is not None
    assert 277 / CM_PER_INCH <= model.scale.px_per_cm <= 281 / CM_PER_INCH
    conflicts = [w for w in model.warnings if w.code == "scale_conflict"]
    assert len(conflicts) == 1
    assert "118.1" in conflicts[0].message  # the tag's 300 dpi
    assert f"{model.scale.px_per_cm:.4g}" in conflicts[0].message  # and the square's figure

    scan = read_scan(path)
    square = find_reference_square(scan.rgb)
    assert square is not None
    assert 277 <= square.side_px <= 281
    models = build_leaves(scan, reference_square_cm=CM_PER_INCH)
    assert models and not any(centre_inside(m, square.corners_px.mean(axis=0)) for m in models)


def test_without_a_square_the_tag_is_kept_and_the_note_says_so(scans_dir: Path) -> None:
    scan = read_scan(scans_dir / "leafarea__A1-01.jpeg")
    models = build_leaves(scan, reference_square_cm=5)
    plain = find_scale(scan, _leaf_mask(scan.rgb, models))
    for model in models:
        assert model.scale.source == "dpi-tag" == plain.source
        assert model.scale.px_per_cm == pytest.approx(plain.px_per_cm)
        assert "no reference square of 5 cm found" in model.scale.note
        assert not {w.code for w in model.warnings} & {"no_scale", "scale_conflict"}


def _leaf_mask(rgb: np.ndarray, models: list[LeafModel]) -> np.ndarray:
    mask = np.zeros(rgb.shape[:2], np.uint8)
    for model in models:
        contour = np.round(model.landmarks.contour_px[:, ::-1]).astype(np.int32)
        cv2.fillPoly(mask, [contour], 1)
    return mask.astype(bool)


# --------------------------------------------------------------------------------------------
# synthetic scenes


@pytest.mark.parametrize("angle_deg", [0.0, 20.0])
@pytest.mark.parametrize(
    ("square", "bed"), [((250, 250, 250), (60, 70, 160)), ((20, 20, 20), (245, 245, 240))]
)
def test_the_side_of_a_drawn_square_is_recovered(
    angle_deg: float, square: tuple[int, int, int], bed: tuple[int, int, int]
) -> None:
    side_px = 151.3
    image = scene(side_px, angle_deg, square=square, bed=bed)
    found = find_reference_square(image)
    assert found is not None
    assert found.side_px == pytest.approx(side_px, rel=0.01)
    assert found.corners_px.mean(axis=0) == pytest.approx((300.4, 560.2), abs=1.0)
    sides = np.linalg.norm(np.roll(found.corners_px, -1, axis=0) - found.corners_px, axis=1)
    assert sides == pytest.approx(side_px, rel=0.01)

    scale = find_scale(read_scan(image), reference_square_cm=2.0)
    assert scale.source == "reference-square"
    assert scale.px_per_cm == pytest.approx(side_px / 2.0, rel=0.01)
    assert scale.warnings == ()


def test_a_square_found_with_the_leaves_masked_at_a_working_factor() -> None:
    image = scene(151.3, 20.0, centre_xy=(420.3, 300.7))  # a corner all but on the leaf
    assert find_reference_square(image) is None  # not lying on bed alone
    leaf = np.zeros(image.shape[:2], np.uint8)
    cv2.ellipse(leaf, (200, 300), (154, 64), 30, 0, 360, 1, -1)
    half = leaf[::2, ::2].astype(bool)
    found = find_reference_square(image, half, 2)
    assert found is not None
    assert found.side_px == pytest.approx(151.3, rel=0.01)


def test_leaf_coloured_chart_patches_and_cut_squares_are_not_references() -> None:
    green = scene(120.0, 10.0, square=LEAF_GREEN, bed=(245, 245, 240))
    assert find_reference_square(green) is None
    cut = scene(120.0, 0.0, centre_xy=(770.0, 300.0))  # runs off the right edge
    assert find_reference_square(cut) is None
    chart = np.full((600, 800, 3), (200, 200, 195), np.uint8)
    cv2.rectangle(chart, (180, 150), (620, 450), (25, 25, 25), -1)
    rng = np.random.default_rng(1)
    for row in range(4):
        for col in range(6):
            x, y = 200 + 70 * col, 170 + 70 * row
            colour = (255, 255, 255) if (row, col) == (0, 5) else rng.integers(40, 255, 3)
            chart[y : y + 55, x : x + 55] = colour
    assert find_reference_square(chart) is None


def test_no_square_and_no_other_scale_warns_no_scale() -> None:
    image = scene(120.0, 0.0, square=(60, 70, 160))  # the "square" is bed: there is none
    model = build_leaf(image, reference_square_cm=5)
    assert model.scale.source == "none"
    assert model.scale.px_per_cm is None
    codes = [w.code for w in model.warnings]
    assert codes.count("no_scale") == 1
    assert "reference square" in next(w.message for w in model.warnings if w.code == "no_scale")


def graph_paper(shape: tuple[int, int] = (700, 900)) -> np.ndarray:
    """Paper with light cyan lines every 10 px and heavy ones every 100 px (1 mm, 1 cm)."""
    image = np.full((*shape, 3), (247, 247, 241), np.float64)
    ink = np.array([86.0, 168.0, 158.0])
    for axis in (0, 1):
        for i in range(3, shape[axis], 10):
            alpha, width = (0.8, 2) if (i - 3) % 100 == 0 else (0.45, 1)
            lines = (slice(i, i + width), slice(None))
            at = lines if axis == 0 else lines[::-1]
            image[at] = (1 - alpha) * image[at] + alpha * ink
    noise = np.random.default_rng(0).normal(0.0, 2.0, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def test_a_square_on_graph_paper_comes_before_the_grid() -> None:
    image = graph_paper()
    leaf = np.zeros(image.shape[:2], np.uint8)
    cv2.ellipse(leaf, (350, 400), (120, 200), 0, 0, 360, 1, -1)
    image[leaf.view(bool)] = LEAF_GREEN
    image[50:170, 700:820] = 25  # a black square 120 px a side: 3 cm at 40 px/cm
    scan = read_scan(image)
    grid = find_scale(scan, leaf.view(bool))
    assert grid.source == "grid"  # 10 px lines: 100 px/cm
    square = find_scale(scan, leaf.view(bool), reference_square_cm=3)
    assert square.source == "reference-square"
    assert square.px_per_cm == pytest.approx(40.0, rel=0.01)


def test_the_users_scale_wins_and_bad_sides_are_refused() -> None:
    scan = read_scan(scene(100.0, 0.0))
    assert find_scale(scan, px_per_cm=42.0, reference_square_cm=5).source == "user"
    assert find_scale(scan, dpi=254.0, reference_square_cm=5).px_per_cm == pytest.approx(100.0)
    assert find_scale(scan).source == "unknown"  # no square looked for unless asked
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="reference_square_cm"):
            find_scale(scan, reference_square_cm=bad)
        with pytest.raises(ValueError, match="--reference-square-cm"):
            check_options(None, None, None, bad)


def test_a_model_scaled_by_a_square_saves_and_loads(tmp_path: Path) -> None:
    assert {"user", "grid", "dpi-tag", "none", "reference-square"} <= set(SCALE_SOURCES)
    model = build_leaf(scene(100.0, 20.0), reference_square_cm=4)
    assert model.scale.source == "reference-square"
    path = tmp_path / "leaf.json"
    save_leaf(model, path)
    loaded = load_leaf(path)
    assert loaded.scale.source == "reference-square"
    assert loaded.scale.px_per_cm == pytest.approx(model.scale.px_per_cm)
    jsonschema = pytest.importorskip("jsonschema")
    from leafstudio.io.leaf_json import schema

    jsonschema.validate(json.loads(path.read_text()), schema())


# --------------------------------------------------------------------------------------------
# command line


def test_the_cli_takes_the_square_and_the_csv_names_it(
    scans_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scan = scans_dir / "plimanimages__leaves2.jpg"
    table = tmp_path / "leaves.csv"
    code = main(
        [
            *("digitize", str(scan), "--reference-square-cm", "5"),
            *("-o", str(tmp_path / "m"), "--csv", str(table)),
        ]
    )
    assert code == 0, capsys.readouterr().err
    rows = list(csv.DictReader(table.read_text().splitlines()))
    assert len(rows) == 1
    assert rows[0]["scale_source"] == "reference-square"
    assert float(rows[0]["px_per_cm"]) == pytest.approx(PLIMAN_PX_PER_CM, rel=0.03)


@pytest.mark.parametrize("value", ["0", "-1", "abc", "nan"])
def test_a_bad_side_is_a_clear_error_and_nothing_is_written(
    value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scan = tmp_path / "scan.png"
    cv2.imwrite(str(scan), scene(100.0, 0.0))
    out, table = tmp_path / "out", tmp_path / "t.csv"
    argv = ["digitize", str(scan), f"--reference-square-cm={value}", "-o", str(out)]
    try:
        code = main([*argv, "--csv", str(table)])
    except SystemExit as stop:  # argparse's own check of the number
        code = stop.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "--reference-square-cm" in err and len(err.splitlines()) == 1
    assert not out.exists() and not table.exists()
