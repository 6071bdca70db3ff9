"""The leaf model file, version 2: one self-contained JSON (version-1 two-file models load too).

``docs/leaf-model.md`` documents the format; ``leaf-model.schema.json`` beside this module is
its JSON Schema. The promises:

- **One file, replaced atomically.** By default the texture is embedded in the JSON as a PNG
  data URI (glTF's embedded form); the document goes to a temporary file in the same folder,
  is flushed, fsynced and renamed over the old one. A reader, a second writer or a crash at any
  moment sees the old complete model or the new one, never a mixture.
- **Nothing is deleted.** An external texture (``texture="external"``, for very large ones) is
  written under a content-hash name, ``NAME.texture-<16 hex of its sha256>.png``, is never
  overwritten (an existing file of that name is reused only when it holds exactly those bytes)
  and is never deleted; no save deletes any file except the hidden temporary files of earlier
  killed saves to the same name (``.NAME.<host>-<pid>.<random>.lstmp``).
- **Round trip.** ``save -> load -> save`` writes byte-identical JSON (floats in their shortest
  round-tripping form, a fixed key order and layout), and every model that loads can be saved.
- **Loading checks everything, bounded** and raises :class:`LeafModelError` naming the file and
  the JSON path of the field: ``leaf.json: motion.x.hurst: must be in (0, 1), got 1.5``. Only
  regular files are opened, the file and the texture are size-capped, a texture's size is read
  from its PNG header and refused above :data:`MAX_TEXTURE_SIDE_PX` /
  :data:`MAX_TEXTURE_PIXELS` before any decoding, and duplicate keys are errors.

Unknown keys are errors (a misspelt key must not be silently ignored), except inside the
top-level ``"extras"`` object, which is free-form JSON (finite numbers, nested at most
:data:`MAX_EXTRAS_DEPTH` deep), kept on load and written back unchanged.
"""

from __future__ import annotations

import base64
import binascii
import contextlib
import hashlib
import io
import json
import math
import os
import re
import stat
import struct
from collections.abc import Iterator
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from leafstudio import __version__
from leafstudio.io._atomic import atomic_write, write_new
from leafstudio.model import (
    LaminaMesh,
    Landmarks,
    LeafFrame,
    LeafModel,
    LeafWarning,
    Measurements,
    Petiole,
    ScaleInfo,
    SourceScan,
)
from leafstudio.motion import MotionDictError, MotionParams, motion_from_dict, motion_to_dict

FORMAT = "leafstudio.leaf"
#: The version :func:`save_leaf` writes.
VERSION = 2
#: The versions :func:`load_leaf` reads.
READABLE_VERSIONS = (1, 2)
#: Files larger than this are refused before parsing (a leaf model is a few MB at most).
MAX_FILE_BYTES = 256 * 1024 * 1024
#: External texture files larger than this are refused before reading.
MAX_TEXTURE_FILE_BYTES = 256 * 1024 * 1024
#: Largest texture side accepted, in pixels (read from the PNG header, before decoding).
MAX_TEXTURE_SIDE_PX = 16384
#: Largest texture accepted, in pixels (2**28: 1 GiB as RGBA), checked like the side.
MAX_TEXTURE_PIXELS = 2**28
#: How deep ``extras`` may nest (objects and lists), so that what loads can be saved.
MAX_EXTRAS_DEPTH = 64
#: Most warnings a model may carry (the digitiser gives a handful at most).
MAX_WARNINGS = 64
#: The prefix of an embedded texture's data URI.
DATA_URI_PREFIX = "data:image/png;base64,"
#: How an external texture file is named: ``NAME.texture-<16 hex of the PNG's sha256>.png``.
TEXTURE_NAME = "{stem}.texture-{digest}.png"

TextureMode = Literal["embedded", "external"]


def schema() -> dict[str, Any]:
    """The format's JSON Schema (``leaf-model.schema.json``, shipped in the package)."""
    text = (resources.files("leafstudio.io") / "leaf-model.schema.json").read_text("utf-8")
    result: dict[str, Any] = json.loads(text)
    return result


#: Integers in arrays must fit a signed 64-bit integer (what the arrays hold).
_INT64 = 2**63


def _digits(value: int) -> str:
    """A huge integer, said briefly (a 400-digit number is not worth echoing)."""
    if abs(value) < 10**30:
        return str(value)
    digits = int(abs(value).bit_length() * math.log10(2)) + 1  # str() refuses 4,300+ digits
    return f"a number of about {digits} digits"


