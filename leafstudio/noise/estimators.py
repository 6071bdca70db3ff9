"""Estimators of the Hurst exponent H and the spectral exponent beta of a sampled path.

All three take an fBm-like *path* (not its increments), as the generators return it:
- :func:`hurst_variogram`: the slope of the mean squared increment against the lag (eq. 1, 4);
- :func:`spectral_slope`: the log-log slope of the Welch power spectrum (beta = 2H + 1);
- :func:`hurst_dfa`: detrended fluctuation analysis of order 1 (Peng et al. 1994).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import as_signal, check_count, check_positive

__all__ = [
    "SPECTRAL_BAND",
    "hurst_dfa",
    "hurst_variogram",
    "slope_of_spectrum",
    "spectral_slope",
    "welch_spectrum",
]

#: Band of the spectral fit, as fractions of the sampling rate (see :func:`spectral_slope`).
SPECTRAL_BAND = (1.0 / 256.0, 1.0 / 16.0)


def _fit_slope(x: NDArray[np.float64], y: NDArray[np.float64]) -> float:
    """Least-squares slope of ``log y`` against ``log x``."""
    slope, _ = np.polyfit(np.log(x), np.log(y), 1)
    return float(slope)


def hurst_variogram(x: ArrayLike, *, max_lag: int | None = None) -> float:
    """Hurst exponent from the variogram of a path.

    For fBm, ``E[(X(t + k) - X(t))**2] = c k**(2H)`` (eq. 1, 4); H is half the least-squares
    slope of log mean squared increment against log lag, over lags 1, 2, 4, ... up to
    `max_lag`.

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples of the path at equal spacing, n >= 16.
    max_lag : int, optional
        Largest lag used; by default ``n // 64`` (64 for n = 4096), at least 4. Short lags keep
        the estimate tight: the squared increments at lag k are averaged over n - k values.

    Returns
    -------
    float
        The estimated H.

    Examples
    --------
    >>> from leafstudio.noise import davies_harte
    >>> round(hurst_variogram(davies_harte(2**14, 0.7, rng=0)), 1)
    0.7
    """
    path = as_signal(x)
    n = path.size
    if max_lag is None:
        max_lag = max(4, n // 64)
    max_lag = check_count(max_lag, "max_lag", 2, n // 2)
    lags = np.unique(np.geomspace(1, max_lag, int(np.log2(max_lag)) + 1).round().astype(int))
    variogram = np.array([np.mean((path[lag:] - path[:-lag]) ** 2) for lag in lags])
    if np.any(variogram <= 0):
        raise ValueError("x: the path is constant at some lag; H is undefined")
    return 0.5 * _fit_slope(lags.astype(np.float64), variogram)


def spectral_slope(
    x: ArrayLike,
    *,
    fs: float = 1.0,
    band: tuple[float, float] | None = None,
    nperseg: int | None = None,
) -> float:
    """Spectral exponent beta of a path, from a log-log fit of its Welch power spectrum.

    A path with power spectrum ``S(f) ~ f**(-beta)`` gives beta; fBm has beta = 2H + 1
    (docs/noise.md). The spectrum is Welch's average over Hann-windowed, linearly
    detrended segments of `nperseg` samples with 50 % overlap; the fit uses the frequencies in
    `band`.

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples of the signal at equal spacing, n >= 64.
    fs : float, keyword-only
        Sampling rate; `band` is in the same unit.
    band : (float, float), keyword-only, optional
        Frequencies fitted, inclusive. By default ``SPECTRAL_BAND * fs`` = [fs/256, fs/16]:
        above fs/16 the sampled fBm's spectrum flattens by aliasing (most for small H: at
        H = 0.2 a fit up to fs/8 reads beta 0.09 low); below fs/256 the few lowest bins of a
        1024-sample segment are biased by the Hann window and the detrend. ``docs/noise.md``
        gives the measured bias of this choice.
    nperseg : int, keyword-only, optional
        Welch segment length; by default ``min(n, 1024)``.

    Returns
    -------
    float
        The estimated beta (positive for a falling spectrum).

    Examples
    --------
    >>> from leafstudio.noise import spectral_synthesis
    >>> round(spectral_slope(spectral_synthesis(2**14, 2.0, rng=0)), 1)
    2.0
    """
    f, power = welch_spectrum(x, fs=fs, nperseg=nperseg)
    return slope_of_spectrum(f, power, fs=fs, band=band)


def welch_spectrum(
    x: ArrayLike, *, fs: float = 1.0, nperseg: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Welch power spectrum as :func:`spectral_slope` reads it (Hann, linear detrend, 50 %).

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples at equal spacing, n >= 64.
    fs : float, keyword-only
        Sampling rate.
    nperseg : int, keyword-only, optional
        Segment length; by default ``min(n, 1024)``.

    Returns
    -------
    f, power : ndarray
        Frequencies (unit of `fs`) and power spectral density.
    """
    signal = as_signal(x, minimum_length=64)
    if nperseg is None:
        nperseg = min(signal.size, 1024)
    nperseg = check_count(nperseg, "nperseg", 16, signal.size)
    fs = check_positive(fs, "fs")
    step = nperseg - nperseg // 2  # segments overlap by half (rounded down), as Welch's
    starts = np.arange(0, signal.size - nperseg + 1, step)
    segments = signal[starts[:, None] + np.arange(nperseg)]
    # Each segment minus its least-squares line.
    u = np.arange(nperseg, dtype=np.float64) - 0.5 * (nperseg - 1)
    slope = segments @ u / float(u @ u)
    segments = segments - segments.mean(axis=1, keepdims=True) - slope[:, None] * u
    # The periodic ("DFT-even") Hann window.
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(nperseg) / nperseg)
    spectra = np.fft.rfft(segments * window, axis=1)
    power = (spectra.real**2 + spectra.imag**2).mean(axis=0) / (fs * float(window @ window))
    # One-sided density: every bin but DC (and Nyquist, for an even length) counted twice.
    power[1 : None if nperseg % 2 else -1] *= 2.0
    frequencies = np.asarray(np.fft.rfftfreq(nperseg, 1.0 / fs), dtype=np.float64)
    return frequencies, np.asarray(power, dtype=np.float64)


