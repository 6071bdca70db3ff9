"""The application's state: the current leaf, its motion parameters, its file and undo stack.

Panels edit the document; views redraw from its signals. Widgets never talk to each other
(ARCHITECTURE.md, "state -> event -> view").
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams
from leafstudio.motion.params import MAX_ANGLE_RAD, MAX_SHIFT_CM
from leafstudio.noise import NoiseChannel

#: Fields scaled by the overall wind strength: the amplitudes W and D of eq. (9)-(13).
WIND_FIELDS = (
    ("max_angle_x_rad", MAX_ANGLE_RAD),
    ("max_angle_y_rad", MAX_ANGLE_RAD),
    ("max_roll_rad", MAX_ANGLE_RAD),
    ("max_shift_x_cm", MAX_SHIFT_CM),
    ("max_shift_y_cm", MAX_SHIFT_CM),
)

#: Separator between a channel and its setting in a field path, e.g. ``channel_x.hurst``.
PATH_SEPARATOR = "."

#: The field name :attr:`LeafDocument.params_changed` carries when many fields changed.
ALL_FIELDS = ""


def get_field(params: MotionParams, path: str) -> Any:
    """The value at a field path such as ``"helix_coupling"`` or ``"channel_x.hurst"``.

    Parameters
    ----------
    params : MotionParams
        The parameters to read.
    path : str
        A MotionParams field, or ``channel.setting`` for a NoiseChannel setting.

    Returns
    -------
    Any
        The stored value (radians and centimetres, as MotionParams keeps them).
    """
    value: Any = params
    for part in path.split(PATH_SEPARATOR):
        value = getattr(value, part)
    return value


def set_field(params: MotionParams, path: str, value: Any) -> MotionParams:
    """A copy of `params` with the field at `path` replaced (validated again).

    Raises
    ------
    ValueError
        Naming the field, when the value is out of range.
    """
    head, _, setting = path.partition(PATH_SEPARATOR)
    if not setting:
        return params.with_changes(**{head: value})
    channel = getattr(params, head)
    if not isinstance(channel, NoiseChannel):
        raise ValueError(f"{head}: not a noise channel")
    return params.with_changes(**{head: dataclasses.replace(channel, **{setting: value})})


def scale_wind(params: MotionParams, factor: float) -> MotionParams:
    """`params` with every amplitude W and D multiplied by `factor` (clamped to its maximum)."""
    if not math.isfinite(factor) or factor < 0:
        raise ValueError(f"factor: must be finite and >= 0, got {factor!r}")
    changes = {name: min(maximum, getattr(params, name) * factor) for name, maximum in WIND_FIELDS}
    return params.with_changes(**changes)


class _ParamsCommand(QUndoCommand):
    """One parameter edit; consecutive edits of the same field merge into one undo step."""

    _ids: dict[str, int] = {}  # noqa: RUF012 - shared registry of merge ids per field

    def __init__(
        self,
        document: LeafDocument,
        before: MotionParams,
        after: MotionParams,
        field: str,
        merge_key: str | None = None,
    ) -> None:
        super().__init__(f"Change {field or 'parameters'}")
        self._document = document
        self._before = before
        self._after = after
        self._field = field
        self._merge_key = field if merge_key is None else merge_key

    def id(self) -> int:
        if not self._merge_key:
            return -1
        return self._ids.setdefault(self._merge_key, len(self._ids) + 1)

    def mergeWith(self, other: QUndoCommand) -> bool:
        if not isinstance(other, _ParamsCommand) or other._merge_key != self._merge_key:
            return False
        self._after = other._after
        return True

    def redo(self) -> None:
        self._document._apply(self._after, self._field)

    def undo(self) -> None:
        self._document._apply(self._before, self._field)


class LeafDocument(QObject):
    """The current leaf model, its motion parameters, file path, dirty flag and undo stack.

    Signals
    -------
    model_changed()
        A different leaf (opened, built or reset); the parameters changed with it.
    params_changed(str)
        Motion parameters changed; carries the field path, or "" when several did.
    dirty_changed(bool)
        The document gained or lost unsaved changes.
    path_changed()
        The file the document is saved to changed.
    """

    model_changed = Signal()
    params_changed = Signal(str)
    dirty_changed = Signal(bool)
    path_changed = Signal()

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._model: LeafModel | None = None
        self._params = MotionParams()
        self._path: Path | None = None
        self._built_dirty = False
        self.undo_stack = QUndoStack(self)
        self.undo_stack.cleanChanged.connect(self._on_clean_changed)

    # -- reading -----------------------------------------------------------------------------
    @property
    def model(self) -> LeafModel | None:
        """The current leaf, with the document's motion parameters (None before one is open)."""
        if self._model is None:
            return None
        if self._model.motion != self._params:
            self._model = dataclasses.replace(self._model, motion=self._params)
        return self._model

    @property
    def params(self) -> MotionParams:
        """The current motion parameters (paper eq. 9-13)."""
        return self._params

    @property
    def path(self) -> Path | None:
        """The leaf-model JSON file the document was opened from or saved to."""
        return self._path

    @property
    def dirty(self) -> bool:
        """True when there are changes not yet saved."""
        return self._built_dirty or not self.undo_stack.isClean()

    # -- editing -----------------------------------------------------------------------------
    def set_model(self, model: LeafModel, path: Path | None = None, *, dirty: bool = False) -> None:
        """Replace the leaf (and its parameters); clears the undo history.

        Parameters
        ----------
        model : LeafModel
            The new leaf; its ``motion`` becomes the document's parameters.
        path : Path, optional
            The leaf-model file it came from (None for a leaf just built from a scan).
        dirty : bool
            True for a leaf not saved anywhere yet (e.g. built from a scan).
        """
        was_dirty = self.dirty
        self._model = model
        self._params = model.motion
        self._path = path
        self._built_dirty = dirty
        self.undo_stack.clear()
        self.undo_stack.setClean()
        self.path_changed.emit()
        self.model_changed.emit()
        self.params_changed.emit(ALL_FIELDS)
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    def set_param(self, path: str, value: Any) -> None:
        """Set one field (e.g. ``"channel_x.hurst"``) through the undo stack.

        Raises
        ------
        ValueError
            Naming the field, when the value is out of range (nothing changes).
        """
        after = set_field(self._params, path, value)
        if after != self._params:
            self.undo_stack.push(_ParamsCommand(self, self._params, after, path))

    def set_params(
        self, params: MotionParams, text: str = "Change parameters", merge_key: str = ""
    ) -> None:
        """Replace all parameters at once (a preset, the wind strength) as one undo step.

        Consecutive calls with the same non-empty `merge_key` merge into one undo step.
        """
        if params != self._params:
            command = _ParamsCommand(self, self._params, params, ALL_FIELDS, merge_key)
            command.setText(text)
            self.undo_stack.push(command)

    def scale_wind(self, factor: float) -> None:
        """Multiply every amplitude W, D by `factor` (one undo step)."""
        self.set_params(scale_wind(self._params, factor), "Wind strength", "wind_strength")

    def mark_saved(self, path: Path) -> None:
        """Record that the document was written to `path`."""
        was_dirty = self.dirty
        self._path = path
        self._built_dirty = False
        self.undo_stack.setClean()
        self.path_changed.emit()
        if was_dirty != self.dirty:
            self.dirty_changed.emit(self.dirty)

    # -- internals ---------------------------------------------------------------------------
    def _apply(self, params: MotionParams, field: str) -> None:
        self._params = params
        self.params_changed.emit(field)

    def _on_clean_changed(self, _clean: bool) -> None:
        self.dirty_changed.emit(self.dirty)
