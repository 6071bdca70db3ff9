"""One coherent wind for a plant: shared gusts that travel across it, plus each leaf's own."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import leafstudio.motion.coherent as coherent_module
from leafstudio.motion import (
    CoherentWind,
    MotionParams,
    WindParams,
    leaf_pose,
    plant_poses,
    wind_pose,
)
from leafstudio.motion.coherent import front_delays_s, own_channel, own_offsets_s
from leafstudio.motion.wind import wind_response
from leafstudio.noise import NoiseChannel
from leafstudio.noise.channel import SQUASH

T_S = np.arange(0.0, 30.0, 1 / 30)
GUSTY = WindParams(azimuth_rad=0.7, speed_m_s=4.0, gusts=True, gust_interval_s=3.0, gust_seed=5)
#: A fast channel (1 s period) so that a long record holds many independent stretches.
FAST = MotionParams(channel_x=NoiseChannel(hurst=0.75, period_s=1.0, seed=101))
#: 1200 s at 20 Hz: about 1200 independent one-period stretches per record.
LONG_T_S = np.arange(0.0, 1200.0, 0.05)
FIELDS = ("angle_x_rad", "angle_y_rad", "roll_rad", "shift_x_cm", "shift_y_cm", "transform")


def squashed_std() -> float:
    """The std of one channel's N = G / sqrt(K^2 + G^2), G ~ N(0, 1) (Gauss-Hermite, 80 nodes)."""
    z, w = np.polynomial.hermite_e.hermegauss(80)
    n = z / np.sqrt(SQUASH * SQUASH + z * z)
    return math.sqrt(float(np.sum(w * n * n) / np.sum(w)))


def test_a_leaf_at_the_origin_is_the_lone_leaf_exactly() -> None:
    """own_share 0 at the origin: eq. (9)-(13) as leaf_pose / wind_pose give them, to 1e-12."""
    origin = np.zeros((1, 3))
    calm = CoherentWind(own_share=0.0, lead_s=0.0)
    pose = plant_poses(MotionParams(), origin, np.array([3]), T_S, calm)
    lone = leaf_pose(MotionParams(), T_S)
    for name in (*FIELDS, "noise_x", "noise_y", "noise_roll"):
        np.testing.assert_allclose(
            getattr(pose, name)[:, 0], getattr(lone, name), rtol=0, atol=1e-12
        )
    gusty = MotionParams(wind=GUSTY)
    lead = CoherentWind(own_share=0.0, lead_s=2.5)
    pose = plant_poses(gusty, origin, np.array([3]), T_S, lead)
    lone = wind_pose(gusty, GUSTY, T_S + 2.5)
    assert np.ptp(pose.angle_x_rad) > 0.1  # the gusts do move it
    for name in FIELDS:
        np.testing.assert_allclose(
            getattr(pose, name)[:, 0], getattr(lone, name), rtol=0, atol=1e-12
        )


def test_shared_wind_at_one_place_moves_leaves_identically() -> None:
    attach = np.array([[5.0, -3.0, 20.0]] * 4)
    pose = plant_poses(
        MotionParams(wind=GUSTY), attach, np.array([1, 2, 3, 99]), T_S, CoherentWind(own_share=0.0)
    )
    for name in FIELDS:
        values = getattr(pose, name)
        for i in range(1, 4):
            np.testing.assert_array_equal(values[:, i], values[:, 0])


def test_a_leaf_downwind_is_the_upwind_leaf_delayed() -> None:
    """Leaf B d metres downwind is leaf A d / v seconds later: channels and gusts alike."""
    params = MotionParams(wind=GUSTY)
    coherent = CoherentWind(front_speed_m_s=2.0, own_share=0.0, lead_s=1.0)
    d_m = 1.5
    wind = np.array([math.cos(GUSTY.azimuth_rad), math.sin(GUSTY.azimuth_rad), 0.0])
    a = np.array([10.0, -4.0, 30.0])
    b = a + 100.0 * d_m * wind + np.array([0.0, 0.0, 17.0])  # height delays nothing
    both = plant_poses(params, np.stack([a, b]), np.array([0, 1]), T_S, coherent)
    delay_s = d_m / coherent.front_speed_m_s
    reached = delay_s <= T_S
    later = T_S[reached]
    a_delayed = plant_poses(params, a[None, :], np.array([0]), later - delay_s, coherent)
    for name in FIELDS:
        np.testing.assert_allclose(
            getattr(both, name)[reached, 1],
            getattr(a_delayed, name)[:, 0],
            rtol=0,
            atol=1e-12,
        )
    assert np.abs(both.angle_x_rad[:, 1] - both.angle_x_rad[:, 0]).max() > 1e-3  # not the same


