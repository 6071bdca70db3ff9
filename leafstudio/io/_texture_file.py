"""The leaf model's texture: a PNG, embedded as a data URI or in a content-named file beside it.

Writing: :func:`encode_png` gives deterministic bytes, :func:`data_uri` the embedded form and
:func:`write_external_texture` the external file ``NAME.texture-<16 hex of its sha256>.png``
(created, or reused when it holds exactly those bytes; never overwritten). Reading:
:func:`read_texture` checks the ``"texture"`` object, reads the PNG (an external one only as a
regular file inside the model's folder, at most :data:`MAX_TEXTURE_FILE_BYTES`), refuses it from
its header above :data:`MAX_TEXTURE_SIDE_PX` / :data:`MAX_TEXTURE_PIXELS` before decoding, and
checks its sha256 and size against the document.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import io
import os
import re
import struct
import zlib
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from leafstudio.io._atomic import remove_stale_temps, write_new
from leafstudio.io._errors import LeafModelError
from leafstudio.io._reader import Reader
from leafstudio.io._regular_file import NotRegularError, holds, read_bounded

__all__ = [
    "DATA_URI_PREFIX",
    "MAX_TEXTURE_FILE_BYTES",
    "MAX_TEXTURE_PIXELS",
    "MAX_TEXTURE_SIDE_PX",
    "PNG_COMPRESS_LEVEL",
    "TEXTURE_NAME",
    "data_uri",
    "encode_png",
    "png_size",
    "read_texture",
    "remove_texture_temps",
    "write_external_texture",
]

#: External texture files larger than this are refused before reading.
MAX_TEXTURE_FILE_BYTES = 256 * 1024 * 1024
#: Largest texture side accepted, in pixels (read from the PNG header, before decoding).
MAX_TEXTURE_SIDE_PX = 16384
#: Largest texture accepted, in pixels (2**28: 1 GiB as RGBA), checked like the side.
MAX_TEXTURE_PIXELS = 2**28
#: The prefix of an embedded texture's data URI.
DATA_URI_PREFIX = "data:image/png;base64,"
#: How an external texture file is named: ``NAME.texture-<16 hex of the PNG's sha256>.png``.
TEXTURE_NAME = "{stem}.texture-{digest}.png"


# ---------------------------------------------------------------------------------------------
# writing


#: The zlib level of the texture PNG: lossless at any level; 1 is the fastest that compresses
#: well (with the "Up" filter, smaller than the previous default-filtered level-1 files).
PNG_COMPRESS_LEVEL = 1
#: Rows of the texture filtered and compressed at a time (bounds the encoder's extra memory).
_PNG_BLOCK_ROWS = 256
#: Largest IDAT chunk written, in bytes (the PNG limit is 2**31 - 1).
_PNG_MAX_CHUNK = 2**30


def encode_png(rgba: NDArray[np.uint8]) -> bytes:
    """PNG bytes of an RGBA texture (lossless; deterministic: the same pixels, the same bytes).

    An ``(h, w, 4)`` ``uint8`` array with ``h, w >= 1`` is written as 8-bit RGBA, every row
    with the "Up" filter (its difference from the row above, the first row unfiltered),
    deflated at :data:`PNG_COMPRESS_LEVEL`; anything else goes through Pillow as an RGBA
    image. Decoding gives back exactly `rgba`.
    """
    pixels = np.ascontiguousarray(rgba)
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] != 4 or not pixels.size:
        buffer = io.BytesIO()
        Image.fromarray(pixels, mode="RGBA").save(
            buffer, format="PNG", compress_level=PNG_COMPRESS_LEVEL, optimize=False
        )
        return buffer.getvalue()
    h, w = pixels.shape[:2]
    header = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)  # 8-bit RGBA, no interlace
    data = _up_filtered_deflate(pixels.reshape(h, w * 4))
    chunks = [_png_chunk(b"IHDR", header)]
    chunks += [
        _png_chunk(b"IDAT", data[i : i + _PNG_MAX_CHUNK])
        for i in range(0, len(data), _PNG_MAX_CHUNK)
    ]
    chunks.append(_png_chunk(b"IEND", b""))
    return b"\x89PNG\r\n\x1a\n" + b"".join(chunks)


def _up_filtered_deflate(rows: NDArray[np.uint8]) -> bytes:
    """The zlib stream of PNG scanlines `rows` (one per row), each with the "Up" filter."""
    h, n = rows.shape
    compressor = zlib.compressobj(PNG_COMPRESS_LEVEL)
    parts: list[bytes] = []
    for start in range(0, h, _PNG_BLOCK_ROWS):
        stop = min(start + _PNG_BLOCK_ROWS, h)
        lines = np.empty((stop - start, n + 1), dtype=np.uint8)
        lines[:, 0] = 2  # "Up": each byte minus the one above it, modulo 256
        low = max(start, 1)
        np.subtract(rows[low:stop], rows[low - 1 : stop - 1], out=lines[low - start :, 1:])
        if not start:
            lines[0, 0] = 0  # the image's first row: no filter
            lines[0, 1:] = rows[0]
        parts.append(compressor.compress(lines.data))
    parts.append(compressor.flush())
    return b"".join(parts)


def _png_chunk(kind: bytes, payload: bytes) -> bytes:
    """One PNG chunk: length, type, payload and the CRC of type and payload."""
    return (
        struct.pack(">I", len(payload))
        + kind
        + payload
        + struct.pack(">I", zlib.crc32(payload, zlib.crc32(kind)))
    )


def data_uri(png: bytes) -> str:
    """The embedded form of the PNG bytes `png`: :data:`DATA_URI_PREFIX` and their base64."""
    return DATA_URI_PREFIX + base64.b64encode(png).decode("ascii")


def write_external_texture(target: Path, folder: Path, png: bytes, digest: str) -> str:
    """Create (or reuse, if byte-identical) the content-named texture; return its name.

    `target` is the model file, `folder` its folder and `digest` the hex sha256 of `png`. The
    name holds 16 hex digits of the digest, or all 64 when a different file has the short name.

    Raises
    ------
    LeafModelError
        When both names are taken by files with other content (they are not overwritten).
    OSError
        When the file cannot be written.
    """
    for length in (16, 64):
        name = TEXTURE_NAME.format(stem=target.stem, digest=digest[:length])
        texture_path = folder / name
        if write_new(texture_path, png) or holds(texture_path, png):
            return name
    raise LeafModelError(
        f"{target}: {TEXTURE_NAME.format(stem=target.stem, digest=digest[:16])} (and its "
        "long form) already exist with other content; they are not overwritten"
    )


def remove_texture_temps(target: Path) -> list[Path]:
    """Remove what killed saves of the model `target` left of its external textures.

    A save killed while writing ``NAME.texture-<hex>.png`` leaves that file's hidden temporary
    (:func:`~leafstudio.io._atomic.temp_pattern`); a later save writes that very name only if
    its texture is the same, so the leftover is looked for under every texture name of the
    model. Only temporaries no live writer holds are removed (see ``remove_stale_temps``).
    """
    texture_name = re.compile(
        r"\." + re.escape(target.stem) + r"\.texture-(?:[0-9a-f]{16}|[0-9a-f]{64})\.png\."
    )
    folder = target.parent if str(target.parent) else Path(".")
    try:
        names = {entry.name for entry in os.scandir(folder)}
    except OSError:
        return []
    removed: list[Path] = []
    for texture in sorted({n[1 : n.index(".png.") + 4] for n in names if texture_name.match(n)}):
        removed += remove_stale_temps(folder / texture)
    return removed


# ---------------------------------------------------------------------------------------------
# reading


def read_texture(
    reader: Reader, value: Any, folder: Path, version: int
) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """The ``"texture"`` object `value` of a file in `folder`: (RGBA pixels, origin_px).

    Version 1 embeds the PNG as ``png_base64``, version 2 as ``data_uri``; either may name an
    external ``path`` instead.

    Raises
    ------
    LeafModelError
        Naming the field: wrong keys or types, sizes out of range, a path that is absolute or
        leaves `folder`, a missing, irregular or too large file, bad base64, not a PNG, a PNG
        header announcing too many pixels (not decoded), a sha256 or a size that does not match.
    """
    t, inline = _texture_object(reader, value, version)
    h, w = _size_px(reader, t["size_px"])
    origin = _origin_px(reader, t["origin_px"])
    digest = _sha256(reader, t)
    if "path" in t:
        where = "texture.path"
        name = reader.text(t["path"], where)
        assert name is not None
        data = _read_texture_file(reader, _contained(reader, name, folder, where), name, where)
    else:
        where = f"texture.{inline}"
        data = _inline_bytes(reader, t[inline], where, version)
    _check_png(reader, data, where, digest, (h, w))
    rgba = _decode_png(reader, data, where)
    if rgba.shape[:2] != (h, w):
        raise reader.error(
            where, f"the image is {rgba.shape[0]}x{rgba.shape[1]}, texture.size_px says {h}x{w}"
        )
    return rgba, origin


def _texture_object(reader: Reader, value: Any, version: int) -> tuple[dict[str, Any], str]:
    """The texture object, checked to name exactly one source, and its inline key's name."""
    if version == 1:
        inline = "png_base64"
        t = reader.obj(value, "texture", ("size_px", "origin_px"), ("path", inline))
    else:
        inline = "data_uri"
        t = reader.obj(value, "texture", ("size_px", "origin_px"), ("sha256", "path", inline))
    if ("path" in t) == (inline in t):
        raise reader.error("texture", f'needs exactly one of "path" and "{inline}"')
    return t, inline


