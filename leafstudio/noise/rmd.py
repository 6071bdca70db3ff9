"""Random midpoint displacement (RMD): the paper's fBm generator, eq. (2)-(8)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from leafstudio._checks import check_count, check_finite, check_hurst

__all__ = [
    "MAX_LEVELS",
    "displacement_std",
    "midpoint_displacement",
]

#: Largest number of RMD levels accepted (2**26 + 1 samples, 512 MiB of float64).
MAX_LEVELS = 26


def displacement_std(levels: int, hurst: float, sigma: float = 1.0) -> NDArray[np.float64]:
    """Standard deviation of the midpoint offsets at levels ``1..levels``.

    Eq. (8) of the paper: ``var(eps_n) = sigma**2 * (1 / 2**n) ** (2 H) * (1 - 2 ** (2 H - 2))``.

    Parameters
    ----------
    levels : int
        Number of subdivision levels.
    hurst : float
        Hurst exponent H, 0 < H < 1.
    sigma : float
        Standard deviation of X(1).

    Returns
    -------
    ndarray of shape (levels,)
        ``std[n - 1]`` is the standard deviation of the offsets added at level n.

    Examples
    --------
    >>> displacement_std(2, 0.5).round(6)
    array([0.5     , 0.353553])
    """
    n = np.arange(1, levels + 1, dtype=np.float64)
    variance = sigma**2 * 2.0 ** (-2.0 * hurst * n) * (1.0 - 2.0 ** (2.0 * hurst - 2.0))
    std: NDArray[np.float64] = np.sqrt(variance)
    return std


def midpoint_displacement(
    levels: int,
    hurst: float,
    *,
    sigma: float = 1.0,
    rng: np.random.Generator | int | None = None,
) -> NDArray[np.float64]:
    """Fractional Brownian motion on [0, 1] by random midpoint displacement.

    The paper's generator (Lin & He 2007, eq. 2-8): X(0) = 0, X(1) ~ N(0, sigma**2); at level n
    every interval of level n - 1 gets its midpoint set to the mean of its two ends plus a
    Gaussian offset whose variance is eq. (8). Each level is one vectorised step over all its
    intervals (eq. 3 applied to every interval, as docs/noise.md reads it).

    RMD is exact only at H = 0.5; at other H its increments are not stationary (the dyadic
    "creases"); ``docs/noise.md`` gives the measured bias against :func:`davies_harte`.

    Parameters
    ----------
    levels : int
        Number of subdivision levels, 0 <= levels <= 26; the result has ``2**levels + 1`` samples.
    hurst : float
        Hurst exponent H, 0 < H < 1.
    sigma : float, keyword-only
        Standard deviation of X(1) (the paper uses 1).
    rng : numpy.random.Generator, int or None, keyword-only
        Source of randomness, passed to :func:`numpy.random.default_rng`.

    Returns
    -------
    ndarray of shape (2**levels + 1,)
        X(k / 2**levels) for k = 0 .. 2**levels.

    Examples
    --------
    >>> x = midpoint_displacement(10, 0.7, rng=1)
    >>> x.shape, x[0]
    ((1025,), 0.0)
    """
    levels = check_count(levels, "levels", 0, MAX_LEVELS)
    hurst = check_hurst(hurst)
    sigma = check_finite(sigma, "sigma")
    if sigma < 0:
        raise ValueError(f"sigma: must be >= 0, got {sigma!r}")
    rng = np.random.default_rng(rng)

    n = 1 << levels
    # One draw for X(1), then 2**(k-1) draws at level k: 2**levels draws in all.
    z = rng.standard_normal(n)
    x = np.empty(n + 1, dtype=np.float64)
    x[0] = 0.0
    x[n] = sigma * z[0]
    scales = displacement_std(levels, hurst, sigma)
    step = n
    used = 1
    for level in range(1, levels + 1):
        half = step // 2
        count = 1 << (level - 1)
        mid = x[half::step]
        np.add(x[0:n:step], x[step::step], out=mid)
        mid *= 0.5
        offsets = z[used : used + count]
        offsets *= scales[level - 1]
        mid += offsets
        used += count
        step = half
    return x
