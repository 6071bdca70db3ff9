"""Exact fractional Brownian motion by circulant embedding (Davies & Harte 1987)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft
from numpy.typing import NDArray

from leafstudio._checks import check_count, check_hurst, check_positive

#: Largest number of increments accepted (2**26).
MAX_SAMPLES = 1 << 26


def fgn_autocovariance(n: int, hurst: float) -> NDArray[np.float64]:
    """Autocovariance of unit-variance fractional Gaussian noise at lags ``0..n``.

    ``gamma(k) = (|k + 1|**(2H) - 2 |k|**(2H) + |k - 1|**(2H)) / 2``: the covariance of the
    increments of fBm whose ``var[X(t2) - X(t1)] = |t2 - t1|**(2H)`` (the paper's eq. 1, 4).

    Parameters
    ----------
    n : int
        Largest lag.
    hurst : float
        Hurst exponent H, 0 < H < 1.

    Returns
    -------
    ndarray of shape (n + 1,)
    """
    k = np.arange(n + 1, dtype=np.float64)
    two_h = 2.0 * hurst
    return 0.5 * ((k + 1.0) ** two_h - 2.0 * k**two_h + np.abs(k - 1.0) ** two_h)


@lru_cache(maxsize=16)
def _spectral_amplitudes(n: int, hurst: float) -> NDArray[np.float64]:
    """Half-spectrum amplitudes that turn white complex noise into fGn of length `n`.

    The 2n-point circulant whose first row is ``gamma(0..n), gamma(n-1..1)`` embeds the fGn
    covariance; its eigenvalues are the real FFT of that row. They are non-negative for fGn at
    every H in (0, 1) (Craigmile 2003), up to rounding, which is clipped. Cached per (n, H):
    the spectrum depends on nothing else, and it is the costliest part of a draw.
    """
    gamma = fgn_autocovariance(n, hurst)
    row = np.concatenate([gamma, gamma[-2:0:-1]])
    eigenvalues = scipy.fft.rfft(row).real
    if eigenvalues.min() < -1e-8 * eigenvalues.max():
        raise ArithmeticError(f"circulant embedding failed for n={n}, H={hurst}")
    m = 2 * n
    # Scaled for fBm on [0, 1]: increments over 1/n have variance n**(-2H).
    amplitudes: NDArray[np.float64] = np.sqrt(m * np.clip(eigenvalues, 0.0, None)) * n**-hurst
    # Interior bins carry complex Gaussians of unit total variance: split it over re and im.
    amplitudes[1:n] *= np.sqrt(0.5)
    amplitudes.setflags(write=False)
    return amplitudes


def davies_harte(
    n: int,
    hurst: float,
    *,
    length: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.float64]:
    """Exact fractional Brownian motion on ``[0, length]`` by circulant embedding.

    Draws n increments of fractional Gaussian noise whose covariance is exactly that of fBm
    (eq. 1, 4: ``var[X(t2) - X(t1)] = |t2 - t1|**(2H)``), by embedding their Toeplitz covariance
    in a 2n-point circulant and colouring white noise with the square root of its spectrum
    (one inverse real FFT), then sums them. The reference that :func:`midpoint_displacement`
    is judged by.

    Parameters
    ----------
    n : int
        Number of increments, 1 <= n <= 2**26; the result has ``n + 1`` samples.
    hurst : float
        Hurst exponent H, 0 < H < 1.
    length : float, keyword-only
        Length of the time interval; ``var X(length) = length**(2H)``.
    rng : numpy.random.Generator, int or None, keyword-only
        Source of randomness, passed to :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray of shape (n + 1,)
        X(k * length / n) for k = 0 .. n, with X(0) = 0.

    Examples
    --------
    >>> x = davies_harte(4096, 0.8, rng=7)
    >>> x.shape, x[0]
    ((4097,), 0.0)
    """
    n = check_count(n, "n", 1, MAX_SAMPLES)
    hurst = check_hurst(hurst)
    length = check_positive(length, "length")
    rng = np.random.default_rng(rng)

    amplitudes = _spectral_amplitudes(n, hurst)
    # 2n + 2 real normals viewed as n + 1 complex ones: bins 1..n-1 take a (re, im) pair; the
    # inverse real FFT reads only the real part of bins 0 and n (two draws go unused).
    coefficients = rng.standard_normal(2 * n + 2).view(np.complex128)
    coefficients *= amplitudes
    if length != 1.0:
        coefficients *= length**hurst
    path = np.empty(n + 1, dtype=np.float64)
    path[0] = 0.0
    np.cumsum(scipy.fft.irfft(coefficients, 2 * n, overwrite_x=True)[:n], out=path[1:])
    return path
