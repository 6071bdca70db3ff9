"""Large scans are digitized on a reduced working copy (:mod:`leafstudio.digitize.work`).

The model must still be the scan's: points in its pixels, lengths and areas at its scale,
the texture cut from it at full resolution with texture coordinates that land on the leaf.
``WORKING_COPY_MAX_PIXELS`` is lowered here so that a 2.6 Mpx synthetic scan takes the path
a 15 Mpx one takes, and the two builds of one file are compared with each other and with the
generator's truth.
"""

from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.cli import main
from leafstudio.digitize import work
from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.digitize.read import read_scan, read_scan_staged
from leafstudio.digitize.scale import find_scale
from leafstudio.digitize.texture import leaf_texture, leaf_texture_of_working
from leafstudio.model import LeafModel
from leafstudio.testing import (
    LeafSpec,
    ScanSpec,
    side_by_side,
    synthesize_scan,
    write_scan,
)

LEAF = LeafSpec(petiole_curvature_per_cm=0.1, holes=2)
SCAN = ScanSpec(dpi=300, dust=6, shadow=True)


@pytest.fixture(scope="module")
def truth():  # type: ignore[no-untyped-def]
    return synthesize_scan(LEAF, SCAN, rng=5)


@pytest.fixture(scope="module")
def files(truth, tmp_path_factory):  # type: ignore[no-untyped-def]
    folder = tmp_path_factory.mktemp("work")
    jpeg, png = folder / "leaf.jpg", folder / "leaf.png"
    write_scan(truth, jpeg, dpi=300, jpeg_quality=92)
    write_scan(truth, png, dpi=300)
    return {"jpeg": jpeg, "png": png}


def _build(path: Path, limit: int | None) -> LeafModel:
    with pytest.MonkeyPatch.context() as patch:
        if limit is not None:
            patch.setattr(work, "WORKING_COPY_MAX_PIXELS", limit)
        return build_leaf(path)


@pytest.fixture(scope="module", params=["jpeg", "png"])
def pair(request, files):  # type: ignore[no-untyped-def]
    path = files[request.param]
    return build_leaf(path), _build(path, 1_000_000)


def test_the_factor_is_the_smallest_power_of_two_under_the_limit() -> None:
    limit = work.WORKING_COPY_MAX_PIXELS
    assert work.work_factor((3000, 4000)) == 1  # a 12 Mpx photo: exactly at the limit
    assert work.work_factor((4677, 3307)) == 2  # a 400 dpi A4 scan
    assert work.work_factor((1, limit + 1)) == 2
    assert work.work_factor((1, 4 * limit + 1)) == 4
    assert work.work_factor((100_000, 100_000)) == 8  # the largest reduction


def test_working_points_map_to_the_centres_of_their_blocks() -> None:
    # Working pixel i covers scan pixels 2i and 2i + 1: its centre is 2i + 0.5.
    points = np.array([[0.0, 0.0], [3.0, 7.0]])
    np.testing.assert_array_equal(work.to_scan_px(points, 2), [[0.5, 0.5], [6.5, 14.5]])
    np.testing.assert_array_equal(work.to_scan_px(points, 1), points)
    # Reducing and mapping back: a bright block's centre is where its pixels are.
    image = np.zeros((40, 60, 3), np.uint8)
    image[12:20, 24:32] = 255
    small = work.reduced(image, 4)
    rows, cols = np.nonzero(small[..., 0] == 255)
    centre = work.to_scan_px(np.array([[rows.mean(), cols.mean()]]), 4)
    np.testing.assert_allclose(centre, [[15.5, 27.5]])


def test_an_upsampled_mask_keeps_its_area_and_place() -> None:
    mask = np.zeros((200, 300), np.uint8)
    cv2.ellipse(mask, (150, 90), (80, 50), 20, 0, 360, 1, -1)
    small = work.reduced(np.dstack([mask * 255] * 3), 2)[..., 0] >= 128
    big = work.upsampled_mask(small, 2)
    assert big.shape == mask.shape
    assert np.count_nonzero(big) == pytest.approx(np.count_nonzero(mask), rel=0.01)
    # The edge moves by at most a working pixel: the masks differ only along it.
    ring = cv2.dilate(mask, np.ones((5, 5), np.uint8)) - cv2.erode(mask, np.ones((5, 5), np.uint8))
    assert not np.any((big != (mask > 0)) & (ring == 0))


