"""The two-thread Davies-Harte path (large n): same transform, same exact covariance."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.fft

from leafstudio.noise import davies_harte, hurst_variogram
from leafstudio.noise.exact import (
    SPLIT_MIN_SAMPLES,
    _spectral_amplitudes,
    _split_coefficients,
    half_irfft,
)

SPLIT_N = SPLIT_MIN_SAMPLES  # the smallest n that takes the split path


@pytest.mark.parametrize("n", [2, 4, 6, 10, 64, 1000, 4096])
@pytest.mark.parametrize("parallel", [True, False])
def test_half_irfft_equals_first_half_of_full_irfft(n: int, parallel: bool) -> None:
    rng = np.random.default_rng(n)
    spectrum = rng.standard_normal(n + 1) + 1j * rng.standard_normal(n + 1)
    expected = scipy.fft.irfft(spectrum, 2 * n)[:n]
    got = half_irfft(spectrum.copy(), parallel=parallel)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 * np.abs(expected).max())


def test_half_irfft_rejects_odd_n() -> None:
    with pytest.raises(ValueError, match="even n"):
        half_irfft(np.ones(4, dtype=np.complex128))


def test_split_path_depends_on_the_seed_only() -> None:
    a = davies_harte(SPLIT_N, 0.6, rng=11)
    b = davies_harte(SPLIT_N, 0.6, rng=11)
    c = davies_harte(SPLIT_N, 0.6, rng=12)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    assert a[0] == 0.0 and a.shape == (SPLIT_N + 1,)


@pytest.mark.parametrize("hurst", [0.2, 0.8])
def test_split_path_increment_variance_is_exact(hurst: float) -> None:
    # var[X(t2) - X(t1)] = |t2 - t1|**(2H) (eq. 1) at lags of 1, 2 and 3 samples, pooled over
    # 24 paths of 2**16 increments. The split must not disturb even or odd outputs: lags 1 and
    # 3 pair an even with an odd output, lag 2 pairs like with like. (Longer lags at H = 0.8
    # carry too much sampling error in 24 paths to be a sharp test.)
    paths = np.array([davies_harte(SPLIT_N, hurst, rng=s) for s in range(500, 524)])
    for lag in (1, 2, 3):
        increments = paths[:, lag:] - paths[:, :-lag]
        expected = (lag / SPLIT_N) ** (2 * hurst)
        assert np.mean(increments**2) == pytest.approx(expected, rel=0.03)
    assert abs(np.mean([hurst_variogram(p) for p in paths]) - hurst) <= 0.03


def test_split_path_scales_with_length() -> None:
    a = davies_harte(SPLIT_N, 0.7, rng=5)
    b = davies_harte(SPLIT_N, 0.7, length=3.0, rng=5)
    np.testing.assert_allclose(b, a * 3.0**0.7, rtol=1e-12)


def test_split_coefficients_are_white_and_coloured_by_the_spectrum() -> None:
    # Divided by their amplitudes, the two threads' halves are standard normals (re and im),
    # uncorrelated with each other. 2**16 draws per part: std 0.0055 on the mean square, 0.0039
    # on the mean, 0.0055 on the correlation of the halves; the bounds are 4.5-5 sigma.
    amplitudes = _spectral_amplitudes(SPLIT_N, 0.7)
    coefficients = _split_coefficients(np.random.default_rng(3), amplitudes)
    white = coefficients[1:-1] / amplitudes[1:-1]
    for part in (white.real, white.imag):
        assert abs(np.mean(part**2) - 1.0) < 0.025
        assert abs(np.mean(part)) < 0.02
    half = white.size // 2
    r = np.corrcoef(white.real[:half], white.real[half : 2 * half])[0, 1]
    assert abs(r) < 0.03