def _size_px(reader: Reader, size: Any) -> tuple[int, int]:
    """``texture.size_px``: (rows, cols) within the side and pixel limits."""
    if not isinstance(size, list) or len(size) != 2:
        raise reader.error("texture.size_px", "must be a list [rows, cols]")
    h = reader.integer(size[0], "texture.size_px[0]", minimum=1, maximum=MAX_TEXTURE_SIDE_PX)
    w = reader.integer(size[1], "texture.size_px[1]", minimum=1, maximum=MAX_TEXTURE_SIDE_PX)
    if h * w > MAX_TEXTURE_PIXELS:
        raise reader.error("texture.size_px", f"{h}x{w} is more than {MAX_TEXTURE_PIXELS} pixels")
    return h, w


def _origin_px(reader: Reader, origin: Any) -> tuple[int, int]:
    """``texture.origin_px``: (row, col), each within +-2**31."""
    if not isinstance(origin, list) or len(origin) != 2:
        raise reader.error("texture.origin_px", "must be a list [row, col]")
    r0 = reader.integer(origin[0], "texture.origin_px[0]", minimum=-(2**31), maximum=2**31)
    c0 = reader.integer(origin[1], "texture.origin_px[1]", minimum=-(2**31), maximum=2**31)
    return r0, c0


