"""Exact fractional Brownian motion by circulant embedding (Davies & Harte 1987)."""

from __future__ import annotations

import importlib
from functools import lru_cache
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from leafstudio._checks import check_count, check_hurst, check_positive
from leafstudio._pools import LazyPool

__all__ = [
    "MAX_SAMPLES",
    "SPLIT_MIN_SAMPLES",
    "davies_harte",
    "fgn_autocovariance",
    "half_irfft",
]

#: Largest number of increments accepted (2**26).
MAX_SAMPLES = 1 << 26

#: From this many increments on (and for even n) a draw is split over two threads: two
#: independent normal streams and two half-size inverse FFTs (see :func:`half_irfft`). Below it
#: the thread hand-off costs more than it saves.
SPLIT_MIN_SAMPLES = 1 << 16

#: The two worker threads a split draw runs on, started on first use.
_thread_pool = LazyPool(2, "leafstudio-fbm")


def _fft() -> ModuleType:
    """scipy.fft, imported on first use (it costs ~0.2 s; the default RMD channel needs none)."""
    return importlib.import_module("scipy.fft")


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


@lru_cache(maxsize=4)
def _spectral_amplitudes(n: int, hurst: float) -> NDArray[np.float64]:
    """Half-spectrum amplitudes that turn white complex noise into fGn of length `n`.

    The 2n-point circulant whose first row is ``gamma(0..n), gamma(n-1..1)`` embeds the fGn
    covariance; its eigenvalues are the real FFT of that row. They are non-negative for fGn at
    every H in (0, 1) (Craigmile 2003), up to rounding, which is clipped. Cached per (n, H):
    the spectrum depends on nothing else, and it is the costliest part of a draw.
    """
    gamma = fgn_autocovariance(n, hurst)
    row = np.concatenate([gamma, gamma[-2:0:-1]])
    eigenvalues = _fft().rfft(row).real
    if eigenvalues.min() < -1e-8 * eigenvalues.max():
        raise ArithmeticError(f"circulant embedding failed for n={n}, H={hurst}")
    m = 2 * n
    # Scaled for fBm on [0, 1]: increments over 1/n have variance n**(-2H).
    amplitudes: NDArray[np.float64] = np.sqrt(m * np.clip(eigenvalues, 0.0, None)) * n**-hurst
    # Interior bins carry complex Gaussians of unit total variance: split it over re and im.
    amplitudes[1:n] *= np.sqrt(0.5)
    amplitudes.setflags(write=False)
    return amplitudes


@lru_cache(maxsize=4)
def _half_twiddles(m: int) -> NDArray[np.complex128]:
    """``exp(2 pi i k / m)`` for ``k = 0 .. m/4``: the odd-output twiddles of :func:`half_irfft`."""
    k = np.arange(m // 4 + 1, dtype=np.float64)
    twiddles: NDArray[np.complex128] = np.exp((2j * np.pi / m) * k)
    twiddles.setflags(write=False)
    return twiddles


def half_irfft(half_spectrum: NDArray[np.complex128], parallel: bool = True) -> NDArray[np.float64]:
    """The first half of ``scipy.fft.irfft(half_spectrum, m)``, by two FFTs of size m/2.

    Davies-Harte needs only n = m/2 of the m outputs of its inverse FFT. Splitting the outputs by
    parity, ``y[2p] = irfft_{n}(C_k + C_{k+n})[p]`` and
    ``y[2p+1] = irfft_{n}((C_k - C_{k+n}) exp(2 pi i k / m))[p]`` (the Hermitian
    symmetry gives ``C_{k+n} = conj(C_{n-k})``), each a real transform of half the size that
    fits the cache better, and the two run on separate threads (scipy releases the GIL).

    Parameters
    ----------
    half_spectrum : ndarray of complex, shape (n + 1,)
        Bins ``0 .. n`` of a Hermitian spectrum of length ``m = 2n``; n even.
    parallel : bool
        Run the two transforms on the module's two worker threads.

    Returns
    -------
    ndarray of shape (n,)
        Equal to ``scipy.fft.irfft(half_spectrum, 2 * n)[:n]`` up to rounding.
    """
    n = half_spectrum.shape[0] - 1
    if n < 2 or n % 2:
        raise ValueError(f"half_irfft needs an even n >= 2, got n={n}")
    h = n // 2
    low = half_spectrum[: h + 1]
    mirrored = half_spectrum[h:][::-1].conj()  # C_{k+n} = conj(C_{n-k}), k = 0 .. h
    out = np.empty(n, dtype=np.float64)

    def even_outputs() -> None:
        out[0::2] = _fft().irfft(low + mirrored, n, overwrite_x=True)[:h]

    def odd_outputs() -> None:
        odd = low - mirrored
        odd *= _half_twiddles(2 * n)
        out[1::2] = _fft().irfft(odd, n, overwrite_x=True)[:h]

    if parallel:
        for future in [_thread_pool().submit(f) for f in (even_outputs, odd_outputs)]:
            future.result()
    else:
        even_outputs()
        odd_outputs()
    out *= 0.5  # irfft of size n normalises by 1/n, the full transform by 1/(2n)
    return out


def _split_coefficients(
    rng: np.random.Generator, amplitudes: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """White complex normals coloured by `amplitudes`, drawn by two threads.

    Two child generators, seeded from `rng` (so the draw still depends on `rng`'s state and
    nothing else), each fill and scale one half of the bins.
    """
    size = amplitudes.shape[0]
    seeds = rng.integers(0, 2**63, size=2)
    coefficients = np.empty(size, dtype=np.complex128)
    reals = coefficients.view(np.float64)
    middle = size // 2

    def fill(part: int) -> None:
        bins = slice(0, middle) if part == 0 else slice(middle, size)
        child = np.random.default_rng(seeds[part])
        child.standard_normal(out=reals[2 * bins.start : 2 * bins.stop])
        coefficients[bins] *= amplitudes[bins]

    for future in [_thread_pool().submit(fill, part) for part in (0, 1)]:
        future.result()
    return coefficients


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

    From :data:`SPLIT_MIN_SAMPLES` increments on the draw runs on two threads: two normal
    streams seeded from `rng`, and the inverse FFT as two half-size transforms
    (:func:`half_irfft`). The covariance is the same exact one; the result still depends only on
    `rng`'s state, though not the same numbers as the single-thread path would draw.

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
    if n >= SPLIT_MIN_SAMPLES and n % 2 == 0:
        coefficients = _split_coefficients(rng, amplitudes)
        increments = half_irfft(coefficients)
    else:
        coefficients = rng.standard_normal(2 * n + 2).view(np.complex128)
        coefficients *= amplitudes
        increments = _fft().irfft(coefficients, 2 * n, overwrite_x=True)[:n]
    path = np.empty(n + 1, dtype=np.float64)
    path[0] = 0.0
    np.cumsum(increments, out=path[1:])
    if length != 1.0:
        path *= length**hurst
    return path
