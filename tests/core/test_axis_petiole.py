"""Tip-base axis of lobed leaves, short petiole stubs, and cuneate blade bases.

The real scans are checked against points read by hand; the cuneate bases against the
synthetic generator's exact truth.
"""

from __future__ import annotations

import math
from itertools import pairwise
from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.petiole import split_petiole
from leafstudio.model import LeafModel
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

pytestmark = pytest.mark.core

# Hand-made reference, read once from zoomed crops of leafmachine2__LM_Validate_LowRes_2.jpg
# (scan pixels, (row, col)): for each tulip-tree leaf the blade-petiole junction (where the
# petiole's sides meet the blade's margin) and the tip (the notch between the two apical
# lobes, where the midrib ends). The first leaf's pale petiole is mostly lost by the
# segmentation, so only its junction is used.
TULIP_TREE = {
    "top-left": {"base": (742.0, 391.0), "tip": (269.0, 478.0)},
    "middle-right": {"base": (1063.0, 758.0), "tip": (1000.0, 1250.0)},
    "top-right": {"base": (592.0, 875.0), "tip": (300.0, 1200.0)},
}
AXIS_TOLERANCE_DEG = 20.0


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = float(a @ b) / float(np.hypot(*a) * np.hypot(*b))
    return math.degrees(math.acos(max(-1.0, min(1.0, cos))))


def _model_near(models: list[LeafModel], point: tuple[float, float]) -> LeafModel:
    """The model whose outline passes nearest ``point``."""

    def gap(m: LeafModel) -> float:
        return float(np.hypot(*(m.landmarks.contour_px - np.asarray(point)).T).min())

    return min(models, key=gap)


@pytest.fixture(scope="module")
def lm2(scans_dir: Path) -> list[LeafModel]:
    return build_leaves(scans_dir / "leafmachine2__LM_Validate_LowRes_2.jpg")


@pytest.mark.parametrize("leaf", sorted(TULIP_TREE))
def test_tulip_tree_axis_runs_base_to_tip(lm2: list[LeafModel], leaf: str) -> None:
    truth = TULIP_TREE[leaf]
    true_axis = np.subtract(truth["tip"], truth["base"])
    model = _model_near(lm2, truth["base"])
    marks = model.landmarks
    # the model's +Z (petiole chord, or base -> tip without a petiole) and its midrib
    assert _angle_deg(np.asarray(model.frame.axis_px), true_axis) < AXIS_TOLERANCE_DEG
    midrib = np.subtract(marks.tip_px, marks.junction_px)
    assert _angle_deg(midrib, true_axis) < AXIS_TOLERANCE_DEG
    # the junction is the hand's (within 7 % of the leaf's length: the top-left leaf's is
    # the end of the scrap of petiole the segmentation keeps), not a lobe
    length = float(np.hypot(*true_axis))
    assert np.hypot(*np.subtract(marks.junction_px, truth["base"])) < 0.07 * length
    assert [w.code for w in model.warnings] == ["no_scale"]  # sure of the axis; no scale


# Hand-made reference for leafarea__A1-01.jpeg (100 dpi): the two leaves' brown petiole
# stubs, about 15 px wide, read on 5x crops from the junction (where the blade's margins
# meet the stub's sides) to the middle of the cut end: left leaf rows ~1061 -> ~1081
# (~0.5 cm), right leaf rows ~1038 -> ~1065 (~0.7 cm).
A1_01_PETIOLE_CM = {"left": (0.35, 0.75), "right": (0.5, 0.85)}


def test_short_petiole_stubs_are_found(scans_dir: Path) -> None:
    models = build_leaves(scans_dir / "leafarea__A1-01.jpeg")
    assert len(models) == 2
    by_side = sorted(models, key=lambda m: m.landmarks.base_px[1])
    for side, model in zip(("left", "right"), by_side, strict=True):
        low, high = A1_01_PETIOLE_CM[side]
        assert model.petiole.present, side
        assert low < model.measurements.petiole_length < high, side
        # the stub is at the bottom of the page; the drip tip at the top is not taken
        assert model.landmarks.base_px[0] > model.landmarks.tip_px[0]