def test_cross_wind_separation_gives_no_delay() -> None:
    psi = GUSTY.azimuth_rad
    across = np.array([-math.sin(psi), math.cos(psi), 0.0])
    attach = np.array(
        [[0.0, 0.0, 10.0], *(k * 80.0 * across + [0.0, 0.0, 10.0 + 9 * k] for k in (1, 2))]
    )
    np.testing.assert_allclose(front_delays_s(GUSTY, attach, CoherentWind()), 0.0, atol=1e-15)
    pose = plant_poses(
        MotionParams(wind=GUSTY), attach, np.arange(3), T_S, CoherentWind(own_share=0.0)
    )
    for i in (1, 2):
        np.testing.assert_allclose(pose.transform[:, i], pose.transform[:, 0], rtol=0, atol=1e-12)


def test_correlation_falls_with_along_wind_separation_as_the_channel_predicts() -> None:
    """corr(Nx_A, Nx_B) equals the channel's own autocorrelation at lag d / v.

    The prediction is measured on an independent realisation (another seed) at the same lags.
    Over ten seeds the difference of the two estimates had a standard deviation of at most
    0.011 at these lags (1200 s records): 0.05 is over four of them.
    """
    v = 3.0
    lags_s = np.array([0.05, 0.1, 0.15, 0.2])
    attach = np.zeros((lags_s.size + 1, 3))
    attach[1:, 0] = 100.0 * v * lags_s  # the wind blows along +X (azimuth 0)
    coherent = CoherentWind(front_speed_m_s=v, own_share=0.0, lead_s=1.0)
    noise = plant_poses(FAST, attach, np.arange(lags_s.size + 1), LONG_T_S, coherent).noise_x
    measured = np.array(
        [np.corrcoef(noise[:, 0], noise[:, i + 1])[0, 1] for i in range(lags_s.size)]
    )
    other = NoiseChannel(hurst=0.75, period_s=1.0, seed=901)
    here = other.sample(LONG_T_S + 1.0)
    predicted = np.array(
        [np.corrcoef(here, other.sample(LONG_T_S + 1.0 - lag))[0, 1] for lag in lags_s]
    )
    assert np.all(np.diff(predicted) < -0.1)  # the lags span the channel's decorrelation
    np.testing.assert_allclose(measured, predicted, rtol=0, atol=0.05)


@pytest.mark.parametrize("own_share", [0.0, 0.5, 1.0])
def test_each_leaf_has_one_channels_spread(own_share: float) -> None:
    """Mixing in the Gaussian core keeps each leaf's Nx distributed as one channel's.

    The std of a 1200 s record's Nx varied by 0.6 % between seeds: 3 % is five of that.
    """
    attach = np.array([[0.0, 0.0, 0.0], [40.0, 10.0, 30.0], [-30.0, 5.0, 60.0]])
    coherent = CoherentWind(own_share=own_share)
    noise = plant_poses(FAST, attach, np.array([4, 5, 6]), LONG_T_S, coherent).noise_x
    np.testing.assert_allclose(noise.std(axis=0), squashed_std(), rtol=0.03)
    assert np.abs(noise).max() < 1.0  # still bounded: W and D remain maxima


