"""The leaf model file, version 4: one self-contained JSON (versions 1 to 3 load too).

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
  killed saves of the same model (``.NAME.<host>-<pid>.<random>.lstmp``, and those of its
  external textures).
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

This module holds the format (the document's sections, :func:`save_leaf`, :func:`load_leaf`);
the JSON text (layout, bounded parse) is in :mod:`leafstudio.io._json_text`, the field checks in
:mod:`leafstudio.io._reader` and the texture's PNG in :mod:`leafstudio.io._texture_file`, whose
public names are re-exported here.
"""

from __future__ import annotations

import hashlib
import json
import os
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any, Literal

import numpy as np

from leafstudio import __version__
from leafstudio.io._atomic import atomic_write
from leafstudio.io._corrections_json import corrections_from_json, corrections_to_json
from leafstudio.io._errors import LeafModelError
from leafstudio.io._json_text import MAX_EXTRAS_DEPTH, MAX_FILE_BYTES, dumps, extras_problem, parse
from leafstudio.io._reader import Reader, kind, section
from leafstudio.io._texture_file import (
    DATA_URI_PREFIX,
    MAX_TEXTURE_FILE_BYTES,
    MAX_TEXTURE_PIXELS,
    MAX_TEXTURE_SIDE_PX,
    TEXTURE_NAME,
    data_uri,
    encode_png,
    png_size,
    read_texture,
    remove_texture_temps,
    write_external_texture,
)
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

__all__ = [
    "DATA_URI_PREFIX",
    "FORMAT",
    "MAX_EXTRAS_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_TEXTURE_FILE_BYTES",
    "MAX_TEXTURE_PIXELS",
    "MAX_TEXTURE_SIDE_PX",
    "MAX_WARNINGS",
    "READABLE_VERSIONS",
    "TEXTURE_NAME",
    "VERSION",
    "LeafModelError",
    "TextureMode",
    "dumps",
    "encode_png",
    "leaf_bytes",
    "load_leaf",
    "model_to_json",
    "png_size",
    "save_leaf",
    "schema",
]

FORMAT = "leafstudio.leaf"
#: The version :func:`save_leaf` writes.
VERSION = 4
#: The versions :func:`load_leaf` reads (1-3 with a rigid blade in the reference wind).
READABLE_VERSIONS = (1, 2, 3, 4)
#: Most warnings a model may carry (the digitiser gives a handful at most).
MAX_WARNINGS = 64

TextureMode = Literal["embedded", "external"]


def schema() -> dict[str, Any]:
    """The format's JSON Schema (``leaf-model.schema.json``, shipped in the package)."""
    text = (resources.files("leafstudio.io") / "leaf-model.schema.json").read_text("utf-8")
    result: dict[str, Any] = json.loads(text)
    return result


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
        **(
            {}
            if model.corrections is None
            else {"corrections": corrections_to_json(model.corrections)}
        ),
        "texture": texture,
    }


def save_leaf(
    model: LeafModel,
    path: str | os.PathLike[str],
    *,
    texture: TextureMode = "embedded",
    embed_texture: bool | None = None,
) -> None:
    """Write `model` to `path` atomically, in format version 4.

    Version 3 is version 2 with the optional ``corrections`` object; version 4 adds the
    blade's deformation and the wind (``motion.deform``, ``motion.wind``).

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
    png, entry = _texture_entry(model, target)
    try:
        if texture == "embedded":
            entry["data_uri"] = data_uri(png)
        else:
            entry["path"] = write_external_texture(target, folder, png, entry["sha256"])
        atomic_write(target, _document_bytes(model, folder, entry))
        remove_texture_temps(target)  # what killed saves of other texture names left
    except OSError as error:
        raise LeafModelError(f"{target}: could not save ({error.strerror or error})") from error


def leaf_bytes(model: LeafModel, path: str | os.PathLike[str]) -> bytes:
    """The bytes :func:`save_leaf` would write at `path` (embedded texture), without writing.

    For a model built where it is not saved (a batch worker on another machine): the same
    checks as :func:`save_leaf` (LeafModelError), the same document, the scan's path made
    relative to `path`'s folder, which need not exist here. Writing the bytes at `path`
    (atomically) gives the file :func:`save_leaf` gives.
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    png, entry = _texture_entry(model, target)
    entry["data_uri"] = data_uri(png)
    return _document_bytes(model, folder, entry)


