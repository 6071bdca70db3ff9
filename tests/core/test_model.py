"""The leaf model's data classes, the image <-> leaf frame mapping, and the parts put together."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.typing import NDArray
from PIL import Image

from leafstudio.digitize.assemble import assemble_model, leaf_outline
from leafstudio.digitize.build import build_leaf
from leafstudio.digitize.petiole import split_petiole
from leafstudio.digitize.scale import ScaleEstimate
from leafstudio.digitize.texture import texture_parts
from leafstudio.geometry import petiole_tube, simplify_outline, triangulate_lamina
from leafstudio.model import (
    NOMINAL_BLADE_LENGTH_CM,
    LaminaMesh,
    LeafFrame,
    LeafModel,
    Measurements,
    Petiole,
    ScaleInfo,
    SourceScan,
    nominal_px_per_cm,
)

# ---------------------------------------------------------------------------------------------
# the frame


def test_frame_tip_up_example() -> None:
    frame = LeafFrame(base_px=(100.0, 50.0), axis_px=(-2.0, 0.0), px_per_cm=10.0)
    assert frame.axis_px == (-1.0, 0.0)  # normalised
    # Up the image is +Z, the viewer's left is +X.
    assert np.allclose(frame.to_leaf_cm([[80.0, 50.0]]), [[0.0, 0.0, 2.0]])
    assert np.allclose(frame.to_leaf_cm([[100.0, 40.0]]), [[1.0, 0.0, 0.0]])
    assert np.allclose(frame.to_leaf_cm([[100.0, 50.0]]), [[0.0, 0.0, 0.0]])


@pytest.mark.parametrize("angle_deg", [0.0, 37.0, 90.0, 180.0, 251.0])
def test_frame_is_a_right_handed_rotation(angle_deg: float) -> None:
    a = math.radians(angle_deg)
    frame = LeafFrame(base_px=(310.5, -20.0), axis_px=(math.cos(a), math.sin(a)), px_per_cm=37.8)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-500, 500, size=(50, 2))
    leaf = frame.to_leaf_cm(pts)
    assert np.all(leaf[:, 1] == 0.0)
    assert np.allclose(frame.to_image_px(leaf), pts)
    assert np.allclose(frame.to_image_px(leaf[:, [0, 2]]), pts)
    # Distances scale by px_per_cm: a rotation, no reflection of lengths.
    d_img = np.linalg.norm(pts[1:] - pts[:-1], axis=1)
    d_leaf = np.linalg.norm(leaf[1:] - leaf[:-1], axis=1)
    assert np.allclose(d_img / 37.8, d_leaf)
    # +Z points along the axis in the image.
    z_dir = frame.to_image_px([[0.0, 0.0, 1.0]])[0] - np.asarray(frame.base_px)
    assert np.allclose(z_dir / 37.8, frame.axis_px)
    # A triangle counter-clockwise as the viewer sees the scan (positive area in (row, col))
    # faces +Y (towards the viewer) in the leaf frame: X x Y = Z makes it right-handed.
    tri_px = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]) + pts[0]
    v = frame.to_leaf_cm(tri_px)
    normal = np.cross(v[1] - v[0], v[2] - v[0])
    assert normal[1] > 0 and abs(normal[0]) < 1e-12 and abs(normal[2]) < 1e-12
    x_dir = frame.to_image_px([[1.0, 0.0, 0.0]])[0] - np.asarray(frame.base_px)
    # In screen terms (right, up) = (col, -row), X is Z turned 90 degrees anticlockwise.
    z_screen = np.array([z_dir[1], -z_dir[0]])
    x_screen = np.array([x_dir[1], -x_dir[0]])
    assert np.allclose(x_screen, [-z_screen[1], z_screen[0]])


def test_frame_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="axis_px"):
        LeafFrame(base_px=(0.0, 0.0), axis_px=(0.0, 0.0), px_per_cm=10.0)
    with pytest.raises(ValueError, match="px_per_cm"):
        LeafFrame(base_px=(0.0, 0.0), axis_px=(1.0, 0.0), px_per_cm=0.0)
    with pytest.raises(ValueError, match="base_px"):
        LeafFrame(base_px=(math.nan, 0.0), axis_px=(1.0, 0.0), px_per_cm=1.0)


# ---------------------------------------------------------------------------------------------
# the small classes


def test_scale_info() -> None:
    s = ScaleInfo.from_dpi(300.0, "JFIF tag")
    assert s.px_per_cm == pytest.approx(118.110236, rel=1e-6)
    assert s.known and s.source == "dpi-tag"
    with pytest.raises(ValueError, match='source: must be one of "user", "grid"'):
        ScaleInfo(10.0, "ruler")  # not a source the digitizer has
    none = ScaleInfo(None, "none", "no reference in the scan")
    assert not none.known
    with pytest.raises(ValueError):
        ScaleInfo(None, "dpi")
    with pytest.raises(ValueError):
        ScaleInfo(10.0, "none")
    with pytest.raises(ValueError, match="px_per_cm"):
        ScaleInfo(-3.0, "user")


def test_source_scan() -> None:
    s = SourceScan("leaf.png", (4677, 3307), "0" * 64)
    assert s.size_px == (4677, 3307)
    with pytest.raises(ValueError, match="sha256"):
        SourceScan("leaf.png", (10, 10), "xyz")
    with pytest.raises(ValueError, match="size_px"):
        SourceScan(None, (0, 10))


def test_measurements_from_px() -> None:
    kwargs = {
        "blade_length_px": 1200.0,
        "blade_width_px": 600.0,
        "tissue_area_px": 500_000.0,
        "filled_area_px": 510_000.0,
        "perimeter_px": 3000.0,
        "petiole_length_px": 300.0,
    }
    cm = Measurements.from_px(**kwargs, px_per_cm=100.0)
    assert cm.unit == "cm"
    assert (cm.blade_length, cm.tissue_area, cm.petiole_length) == (12.0, 50.0, 3.0)
    px = Measurements.from_px(**kwargs, px_per_cm=None)
    assert px.unit == "px" and px.blade_length == 1200.0
    with pytest.raises(ValueError, match="filled_area"):
        Measurements(1, 1, 10, 5, 1, 0, "cm")
    with pytest.raises(ValueError, match="unit"):
        Measurements(1, 1, 1, 1, 1, 0, "mm")  # type: ignore[arg-type]


def test_petiole_validation() -> None:
    absent = Petiole.absent()
    assert not absent.present and absent.centreline_cm.shape == (0, 3)
    line = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.3, 0.0, 1.4]])
    ok = Petiole(True, 1.5, 0.1, 0.08, line)
    assert not ok.centreline_cm.flags.writeable
    with pytest.raises(ValueError, match="arc length"):
        Petiole(True, 2.0, 0.1, 0.08, line)
    with pytest.raises(ValueError, match="origin"):
        Petiole(True, 1.5, 0.1, 0.08, line + 1.0)
    with pytest.raises(ValueError):
        Petiole(False, 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="slices"):
        Petiole(True, 1.5, 0.1, 0.08, line, slices=2)


def test_lamina_mesh_validation() -> None:
    v = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    mesh = LaminaMesh(v, uv, np.array([[0, 1, 2]], np.int64))
    assert mesh.triangles.dtype == np.int32
    assert np.allclose(mesh.triangle_normals(), [[0.0, 1.0, 0.0]])
    assert mesh.area_cm2 == pytest.approx(0.5)
    with pytest.raises(ValueError, match="uv"):
        LaminaMesh(v, uv * 2.0, np.array([[0, 1, 2]]))
    with pytest.raises(ValueError, match="range"):
        LaminaMesh(v, uv, np.array([[0, 1, 3]]))
    with pytest.raises(ValueError, match="vertices_cm"):
        LaminaMesh(v[:, :2], uv, np.array([[0, 1, 2]]))


def test_nominal_scale() -> None:
    assert nominal_px_per_cm(1500.0) * NOMINAL_BLADE_LENGTH_CM == pytest.approx(1500.0)
    with pytest.raises(ValueError):
        nominal_px_per_cm(0.0)


# ---------------------------------------------------------------------------------------------
# putting the parts together (what the digitiser does)


def assembled(
    mask: NDArray[np.bool_],
    rgb: NDArray[np.uint8],
    scale: ScaleEstimate,
    *,
    factor: int = 1,
    origin_px: tuple[int, int] = (0, 0),
) -> LeafModel:
    """The product's assembly of the digitizer's stages run one after another on a mask.

    ``mask`` is in working pixels (``rgb`` reduced by ``factor``), its first pixel the
    working copy's ``origin_px``; ``rgb`` is the scan's box of it.
    """
    split = split_petiole(mask)
    outline = simplify_outline(leaf_outline(split.blade_mask).contour_px, split.blade_mask)
    vertices_px, triangles = triangulate_lamina(outline.polygon)
    leaf = split.blade_mask | split.petiole_mask
    parts = texture_parts(rgb, leaf, factor)
    return assemble_model(
        split=split,
        outline=outline,
        vertices_px=vertices_px,
        triangles=triangles,
        leaf=leaf_outline(leaf),
        texture=parts,
        texture_rgba=parts.rgba(),
        scale=scale,
        source=SourceScan(None, rgb.shape[:2]),
        factor=factor,
        origin_px=origin_px,
    )


def paint(mask: NDArray[np.bool_]) -> NDArray[np.uint8]:
    rgb = np.full((*mask.shape, 3), 245, np.uint8)
    rgb[mask] = (50, 110, 40)
    return rgb


def check_model(model: LeafModel, mask: NDArray[np.bool_]) -> None:
    mesh = model.mesh
    assert np.all(mesh.vertices_cm[:, 1] == 0.0)
    assert np.allclose(mesh.triangle_normals(), [0.0, 1.0, 0.0])  # front faces the viewer
    assert mesh.uv.min() >= 0.0 and mesh.uv.max() <= 1.0
    assert 500 <= mesh.vertices_cm.shape[0] <= 3000
    # The mesh covers the blade: its area is the blade mask's to the outline's 1 %.
    s = model.frame.px_per_cm
    blade_area_cm2 = (mask.sum() - 0.0) / s**2
    assert mesh.area_cm2 == pytest.approx(blade_area_cm2, rel=0.05)
    # The texture is opaque under (almost) every triangle's centre (the outline follows the
    # pixel edges, where alpha is one half, to the simplification's tolerance).
    h, w = model.texture_rgba.shape[:2]
    centres = mesh.uv[mesh.triangles].mean(axis=1)
    texel = np.minimum((centres * [w, h]).astype(int), [w - 1, h - 1])
    alpha = model.texture_rgba[texel[:, 1], texel[:, 0], 3]
    assert np.mean(alpha >= 128) > 0.97
    # The blade lies beyond the petiole (+Z), the petiole starts at the origin.
    if model.petiole.present:
        line = model.petiole.centreline_cm
        assert np.allclose(line[0], 0.0)
        assert np.allclose(line[-1], model.frame.to_leaf_cm([model.landmarks.junction_px])[0])
        assert np.median(mesh.vertices_cm[:, 2]) > line[-1, 2]
        v, _n, _t = petiole_tube(
            line,
            model.petiole.base_radius_cm,
            model.petiole.top_radius_cm,
            model.petiole.slices,
            model.petiole.stacks,
        )
        assert np.all(
            np.abs(v[:, 1]) <= max(model.petiole.base_radius_cm, model.petiole.top_radius_cm) + 1e-9
        )
    assert np.allclose(model.outline_cm[:, 1], 0.0)


def test_model_from_a_real_silhouette(scans_dir: Path) -> None:
    path = scans_dir / "petioleborder__Hedera_helix_mask.png"
    if not path.is_file():
        pytest.skip(f"{path.name} missing")
    mask = np.asarray(Image.open(path).convert("L")) > 127
    model = build_leaf(paint(mask), dpi=300.0)
    split_blade = split_petiole(mask).blade_mask
    check_model(model, split_blade)
    m = model.measurements
    assert m.unit == "cm"
    assert m.petiole_length == pytest.approx(model.petiole.length_cm, rel=1e-6)
    assert 5.0 < m.blade_length < 15.0
    assert m.filled_area >= m.tissue_area
    assert model.petiole.length_cm == pytest.approx(11.55, abs=0.3)


def test_model_without_scale_uses_a_nominal_size() -> None:
    mask = np.zeros((700, 500), np.uint8)
    cv2.ellipse(mask, (250, 280), (150, 220), 0, 0, 360, 1, -1)
    cv2.line(mask, (250, 500), (250, 680), 1, 9)
    leaf = mask.astype(bool)
    model = assembled(leaf, paint(leaf), ScaleEstimate(None, "unknown", "no reference"))
    assert model.measurements.unit == "px"
    assert not model.scale.known and model.scale.source == "none"
    # The finder's note, then the nominal scale the geometry uses.
    assert model.scale.note == f"no reference {ScaleInfo.unknown(model.frame.px_per_cm).note}"
    assert "px/cm" in model.scale.note
    assert model.measurements.blade_length == pytest.approx(440.0, abs=8.0)
    # The geometry is sized so that the blade is the nominal length.
    tip = model.frame.to_leaf_cm([model.landmarks.tip_px])[0]
    junction = model.frame.to_leaf_cm([model.landmarks.junction_px])[0]
    assert np.linalg.norm(tip - junction) == pytest.approx(NOMINAL_BLADE_LENGTH_CM)
    check_model(model, split_petiole(leaf).blade_mask)


def test_model_of_a_scan_without_scale_is_nominal_too() -> None:
    mask = np.zeros((700, 500), np.uint8)
    cv2.ellipse(mask, (250, 280), (150, 220), 0, 0, 360, 1, -1)
    cv2.line(mask, (250, 500), (250, 680), 1, 9)
    leaf = mask.astype(bool)
    model = build_leaf(paint(leaf))  # an array: no DPI tag, no graph paper
    assert model.measurements.unit == "px" and model.scale.source == "none"
    assert ScaleInfo.unknown(model.frame.px_per_cm).note in model.scale.note
    tip = model.frame.to_leaf_cm([model.landmarks.tip_px])[0]
    junction = model.frame.to_leaf_cm([model.landmarks.junction_px])[0]
    assert np.linalg.norm(tip - junction) == pytest.approx(NOMINAL_BLADE_LENGTH_CM)
    check_model(model, split_petiole(leaf).blade_mask)


def test_assembly_maps_the_working_box_into_the_scan() -> None:
    """The same parts at another origin, or on a copy reduced by 2, land where they should."""
    mask = np.zeros((350, 250), np.uint8)
    cv2.ellipse(mask, (125, 140), (75, 110), 0, 0, 360, 1, -1)
    cv2.line(mask, (125, 250), (125, 340), 1, 5)
    leaf = mask.astype(bool)
    rgb = paint(leaf)
    unknown = ScaleEstimate(None, "unknown", "")
    here = assembled(leaf, rgb, unknown)
    moved = assembled(leaf, rgb, unknown, origin_px=(40, 30))
    shift = np.array([40.0, 30.0])
    np.testing.assert_allclose(moved.landmarks.contour_px, here.landmarks.contour_px + shift)
    np.testing.assert_allclose(np.subtract(moved.frame.base_px, here.frame.base_px), (40, 30))
    assert moved.texture_origin_px == (
        here.texture_origin_px[0] + 40,
        here.texture_origin_px[1] + 30,
    )
    # In the leaf frame nothing moved, and the texture coordinates are the same.
    np.testing.assert_allclose(moved.mesh.vertices_cm, here.mesh.vertices_cm, atol=1e-9)
    np.testing.assert_allclose(moved.mesh.uv, here.mesh.uv, atol=1e-12)
    assert moved.measurements == here.measurements
    # A working copy at 1/2: the scan's pixels are twice the working ones, areas four times.
    big = np.repeat(np.repeat(rgb, 2, axis=0), 2, axis=1)
    half = assembled(leaf, big, unknown, factor=2)
    m, n = half.measurements, here.measurements
    assert m.unit == n.unit == "px"
    assert m.blade_length == pytest.approx(2 * n.blade_length)
    assert m.tissue_area == pytest.approx(4 * n.tissue_area)
    assert m.petiole_length == pytest.approx(2 * n.petiole_length)
    np.testing.assert_allclose(half.landmarks.contour_px, 2 * here.landmarks.contour_px + 0.5)
    assert half.frame.px_per_cm == pytest.approx(2 * here.frame.px_per_cm)
    blade = split_petiole(leaf).blade_mask
    check_model(here, blade)
    check_model(half, np.repeat(np.repeat(blade, 2, axis=0), 2, axis=1))


def test_model_consistency_checks() -> None:
    mask = np.zeros((400, 300), np.uint8)
    cv2.ellipse(mask, (150, 180), (90, 130), 0, 0, 360, 1, -1)
    leaf = mask.astype(bool)
    model = build_leaf(paint(leaf), px_per_cm=50.0)
    assert not model.petiole.present
    with pytest.raises(ValueError, match="cm exactly"):
        LeafModel(
            outline_cm=model.outline_cm,
            mesh=model.mesh,
            petiole=model.petiole,
            texture_rgba=model.texture_rgba,
            measurements=model.measurements,
            scale=ScaleInfo(None, "none"),
            source=model.source,
            landmarks=model.landmarks,
            frame=model.frame,
        )
    with pytest.raises(ValueError, match="texture_rgba"):
        LeafModel(
            outline_cm=model.outline_cm,
            mesh=model.mesh,
            petiole=model.petiole,
            texture_rgba=model.texture_rgba[:, :, :3],
            measurements=model.measurements,
            scale=model.scale,
            source=model.source,
            landmarks=model.landmarks,
            frame=model.frame,
        )
    assert not model.texture_rgba.flags.writeable