def test_own_noise_alone_leaves_leaves_nearly_uncorrelated() -> None:
    """own_share = 1: 12 leaves at one place, 66 pairs.

    A pair's correlation is the mean of the own twin's autocorrelation at two hashed offset
    differences (coherent module docstring): near 0 for most pairs, up to about 0.5 for the
    few whose offsets nearly meet once (both meeting is far rarer).
    """
    attach = np.zeros((12, 3))
    noise = plant_poses(
        FAST, attach, np.arange(100, 112), LONG_T_S, CoherentWind(own_share=1.0)
    ).noise_x
    pairs = np.abs(np.corrcoef(noise.T)[np.triu_indices(12, 1)])
    assert np.median(pairs) < 0.05
    assert np.quantile(pairs, 0.9) < 0.3
    assert pairs.max() < 0.8
    shared = plant_poses(
        FAST, attach[:2], np.arange(2), LONG_T_S[:2000], CoherentWind(own_share=0.0)
    )
    assert np.corrcoef(shared.noise_x.T)[0, 1] == pytest.approx(1.0, abs=1e-12)


def test_own_noise_follows_the_seed() -> None:
    attach = np.zeros((3, 3))
    coherent = CoherentWind(own_share=0.35)
    first = plant_poses(MotionParams(), attach, np.array([7, 7, 8]), T_S, coherent)
    again = plant_poses(MotionParams(), attach, np.array([8, 7, 7]), T_S, coherent)
    np.testing.assert_array_equal(first.angle_x_rad[:, 0], first.angle_x_rad[:, 1])
    np.testing.assert_array_equal(first.angle_x_rad[:, 0], again.angle_x_rad[:, 2])
    np.testing.assert_array_equal(first.angle_x_rad[:, 2], again.angle_x_rad[:, 0])
    assert np.abs(first.angle_x_rad[:, 2] - first.angle_x_rad[:, 0]).max() > 1e-3
    offsets = own_offsets_s(np.arange(1000), 0, 5.0)
    assert np.all(offsets[:, 1] - offsets[:, 0] >= 2 * 5.0)  # the two reads are independent


def test_frames_turn_the_lean_into_each_leafs_own_frame() -> None:
    params = MotionParams(wind=WindParams(azimuth_rad=0.4, speed_m_s=9.0))
    attach = np.zeros((2, 3))
    coherent = CoherentWind(own_share=0.0)
    alone = plant_poses(params, attach, np.array([0, 1]), T_S, coherent)
    identity = np.stack([np.eye(3)] * 2)
    framed = plant_poses(params, attach, np.array([0, 1]), T_S, coherent, frames=identity)
    np.testing.assert_allclose(framed.transform, alone.transform, rtol=0, atol=1e-15)
    # A leaf whose petiole (Z) points along the wind leans nowhere: pure eq. (9)-(13).
    along = np.array([math.cos(0.4), math.sin(0.4), 0.0])
    y_axis = np.array([0.0, 0.0, 1.0])
    streamed = np.stack([np.cross(y_axis, along), y_axis, along], axis=1)
    pose = plant_poses(params, attach[:1], np.array([0]), T_S, coherent, frames=streamed[None])
    scale = 3.0  # fluctuation_power 1, 9 m/s over the 3 m/s reference: a(q) = 3
    np.testing.assert_allclose(
        pose.angle_x_rad[:, 0], params.max_angle_x_rad * scale * pose.noise_x[:, 0], atol=1e-12
    )
    assert np.abs(alone.angle_x_rad - params.max_angle_x_rad * scale * alone.noise_x).min() > 0.1


