"""JPEG decoding helpers of :mod:`leafstudio.digitize.read`: reduced copies, quiet libjpeg.

:func:`_jpeg_header` tells whether a JPEG can be decoded as it lies (and so at 1/2, 1/4
or 1/8 scale by :func:`_decode_reduced`, for :func:`~leafstudio.digitize.read.read_scan_staged`);
:data:`_QUIET` keeps OpenCV's libjpeg warnings off the process's stderr while it decodes.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import sys
import tempfile
import threading
import warnings
from typing import Any, Final

import cv2
import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageFile

from leafstudio.digitize._file_checks import MAX_PIXELS
from leafstudio.digitize._tags import _bit_depth, _exif

__all__ = [
    "_QUIET",
    "_REDUCED",
    "_decode_reduced",
    "_jpeg_header",
]

#: ``cv2.imdecode`` flags of the scales a JPEG can be decoded at (colour, grey).
_REDUCED: Final[dict[int, tuple[int, int]]] = {
    2: (cv2.IMREAD_REDUCED_COLOR_2, cv2.IMREAD_REDUCED_GRAYSCALE_2),
    4: (cv2.IMREAD_REDUCED_COLOR_4, cv2.IMREAD_REDUCED_GRAYSCALE_4),
    8: (cv2.IMREAD_REDUCED_COLOR_8, cv2.IMREAD_REDUCED_GRAYSCALE_8),
}


def _jpeg_header(data: bytes) -> tuple[tuple[int, int], bool] | None:
    """``((H, W), grey)`` of a JPEG that the reader decodes as it lies, else None.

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


class _QuietLibjpeg:
    """While any thread is inside, file descriptor 2 goes to a temporary file.

    OpenCV's libjpeg prints its warnings ("Corrupt JPEG data: ...", "Premature end of JPEG
    file") straight to the process's stderr; the reader turns what they mean into its own
    message instead (``read._check_jpeg_complete``). When the last thread leaves, stderr is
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
