"""Wind noise (paper section 2.1): fractional Brownian motion and 1/f**beta noise.

Generators
    :func:`midpoint_displacement` (the paper's RMD, eq. 2-8), :func:`davies_harte` (exact fBm,
    the reference), :func:`spectral_synthesis` (inverse-FFT 1/f**beta noise, ref. [5]).
Estimators
    :func:`hurst_variogram`, :func:`spectral_slope` (= :func:`welch_spectrum` +
    :func:`slope_of_spectrum`), :func:`hurst_dfa`.
Endless signals
    :class:`NoiseChannel`: N(t) in [-1, 1] for any t >= 0, as the motion model samples it.

Pure numpy/scipy: no Qt, GL or OpenCV import (checked by import-linter).
"""

from leafstudio.noise.channel import METHODS, SEGMENT_STORE, NoiseChannel
from leafstudio.noise.estimators import (
    hurst_dfa,
    hurst_variogram,
    slope_of_spectrum,
    spectral_slope,
    welch_spectrum,
)
from leafstudio.noise.exact import davies_harte, fgn_autocovariance
from leafstudio.noise.rmd import displacement_std, midpoint_displacement
from leafstudio.noise.spectral import spectral_autocovariance, spectral_synthesis

__all__ = [
    "METHODS",
    "SEGMENT_STORE",
    "NoiseChannel",
    "davies_harte",
    "displacement_std",
    "fgn_autocovariance",
    "hurst_dfa",
    "hurst_variogram",
    "midpoint_displacement",
    "slope_of_spectrum",
    "spectral_autocovariance",
    "spectral_slope",
    "spectral_synthesis",
    "welch_spectrum",
]
