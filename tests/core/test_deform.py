"""Blade deformation: near-isometric on real leaves, attached to the petiole, linear in modes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from leafstudio import build_leaf
from leafstudio.geometry.deform import (
    FIELD_NAMES,
    DeformParams,
    blade_frame,
    blade_mode_fields,
    deform_normals,
    deform_points,
    edge_strain,
    flipped_triangles,
    mode_fields,
    mode_normal_fields,
    petiole_mode_fields,
    petiole_skin_weights,
    pose_petiole_points,
    subdivide,
    vertices_per_wavelength,
)
from leafstudio.geometry.drawn import blade_as_drawn, petiole_as_drawn, vertex_normals
from leafstudio.geometry.mesh import triangle_areas
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel
from leafstudio.motion.codec import MotionDictError
from leafstudio.motion.deform_params import deform_from_dict, deform_to_dict, deform_weights
from leafstudio.motion.wind import WindParams
from leafstudio.paths import samples_dir

#: Varied real scans: long, wide and no petiole, cordate lobes, maple, ginkgo fan, small.
SCANS = (
    "leafarea__A1-01.jpeg",
    "dabasler__167_12453_A.jpeg",
    "plimanimages__leaf.jpg",
    "petioleborder__Hedera_helix_mask.png",
    "petioleborder__AcerCampestre_mask.png",
    "petioleborder__GinkgoBiloba_mask.png",
)
#: 60 s at 30 fps.
TIMES = np.arange(0.0, 60.0, 1.0 / 30.0)


@pytest.fixture(scope="module")
def models(scans_dir: Path) -> dict[str, LeafModel]:
    built = {name: build_leaf(scans_dir / name) for name in SCANS}
    built["sample"] = load_leaf(samples_dir() / "cornus_sample_leaf.json")
    return built


@pytest.fixture(scope="module")
def sample() -> LeafModel:
    return load_leaf(samples_dir() / "cornus_sample_leaf.json")


@pytest.mark.slow
def test_default_deformation_is_near_isometric_and_never_flips(
    models: dict[str, LeafModel],
) -> None:
    params = DeformParams()
    weights = deform_weights(params, TIMES).stacked
    assert np.abs(weights[:, 0]).max() > 0.6 * params.bend_rad  # the modes really move
    for name, model in models.items():
        _, fields = blade_mode_fields(model, params)
        vertices, _, _, triangles = blade_as_drawn(model)
        for chunk in np.array_split(np.arange(TIMES.size), 6):
            moved = deform_points(vertices, fields.positions, weights[chunk])
            strain = edge_strain(vertices, moved, triangles)
            assert strain.max() <= 0.03, (name, float(strain.max()))
            assert flipped_triangles(vertices, moved, triangles) == 0, name
        assert vertices_per_wavelength(vertices, triangles, params.flutter_wavelength_cm) >= 4


def test_switched_off_is_the_rigid_leaf_exactly(sample: LeafModel) -> None:
    _, fields = blade_mode_fields(sample)
    vertices, normals, _, _ = blade_as_drawn(sample)
    weights = deform_weights(DeformParams.rigid(), TIMES[:50], wind=WindParams(gusts=True))
    assert not np.any(weights.stacked)
    np.testing.assert_array_equal(deform_points(vertices, fields.positions, weights)[7], vertices)
    np.testing.assert_array_equal(deform_normals(normals, fields.normals, weights)[7], normals)


def test_the_base_stays_and_the_blade_stays_on_the_petiole(sample: LeafModel) -> None:
    frame, blade = blade_mode_fields(sample)
    petiole = petiole_mode_fields(sample, frame)
    tube, _, _, arc = petiole_as_drawn(sample.petiole)
    # Zero at the junction and along the tube, to its fixed base.
    assert not np.any(mode_fields(frame, frame.junction_cm[None, :], 5.0))
    assert not np.any(petiole.positions[:, arc < 1.0])
    # The taper (arc 1) carries the blade's own displacement: deformed, it stays as near the
    # deformed blade as at rest.
    weights = deform_weights(DeformParams(bend_rad=0.6, fold_rad=0.4), TIMES[::15]).stacked
    vertices, _, _, _ = blade_as_drawn(sample)
    taper = arc >= 1.0
    for w in weights:
        blade_now = deform_points(vertices, blade.positions, w)
        tube_now = deform_points(tube, petiole.positions, w)
        for i in np.flatnonzero(taper)[::5]:
            nearest = np.argmin(np.linalg.norm(vertices - tube[i], axis=1))
            rest_gap = np.linalg.norm(vertices[nearest] - tube[i])
            gap = np.linalg.norm(blade_now[nearest] - tube_now[i])
            assert abs(gap - rest_gap) < 1e-3
    # Under a pose the petiole's base stays put and its top follows the blade.
    angle = 0.3
    m = np.eye(4)
    m[:3, :3] = np.array(
        [
            [math.cos(angle), 0, math.sin(angle)],
            [0, 1, 0],
            [-math.sin(angle), 0, math.cos(angle)],
        ]
    )
    posed = pose_petiole_points(tube, arc, m)
    np.testing.assert_array_equal(posed[arc == 0.0], tube[arc == 0.0])
    np.testing.assert_allclose(posed[taper], tube[taper] @ m[:3, :3].T, atol=1e-12)
    np.testing.assert_array_equal(petiole_skin_weights([0.0, 0.5, 1.0]), [0.0, 0.5, 1.0])


def _strip(
    length: float = 10.0, half_width: float = 2.0, n: int = 81
) -> tuple[np.ndarray, np.ndarray]:
    """A flat blade along +Z from the origin: a grid of triangles (counter-clockwise from +Y)."""
    z = np.linspace(0.0, length, n)
    x = np.linspace(-half_width, half_width, 17)
    xx, zz = np.meshgrid(x, z)
    vertices = np.stack([xx.ravel(), np.zeros(xx.size), zz.ravel()], axis=1)
    i = np.arange(n - 1)[:, None] * 17 + np.arange(16)[None, :]
    a, b, c, d = i.ravel(), i.ravel() + 1, i.ravel() + 17, i.ravel() + 18
    triangles = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])
    assert np.all(
        np.cross(
            vertices[triangles[:, 1]] - vertices[triangles[:, 0]],
            vertices[triangles[:, 2]] - vertices[triangles[:, 0]],
        )[:, 1]
        > 0
    )
    return vertices, triangles.astype(np.int32)


def test_bend_and_fold_follow_the_exact_arcs_to_second_order() -> None:
    vertices, _ = _strip()
    frame = blade_frame(vertices, [0.0, 0.0, 0.0], [0.0, 0.0, 10.0])
    fields = mode_fields(frame, vertices, 5.0)
    theta = 0.4
    midrib = np.flatnonzero(vertices[:, 0] == 0.0)
    bent = deform_points(vertices, fields, [theta, theta**2, 0, 0, 0, 0])[midrib]
    s = vertices[midrib, 2]
    exact = np.stack(
        [
            np.zeros_like(s),
            10 / theta * (1 - np.cos(theta * s / 10)),
            10 / theta * np.sin(theta * s / 10),
        ],
        axis=1,
    )
    assert np.abs(bent - exact).max() < 10 * theta**3 / 24 + 1e-9  # third-order remainder
    assert bent[-1, 1] > 0.0  # + curls the tip towards +Y
    arc = np.linalg.norm(np.diff(bent, axis=0), axis=1).sum()
    assert arc == pytest.approx(10.0, rel=theta**4 / 8)
    alpha = 0.3
    edge = np.flatnonzero(vertices[:, 2] == 10.0)
    folded = deform_points(vertices, fields, [0, 0, alpha, alpha**2, 0, 0])[edge]
    w = vertices[edge, 0]
    phi = alpha * w / 2.0  # the cylinder's local angle: the edge (|w| = W = 2) slopes by alpha
    cylinder = np.stack([2.0 / alpha * np.sin(phi), 2.0 / alpha * (1 - np.cos(phi))], axis=1)
    assert np.abs(folded[:, :2] - cylinder).max() < 2.0 * alpha**3 / 24 + 1e-9
    np.testing.assert_allclose(folded[:, 1], folded[::-1, 1], atol=1e-12)  # both halves alike


def test_flutter_is_zero_on_the_midrib_and_grows_to_the_edge() -> None:
    vertices, _ = _strip()
    frame = blade_frame(vertices, [0.0, 0.0, 0.0], [0.0, 0.0, 10.0])
    fields = mode_fields(frame, vertices, 5.0)
    assert not np.any(fields[4:, vertices[:, 0] == 0.0])
    far = vertices[:, 2] == 8.0
    amplitude = np.hypot(fields[4, far, 1], fields[5, far, 1])
    x = np.abs(vertices[far, 0])
    assert np.all(np.diff(amplitude[np.argsort(x)]) >= -1e-12)
    assert amplitude.max() == pytest.approx(1.0)
    # A travelling ripple: crests 5 cm apart.
    row = np.flatnonzero((vertices[:, 0] == 2.0) & (vertices[:, 2] >= 2.5))
    y = fields[4, row, 1]
    crossings = np.flatnonzero(np.diff(np.sign(y)) != 0)
    assert np.diff(vertices[row[crossings], 2]).mean() == pytest.approx(2.5, abs=0.2)


def test_normals_follow_the_deformation(sample: LeafModel) -> None:
    model = sample
    _, fields = blade_mode_fields(model)
    vertices, normals, _, triangles = blade_as_drawn(model)
    weights = deform_weights(DeformParams(), TIMES[::40]).stacked
    moved = deform_points(vertices, fields.positions, weights)
    ours = deform_normals(normals, fields.normals, weights)
    inner = np.arange(len(model.mesh.vertices_cm))  # the skirt's normals are one-sided
    for k in range(len(weights)):
        mesh = vertex_normals(moved[k], triangles)
        angle = np.degrees(np.arccos(np.clip(np.sum(ours[k] * mesh, axis=1), -1, 1)))[inner]
        assert np.median(angle) < 0.3 and np.percentile(angle, 99) < 3.0
    # Lighting changes: at the tip the normal tilts by about the bend angle.
    theta = 0.25
    tilted = deform_normals(normals, fields.normals, [theta, theta**2, 0, 0, 0, 0])
    tip = np.argmax(vertices @ blade_mode_fields(model)[0].axis)
    assert math.acos(tilted[tip, 1]) == pytest.approx(theta, rel=0.1)


def test_normal_fields_match_the_exact_normal() -> None:
    vertices, _ = _strip()
    frame = blade_frame(vertices, [0.0, 0.0, 0.0], [0.0, 0.0, 10.0])
    n0 = np.tile([0.0, 1.0, 0.0], (len(vertices), 1))
    fields = mode_normal_fields(frame, vertices, n0, 5.0)
    theta = 0.3
    normal = deform_normals(n0, fields, [theta, theta**2, 0, 0, 0, 0])
    phi = theta * np.maximum(vertices[:, 2], 0.0) / 10.0  # the arc's local angle
    exact = np.stack([np.zeros_like(phi), np.cos(phi), -np.sin(phi)], axis=1)
    assert np.degrees(np.arccos(np.clip(np.sum(normal * exact, axis=1), -1, 1))).max() < 0.5


def test_subdivision_keeps_the_blade_and_its_texture(sample: LeafModel) -> None:
    mesh = sample.mesh  # the skirt's uv is clamped to the texture, so not affine
    vertices, uv, triangles = mesh.vertices_cm, mesh.uv, mesh.triangles
    v2, uv2, t2 = subdivide(vertices, uv, triangles)
    edges = np.unique(
        np.sort(
            np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]),
            axis=1,
        ),
        axis=0,
    )
    assert len(v2) == len(vertices) + len(edges) and len(t2) == 4 * len(triangles)
    area = triangle_areas(vertices[:, [2, 0]], triangles)
    area2 = triangle_areas(v2[:, [2, 0]], t2)
    assert np.all(area2 > 0) and area2.sum() == pytest.approx(area.sum(), rel=1e-12)
    # uv is affine in (x, z): a least-squares affine fit reproduces the new vertices'.
    design = np.column_stack([vertices[:, 0], vertices[:, 2], np.ones(len(vertices))])
    coef, *_ = np.linalg.lstsq(design, uv, rcond=None)
    residual = np.abs(design @ coef - uv).max()
    assert residual < 1e-4  # the stored uv is float32-rounded
    new = np.column_stack([v2[:, 0], v2[:, 2], np.ones(len(v2))])[len(vertices) :]
    assert np.abs(new @ coef - uv2[len(vertices) :]).max() < 2 * residual + 1e-9
    assert vertices_per_wavelength(v2, t2, 5.0) == pytest.approx(
        2 * vertices_per_wavelength(vertices, triangles, 5.0)
    )


def test_wind_scales_the_modes_and_is_neutral_at_the_reference() -> None:
    params = DeformParams()
    calm = deform_weights(params, TIMES[:300]).stacked
    reference = deform_weights(params, TIMES[:300], wind=WindParams()).stacked
    np.testing.assert_allclose(reference, calm, rtol=0, atol=1e-15)
    strong = deform_weights(params, TIMES[:300], wind=WindParams(speed_m_s=12.0)).stacked
    ratio = np.abs(strong[:, 0]).sum() / np.abs(calm[:, 0]).sum()
    assert 1.0 < ratio <= 2.0  # grows with the wind, at most doubled
    assert FIELD_NAMES == ("bend", "bend2", "fold", "fold2", "flutter_sin", "flutter_cos")


def test_deform_params_round_trip_and_reject_bad_values() -> None:
    params = DeformParams(bend_rad=0.3, enabled=False)
    assert deform_from_dict(deform_to_dict(params)) == params
    assert params.as_dict()["bend"]["seed"] == 11
    data = deform_to_dict(params)
    data["flutter"] = {**data["flutter"], "hurst": 1.5}
    with pytest.raises(MotionDictError, match=r"deform\.flutter\.hurst"):
        deform_from_dict(data)
    with pytest.raises(MotionDictError, match=r"deform\.fold_rad"):
        deform_from_dict({**deform_to_dict(params), "fold_rad": -1.0})
    with pytest.raises(MotionDictError, match=r"deform\.spin"):
        deform_from_dict({**deform_to_dict(params), "spin": 0.0})
    with pytest.raises(ValueError, match="flutter_cm"):
        DeformParams(flutter_cm=float("inf"))
    with pytest.raises(ValueError, match="enabled"):
        DeformParams(enabled=1)  # type: ignore[arg-type]
