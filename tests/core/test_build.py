"""build_leaf end to end on the project's synthetic scans, whose truth is known exactly."""

from __future__ import annotations

import numpy as np
import pytest

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import NoLeafFoundError
from leafstudio.paths import samples_dir
from leafstudio.testing import LeafSpec, ScanSpec, side_by_side, synthesize_scan

CASES = {
    "ovate-white": (LeafSpec(), ScanSpec(dpi=150)),
    "ovate-graph-shadow-dust": (
        LeafSpec(petiole_curvature_per_cm=0.12),
        ScanSpec(dpi=150, background="graph-paper", shadow=True, dust=12, rotation_deg=25),
    ),
    "elliptic-jpeg-blur": (
        LeafSpec(shape="elliptic", blade_length_cm=8, blade_width_cm=4, petiole_length_cm=3),
        ScanSpec(dpi=200, blur_px=1.2, jpeg_quality=80, rotation_deg=-40),
    ),
    "cordate-offwhite": (
        LeafSpec(
            shape="cordate",
            blade_length_cm=9,
            blade_width_cm=8,
            petiole_length_cm=5,
            petiole_curvature_per_cm=-0.1,
        ),
        ScanSpec(dpi=150, background="offwhite", rotation_deg=90),
    ),
    "lobed-yellow-graph": (
        LeafSpec(
            shape="lobed",
            blade_length_cm=11,
            blade_width_cm=12,
            petiole_length_cm=6,
            colour="yellow",
        ),
        ScanSpec(dpi=150, background="graph-paper", rotation_deg=10),
    ),
    "serrated-autumn-holes": (
        LeafSpec(shape="serrated-ovate", holes=3, colour="autumn-red"),
        ScanSpec(dpi=150, shadow=True, rotation_deg=-15),
    ),
    "lanceolate-brown-grey": (
        LeafSpec(
            shape="lanceolate",
            blade_length_cm=12,
            blade_width_cm=3,
            petiole_length_cm=2,
            colour="brown",
            petiole_width_cm=0.2,
        ),
        ScanSpec(dpi=200, background="light-grey", rotation_deg=60),
    ),
}


@pytest.fixture(scope="module", params=sorted(CASES))
def built(request: pytest.FixtureRequest):  # type: ignore[no-untyped-def]
    leaf, scan = CASES[request.param]
    truth = synthesize_scan(leaf, scan, rng=11)
    # graph paper: the scale must come from the grid; otherwise the user gives the dpi
    dpi = None if scan.background == "graph-paper" else scan.dpi
    model = build_leaf(truth.image_rgb, dpi=dpi)
    return request.param, truth, model


def test_scale_is_found(built) -> None:  # type: ignore[no-untyped-def]
    name, truth, model = built
    expected = "grid" if "graph" in name else "user"
    assert model.scale.source == expected
    assert model.scale.px_per_cm == pytest.approx(truth.px_per_cm, rel=0.01)


def test_tissue_area_within_1_percent(built) -> None:  # type: ignore[no-untyped-def]
    _, truth, model = built
    assert model.measurements.unit == "cm"
    assert model.measurements.tissue_area == pytest.approx(truth.tissue_area_cm2, rel=0.01)
    assert model.measurements.filled_area == pytest.approx(truth.filled_area_cm2, rel=0.01)


def test_blade_length_and_width_within_2_percent(built) -> None:  # type: ignore[no-untyped-def]
    _, truth, model = built
    assert model.measurements.blade_length == pytest.approx(truth.blade_length_cm, rel=0.02)
    assert model.measurements.blade_width == pytest.approx(truth.blade_width_cm, rel=0.02)


def test_petiole_length_within_5_percent(built) -> None:  # type: ignore[no-untyped-def]
    _, truth, model = built
    assert model.petiole.present
    assert model.measurements.petiole_length == pytest.approx(truth.petiole_length_cm, rel=0.05)
    assert model.petiole.length_cm == pytest.approx(truth.petiole_length_cm, rel=0.05)


