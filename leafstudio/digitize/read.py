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

import hashlib
import io
import os
import stat
import warnings
import zlib
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, TypeVar

import cv2
import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageFile, UnidentifiedImageError

from leafstudio._checks import read_capped
from leafstudio.digitize._file_checks import (
    _JPEG_FILLER,
    MAX_FILE_BYTES,
    MAX_PIXELS,
    _decode_plain,
    _file_kind,
    _grey_corner,
    _jpeg_end,
    _limit,
    _one_line,
    _png_header,
    _size,
    _too_large,
    _unreadable,
)
from leafstudio.digitize._jpeg import _QUIET, _REDUCED, _decode_reduced, _jpeg_header
from leafstudio.digitize._tags import _bit_depth, _dpi, _exif, _orient
from leafstudio.digitize.imaging import as_rgb8

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_PIXELS",
    "Scan",
    "ScanError",
    "read_scan",
    "read_scan_staged",
]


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
            data = read_capped(file, opened.st_size, MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ScanError(f"{path}: cannot be read ({exc.strerror or exc})") from exc
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise ScanError(f"{path}: file too large (over {_size(MAX_FILE_BYTES)}; {_limit()})")
    if not data:
        raise ScanError(f"{path}: empty file (0 bytes)")
    return data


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
    """:func:`~leafstudio.digitize.imaging.as_rgb8` of `array` (a copy), its errors a ScanError."""
    try:
        rgb = as_rgb8(array)
    except ValueError as exc:
        raise ScanError(f"{source}: {exc}") from exc
    return rgb.copy() if np.shares_memory(rgb, array) else rgb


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
