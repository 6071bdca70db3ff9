"""The plant file, ``leafstudio-plant`` version 1: a stem, leaf instances, the shared wind.

``docs/plant.md`` documents the format; ``plant.schema.json`` beside this module is its JSON
Schema. A plant file holds no leaf geometry: each leaf instance refers to a leaf model file
(``docs/leaf-model.md``) by a path relative to the plant file's folder, and
:func:`load_plant_leaves` loads those. The promises are the leaf model file's:

- **Replaced atomically** (:func:`leafstudio.io._atomic.atomic_write`): a reader, a second
  writer or a crash sees the old complete plant or the new one; a failed save leaves the old
  file as it was.
- **Round trip.** ``save -> load`` gives an equal :class:`~leafstudio.plant.Plant`, and
  ``save -> load -> save`` the same bytes (floats in their shortest round-tripping form).
- **Loading checks everything, bounded**: at most :data:`MAX_PLANT_FILE_BYTES` of a regular
  file, no duplicate or unknown key, every value typed and in range, and each leaf model
  reference relative and inside the plant's folder (symbolic links resolved). Every problem is
  a :class:`~leafstudio.io.LeafModelError` naming the file and the JSON path of the field:
  ``plant.json: leaves[3].scale: must be > 0, got -1``.
"""

from __future__ import annotations

import json
import math
import os
import re
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray

from leafstudio.geometry.phyllotaxis import Phyllotaxis, Stem
from leafstudio.io._atomic import atomic_write
from leafstudio.io._errors import LeafModelError
from leafstudio.io._json_text import dumps, parse
from leafstudio.io._reader import Reader, digits, join, kind, section
from leafstudio.io.leaf_json import load_leaf
from leafstudio.model import LeafModel
from leafstudio.motion import MotionDictError, MotionParams, motion_from_dict, motion_to_dict
from leafstudio.motion.coherent import CoherentWind
from leafstudio.plant import LeafInstance, Plant
from leafstudio.plant.document import MAX_LEAVES, MAX_SCALE, SEED_LIMIT

__all__ = [
    "FORMAT",
    "MAX_PLANT_FILE_BYTES",
    "MAX_STEM_POINTS",
    "VERSION",
    "load_plant",
    "load_plant_leaves",
    "plant_to_json",
    "reference_problem",
    "save_plant",
    "schema",
]

FORMAT = "leafstudio-plant"
#: The version :func:`save_plant` writes and the newest :func:`load_plant` reads.
VERSION = 1
#: Plant files larger than this are refused before parsing (100 000 leaves take ~25 MB).
MAX_PLANT_FILE_BYTES = 64 * 1024 * 1024
#: Most points a stem's centreline may have in a file.
MAX_STEM_POINTS = 10_000

_TOP_KEYS = ("format", "version", "name", "stem", "generator", "motion", "coherent", "leaves")
_LEAF_KEYS = (
    "model",
    "attach_cm",
    "azimuth_rad",
    "elevation_rad",
    "roll_rad",
    "scale",
    "seed",
)
_COHERENT_KEYS = ("front_speed_m_s", "own_share", "lead_s")
#: The generator's keys (Phyllotaxis's fields) and their JSON kind, in the file's order.
_GENERATOR_FIELDS: tuple[tuple[str, str], ...] = (
    ("pattern", "text"),
    ("divergence_rad", "real"),
    ("node_count", "integer"),
    ("first_node_cm", "real"),
    ("last_node_cm", "real"),
    ("petiole_angle_rad", "real"),
    ("scale", "real"),
    ("size_jitter", "real"),
    ("angle_jitter_rad", "real"),
    ("seed", "integer"),
    ("whorl_count", "integer"),
)


def schema() -> dict[str, Any]:
    """The format's JSON Schema (``plant.schema.json``, shipped in the package)."""
    text = (resources.files("leafstudio.io") / "plant.schema.json").read_text("utf-8")
    result: dict[str, Any] = json.loads(text)
    return result


def reference_problem(name: str, folder: Path) -> str | None:
    """Why the leaf model reference `name` may not be used from a plant in `folder`, or None.

    A reference must be relative (not ``/x``, not ``C:x``) and stay inside `folder`: no ``..``
    component, no control character, and ``folder / name`` with symbolic links resolved must
    still lie inside `folder` resolved.
    """
    shown = repr(name) if len(name) <= 120 else f"{name[:100]!r}... ({len(name)} characters)"
    if not name or any(ord(c) < 32 or c == "\x7f" for c in name):
        return f"must be a file name without control characters, got {shown}"
    pure = PurePosixPath(name.replace("\\", "/"))
    if pure.is_absolute() or Path(name).is_absolute() or re.match(r"^[A-Za-z]:", name):
        return f"must be relative to the plant's folder, got {shown}"
    if ".." in pure.parts:
        return f"must stay inside the plant's folder, got {shown}"
    try:
        root = folder.resolve()
        candidate = (root / Path(*pure.parts)).resolve()
    except (OSError, RuntimeError, ValueError) as error:  # a link loop, a name too long
        return f"cannot be followed ({error})"[:200]
    if root != candidate and root not in candidate.parents:
        return f"must stay inside the plant's folder (a link leads out), got {shown}"
    return None


