"""NoiseChannel: range, determinism, frame-rate independence, seams, no repeats, O(1) cost."""

from __future__ import annotations

import dataclasses
import hashlib
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest

from leafstudio.noise import METHODS, NoiseChannel

FPS = 60.0
SEAM_SEEDS = 100
SEAM_SECONDS = 120.0


def _frames(seconds: float, fps: float) -> np.ndarray:
    return np.arange(round(seconds * fps)) / fps


@pytest.mark.parametrize("method", METHODS)
def test_stays_inside_minus_one_one_for_an_hour(method: str) -> None:
    channel = NoiseChannel(hurst=0.3, period_s=1.0, seed=11, method=method)
    n = channel.sample(_frames(3600.0, 30.0))
    assert np.all(np.abs(n) < 1.0)
    # ...and uses the range: the largest swings come near the maximum.
    assert np.abs(n).max() > 0.85


@pytest.mark.parametrize("method", METHODS)
def test_gaussian_core_has_unit_variance_everywhere(method: str) -> None:
    t = _frames(20.0, 10.0)
    g = np.array([NoiseChannel(0.6, 2.0, 0.0, s, method).gaussian(t) for s in range(300)])
    # Ensemble variance per instant: 300 draws give a standard error of ~8 % per instant,
    # so test the mean over instants tightly and every instant loosely.
    variance = g.var(axis=0)
    assert variance.mean() == pytest.approx(1.0, abs=0.03)
    assert variance.min() > 0.7 and variance.max() < 1.35


def test_depends_on_time_and_seed_only_whatever_the_frame_rate() -> None:
    channel = NoiseChannel(hurst=0.7, period_s=2.5, phase_s=0.4, seed=5)
    by_rate = {}
    for fps in (30, 60, 144):
        fresh = NoiseChannel(hurst=0.7, period_s=2.5, phase_s=0.4, seed=5)
        frames = np.arange(60 * fps)
        by_rate[fps] = dict(
            zip((Fraction(int(i), fps) for i in frames), fresh.sample(frames / fps), strict=True)
        )
    common = set(by_rate[30]) & set(by_rate[60]) & set(by_rate[144])
    assert len(common) == 360  # every 1/6 s for a minute
    for t in common:
        values = {by_rate[fps][t] for fps in (30, 60, 144)}
        assert len(values) == 1, t  # bitwise identical
    # Scalar, reversed, shuffled and repeated sampling on a channel with a warm cache agree.
    t = np.arange(0, 30, 1 / 144)
    reference = NoiseChannel(hurst=0.7, period_s=2.5, phase_s=0.4, seed=5).sample(t)
    channel.sample(np.linspace(0, 500, 77))  # disturb its cache
    assert np.array_equal(channel.sample(t[::-1])[::-1], reference)
    order = np.random.default_rng(0).permutation(t.size)
    shuffled = np.empty_like(t)
    shuffled[order] = channel.sample(t[order])
    assert np.array_equal(shuffled, reference)
    assert all(channel.sample(float(x)) == r for x, r in zip(t[::97], reference[::97], strict=True))
    assert np.array_equal(channel.sample(t.reshape(-1, 2)).ravel(), reference)


def test_identical_in_another_process() -> None:
    code = (
        "import hashlib, numpy as np\n"
        "from leafstudio.noise import NoiseChannel\n"
        "t = np.arange(0, 100, 1 / 60)\n"
        "for m in ('rmd', 'exact', 'spectral'):\n"
        "    x = NoiseChannel(0.65, 3.0, 1.0, 42, m).sample(t)\n"
        "    print(hashlib.sha256(x.tobytes()).hexdigest())\n"
    )
    other = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    t = np.arange(0, 100, 1 / 60)
    here = [
        hashlib.sha256(NoiseChannel(0.65, 3.0, 1.0, 42, m).sample(t).tobytes()).hexdigest()
        for m in METHODS
    ]
    assert other == here


