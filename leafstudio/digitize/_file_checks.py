"""Checks on a scan file's bytes that need no decoding: limits, headers, truncation.

The size limits of :mod:`leafstudio.digitize.read`, the words its messages use for file
kinds and sizes, why Pillow could not identify a file (:func:`_unreadable`), and the
walks over a JPEG's markers (:func:`_jpeg_end`) and a PNG's chunks (:func:`_png_header`)
that tell a complete picture from one whose data ends early. Nothing here raises
:class:`~leafstudio.digitize.read.ScanError`: the reader turns what these find into one.
"""

from __future__ import annotations

import io
import re
import stat
import struct
import warnings
from typing import Final

import numpy as np
from numpy.typing import NDArray
from PIL import Image

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_PIXELS",
    "_JPEG_FILLER",
    "_decode_plain",
    "_file_kind",
    "_grey_corner",
    "_jpeg_end",
    "_limit",
    "_one_line",
    "_png_header",
    "_size",
    "_too_large",
    "_unreadable",
]

#: Largest image accepted, in pixels (200 megapixels: an A3 page at 1200 dpi is ~ 270 Mpx,
#: an A4 page at 1200 dpi ~ 140 Mpx). Larger files are refused *before* decoding, from the
#: header alone, so a decompression bomb can neither hang the reader nor exhaust memory.
#: Pillow's own guard (twice ``PIL.Image.MAX_IMAGE_PIXELS``, ~179 Mpx by default) is left as
#: it is and may refuse a file earlier; both report the same kind of :class:`ScanError`.
MAX_PIXELS: Final[int] = 200_000_000

#: Largest scan file read, in bytes (1 GiB: a 200 Mpx 8-bit RGB image stored raw is 600 MB).
#: A larger file is refused from its size before any of it is read, and no more than this
#: plus one byte is ever read from a file (so ``/dev/zero``-like sources cannot exhaust
#: memory). Only regular files are read: FIFOs, devices and sockets are refused at once.
MAX_FILE_BYTES: Final[int] = 1 << 30


def _file_kind(mode: int) -> str:
    """What a non-regular file is, in words."""
    if stat.S_ISFIFO(mode):
        return "FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "character device"
    if stat.S_ISBLK(mode):
        return "block device"
    if stat.S_ISSOCK(mode):
        return "socket"
    return "special file"


def _size(n_bytes: int) -> str:
    """A byte count in words: ``"1.5 GiB"``, ``"12.0 MiB"``."""
    if n_bytes >= 1 << 30:
        return f"{n_bytes / (1 << 30):.1f} GiB"
    return f"{n_bytes / (1 << 20):.1f} MiB"


def _limit() -> str:
    return f"scan files up to {_size(MAX_FILE_BYTES)} are read"


# --------------------------------------------------------------------------------------------
# Truncated data behind a valid header

#: Bytes (no 0xFF among them, so no marker) put before a JPEG's end-of-image marker to tell
#: a complete stream (they are skipped as extraneous) from one that ends early (they are
#: decoded as the missing picture data, and change the pixels).
_JPEG_FILLER: Final[bytes] = bytes((i * 37 + 11) % 255 for i in range(4096))

#: Markers without a length field: TEM, RST0..RST7, SOI, EOI.
_STANDALONE: Final[frozenset[int]] = frozenset({0x01, *range(0xD0, 0xDA)})


def _grey_corner(rgb: NDArray[np.uint8]) -> bool:
    """Whether the last decoded pixels (bottom-right 2 x 2, as stored) are exactly grey 128."""
    return bool(np.all(rgb[-2:, -2:] == 128))