def _texture_entry(model: LeafModel, target: Path) -> tuple[bytes, dict[str, Any]]:
    """`model`'s texture PNG and its ``"texture"`` entry so far, once the model is checked.

    Raises LeafModelError (naming `target`) for a texture too large or ``extras`` the format
    cannot hold.
    """
    h, w = model.texture_rgba.shape[:2]
    if max(h, w) > MAX_TEXTURE_SIDE_PX or h * w > MAX_TEXTURE_PIXELS:
        raise LeafModelError(
            f"{target}: the texture is {h}x{w} pixels, more than a leaf model may hold "
            f"({MAX_TEXTURE_SIDE_PX} a side, {MAX_TEXTURE_PIXELS} in all)"
        )
    extras = getattr(model, "extras", None)
    if extras is not None:
        problem = extras_problem(extras, "extras", 0)
        if problem is not None:
            raise LeafModelError(f"{target}: cannot save {problem[0]}: {problem[1]}")
    png = encode_png(model.texture_rgba)
    entry: dict[str, Any] = {
        "size_px": [h, w],
        "origin_px": list(model.texture_origin_px),
        "sha256": hashlib.sha256(png).hexdigest(),
    }
    return png, entry


def _document_bytes(model: LeafModel, folder: Path, entry: dict[str, Any]) -> bytes:
    """The file's bytes: `model`'s document (paths relative to `folder`), `entry` its texture."""
    document = model_to_json(model, folder.resolve(), entry)
    extras = getattr(model, "extras", None)
    if extras:
        document["extras"] = extras
    return dumps(document).encode("utf-8")


def _relative_posix(path: Path, folder: Path) -> str:
    """`path` relative to the absolute `folder`, with ``/`` separators (``..`` where needed)."""
    absolute = path if path.is_absolute() else Path.cwd() / path
    return PurePosixPath(Path(os.path.relpath(absolute.resolve(), folder))).as_posix()


# ---------------------------------------------------------------------------------------------
# reading