def test_ten_thousand_leaves_in_one_call_have_the_right_shapes() -> None:
    rng = np.random.default_rng(0)
    attach = rng.uniform(-50.0, 50.0, size=(10_000, 3))
    pose = plant_poses(MotionParams(), attach, np.arange(10_000), [4.0])
    assert pose.angle_x_rad.shape == (1, 10_000) and pose.transform.shape == (1, 10_000, 4, 4)
    assert np.all(np.isfinite(pose.transform))
    assert np.unique(np.round(pose.angle_x_rad, 12)).size > 9_000  # leaves move differently


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"front_speed_m_s": 0.0}, "front_speed_m_s"),
        ({"front_speed_m_s": math.nan}, "front_speed_m_s"),
        ({"own_share": 1.5}, "own_share"),
        ({"own_share": -0.1}, "own_share"),
        ({"lead_s": -1.0}, "lead_s"),
    ],
)
def test_bad_coherent_wind_names_the_field(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        CoherentWind(**kwargs)


@pytest.mark.parametrize(
    ("attach", "seeds", "t_s", "field"),
    [
        (np.zeros((2, 2)), np.arange(2), T_S, "attach_cm"),
        (np.full((2, 3), np.nan), np.arange(2), T_S, "attach_cm"),
        (np.zeros((2, 3)), np.arange(3), T_S, "seeds"),
        (np.zeros((2, 3)), np.array([0.5, 1.0]), T_S, "seeds"),
        (np.zeros((2, 3)), np.array([-1, 1]), T_S, "seeds"),
        (np.zeros((2, 3)), np.arange(2), -T_S - 1, "t_s"),
        (np.zeros((2, 3)), np.arange(2), np.zeros((2, 2)), "t_s"),
        (np.array([[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]]), np.arange(2), T_S, "t_s"),
    ],
)
def test_bad_inputs_name_the_argument(
    attach: np.ndarray, seeds: np.ndarray, t_s: np.ndarray, field: str
) -> None:
    coherent = CoherentWind(lead_s=1.0)  # 50 m downwind needs 16.7 s of lead at 3 m/s
    with pytest.raises(ValueError, match=f"^{field}:"):
        plant_poses(MotionParams(), attach, seeds, t_s, coherent)


def _unsorted_own_gaussian(
    channel: NoiseChannel, index: int, t_s: np.ndarray, seeds: np.ndarray
) -> np.ndarray:
    """The own G as the module docstring writes it: both reads per leaf, in leaf order."""
    offsets = own_offsets_s(seeds, index, channel.period_s)
    reads = own_channel(channel, index).gaussian(t_s[:, None, None] + offsets[None, :, :])
    return reads.sum(axis=2) / math.sqrt(2.0)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_sorted_cached_own_reads_are_bitwise_the_plain_ones(index: int) -> None:
    """The kept, memory-ordered own-read plan changes no bit of any leaf's own G."""
    params = MotionParams()
    channel = (params.channel_x, params.channel_y, params.channel_roll)[index]
    seeds = np.random.default_rng(index).integers(0, 2**63, 2_000)
    t_s = np.array([0.0, 1.7, 33.3])
    coherent_module._OWN_PLANS.clear()
    fresh = coherent_module._own_gaussian(channel, index, t_s, seeds)  # plan made now
    kept = coherent_module._own_gaussian(channel, index, t_s, seeds)  # plan from the cache
    expected = _unsorted_own_gaussian(channel, index, t_s, seeds)
    assert fresh.view(np.uint64).tolist() == expected.view(np.uint64).tolist()
    assert kept.view(np.uint64).tolist() == expected.view(np.uint64).tolist()


def test_plant_poses_with_and_without_kept_plans_are_identical() -> None:
    """A pose from a kept plan equals one from a fresh plan, bit for bit; the cache is keyed by
    the seeds' values (a caller changing its array afterwards gets its new leaves)."""
    attach = np.random.default_rng(3).uniform(-40.0, 40.0, (500, 3))
    seeds = np.arange(500, dtype=np.int64) * 7919
    t_s = np.array([0.5, 2.0])
    coherent_module._OWN_PLANS.clear()
    first = plant_poses(MotionParams(wind=GUSTY), attach, seeds, t_s)
    again = plant_poses(MotionParams(wind=GUSTY), attach, seeds, t_s)
    coherent_module._OWN_PLANS.clear()
    fresh = plant_poses(MotionParams(wind=GUSTY), attach, seeds, t_s)
    for name in FIELDS:
        assert np.array_equal(getattr(first, name), getattr(again, name))
        assert np.array_equal(getattr(first, name), getattr(fresh, name))
    seeds[:250] += 1  # the caller reuses its array for other leaves
    changed = plant_poses(MotionParams(wind=GUSTY), attach, seeds, t_s)
    coherent_module._OWN_PLANS.clear()
    changed_fresh = plant_poses(MotionParams(wind=GUSTY), attach, seeds, t_s)
    assert np.array_equal(changed.noise_x, changed_fresh.noise_x)
    assert not np.array_equal(changed.noise_x[:, :250], first.noise_x[:, :250])
    assert len(coherent_module._OWN_PLANS) <= coherent_module._OWN_PLAN_PLANTS


def test_calm_wind_response_is_computed_once_and_broadcast() -> None:
    """Without gusts the pose is the one with every leaf's own wind response, exactly."""
    params = MotionParams(wind=WindParams(speed_m_s=5.5, fluctuation_power=1.7, lean_rad=0.4))
    attach = np.random.default_rng(4).uniform(-40.0, 40.0, (300, 3))
    t_s = np.array([0.0, 0.25])
    pose = plant_poses(params, attach, np.arange(300), t_s)
    tau = (t_s[:, None] + CoherentWind().lead_s) - front_delays_s(
        params.wind, attach, CoherentWind()
    )[None, :]
    a = wind_response(params.wind, tau).scale
    lean = wind_response(params.wind, tau).lean_x_rad
    assert np.array_equal(pose.angle_x_rad, params.max_angle_x_rad * pose.noise_x * a + lean)


# ---------------------------------------------------------------------------------------------
# loops


def _spread_plant(m: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M leaves spread 2 m along the wind (up- and downwind) and about; seeds; frames."""
    rng = np.random.default_rng(seed)
    attach = rng.uniform([-100.0, -30.0, 0.0], [100.0, 30.0, 60.0], (m, 3))
    seeds = rng.integers(0, 2**63, m)
    angles = rng.uniform(-math.pi, math.pi, m)
    c, s = np.cos(angles), np.sin(angles)
    frames = np.zeros((m, 3, 3))
    frames[:, 0, 0], frames[:, 0, 1], frames[:, 1, 0], frames[:, 1, 1] = c, -s, s, c
    frames[:, 2, 2] = 1.0
    return attach, seeds, frames


@pytest.mark.parametrize(("loop_s", "own_share"), [(4.0, 0.35), (12.5, 0.8), (3.0, 1.0)])
def test_a_looped_plant_repeats_after_one_loop(loop_s: float, own_share: float) -> None:
    """With loop_s every leaf's pose at t + T is its pose at t (gusts on, leaves downwind)."""
    attach, seeds, frames = _spread_plant(40, 11)
    params = MotionParams(wind=GUSTY)
    # No lead: the leaves downwind would be refused without a loop; a loop has no beginning.
    coherent = CoherentWind(own_share=own_share, lead_s=0.0)
    t = np.random.default_rng(2).uniform(0.0, loop_s, 25)
    pose = plant_poses(params, attach, seeds, t, coherent, frames=frames, loop_s=loop_s)
    for k in (1, 3):
        later = plant_poses(
            params, attach, seeds, t + k * loop_s, coherent, frames=frames, loop_s=loop_s
        )
        for name in (*FIELDS, "noise_x", "noise_y", "noise_roll"):
            np.testing.assert_allclose(
                getattr(later, name), getattr(pose, name), rtol=0, atol=1e-12, err_msg=name
            )
    assert np.ptp(pose.angle_x_rad, axis=0).min() > 1e-3  # every leaf moves
    # Leaves do not all move alike: the travelling wind and their own noise tell them apart.
    assert np.abs(pose.angle_x_rad - pose.angle_x_rad[:, :1]).max() > 0.05


def test_a_looped_leaf_at_the_origin_is_the_looped_lone_leaf() -> None:
    """own_share 0 at the origin with loop_s: wind_pose(..., t + lead_s, loop_s=T), to 1e-12."""
    loop_s = 6.0
    gusty = MotionParams(wind=GUSTY)
    lead = CoherentWind(own_share=0.0, lead_s=2.5)
    pose = plant_poses(gusty, np.zeros((1, 3)), np.array([3]), T_S, lead, loop_s=loop_s)
    lone = wind_pose(gusty, GUSTY, T_S + 2.5, loop_s=loop_s)
    for name in FIELDS:
        np.testing.assert_allclose(
            getattr(pose, name)[:, 0], getattr(lone, name), rtol=0, atol=1e-12
        )


def test_looped_own_reads_are_the_twin_looped_at_each_offset() -> None:
    """Each own read is loop_gaussian of the own twin shifted by the leaf's offset."""
    from leafstudio.motion.loop import loop_gaussian

    params = MotionParams()
    loop_s, index = 1.5, 1  # shorter than the period: rho(T) is divided out too
    channel = params.channel_y
    seeds = np.array([5, 77, 2**40])
    offsets = own_offsets_s(seeds, index, channel.period_s)
    t = np.linspace(0.0, 2 * loop_s, 13)
    twin = own_channel(channel, index)
    got = coherent_module._own_gaussian(channel, index, t, seeds, loop_s)
    for i in range(len(seeds)):
        reads = []
        for o in offsets[i]:
            shifted = dataclasses.replace(twin, phase_s=twin.phase_s + o)
            reads.append(loop_gaussian(shifted, t, loop_s))
        np.testing.assert_allclose(got[:, i], sum(reads) / math.sqrt(2.0), rtol=0, atol=1e-9)


def test_a_looped_own_noise_starts_where_the_endless_one_is_at_t_equal_loop() -> None:
    """Own noise alone: at t = 0 each leaf reads its endless own noise at t = T.

    So the loop keeps every leaf's own offsets (no folding of them into one clip): the
    leaves' own signals are as unrelated as the endless ones.
    """
    attach = np.random.default_rng(8).uniform(-50.0, 50.0, (300, 3))
    seeds = np.arange(300, dtype=np.int64) * 104729
    own = CoherentWind(own_share=1.0, lead_s=0.0)
    loop_s = 7.0
    looped = plant_poses(FAST, attach, seeds, [0.0], own, loop_s=loop_s)
    endless = plant_poses(FAST, attach, seeds, [loop_s], own)
    for name in ("noise_x", "noise_y", "noise_roll"):
        np.testing.assert_allclose(getattr(looped, name), getattr(endless, name), atol=1e-12)
    assert np.std(looped.noise_x) > 0.5 * squashed_std()  # the leaves differ from each other


# ---------------------------------------------------------------------------------------------
# reading many leaves at once: delays in whole milliseconds, own offsets on a grid


def test_delays_are_whole_milliseconds_and_own_offsets_lie_on_the_grid() -> None:
    rng = np.random.default_rng(11)
    attach = rng.uniform(-80.0, 80.0, (400, 3))
    delays = front_delays_s(GUSTY, attach, CoherentWind(front_speed_m_s=2.7))
    steps = delays / coherent_module.DELAY_STEP_S
    np.testing.assert_allclose(steps, np.rint(steps), rtol=0, atol=1e-9)
    exact = 0.01 * attach @ [math.cos(GUSTY.azimuth_rad), math.sin(GUSTY.azimuth_rad), 0.0] / 2.7
    assert np.abs(delays - exact).max() <= 0.5 * coherent_module.DELAY_STEP_S + 1e-12
    offsets = own_offsets_s(rng.integers(0, 2**63, 400), 1, 6.0)
    grid = offsets / (coherent_module.OWN_STEP_PERIODS * 6.0)
    np.testing.assert_allclose(grid, np.rint(grid), rtol=0, atol=1e-9)
    assert grid.min() >= 0 and grid.max() < coherent_module.OWN_SPREAD_PERIODS * 256


def test_many_leaves_read_on_grids_equal_a_few_leaves_read_one_by_one() -> None:
    """A big plant takes the dense grids (each delay and own step read once, then spread);
    three leaves at a time take the direct reads. Every leaf's pose is the same bits."""
    rng = np.random.default_rng(12)
    m = 3_000
    attach = rng.uniform([-20.0, -20.0, 0.0], [20.0, 20.0, 60.0], (m, 3))
    seeds = rng.integers(0, 2**63, m)
    t_s = np.array([0.0, 0.7, 4.25])
    params = MotionParams(wind=GUSTY)
    coherent = CoherentWind(own_share=0.5)
    assert coherent_module._dense_grid(coherent_module._own_steps(seeds, 0).reshape(-1))
    assert coherent_module._dense_grid(coherent_module._delay_steps(GUSTY, attach, coherent))
    whole = plant_poses(params, attach, seeds, t_s, coherent)
    for start in rng.choice(m - 3, 12, replace=False):
        part = slice(int(start), int(start) + 3)
        few = plant_poses(params, attach[part], seeds[part], t_s, coherent)
        assert coherent_module._dense_grid(coherent_module._own_steps(seeds[part], 0)) is None
        for name in FIELDS:
            assert np.array_equal(getattr(few, name), getattr(whole, name)[:, part]), name