def _decode_plain(data: bytes) -> bytes | None:
    """Pillow's pixels of ``data`` (Pillow's libjpeg prints no warnings), None if it fails."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as image:
                image.load()
                return image.tobytes()
    except Exception:
        return None


def _jpeg_end(data: bytes) -> int | None:
    """Offset of the end-of-image marker that closes the main picture's scans, or None.

    Walks the marker segments from the start (so a thumbnail inside APP1 is skipped by its
    length) and the entropy-coded data of each scan (where 0xFF is followed by 0x00, an RST
    marker or more 0xFF fill); None when the stream is not well-formed enough to tell.
    """
    if not data.startswith(b"\xff\xd8"):
        return None
    pos, size, scanned = 2, len(data), False
    while pos + 1 < size:
        if data[pos] != 0xFF:
            if not scanned:
                return None
            pos = data.find(b"\xff", pos)  # entropy-coded data (or junk) up to a marker
            if pos < 0:
                return None
            continue
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker == 0xD9:
            return pos if scanned else None
        if marker == 0x00 or marker in _STANDALONE:
            pos += 2  # stuffed byte or restart marker inside a scan
            continue
        if pos + 4 > size:
            return None
        length = int.from_bytes(data[pos + 2 : pos + 4], "big")
        if length < 2:
            return None
        pos += 2 + length
        if marker == 0xDA:
            scanned = True
    return None


def _png_header(data: bytes) -> tuple[int, int, int, list[memoryview]] | None:
    """``(width, height, raw bytes expected, IDAT payloads)`` of a plain PNG, else None."""
    if not data.startswith(b"\x89PNG\r\n\x1a\n") or data[12:16] != b"IHDR" or len(data) < 33:
        return None
    width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", data[16:29])
    channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}.get(colour)
    if channels is None or depth not in (1, 2, 4, 8, 16) or width == 0 or height == 0:
        return None
    if width * height > MAX_PIXELS:
        return None  # refused as too large elsewhere

    def raw(w: int, h: int) -> int:
        return 0 if w == 0 or h == 0 else h * (1 + (w * channels * depth + 7) // 8)

    if interlace == 0:
        expected = raw(width, height)
    elif interlace == 1:  # Adam7: seven reduced images, each row with its filter byte
        passes = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4),
                  (1, 0, 2, 2), (0, 1, 1, 2))  # fmt: skip
        expected = sum(
            raw(-(-(width - x) // dx), -(-(height - y) // dy)) for x, y, dx, dy in passes
        )
    else:
        return None
    view = memoryview(data)
    chunks: list[memoryview] = []
    pos = 8
    while pos + 8 <= len(data):
        length = int.from_bytes(data[pos : pos + 4], "big")
        kind = data[pos + 4 : pos + 8]
        if kind == b"IDAT":
            chunks.append(view[pos + 8 : min(pos + 8 + length, len(data))])
        elif kind in (b"IEND", b"fcTL", b"fdAT"):
            break  # (an APNG's later frames are not the picture read)
        pos += 12 + length
    return width, height, expected, chunks


# --------------------------------------------------------------------------------------------
# Files Pillow cannot identify

_SIGNATURES: Final[tuple[tuple[bytes, str], ...]] = (
    (b"\x89PNG\r\n\x1a\n", "PNG"),
    (b"\xff\xd8\xff", "JPEG"),
    (b"II*\x00", "TIFF"),
    (b"MM\x00*", "TIFF"),
    (b"BM", "BMP"),
    (b"GIF8", "GIF"),
)


def _unreadable(data: bytes) -> str:
    """Why Pillow could not identify ``data``: zero-size, a broken header, or not an image."""
    kind = next((name for magic, name in _SIGNATURES if data.startswith(magic)), None)
    if kind is None and data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        kind = "WebP"
    if kind is None:
        return "not an image (unrecognised file format)"
    if kind == "PNG" and len(data) >= 24 and data[12:16] == b"IHDR":
        width, height = struct.unpack(">II", data[16:24])
        if width == 0 or height == 0:
            return f"zero-size image ({width} x {height} px)"
    return f"corrupt {kind} file (its header cannot be read)"


def _too_large(exc: BaseException) -> str:
    """A one-line "too large" message from Pillow's decompression-bomb error."""
    numbers = [int(n) for n in re.findall(r"\d{6,}", str(exc))]
    if len(numbers) >= 2:
        return (
            f"image too large ({numbers[0] / 1e6:.0f} Mpx; refusing to decode more than "
            f"{numbers[1] / 1e6:.0f} Mpx)"
        )
    return f"image too large to read safely ({_one_line(exc)})"


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