class LeafModelError(ValueError):
    """A leaf model file that cannot be read or written; the message names file and field."""


# ---------------------------------------------------------------------------------------------
# writing


def model_to_json(model: LeafModel, folder: Path, texture: dict[str, Any]) -> dict[str, Any]:
    """The JSON document of `model` (paths relative to `folder`)."""
    source_path = model.source.path
    if source_path is not None:
        source_path = _relative_posix(Path(source_path), folder)
    m = model.measurements
    marks = model.landmarks
    return {
        "format": FORMAT,
        "version": VERSION,
        "generator": f"leafstudio {__version__}",
        "source": {
            "path": source_path,
            "size_px": list(model.source.size_px),
            "sha256": model.source.sha256,
        },
        "scale": {
            "px_per_cm": model.scale.px_per_cm,
            "source": model.scale.source,
            "note": model.scale.note,
        },
        "frame": {
            "base_px": list(model.frame.base_px),
            "axis_px": list(model.frame.axis_px),
            "px_per_cm": model.frame.px_per_cm,
        },
        "outline_cm": model.outline_cm.tolist(),
        "mesh": {
            "vertices_cm": model.mesh.vertices_cm.tolist(),
            "uv": model.mesh.uv.tolist(),
            "triangles": model.mesh.triangles.tolist(),
        },
        "petiole": {
            "present": model.petiole.present,
            "length_cm": model.petiole.length_cm,
            "base_radius_cm": model.petiole.base_radius_cm,
            "top_radius_cm": model.petiole.top_radius_cm,
            "slices": model.petiole.slices,
            "stacks": model.petiole.stacks,
            "centreline_cm": model.petiole.centreline_cm.tolist(),
        },
        "measurements": {
            "unit": m.unit,
            "blade_length": m.blade_length,
            "blade_width": m.blade_width,
            "tissue_area": m.tissue_area,
            "filled_area": m.filled_area,
            "perimeter": m.perimeter,
            "petiole_length": m.petiole_length,
        },
        "landmarks": {
            "contour_px": marks.contour_px.tolist(),
            "polygon_px": marks.polygon_px.tolist(),
            "polygon_holes_px": [h.tolist() for h in marks.polygon_holes_px],
            "petiole_centreline_px": marks.petiole_centreline_px.tolist(),
            "junction_px": list(marks.junction_px),
            "base_px": list(marks.base_px),
            "tip_px": list(marks.tip_px),
            "midrib_px": marks.midrib_px.tolist(),
        },
        "motion": motion_to_dict(model.motion),
        "warnings": [{"code": w.code, "message": w.message} for w in model.warnings],
        "texture": texture,
    }


def encode_png(rgba: NDArray[np.uint8]) -> bytes:
    """PNG bytes of an RGBA texture (deterministic: the same pixels give the same bytes)."""
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba), mode="RGBA").save(
        buffer, format="PNG", compress_level=6, optimize=False
    )
    return buffer.getvalue()


def dumps(document: dict[str, Any]) -> str:
    """Serialise a document in the file's fixed layout (one array row per line)."""
    return _dump(document, 0) + "\n"


