"""Read a leaf scan from disk (or take an array) into one well-defined RGB image.

:func:`read_scan` is the only door through which pixels enter the digitizer
(:func:`read_scan_staged` reads through it too, on another thread, while a reduced copy of
a large JPEG is looked at first). Whatever the file holds — 8- or 16-bit, greyscale,
palette, RGBA, CMYK, EXIF-rotated — what comes out is an ``(H, W, 3)`` ``uint8`` sRGB array
the right way up, plus what the file says about its physical scale (the DPI tag) and where the
picture came from (EXIF make/model/exposure tags, which :mod:`leafstudio.digitize.scale` uses
to tell flatbed scans from camera photos).

Every failure — missing, empty, not an image, truncated, corrupt, too large, zero-size — is a
:class:`ScanError` whose one-line message names the file and the problem, so the GUI can show
it as is.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import re
import stat
import struct
import sys
import tempfile
import threading
import warnings
import zlib
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray
from PIL import ExifTags, Image, ImageFile, UnidentifiedImageError

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_PIXELS",
    "Scan",
    "ScanError",
    "read_scan",
    "read_scan_staged",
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

#: The EXIF tag that says which way up the picture is (TIFF/EXIF tag 274).
_ORIENTATION_TAG: Final[int] = 0x0112
#: The EXIF sub-IFD (exposure, lens, ...) pointer.
_EXIF_IFD: Final[int] = 0x8769


class ScanError(ValueError):
    """A scan could not be read; the message names the file and the problem in one line."""


@dataclass(frozen=True, eq=False)
class Scan:
    """A scan as the digitizer sees it: 8-bit sRGB pixels plus what the file says about them.

    Attributes
    ----------
    rgb : ndarray of uint8, shape (H, W, 3)
        The picture, the right way up (EXIF orientation applied), alpha composited on white,
        16-bit samples scaled to 8 bits by ``round(v * 255 / 65535)``. Read-only.
    path : pathlib.Path or None
        The file it was read from; None for an array.
    dpi : tuple of float or None
        ``(horizontal, vertical)`` resolution in dots per inch from the file's own tag (JFIF
        density, EXIF/TIFF X/YResolution, PNG pHYs, BMP pixels-per-metre), in the axes of
        :attr:`rgb` (swapped when the orientation tag turns the picture by 90 degrees). None
        when the file carries no resolution, or only an aspect ratio. *Not* vetted: whether the
        tag can be believed is :func:`leafstudio.digitize.scale.find_scale`'s call.
    size_px : tuple of int
        ``(rows, cols)`` of :attr:`rgb`, i.e. (height, width): the axis order of every
        ``size_px`` in LeafStudio (the model's source and texture, the file format). :attr:`dpi`
        keeps the file's own (x, y) order.
    sha256 : str
        Hex SHA-256 of the file's bytes (for an array: of the RGB pixel bytes and shape), to
        tie a leaf model to the exact scan it was built from.
    format : str or None
        Pillow's name for the file format (``"JPEG"``, ``"PNG"``, ``"TIFF"``, ...).
    exif : Mapping[str, str]
        The readable EXIF/TIFF tags (main IFD plus the Exif sub-IFD), by Pillow's tag name,
        values as text. Empty when the file has none.
    bit_depth : int
        Bits per sample in the file (8 or 16; 1 for bilevel, 32 for float/int images).
    """

    rgb: NDArray[np.uint8]
    path: Path | None
    dpi: tuple[float, float] | None
    size_px: tuple[int, int]
    sha256: str
    format: str | None = None
    exif: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    bit_depth: int = 8

    @property
    def width(self) -> int:
        """Width of :attr:`rgb` in pixels."""
        return self.size_px[1]

    @property
    def height(self) -> int:
        """Height of :attr:`rgb` in pixels."""
        return self.size_px[0]

    @property
    def name(self) -> str:
        """The file's name, or ``"<array>"``."""
        return self.path.name if self.path is not None else "<array>"


def read_scan(path_or_array: str | os.PathLike[str] | NDArray[Any]) -> Scan:
    """Read a scan into an 8-bit RGB :class:`Scan`, the right way up.

    Parameters
    ----------
    path_or_array : str, os.PathLike or ndarray
        A PNG, JPEG, TIFF (8- or 16-bit), BMP or WebP file (anything Pillow opens is tried),
        or an image array: ``(H, W)`` grey, ``(H, W, 3)`` RGB or ``(H, W, 4)`` RGBA, of dtype
        ``uint8``, ``uint16`` (scaled to 8 bits), bool, or float in ``[0, 1]``.

    Returns
    -------
    Scan
        Pixels as ``(H, W, 3)`` uint8, plus the DPI tag, EXIF tags and SHA-256 of the file.

    Raises
    ------
    ScanError
        The file is missing, empty, not an image, truncated or corrupt, zero-size, or larger
        than :data:`MAX_PIXELS`; or the array has an unusable shape or dtype. The message is
        one line that names the file.

    Examples
    --------
    >>> import numpy as np
    >>> scan = read_scan(np.full((4, 6, 3), 255, np.uint8))
    >>> scan.size_px, scan.rgb.dtype.name, scan.dpi
    ((4, 6), 'uint8', None)
    """
    if isinstance(path_or_array, np.ndarray):
        return _scan_from_array(path_or_array)
    if not isinstance(path_or_array, str | os.PathLike):
        raise ScanError(
            f"cannot read a scan from a {type(path_or_array).__name__}: give a path or an array"
        )
    path = Path(os.fspath(path_or_array))
    data = _read_bytes(path)
    return _scan_from_bytes(data, path)


#: ``cv2.imdecode`` flags of the scales a JPEG can be decoded at (colour, grey).
_REDUCED: Final[dict[int, tuple[int, int]]] = {
    2: (cv2.IMREAD_REDUCED_COLOR_2, cv2.IMREAD_REDUCED_GRAYSCALE_2),
    4: (cv2.IMREAD_REDUCED_COLOR_4, cv2.IMREAD_REDUCED_GRAYSCALE_4),
    8: (cv2.IMREAD_REDUCED_COLOR_8, cv2.IMREAD_REDUCED_GRAYSCALE_8),
}

_T = TypeVar("_T")


def read_scan_staged(
    path: str | os.PathLike[str],
    factors_of: Callable[[tuple[int, int]], tuple[int, int]],
    look_at: Callable[
        [NDArray[np.uint8], Callable[[], NDArray[np.uint8] | None], tuple[int, int]], _T
    ],
    pool: Executor,
) -> tuple[Scan, _T | None]:
    """:func:`read_scan` of a file in ``pool``, and meanwhile here a look at reduced copies.

    A large JPEG can be decoded at 1/2, 1/4 or 1/8 scale in a fraction of the time of a full
    decode (libjpeg scales in the DCT domain: each pixel is, to within a few levels, the
    average of a block of the picture's). Such a copy is decoded and handed to ``look_at``
    on the calling thread while the full picture is decoded in ``pool`` (OpenCV's decoder
    releases the GIL, so the two overlap on two cores), and a second, larger copy can be
    decoded in ``pool`` before the full picture.

    Parameters
    ----------
    path : str or os.PathLike
        The file, as for :func:`read_scan`.
    factors_of : callable
        ``factors_of((H, W))`` gives ``(p, w)``: the reduction of the copy looked at here, and
        that of the second copy. A copy is made only when ``p`` is 2, 4 or 8 (and the copy at
        least 8 px a side).
    look_at : callable
        ``look_at(copy, working, (H, W))`` with the copy at ``1 / p``, ``(H // p, W // p, 3)``
        uint8 RGB; ``working()`` gives the copy at ``1 / w``, ``(H // w, W // w, 3)``
        (the first copy itself when ``w == p``; None when ``w`` is 1 or it cannot be decoded
        so).
    pool : Executor
        Where the full picture (and the second copy) is decoded.

    Returns
    -------
    scan : Scan
        As :func:`read_scan` gives it, once the full picture is decoded.
    look : object or None
        What ``look_at`` returned; None when there was no copy to look at: only a complete
        8-bit RGB or grey JPEG the right way up (no EXIF rotation or mirroring) gives one,
        any other file is read here as :func:`read_scan` reads it.

    Raises
    ------
    ScanError
        As :func:`read_scan` (an error of the file wins over ``look_at``'s).
    """
    file = Path(os.fspath(path))
    data = _read_bytes(file)
    header = _jpeg_header(data)
    factor, work = (0, 1) if header is None else factors_of(header[0])
    if header is None or factor not in _REDUCED or min(header[0]) < 8 * factor:
        return _scan_from_bytes(data, file), None  # (a copy under 8 px a side: not worth it)
    shape, grey = header
    copy: Future[NDArray[np.uint8] | None] | None = None
    if work in _REDUCED and work != factor:
        copy = pool.submit(_decode_reduced, data, shape, work, grey)
    decoding = pool.submit(_scan_from_bytes, data, file)
    try:
        preview = _decode_reduced(data, shape, factor, grey)

        def working() -> NDArray[np.uint8] | None:
            if copy is not None:
                return copy.result()
            return preview if work == factor else None

        look = None if preview is None else look_at(preview, working, shape)
    finally:
        scan = decoding.result()  # a ScanError of the file wins over the look's errors
    return scan, look


def _jpeg_header(data: bytes) -> tuple[tuple[int, int], bool] | None:
    """``((H, W), grey)`` of a JPEG that :func:`_decode_jpeg_fast` decodes as it lies, else None.

    A complete 8-bit RGB or grey JPEG within :data:`MAX_PIXELS` with no EXIF orientation
    other than 1 (its pixels are then the scan's, row for row).
    """
    if ImageFile.LOAD_TRUNCATED_IMAGES or not data.startswith(b"\xff\xd8\xff"):
        return None
    if not data[-64:].rstrip(b"\x00\r\n ").endswith(b"\xff\xd9"):
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            image = Image.open(io.BytesIO(data))
    except Exception:  # the full read says what is wrong
        return None
    with image:
        width, height = image.size
        if image.format != "JPEG" or image.mode not in ("RGB", "L"):
            return None
        if not 0 < width * height <= MAX_PIXELS or _bit_depth(image) != 8:
            return None
        if _exif(image)[1] != 1:
            return None
        return (height, width), image.mode == "L"


def _decode_reduced(
    data: bytes, shape: tuple[int, int], factor: int, grey: bool
) -> NDArray[np.uint8] | None:
    """The JPEG ``data`` of ``shape`` decoded at ``1 / factor`` scale, cut to whole blocks.

    ``(H // factor, W // factor, 3)`` RGB, or None if OpenCV cannot decode it so.
    """
    colour, mono = _REDUCED[factor]
    flags = cv2.IMREAD_IGNORE_ORIENTATION | (
        mono if grey else (colour & ~cv2.IMREAD_COLOR) | cv2.IMREAD_COLOR_RGB
    )
    try:
        with _QUIET:
            decoded = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:
        return None
    height, width = shape
    expected = (-(-height // factor), -(-width // factor))
    if decoded is None or decoded.shape[:2] != expected:
        return None
    array = np.asarray(decoded, dtype=np.uint8)[: height // factor, : width // factor]
    if array.ndim == 2:
        array = np.asarray(cv2.cvtColor(array, cv2.COLOR_GRAY2RGB), dtype=np.uint8)
    if array.ndim != 3 or array.shape[2] != 3:
        return None
    return np.ascontiguousarray(array)


# --------------------------------------------------------------------------------------------
# Files


def _read_bytes(path: Path) -> bytes:
    """The file's bytes, or a ScanError saying why there are none.

    Only a regular file is read (a FIFO, a device, a socket is refused at once, before it is
    opened for reading, and the open itself does not wait for a FIFO's writer), and at most
    :data:`MAX_FILE_BYTES` of it: a larger file is refused from its size, and no more than
    ``MAX_FILE_BYTES + 1`` bytes are ever read, even from a file that grows meanwhile.
    """
    try:
        info = os.stat(path)
    except FileNotFoundError as exc:
        raise ScanError(f"{path}: no such file") from exc
    except OSError as exc:
        raise ScanError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    if stat.S_ISDIR(info.st_mode):
        raise ScanError(f"{path}: is a folder, not an image file")
    if not stat.S_ISREG(info.st_mode):
        raise ScanError(f"{path}: is a {_file_kind(info.st_mode)}, not a regular image file")
    if info.st_size > MAX_FILE_BYTES:
        raise ScanError(f"{path}: file too large ({_size(info.st_size)}; {_limit()})")
    try:
        # O_NONBLOCK: should the path have become a FIFO since the stat, open() must not wait.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise ScanError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    try:
        opened = os.fstat(fd)
        if not stat.S_ISREG(opened.st_mode):  # swapped between the stat and the open
            raise ScanError(f"{path}: is a {_file_kind(opened.st_mode)}, not a regular image file")
        with os.fdopen(fd, "rb", closefd=False) as file:
            data = file.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScanError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise ScanError(f"{path}: file too large (over {_size(MAX_FILE_BYTES)}; {_limit()})")
    if not data:
        raise ScanError(f"{path}: empty file (0 bytes)")
    return data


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


def _scan_from_bytes(data: bytes, path: Path) -> Scan:
    """Decode ``data`` (the bytes of ``path``) into a Scan."""
    if ImageFile.LOAD_TRUNCATED_IMAGES:  # someone flipped Pillow's global: refuse to guess
        raise ScanError(
            f"{path}: refusing to read while PIL.ImageFile.LOAD_TRUNCATED_IMAGES is True "
            "(truncated files would silently come back half grey)"
        )
    with warnings.catch_warnings():
        # Pillow warns between MAX_IMAGE_PIXELS and twice that; our own limit decides.
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)
        try:
            image = Image.open(io.BytesIO(data))
        except Image.DecompressionBombError as exc:
            raise ScanError(f"{path}: {_too_large(exc)}") from exc
        except UnidentifiedImageError as exc:
            raise ScanError(f"{path}: {_unreadable(data)}") from exc
        except (OSError, SyntaxError, ValueError, EOFError) as exc:
            problem = "truncated" if "truncat" in str(exc).lower() else "corrupt"
            raise ScanError(f"{path}: {problem} image header ({_one_line(exc)})") from exc
        with image:
            return _scan_from_image(image, data, path)


def _scan_from_image(image: Image.Image, data: bytes, path: Path) -> Scan:
    width, height = image.size
    fmt = image.format
    if width <= 0 or height <= 0:
        raise ScanError(f"{path}: zero-size image ({width} x {height} px)")
    if width * height > MAX_PIXELS:
        raise ScanError(
            f"{path}: image too large ({width} x {height} px = {width * height / 1e6:.0f} Mpx; "
            f"the limit is {MAX_PIXELS / 1e6:.0f} Mpx)"
        )
    depth = _bit_depth(image)  # before load(), which drops the tile list it reads
    if fmt == "PNG":
        _check_png_complete(data, path)
    fast = _decode_jpeg_fast(image, data, depth)
    if fast is not None:
        _check_jpeg_complete(fast, image, data, path)
        return _scan(fast, image, data, path, depth)
    try:
        image.load()  # inside try: truncated or corrupt data must fail here, not later
    except Image.DecompressionBombError as exc:
        raise ScanError(f"{path}: {_too_large(exc)}") from exc
    except (OSError, SyntaxError, ValueError, EOFError) as exc:
        problem = "truncated" if "truncat" in str(exc).lower() else "corrupt"
        raise ScanError(f"{path}: {problem} {fmt or 'image'} data ({_one_line(exc)})") from exc

    if depth == 16 and image.mode not in ("I;16", "I;16B", "I;16L", "I;16N", "I"):
        # Pillow keeps only the high byte of 16-bit colour; decode those with OpenCV instead.
        rgb = _decode_16bit_colour(data, path)
    else:
        try:
            rgb = _pil_to_rgb(image, path)
        except ScanError:
            raise
        except (OSError, ValueError) as exc:
            raise ScanError(f"{path}: cannot convert {image.mode} image to RGB ({exc})") from exc
    if fmt == "JPEG":
        _check_jpeg_complete(rgb, image, data, path)
    return _scan(rgb, image, data, path, depth)


# --------------------------------------------------------------------------------------------
# Truncated data behind a valid header

#: Bytes (no 0xFF among them, so no marker) put before a JPEG's end-of-image marker to tell
#: a complete stream (they are skipped as extraneous) from one that ends early (they are
#: decoded as the missing picture data, and change the pixels).
_JPEG_FILLER: Final[bytes] = bytes((i * 37 + 11) % 255 for i in range(4096))

#: Markers without a length field: TEM, RST0..RST7, SOI, EOI.
_STANDALONE: Final[frozenset[int]] = frozenset({0x01, *range(0xD0, 0xDA)})


def _check_jpeg_complete(
    rgb: NDArray[np.uint8], image: Image.Image, data: bytes, path: Path
) -> None:
    """Refuse a JPEG whose picture data ends before the picture does.

    libjpeg decodes a stream closed early by an end-of-image marker without an error: the
    missing blocks come out flat grey (128) in a sequential file, blurred in a progressive
    one, and the decoder only prints a warning. For a sequential RGB or grey file that is
    looked into only when the last pixels are exactly 128 grey (which a complete scan's
    almost never are); progressive and other files are always looked into. The look: the
    file is decoded again with :data:`_JPEG_FILLER` put before its end-of-image marker; a
    complete stream skips those bytes, a short one decodes them, and its pixels change.

    Raises
    ------
    ScanError
        The data ends early (the message says "truncated or corrupt").
    """
    progressive = bool(image.info.get("progressive") or image.info.get("progression"))
    if not progressive and image.mode in ("RGB", "L") and not _grey_corner(rgb):
        return
    end = _jpeg_end(data)
    if end is None:
        return  # no end-of-image marker after the scans: Pillow has judged it already
    if _decode_plain(data) != _decode_plain(data[:end] + _JPEG_FILLER + data[end:]):
        raise ScanError(
            f"{path}: truncated or corrupt JPEG data (the picture's data ends before the "
            "picture does; the rest would come out grey or blurred)"
        )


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


def _check_png_complete(data: bytes, path: Path) -> None:
    """Refuse a PNG whose image data holds fewer rows than its header says.

    Pillow fills the rows a short zlib stream lacks with black without an error. The IDAT
    chunks are inflated here (into nothing: only the length is counted, and at most the
    header's size plus one chunk is inflated) and checked against the header's size.

    Raises
    ------
    ScanError
        The data is shorter than the header says ("truncated or corrupt") or is not a valid
        zlib stream ("corrupt").
    """
    header = _png_header(data)
    if header is None:
        return  # not plain enough to check here; Pillow's own checks apply
    width, height, expected, chunks = header
    inflater = zlib.decompressobj()
    produced = 0
    try:
        for chunk in chunks:
            buffer: bytes | memoryview = chunk
            while buffer and produced <= expected:
                produced += len(inflater.decompress(buffer, 1 << 20))
                buffer = inflater.unconsumed_tail
            if produced > expected or inflater.eof:
                break
        else:
            produced += len(inflater.flush())
    except zlib.error as exc:
        raise ScanError(f"{path}: corrupt PNG image data ({_one_line(exc)})") from exc
    if produced < expected:
        raise ScanError(
            f"{path}: truncated or corrupt PNG (its header says {width} x {height} px, its "
            f"image data holds {100 * produced / expected:.0f} % of that)"
        )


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


def _scan(rgb: NDArray[np.uint8], image: Image.Image, data: bytes, path: Path, depth: int) -> Scan:
    """The Scan of decoded pixels ``rgb`` (not yet oriented) of the opened file ``image``."""
    exif_tags, orientation = _exif(image)
    rgb = _orient(rgb, orientation)
    dpi = _dpi(image)
    if dpi is not None and orientation in (5, 6, 7, 8):
        dpi = (dpi[1], dpi[0])
    rgb.setflags(write=False)
    return Scan(
        rgb=rgb,
        path=path,
        dpi=dpi,
        size_px=(rgb.shape[0], rgb.shape[1]),
        sha256=hashlib.sha256(data).hexdigest(),
        format=image.format,
        exif=MappingProxyType(exif_tags),
        bit_depth=depth,
    )


def _decode_jpeg_fast(image: Image.Image, data: bytes, depth: int) -> NDArray[np.uint8] | None:
    """A complete 8-bit RGB or grey baseline/progressive JPEG decoded by OpenCV, else None.

    Pillow's decoder is as fast, but handing its pixels to numpy costs as much again as the
    decoding (``tobytes``); OpenCV decodes straight into an array. Both wrap libjpeg(-turbo)
    with the same settings (islow IDCT, fancy upsampling), so the pixels are identical. Only
    a stream that ends with its End-Of-Image marker takes this path: OpenCV fills a truncated
    one with grey instead of failing, so those (and anything OpenCV cannot decode) are left
    to Pillow, which reports them.
    """
    if image.format != "JPEG" or image.mode not in ("RGB", "L") or depth != 8:
        return None
    if not data[-64:].rstrip(b"\x00\r\n ").endswith(b"\xff\xd9"):
        return None
    flags = cv2.IMREAD_IGNORE_ORIENTATION | (
        cv2.IMREAD_COLOR_RGB if image.mode == "RGB" else cv2.IMREAD_GRAYSCALE
    )
    with _QUIET:
        decoded = cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    if decoded is None or decoded.shape[:2] != (image.height, image.width):
        return None
    array = np.asarray(decoded, dtype=np.uint8)
    if array.ndim == 2:
        array = np.asarray(cv2.cvtColor(array, cv2.COLOR_GRAY2RGB), dtype=np.uint8)
    return array


class _QuietLibjpeg:
    """While any thread is inside, file descriptor 2 goes to a temporary file.

    OpenCV's libjpeg prints its warnings ("Corrupt JPEG data: ...", "Premature end of JPEG
    file") straight to the process's stderr; the reader turns what they mean into its own
    message instead (:func:`_check_jpeg_complete`). When the last thread leaves, stderr is
    put back and whatever else was written meanwhile (by other threads) is passed on;
    libjpeg's lines are dropped. Re-entrant across threads (a reference count), so two
    decodes still overlap.
    """

    #: How libjpeg's warning and trace lines begin.
    _LIBJPEG = re.compile(
        rb"(Corrupt JPEG data|Premature end of JPEG file|Invalid SOS parameters|"
        rb"Inconsistent progression sequence|Warning: unknown JFIF revision|"
        rb"Application transferred too|Unsupported marker type|Invalid JPEG file structure)"
    )

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth = 0
        self._saved: int | None = None
        self._sink: Any = None

    def __enter__(self) -> None:
        with self._lock:
            if self._depth == 0:
                self._redirect()
            self._depth += 1

    def __exit__(self, *_: object) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._restore()

    def _redirect(self) -> None:
        try:
            with contextlib.suppress(Exception):
                sys.stderr.flush()
            sink = tempfile.TemporaryFile()  # noqa: SIM115 - kept open until _restore
            try:
                saved = os.dup(2)
                os.dup2(sink.fileno(), 2)
            except OSError:
                sink.close()
                raise
        except OSError:  # no stderr to redirect (or no temp dir): decode as before
            return
        self._saved, self._sink = saved, sink

    def _restore(self) -> None:
        saved, sink = self._saved, self._sink
        self._saved = self._sink = None
        if saved is None or sink is None:
            return
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        try:
            os.dup2(saved, 2)
        finally:
            os.close(saved)
        with sink:
            sink.seek(0)
            text = sink.read(1 << 20)
        kept = b"".join(
            line for line in text.splitlines(keepends=True) if not self._LIBJPEG.match(line)
        )
        if kept:
            with contextlib.suppress(OSError):
                os.write(2, kept)


_QUIET: Final = _QuietLibjpeg()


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


def _decode_16bit_colour(data: bytes, path: Path) -> NDArray[np.uint8]:
    """Decode 16-bit RGB(A) with OpenCV (which keeps all 16 bits) and scale to 8 bits."""
    buffer = np.frombuffer(data, np.uint8)
    decoded = cv2.imdecode(buffer, cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH)
    if decoded is None or decoded.ndim not in (2, 3):
        raise ScanError(f"{path}: corrupt 16-bit image data (OpenCV could not decode it)")
    array = np.asarray(decoded)
    if array.ndim == 3 and array.shape[2] == 3:
        array = array[..., ::-1]
    elif array.ndim == 3 and array.shape[2] == 4:
        array = array[..., [2, 1, 0, 3]]
    return _array_to_rgb(array, path)


def _pil_to_rgb(image: Image.Image, path: Path) -> NDArray[np.uint8]:
    """Any Pillow mode to (H, W, 3) uint8, alpha composited on white."""
    mode = image.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N", "I", "F"):
        return _array_to_rgb(np.asarray(image), path)
    if mode == "P" and "transparency" not in image.info:
        image = image.convert("RGB")  # an opaque palette: nothing to composite
    elif mode == "P" or mode == "PA" or mode == "LA" or mode == "La" or mode == "RGBa":
        image = image.convert("RGBA")
    elif mode not in ("RGB", "RGBA", "L", "1"):
        image = image.convert("RGB")  # CMYK, YCbCr, LAB, HSV, ...
    return _array_to_rgb(np.asarray(image), path)


def _array_to_rgb(array: NDArray[Any], source: Path | str) -> NDArray[np.uint8]:
    """(H, W), (H, W, 1|2|3|4) arrays of any common dtype to (H, W, 3) uint8 on white."""
    if array.ndim == 2:
        array = array[:, :, np.newaxis]
    if array.ndim != 3 or array.shape[2] not in (1, 2, 3, 4):
        raise ScanError(f"{source}: unusable image array of shape {array.shape}")
    if array.shape[0] == 0 or array.shape[1] == 0:
        raise ScanError(f"{source}: zero-size image ({array.shape[1]} x {array.shape[0]} px)")
    if array.dtype == np.uint8 and array.shape[2] in (2, 4) and bool(array[:, :, -1].min() == 255):
        array = array[:, :, :-1]  # opaque everywhere: compositing would change nothing
    if array.dtype == np.uint8 and array.shape[2] in (1, 3):  # the common case, no arithmetic
        plain = np.repeat(array, 3, axis=2) if array.shape[2] == 1 else array
        return np.ascontiguousarray(plain, dtype=np.uint8).copy()
    unit = _to_unit_float(array, source)
    channels = unit.shape[2]
    if channels in (2, 4):  # composite on white: c * alpha + 1 * (1 - alpha)
        alpha = unit[:, :, -1:]
        colour = unit[:, :, :-1]
        unit = colour * alpha + (1.0 - alpha)
    if unit.shape[2] == 1:
        unit = np.repeat(unit, 3, axis=2)
    out: NDArray[np.uint8] = np.rint(unit * 255.0).astype(np.uint8)
    return np.ascontiguousarray(out)


def _to_unit_float(array: NDArray[Any], source: Path | str) -> NDArray[np.float32]:
    """Samples scaled to [0, 1] by the full range of their dtype."""
    dtype = array.dtype
    if dtype == np.bool_:
        return array.astype(np.float32)
    if dtype == np.uint8:
        return array.astype(np.float32) / 255.0
    if dtype == np.uint16 or dtype == np.dtype(">u2") or dtype == np.dtype("<u2"):
        return array.astype(np.float32) / 65535.0
    if np.issubdtype(dtype, np.integer):
        # Pillow's "I" mode (int32) holds 16-bit PNG/TIFF greyscale; wider data by its range.
        top = float(array.max(initial=0))
        full = 65535.0 if top <= 65535 else float(np.iinfo(dtype).max)
        return np.clip(array.astype(np.float64) / full, 0.0, 1.0).astype(np.float32)
    if np.issubdtype(dtype, np.floating):
        if not np.all(np.isfinite(array)):
            raise ScanError(f"{source}: image holds NaN or infinite samples")
        unit: NDArray[np.float32] = np.clip(array, 0.0, 1.0).astype(np.float32)
        return unit
    raise ScanError(f"{source}: unsupported image dtype {dtype}")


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


# --------------------------------------------------------------------------------------------
# Arrays


def _scan_from_array(array: NDArray[Any]) -> Scan:
    rgb = _array_to_rgb(np.asarray(array), "<array>")
    if rgb.shape[0] * rgb.shape[1] > MAX_PIXELS:
        raise ScanError(f"<array>: image too large ({rgb.shape[1]} x {rgb.shape[0]} px)")
    digest = hashlib.sha256()
    digest.update(repr(rgb.shape).encode())
    digest.update(rgb.tobytes())
    rgb.setflags(write=False)
    depth = 16 if array.dtype in (np.uint16,) else 1 if array.dtype == np.bool_ else 8
    return Scan(
        rgb=rgb,
        path=None,
        dpi=None,
        size_px=(rgb.shape[0], rgb.shape[1]),
        sha256=digest.hexdigest(),
        format=None,
        exif=MappingProxyType({}),
        bit_depth=depth,
    )
