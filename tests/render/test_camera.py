"""The orbit camera: matrices, interaction and framing (pure numpy; shared with the GUI)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leafstudio.io import load_leaf
from leafstudio.model import LeafModel
from leafstudio.paths import samples_dir
from leafstudio.render.camera import OrbitCamera, bounding_sphere, motion_envelope_cm, perspective


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return load_leaf(samples_dir() / "cornus_sample_leaf.json")


@pytest.mark.parametrize("pitch", [-90.0, -45.0, 0.0, 30.0, 89.0, 90.0])
@pytest.mark.parametrize("yaw", [-170.0, -90.0, 0.0, 45.0])
def test_view_matrix_is_a_rigid_look_at_the_target(yaw: float, pitch: float) -> None:
    cam = OrbitCamera(
        yaw_deg=yaw, pitch_deg=pitch, distance_cm=20.0, target_cm=np.array([1.0, 2.0, 3.0])
    )
    v = cam.view_matrix().astype(np.float64)
    assert v.dtype == np.float64 and cam.view_matrix().dtype == np.float32
    np.testing.assert_allclose(v[:3, :3] @ v[:3, :3].T, np.eye(3), atol=1e-6)
    assert np.linalg.det(v[:3, :3]) == pytest.approx(1.0, abs=1e-6)
    target_eye = v @ np.array([1.0, 2.0, 3.0, 1.0])
    np.testing.assert_allclose(target_eye[:3], [0.0, 0.0, -20.0], atol=1e-4)  # straight ahead
    np.testing.assert_allclose(cam.eye_cm, [1, 2, 3] + 20.0 * cam.direction(), atol=1e-9)


def test_yaw_minus_90_puts_the_tip_to_the_right_and_pitch_90_looks_down() -> None:
    cam = OrbitCamera(yaw_deg=-90.0, pitch_deg=0.0, target_cm=np.zeros(3), distance_cm=10.0)
    x = cam.project([[0.0, 0.0, 1.0]], (200, 100))[0, 0]
    assert x > 100.0  # +Z (towards the tip) to the right
    top = OrbitCamera(yaw_deg=-90.0, pitch_deg=90.0, target_cm=np.zeros(3), distance_cm=10.0)
    np.testing.assert_allclose(top.direction(), [0.0, 1.0, 0.0], atol=1e-12)
    _, y_down, _ = top.project([[1.0, 0.0, 0.0]], (200, 100))[0]
    assert y_down < 50.0  # +X up on screen seen from above


def test_perspective_maps_near_and_far_to_the_depth_range() -> None:
    p = perspective(60.0, 2.0, 0.5, 50.0).astype(np.float64)
    for z, ndc in ((-0.5, -1.0), (-50.0, 1.0)):
        clip = p @ [0.0, 0.0, z, 1.0]
        assert clip[2] / clip[3] == pytest.approx(ndc)
    with pytest.raises(ValueError):
        perspective(60.0, 1.0, 1.0, 0.5)


def test_orbit_zoom_pan_and_reset(model: LeafModel) -> None:
    cam = OrbitCamera().frame_model(model)
    home = (cam.yaw_deg, cam.pitch_deg, cam.distance_cm, cam.target_cm.copy())
    cam.orbit(30.0, 100.0)
    assert cam.pitch_deg == 90.0  # clamped
    assert cam.yaw_deg == pytest.approx(home[0] + 30.0)
    cam.zoom(2.0)
    assert cam.distance_cm == pytest.approx(home[2] / 2.0)
    cam.zoom(1e-9)  # clamped far out, never infinite
    assert math.isfinite(cam.distance_cm)
    with pytest.raises(ValueError):
        cam.zoom(0.0)
    cam.reset()
    before = cam.project([cam.target_cm], (400, 200))[0]
    cam.pan(0.25, 0.1)  # drag a quarter of the viewport height right, a tenth up...
    after = cam.project([home[3]], (400, 200))[0]
    assert after[0] == pytest.approx(before[0] + 0.25 * 200, abs=0.5)  # ...the scene follows
    assert after[1] == pytest.approx(before[1] - 0.1 * 200, abs=0.5)
    cam.reset()
    assert (cam.yaw_deg, cam.pitch_deg, cam.distance_cm) == home[:3]
    np.testing.assert_array_equal(cam.target_cm, home[3])


def test_bounding_sphere_holds_every_point() -> None:
    rng = np.random.default_rng(7)
    points = rng.normal(size=(500, 3)) * [3.0, 1.0, 0.5]
    centre, radius = bounding_sphere(points)
    assert np.linalg.norm(points - centre, axis=1).max() <= radius + 1e-9
    # Ritter's sphere is within a few tens of percent of the optimum (>= half the diameter).
    diameter = max(np.linalg.norm(points - p, axis=1).max() for p in points)
    assert radius <= 0.65 * diameter


def test_motion_envelope_covers_the_extreme_poses(model: LeafModel) -> None:
    from leafstudio.motion import leaf_pose

    envelope = motion_envelope_cm(model)
    centre, radius = bounding_sphere(envelope)
    transforms = leaf_pose(model.motion, np.linspace(0.0, 60.0, 600)).transform
    pts = (
        np.einsum("kij,nj->kni", transforms[:, :3, :3], model.outline_cm)
        + transforms[:, None, :3, 3]
    )
    assert np.linalg.norm(pts.reshape(-1, 3) - centre, axis=1).max() <= radius * 1.001


@pytest.mark.parametrize("fit", ["view", "sphere"])
@pytest.mark.parametrize(
    ("yaw", "pitch", "aspect"), [(-70, 32, 16 / 9), (20, 55, 1.0), (0, -40, 0.6)]
)
def test_frame_model_keeps_the_whole_motion_in_view(
    model: LeafModel, fit: str, yaw: float, pitch: float, aspect: float
) -> None:
    cam = OrbitCamera(yaw_deg=yaw, pitch_deg=pitch).frame_model(model, aspect=aspect, fit=fit)  # type: ignore[arg-type]
    w, h = round(400 * aspect), 400
    xy = cam.project(motion_envelope_cm(model), (w, h))
    assert xy[:, 0].min() >= 0 and xy[:, 0].max() <= w
    assert xy[:, 1].min() >= 0 and xy[:, 1].max() <= h
    assert np.all(np.abs(xy[:, 2]) < 1.0)  # between the clip planes
    if fit == "view":  # and it fills the frame along one axis
        span = max((xy[:, 0].max() - xy[:, 0].min()) / w, (xy[:, 1].max() - xy[:, 1].min()) / h)
        assert span > 0.85


def test_frame_model_scales_with_the_leaf(model: LeafModel) -> None:
    import dataclasses

    big = dataclasses.replace(
        model,
        outline_cm=model.outline_cm * 10.0,
        mesh=dataclasses.replace(model.mesh, vertices_cm=model.mesh.vertices_cm * 10.0),
    )
    small_cam = OrbitCamera().frame_model(model)
    big_cam = OrbitCamera().frame_model(big)
    assert big_cam.distance_cm > 5.0 * small_cam.distance_cm


def _full_envelope(model: LeafModel, monkeypatch: pytest.MonkeyPatch) -> np.ndarray:
    from leafstudio.render import camera

    with monkeypatch.context() as patch:
        patch.setattr(camera, "_hull_points", lambda points: points)
        return camera.motion_envelope_cm(model)


def test_envelope_reduced_to_the_hull_keeps_every_extreme(
    model: LeafModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    full = _full_envelope(model, monkeypatch)
    reduced = motion_envelope_cm(model)
    assert len(reduced) < len(full) / 2
    directions = np.random.default_rng(4).normal(size=(200, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    # The support function (the furthest reach in every direction) is unchanged.
    np.testing.assert_allclose(
        (reduced @ directions.T).max(axis=0), (full @ directions.T).max(axis=0), atol=1e-9
    )


@pytest.mark.parametrize(("yaw", "pitch"), [(-70, 32), (0, -40)])
def test_framing_from_the_hull_keeps_every_envelope_point_in_view(
    model: LeafModel, monkeypatch: pytest.MonkeyPatch, yaw: float, pitch: float
) -> None:
    full = _full_envelope(model, monkeypatch)
    cam = OrbitCamera(yaw_deg=yaw, pitch_deg=pitch).frame_model(model, aspect=1.5)
    xy = cam.project(full, (600, 400))
    assert xy[:, 0].min() >= 0 and xy[:, 0].max() <= 600
    assert xy[:, 1].min() >= 0 and xy[:, 1].max() <= 400


@pytest.mark.parametrize(
    ("view_size", "export_size"),
    [((930, 560), (1920, 1080)), ((930, 560), (1080, 1080)), ((465, 560), (1280, 720))],
)
def test_an_export_of_another_shape_shows_everything_the_view_shows(
    model: LeafModel, view_size: tuple[int, int], export_size: tuple[int, int]
) -> None:
    view = OrbitCamera().frame_model(model, aspect=view_size[0] / view_size[1])
    view.orbit(20.0, -10.0)
    view.zoom(1.3)
    export = view.seen_at(view_size[0] / view_size[1], export_size[0] / export_size[1])
    # Points on the view's frame edges (and inside it), placed in the world at the target depth.
    right, up, _ = view.basis()
    half_h = math.tan(math.radians(view.fov_y_deg) / 2) * view.distance_cm
    half_w = half_h * view_size[0] / view_size[1]
    grid = [(sx, sy) for sx in (-1.0, -0.5, 0.0, 0.5, 1.0) for sy in (-1.0, 0.0, 1.0)]
    points = np.array([view.target_cm + sx * half_w * right + sy * half_h * up for sx, sy in grid])
    seen = view.project(points, view_size)
    assert seen[:, 0].min() == pytest.approx(0.0, abs=1.0)  # they span the view's frame
    assert seen[:, 0].max() == pytest.approx(view_size[0], abs=1.0)
    shot = export.project(points, export_size)
    w, h = export_size
    assert np.all((shot[:, 0] > -1.0) & (shot[:, 0] < w + 1.0))
    assert np.all((shot[:, 1] > -1.0) & (shot[:, 1] < h + 1.0))
    # The same view direction and centre: only the field of view may widen.
    np.testing.assert_allclose(export.eye_cm, view.eye_cm)
    assert export.fov_y_deg >= view.fov_y_deg
    # And no wider than needed: the view's frame spans the export's full height when the
    # export is wider than the view, its full width when it is narrower.
    touches_x = np.ptp(shot[:, 0]) == pytest.approx(w, rel=1e-3)
    touches_y = np.ptp(shot[:, 1]) == pytest.approx(h, rel=1e-3)
    export_is_wider = w / h > view_size[0] / view_size[1]
    assert (touches_x, touches_y) == (not export_is_wider, export_is_wider)