def test_the_staged_read_gives_the_scan_and_both_copies(files) -> None:  # type: ignore[no-untyped-def]
    path = files["jpeg"]
    data = np.fromfile(path, np.uint8)
    seen = {}

    def look(copy, working, shape):  # type: ignore[no-untyped-def]
        seen["copy"], seen["working"], seen["shape"] = copy, working(), shape
        return "looked"

    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, result = read_scan_staged(path, lambda shape: (4, 2), look, pool)
    plain = read_scan(path)
    assert result == "looked" and seen["shape"] == plain.rgb.shape[:2]
    np.testing.assert_array_equal(scan.rgb, plain.rgb)
    h, w = plain.rgb.shape[:2]
    for key, f, flag in (
        ("copy", 4, cv2.IMREAD_REDUCED_COLOR_4),
        ("working", 2, cv2.IMREAD_REDUCED_COLOR_2),
    ):
        direct = cv2.imdecode(data, flag)[: h // f, : w // f, ::-1]
        np.testing.assert_array_equal(seen[key], direct)


def test_the_worked_model_matches_the_full_resolution_one(pair, truth) -> None:  # type: ignore[no-untyped-def]
    own, worked = pair
    a, b = own.measurements, worked.measurements
    assert worked.scale.px_per_cm == own.scale.px_per_cm == pytest.approx(300 / 2.54, rel=1e-4)
    assert b.tissue_area == pytest.approx(a.tissue_area, rel=0.003)
    assert b.filled_area == pytest.approx(a.filled_area, rel=0.003)
    assert b.blade_length == pytest.approx(a.blade_length, rel=0.005)
    assert b.blade_width == pytest.approx(a.blade_width, rel=0.005)
    assert b.petiole_length == pytest.approx(a.petiole_length, rel=0.02)
    assert b.perimeter == pytest.approx(a.perimeter, rel=0.02)
    # ... and both match the generator's truth as the issue asks.
    for m in (a, b):
        assert m.tissue_area == pytest.approx(truth.tissue_area_cm2, rel=0.01)
        assert m.blade_length == pytest.approx(truth.blade_length_cm, rel=0.02)
        assert m.petiole_length == pytest.approx(truth.petiole_length_cm, rel=0.05)
    # Landmarks are in the scan's pixels: within a working pixel or two of the full build's.
    for name in ("junction_px", "base_px", "tip_px"):
        gap = np.hypot(*np.subtract(getattr(worked.landmarks, name), getattr(own.landmarks, name)))
        assert gap <= 4.0, name
    assert worked.source.size_px == own.source.size_px


def test_the_texture_stays_at_full_resolution_and_under_its_vertices(pair) -> None:  # type: ignore[no-untyped-def]
    own, worked = pair
    # The same crop of the scan, give or take the edge's working pixel.
    assert np.abs(np.subtract(worked.texture_rgba.shape, own.texture_rgba.shape)).max() <= 3
    assert np.abs(np.subtract(worked.texture_origin_px, own.texture_origin_px)).max() <= 2
    rgba = worked.texture_rgba
    h, w = rgba.shape[:2]
    uv = worked.mesh.uv
    centres = uv[worked.mesh.triangles].mean(axis=1)
    rows = np.clip((centres[:, 1] * h).astype(int), 0, h - 1)
    cols = np.clip((centres[:, 0] * w).astype(int), 0, w - 1)
    # Triangle centres lie on the leaf (opaque, green), not on the bed.
    on_leaf = rgba[rows, cols, 3] >= 128
    assert on_leaf.mean() >= 0.97
    green = rgba[rows, cols, 1].astype(int) > rgba[rows, cols, 0].astype(int) + 10
    assert green[on_leaf].mean() >= 0.95
    # The polygon's vertices (on the mask's pixel edges) sit on the texture's alpha edge:
    # the 3 x 3 texels round each hold both leaf and bed.
    px = worked.landmarks.polygon_px
    r = np.rint(px[:, 0] - worked.texture_origin_px[0]).astype(int)
    c = np.rint(px[:, 1] - worked.texture_origin_px[1]).astype(int)
    padded = np.pad(rgba[..., 3], 2)
    around = np.stack(
        [padded[r + 2 + dr, c + 2 + dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1)], axis=1
    )
    on_edge = (around.max(axis=1) >= 128) & (around.min(axis=1) < 128)
    assert on_edge.mean() >= 0.9


def test_a_point_picks_its_leaf_in_scan_pixels() -> None:
    small = synthesize_scan(
        LeafSpec(blade_length_cm=5, blade_width_cm=3, petiole_length_cm=2), ScanSpec(dpi=200), rng=1
    )
    large = synthesize_scan(
        LeafSpec(blade_length_cm=8, blade_width_cm=5, petiole_length_cm=3), ScanSpec(dpi=200), rng=2
    )
    page = side_by_side(small, large)
    at = small.tip_px  # in the left (small) leaf
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(work, "WORKING_COPY_MAX_PIXELS", page.shape[0] * page.shape[1] // 3)
        default = build_leaf(page, dpi=200)
        picked = build_leaf(page, dpi=200, pick=at)
        every = build_leaves(page, dpi=200)
    assert [m.measurements.blade_length for m in every] == pytest.approx([8.0, 5.0], rel=0.03)
    assert every[1].landmarks.tip_px == pytest.approx(picked.landmarks.tip_px, abs=1e-6)
    assert default.measurements.blade_length == pytest.approx(8.0, rel=0.03)
    assert picked.measurements.blade_length == pytest.approx(5.0, rel=0.03)
    assert np.hypot(*np.subtract(picked.landmarks.tip_px, at)) <= 0.03 * 5.0 * 200 / 2.54


def test_a_silhouette_is_worked_at_its_own_resolution(truth) -> None:  # type: ignore[no-untyped-def]
    silhouette = np.where(truth.mask[:, :, None], np.uint8(0), np.uint8(255)).repeat(3, axis=2)
    own = build_leaf(silhouette, dpi=300)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(work, "WORKING_COPY_MAX_PIXELS", 1_000_000)
        lowered = build_leaf(silhouette, dpi=300)
    assert lowered.measurements == own.measurements
    np.testing.assert_array_equal(lowered.landmarks.contour_px, own.landmarks.contour_px)


def test_the_working_texture_is_the_full_one_but_for_the_fill(truth) -> None:  # type: ignore[no-untyped-def]
    # The same leaf cut from the same scan: alpha identical, the scan's own colours wherever
    # the leaf is well inside, and only the bled fill (pulled at the working scale) differs.
    rgb = truth.image_rgb
    small = work.reduced(np.dstack([truth.mask.astype(np.uint8) * 255] * 3), 2)[..., 0] >= 128
    full_mask = work.upsampled_mask(small, 2)
    h, w = full_mask.shape
    reference, origin = leaf_texture(rgb[:h, :w], full_mask)
    scaled, scaled_origin = leaf_texture_of_working(rgb[:h, :w], small, 2)
    assert scaled_origin == origin and scaled.shape == reference.shape
    np.testing.assert_array_equal(scaled[..., 3], reference[..., 3])
    inside = cv2.erode(full_mask.view(np.uint8), np.ones((5, 5), np.uint8)) > 0
    rows, cols = np.nonzero(inside)
    crop_inside = np.zeros(reference.shape[:2], bool)
    crop_inside[rows - origin[0], cols - origin[1]] = True
    np.testing.assert_array_equal(scaled[crop_inside, :3], reference[crop_inside, :3])
    edge = reference[..., 3] > 0
    difference = np.abs(scaled[..., :3].astype(int) - reference[..., :3].astype(int))[edge]
    assert difference.mean() < 1.0 and np.percentile(difference, 99) <= 12


def test_the_scale_reads_a_reduced_mask_as_the_full_one(tmp_path) -> None:  # type: ignore[no-untyped-def]
    graph = synthesize_scan(LeafSpec(), ScanSpec(dpi=300, background="graph-paper"), rng=3)
    scan = read_scan(graph.image_rgb)
    small = work.reduced(np.dstack([graph.mask.astype(np.uint8) * 255] * 3), 2)[..., 0] >= 128
    full = find_scale(scan, graph.mask)
    reduced = find_scale(scan, small, mask_factor=2)
    assert full.source == reduced.source == "grid"
    assert reduced.px_per_cm == pytest.approx(full.px_per_cm, rel=1e-3)
    assert reduced.px_per_cm == pytest.approx(graph.px_per_cm, rel=0.01)
    with pytest.raises(ValueError, match="reduced by 2"):
        find_scale(scan, graph.mask, mask_factor=2)


@pytest.mark.slow
def test_a_large_worked_jpeg_looks_coarsely_first_and_finds_the_same_leaf(tmp_path) -> None:  # type: ignore[no-untyped-def]
    # 600 dpi: the working copy (1/2) is over 2000 px long, so its coarse look is taken on
    # the JPEG decoded at 1/8 while the 1/2 copy decodes on the other thread. The leaf must
    # come out as from the same pixels segmented in full (an array: no staged decode).
    truth = synthesize_scan(
        LeafSpec(blade_length_cm=8, blade_width_cm=5, petiole_length_cm=3, holes=1),
        ScanSpec(dpi=600, dust=4),
        rng=9,
    )
    path = tmp_path / "large.jpg"
    write_scan(truth, path, dpi=600, jpeg_quality=92)
    h, w = truth.image_rgb.shape[:2]
    limit = h * w // 3
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(work, "WORKING_COPY_MAX_PIXELS", limit)
        assert work.work_factor((h, w)) == 2
        staged = build_leaf(path)
        plain = build_leaf(read_scan(path))
    a, b = staged.measurements, plain.measurements
    # The same leaf: its area to 0.2 %, its texture the same crop of the scan.
    assert a.tissue_area == pytest.approx(b.tissue_area, rel=2e-3)
    assert staged.texture_rgba.shape == plain.texture_rgba.shape
    # The junction sits where the width profile starts to rise, which a few pixels' change
    # of the mask can move along the petiole's flared end (here the 1/2 DCT copy moves it
    # by 36 px of 2600 against the box average): both builds are held to the issue's
    # tolerances against the truth.
    leaf_px = (truth.blade_length_cm + truth.petiole_length_cm) * truth.px_per_cm
    for model in (staged, plain):
        m = model.measurements
        assert m.tissue_area == pytest.approx(truth.tissue_area_cm2, rel=0.01)
        assert m.blade_length == pytest.approx(truth.blade_length_cm, rel=0.02)
        assert m.petiole_length == pytest.approx(truth.petiole_length_cm, rel=0.05)
        junction = np.hypot(*np.subtract(model.landmarks.junction_px, truth.junction_px))
        assert junction <= 0.02 * leaf_px


def test_full_resolution_on_request(files, tmp_path) -> None:  # type: ignore[no-untyped-def]
    # Asked for, the whole build is at the scan's own resolution: the same model as when
    # the scan is under the limit anyway; from the command line too.
    own = build_leaf(files["jpeg"])
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(work, "WORKING_COPY_MAX_PIXELS", 1_000_000)
        worked = build_leaf(files["jpeg"])
        full = build_leaf(files["jpeg"], full_resolution=True)
        (every,) = build_leaves(files["jpeg"], full_resolution=True)
        table_path = tmp_path / "rows.csv"
        args = ["digitize", str(files["jpeg"]), "-o", str(tmp_path), "--csv", str(table_path)]
        code = main([*args, "--full-resolution"])
    assert full.measurements == own.measurements == every.measurements
    np.testing.assert_array_equal(full.landmarks.contour_px, own.landmarks.contour_px)
    assert worked.measurements != own.measurements
    assert code == 0
    with open(table_path, newline="") as table:
        (row,) = list(csv.DictReader(table))
    assert float(row["area_cm2"]) == pytest.approx(own.measurements.tissue_area, rel=1e-6)
