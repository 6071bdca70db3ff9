"""Statistical tests of the three fBm / 1/f generators and the estimators (paper eq. 1-8).

Fixed seeds and 24 realisations of 4096 points each.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from leafstudio.noise import (
    davies_harte,
    displacement_std,
    hurst_dfa,
    hurst_variogram,
    midpoint_displacement,
    spectral_slope,
    spectral_synthesis,
)

REALISATIONS = 24
N = 4096
LEVELS = 12  # 2**12 = 4096 intervals


def _seeds(base: int) -> range:
    return range(base, base + REALISATIONS)


@pytest.mark.parametrize("hurst", [0.2, 0.5, 0.8])
def test_davies_harte_variogram_hurst_within_0_03(hurst: float) -> None:
    estimates = [hurst_variogram(davies_harte(N, hurst, rng=s)) for s in _seeds(100)]
    assert abs(np.mean(estimates) - hurst) <= 0.03


@pytest.mark.parametrize("hurst", [0.2, 0.5, 0.8])
def test_davies_harte_spectral_slope_is_2h_plus_1(hurst: float) -> None:
    estimates = [spectral_slope(davies_harte(N, hurst, rng=s)) for s in _seeds(200)]
    assert abs(np.mean(estimates) - (2 * hurst + 1)) <= 0.1


@pytest.mark.parametrize("hurst", [0.2, 0.5, 0.8])
def test_davies_harte_increment_variance_is_exact(hurst: float) -> None:
    # var[X(t2) - X(t1)] = |t2 - t1|**(2H) (eq. 1): check at lags 1 and 64 samples, pooled.
    paths = np.array([davies_harte(N, hurst, rng=s) for s in _seeds(300)])
    for lag in (1, 64):
        increments = paths[:, lag:] - paths[:, :-lag]
        expected = (lag / N) ** (2 * hurst)
        # Pooled over overlapping increments: generous but real (a wrong scale is off by far more).
        assert np.mean(increments**2) == pytest.approx(expected, rel=0.08)


def test_davies_harte_starts_at_zero_and_scales_with_length() -> None:
    a = davies_harte(256, 0.7, rng=5)
    b = davies_harte(256, 0.7, length=4.0, rng=5)
    assert a[0] == 0.0 and a.shape == (257,)
    np.testing.assert_allclose(b, a * 4.0**0.7, rtol=1e-12)


def _level_offsets(path: np.ndarray, level: int) -> np.ndarray:
    """Recover eps_n of eq. (3) at one level from an RMD path."""
    n = path.size - 1
    step = n >> (level - 1)
    half = step // 2
    return path[half::step] - 0.5 * (path[0:n:step] + path[step::step])


@pytest.mark.parametrize("hurst", [0.2, 0.5, 0.8])
def test_rmd_offsets_have_the_variance_of_eq_8(hurst: float) -> None:
    paths = [midpoint_displacement(LEVELS, hurst, rng=s) for s in _seeds(400)]
    std = displacement_std(LEVELS, hurst)
    # Two-sided chi-square test per level, Bonferroni over 12 levels x 3 H values at 1 %.
    alpha = 0.01 / (LEVELS * 3)
    for level in range(1, LEVELS + 1):
        eps = np.concatenate([_level_offsets(p, level) for p in paths])
        statistic = np.sum((eps / std[level - 1]) ** 2)
        dof = eps.size
        p_low = stats.chi2.cdf(statistic, dof)
        assert alpha / 2 < p_low < 1 - alpha / 2, (level, statistic / dof)
    # X(1) itself has variance sigma**2 = 1.
    ends = np.array([p[-1] for p in paths])
    assert stats.chi2.cdf(np.sum(ends**2), ends.size) > alpha / 2


def test_rmd_offsets_scale_with_sigma() -> None:
    a = midpoint_displacement(8, 0.6, rng=9)
    b = midpoint_displacement(8, 0.6, sigma=2.5, rng=9)
    np.testing.assert_allclose(b, 2.5 * a, rtol=1e-12)
    assert a[0] == 0.0 and a.shape == (257,)


def test_rmd_variogram_hurst_within_0_03_at_half() -> None:
    estimates = [hurst_variogram(midpoint_displacement(LEVELS, 0.5, rng=s)) for s in _seeds(500)]
    assert abs(np.mean(estimates) - 0.5) <= 0.03


def test_rmd_is_biased_away_from_half_as_documented() -> None:
    # RMD is exact only at H = 0.5 (NOTES.md section 2); docs/noise.md gives the measured bias.
    # At H = 0.2 its short-lag variogram reads H too high, beyond the +-0.03 that exact fBm meets.
    low = np.mean([hurst_variogram(midpoint_displacement(LEVELS, 0.2, rng=s)) for s in _seeds(600)])
    exact_low = np.mean([hurst_variogram(davies_harte(N, 0.2, rng=s)) for s in _seeds(600)])
    assert low - 0.2 > 0.03
    assert abs(exact_low - 0.2) <= 0.03


@pytest.mark.parametrize("beta", [1.0, 2.0])
def test_spectral_synthesis_slope_within_0_1(beta: float) -> None:
    estimates = [spectral_slope(spectral_synthesis(N, beta, rng=s)) for s in _seeds(700)]
    assert abs(np.mean(estimates) - beta) <= 0.1


def test_spectral_synthesis_has_unit_variance_and_zero_mean() -> None:
    x = np.array([spectral_synthesis(1024, 1.5, rng=s) for s in range(400)])
    assert abs(x.mean()) < 1e-12  # no DC component in any realisation
    assert x.var() == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize("hurst", [0.3, 0.7])
def test_dfa_agrees_with_the_exact_generator(hurst: float) -> None:
    estimates = [hurst_dfa(davies_harte(N, hurst, rng=s)) for s in _seeds(800)]
    assert abs(np.mean(estimates) - hurst) <= 0.05


def test_estimators_tell_rough_from_smooth() -> None:
    rough = davies_harte(N, 0.25, rng=1)
    smooth = davies_harte(N, 0.75, rng=1)
    for estimate in (hurst_variogram, hurst_dfa):
        assert estimate(rough) < estimate(smooth)
    assert spectral_slope(rough) < spectral_slope(smooth)


def test_same_seed_same_path_different_seed_different_path() -> None:
    for make in (
        lambda s: midpoint_displacement(10, 0.7, rng=s),
        lambda s: davies_harte(1024, 0.7, rng=s),
        lambda s: spectral_synthesis(1024, 2.4, rng=s),
    ):
        assert np.array_equal(make(3), make(3))
        assert not np.array_equal(make(3), make(4))


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: midpoint_displacement(10, 1.0), "hurst"),
        (lambda: midpoint_displacement(10, 0.0), "hurst"),
        (lambda: midpoint_displacement(10, float("nan")), "hurst"),
        (lambda: midpoint_displacement(-1, 0.5), "levels"),
        (lambda: midpoint_displacement(40, 0.5), "levels"),
        (lambda: midpoint_displacement(2.5, 0.5), "levels"),  # type: ignore[arg-type]
        (lambda: midpoint_displacement(8, 0.5, sigma=-1.0), "sigma"),
        (lambda: davies_harte(0, 0.5), "n"),
        (lambda: davies_harte(64, 1.2), "hurst"),
        (lambda: davies_harte(64, 0.5, length=0.0), "length"),
        (lambda: spectral_synthesis(1, 1.0), "n"),
        (lambda: spectral_synthesis(64, float("inf")), "beta"),
        (lambda: spectral_synthesis(64, 9.0), "beta"),
        (lambda: hurst_variogram([1.0, 2.0]), "x"),
        (lambda: hurst_variogram(np.full(100, np.nan)), "x"),
        (lambda: hurst_variogram(np.zeros(100)), "x"),
        (lambda: spectral_slope(np.ones((8, 8))), "x"),
        (lambda: hurst_dfa(np.arange(10.0)), "x"),
    ],
)
def test_bad_arguments_raise_value_error_naming_the_field(call, field: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=rf"^{field}"):
        call()
