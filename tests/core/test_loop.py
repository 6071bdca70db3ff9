"""Seamless loops: the frame after the last is the first, the statistics and the seam kept."""

from __future__ import annotations

import numpy as np
import pytest

from leafstudio.motion import MotionParams
from leafstudio.motion.deform_params import DeformParams, deform_weights
from leafstudio.motion.loop import (
    lag_correlation,
    loop_frame_times,
    loop_gaussian,
    loop_sample,
    sample_channel,
)
from leafstudio.motion.wind import WindParams, wind_pose, wind_response
from leafstudio.noise import NoiseChannel, hurst_variogram

GUSTY = WindParams(speed_m_s=4.0, gusts=True, gust_interval_s=3.0, response_s=0.8, gust_seed=4)
POSE_FIELDS = ("angle_x_rad", "angle_y_rad", "roll_rad", "shift_x_cm", "shift_y_cm", "transform")


@pytest.mark.parametrize("loop_s", [3.0, 12.5, 60.0])
def test_the_frame_after_the_last_is_the_first(loop_s: float) -> None:
    ends = np.array([0.0, loop_s, 2 * loop_s])
    channel = NoiseChannel(0.7, 4.0, 1.0, 5)
    n = loop_sample(channel, ends, loop_s)
    assert n[0] == n[1] == n[2]
    r = wind_response(GUSTY, ends, loop_s=loop_s)
    assert r.speed_m_s[0] == r.speed_m_s[1] and r.felt_m_s[0] == r.felt_m_s[1]
    pose = wind_pose(MotionParams(), GUSTY, ends, loop_s=loop_s)
    for name in POSE_FIELDS:
        value = getattr(pose, name)
        np.testing.assert_array_equal(value[0], value[1])
    weights = deform_weights(DeformParams(), ends, wind=GUSTY, loop_s=loop_s).stacked
    np.testing.assert_array_equal(weights[0], weights[1])
    # Any time reads modulo T (to rounding of t mod T).
    t = np.random.default_rng(0).uniform(0.0, loop_s, 50)
    np.testing.assert_allclose(
        loop_sample(channel, t + 3 * loop_s, loop_s), loop_sample(channel, t, loop_s), atol=1e-9
    )
    np.testing.assert_allclose(
        wind_response(GUSTY, t + loop_s, loop_s=loop_s).felt_m_s,
        wind_response(GUSTY, t, loop_s=loop_s).felt_m_s,
        atol=1e-9,
    )


def test_looped_gusts_are_the_clips_own_gusts_wrapped() -> None:
    loop_s = 30.0
    t = np.arange(0.0, loop_s, 0.05)
    looped = wind_response(GUSTY, t, loop_s=loop_s).speed_m_s
    endless = wind_response(GUSTY, t).speed_m_s
    # Unlagged envelopes last rise + fall = 4.5 s: after that, only the clip's gusts blow,
    # but the looped clip's start also carries its end's gusts; the middle agrees.
    middle = (t > 5.0) & (t < loop_s - 5.0)
    np.testing.assert_allclose(looped[middle], endless[middle], atol=1e-12)
    assert np.ptp(looped) > 1.0


def test_without_a_loop_channels_sample_as_themselves() -> None:
    channel = NoiseChannel(0.6, 2.0, 0.5, 8, "exact")
    t = np.linspace(0.0, 20.0, 333)
    np.testing.assert_array_equal(sample_channel(channel, t), channel.sample(t))


@pytest.mark.parametrize(("hurst", "method"), [(0.5, "exact"), (0.75, "exact"), (0.75, "rmd")])
def test_loops_keep_the_channels_hurst_exponent(hurst: float, method: str) -> None:
    # The variogram's lags (up to 0.3 s) stay well inside the period (5 s, MotionParams'
    # channel_x), where the channel is fBm-like.
    loop_s, rate = 20.0, 100.0
    t = np.arange(0.0, loop_s, 1.0 / rate)
    looped, endless = [], []
    for seed in range(24):
        channel = NoiseChannel(hurst, 5.0, 0.0, seed, method)  # type: ignore[arg-type]
        looped.append(hurst_variogram(loop_sample(channel, t, loop_s)))
        endless.append(hurst_variogram(channel.sample(t)))
    assert abs(np.mean(looped) - hurst) < 0.05
    assert abs(np.mean(looped) - np.mean(endless)) < 0.02


def _steps(values: np.ndarray) -> tuple[float, np.ndarray]:
    """(|step across the seam|, |steps inside the clip|) of a looped clip's frames."""
    inside = np.abs(np.diff(values, axis=0))
    seam = np.abs(values[0] - values[-1])
    return float(np.max(seam)), inside.max(axis=tuple(range(1, inside.ndim)))


def test_the_seam_step_is_an_ordinary_step() -> None:
    loop_s, fps = 12.0, 30.0
    t = loop_frame_times(loop_s, fps)
    tip = np.array([0.0, 0.0, 10.0, 1.0])
    above, ratios = 0, []
    for seed in range(40):
        motion = MotionParams().with_changes(
            channel_x=NoiseChannel(0.75, 5.0, 0.0, 100 + seed),
            channel_y=NoiseChannel(0.80, 6.0, 1.3, 200 + seed),
            channel_roll=NoiseChannel(0.70, 4.0, 2.1, 300 + seed),
        )
        wind = GUSTY.with_changes(gust_seed=seed)
        deform = DeformParams().with_changes(
            channel_flutter=NoiseChannel(0.55, 0.6, 0.3, 400 + seed)
        )
        points = (wind_pose(motion, wind, t, loop_s=loop_s).transform @ tip)[:, :3]
        weights = deform_weights(deform, t, wind=wind, loop_s=loop_s).stacked
        for values in (points, weights[:, [0, 2, 4]]):
            seam = float(np.linalg.norm(values[0] - values[-1]))
            inside = np.linalg.norm(np.diff(values, axis=0), axis=1)
            above += seam > np.percentile(inside, 99)
            ratios.append(seam / np.mean(inside))
    # 80 seams; each exceeds its clip's 99th percentile with probability 1 % if it is an
    # ordinary step (P(more than 4 of 80) = 0.2 %).
    assert above <= 4
    assert 0.7 < np.mean(ratios) < 1.4


def test_short_loops_keep_unit_variance() -> None:
    loop_s = 1.0  # half a period: the two blended stretches are correlated (rho about -0.19)
    rho = lag_correlation(NoiseChannel(0.8, 2.0), loop_s)
    assert rho < -0.1
    assert lag_correlation(NoiseChannel(0.8, 2.0), 4.0) == 0.0
    t = np.linspace(0.0, loop_s, 11)[:-1]
    values = np.array(
        [loop_gaussian(NoiseChannel(0.8, 2.0, 0.0, seed), t, loop_s) for seed in range(600)]
    )
    variance = values.var(axis=0)
    # Uncorrected, mid-clip would read 1 + rho = 0.81; the standard error here is 0.06.
    assert np.all(np.abs(variance - 1.0) < 0.3)
    assert abs(variance.mean() - 1.0) < 0.06
    assert variance[3:8].mean() > 0.9


def test_loop_frame_times_close_on_a_frame() -> None:
    t = loop_frame_times(2.0, 30.0)
    assert t.size == 60 and t[0] == 0.0 and t[-1] == pytest.approx(2.0 - 1 / 30)
    with pytest.raises(ValueError, match="whole number"):
        loop_frame_times(2.01, 30.0)
    with pytest.raises(ValueError, match="loop_s"):
        loop_sample(NoiseChannel(), [0.0], 0.0)
