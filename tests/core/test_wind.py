"""The wind model: exact eq. (9)-(13) in the reference wind, closed-form lagged gusts, lean."""

from __future__ import annotations

import math

import numpy as np
import pytest

from leafstudio.motion import MotionParams, leaf_pose
from leafstudio.motion.codec import MotionDictError
from leafstudio.motion.weather import WEATHER_PRESETS, apply_preset
from leafstudio.motion.wind import (
    REFERENCE_SPEED_M_S,
    WindParams,
    azimuth_in_leaf_frame,
    gust_arrivals,
    wind_from_dict,
    wind_pose,
    wind_response,
    wind_to_dict,
)
from leafstudio.noise import NoiseChannel

POSE_FIELDS = ("angle_x_rad", "angle_y_rad", "roll_rad", "shift_x_cm", "shift_y_cm", "transform")


def _random_motion(rng: np.random.Generator) -> MotionParams:
    def channel() -> NoiseChannel:
        return NoiseChannel(
            hurst=float(rng.uniform(0.2, 0.9)),
            period_s=float(rng.uniform(0.5, 8.0)),
            phase_s=float(rng.uniform(0.0, 5.0)),
            seed=int(rng.integers(0, 2**40)),
            method=str(rng.choice(["rmd", "exact", "spectral"])),  # type: ignore[arg-type]
        )

    return MotionParams(
        max_angle_x_rad=float(rng.uniform(0, 0.5)),
        max_angle_y_rad=float(rng.uniform(0, 0.5)),
        max_roll_rad=float(rng.uniform(0, 0.5)),
        max_shift_x_cm=float(rng.uniform(0, 2)),
        max_shift_y_cm=float(rng.uniform(0, 2)),
        helix_coupling=float(rng.uniform(-2, 2)),
        channel_x=channel(),
        channel_y=channel(),
        channel_roll=channel(),
    )


def test_reference_wind_without_gusts_is_exactly_the_papers_motion() -> None:
    rng = np.random.default_rng(2026)
    for _ in range(12):
        motion = _random_motion(rng)
        wind = WindParams(
            azimuth_rad=float(rng.uniform(-3, 3)),
            gusts=False,
            response_s=float(rng.uniform(0, 3)),
            lean_rad=float(rng.uniform(0, 1)),
            fluctuation_power=float(rng.uniform(0, 3)),
        )
        t = rng.uniform(0.0, 120.0, size=(7, 5))
        phases = rng.uniform(0.0, 30.0, size=(3, 3))
        for kwargs in ({}, {"leaf_phase_s": phases}):
            ours = wind_pose(motion, wind, t, **kwargs)  # type: ignore[arg-type]
            papers = leaf_pose(motion, t, **kwargs)
            for name in POSE_FIELDS:
                np.testing.assert_allclose(
                    getattr(ours, name), getattr(papers, name), rtol=0, atol=1e-12
                )


