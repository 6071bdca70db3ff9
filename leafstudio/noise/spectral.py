"""1/f**beta noise by inverse FFT: the method of the paper's ref. [5] (Ota et al. 2004)."""

from __future__ import annotations

import importlib
from functools import lru_cache
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from leafstudio._checks import check_count, check_finite

__all__ = [
    "MAX_SAMPLES",
    "spectral_autocovariance",
    "spectral_synthesis",
]

#: Largest number of samples accepted (2**26).
MAX_SAMPLES = 1 << 26


def _fft() -> ModuleType:
    """scipy.fft, imported on first use (it costs ~0.2 s; the default RMD channel needs none)."""
    return importlib.import_module("scipy.fft")


@lru_cache(maxsize=4)
def _amplitudes(n: int, beta: float) -> NDArray[np.float64]:
    """Per-bin amplitudes ``f**(-beta/2)``, scaled so the synthesised signal has unit variance."""
    bins = n // 2 + 1
    f = np.arange(bins, dtype=np.float64)
    power = np.zeros(bins, dtype=np.float64)
    power[1:] = f[1:] ** (-beta)
    # Each interior bin stands for a conjugate pair; the Nyquist bin (even n) for itself.
    weight = np.full(bins, 2.0)
    weight[0] = 0.0
    if n % 2 == 0:
        weight[-1] = 1.0
    variance = float(np.sum(weight * power)) / n**2
    amplitudes = np.sqrt(power / variance)
    amplitudes[1:] *= np.sqrt(0.5)  # split each bin's variance between re and im
    if n % 2 == 0:
        amplitudes[-1] *= np.sqrt(2.0)  # the Nyquist bin is real: one draw carries it all
    amplitudes.setflags(write=False)
    return amplitudes


def spectral_autocovariance(n: int, beta: float) -> NDArray[np.float64]:
    """Autocovariance at lags ``0..n-1`` of :func:`spectral_synthesis` output (unit variance).

    Parameters
    ----------
    n : int
        Signal length (the synthesised signal is periodic with period n).
    beta : float
        Spectral exponent.

    Returns
    -------
    ndarray of shape (n,)
        ``r[k] = cov(x[j], x[j + k])`` for every j (the signal is stationary and periodic).
    """
    n = check_count(n, "n", 2, MAX_SAMPLES)
    beta = check_finite(beta, "beta")
    power = _amplitudes(n, beta).copy() ** 2
    power[1:] *= 2.0
    if n % 2 == 0:
        power[-1] *= 0.5
    covariance: NDArray[np.float64] = _fft().irfft(power, n) / n
    return covariance


def spectral_synthesis(
    n: int,
    beta: float,
    *,
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.float64]:
    """Stationary 1/f**beta noise by inverse FFT.

    Random complex Gaussian Fourier coefficients with power ``f**(-beta)`` at every non-zero
    frequency (zero mean) are transformed back with one inverse real FFT (the method of the
    paper's ref. [5]). For 1 < beta < 3 the result is statistically like fBm with
    H = (beta - 1) / 2 (the paper's beta = 2H + 1), but periodic with period n. It is scaled to
    unit variance exactly (the scale follows from the spectrum, not from the sample).

    Parameters
    ----------
    n : int
        Number of samples, 2 <= n <= 2**26.
    beta : float
        Spectral exponent, -1 <= beta <= 4 (0: white noise, 1: pink, 2: brown).
    rng : numpy.random.Generator, int or None, keyword-only
        Source of randomness, passed to :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray of shape (n,)

    Examples
    --------
    >>> x = spectral_synthesis(4096, 1.0, rng=3)
    >>> x.shape
    (4096,)
    """
    n = check_count(n, "n", 2, MAX_SAMPLES)
    beta = check_finite(beta, "beta")
    if not -1.0 <= beta <= 4.0:
        raise ValueError(f"beta: must be in [-1, 4], got {beta!r}")
    rng = np.random.default_rng(rng)
    amplitudes = _amplitudes(n, beta)
    bins = amplitudes.size
    white = rng.standard_normal(2 * bins).view(np.complex128)
    if n % 2 == 0:
        white[-1] = white[-1].real
    white *= amplitudes
    signal: NDArray[np.float64] = _fft().irfft(white, n, overwrite_x=True)
    return signal
