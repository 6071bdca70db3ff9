"""The application's state: the leaf's geometry, its wind, how it was digitized, file and undo.

One source of truth, three parts kept apart (state -> event -> view):

* the **leaf** (geometry, texture, measurements: what the digitizer made or a file held), with a
  generation number that grows whenever a different leaf arrives;
* the **motion parameters** (paper eq. 9-13), edited through the undo stack;
* the **digitize settings** of the leaf's scan (resolution, scale, tolerance, the picked
  leaf, the user's hand corrections), also edited through the undo stack: a change asks for
  the scan to be digitized again (:attr:`LeafDocument.digitize_requested`), and the leaf that
  comes back replaces the geometry only. Each hand correction (a brush stroke, an excluded
  region, a moved landmark) is one such settings change, holding all the corrections so far.

A :class:`LeafModel` is composed from the first two only to save or export it
(:meth:`LeafDocument.compose`). A leaf that arrives from the digitizer never touches the
motion parameters or the undo history: edits made while a scan is digitized are kept. Panels
edit the document; views redraw from its signals and follow :attr:`LeafDocument.generation`,
never object identity. No getter changes anything.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from leafstudio.gui.fields import FIELDS
from leafstudio.gui.tasks import DigitizeSettings
from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams
from leafstudio.motion.params import MAX_ANGLE_RAD, MAX_SHIFT_CM

__all__ = [
    "ALL_FIELDS",
    "FIELD_NAMES",
    "PATH_SEPARATOR",
    "UNDO_LIMIT",
    "WIND_FIELDS",
    "LeafDocument",
    "get_field",
    "scale_wind",
    "set_field",
]

#: Fields scaled by the overall wind strength: the amplitudes W and D of eq. (9)-(13).
WIND_FIELDS = (
    ("max_angle_x_rad", MAX_ANGLE_RAD),
    ("max_angle_y_rad", MAX_ANGLE_RAD),
    ("max_roll_rad", MAX_ANGLE_RAD),
    ("max_shift_x_cm", MAX_SHIFT_CM),
    ("max_shift_y_cm", MAX_SHIFT_CM),
)

#: Separator between the levels of a field path, e.g. ``channel_x.hurst``, ``wind.gusts``.
PATH_SEPARATOR = "."

#: The field name :attr:`LeafDocument.params_changed` carries when many fields changed.
ALL_FIELDS = ""

#: What an undo step of each field is called ("Undo Change Wx swing").
FIELD_NAMES: dict[str, str] = {spec.path: spec.name for spec in FIELDS}

#: Undo steps kept (each holds two MotionParams or two DigitizeSettings: a few hundred bytes,
#: and the hand corrections, whose strokes and regions consecutive steps share).
UNDO_LIMIT = 1000


def _settings_of(node: Any) -> tuple[str, ...]:
    """The fields a path can name in `node`: a dataclass instance's init fields, else none."""
    if not dataclasses.is_dataclass(node) or isinstance(node, type):
        return ()
    return tuple(f.name for f in dataclasses.fields(node) if f.init)


def _no_such_field(path: str, parts: list[str], depth: int, node: Any) -> ValueError:
    where = PATH_SEPARATOR.join(parts[:depth]) or "MotionParams"
    names = _settings_of(node)
    has = f"{where} has {', '.join(names)}" if names else f"{where} has no fields"
    return ValueError(f"{path}: no field {parts[depth]!r} ({has})")


def get_field(params: MotionParams, path: str) -> Any:
    """The value at a field path such as ``"helix_coupling"`` or ``"deform.channel_bend.hurst"``.

    Parameters
    ----------
    params : MotionParams
        The parameters to read.
    path : str
        Field names joined by :data:`PATH_SEPARATOR`, one per level of the nested frozen
        dataclasses (MotionParams, its NoiseChannels, DeformParams, WindParams).

    Returns
    -------
    Any
        The stored value (radians and centimetres, as MotionParams keeps them).

    Raises
    ------
    ValueError
        Naming the path, when a part of it is not a field of the level it names.
    """
    parts = path.split(PATH_SEPARATOR)
    value: Any = params
    for depth, part in enumerate(parts):
        if part not in _settings_of(value):
            raise _no_such_field(path, parts, depth, value)
        value = getattr(value, part)
    return value