def test_seed_phase_and_period_change_the_signal_as_documented() -> None:
    t = _frames(30.0, 30.0)
    base = NoiseChannel(0.7, 2.0, 0.0, 1)
    assert not np.array_equal(base.sample(t), NoiseChannel(0.7, 2.0, 0.0, 2).sample(t))
    # phase is a time shift: N_phase(t) = N(t + phase)
    shifted = NoiseChannel(0.7, 2.0, 1.5, 1)
    np.testing.assert_allclose(shifted.sample(t), base.sample(t + 1.5), rtol=0, atol=1e-12)
    # period is a time scale: a longer period stretches the wiggles, so each frame moves less.
    slow = NoiseChannel(0.7, 4.0, 0.0, 1)
    assert _mean_abs_step(slow, 30.0) < _mean_abs_step(base, 30.0)


def _mean_abs_step(channel: NoiseChannel, fps: float) -> float:
    return float(np.mean(np.abs(np.diff(channel.sample(_frames(300.0, fps))))))


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("hurst", [0.2, 0.5, 0.8])
def test_no_seam_where_segments_join(method: str, hurst: float) -> None:
    period_s = 2.0
    t = _frames(SEAM_SECONDS, FPS)
    n = np.array(
        [NoiseChannel(hurst, period_s, 0.0, seed, method).sample(t) for seed in range(SEAM_SEEDS)]
    )
    joins = NoiseChannel(hurst, period_s, 0.0, 0, method).join_times_s(SEAM_SECONDS)
    assert np.allclose(np.diff(joins), period_s)

    # Variance across realisations, at the frame nearest each join versus all other frames.
    distance = np.abs(t[:, None] - joins[None, :]).min(axis=1)
    at_join = distance < 0.5 / FPS
    variance = n.var(axis=0)
    assert variance[at_join].mean() >= 0.95 * variance[~at_join].mean()

    # Lag-1 correlation of frame increments: the pair whose shared frame is at a join vs others.
    steps = np.diff(n, axis=1)
    before, after = steps[:, :-1], steps[:, 1:]
    pair_at_join = at_join[1:-1]

    def corr(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.corrcoef(a.ravel(), b.ravel())[0, 1])

    seam = corr(before[:, pair_at_join], after[:, pair_at_join])
    elsewhere = corr(before[:, ~pair_at_join], after[:, ~pair_at_join])
    assert abs(seam - elsewhere) <= 0.05, (seam, elsewhere)


def test_never_repeats_within_an_hour() -> None:
    channel = NoiseChannel(hurst=0.5, period_s=1.0, seed=3)
    fps = 10.0
    x = channel.sample(_frames(3600.0, fps))
    window = int(20 * fps)
    reference = x[:window] - x[:window].mean()
    # Normalised correlation of the first 20 s with every later 20-s window.
    sums = np.concatenate([[0.0], np.cumsum(x)])
    sums2 = np.concatenate([[0.0], np.cumsum(x * x)])
    mean = (sums[window:] - sums[:-window]) / window
    var = (sums2[window:] - sums2[:-window]) / window - mean**2
    dot = np.correlate(x, reference, mode="valid")
    r = dot / (window * np.sqrt(var) * reference.std())
    assert r[0] == pytest.approx(1.0)
    later = r[window:]  # windows that do not overlap the reference
    assert later.size > 35000
    assert later.max() < 0.9


def test_costs_one_segment_per_period_not_per_frame() -> None:
    channel = NoiseChannel(hurst=0.7, period_s=2.0, seed=8)
    for frame in range(600 * 60):  # ten minutes at 60 fps, frame by frame
        channel.sample(frame / 60.0)
    made = channel.segments_generated
    assert made <= 600 / 2.0 + 2  # one segment per period, plus the two at the start
    for frame in range(540 * 60, 600 * 60):
        channel.sample(frame / 60.0)  # replaying the last minute: its segments are cached
    assert channel.segments_generated == made