def slope_of_spectrum(
    f: NDArray[np.float64],
    power: NDArray[np.float64],
    *,
    fs: float = 1.0,
    band: tuple[float, float] | None = None,
) -> float:
    """Spectral exponent beta from a computed spectrum: minus the log-log slope over `band`.

    Parameters
    ----------
    f, power : ndarray
        A spectrum, e.g. from :func:`welch_spectrum`.
    fs : float, keyword-only
        Sampling rate the spectrum was computed at.
    band : (float, float), keyword-only, optional
        Frequencies fitted, inclusive; by default ``SPECTRAL_BAND * fs`` (see
        :func:`spectral_slope`).

    Returns
    -------
    float
    """
    low, high = (SPECTRAL_BAND[0] * fs, SPECTRAL_BAND[1] * fs) if band is None else band
    if not 0 < low < high <= fs / 2:
        raise ValueError(f"band: must satisfy 0 < low < high <= fs/2, got {(low, high)}")
    keep = (f >= low) & (f <= high) & (power > 0)
    if np.count_nonzero(keep) < 3:
        raise ValueError(f"band: fewer than 3 frequencies of the spectrum lie in {(low, high)}")
    return -_fit_slope(f[keep], power[keep])


def hurst_dfa(x: ArrayLike, *, scales: ArrayLike | None = None) -> float:
    """Hurst exponent by detrended fluctuation analysis of order 1 (DFA-1).

    The path is the DFA profile (the cumulative sum of its increments): it is cut into windows
    of s samples, a straight line is fitted in each, and the root-mean-square residual F(s)
    grows as ``s**H`` for fBm.

    Parameters
    ----------
    x : array_like, shape (n,)
        Samples of the path at equal spacing, n >= 64.
    scales : array_like of int, optional
        Window sizes; by default 8, 16, 32, ... up to n // 8.

    Returns
    -------
    float
        The estimated H.

    Examples
    --------
    >>> from leafstudio.noise import davies_harte
    >>> round(hurst_dfa(davies_harte(2**14, 0.3, rng=0)), 1)
    0.3
    """
    profile = as_signal(x, minimum_length=64)
    n = profile.size
    if scales is None:
        sizes = 2 ** np.arange(3, int(np.log2(n // 8)) + 1)
    else:
        sizes = np.unique(np.asarray(scales, dtype=np.int64))
        if sizes.size < 2 or sizes.min() < 4 or sizes.max() > n // 2:
            raise ValueError(f"scales: need >= 2 window sizes in [4, {n // 2}], got {sizes}")
    fluctuation = np.empty(sizes.size, dtype=np.float64)
    for i, s in enumerate(sizes):
        windows = profile[: (n // s) * s].reshape(-1, s)
        t = np.arange(s, dtype=np.float64) - (s - 1) / 2.0
        # Least-squares line per window, in closed form (t is centred).
        slope = windows @ t / (t @ t)
        residual = windows - windows.mean(axis=1, keepdims=True) - slope[:, None] * t
        fluctuation[i] = np.sqrt(np.mean(residual**2))
    if np.any(fluctuation <= 0):
        raise ValueError("x: the path is piecewise linear at some scale; H is undefined")
    return _fit_slope(sizes.astype(np.float64), fluctuation)