# Cuneate bases: shape, blade length and width (cm), wedge angle (degrees); the petiole,
# scan resolution and orientation vary along the list.
CUNEATE = [
    ("ovate", 9, 4, 28),
    ("ovate", 10, 6, 35),
    ("ovate", 8, 5, 36),
    ("elliptic", 9, 4, 25),
    ("elliptic", 10, 6, 40),
    ("elliptic", 8, 4.5, 30),
    ("lanceolate", 12, 3, 22),
    ("lanceolate", 10, 3, 25),
    ("lanceolate", 12, 4, 28),
    ("serrated-ovate", 9, 4, 25),
    ("serrated-ovate", 10, 6, 35),
    ("serrated-ovate", 8, 5, 36),
]


def _cuneate_case(i: int) -> tuple[LeafSpec, ScanSpec]:
    shape, length, width, angle = CUNEATE[i]
    leaf = LeafSpec(
        shape=shape,
        blade_length_cm=length,
        blade_width_cm=width,
        petiole_length_cm=(2.0, 3.0, 4.0, 2.5)[i % 4],
        petiole_width_cm=(0.25, 0.2, 0.3)[(i // 3) % 3],
        petiole_curvature_per_cm=(0.0, 0.1, -0.1)[i % 3],
        cuneate_base_deg=angle,
    )
    scan = ScanSpec(
        dpi=(150, 100, 200)[i % 3],
        rotation_deg=(0, 30, -50, 90)[i % 4],
        jpeg_quality=85 if i % 2 else None,
    )
    return leaf, scan


def test_cuneate_base_is_a_wedge_from_the_petiole() -> None:
    leaf, _ = _cuneate_case(3)
    s = synthesize_scan(leaf, ScanSpec(dpi=150, blur_px=0, noise_std=0), rng=0)
    plain = synthesize_scan(
        LeafSpec(
            shape="elliptic",
            blade_length_cm=9,
            blade_width_cm=4,
            petiole_length_cm=2.5,
            petiole_width_cm=0.2,
            petiole_curvature_per_cm=0.0,
        ),
        ScanSpec(dpi=150, blur_px=0, noise_std=0),
        rng=0,
    )
    # same leaf but for its base: the wedge removes tissue next to the junction only
    assert s.blade_area_cm2 < plain.blade_area_cm2
    assert (s.blade_length_cm, s.blade_width_cm) == (9, 4)
    # the wedge's half-width 1 cm above the junction: flared petiole half-width + tan(angle)
    junction, tip = np.array(s.junction_px), np.array(s.tip_px)
    along = (tip - junction) / np.hypot(*(tip - junction))
    rel = s.blade_outline_px - junction
    u, v = rel @ along / s.px_per_cm, rel @ np.array([-along[1], along[0]]) / s.px_per_cm
    near = np.abs(u - 1.0) < 0.02
    expected = 0.75 * 0.2 + math.tan(math.radians(25))
    assert np.abs(v[near]).max() == pytest.approx(expected * 1.03, rel=0.02)
    with pytest.raises(ValueError, match="cuneate_base_deg"):
        LeafSpec(shape="lobed", cuneate_base_deg=30)
    with pytest.raises(ValueError, match="too narrow"):
        synthesize_scan(LeafSpec(cuneate_base_deg=10), rng=0)


@pytest.mark.slow
@pytest.mark.parametrize("i", range(len(CUNEATE)))
def test_cuneate_petiole_length_within_5_percent(i: int) -> None:
    leaf, scan = _cuneate_case(i)
    truth = synthesize_scan(leaf, scan, rng=100 + i)
    model = build_leaf(truth.image_rgb, dpi=scan.dpi)
    assert model.petiole.present
    assert model.measurements.petiole_length == pytest.approx(leaf.petiole_length_cm, rel=0.05)
    junction_error_cm = np.hypot(*np.subtract(model.landmarks.junction_px, truth.junction_px))
    assert junction_error_cm / truth.px_per_cm < 0.2


# Hand-made reference for dabasler__167_12453_A.jpeg (300 dpi, one palmately lobed leaf, its
# petiole cut off at the blade), read on zoomed crops (scan pixels, (row, col)): the base,
# where the main veins meet in the wide basal sinus on the left, and the tip of the middle
# lobe on the right, where the midrib ends. A fold of the margin lodged in the sinus above
# the middle lobe looks like a petiole stub to the silhouette.
PALMATE_BASE = (1833.0, 650.0)
PALMATE_TIP = (1630.0, 2505.0)


def test_palmate_leaf_base_is_its_basal_sinus_not_a_fold(scans_dir: Path) -> None:
    models = build_leaves(scans_dir / "dabasler__167_12453_A.jpeg")
    model = _model_near(models, PALMATE_BASE)
    marks = model.landmarks
    true_axis = np.subtract(PALMATE_TIP, PALMATE_BASE)
    length = float(np.hypot(*true_axis))
    # the base is the hand's, not the fold in the sinus above the middle lobe
    assert np.hypot(*np.subtract(marks.base_px, PALMATE_BASE)) < 0.08 * length
    assert _angle_deg(np.asarray(model.frame.axis_px), true_axis) < AXIS_TOLERANCE_DEG
    midrib = np.subtract(marks.tip_px, marks.junction_px)
    assert _angle_deg(midrib, true_axis) < AXIS_TOLERANCE_DEG
    # the fold is blade: no petiole is left on this leaf, and the axis is sure
    assert not model.petiole.present
    assert "axis_uncertain" not in [w.code for w in model.warnings]


def _palmate_mask(
    lobes_deg: list[float], lobe_sinus_px: float, basal_sinus_px: float, stub_in: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A star-shaped palmate blade, tip up, with a 14 x 30 px stub out of one sinus.

    Lobe tips 380 px from the centre at ``lobes_deg`` from the tip direction (clockwise),
    the sinuses between them ``lobe_sinus_px`` from it and the basal one ``basal_sinus_px``
    straight below it; the stub leaves sinus ``stub_in`` (the basal one last). Returns the
    mask, the basal sinus and the middle lobe's tip.
    """
    centre = np.array([520.0, 500.0])

    def at(angle_deg: float, radius_px: float) -> np.ndarray:
        a = math.radians(angle_deg)
        return centre + radius_px * np.array([-math.cos(a), math.sin(a)])

    sinuses = [((a + b) / 2, at((a + b) / 2, lobe_sinus_px)) for a, b in pairwise(lobes_deg)]
    sinuses.append((180.0, at(180.0, basal_sinus_px)))
    outline = [p for a, (_, s) in zip(lobes_deg, sinuses, strict=True) for p in (at(a, 380), s)]
    mask = np.zeros((1050, 1000), np.uint8)
    cv2.fillPoly(mask, [np.round(np.array(outline)[:, ::-1]).astype(np.int32)], 1)
    mid, sinus = sinuses[stub_in]
    out = np.array([-math.cos(math.radians(mid)), math.sin(math.radians(mid))])
    ends = [tuple(int(v) for v in (sinus + k * out)[::-1]) for k in (-10, 30)]
    cv2.line(mask, ends[0], ends[1], 1, 14)
    return mask, sinuses[-1][1], at(0.0, 380)


def test_palmate_stub_outside_the_basal_sinus_is_blade() -> None:
    lobes = [-145.0, -72.0, 0.0, 72.0, 145.0]
    # a stub in the sinus left of the middle lobe: a fold, the base is the wide basal sinus
    mask, basal, tip = _palmate_mask(lobes, 150, 230, stub_in=1)
    split = split_petiole(mask)
    assert not split.present
    assert split.axis_doubt is None
    assert np.hypot(*np.subtract(split.base_px, basal)) < 10
    assert np.hypot(*np.subtract(split.tip_px, tip)) < 10
    # the same stub in the basal sinus is the petiole
    mask, basal, tip = _palmate_mask(lobes, 150, 230, stub_in=-1)
    split = split_petiole(mask)
    assert split.present
    assert split.axis_doubt is None
    assert np.hypot(*np.subtract(split.junction_px, basal)) < 20
    assert np.hypot(*np.subtract(split.tip_px, tip)) < 10


def test_palmate_stub_without_a_widest_sinus_doubts_the_axis() -> None:
    # a regular star: every sinus opens alike, so none is the basal one
    mask, _, _ = _palmate_mask([-144.0, -72.0, 0.0, 72.0, 144.0], 170, 170, stub_in=1)
    split = split_petiole(mask)
    assert split.axis_doubt is not None
    assert "lobed" in split.axis_doubt