def _sha256(reader: Reader, t: dict[str, Any]) -> str | None:
    """``texture.sha256`` (64 lower-case hex digits), or None when absent."""
    if "sha256" not in t:
        return None
    digest = reader.text(t["sha256"], "texture.sha256")
    if digest is None or not re.fullmatch(r"[0-9a-f]{64}", digest):
        raise reader.error("texture.sha256", "must be 64 lower-case hex digits")
    return digest


def _inline_bytes(reader: Reader, value: Any, where: str, version: int) -> bytes:
    """The bytes of an embedded texture: base64, after the data URI prefix from version 2."""
    encoded = reader.text(value, where)
    assert encoded is not None
    if version >= 2:
        if not encoded.startswith(DATA_URI_PREFIX):
            raise reader.error(where, f"must start with {DATA_URI_PREFIX!r}")
        encoded = encoded[len(DATA_URI_PREFIX) :]
    try:
        return base64.b64decode(encoded, validate=True)
    except (ValueError, binascii.Error):
        raise reader.error(where, "not valid base64") from None


def _check_png(
    reader: Reader, data: bytes, where: str, digest: str | None, size_px: tuple[int, int]
) -> None:
    """Check a PNG from its header (before decoding: a bomb is refused), its hash and size."""
    h, w = size_px
    header_h, header_w = png_size(data)
    if header_h is None or header_w is None:
        raise reader.error(where, "unreadable texture image (not a PNG)")
    if max(header_h, header_w) > MAX_TEXTURE_SIDE_PX or header_h * header_w > MAX_TEXTURE_PIXELS:
        raise reader.error(
            where,
            f"the PNG header says {header_h}x{header_w} pixels, more than a texture may have "
            f"({MAX_TEXTURE_SIDE_PX} a side, {MAX_TEXTURE_PIXELS} in all); not decoded",
        )
    if digest is not None and hashlib.sha256(data).hexdigest() != digest:
        raise reader.error(where, "the PNG's bytes do not match texture.sha256")
    if (header_h, header_w) != (h, w):
        raise reader.error(
            where, f"the image is {header_h}x{header_w}, texture.size_px says {h}x{w}"
        )