def set_field(params: MotionParams, path: str, value: Any) -> MotionParams:
    """A copy of `params` with the field at `path` replaced, every level validated again.

    Each level from the field up to `params` is rebuilt with :func:`dataclasses.replace`, so
    each dataclass's own checks run (``deform.channel_bend.hurst``: the NoiseChannel's, then
    DeformParams', then MotionParams').

    Raises
    ------
    ValueError
        Naming the path, when a part of it is not a field; naming the field, when the value
        is out of range or of the wrong type (nothing changes).
    """
    parts = path.split(PATH_SEPARATOR)
    result = _replaced(params, path, parts, 0, value)
    assert isinstance(result, MotionParams)
    return result


def _replaced(node: Any, path: str, parts: list[str], depth: int, value: Any) -> Any:
    """`node` with ``parts[depth:]`` set to `value` (a new dataclass at each level)."""
    part = parts[depth]
    if part not in _settings_of(node):
        raise _no_such_field(path, parts, depth, node)
    if depth + 1 < len(parts):
        value = _replaced(getattr(node, part), path, parts, depth + 1, value)
    return dataclasses.replace(node, **{part: value})


def scale_wind(params: MotionParams, factor: float) -> MotionParams:
    """`params` with every amplitude W and D multiplied by `factor` (clamped to its maximum)."""
    if not math.isfinite(factor) or factor < 0:
        raise ValueError(f"factor: must be finite and >= 0, got {factor!r}")
    changes = {name: min(maximum, getattr(params, name) * factor) for name, maximum in WIND_FIELDS}
    return params.with_changes(**changes)


class _MergingCommand(QUndoCommand):
    """An edit from `before` to `after`; consecutive edits with one merge key are one step."""

    _ids: dict[str, int] = {}  # noqa: RUF012 - shared registry of merge ids per key

    def __init__(self, text: str, before: Any, after: Any, merge_key: str) -> None:
        super().__init__(text)
        self.before = before
        self.after = after
        self._merge_key = merge_key

    def id(self) -> int:
        if not self._merge_key:
            return -1
        return self._ids.setdefault(f"{type(self).__name__}:{self._merge_key}", len(self._ids) + 1)

    def mergeWith(self, other: QUndoCommand) -> bool:
        if type(other) is not type(self) or not isinstance(other, _MergingCommand):
            return False
        if other._merge_key != self._merge_key:
            return False
        self.after = other.after
        return True


class _ParamsCommand(_MergingCommand):
    """One motion-parameter edit (it holds two MotionParams: settings, no signals)."""

    def __init__(
        self,
        document: LeafDocument,
        text: str,
        before: MotionParams,
        after: MotionParams,
        field: str,
        merge_key: str,
    ) -> None:
        super().__init__(text, before, after, merge_key)
        self._document = document
        self._field = field

    def redo(self) -> None:
        self._document._apply_params(self.after, self._field)

    def undo(self) -> None:
        self._document._apply_params(self.before, self._field)


class _SettingsCommand(_MergingCommand):
    """A change of how the scan is digitized (resolution, scale, tolerance, picked leaf).

    Applying it asks for the scan to be digitized again with the settings. It belongs to one
    scan: after another scan was opened, undoing it changes nothing and it leaves the stack.
    """

    def __init__(
        self,
        document: LeafDocument,
        text: str,
        before: DigitizeSettings,
        after: DigitizeSettings,
        scan: Path,
    ) -> None:
        super().__init__(text, before, after, "")
        self._document = document
        self._scan = scan
        #: Set when its own build failed: undoing it then digitizes nothing (the leaf shown
        #: is the one from before it) and drops it from the stack.
        self.taken_back = False

    def _go(self, settings: DigitizeSettings) -> None:
        if self._document.scan != self._scan:
            self.setObsolete(True)  # another scan's settings: nothing to do here any more
            return
        self._document._apply_settings(settings, rebuild=not self.taken_back)
        if self.taken_back:
            self.setObsolete(True)  # (QUndoStack deletes an obsolete command it undid)

    def redo(self) -> None:
        self._go(self.after)

    def undo(self) -> None:
        self._go(self.before)


