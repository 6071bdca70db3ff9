"""Faint graph paper: light-blue lines a few grey levels deep on light-grey paper."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from leafstudio.digitize._grid_base import chance_tail, promoted
from leafstudio.digitize._grid_harmonics import _faint_multiple, _fundamental
from leafstudio.digitize.read import Scan, read_scan
from leafstudio.digitize.scale import detect_grid, find_scale
from leafstudio.digitize.segment import segment_leaves
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan
from leafstudio.testing.scan import SyntheticScan

# ---------------------------------------------------------------------------------------------
# The generator's faint grids


def test_grid_options_are_validated() -> None:
    for bad in ({"grid_ink": "red"}, {"grid_contrast": 0.0}, {"grid_contrast": 1.5}):
        with pytest.raises(ValueError):
            ScanSpec(**bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="grid_rotation_deg"):
        ScanSpec(grid_rotation_deg=30.0)
    with pytest.raises(ValueError, match="grid_rotation_deg"):
        ScanSpec(grid_rotation_deg=float("nan"))


def test_faint_lines_are_a_few_grey_levels_deep() -> None:
    spec = ScanSpec(
        dpi=150, background="graph-paper", grid_ink="light-blue", grid_contrast=0.3, noise_std=0
    )
    made = synthesize_scan(LeafSpec(blade_length_cm=4, blade_width_cm=2.5), spec, rng=3)
    paper = made.image_rgb[:40].astype(float)  # rows above the leaf: paper only
    profile = paper.mean(axis=0)  # across the (vertical) lines
    depth = np.median(profile, axis=0) - profile.min(axis=0)
    assert np.median(paper.reshape(-1, 3), axis=0) == pytest.approx((225, 225, 222), abs=5)
    assert 1.5 < depth[0] < 8.0  # red: the heaviest lines are a few grey levels deep
    assert profile[:, 2].max() - np.median(profile[:, 2]) > 0.5  # blue rises on the lines


def test_default_grid_options_change_nothing() -> None:
    leaf = LeafSpec(blade_length_cm=3, blade_width_cm=2)
    plain = ScanSpec(dpi=120, background="graph-paper", jpeg_quality=90, dust=5)
    spelled = ScanSpec(
        dpi=120,
        background="graph-paper",
        jpeg_quality=90,
        dust=5,
        grid_ink="cyan-green",
        grid_contrast=1.0,
        grid_rotation_deg=0.0,
    )
    a, b = synthesize_scan(leaf, plain, rng=5), synthesize_scan(leaf, spelled, rng=5)
    assert np.array_equal(a.image_rgb, b.image_rgb)
    tilted = synthesize_scan(leaf, ScanSpec(**{**vars(spelled), "grid_rotation_deg": 2.0}), rng=5)
    assert not np.array_equal(a.image_rgb, tilted.image_rgb)
    assert tilted.grid_period_px == pytest.approx(a.grid_period_px)


# ---------------------------------------------------------------------------------------------
# Finding them


def faint_cases(count: int) -> list[dict[str, float | int | None]]:
    """A fixed matrix: period, px/cm 20-120, contrast, tilt, dust, leaf size, JPEG."""
    rng = np.random.default_rng(2024)
    out: list[dict[str, float | int | None]] = []
    for i in range(count):
        period = [1.0, 1.0, 5.0, 10.0][i % 4]
        out.append(
            {
                "period_mm": period,
                "px_per_cm": float(rng.uniform(30 if period == 1.0 else 20, 120)),
                "contrast": float(rng.choice([0.6, 0.4, 0.3] if period == 1.0 else [1.0, 0.7])),
                "rotation": float(rng.uniform(-4, 4)),
                "dust": int(rng.choice([0, 40])),
                "leaf_cm": float(rng.choice([3.0, 7.0, 12.0])),
                "jpeg": [None, 92, 85][i % 3],
                "seed": i,
            }
        )
    return out


def faint_page(case: dict[str, float | int | None]) -> SyntheticScan:
    length = float(case["leaf_cm"] or 0)
    leaf = LeafSpec(
        blade_length_cm=length, blade_width_cm=0.6 * length, petiole_length_cm=0.3 * length
    )
    spec = ScanSpec(
        dpi=float(case["px_per_cm"] or 0) * 2.54,
        background="graph-paper",
        grid_period_mm=float(case["period_mm"] or 0),
        grid_ink="light-blue",
        grid_contrast=float(case["contrast"] or 0),
        grid_rotation_deg=float(case["rotation"] or 0),
        jpeg_quality=None if case["jpeg"] is None else int(case["jpeg"]),
        dust=int(case["dust"] or 0),
        margin_cm=4.0,
    )
    return synthesize_scan(leaf, spec, rng=int(case["seed"] or 0))


def found_right(case: dict[str, float | int | None], made: SyntheticScan) -> bool:
    """1 mm paper: the scale from the grid within 1 %; 5 / 10 mm squares: their period."""
    assert made.grid_period_px is not None
    if case["period_mm"] == 1.0:
        estimate = find_scale(read_scan(made.image_rgb), made.mask)
        return (
            estimate.source == "grid"
            and estimate.px_per_cm is not None
            and abs(estimate.px_per_cm / made.px_per_cm - 1.0) < 0.01
        )
    grid = detect_grid(made.image_rgb, ~made.mask)
    return grid is not None and abs(grid.minor_period_px / made.grid_period_px - 1.0) < 0.01


@pytest.mark.slow
def test_faint_grids_are_found_with_their_period() -> None:
    cases = faint_cases(48)
    right = [found_right(case, faint_page(case)) for case in cases]
    assert sum(right) >= 0.95 * len(cases), [
        c for c, ok in zip(cases, right, strict=True) if not ok
    ]


def other_faint_cases(count: int, seed: int) -> list[dict[str, float | int | None]]:
    """Another draw of the same class (other pages, JPEG drawn at random), not tuned on."""
    rng = np.random.default_rng(seed)
    out: list[dict[str, float | int | None]] = []
    for i in range(count):
        period = [1.0, 1.0, 5.0, 10.0][i % 4]
        out.append(
            {
                "period_mm": period,
                "px_per_cm": float(rng.uniform(30 if period == 1.0 else 20, 120)),
                "contrast": float(rng.choice([0.6, 0.4, 0.3] if period == 1.0 else [1.0, 0.7])),
                "rotation": float(rng.uniform(-4, 4)),
                "dust": int(rng.choice([0, 40])),
                "leaf_cm": float(rng.choice([3.0, 7.0, 12.0])),
                "jpeg": [None, 92, 85][int(rng.integers(3))],
                "seed": 1000 + seed * 100 + i,
            }
        )
    return out


@pytest.mark.slow
def test_faint_grids_of_another_draw_are_found() -> None:
    cases = other_faint_cases(48, 7)
    right = [found_right(case, faint_page(case)) for case in cases]
    assert sum(right) >= 0.85 * len(cases), [
        c for c, ok in zip(cases, right, strict=True) if not ok
    ]


def test_a_stray_peak_does_not_halve_the_fundamental() -> None:
    # Harmonics 1-4 and 10 of a 12-bin pattern, and stray peaks (JPEG beats): two on odd
    # multiples of 6 bins, one on none. The strays make 6 bins explain "enough".
    heard = [(12.0 * m, 400.0 / m, 400.0 / m) for m in (1, 2, 3, 4)]
    heard += [(120.0, 900.0, 900.0), (42.0, 300.0, 300.0), (66.0, 300.0, 300.0)]
    heard += [(75.0, 300.0, 300.0)]
    fundamental, explained = _fundamental(heard, enough=0.75)
    assert fundamental == pytest.approx(6.0, abs=0.05)  # (the sub-harmonic)
    raised, kept = promoted(fundamental, explained, heard)
    assert raised == pytest.approx(12.0, abs=0.05)
    assert sorted(f for _, f, _ in kept) == [12.0, 24.0, 36.0, 48.0, 120.0]
    # Peaks on many odd multiples are the pattern's own: the fundamental stays.
    odd = [*heard, (18.0, 300.0, 300.0), (30.0, 300.0, 300.0), (54.0, 300.0, 300.0)]
    fundamental, explained = _fundamental(odd, enough=0.75)
    assert promoted(fundamental, explained, odd)[0] == pytest.approx(6.0, abs=0.05)


def test_chance_tail_is_the_poisson_tail() -> None:
    for count, mean in ((0, 0.3), (1, 0.3), (2, 0.05), (3, 1.7), (5, 2.0)):
        term = [math.exp(-mean) * mean**i / math.factorial(i) for i in range(count)]
        assert chance_tail(count, mean) == pytest.approx(1.0 - sum(term), abs=1e-12)


def test_tooth_of_1_mm_paper_beside_its_5_mm_sidebands() -> None:
    # 1 mm paper read at its 10 mm pattern: the 5 mm lines raise harmonic 8 near the tooth,
    # harmonic 12 stays far under it.
    paper_1mm = dict(
        enumerate(
            [
                1654,
                2737,
                1729,
                3869,
                1831,
                3470,
                2582,
                3661,
                1188,
                5106,
                603,
                398,
                83,
                171,
                45,
                124,
            ],
            start=1,
        )
    )
    assert _faint_multiple({k: float(v) for k, v in paper_1mm.items()}) == 10
    # 5 mm squares read at 10 mm: harmonic 10 is one of the 5 mm lines' own, near 8 and 12.
    paper_5mm = dict(
        enumerate(
            [
                2546,
                9387,
                4097,
                7578,
                2557,
                7183,
                2762,
                5009,
                1733,
                6560,
                697,
                4518,
                979,
                1704,
                637,
                1475,
            ],
            start=1,
        )
    )
    assert _faint_multiple({k: float(v) for k, v in paper_5mm.items()}) != 10


@pytest.mark.parametrize("index", [0, 1, 12, 13])  # found today: they must stay found
def test_some_faint_1_mm_papers_give_the_scale(index: int) -> None:
    case = faint_cases(16)[index]
    assert found_right(case, faint_page(case)), case


# ---------------------------------------------------------------------------------------------
# Never a grid where there is none


@pytest.mark.parametrize(
    ("background", "quality", "dust"),
    [("light-grey", None, 40), ("white", 85, 0), ("offwhite", 92, 40), ("light-grey", 80, 0)],
)
def test_plain_pages_have_no_grid(background: str, quality: int | None, dust: int) -> None:
    spec = ScanSpec(dpi=150, background=background, jpeg_quality=quality, dust=dust, margin_cm=4)
    made = synthesize_scan(LeafSpec(blade_length_cm=7, blade_width_cm=4), spec, rng=11)
    assert detect_grid(made.image_rgb, ~made.mask) is None
    assert detect_grid(made.image_rgb, None) is None


def leaf_of(path: Path) -> tuple[Scan, np.ndarray]:
    scan = read_scan(path)
    mask = np.zeros(scan.rgb.shape[:2], bool)
    for region in segment_leaves(scan.rgb):
        mask[region.slices] |= region.crop_mask
    return scan, mask


@pytest.mark.slow
def test_no_real_scan_shows_a_grid(scans_dir: Path) -> None:
    names = sorted(
        p.name
        for p in scans_dir.iterdir()
        if p.suffix.lower() in (".jpg", ".jpeg", ".png")
        and "toolmask" not in p.name
        and "toolresult" not in p.name
    )
    assert names
    for name in names:
        scan, mask = leaf_of(scans_dir / name)
        estimate = find_scale(scan, mask)
        assert estimate.source != "grid", (name, estimate.note)  # none has graph paper


@pytest.mark.parametrize(
    ("name", "source"),
    [
        ("leafarea__A1-01.jpeg", "dpi-tag"),
        ("leafarea__A300-1.jpeg", "dpi-tag"),
        ("plimanimages__leaves2.jpg", "unknown"),
        ("leafmachine2__LM_Validate_LowRes_10.jpg", "unknown"),
        ("leafmachine2__LM_Validate_LowRes_2.jpg", "unknown"),
        ("citrusleafarea__Example_Scale_Image.jpg", "dpi-tag"),
    ],
)
def test_real_scans_keep_their_scale_source(scans_dir: Path, name: str, source: str) -> None:
    scan, mask = leaf_of(scans_dir / name)
    assert find_scale(scan, mask).source == source
