"""What an opened image file says about its pixels: bit depth, orientation, EXIF, DPI.

Read from Pillow's view of the file (its mode, tile list, ``info`` and EXIF), for
:class:`leafstudio.digitize.read.Scan`; :func:`_orient` applies the orientation to pixels.
Malformed tags never raise: they count as absent.
"""

from __future__ import annotations

import contextlib
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray
from PIL import ExifTags, Image

__all__ = [
    "_bit_depth",
    "_dpi",
    "_exif",
    "_orient",
]

#: The EXIF tag that says which way up the picture is (TIFF/EXIF tag 274).
_ORIENTATION_TAG: Final[int] = 0x0112
#: The EXIF sub-IFD (exposure, lens, ...) pointer.
_EXIF_IFD: Final[int] = 0x8769


def _bit_depth(image: Image.Image) -> int:
    """Bits per sample the file stores (Pillow reports 16-bit colour as 8-bit "RGB")."""
    if image.mode == "1":
        return 1
    if image.mode.startswith("I;16"):
        return 16
    if image.mode in ("I", "F"):
        return 32
    for tile in getattr(image, "tile", None) or ():
        args = tile.args
        rawmode = args[0] if isinstance(args, tuple) and args else args
        if isinstance(rawmode, str) and ";16" in rawmode:
            return 16
    return 8


def _orient(rgb: NDArray[np.uint8], orientation: int) -> NDArray[np.uint8]:
    """Apply an EXIF orientation (1..8) the way ``PIL.ImageOps.exif_transpose`` does."""
    if orientation == 2:
        out = rgb[:, ::-1]
    elif orientation == 3:
        out = rgb[::-1, ::-1]
    elif orientation == 4:
        out = rgb[::-1, :]
    elif orientation == 5:
        out = rgb.swapaxes(0, 1)
    elif orientation == 6:
        out = np.rot90(rgb, -1)
    elif orientation == 7:
        out = rgb.swapaxes(0, 1)[::-1, ::-1]
    elif orientation == 8:
        out = np.rot90(rgb, 1)
    else:
        return rgb
    return np.ascontiguousarray(out)


def _exif(image: Image.Image) -> tuple[dict[str, str], int]:
    """Readable EXIF tags by name (main IFD + Exif sub-IFD) and the orientation (1 if none)."""
    try:
        exif = image.getexif()
    except Exception:  # malformed EXIF must not make a good picture unreadable
        return {}, 1
    tags: dict[str, str] = {}
    orientation = 1
    items: list[tuple[int, Any]] = list(exif.items())
    with contextlib.suppress(Exception):  # a broken sub-IFD only loses the exposure tags
        items += list(exif.get_ifd(_EXIF_IFD).items())
    for key, value in items:
        if key == _ORIENTATION_TAG:
            try:
                orientation = int(value)
            except (TypeError, ValueError):
                orientation = 1
        if isinstance(value, bytes | bytearray | dict):
            continue
        name = ExifTags.TAGS.get(key, str(key))
        text = str(value).strip().strip("\x00").strip()
        if text and len(text) <= 256:
            tags[name] = text
    if orientation not in range(1, 9):
        orientation = 1
    return tags, orientation


def _dpi(image: Image.Image) -> tuple[float, float] | None:
    """The file's resolution in dots per inch, or None if it states none (or only an aspect)."""
    info = image.info
    dpi = info.get("dpi")
    if dpi is None and info.get("jfif_unit") == 2:  # JFIF density in dots per centimetre
        density = info.get("jfif_density")
        if isinstance(density, tuple) and len(density) == 2:
            dpi = (density[0] * 2.54, density[1] * 2.54)
    if dpi is None:
        return None
    try:
        x, y = float(dpi[0]), float(dpi[1])
    except (TypeError, ValueError, IndexError):
        return None
    if not (np.isfinite(x) and np.isfinite(y)) or x <= 1.0 or y <= 1.0:
        return None  # (0, 0) and (1, 1) mean "no resolution" in practice
    return (round(x, 4), round(y, 4))