def test_equality_and_replace_use_the_settings() -> None:
    a = NoiseChannel(0.6, 3.0, 0.5, 7, "exact")
    b = NoiseChannel(0.6, 3.0, 0.5, 7, "exact")
    a.sample(np.arange(10.0))
    assert a == b and hash(a) == hash(b)
    c = dataclasses.replace(a, seed=8)
    assert c != a and c.seed == 8 and c.segments_generated == 0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"hurst": 1.0}, "hurst"),
        ({"hurst": -0.1}, "hurst"),
        ({"hurst": float("nan")}, "hurst"),
        ({"period_s": 0.0}, "period_s"),
        ({"period_s": float("inf")}, "period_s"),
        ({"period_s": 1e6}, "period_s"),
        ({"period_s": 1e-300}, "period_s"),  # would need 1e302 segments a minute
        ({"period_s": 0.005}, "period_s"),  # a minute of it would overflow the segment store
        ({"phase_s": -1.0}, "phase_s"),
        ({"phase_s": 1e308}, "phase_s"),  # t + phase would lose the time (and overflow)
        ({"phase_s": 3600.5}, "phase_s"),
        ({"phase_s": float("nan")}, "phase_s"),
        ({"seed": -1}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"method": "perlin"}, "method"),
    ],
)
def test_bad_settings_raise_value_error_naming_the_field(kwargs: dict, field: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ValueError, match=rf"^{field}"):
        NoiseChannel(**kwargs)


@pytest.mark.parametrize("t", [-0.1, float("nan"), float("inf")])
def test_bad_times_raise(t: float) -> None:
    channel = NoiseChannel()
    with pytest.raises(ValueError, match=r"^t"):
        channel.sample(t)
    with pytest.raises(ValueError, match=r"^t"):
        channel.sample(np.array([0.0, t]))


def test_sparse_times_draw_only_the_segments_they_read() -> None:
    # A sample every 10 s of a 0.5 s period reads 2 segments of every 20: an hour of them
    # must draw 720, not 7,200, and give bitwise the values of a dense evaluation.
    from leafstudio.noise.channel import SEGMENT_STORE

    channel = NoiseChannel(hurst=0.7, period_s=0.5, seed=3)
    times = np.arange(0.0, 3600.0, 10.0) + 0.123
    SEGMENT_STORE.clear()
    before = channel.segments_generated
    sparse = channel.sample(times)
    assert channel.segments_generated - before == 2 * times.size
    scalar = np.array([channel.sample(float(t)) for t in times])
    assert np.array_equal(sparse, scalar)
    dense_times = np.sort(np.concatenate([times, np.arange(0.0, 3600.0, 0.05)]))
    SEGMENT_STORE.clear()
    dense = channel.sample(dense_times)
    assert np.array_equal(dense[np.searchsorted(dense_times, times)], sparse)


@pytest.mark.slow
@pytest.mark.parametrize("method", METHODS)
def test_unit_variance_holds_for_rough_signals_between_grid_points(method: str) -> None:
    # Straight lines between the grid values of a rough signal sag (to 0.84 std at H = 0.01
    # with the exact generator); the interpolation divides the sag out. 200,000 random
    # instants over 600 periods and two seeds per H.
    from leafstudio.noise.channel import interpolation_loss

    times = np.random.default_rng(0).uniform(0.0, 3000.0, 200_000)
    for hurst in (0.01, 0.05, 0.1, 0.5):
        stds = [
            NoiseChannel(hurst, 5.0, 0.0, seed, method).gaussian(times).std() for seed in (1, 2)
        ]
        assert 0.97 < float(np.mean(stds)) < 1.03, (method, hurst, stds)
    channel = NoiseChannel(0.01, 5.0, 0.0, 1, method)
    loss = interpolation_loss(method, channel.levels, 0.01)
    assert loss > 0.02  # there was a sag to correct: the test could fail without the division
    assert interpolation_loss(method, channel.levels, 0.9) < loss