class LeafDocument(QObject):
    """The current leaf, its motion parameters, digitize settings, file, dirty flag and undo.

    Signals
    -------
    leaf_changed()
        A different leaf (opened, digitized, digitized again): :attr:`generation` grew.
    params_changed(str)
        Motion parameters changed; carries the field path, or "" when several did.
    settings_changed()
        The digitize settings changed (shown by the scan panel).
    digitize_requested(object, object)
        The scan (Path) should be digitized with these settings (DigitizeSettings): a
        settings edit, its undo or redo.
    dirty_changed(bool)
        The document gained or lost unsaved changes.
    path_changed()
        The file the document is saved to changed.
    """

    leaf_changed = Signal()
    params_changed = Signal(str)
    settings_changed = Signal()
    digitize_requested = Signal(object, object)
    dirty_changed = Signal(bool)
    path_changed = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._leaf: LeafModel | None = None
        self._generation = 0
        self._params = MotionParams()
        self._settings = DigitizeSettings()
        self._scan: Path | None = None
        self._path: Path | None = None
        self._read_only = False
        self._built_dirty = False
        self.undo_stack = QUndoStack(self)
        self.undo_stack.setUndoLimit(UNDO_LIMIT)
        self.undo_stack.cleanChanged.connect(self._on_clean_changed)

    # -- reading -----------------------------------------------------------------------------
    @property
    def leaf(self) -> LeafModel | None:
        """The leaf's geometry, texture and measurements; None before one is open.

        Its ``motion`` is not read: the parameters are :attr:`params`.
        """
        return self._leaf

    @property
    def generation(self) -> int:
        """Grows by one whenever a different leaf arrives (views compare it, not objects)."""
        return self._generation

    @property
    def params(self) -> MotionParams:
        """The current motion parameters (paper eq. 9-13)."""
        return self._params

    @property
    def settings(self) -> DigitizeSettings:
        """How the leaf's scan is (to be) digitized."""
        return self._settings

    @property
    def scan(self) -> Path | None:
        """The scan file the leaf was digitized from, when it is known."""
        return self._scan

    @property
    def path(self) -> Path | None:
        """The leaf-model JSON file the document was opened from or saved to."""
        return self._path

    @property
    def read_only(self) -> bool:
        """True when :attr:`path` must not be written; saving then asks for a new file.

        The bundled sample, a packaged or a read-only file.
        """
        return self._read_only

    @property
    def dirty(self) -> bool:
        """True when there are changes not yet saved."""
        return self._built_dirty or not self.undo_stack.isClean()

    def compose(self) -> LeafModel | None:
        """The leaf with the current motion parameters, as a new LeafModel (to save, export).

        Its ``corrections`` are the settings' (:attr:`settings`): the hand corrections the
        leaf is, or is being, digitized with. Returns None before a leaf is open. The
        document is not changed.
        """
        if self._leaf is None:
            return None
        return dataclasses.replace(
            self._leaf, motion=self._params, corrections=self._settings.corrections
        )

    # -- whole documents ---------------------------------------------------------------------
    def open_model(
        self,
        model: LeafModel,
        path: Path | None = None,
        *,
        scan: Path | None = None,
        read_only: bool = False,
    ) -> None:
        """Start a new document from a saved leaf model: its leaf and its parameters.

        The undo history is cleared (it was another document's). The model's hand corrections
        (``model.corrections``) become the settings' corrections, so that digitizing its scan
        again applies them.

        Parameters
        ----------
        model : LeafModel
            The leaf; its ``motion`` becomes the document's parameters.
        path : Path, optional
            The leaf-model file it came from.
        scan : Path, optional
            The scan it was digitized from, when that file exists.
        read_only : bool
            True for a file Save must not overwrite (the bundled sample).
        """
        was_dirty = self.dirty
        self._leaf = model
        self._generation += 1
        self._params = model.motion
        self._settings = DigitizeSettings(corrections=model.corrections)
        self._scan = scan
        self._path = path
        self._read_only = read_only
        self._built_dirty = False
        self.undo_stack.clear()
        self.undo_stack.setClean()
        self.path_changed.emit()
        self.settings_changed.emit()
        self.leaf_changed.emit()
        self.params_changed.emit(ALL_FIELDS)
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    def set_leaf(
        self,
        leaf: LeafModel,
        scan: Path,
        settings: DigitizeSettings,
        *,
        new_document: bool = False,
    ) -> None:
        """Show a leaf the digitizer made from `scan` with `settings`.

        The motion parameters and the undo history stay as they are. A scan just opened
        (`new_document`, or another scan than the current one) starts a new, unsaved
        document (no file yet); a leaf of the same scan digitized again replaces the geometry
        of this one.
        """
        was_dirty = self.dirty
        new_scan = new_document or self._scan is None or Path(scan) != self._scan
        self._leaf = leaf
        self._generation += 1
        if new_scan:
            self._scan = Path(scan)
            self._path = None
            self._read_only = False
            self._built_dirty = True
            self.path_changed.emit()
        if settings != self._settings:
            self._settings = settings
            self.settings_changed.emit()
        self.leaf_changed.emit()
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    # -- editing -----------------------------------------------------------------------------
    def set_param(self, path: str, value: Any) -> None:
        """Set one field (e.g. ``"channel_x.hurst"``) through the undo stack.

        Raises
        ------
        ValueError
            Naming the field, when the value is out of range (nothing changes).
        """
        after = set_field(self._params, path, value)
        if after != self._params:
            text = f"Change {FIELD_NAMES.get(path, path)}"
            self.undo_stack.push(_ParamsCommand(self, text, self._params, after, path, path))

    def set_params(
        self, params: MotionParams, text: str = "Change parameters", merge_key: str = ""
    ) -> None:
        """Replace all parameters at once (a preset, the wind strength) as one undo step.

        Consecutive calls with the same non-empty `merge_key` merge into one undo step.
        """
        if not isinstance(params, MotionParams):
            raise ValueError(f"params: must be MotionParams, got {params!r}")
        if params != self._params:
            command = _ParamsCommand(self, text, self._params, params, ALL_FIELDS, merge_key)
            self.undo_stack.push(command)

    def scale_wind(self, factor: float) -> None:
        """Multiply every amplitude W, D by `factor` (one undo step)."""
        self.set_params(scale_wind(self._params, factor), "Change wind strength", "wind_strength")

    def set_settings(self, settings: DigitizeSettings, text: str = "Change digitizing") -> bool:
        """Digitize the scan again with `settings`, as one undo step.

        Returns False (and changes nothing) when there is no scan or nothing changed.
        """
        if self._scan is None or settings == self._settings:
            return False
        before = self._settings
        self.undo_stack.push(_SettingsCommand(self, text, before, settings, self._scan))
        return True

    def take_back_settings(self, failed: DigitizeSettings) -> str | None:
        """Undo the last step if it set `failed`, settings whose build failed; its name.

        A correction or setting the digitizer cannot build (e.g. a landmark moved where no
        leaf is) must not stay in the document as if it had been applied: the step is undone
        (the leaf it left is the one shown) and dropped from the history, so redo cannot
        bring it back. Returns None, changing nothing, when the last step is another.
        """
        index = self.undo_stack.index() - 1
        command = self.undo_stack.command(index) if index >= 0 else None
        if not isinstance(command, _SettingsCommand) or command.after is not failed:
            return None
        text = command.text()
        command.taken_back = True  # undone without a rebuild, then it leaves the stack
        self.undo_stack.undo()
        return text

    def request_digitize(self) -> bool:
        """Digitize the scan again with the current settings (not an edit); False with no scan."""
        if self._scan is None:
            return False
        self.digitize_requested.emit(self._scan, self._settings)
        return True

    def mark_saved(self, path: Path) -> None:
        """Record that the document was written to `path` (a file of the user's)."""
        was_dirty = self.dirty
        self._path = path
        self._read_only = False
        self._built_dirty = False
        self.undo_stack.setClean()
        self.path_changed.emit()
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    # -- internals ---------------------------------------------------------------------------
    def _apply_params(self, params: MotionParams, field: str) -> None:
        self._params = params
        self.params_changed.emit(field)

    def _apply_settings(self, settings: DigitizeSettings, *, rebuild: bool) -> None:
        self._settings = settings
        self.settings_changed.emit()
        if rebuild and self._scan is not None:
            self.digitize_requested.emit(self._scan, settings)

    def _on_clean_changed(self, _clean: bool) -> None:
        self.dirty_changed.emit(self.dirty)