# ---------------------------------------------------------------------------------------------
# writing


def plant_to_json(plant: Plant) -> dict[str, Any]:
    """The JSON document of `plant`, in the file's key order (see ``docs/plant.md``)."""
    generator = plant.generator
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": plant.name,
        "stem": {
            "points_cm": plant.stem.points_cm.tolist(),
            "radius_cm": float(plant.stem.radius_cm),
        },
        "generator": None if generator is None else _generator_to_json(generator),
        "motion": motion_to_dict(plant.motion),
        "coherent": {key: float(getattr(plant.coherent, key)) for key in _COHERENT_KEYS},
        "leaves": [
            {
                "model": leaf.model,
                "attach_cm": leaf.attach_cm.tolist(),
                "azimuth_rad": leaf.azimuth_rad,
                "elevation_rad": leaf.elevation_rad,
                "roll_rad": leaf.roll_rad,
                "scale": leaf.scale,
                "seed": leaf.seed,
            }
            for leaf in plant.leaves
        ],
    }


def save_plant(plant: Plant, path: str | os.PathLike[str]) -> None:
    """Write `plant` to `path` atomically, in format version 1.

    Parameters
    ----------
    plant : Plant
        The plant. Its leaf model references are written as they are; the leaf model files
        themselves are neither written nor required to exist yet.
    path : path-like
        The ``.json`` file, replaced in one step: readers and a crash see the old complete
        file or the new one.

    Raises
    ------
    LeafModelError
        Naming `path`: when `plant` is not a Plant, the folder is missing or not writable, the
        disk is full, the file would not load again (a stem of more than
        :data:`MAX_STEM_POINTS` points, more than :data:`MAX_PLANT_FILE_BYTES` bytes), or a
        leaf's model reference is absolute or leaves the folder (naming
        the leaf's index and the reference, e.g. ``leaves[2].model: must stay inside the
        plant's folder, got '../oak.json'``). Nothing is written then, and the previous file
        at `path`, if any, is left as it was.
    """
    target = Path(path)
    if not isinstance(plant, Plant):
        raise LeafModelError(f"{target}: not a Plant: {plant!r:.80}")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise LeafModelError(f"{target}: folder {folder} does not exist")
    checked: set[str] = set()
    for i, leaf in enumerate(plant.leaves):
        if leaf.model in checked:
            continue
        problem = reference_problem(leaf.model, folder)
        if problem is not None:
            raise LeafModelError(f"{target}: leaves[{i}].model: {problem}")
        checked.add(leaf.model)
    points = len(plant.stem.points_cm)
    if points > MAX_STEM_POINTS:
        raise LeafModelError(
            f"{target}: stem.points_cm: holds {points} points, more than a plant file may hold "
            f"({MAX_STEM_POINTS})"
        )
    data = dumps(plant_to_json(plant)).encode("utf-8")
    if len(data) > MAX_PLANT_FILE_BYTES:
        raise LeafModelError(
            f"{target}: the plant takes {len(data)} bytes, more than a plant file may hold "
            f"({MAX_PLANT_FILE_BYTES})"
        )
    try:
        atomic_write(target, data)
    except OSError as error:
        raise LeafModelError(f"{target}: could not save ({error.strerror or error})") from error


# ---------------------------------------------------------------------------------------------
# reading


