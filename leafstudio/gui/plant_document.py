"""The plant mode's state: the plant, its leaf models and files, its undo history (issue 17).

:class:`PlantDocument` is the plant's counterpart of :class:`~leafstudio.gui.document.
LeafDocument`: one :class:`~leafstudio.plant.Plant` (frozen, compared by value), the
:class:`~leafstudio.model.LeafModel` each leaf model reference names, the file each came from,
the plant's own file, a ``QUndoStack`` and a dirty flag.

* **Editing.** :meth:`PlantDocument.set_param` changes one parameter by a field path (see
  :func:`plant_with`) as an undo step; consecutive edits of one field merge into one step
  (a slider drag). A generator or stem edit generates the leaves again with
  :meth:`Plant.generate <leafstudio.plant.Plant.generate>`, which is deterministic: undo gives
  back the exact plant.
* **Files.** The plant file names its leaf models by paths relative to its folder. Saving
  (:meth:`PlantDocument.save_to`) keeps a model file that already lies inside the plant's
  folder where it is; any other model (one that lives elsewhere, a bundled sample, a leaf that
  was never saved or has unsaved edits) is first written *beside the plant* under a name no
  existing file has (``oak.json``, else ``oak-2.json``...), never over a file. Every file is
  replaced atomically; the document changes only once the plant file is written.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from leafstudio.geometry.phyllotaxis import Phyllotaxis, Stem
from leafstudio.gui.document import set_field
from leafstudio.io import load_plant, load_plant_leaves, save_leaf, save_plant
from leafstudio.model import LeafModel
from leafstudio.plant import Plant

__all__ = [
    "INTEGER_FIELDS",
    "PLANT_UNDO_LIMIT",
    "PlantDocument",
    "get_plant_field",
    "model_refs",
    "new_plant",
    "plant_with",
]

#: Undo steps kept (each holds two plants: a few kB for a hundred leaves).
PLANT_UNDO_LIMIT = 500
#: Generator fields that hold whole numbers (a slider's whole float becomes an int).
INTEGER_FIELDS = ("generator.node_count", "generator.whorl_count", "generator.seed")
#: The stem of a new plant: its height and radius (cm), and how far its top bends aside.
_NEW_STEM_CM = (30.0, 0.35, 3.0)
#: A new plant's leaves are scaled to about this length (blade and petiole), cm.
_NEW_LEAF_CM = 6.3


def model_refs(plant: Plant) -> tuple[str, ...]:
    """The distinct leaf model references of `plant`, in the order its leaves first use them."""
    return tuple(dict.fromkeys(leaf.model for leaf in plant.leaves))


def new_plant(leaf: LeafModel, reference: str, name: str = "plant") -> Plant:
    """A young shoot carrying copies of `leaf` (referred to as `reference`): 24 in a spiral.

    A 30 cm stem, 3.5 mm thick, bending 3 cm aside at its top; the leaves from 4 to 29 cm,
    their petioles 55 degrees from the stem, scaled so that blade and petiole are about
    6.3 cm long, with 15 % size and 0.12 rad angle variation; the leaf's own wind.
    """
    height_cm, radius_cm, bend_cm = _NEW_STEM_CM
    s = np.linspace(0.0, 1.0, 16)
    stem = Stem(np.stack([bend_cm * s * s, 0.0 * s, height_cm * s], axis=1), radius_cm)
    m = leaf.measurements
    length_cm = m.blade_length + m.petiole_length if m.unit == "cm" else 0.0
    scale = round(min(3.0, max(0.05, _NEW_LEAF_CM / length_cm)), 2) if length_cm > 0 else 1.0
    phyllotaxis = Phyllotaxis(
        node_count=24,
        first_node_cm=4.0,
        last_node_cm=29.0,
        petiole_angle_rad=float(np.radians(55.0)),
        scale=scale,
        size_jitter=0.15,
        angle_jitter_rad=0.12,
        seed=17,
    )
    return Plant.generate(stem, phyllotaxis, [reference], motion=leaf.motion, name=name)


def get_plant_field(plant: Plant, path: str) -> Any:
    """The value of one plant parameter (a path of :func:`plant_with`; None: no generator)."""
    head, _, rest = path.partition(".")
    if head == "stem":
        return {"length_cm": plant.stem.length_cm, "radius_cm": plant.stem.radius_cm}[rest]
    node: Any = plant.generator if head == "generator" else getattr(plant, head)
    for part in rest.split("."):
        if node is None:
            return None
        node = getattr(node, part)
    return node


def _stem_with(plant: Plant, field: str, value: Any) -> tuple[Stem, Phyllotaxis | None]:
    """The stem with its length or radius changed, and the generator's nodes kept on it.

    A new length scales the stem's points about its base; the generator's first and last
    nodes are scaled with it, so the leaves keep their places along the stem.
    """
    stem, generator = plant.stem, plant.generator
    if field == "radius_cm":
        return Stem(stem.points_cm, float(value)), generator
    if field != "length_cm":
        raise ValueError(f"stem.{field}: no such parameter (stem has length_cm, radius_cm)")
    length = float(value)
    if not np.isfinite(length) or length <= 0.0:
        raise ValueError(f"stem.length_cm: must be > 0, got {value!r}")
    factor = length / stem.length_cm
    base = stem.points_cm[0]
    new_stem = Stem(base + (stem.points_cm - base) * factor, stem.radius_cm)
    if generator is not None:
        last = min(generator.last_node_cm * factor, new_stem.length_cm)
        first = min(generator.first_node_cm * factor, last)
        generator = dataclasses.replace(generator, first_node_cm=first, last_node_cm=last)
    return new_stem, generator


def _generator_with(generator: Phyllotaxis, path: str, value: Any) -> Phyllotaxis:
    """`generator` with the field ``generator.<name>`` of `path` set (checked by Phyllotaxis)."""
    name = path.partition(".")[2]
    if name not in {f.name for f in dataclasses.fields(generator)}:
        raise ValueError(f"{path}: no such parameter")
    if path in INTEGER_FIELDS and isinstance(value, float) and value.is_integer():
        value = int(value)  # (a slider's whole number; a seed is an int already)
    return dataclasses.replace(generator, **{name: value})


def plant_with(plant: Plant, path: str, value: Any, refs: tuple[str, ...] = ()) -> Plant:
    """A copy of `plant` with the parameter at `path` set to `value`.

    Parameters
    ----------
    plant : Plant
        The plant.
    path : str
        ``generator.<field>`` (a :class:`~leafstudio.geometry.phyllotaxis.Phyllotaxis`
        field), ``stem.length_cm`` or ``stem.radius_cm``, ``coherent.<field>`` (a
        :class:`~leafstudio.motion.coherent.CoherentWind` field) or ``motion.<path>`` (a
        MotionParams path of :func:`~leafstudio.gui.document.set_field`, e.g.
        ``motion.wind.speed_m_s``).
    value : Any
        The new value, in the field's own units (radians, centimetres, m/s).
    refs : tuple of str
        The leaf model references to generate with (default: those of `plant`).

    Returns
    -------
    Plant
        A generator or stem change generates the leaves again (``Plant.generate``: the same
        values give the same plant); a wind change keeps them.

    Raises
    ------
    ValueError
        Naming the field: a path that names no parameter, a value out of range, a generator
        or stem change of a plant whose leaves were placed by hand (no generator).
    """
    head, _, rest = path.partition(".")
    if head == "motion":
        return dataclasses.replace(plant, motion=set_field(plant.motion, rest, value))
    if head == "coherent":
        if rest not in {f.name for f in dataclasses.fields(plant.coherent)}:
            raise ValueError(f"{path}: no such parameter")
        return dataclasses.replace(
            plant, coherent=dataclasses.replace(plant.coherent, **{rest: value})
        )
    if head not in ("generator", "stem"):
        raise ValueError(f"{path}: no such parameter (generator, stem, coherent, motion)")
    if plant.generator is None:
        raise ValueError(f"{path}: the plant's leaves were placed by hand (no generator)")
    if head == "stem":
        stem, generator = _stem_with(plant, rest, value)
    else:
        stem, generator = plant.stem, _generator_with(plant.generator, path, value)
    assert generator is not None
    return Plant.generate(
        stem,
        generator,
        refs or model_refs(plant),
        motion=plant.motion,
        coherent=plant.coherent,
        name=plant.name,
    )


class _PlantCommand(QUndoCommand):
    """One plant edit from `before` to `after`; consecutive ones with one key merge."""

    _ids: dict[str, int] = {}  # noqa: RUF012 - shared registry of merge ids per key

    def __init__(
        self, document: PlantDocument, text: str, before: Plant, after: Plant, key: str
    ) -> None:
        super().__init__(text)
        self._document = document
        self.before = before
        self.after = after
        self._key = key

    def id(self) -> int:
        if not self._key:
            return -1
        return self._ids.setdefault(self._key, len(self._ids) + 1)

    def mergeWith(self, other: QUndoCommand) -> bool:
        if not isinstance(other, _PlantCommand) or other._key != self._key:
            return False
        self.after = other.after
        return True

    def redo(self) -> None:
        self._document._apply(self.after, self._key)

    def undo(self) -> None:
        self._document._apply(self.before, self._key)


def _renamed(plant: Plant, names: dict[str, str]) -> Plant:
    """`plant` with each leaf's model reference renamed through `names`."""
    if not any(leaf.model in names for leaf in plant.leaves):
        return plant
    leaves = tuple(
        dataclasses.replace(leaf, model=names.get(leaf.model, leaf.model)) for leaf in plant.leaves
    )
    return dataclasses.replace(plant, leaves=leaves)