def _dump(value: Any, depth: int) -> str:
    pad = " " * (depth + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(k)}: {_dump(v, depth + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
    if isinstance(value, list):
        if not value:
            return "[]"
        if all(not isinstance(v, dict | list) for v in value):
            return "[" + ", ".join(_scalar(v) for v in value) + "]"
        return (
            "[\n" + ",\n".join(pad + _dump(v, depth + 1) for v in value) + "\n" + " " * depth + "]"
        )
    return _scalar(value)


def _scalar(value: Any) -> str:
    # the same text json.dumps gives, without its per-call overhead (files hold 1e5 numbers)
    if value is True:
        return "true"
    if value is False:
        return "false"
    if value is None:
        return "null"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise LeafModelError(f"cannot write a non-finite number ({value!r})")
        return float.__repr__(value)
    if isinstance(value, int):
        return int.__repr__(value)
    return json.dumps(value, ensure_ascii=False)


def save_leaf(
    model: LeafModel,
    path: str | os.PathLike[str],
    *,
    texture: TextureMode = "embedded",
    embed_texture: bool | None = None,
) -> None:
    """Write `model` to `path` atomically, in format version 2.

    Parameters
    ----------
    model : LeafModel
        The leaf.
    path : path-like
        The ``.json`` file. It is replaced in one step: readers and a crash see the old
        complete model or the new one.
    texture : {"embedded", "external"}, keyword-only
        ``"embedded"`` (the default) puts the texture in the JSON as a PNG data URI, so the
        model is one self-contained file. ``"external"`` writes it beside the JSON as
        ``NAME.texture-<16 hex of its sha256>.png`` (for very large textures): a new file,
        never overwriting one (an existing file of that name is reused when it holds the same
        bytes) and never deleted by later saves.
    embed_texture : bool, optional, keyword-only
        The version-1 spelling: True means ``texture="embedded"``, False ``"external"``.

    Raises
    ------
    LeafModelError
        When the folder is missing or not writable, the disk is full, the texture exceeds
        :data:`MAX_TEXTURE_SIDE_PX` / :data:`MAX_TEXTURE_PIXELS`, ``extras`` holds what the
        format cannot (NaN, infinity, non-JSON values, nesting deeper than
        :data:`MAX_EXTRAS_DEPTH`), or the external texture's name is taken by a different
        file; the previous file at `path`, if any, is left as it was. No file other than the
        model (and, when external, its new texture) is created, and none is deleted except
        leftovers of killed saves to `path` (see :mod:`leafstudio.io._atomic`).
    """
    if embed_texture is not None:
        texture = "embedded" if embed_texture else "external"
    if texture not in ("embedded", "external"):
        raise LeafModelError(f'texture must be "embedded" or "external", got {texture!r}')
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise LeafModelError(f"{target}: folder {folder} does not exist")
    h, w = model.texture_rgba.shape[:2]
    if max(h, w) > MAX_TEXTURE_SIDE_PX or h * w > MAX_TEXTURE_PIXELS:
        raise LeafModelError(
            f"{target}: the texture is {h}x{w} pixels, more than a leaf model may hold "
            f"({MAX_TEXTURE_SIDE_PX} a side, {MAX_TEXTURE_PIXELS} in all)"
        )
    extras = getattr(model, "extras", None)
    if extras is not None:
        problem = _extras_problem(extras, "extras", 0)
        if problem is not None:
            raise LeafModelError(f"{target}: cannot save {problem[0]}: {problem[1]}")
    png = encode_png(model.texture_rgba)
    digest = hashlib.sha256(png).hexdigest()
    entry: dict[str, Any] = {
        "size_px": [h, w],
        "origin_px": list(model.texture_origin_px),
        "sha256": digest,
    }
    try:
        if texture == "embedded":
            entry["data_uri"] = DATA_URI_PREFIX + base64.b64encode(png).decode("ascii")
        else:
            entry["path"] = _write_external_texture(target, folder, png, digest)
        document = model_to_json(model, folder.resolve(), entry)
        if extras:
            document["extras"] = extras
        atomic_write(target, dumps(document).encode("utf-8"))
    except OSError as error:
        raise LeafModelError(f"{target}: could not save ({error.strerror or error})") from error


def _write_external_texture(target: Path, folder: Path, png: bytes, digest: str) -> str:
    """Create (or reuse, if byte-identical) the content-named texture; return its name."""
    for length in (16, 64):
        name = TEXTURE_NAME.format(stem=target.stem, digest=digest[:length])
        texture_path = folder / name
        if write_new(texture_path, png) or _holds(texture_path, png):
            return name
    raise LeafModelError(
        f"{target}: {TEXTURE_NAME.format(stem=target.stem, digest=digest[:16])} (and its "
        "long form) already exist with other content; they are not overwritten"
    )


def _holds(path: Path, data: bytes) -> bool:
    """Whether `path` is a regular file with exactly the bytes `data` (read at most that many)."""
    try:
        with _open_regular(path) as handle:
            return handle.read(len(data) + 1) == data
    except (OSError, _NotRegularError):
        return False


def _extras_problem(value: Any, where: str, depth: int) -> tuple[str, str] | None:
    """The JSON path and reason that `value` cannot be written as ``extras``, or None."""
    if depth > MAX_EXTRAS_DEPTH:
        return where, f"nested more than {MAX_EXTRAS_DEPTH} deep"
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                return where, f"keys must be strings, got {key!r}"
            problem = _extras_problem(item, f"{where}.{key}", depth + 1)
            if problem is not None:
                return problem
        return None
    if isinstance(value, list):
        for i, item in enumerate(value):
            problem = _extras_problem(item, f"{where}[{i}]", depth + 1)
            if problem is not None:
                return problem
        return None
    if isinstance(value, float):
        return None if math.isfinite(value) else (where, f"must be finite, got {value!r}")
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 13000:
        return where, "integer too large (more than 4000 digits)"
    if value is None or isinstance(value, bool | int | str):
        return None
    return where, f"not a JSON value ({type(value).__name__})"


def _relative_posix(path: Path, folder: Path) -> str:
    absolute = path if path.is_absolute() else Path.cwd() / path
    return PurePosixPath(Path(os.path.relpath(absolute.resolve(), folder))).as_posix()


# ---------------------------------------------------------------------------------------------
# reading


class _Reader:
    """Typed access to the parsed document with errors that name the file and JSON path."""

    def __init__(self, file: Path) -> None:
        self.file = file

    def error(self, where: str, message: str) -> LeafModelError:
        return LeafModelError(f"{self.file.name}: {where}: {message}")

    def obj(
        self, value: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.error(where, f"must be an object, got {_kind(value)}")
        for key in required:
            if key not in value:
                raise self.error(_join(where, key), "missing")
        allowed = set(required) | set(optional)
        for key in value:
            if key not in allowed:
                raise self.error(_join(where, key), "unknown key (see docs/leaf-model.md)")
        return value

    def number(
        self,
        value: Any,
        where: str,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
        nullable: bool = False,
    ) -> float | None:
        if value is None and nullable:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(where, f"must be a number, got {_kind(value)}")
        try:
            result = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise self.error(where, f"must be finite, got {_digits(int(value))}") from None
        if not math.isfinite(result):
            raise self.error(where, f"must be finite, got {value!r}")
        if minimum is not None and (result < minimum or (exclusive_minimum and result == minimum)):
            relation = ">" if exclusive_minimum else ">="
            raise self.error(where, f"must be {relation} {minimum:g}, got {value!r}")
        if maximum is not None and result > maximum:
            raise self.error(where, f"must be <= {maximum:g}, got {value!r}")
        return result

    def real(self, value: Any, where: str, **limits: Any) -> float:
        result = self.number(value, where, **limits)
        assert result is not None
        return result

    def integer(self, value: Any, where: str, *, minimum: int, maximum: int | None = None) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(where, f"must be an integer, got {_kind(value)}")
        if value < minimum or (maximum is not None and value > maximum):
            upper = "" if maximum is None else f" and <= {maximum}"
            raise self.error(where, f"must be >= {minimum}{upper}, got {value}")
        return value

    def text(self, value: Any, where: str, *, nullable: bool = False) -> str | None:
        if value is None and nullable:
            return None
        if not isinstance(value, str):
            raise self.error(where, f"must be a string, got {_kind(value)}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        if not isinstance(value, bool):
            raise self.error(where, f"must be true or false, got {_kind(value)}")
        return value

    def array(
        self, value: Any, where: str, width: int, *, min_rows: int = 0, integer: bool = False
    ) -> NDArray[Any]:
        """A list of `width`-long rows of finite numbers, as an (N, width) array."""
        if not isinstance(value, list):
            raise self.error(where, f"must be a list of [{width} numbers], got {_kind(value)}")
        if len(value) < min_rows:
            raise self.error(where, f"needs at least {min_rows} rows, got {len(value)}")
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != width:
                raise self.error(f"{where}[{i}]", f"must be a list of {width} numbers")
            for j, item in enumerate(row):
                if isinstance(item, bool) or not isinstance(item, int | float):
                    raise self.error(f"{where}[{i}][{j}]", f"must be a number, got {_kind(item)}")
                if integer and not isinstance(item, int):
                    raise self.error(f"{where}[{i}][{j}]", f"must be an integer, got {item!r}")
                if isinstance(item, int) and not -_INT64 <= item < _INT64:
                    raise self.error(f"{where}[{i}][{j}]", f"is out of range, got {_digits(item)}")
                if isinstance(item, float) and not math.isfinite(item):
                    raise self.error(f"{where}[{i}][{j}]", f"must be finite, got {item!r}")
        dtype = np.int64 if integer else np.float64
        return np.array(value, dtype=dtype).reshape(len(value), width)

    def point(self, value: Any, where: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(where, f"must be a list of 2 numbers, got {_kind(value)}")
        return (self.real(value[0], f"{where}[0]"), self.real(value[1], f"{where}[1]"))


def _join(where: str, key: str) -> str:
    return key if not where else f"{where}.{key}"


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"the string {value[:40]!r}"
    return repr(value)


@contextlib.contextmanager
def _section(reader: _Reader, where: str) -> Iterator[None]:
    """Turn a model constructor's ValueError into a LeafModelError at `where`."""
    try:
        yield
    except LeafModelError:
        raise
    except ValueError as error:
        raise reader.error(where, str(error)) from error


def load_leaf(path: str | os.PathLike[str]) -> LeafModel:
    """Read a leaf model file, checking every field.

    Parameters
    ----------
    path : path-like
        The ``.json`` file written by :func:`save_leaf` (or by hand, following
        ``docs/leaf-model.md``): format version 2, or a version-1 model (a JSON and a PNG
        beside it, or a ``png_base64`` texture).

    Returns
    -------
    LeafModel

    Raises
    ------
    LeafModelError
        Naming the file and the JSON path of the first problem found: not JSON, wrong format
        or a newer version, a duplicate key, a wrong type, NaN or infinity, a value out of
        range, a triangle indexing past the vertices, texture coordinates outside [0, 1], a
        missing or unreadable texture, a texture path that is absolute or leaves the model's
        folder, a file or texture that is not a regular file (a FIFO, a device) or too large, a
        PNG header announcing more than :data:`MAX_TEXTURE_SIDE_PX` a side or
        :data:`MAX_TEXTURE_PIXELS` in all (refused before decoding), or ``extras`` that could
        not be saved again (NaN, infinity, nesting deeper than :data:`MAX_EXTRAS_DEPTH`).
    """
    file = Path(path)
    reader = _Reader(file)
    document = _parse(file)
    top = reader.obj(
        document,
        "",
        (
            "format",
            "version",
            "source",
            "scale",
            "frame",
            "outline_cm",
            "mesh",
            "petiole",
            "measurements",
            "landmarks",
            "motion",
            "texture",
        ),
        ("generator", "extras", "warnings"),
    )
    if top["format"] != FORMAT:
        raise reader.error("format", f"not a LeafStudio leaf model (expected {FORMAT!r})")
    version = top["version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise reader.error("version", f"must be an integer, got {_kind(version)}")
    if version > VERSION:
        raise reader.error(
            "version",
            f"written by a newer LeafStudio (version {version}); this one reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}",
        )
    if version < 1:
        raise reader.error("version", f"must be >= 1, got {version}")
    if "generator" in top:
        reader.text(top["generator"], "generator")
    if "extras" in top:
        if not isinstance(top["extras"], dict):
            raise reader.error("extras", f"must be an object, got {_kind(top['extras'])}")
        problem = _extras_problem(top["extras"], "extras", 0)
        if problem is not None:
            raise reader.error(*problem)

    folder = file.parent
    source = _read_source(reader, top["source"], folder)
    scale = _read_scale(reader, top["scale"])
    frame = _read_frame(reader, top["frame"])
    outline = reader.array(top["outline_cm"], "outline_cm", 3, min_rows=3)
    mesh = _read_mesh(reader, top["mesh"])
    petiole = _read_petiole(reader, top["petiole"])
    measurements = _read_measurements(reader, top["measurements"])
    landmarks = _read_landmarks(reader, top["landmarks"])
    motion = _read_motion(reader, top["motion"])
    warnings = _read_warnings(reader, top.get("warnings", []))
    rgba, origin = _read_texture(reader, top["texture"], folder, version)
    with _section(reader, "measurements.unit"):
        model = LeafModel(
            outline_cm=outline,
            mesh=mesh,
            petiole=petiole,
            texture_rgba=rgba,
            measurements=measurements,
            scale=scale,
            source=source,
            landmarks=landmarks,
            frame=frame,
            motion=motion,
            texture_origin_px=origin,
            warnings=warnings,
        )
    if "extras" in top:
        object.__setattr__(model, "extras", top["extras"])
    return model


class _NotRegularError(Exception):
    """The path names a FIFO, a device, a socket or a folder, not a regular file."""


class _DuplicateKeyError(Exception):
    """A JSON object names a key twice."""


@contextlib.contextmanager
def _open_regular(path: Path) -> Iterator[io.BufferedReader]:
    """Open `path` for reading only if it is a regular file (a FIFO is never waited on).

    The type is checked before opening (``stat``) and again on the opened descriptor (a file
    swapped for a FIFO in between is refused too); ``O_NONBLOCK`` keeps the open itself from
    blocking on a FIFO.
    """
    if not stat.S_ISREG(os.stat(path).st_mode):
        raise _NotRegularError(str(path))
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise _NotRegularError(str(path))
        handle = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with handle:
        yield handle


def _read_bounded(path: Path, limit: int) -> bytes | None:
    """The bytes of the regular file `path`, or None when it holds more than `limit`."""
    with _open_regular(path) as handle:
        data = handle.read(limit + 1)
    return None if len(data) > limit else data


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise _DuplicateKeyError(key)
        result[key] = value
    return result


def _parse(file: Path) -> Any:
    try:
        raw = _read_bounded(file, MAX_FILE_BYTES)
    except FileNotFoundError:
        raise LeafModelError(f"{file.name}: no such file") from None
    except _NotRegularError:
        raise LeafModelError(f"{file.name}: not a regular file") from None
    except OSError as error:
        raise LeafModelError(f"{file.name}: cannot read ({error.strerror or error})") from error
    if raw is None:
        raise LeafModelError(
            f"{file.name}: too large (over {MAX_FILE_BYTES} bytes) for a leaf model"
        )
    if not raw:
        raise LeafModelError(f"{file.name}: empty file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise LeafModelError(f"{file.name}: not a text file (not UTF-8)") from None
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as error:
        raise LeafModelError(
            f"{file.name}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})"
        ) from None
    except _DuplicateKeyError as error:
        raise LeafModelError(
            f"{file.name}: duplicate key {str(error)[:60]!r} (each key may appear once per object)"
        ) from None
    except RecursionError:
        raise LeafModelError(f"{file.name}: not valid JSON (nested too deeply)") from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        reason = str(error)
        if "digits" in reason:
            reason = "a number of thousands of digits; no value of a leaf model needs that many"
        raise LeafModelError(f"{file.name}: not valid JSON ({reason})") from None


def _read_source(reader: _Reader, value: Any, folder: Path) -> SourceScan:
    src = reader.obj(value, "source", ("path", "size_px", "sha256"))
    path = reader.text(src["path"], "source.path", nullable=True)
    size = src["size_px"]
    if not isinstance(size, list) or len(size) != 2:
        raise reader.error("source.size_px", "must be a list [rows, cols]")
    rows = reader.integer(size[0], "source.size_px[0]", minimum=1)
    cols = reader.integer(size[1], "source.size_px[1]", minimum=1)
    sha = reader.text(src["sha256"], "source.sha256", nullable=True)
    resolved = (
        None
        if path is None
        else str((folder / path) if not Path(path).is_absolute() else Path(path))
    )
    with _section(reader, "source"):
        return SourceScan(resolved, (rows, cols), sha)


def _read_scale(reader: _Reader, value: Any) -> ScaleInfo:
    s = reader.obj(value, "scale", ("px_per_cm", "source", "note"))
    px = reader.number(
        s["px_per_cm"], "scale.px_per_cm", minimum=0.0, exclusive_minimum=True, nullable=True
    )
    source = reader.text(s["source"], "scale.source")
    note = reader.text(s["note"], "scale.note")
    assert source is not None and note is not None
    with _section(reader, "scale"):
        return ScaleInfo(px, source, note)


def _read_warnings(reader: _Reader, value: Any) -> tuple[LeafWarning, ...]:
    if not isinstance(value, list):
        raise reader.error("warnings", f"must be a list, got {_kind(value)}")
    if len(value) > MAX_WARNINGS:
        raise reader.error("warnings", f"holds at most {MAX_WARNINGS} warnings, got {len(value)}")
    warnings = []
    for i, item in enumerate(value):
        where = f"warnings[{i}]"
        w = reader.obj(item, where, ("code", "message"))
        code = reader.text(w["code"], f"{where}.code")
        message = reader.text(w["message"], f"{where}.message")
        with _section(reader, where):
            warnings.append(LeafWarning(str(code), str(message)))
    return tuple(warnings)


def _read_frame(reader: _Reader, value: Any) -> LeafFrame:
    f = reader.obj(value, "frame", ("base_px", "axis_px", "px_per_cm"))
    base = reader.point(f["base_px"], "frame.base_px")
    axis = reader.point(f["axis_px"], "frame.axis_px")
    px = reader.real(f["px_per_cm"], "frame.px_per_cm", minimum=0.0, exclusive_minimum=True)
    with _section(reader, "frame.axis_px"):
        return LeafFrame(base, axis, px)


def _read_mesh(reader: _Reader, value: Any) -> LaminaMesh:
    m = reader.obj(value, "mesh", ("vertices_cm", "uv", "triangles"))
    vertices = reader.array(m["vertices_cm"], "mesh.vertices_cm", 3, min_rows=3)
    uv = reader.array(m["uv"], "mesh.uv", 2)
    if uv.shape[0] != vertices.shape[0]:
        raise reader.error(
            "mesh.uv", f"needs one row per vertex ({vertices.shape[0]}), got {uv.shape[0]}"
        )
    outside = np.flatnonzero(np.any((uv < 0.0) | (uv > 1.0), axis=1))
    if outside.size:
        raise reader.error(
            f"mesh.uv[{outside[0]}]", f"must lie in [0, 1], got {uv[outside[0]].tolist()}"
        )
    triangles = reader.array(m["triangles"], "mesh.triangles", 3, min_rows=1, integer=True)
    bad = np.flatnonzero(np.any((triangles < 0) | (triangles >= vertices.shape[0]), axis=1))
    if bad.size:
        raise reader.error(
            f"mesh.triangles[{bad[0]}]",
            f"index out of range: {triangles[bad[0]].tolist()} (there are {vertices.shape[0]} "
            "vertices)",
        )
    with _section(reader, "mesh"):
        return LaminaMesh(vertices, uv, triangles.astype(np.int32))


def _read_petiole(reader: _Reader, value: Any) -> Petiole:
    p = reader.obj(
        value,
        "petiole",
        (
            "present",
            "length_cm",
            "base_radius_cm",
            "top_radius_cm",
            "slices",
            "stacks",
            "centreline_cm",
        ),
    )
    present = reader.boolean(p["present"], "petiole.present")
    numbers = {
        name: reader.real(p[name], f"petiole.{name}", minimum=0.0)
        for name in ("length_cm", "base_radius_cm", "top_radius_cm")
    }
    slices = reader.integer(p["slices"], "petiole.slices", minimum=3, maximum=256)
    stacks = reader.integer(p["stacks"], "petiole.stacks", minimum=1, maximum=1024)
    line = reader.array(p["centreline_cm"], "petiole.centreline_cm", 3)
    with _section(reader, "petiole"):
        return Petiole(
            present,
            numbers["length_cm"],
            numbers["base_radius_cm"],
            numbers["top_radius_cm"],
            line,
            slices,
            stacks,
        )


def _read_measurements(reader: _Reader, value: Any) -> Measurements:
    names = (
        "blade_length",
        "blade_width",
        "tissue_area",
        "filled_area",
        "perimeter",
        "petiole_length",
    )
    m = reader.obj(value, "measurements", ("unit", *names))
    unit = m["unit"]
    if unit not in ("cm", "px"):
        raise reader.error("measurements.unit", f'must be "cm" or "px", got {_kind(unit)}')
    values = {name: reader.real(m[name], f"measurements.{name}", minimum=0.0) for name in names}
    with _section(reader, "measurements"):
        return Measurements(unit=unit, **values)


def _read_landmarks(reader: _Reader, value: Any) -> Landmarks:
    m = reader.obj(
        value,
        "landmarks",
        (
            "contour_px",
            "polygon_px",
            "polygon_holes_px",
            "petiole_centreline_px",
            "junction_px",
            "base_px",
            "tip_px",
            "midrib_px",
        ),
    )
    holes = m["polygon_holes_px"]
    if not isinstance(holes, list):
        raise reader.error("landmarks.polygon_holes_px", f"must be a list, got {_kind(holes)}")
    with _section(reader, "landmarks"):
        return Landmarks(
            contour_px=reader.array(m["contour_px"], "landmarks.contour_px", 2),
            polygon_px=reader.array(m["polygon_px"], "landmarks.polygon_px", 2),
            petiole_centreline_px=reader.array(
                m["petiole_centreline_px"], "landmarks.petiole_centreline_px", 2
            ),
            junction_px=reader.point(m["junction_px"], "landmarks.junction_px"),
            base_px=reader.point(m["base_px"], "landmarks.base_px"),
            tip_px=reader.point(m["tip_px"], "landmarks.tip_px"),
            midrib_px=reader.array(m["midrib_px"], "landmarks.midrib_px", 2, min_rows=2),
            polygon_holes_px=tuple(
                reader.array(h, f"landmarks.polygon_holes_px[{i}]", 2, min_rows=3)
                for i, h in enumerate(holes)
            ),
        )


def _read_motion(reader: _Reader, value: Any) -> MotionParams:
    """The ``"motion"`` object, read by :func:`leafstudio.motion.motion_from_dict`."""
    try:
        return motion_from_dict(value, "motion")
    except MotionDictError as error:  # its path, e.g. motion.x.hurst, names the field
        raise reader.error(error.where, error.reason) from error


def _read_texture(
    reader: _Reader, value: Any, folder: Path, version: int
) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    if version == 1:
        inline = "png_base64"
        t = reader.obj(value, "texture", ("size_px", "origin_px"), ("path", inline))
    else:
        inline = "data_uri"
        t = reader.obj(value, "texture", ("size_px", "origin_px"), ("sha256", "path", inline))
    if ("path" in t) == (inline in t):
        raise reader.error("texture", f'needs exactly one of "path" and "{inline}"')
    size = t["size_px"]
    if not isinstance(size, list) or len(size) != 2:
        raise reader.error("texture.size_px", "must be a list [rows, cols]")
    h = reader.integer(size[0], "texture.size_px[0]", minimum=1, maximum=MAX_TEXTURE_SIDE_PX)
    w = reader.integer(size[1], "texture.size_px[1]", minimum=1, maximum=MAX_TEXTURE_SIDE_PX)
    if h * w > MAX_TEXTURE_PIXELS:
        raise reader.error("texture.size_px", f"{h}x{w} is more than {MAX_TEXTURE_PIXELS} pixels")
    origin = t["origin_px"]
    if not isinstance(origin, list) or len(origin) != 2:
        raise reader.error("texture.origin_px", "must be a list [row, col]")
    r0 = reader.integer(origin[0], "texture.origin_px[0]", minimum=-(2**31), maximum=2**31)
    c0 = reader.integer(origin[1], "texture.origin_px[1]", minimum=-(2**31), maximum=2**31)
    digest = None
    if "sha256" in t:
        digest = reader.text(t["sha256"], "texture.sha256")
        if digest is None or not re.fullmatch(r"[0-9a-f]{64}", digest):
            raise reader.error("texture.sha256", "must be 64 lower-case hex digits")
    if "path" in t:
        where = "texture.path"
        name = reader.text(t["path"], where)
        assert name is not None
        data = _read_texture_file(reader, _contained(reader, name, folder, where), name, where)
    else:
        where = f"texture.{inline}"
        encoded = reader.text(t[inline], where)
        assert encoded is not None
        if version >= 2:
            if not encoded.startswith(DATA_URI_PREFIX):
                raise reader.error(where, f"must start with {DATA_URI_PREFIX!r}")
            encoded = encoded[len(DATA_URI_PREFIX) :]
        try:
            data = base64.b64decode(encoded, validate=True)
        except (ValueError, binascii.Error):
            raise reader.error(where, "not valid base64") from None
    header_h, header_w = png_size(data)  # before decoding: a bomb is refused from its header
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
    rgba = _decode_png(reader, data, where)
    if rgba.shape[:2] != (h, w):
        raise reader.error(
            where, f"the image is {rgba.shape[0]}x{rgba.shape[1]}, texture.size_px says {h}x{w}"
        )
    return rgba, (r0, c0)


def _read_texture_file(reader: _Reader, file: Path, name: str, where: str) -> bytes:
    """An external texture's bytes: a regular file of at most MAX_TEXTURE_FILE_BYTES."""
    try:
        data = _read_bounded(file, MAX_TEXTURE_FILE_BYTES)
    except FileNotFoundError:
        raise reader.error(where, f"texture file {name!r} not found beside the model") from None
    except _NotRegularError:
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


def _contained(reader: _Reader, name: str, folder: Path, where: str) -> Path:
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


def _decode_png(reader: _Reader, data: bytes, where: str) -> NDArray[np.uint8]:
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