def _read_texture_file(reader: Reader, file: Path, name: str, where: str) -> bytes:
    """An external texture's bytes: a regular file of at most MAX_TEXTURE_FILE_BYTES."""
    try:
        data = read_bounded(file, MAX_TEXTURE_FILE_BYTES)
    except FileNotFoundError:
        raise reader.error(where, f"texture file {name!r} not found beside the model") from None
    except NotRegularError:
        raise reader.error(where, f"{name!r} is not a regular file") from None
    except OSError as error:
        raise reader.error(where, f"cannot read {name!r} ({error.strerror or error})") from error
    if data is None:
        raise reader.error(
            where, f"texture file {name!r} is larger than {MAX_TEXTURE_FILE_BYTES} bytes"
        )
    return data


def png_size(data: bytes) -> tuple[int | None, int | None]:
    """(rows, cols) from a PNG's IHDR chunk, without decoding; (None, None) if not a PNG."""
    if len(data) < 24 or data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        return None, None
    width, height = struct.unpack(">II", data[16:24])
    return height, width


def _contained(reader: Reader, name: str, folder: Path, where: str) -> Path:
    """`name` as a file inside `folder`, refusing absolute paths and escapes (``..``)."""
    if not name or "\x00" in name:
        raise reader.error(where, "must be a file name")
    pure = PurePosixPath(name.replace("\\", "/"))
    if pure.is_absolute() or Path(name).is_absolute() or re.match(r"^[A-Za-z]:", name):
        raise reader.error(where, f"must be relative to the model's folder, got {name!r}")
    if ".." in pure.parts:
        raise reader.error(where, f"must stay inside the model's folder, got {name!r}")
    candidate = (folder / Path(*pure.parts)).resolve()
    root = folder.resolve()
    if root != candidate and root not in candidate.parents:
        raise reader.error(where, f"must stay inside the model's folder, got {name!r}")
    return candidate


def _decode_png(reader: Reader, data: bytes, where: str) -> NDArray[np.uint8]:
    Image.MAX_IMAGE_PIXELS = MAX_TEXTURE_SIDE_PX * MAX_TEXTURE_SIDE_PX
    try:
        with Image.open(io.BytesIO(data)) as image:
            if image.format != "PNG":
                raise reader.error(where, f"the texture must be a PNG, got {image.format}")
            image.load()
            rgba = np.asarray(image.convert("RGBA"), dtype=np.uint8)
    except LeafModelError:
        raise
    except (UnidentifiedImageError, OSError, ValueError, Image.DecompressionBombError) as error:
        raise reader.error(where, f"unreadable texture image ({error})") from None
    return rgba