def _free_name(folder: Path, wanted: str, taken: set[str]) -> str:
    """A file name in `folder` like `wanted` that no file there and no name in `taken` has."""
    stem, suffix = Path(wanted).stem, Path(wanted).suffix or ".json"
    name, k = f"{stem}{suffix}", 1
    while name in taken or (folder / name).exists():
        k += 1
        name = f"{stem}-{k}{suffix}"
    return name


class PlantDocument(QObject):
    """The plant, its leaf models, its file, dirty flag and undo history.

    Signals
    -------
    plant_changed(str)
        The plant changed: the parameter path of the edit, or "" for a whole new plant.
    opened()
        Another plant (new or from a file) replaced the previous one.
    dirty_changed(bool)
        The plant gained or lost unsaved changes.
    path_changed()
        The file the plant is saved to changed.
    """

    plant_changed = Signal(str)
    opened = Signal()
    dirty_changed = Signal(bool)
    path_changed = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._plant: Plant | None = None
        self._models: dict[str, LeafModel] = {}
        self._sources: dict[str, Path | None] = {}
        self._names: dict[str, str] = {}  # references renamed by saves, for the undo steps
        self._path: Path | None = None
        self._read_only = False
        self._new_dirty = False
        self.generation = 0
        self.undo_stack = QUndoStack(self)
        self.undo_stack.setUndoLimit(PLANT_UNDO_LIMIT)
        self.undo_stack.cleanChanged.connect(self._on_clean_changed)

    # -- reading -------------------------------------------------------------------------------
    @property
    def plant(self) -> Plant | None:
        """The plant, or None before one is made or opened."""
        return self._plant

    @property
    def models(self) -> dict[str, LeafModel]:
        """The leaf model of each reference the plant's leaves use (a copy)."""
        return dict(self._models)

    def source(self, reference: str) -> Path | None:
        """The file the model of `reference` was read from (None: it is not saved as it is)."""
        return self._sources.get(reference)

    @property
    def path(self) -> Path | None:
        """The plant file it was opened from or saved to."""
        return self._path

    @property
    def read_only(self) -> bool:
        """True when :attr:`path` must not be written (a bundled sample): Save asks."""
        return self._read_only

    @property
    def dirty(self) -> bool:
        """True when there are changes (or a new plant) not yet saved."""
        return self._plant is not None and (self._new_dirty or not self.undo_stack.isClean())

    def value(self, path: str) -> Any:
        """The parameter at `path` (:func:`get_plant_field`); None without a plant."""
        return None if self._plant is None else get_plant_field(self._plant, path)

    def leaf_arrays(self) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]]:
        """Every leaf's attachment (M, 3) cm, seed (M,) and frame (M, 3, 3)."""
        plant = self._plant
        if plant is None or not plant.leaves:
            return np.zeros((0, 3)), np.zeros(0, dtype=np.int64), np.zeros((0, 3, 3))
        attach = np.stack([leaf.attach_cm for leaf in plant.leaves])
        seeds = np.array([leaf.seed for leaf in plant.leaves], dtype=np.int64)
        return attach, seeds, plant.frames()

    # -- whole documents ------------------------------------------------------------------------
    def start(
        self,
        plant: Plant,
        models: dict[str, LeafModel],
        sources: dict[str, Path | None],
        path: Path | None = None,
        *,
        read_only: bool = False,
    ) -> None:
        """Make `plant` the document (clearing the undo history).

        Parameters
        ----------
        plant : Plant
            The plant.
        models : dict of str to LeafModel
            The model of every reference its leaves use.
        sources : dict of str to Path or None
            The file each model was read from; None for a model not saved as it is.
        path : Path, optional
            The plant's file; None for a new plant (dirty until saved).
        read_only : bool
            True for a file Save must not overwrite.

        Raises
        ------
        ValueError
            When a reference of the plant has no model.
        """
        missing = [ref for ref in model_refs(plant) if ref not in models]
        if missing:
            raise ValueError(f"models: no leaf model for {', '.join(map(repr, missing))}")
        was_dirty = self.dirty
        self._plant = plant
        self._models = dict(models)
        self._sources = {ref: sources.get(ref) for ref in models}
        self._names = {}
        self._path = path
        self._read_only = read_only
        self._new_dirty = path is None
        self.generation += 1
        self.undo_stack.clear()
        self.undo_stack.setClean()
        self.path_changed.emit()
        self.opened.emit()
        self.plant_changed.emit("")
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    def open(self, path: Path, *, read_only: bool = False) -> None:
        """Read the plant file at `path` and its leaf models; the document changes only then.

        Raises
        ------
        LeafModelError
            Naming the file (and the field, or the leaf model that did not load).
        """
        plant = load_plant(path)
        models = load_plant_leaves(plant, path)
        folder = Path(path).parent
        sources: dict[str, Path | None] = {ref: folder / PurePosixPath(ref) for ref in models}
        self.start(plant, models, sources, Path(path), read_only=read_only)

    def close_plant(self) -> None:
        """Forget the plant, its models, file and undo history (its changes were discarded).

        The document is then as before any plant was made: :attr:`plant` None, not dirty.
        """
        was_dirty = self.dirty
        self._plant = None
        self._models, self._sources, self._names = {}, {}, {}
        self._path = None
        self._read_only = False
        self._new_dirty = False
        self.generation += 1
        self.undo_stack.clear()
        self.undo_stack.setClean()
        self.path_changed.emit()
        self.opened.emit()
        self.plant_changed.emit("")
        if was_dirty:
            self.dirty_changed.emit(False)

    def save_to(self, path: Path) -> list[Path]:
        """Write the plant to `path`, with any leaf model it needs beside it (module docstring).

        Returns
        -------
        list of Path
            The leaf model files written beside the plant (copies), if any.

        Raises
        ------
        LeafModelError, OSError
            When a file cannot be written; the plant file is then not written and the
            document is unchanged (a leaf model copy already written stays: a new file).
        """
        if self._plant is None:
            raise ValueError("no plant to save")
        target = Path(path)
        folder = target.parent if str(target.parent) else Path(".")
        names, copies = self._placements(folder)
        for reference, file in copies:
            save_leaf(self._models[reference], file)
        plant = _renamed(self._plant, names)
        save_plant(plant, target)
        self._adopt(plant, names, folder, target)
        return [file for _, file in copies]

    def _placements(self, folder: Path) -> tuple[dict[str, str], list[tuple[str, Path]]]:
        """How each reference is spelled from `folder`, and the models to write there."""
        root = folder.resolve()
        names: dict[str, str] = {}
        copies: list[tuple[str, Path]] = []
        taken: set[str] = set()
        for reference in self._models:
            source = self._sources.get(reference)
            resolved = source.resolve() if source is not None and source.is_file() else None
            if resolved is not None and resolved.is_relative_to(root):
                names[reference] = resolved.relative_to(root).as_posix()
                continue
            name = _free_name(folder, PurePosixPath(reference).name, taken)
            taken.add(name)
            names[reference] = name
            copies.append((reference, folder / name))
        return {old: new for old, new in names.items() if old != new}, copies

    def _adopt(self, plant: Plant, names: dict[str, str], folder: Path, target: Path) -> None:
        """After a save: the references as written, the models' files, clean."""
        was_dirty = self.dirty
        for old, new in names.items():
            for key, value in self._names.items():
                if value == old:
                    self._names[key] = new
            self._names[old] = new
        self._models = {names.get(ref, ref): model for ref, model in self._models.items()}
        self._sources = {ref: folder / PurePosixPath(ref) for ref in self._models}
        self._plant = plant
        self._path = target
        self._read_only = False
        self._new_dirty = False
        self.undo_stack.setClean()
        self.path_changed.emit()
        if names:
            self.plant_changed.emit("")
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    # -- editing -------------------------------------------------------------------------------
    def set_param(self, path: str, value: Any, text: str = "") -> None:
        """Set one parameter (:func:`plant_with`) as an undo step; nothing if it is the same.

        Consecutive edits of one `path` merge into one step.

        Raises
        ------
        ValueError
            Naming the field, for a value out of range or a path that names nothing (the
            plant stays as it was). Also when there is no plant.
        """
        if self._plant is None:
            raise ValueError(f"{path}: there is no plant to change")
        after = plant_with(self._plant, path, value, model_refs(self._plant))
        if after != self._plant:
            label = text or path.rpartition(".")[2]
            self.undo_stack.push(_PlantCommand(self, f"Change {label}", self._plant, after, path))

    def _on_clean_changed(self, _clean: bool) -> None:
        self.dirty_changed.emit(self.dirty)

    def _apply(self, plant: Plant, path: str) -> None:
        self._plant = _renamed(plant, self._names)
        self.plant_changed.emit(path)