def load_leaf(path: str | os.PathLike[str]) -> LeafModel:
    """Read a leaf model file, checking every field.

    Parameters
    ----------
    path : path-like
        The ``.json`` file written by :func:`save_leaf` (or by hand, following
        ``docs/leaf-model.md``): format version 4, 3 or 2, or a version-1 model (a JSON and a
        PNG beside it, or a ``png_base64`` texture). Versions 1-3 have no ``motion.deform``
        or ``motion.wind``: they load as today's motion, ``DeformParams.rigid()`` in the
        reference wind ``WindParams()``.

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
    reader = Reader(file)
    document = parse(file)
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
        ("generator", "extras", "warnings", "corrections"),
    )
    if top["format"] != FORMAT:
        raise reader.error("format", f"not a LeafStudio leaf model (expected {FORMAT!r})")
    version = top["version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise reader.error("version", f"must be an integer, got {kind(version)}")
    if version > VERSION:
        raise reader.error(
            "version",
            f"written by a newer LeafStudio (version {version}); this one reads versions "
            f"{', '.join(map(str, READABLE_VERSIONS))}",
        )
    if version < 1:
        raise reader.error("version", f"must be >= 1, got {version}")
    if "corrections" in top and version < 3:
        raise reader.error("corrections", f"needs format version 3, the file says {version}")
    if "generator" in top:
        reader.text(top["generator"], "generator")
    if "extras" in top:
        if not isinstance(top["extras"], dict):
            raise reader.error("extras", f"must be an object, got {kind(top['extras'])}")
        problem = extras_problem(top["extras"], "extras", 0)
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
    motion = _read_motion(reader, top["motion"], version)
    warnings = _read_warnings(reader, top.get("warnings", []))
    corrections = (
        corrections_from_json(reader, top["corrections"]) if "corrections" in top else None
    )
    rgba, origin = read_texture(reader, top["texture"], folder, version)
    with section(reader, "measurements.unit"):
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
            corrections=corrections,
        )
    if "extras" in top:
        object.__setattr__(model, "extras", top["extras"])
    return model


def _read_source(reader: Reader, value: Any, folder: Path) -> SourceScan:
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
    with section(reader, "source"):
        return SourceScan(resolved, (rows, cols), sha)


def _read_scale(reader: Reader, value: Any) -> ScaleInfo:
    s = reader.obj(value, "scale", ("px_per_cm", "source", "note"))
    px = reader.number(
        s["px_per_cm"], "scale.px_per_cm", minimum=0.0, exclusive_minimum=True, nullable=True
    )
    source = reader.text(s["source"], "scale.source")
    note = reader.text(s["note"], "scale.note")
    assert source is not None and note is not None
    with section(reader, "scale"):
        return ScaleInfo(px, source, note)


def _read_warnings(reader: Reader, value: Any) -> tuple[LeafWarning, ...]:
    if not isinstance(value, list):
        raise reader.error("warnings", f"must be a list, got {kind(value)}")
    if len(value) > MAX_WARNINGS:
        raise reader.error("warnings", f"holds at most {MAX_WARNINGS} warnings, got {len(value)}")
    warnings = []
    for i, item in enumerate(value):
        where = f"warnings[{i}]"
        w = reader.obj(item, where, ("code", "message"))
        code = reader.text(w["code"], f"{where}.code")
        message = reader.text(w["message"], f"{where}.message")
        with section(reader, where):
            warnings.append(LeafWarning(str(code), str(message)))
    return tuple(warnings)


def _read_frame(reader: Reader, value: Any) -> LeafFrame:
    f = reader.obj(value, "frame", ("base_px", "axis_px", "px_per_cm"))
    base = reader.point(f["base_px"], "frame.base_px")
    axis = reader.point(f["axis_px"], "frame.axis_px")
    px = reader.real(f["px_per_cm"], "frame.px_per_cm", minimum=0.0, exclusive_minimum=True)
    with section(reader, "frame.axis_px"):
        return LeafFrame(base, axis, px)


def _read_mesh(reader: Reader, value: Any) -> LaminaMesh:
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
    with section(reader, "mesh"):
        return LaminaMesh(vertices, uv, triangles.astype(np.int32))


def _read_petiole(reader: Reader, value: Any) -> Petiole:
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
    with section(reader, "petiole"):
        return Petiole(
            present,
            numbers["length_cm"],
            numbers["base_radius_cm"],
            numbers["top_radius_cm"],
            line,
            slices,
            stacks,
        )


def _read_measurements(reader: Reader, value: Any) -> Measurements:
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
        raise reader.error("measurements.unit", f'must be "cm" or "px", got {kind(unit)}')
    values = {name: reader.real(m[name], f"measurements.{name}", minimum=0.0) for name in names}
    with section(reader, "measurements"):
        return Measurements(unit=unit, **values)


def _read_landmarks(reader: Reader, value: Any) -> Landmarks:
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
        raise reader.error("landmarks.polygon_holes_px", f"must be a list, got {kind(holes)}")
    with section(reader, "landmarks"):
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


def _read_motion(reader: Reader, value: Any, version: int) -> MotionParams:
    """The ``"motion"`` object, read by :func:`leafstudio.motion.motion_from_dict`."""
    try:
        return motion_from_dict(value, "motion", living="required" if version >= 4 else "rigid")
    except MotionDictError as error:  # its path, e.g. motion.x.hurst, names the field
        raise reader.error(error.where, error.reason) from error