class _PlantReader(Reader):
    """A :class:`Reader` whose unknown-key message points to ``docs/plant.md``."""

    def obj(
        self, value: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """An object holding every `required` key and no key outside `required` + `optional`."""
        if not isinstance(value, dict):
            raise self.error(where, f"must be an object, got {kind(value)}")
        allowed = set(required) | set(optional)
        for key in value:
            if key not in allowed:
                raise self.error(join(where, key), "unknown key (see docs/plant.md)")
        for key in required:
            if key not in value:
                raise self.error(join(where, key), "missing")
        return value


def load_plant(path: str | os.PathLike[str]) -> Plant:
    """Read a plant file, checking every field.

    Parameters
    ----------
    path : path-like
        A ``leafstudio-plant`` file of version 1 (``docs/plant.md``).

    Returns
    -------
    Plant
        The leaf model references as the file has them (relative to the file's folder); the
        leaf models are not loaded (:func:`load_plant_leaves` does that).

    Raises
    ------
    LeafModelError
        Naming the file and the JSON path of the first problem found: missing, not a regular
        file, over :data:`MAX_PLANT_FILE_BYTES`, empty, not UTF-8, not JSON (or truncated), a
        duplicate key, not an object, another format or a newer version, a missing or unknown
        key, a wrong type, NaN or infinity, a value out of range, more than
        :data:`~leafstudio.plant.document.MAX_LEAVES` leaves or :data:`MAX_STEM_POINTS` stem
        points, or a leaf model reference that is absolute or leaves the file's folder.
    """
    file = Path(path)
    reader = _PlantReader(file)
    top = _header(reader, parse(file, limit_bytes=MAX_PLANT_FILE_BYTES, kind="plant file"))
    name = reader.text(top["name"], "name")
    stem = _read_stem(reader, top["stem"])
    generator = None if top["generator"] is None else _read_generator(reader, top["generator"])
    motion = _read_motion(reader, top["motion"])
    coherent = _read_coherent(reader, top["coherent"])
    leaves = _read_leaves(reader, top["leaves"], file.parent)
    try:
        return Plant(
            stem=stem,
            leaves=leaves,
            generator=generator,
            motion=motion,
            coherent=coherent,
            name=str(name),
        )
    except ValueError as error:  # Plant's messages start with the field's name
        field, _, rest = str(error).partition(":")
        if field in _TOP_KEYS and rest:
            raise reader.error(field, rest.strip()) from error
        raise reader.error("", str(error)) from error


def _header(reader: Reader, document: Any) -> dict[str, Any]:
    """The top-level object, once its format and version are ours and its keys the format's."""
    if not isinstance(document, dict):
        raise reader.error("", f"must be an object, got {kind(document)}")
    if "format" not in document:
        raise reader.error("format", f"missing (a plant file says {FORMAT!r})")
    if document["format"] != FORMAT:
        raise reader.error("format", f"not a LeafStudio plant file (expected {FORMAT!r})")
    version = document.get("version")
    if isinstance(version, bool) or not isinstance(version, int):
        raise reader.error("version", f"must be an integer, got {kind(version)}")
    if version > VERSION:
        raise reader.error(
            "version",
            f"written by a newer LeafStudio (version {version}); this one reads version {VERSION}",
        )
    if version < 1:
        raise reader.error("version", f"must be >= 1, got {version}")
    return reader.obj(document, "", _TOP_KEYS)


def _read_stem(reader: Reader, value: Any) -> Stem:
    s = reader.obj(value, "stem", ("points_cm", "radius_cm"))
    points = s["points_cm"]
    if isinstance(points, list) and len(points) > MAX_STEM_POINTS:
        raise reader.error(
            "stem.points_cm", f"holds at most {MAX_STEM_POINTS} points, got {len(points)}"
        )
    points_cm = reader.array(points, "stem.points_cm", 3, min_rows=2)
    radius_cm = reader.real(s["radius_cm"], "stem.radius_cm", minimum=0.0, exclusive_minimum=True)
    with section(reader, "stem"):
        return Stem(points_cm=points_cm, radius_cm=radius_cm)


def _read_motion(reader: Reader, value: Any) -> MotionParams:
    try:
        return motion_from_dict(value, "motion", living="required")
    except MotionDictError as error:  # its path, e.g. motion.x.hurst, names the field
        raise reader.error(error.where, error.reason) from error


def _read_coherent(reader: Reader, value: Any) -> CoherentWind:
    c = reader.obj(value, "coherent", _COHERENT_KEYS)
    numbers = {key: reader.real(c[key], f"coherent.{key}") for key in _COHERENT_KEYS}
    with section(reader, "coherent"):
        return CoherentWind(**numbers)


def _read_leaves(reader: Reader, value: Any, folder: Path) -> tuple[LeafInstance, ...]:
    if not isinstance(value, list):
        raise reader.error("leaves", f"must be a list, got {kind(value)}")
    if len(value) > MAX_LEAVES:
        raise reader.error("leaves", f"holds at most {MAX_LEAVES} leaves, got {len(value)}")
    problems: dict[str, str | None] = {}
    leaves = []
    for i, item in enumerate(value):
        where = f"leaves[{i}]"
        leaf = reader.obj(item, where, _LEAF_KEYS)
        model = reader.text(leaf["model"], f"{where}.model")
        assert model is not None
        if model not in problems:
            problems[model] = reference_problem(model, folder) if model else None
        problem = problems[model]
        if problem is not None:
            raise reader.error(f"{where}.model", problem)
        with section(reader, f"{where}.model"):
            leaves.append(
                LeafInstance(
                    model=model,
                    attach_cm=_vector3(reader, leaf["attach_cm"], f"{where}.attach_cm"),
                    azimuth_rad=reader.real(leaf["azimuth_rad"], f"{where}.azimuth_rad"),
                    elevation_rad=_signed_angle(reader, leaf["elevation_rad"], where, "elevation"),
                    roll_rad=_signed_angle(reader, leaf["roll_rad"], where, "roll"),
                    scale=reader.real(
                        leaf["scale"],
                        f"{where}.scale",
                        minimum=0.0,
                        exclusive_minimum=True,
                        maximum=MAX_SCALE,
                    ),
                    seed=_seed(reader, leaf["seed"], f"{where}.seed"),
                )
            )
    return tuple(leaves)


def _seed(reader: Reader, value: Any, where: str) -> int:
    """An integer in ``[0, 2**63)`` (a seed, or a count checked further by its class)."""
    if isinstance(value, int) and not isinstance(value, bool) and not 0 <= value < SEED_LIMIT:
        raise reader.error(where, f"must be >= 0 and < 2**63, got {digits(value)}")
    return reader.integer(value, where, minimum=0)


def _signed_angle(reader: Reader, value: Any, where: str, name: str) -> float:
    """An angle in [-pi, pi] at ``where.<name>_rad``."""
    return reader.real(value, f"{where}.{name}_rad", minimum=-math.pi, maximum=math.pi)


def _vector3(reader: Reader, value: Any, where: str) -> NDArray[np.float64]:
    if not isinstance(value, list) or len(value) != 3:
        raise reader.error(where, f"must be a list of 3 numbers, got {kind(value)}")
    return np.array([reader.real(item, f"{where}[{j}]") for j, item in enumerate(value)])


def _generator_to_json(generator: Phyllotaxis) -> dict[str, Any]:
    """The ``"generator"`` object: every Phyllotaxis field, as a JSON string or number."""
    out: dict[str, Any] = {}
    for key, json_kind in _GENERATOR_FIELDS:
        value = getattr(generator, key)
        out[key] = {"text": str, "real": float, "integer": int}[json_kind](value)
    return out


def _read_generator(reader: Reader, value: Any) -> Phyllotaxis:
    """The ``"generator"`` object, each field typed here and ranged by Phyllotaxis."""
    g = reader.obj(value, "generator", tuple(key for key, _ in _GENERATOR_FIELDS))
    values: dict[str, Any] = {}
    for key, json_kind in _GENERATOR_FIELDS:
        where = f"generator.{key}"
        if json_kind == "text":
            values[key] = reader.text(g[key], where)
        elif json_kind == "real":
            values[key] = reader.real(g[key], where)
        else:
            values[key] = _seed(reader, g[key], where)
    try:
        return Phyllotaxis(**values)
    except ValueError as error:  # Phyllotaxis's messages start with the field's name
        field, _, rest = str(error).partition(":")
        if field in values and rest:
            raise reader.error(f"generator.{field}", rest.strip()) from error
        raise reader.error("generator", str(error)) from error


# ---------------------------------------------------------------------------------------------
# the leaves


def load_plant_leaves(plant: Plant, plant_path: str | os.PathLike[str]) -> dict[str, LeafModel]:
    """Load every leaf model `plant` refers to, each file once.

    Parameters
    ----------
    plant : Plant
        The plant (as :func:`load_plant` gave it).
    plant_path : path-like
        The plant's file: its folder is where the references start.

    Returns
    -------
    dict of str to LeafModel
        One entry per distinct reference (``LeafInstance.model``), in the order the leaves
        first use them. References naming the same file (``a.json``, ``./a.json``) share one
        loaded model.

    Raises
    ------
    LeafModelError
        For the first leaf whose model cannot be used, naming the plant file, the leaf's
        index and the leaf file with the leaf model file's own error:
        ``plant.json: leaves[2].model: leaf model 'oak.json' did not load: oak.json: no such
        file``; or a reference that is absolute or leaves the plant's folder.
    """
    file = Path(plant_path)
    folder = file.parent
    by_file: dict[Path, LeafModel] = {}
    models: dict[str, LeafModel] = {}
    for i, leaf in enumerate(plant.leaves):
        if leaf.model in models:
            continue
        where = f"{file.name}: leaves[{i}].model"
        problem = reference_problem(leaf.model, folder)
        if problem is not None:
            raise LeafModelError(f"{where}: {problem}")
        leaf_path = folder / PurePosixPath(leaf.model)
        leaf_file = leaf_path.resolve()  # one load per file, however the references spell it
        if leaf_file not in by_file:
            try:
                by_file[leaf_file] = load_leaf(leaf_path)
            except LeafModelError as error:
                raise LeafModelError(
                    f"{where}: leaf model {leaf.model!r} did not load: {error}"
                ) from error
        models[leaf.model] = by_file[leaf_file]
    return models
