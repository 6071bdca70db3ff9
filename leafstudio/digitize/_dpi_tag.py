"""Whether a scan file's DPI tag can be believed (for :mod:`leafstudio.digitize.scale`).

:func:`_dpi_tag_believable` accepts a tag only from what looks like a flatbed scan: no
camera EXIF tags (:data:`CAMERA_EXIF_TAGS`), not a screen default
(:data:`SCREEN_DEFAULT_DPI`), within :data:`DPI_RANGE`, a page size in
:data:`PAGE_SIDE_RANGE_IN` and a largest leaf within :data:`LEAF_LENGTH_RANGE_CM`; it says
why either way.
"""

from __future__ import annotations

from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.read import Scan

__all__ = [
    "CAMERA_EXIF_TAGS",
    "CM_PER_INCH",
    "DPI_RANGE",
    "LEAF_LENGTH_RANGE_CM",
    "PAGE_SIDE_RANGE_IN",
    "SCREEN_DEFAULT_DPI",
    "_dpi_tag_believable",
    "_dpi_text",
]

#: Centimetres per inch.
CM_PER_INCH: Final[float] = 2.54
#: EXIF tags only a camera writes; any of them means the DPI tag is meaningless.
CAMERA_EXIF_TAGS: Final[frozenset[str]] = frozenset(
    {
        "ExposureTime",
        "FNumber",
        "FocalLength",
        "FocalLengthIn35mmFilm",
        "ISOSpeedRatings",
        "PhotographicSensitivity",
        "ApertureValue",
        "ShutterSpeedValue",
        "LensModel",
        "LensMake",
    }
)
#: DPI values that are screen defaults written by image editors, not measurements.
SCREEN_DEFAULT_DPI: Final[tuple[float, ...]] = (72.0, 96.0)
#: Range of believable flatbed resolutions, dots per inch.
DPI_RANGE: Final[tuple[float, float]] = (72.0, 1200.0)
#: Range of believable page sides implied by pixel size / DPI, inches.
PAGE_SIDE_RANGE_IN: Final[tuple[float, float]] = (2.5, 17.5)
#: Range of believable leaf lengths (largest leaf's longer bounding-box side), cm.
LEAF_LENGTH_RANGE_CM: Final[tuple[float, float]] = (0.5, 60.0)


def _dpi_tag_believable(
    scan: Scan, leaf: NDArray[np.bool_] | None, factor: int = 1
) -> tuple[bool, str]:
    """Whether the file's DPI tag can be believed, and a short reason either way.

    ``leaf`` may be at the scan's scale reduced by ``factor`` (see
    :func:`~leafstudio.digitize.scale.find_scale`).
    """
    if scan.dpi is None:
        return False, "the file has no DPI tag"
    x_dpi, y_dpi = scan.dpi
    text = _dpi_text(scan.dpi)
    camera = sorted(CAMERA_EXIF_TAGS.intersection(scan.exif))
    if camera:
        model = " ".join(v for k in ("Make", "Model") if (v := scan.exif.get(k)))
        who = f" ({model})" if model else ""
        return False, (
            f"{text} is from a camera photo{who}, EXIF {', '.join(camera[:2])}: a camera's DPI "
            "tag says nothing about the subject's size"
        )
    if abs(x_dpi / y_dpi - 1.0) > 0.01:
        return False, f"{text} differs between the axes"
    value = 0.5 * (x_dpi + y_dpi)
    if any(abs(value - default) < 0.5 for default in SCREEN_DEFAULT_DPI):
        return False, f"{text} is a screen default written by image software, not a scan setting"
    if not DPI_RANGE[0] <= value <= DPI_RANGE[1]:
        return False, (
            f"{text} is outside the {DPI_RANGE[0]:g}..{DPI_RANGE[1]:g} dpi of flatbed scans"
        )
    width_in, height_in = scan.width / value, scan.height / value
    low, high = PAGE_SIDE_RANGE_IN
    if max(width_in, height_in) > high or min(width_in, height_in) < low:
        return False, (
            f"{text} would make the page {width_in:.2f} x {height_in:.2f} in, not a "
            f"scanner page ({low:g}..{high:g} in a side)"
        )
    if leaf is not None and leaf.any():
        length_cm = factor * _largest_leaf_length_px(leaf) / (value / CM_PER_INCH)
        lo_cm, hi_cm = LEAF_LENGTH_RANGE_CM
        if not lo_cm <= length_cm <= hi_cm:
            return False, f"{text} would make the leaf {length_cm:.2g} cm long"
    page = f"{width_in * CM_PER_INCH:.1f} x {height_in * CM_PER_INCH:.1f} cm page"
    return True, f"looks like a flatbed scan: {page}, no camera tags"


def _largest_leaf_length_px(leaf: NDArray[np.bool_]) -> float:
    """Longer bounding-box side of the largest 8-connected component of ``leaf``."""
    x, y, w, h = cv2.boundingRect(np.ascontiguousarray(leaf).view(np.uint8))
    crop = np.ascontiguousarray(leaf[y : y + h, x : x + w]).view(np.uint8)
    if cv2.connectedComponents(crop, connectivity=8)[0] == 2:  # one leaf: its box is the crop
        return float(max(w, h))
    count, _, stats, _ = cv2.connectedComponentsWithStats(crop, connectivity=8)
    if count <= 1:
        return 0.0
    biggest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return float(max(stats[biggest, cv2.CC_STAT_WIDTH], stats[biggest, cv2.CC_STAT_HEIGHT]))


def _dpi_text(dpi: tuple[float, float]) -> str:
    x_dpi, y_dpi = dpi
    if abs(x_dpi - y_dpi) < 1e-6:
        return f"{x_dpi:g} dpi"
    return f"{x_dpi:g} x {y_dpi:g} dpi"
