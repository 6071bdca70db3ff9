"""The leaf rule: which pixels are leaf, from chroma distance and darkening (steps 2-3).

Per-pixel 8-bit Lab and the two distances from the bed (:class:`_Planes`), the cuts placed
between bed and leaves (:class:`_Thresholds`, :func:`_thresholds`), and the rule that
combines them (:func:`_leaf_rule`); :func:`foreground_score` shows the same as a score.
Names with a leading underscore are for the other modules of
:mod:`leafstudio.digitize.segment` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.segment.background import BackgroundModel, _estimate_background
from leafstudio.digitize.segment.images import _as_rgb_uint8, _reduced

__all__ = [
    "MIN_CHROMA_THRESHOLD",
    "SHADOW_FRACTION",
    "_Planes",
    "_Thresholds",
    "_above",
    "_bed_and_cuts",
    "_blur_sigma",
    "_edge_reach",
    "_leaf_rule",
    "_thresholds",
    "foreground_score",
]

#: Smallest chroma distance (CIE Lab units) that makes a pixel leaf on its own.
MIN_CHROMA_THRESHOLD: Final[float] = 9.0
#: Darkening that makes a pixel leaf on its own, as a fraction of the bed's lightness L_bg.
#: Anything lighter than ``(1 - SHADOW_FRACTION) * L_bg`` — a soft shadow — is not leaf.
SHADOW_FRACTION: Final[float] = 0.45

_WEAK_FLOOR: Final[float] = 0.30  # the weak darkness cut never goes below this * L_bg
_MAX_CHROMA_THRESHOLD: Final[float] = 25.0
_COLOURED_BED_CHROMA: Final[float] = 15.0  # a bed this saturated is measured by hue
_BED_SATURATION_RANGE: Final[tuple[float, float]] = (0.6, 1.4)  # bed chroma range, relative


@dataclass(frozen=True)
class _Planes:
    """Per-pixel 8-bit Lab plus the two distances from the bed, as uint8 Lab units."""

    lab: NDArray[np.uint8]  # OpenCV 8-bit Lab (L * 255/100, a + 128, b + 128)
    chroma: NDArray[np.uint8]  # chroma distance from the bed (see _chroma_table)
    dark: NDArray[np.uint8]  # darkening below the bed, max(L_bg - L, 0)

    @classmethod
    def of(
        cls,
        image: NDArray[np.uint8],
        bg: BackgroundModel,
        *,
        blur: bool = True,
        sigma: float | None = None,
    ) -> _Planes:
        """The planes of ``image``, blurred by ``sigma`` (default: :func:`_blur_sigma`)."""
        lab = np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2LAB), dtype=np.uint8)
        if blur:
            # A light blur, scaled to the image, keeps JPEG speckle from fraying the outline.
            sigma = _blur_sigma(image.shape) if sigma is None else sigma
            lab = np.asarray(cv2.GaussianBlur(lab, (0, 0), sigma), dtype=np.uint8)
        lab = np.ascontiguousarray(lab)
        lightness = np.asarray(cv2.extractChannel(lab, 0), dtype=np.uint8)
        dark: NDArray[np.uint8] = np.asarray(cv2.LUT(lightness, _dark_table(bg)), dtype=np.uint8)
        # Each pixel's a and b bytes, read together as a big-endian 16-bit number, are the
        # chroma table's index a8 * 256 + b8 (no planes split out and combined again).
        height, width = lab.shape[:2]
        pairs = np.ndarray(
            (height, width), dtype=">u2", buffer=lab, offset=1, strides=(lab.strides[0], 3)
        )
        chroma: NDArray[np.uint8] = np.take(_chroma_table(bg), pairs)
        return cls(lab=lab, chroma=chroma, dark=dark)

    def window(self, rows: slice, cols: slice) -> _Planes:
        """The planes of a sub-window (views)."""
        return _Planes(self.lab[rows, cols], self.chroma[rows, cols], self.dark[rows, cols])


def _blur_sigma(shape: tuple[int, ...]) -> float:
    """Sigma (px) of the blur the leaf rule sees the scan through."""
    return max(0.6, min(shape[:2]) / 2500.0)


def _dark_table(bg: BackgroundModel) -> NDArray[np.uint8]:
    lightness = np.arange(256) * (100.0 / 255.0)
    table: NDArray[np.uint8] = np.clip(np.rint(bg.lab[0] - lightness), 0, 255).astype(np.uint8)
    return table


def _chroma_table(bg: BackgroundModel) -> NDArray[np.uint8]:
    """Chroma distance for every 8-bit (a, b), flattened as ``a8 * 256 + b8``."""
    a = (np.arange(256, dtype=np.float64) - 128.0)[:, np.newaxis]
    b = (np.arange(256, dtype=np.float64) - 128.0)[np.newaxis, :]
    _, a_bg, b_bg = bg.lab
    chroma = bg.chroma
    if chroma < _COLOURED_BED_CHROMA:
        distance = np.hypot(a - a_bg, b - b_bg)
    else:
        # A coloured bed (a blue card) varies in saturation and lightness but not in hue:
        # its shadows and its paler or more saturated patches lie along the line from grey
        # through the bed colour, within 0.6..1.4 times its chroma. Measure the distance from
        # that segment instead. (Not from grey: a leaf's edge blended with the card passes
        # near grey when leaf and card are complementary colours, and must not count as bed.)
        ua, ub = a_bg / chroma, b_bg / chroma
        along = a * ua + b * ub
        across = np.abs(a * ub - b * ua)
        low, high = _BED_SATURATION_RANGE
        beyond = np.maximum(low * chroma - along, 0.0) + np.maximum(along - high * chroma, 0.0)
        distance = np.hypot(across, beyond)
    table: NDArray[np.uint8] = np.clip(np.rint(distance), 0, 255).astype(np.uint8).ravel()
    return table


@dataclass(frozen=True)
class _Thresholds:
    """The cuts of the leaf rule, in Lab units (see the package notes, step 3)."""

    chroma: float  # chroma distance that makes a pixel leaf on its own
    dark_strong: float  # darkening that makes a pixel leaf on its own (beyond any shadow)
    dark_weak: float  # darkening that makes a pixel leaf next to leaf (its outer edge)
    chroma_base: float  # chroma distance beyond bed noise (what a hole may not exceed)


def _thresholds(small: _Planes, bg: BackgroundModel) -> _Thresholds:
    """Place the cuts half-way between bed and leaves, within shadow-safe limits.

    Rough leaf pixels from the base cuts on the reduced image set the chroma cut to half
    their 20th-percentile chroma distance (never below the base, at most 25) and the weak
    darkness cut to half their median darkening (between 0.3 and SHADOW_FRACTION of L_bg).
    """
    base_chroma = max(MIN_CHROMA_THRESHOLD, 4.0 * bg.chroma_noise)
    strong = max(SHADOW_FRACTION * bg.lab[0], 6.0 * bg.lightness_noise, 8.0)
    floor = max(_WEAK_FLOOR * bg.lab[0], 6.0 * bg.lightness_noise, 8.0)
    chroma = small.chroma
    dark = small.dark
    coloured = chroma > base_chroma
    fg = coloured | (dark > 0.4 * bg.lab[0])
    t_chroma = base_chroma
    if np.count_nonzero(coloured) >= 32:
        typical = float(np.percentile(chroma[coloured], 20))
        t_chroma = float(np.clip(0.5 * typical, base_chroma, _MAX_CHROMA_THRESHOLD))
    weak = strong
    darker = fg & (dark > 0)
    if np.count_nonzero(darker) >= 32:
        weak = float(np.clip(0.5 * np.median(dark[darker]), floor, strong))
    return _Thresholds(
        chroma=t_chroma, dark_strong=strong, dark_weak=min(weak, strong), chroma_base=base_chroma
    )


def _above(plane: NDArray[np.uint8], cut: float) -> NDArray[np.bool_]:
    """``plane > cut`` for a uint8 plane, compared in uint8 (x > t  <=>  x > floor(t))."""
    level = int(np.clip(np.floor(cut), 0, 255))
    out: NDArray[np.bool_] = plane > np.uint8(level)
    return out


def _edge_reach(shape: tuple[int, ...]) -> int:
    """How far (px) from leaf the weak darkness cut applies (~0.07 % of the image)."""
    return max(1, round(max(shape[:2]) / 1500.0))


def _leaf_rule(planes: _Planes, cuts: _Thresholds, reach: int) -> NDArray[np.bool_]:
    """The leaf rule (package notes, step 3) on the planes, with the weak cut ``reach`` px."""
    fg = _above(planes.chroma, cuts.chroma)
    fg |= _above(planes.dark, cuts.dark_strong)
    if cuts.dark_weak < cuts.dark_strong:
        # The outer part of a leaf's edge: darker than the weak cut and right next to leaf.
        # A shadow is wider than this band, so only its innermost pixel or two can join.
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
        near = np.asarray(cv2.dilate(fg.view(np.uint8), kernel), dtype=np.uint8).view(bool)
        near &= _above(planes.dark, cuts.dark_weak)
        fg |= near
    return fg


def _bed_and_cuts(
    small: NDArray[np.uint8], background: BackgroundModel | None
) -> tuple[BackgroundModel, _Thresholds]:
    """The bed model (unless given) and the cuts, from the reduced copy ``small``."""
    bg = _estimate_background(small) if background is None else background
    return bg, _thresholds(_Planes.of(small, bg, blur=False), bg)


def foreground_score(
    rgb: NDArray[Any],
    background: BackgroundModel | None = None,
) -> NDArray[np.float32]:
    """How leaf-like each pixel is: its distance from the bed in units of the leaf cuts.

    Parameters
    ----------
    rgb : ndarray, shape (H, W, 3)
        The scan.
    background : BackgroundModel, optional
        The bed colour; estimated with :func:`estimate_background` if not given.

    Returns
    -------
    ndarray of float32, shape (H, W)
        ``max(chroma distance / t_chroma, darkening / (SHADOW_FRACTION * L_bg))``: a pixel
        is leaf on its own where this exceeds 1 (the weak edge cut and the clean-up steps of
        :func:`segment_leaves` are not included). Useful as a display of what the segmenter
        sees.

    Examples
    --------
    >>> import numpy as np
    >>> scan = np.full((10, 10, 3), 240, np.uint8)
    >>> scan[:, 7:] = (40, 110, 30)
    >>> score = foreground_score(scan)
    >>> bool(score[0, 0] < 1 < score[0, 9])
    True
    """
    image = _as_rgb_uint8(rgb)
    small = _reduced(image)
    bg = _estimate_background(small) if background is None else background
    cuts = _thresholds(_Planes.of(small, bg, blur=False), bg)
    planes = _Planes.of(image, bg, blur=False)
    chroma = planes.chroma.astype(np.float32) * np.float32(1.0 / cuts.chroma)
    dark = planes.dark.astype(np.float32) * np.float32(1.0 / cuts.dark_strong)
    score: NDArray[np.float32] = np.maximum(chroma, dark)
    return score
