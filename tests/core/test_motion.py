"""Leaf motion: eq. (9)-(13), the rigid transform, many leaves, validation."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from leafstudio.motion import MotionParams, leaf_pose, pose_transform, scatter_leaf_phases
from leafstudio.noise import NoiseChannel

T = np.arange(0.0, 120.0, 1 / 30)


def test_default_is_a_gentle_breeze() -> None:
    params = MotionParams()
    pose = leaf_pose(params, T)
    assert 0 < np.abs(pose.angle_x_rad).max() <= math.radians(15)
    assert 0 < np.abs(pose.angle_y_rad).max() <= math.radians(15)
    assert np.abs(pose.shift_x_cm).max() <= 0.5 and np.abs(pose.shift_y_cm).max() <= 0.5
    # the three channels differ in H, period and phase (paper section 3 (2))
    channels = (params.channel_x, params.channel_y, params.channel_roll)
    assert len({c.hurst for c in channels}) == 3
    assert len({c.period_s for c in channels}) == 3


amplitudes = st.floats(0.0, 1.5)
shifts = st.floats(0.0, 50.0)


@settings(max_examples=25, deadline=None)
@given(wx=amplitudes, wy=amplitudes, wr=amplitudes, dx=shifts, dy=shifts, seed=st.integers(0, 99))
def test_w_and_d_are_hard_limits(
    wx: float, wy: float, wr: float, dx: float, dy: float, seed: int
) -> None:
    params = MotionParams(
        max_angle_x_rad=wx,
        max_angle_y_rad=wy,
        max_roll_rad=wr,
        max_shift_x_cm=dx,
        max_shift_y_cm=dy,
        helix_coupling=0.0,
        channel_x=NoiseChannel(0.3, 1.0, 0.0, seed),
        channel_y=NoiseChannel(0.5, 1.5, 0.0, seed + 1),
        channel_roll=NoiseChannel(0.4, 1.2, 0.0, seed + 2),
    )
    pose = leaf_pose(params, T)
    assert np.all(np.abs(pose.angle_x_rad) <= wx)
    assert np.all(np.abs(pose.angle_y_rad) <= wy)
    assert np.all(np.abs(pose.roll_rad) <= wr)
    assert np.all(np.abs(pose.shift_x_cm) <= dx)
    assert np.all(np.abs(pose.shift_y_cm) <= dy)


def test_equations_9_to_13_hold() -> None:
    params = MotionParams()
    pose = leaf_pose(params, T)
    nx = params.channel_x.sample(T)
    ny = params.channel_y.sample(T)
    nr = params.channel_roll.sample(T)
    np.testing.assert_array_equal(pose.noise_x, nx)
    np.testing.assert_array_equal(pose.angle_x_rad, params.max_angle_x_rad * nx)
    np.testing.assert_array_equal(pose.angle_y_rad, params.max_angle_y_rad * ny)
    np.testing.assert_array_equal(pose.shift_x_cm, params.max_shift_x_cm * nx)
    np.testing.assert_array_equal(pose.shift_y_cm, params.max_shift_y_cm * ny)
    np.testing.assert_allclose(
        pose.roll_rad,
        params.max_roll_rad * nr + params.helix_coupling * pose.angle_x_rad,
        rtol=0,
        atol=1e-15,
    )


def test_helix_coupling_changes_roll_by_a_times_x_and_nothing_else() -> None:
    free = MotionParams(helix_coupling=0.0)
    coupled = free.with_changes(helix_coupling=0.8)
    a, b = leaf_pose(free, T), leaf_pose(coupled, T)
    np.testing.assert_allclose(b.roll_rad - a.roll_rad, 0.8 * a.angle_x_rad, rtol=0, atol=1e-15)
    assert np.abs(b.roll_rad - a.roll_rad).max() > 0.01  # the coupling really acts
    for name in ("angle_x_rad", "angle_y_rad", "shift_x_cm", "shift_y_cm", "noise_roll"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_transform_is_a_rotation_that_keeps_the_petiole_base_fixed() -> None:
    pose = leaf_pose(MotionParams(max_shift_x_cm=0.0, max_shift_y_cm=0.0), T)
    rotation = pose.transform[:, :3, :3]
    identity = np.broadcast_to(np.eye(3), rotation.shape)
    np.testing.assert_allclose(rotation @ np.swapaxes(rotation, 1, 2), identity, atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-14)
    origin = pose.transform @ np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(origin, np.tile([0.0, 0.0, 0.0, 1.0], (T.size, 1)))
    np.testing.assert_array_equal(pose.transform[:, 3], np.tile([0, 0, 0, 1.0], (T.size, 1)))


def test_shifts_move_the_base_by_sx_sy() -> None:
    pose = leaf_pose(MotionParams(max_shift_x_cm=1.0, max_shift_y_cm=2.0), T)
    base = (pose.transform @ np.array([0.0, 0.0, 0.0, 1.0]))[:, :3]
    np.testing.assert_array_equal(base[:, 0], pose.shift_x_cm)
    np.testing.assert_array_equal(base[:, 1], pose.shift_y_cm)
    np.testing.assert_array_equal(base[:, 2], 0.0)


def test_rotation_axes_as_notes_md_reads_them() -> None:
    z = np.array([0.0, 0.0, 1.0, 0.0])  # along the petiole
    angle = 0.3
    swing = pose_transform(angle, 0.0, 0.0, 0.0, 0.0)  # about Y: the petiole swings toward +X
    np.testing.assert_allclose(swing @ z, [math.sin(angle), 0.0, math.cos(angle), 0.0])
    flap = pose_transform(0.0, angle, 0.0, 0.0, 0.0)  # about X (right-handed): toward -Y
    np.testing.assert_allclose(flap @ z, [0.0, -math.sin(angle), math.cos(angle), 0.0])
    roll = pose_transform(0.0, 0.0, angle, 0.0, 0.0)  # about Z: the petiole axis stays put
    np.testing.assert_allclose(roll @ z, z)
    x = np.array([1.0, 0.0, 0.0, 0.0])  # across the blade: the roll turns it toward +Y
    np.testing.assert_allclose(roll @ x, [math.cos(angle), math.sin(angle), 0.0, 0.0])
    # Composition order: roll about the leaf's own petiole first, then flap, then swing.
    a, b, c = 0.2, -0.4, 0.7
    m = pose_transform(a, b, c, 0.0, 0.0)[:3, :3]
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    rx = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    rz = np.array([[math.cos(c), -math.sin(c), 0], [math.sin(c), math.cos(c), 0], [0, 0, 1]])
    np.testing.assert_allclose(m, ry @ rx @ rz, atol=1e-15)


def test_larger_hurst_gives_gentler_motion() -> None:
    # Paper section 3 (1): mean |change of angle| per frame falls as H grows.
    steps = []
    for hurst in (0.2, 0.4, 0.6, 0.8):
        per_seed = []
        for seed in range(10):
            channel = NoiseChannel(hurst, 3.0, 0.0, seed)
            params = MotionParams(channel_x=channel, channel_y=channel, channel_roll=channel)
            x = leaf_pose(params, np.arange(0.0, 60.0, 1 / 60)).angle_x_rad
            per_seed.append(np.mean(np.abs(np.diff(x))))
        steps.append(np.mean(per_seed))
    assert all(a > b for a, b in itertools.pairwise(steps)), steps


def test_many_leaves_match_one_leaf_at_shifted_times() -> None:
    params = MotionParams()
    phases = scatter_leaf_phases(500, seed=4, spread_s=40.0)
    t = np.array([0.0, 1 / 60, 2.5, 10.0])
    many = leaf_pose(params, t, leaf_phase_s=phases)
    assert many.angle_x_rad.shape == (500, 4) and many.transform.shape == (500, 4, 4, 4)
    for leaf in (0, 123, 499):
        nx = params.channel_x.sample(t + phases[leaf, 0])
        nr = params.channel_roll.sample(t + phases[leaf, 2])
        np.testing.assert_array_equal(many.angle_x_rad[leaf], params.max_angle_x_rad * nx)
        np.testing.assert_array_equal(many.noise_roll[leaf], nr)
    # one offset for all channels
    shared = leaf_pose(params, 3.0, leaf_phase_s=phases[:, 0])
    assert shared.angle_y_rad.shape == (500,)
    np.testing.assert_array_equal(shared.noise_y, params.channel_y.sample(3.0 + phases[:, 0]))
    # leaves far apart in phase move independently
    corr = np.corrcoef(many.noise_x[:, 2], many.noise_x[:, 3])[0, 1]
    assert abs(corr) < 0.3


def test_bad_leaf_phases_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"^leaf_phase_s"):
        leaf_pose(MotionParams(), 0.0, leaf_phase_s=np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"^leaf_phase_s"):
        leaf_pose(MotionParams(), 0.0, leaf_phase_s=[-1.0, 0.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("max_angle_x_rad", float("nan")),
        ("max_angle_x_rad", -0.1),
        ("max_angle_y_rad", 2.0),
        ("max_roll_rad", float("inf")),
        ("max_shift_x_cm", -1.0),
        ("max_shift_y_cm", 1e4),
        ("helix_coupling", float("nan")),
        ("helix_coupling", 9.0),
        ("channel_x", 0.5),
        ("channel_roll", None),
        ("max_angle_x_rad", "0.1"),
        ("deform", None),
        ("wind", {"speed_m_s": 3.0}),
    ],
)
def test_construction_validates_every_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"^{field}"):
        MotionParams(**{field: value})  # type: ignore[arg-type]


def test_channel_errors_name_their_field() -> None:
    with pytest.raises(ValueError, match=r"^hurst"):
        MotionParams(channel_y=NoiseChannel(hurst=1.5))


def test_as_dict_holds_every_field() -> None:
    d = MotionParams().as_dict()
    assert set(d) == {
        "max_angle_x_rad",
        "max_angle_y_rad",
        "max_roll_rad",
        "max_shift_x_cm",
        "max_shift_y_cm",
        "helix_coupling",
        "channel_x",
        "channel_y",
        "channel_roll",
        "deform",
        "wind",
    }
    assert set(d["channel_x"]) == {"hurst", "period_s", "phase_s", "seed", "method"}