def _integrate(wind: WindParams, t_end: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The lag ODE tau y' + y = v(t) by RK4 on the unlagged wind (the reference answer)."""
    t = np.arange(0.0, t_end + dt / 2, dt)
    v = wind_response(wind, np.concatenate([t, t + dt / 2])).speed_m_s
    v_now, v_half = v[: t.size], v[t.size :]
    y = np.empty_like(t)
    y[0] = wind_response(wind, 0.0).felt_m_s
    tau = wind.response_s

    def f(yy: float, vv: float) -> float:
        return (vv - yy) / tau

    for i in range(t.size - 1):
        k1 = f(y[i], v_now[i])
        k2 = f(y[i] + dt / 2 * k1, v_half[i])
        k3 = f(y[i] + dt / 2 * k2, v_half[i])
        k4 = f(y[i] + dt * k3, v_now[i + 1])
        y[i + 1] = y[i] + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t, y


def test_lagged_gusts_solve_the_first_order_lag_exactly() -> None:
    wind = WindParams(gusts=True, gust_interval_s=3.0, response_s=0.7, gust_seed=5)
    t, reference = _integrate(wind, 40.0, 1e-3)
    felt = wind_response(wind, t).felt_m_s
    assert np.abs(felt - reference).max() < 1e-6
    assert np.ptp(felt) > 1.0  # gusts really blow


def test_samples_do_not_depend_on_how_times_are_asked() -> None:
    wind = WindParams(gusts=True, gust_interval_s=2.0, response_s=1.3, gust_seed=9)
    t = np.random.default_rng(1).uniform(0.0, 500.0, 400)
    together = wind_response(wind, t).felt_m_s
    one_by_one = np.array([float(wind_response(wind, ti).felt_m_s) for ti in t[:40]])
    shuffled = wind_response(wind, t[::-1]).felt_m_s[::-1]
    np.testing.assert_allclose(one_by_one, together[:40], rtol=0, atol=1e-12)
    np.testing.assert_allclose(shuffled, together, rtol=0, atol=1e-12)


def test_gusts_arrive_at_the_mean_interval_with_peaks_in_range() -> None:
    wind = WindParams(gusts=True, gust_interval_s=8.0, gust_min_m_s=1.0, gust_max_m_s=4.0)
    starts, peaks = gust_arrivals(wind, 0.0, 16000.0)
    expected = 16000.0 / 8.0
    assert abs(starts.size - expected) < 4 * math.sqrt(expected)
    assert np.all(np.diff(starts) >= 0)
    assert peaks.min() >= 1.0 and peaks.max() <= 4.0
    inside, _ = gust_arrivals(wind, 1000.0, 2000.0)
    np.testing.assert_array_equal(inside, starts[(starts >= 1000.0) & (starts < 2000.0)])


def test_a_heavy_leaf_lags_and_softens_a_gust() -> None:
    t = np.linspace(0.0, 400.0, 40001)
    peaks_at, heights = [], []
    for tau in (0.0, 0.5, 2.0):
        wind = WindParams(gusts=True, gust_interval_s=40.0, response_s=tau, gust_seed=3)
        r = wind_response(wind, t)
        first = gust_arrivals(wind, 0.0, 400.0)[0][0]
        window = (t >= first) & (t < first + 20.0)
        peaks_at.append(t[window][np.argmax(r.felt_m_s[window])] - first)
        heights.append(r.felt_m_s[window].max())
    assert peaks_at[0] < peaks_at[1] < peaks_at[2]
    assert heights[0] > heights[1] > heights[2]


@pytest.mark.parametrize("azimuth", [0.0, 0.9, math.pi / 2, 2.5, -1.2])
def test_the_leaf_leans_downwind(azimuth: float) -> None:
    motion = MotionParams()
    wind = WindParams(azimuth_rad=azimuth, speed_m_s=2 * REFERENCE_SPEED_M_S)
    t = np.arange(0.0, 120.0, 0.05)
    tip = np.array([0.0, 0.0, 10.0, 1.0])
    moved = (wind_pose(motion, wind, t).transform @ tip)[:, :3].mean(axis=0) - tip[:3]
    direction = moved[:2] / np.linalg.norm(moved[:2])
    cosine = direction @ np.array([math.cos(azimuth), math.sin(azimuth)])
    assert cosine > math.cos(math.radians(8.0))


def test_strength_scales_fluctuations_and_grows_the_lean() -> None:
    motion = MotionParams()
    t = np.arange(0.0, 60.0, 0.1)
    calm = leaf_pose(motion, t)
    leans = []
    for q in (0.5, 1.0, 2.0, 3.0):
        wind = WindParams(speed_m_s=q * REFERENCE_SPEED_M_S, fluctuation_power=1.0)
        pose = wind_pose(motion, wind, t)
        lean = float(wind_response(wind, 0.0).lean_x_rad)
        leans.append(lean)
        np.testing.assert_allclose(pose.angle_x_rad - lean, q * calm.angle_x_rad, atol=1e-12)
        np.testing.assert_allclose(pose.shift_y_cm, q * calm.shift_y_cm, atol=1e-12)
    assert leans[0] < 0.0 == leans[1] < leans[2] < leans[3] <= WindParams().lean_rad


def test_wind_round_trips_and_rejects_bad_data() -> None:
    wind = WindParams(azimuth_rad=1.0, gusts=True, gust_seed=77, response_s=0.0)
    assert wind_from_dict(wind_to_dict(wind)) == wind
    data = wind.as_dict()
    data["gust_rise_s"] = 0.0
    with pytest.raises(MotionDictError, match=r"wind\.gust_rise_s"):
        wind_from_dict(data)
    with pytest.raises(MotionDictError, match=r"wind\.extra"):
        wind_from_dict({**wind.as_dict(), "extra": 1})
    with pytest.raises(MotionDictError, match=r"wind\.gusts"):
        wind_from_dict({**wind.as_dict(), "gusts": 1})
    with pytest.raises(ValueError, match="gust_min_m_s"):
        WindParams(gust_min_m_s=5.0, gust_max_m_s=4.0)
    with pytest.raises(ValueError, match="speed_m_s"):
        WindParams(speed_m_s=float("nan"))


def test_presets_go_from_calm_to_storm() -> None:
    speeds = [p.wind.speed_m_s for p in WEATHER_PRESETS.values()]
    assert next(iter(WEATHER_PRESETS)) == "calm" and list(WEATHER_PRESETS)[-1] == "storm"
    assert speeds == sorted(speeds)
    breeze = WEATHER_PRESETS["breeze"]
    assert breeze.wind.speed_m_s == REFERENCE_SPEED_M_S and not breeze.wind.gusts
    for preset in WEATHER_PRESETS.values():
        deform = apply_preset(preset)
        assert deform.enabled and deform.bend_rad == preset.bend_rad


def test_a_wind_direction_projects_on_the_leafs_cross_plane() -> None:
    psi, fraction = azimuth_in_leaf_frame([0.0, 2.0, 2.0])
    assert psi == pytest.approx(math.pi / 2) and fraction == pytest.approx(math.sqrt(0.5))
    with pytest.raises(ValueError, match="direction"):
        azimuth_in_leaf_frame([0.0, 0.0, 0.0])