def test_junction_within_2_percent_of_the_leaf_length(built) -> None:  # type: ignore[no-untyped-def]
    _, truth, model = built
    leaf_length_px = (truth.blade_length_cm + truth.petiole_length_cm) * truth.px_per_cm
    error = np.hypot(*np.subtract(model.landmarks.junction_px, truth.junction_px))
    assert error <= 0.02 * leaf_length_px
    tip_error = np.hypot(*np.subtract(model.landmarks.tip_px, truth.tip_px))
    assert tip_error <= 0.02 * leaf_length_px


def test_geometry_is_in_the_leaf_frame(built) -> None:  # type: ignore[no-untyped-def]
    _, truth, model = built
    # the petiole starts at the origin and runs along +Z to the blade; the blade lies in y = 0
    assert np.allclose(model.petiole.centreline_cm[0], 0.0, atol=1e-9)
    assert model.petiole.centreline_cm[-1, 2] > 0
    assert np.all(model.mesh.vertices_cm[:, 1] == 0.0)
    assert model.mesh.vertices_cm[:, 2].min() > 0.5 * truth.petiole_length_cm
    assert np.all((model.mesh.uv >= 0) & (model.mesh.uv <= 1))
    # the mesh covers the blade: its area matches the blade's (the polygon keeps IoU >= 0.99)
    assert model.mesh.area_cm2 == pytest.approx(truth.blade_area_cm2, rel=0.03)


def test_sample_scan_builds_a_cornus_like_leaf() -> None:
    model = build_leaf(samples_dir() / "cornus_sample_scan.png")
    m = model.measurements
    assert model.scale.source == "grid"
    assert 9.0 < m.blade_length < 11.0 and 5.0 < m.blade_width < 7.0
    assert 3.5 < m.petiole_length < 4.5


def test_no_leaf_is_a_clear_error() -> None:
    blank = np.full((300, 400, 3), 245, np.uint8)
    with pytest.raises(NoLeafFoundError, match="no leaf"):
        build_leaf(blank)


def test_all_leaves_and_pick() -> None:
    left = synthesize_scan(
        LeafSpec(blade_length_cm=6, blade_width_cm=3, petiole_length_cm=2), ScanSpec(dpi=100), rng=1
    )
    right = synthesize_scan(
        LeafSpec(blade_length_cm=9, blade_width_cm=5, petiole_length_cm=3), ScanSpec(dpi=100), rng=2
    )
    page = side_by_side(left, right)
    models = build_leaves(page, dpi=100)
    assert len(models) == 2
    areas = [m.measurements.tissue_area for m in models]
    assert areas[0] == pytest.approx(right.tissue_area_cm2, rel=0.02)  # largest first
    assert areas[1] == pytest.approx(left.tissue_area_cm2, rel=0.02)
    largest = build_leaf(page, dpi=100)
    assert largest.measurements.tissue_area == pytest.approx(areas[0])
    picked = build_leaf(page, dpi=100, pick=left.junction_px)
    assert picked.measurements.tissue_area == pytest.approx(areas[1])
    with pytest.raises(ValueError, match="pick"):
        build_leaf(page, dpi=100, pick=(-5.0, 10.0))


def test_binary_silhouette_builds_with_its_petiole(scans_dir) -> None:  # type: ignore[no-untyped-def]
    # A palette PNG, white leaf on black, tagged 300 dpi (no colours to speak of). Its
    # petiole, measured by hand (tests/core/test_petiole.py), is 8.09 cm long.
    model = build_leaf(scans_dir / "petioleborder__AcerCampestre_mask.png")
    assert model.scale.source == "dpi-tag"
    assert model.scale.px_per_cm == pytest.approx(300 / 2.54, rel=1e-3)
    assert model.petiole.present
    assert model.measurements.petiole_length == pytest.approx(8.09, abs=0.3)
    assert model.petiole.length_cm == pytest.approx(8.09, abs=0.3)


def test_reading_the_written_scan_keeps_its_dpi_tag(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from leafstudio.testing import write_scan

    truth = synthesize_scan(LeafSpec(), ScanSpec(dpi=150), rng=3)
    path = tmp_path / "scan.png"
    write_scan(truth, path)
    model = build_leaf(path)
    assert model.scale.source == "dpi-tag"
    assert model.scale.px_per_cm == pytest.approx(150 / 2.54, rel=1e-3)
    assert model.source.sha256 == read_scan(path).sha256
