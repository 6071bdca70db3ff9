"""One binding helper: Designer object names <-> document fields (after glue-qt).

A control named ``spin_<suffix>``, ``slider_<suffix>``, ``combo_<suffix>`` or ``check_<suffix>``
(the suffix is a field path with ``.`` spelled ``__``, see :mod:`leafstudio.gui.fields`) edits
that field of the :class:`~leafstudio.gui.document.LeafDocument` and follows it when it changes
(edits, undo, redo), with no hand-written slot per control. Each click of a check box is one
undo step.

No value a user can type, paste or drag makes a slot raise: a value the control cannot hold is
clamped into its range, one the model refuses (NaN, an out-of-range angle) leaves the model at
its last valid value and is reported through :attr:`FieldBinding.rejected`.
"""

from __future__ import annotations

import math
from typing import Any

from PySide6.QtCore import QEvent, QObject, QSignalBlocker, Signal
from PySide6.QtGui import QKeyEvent, QKeySequence
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QSlider,
    QWidget,
)

from leafstudio.gui.document import ALL_FIELDS, LeafDocument, get_field
from leafstudio.gui.fields import FIELDS, METHOD_CHOICES, SLIDER_STEPS, FieldSpec
from leafstudio.gui.spinboxes import SeedSpinBox

__all__ = [
    "FieldBinding",
    "ToggleBinding",
    "bind_fields",
    "bind_toggles",
]


class _DocumentUndoFilter(QObject):
    """Lets Ctrl+Z / Ctrl+Shift+Z reach the document's undo stack from a focused spin box.

    A spin box's line edit claims those keys for its own text undo (a ShortcutOverride),
    which would make the window's Undo do nothing while a value is being edited.
    """

    _KEYS = (QKeySequence.StandardKey.Undo, QKeySequence.StandardKey.Redo)

    def eventFilter(self, watched: QObject, event: QEvent) -> bool:
        """Swallow the line edit's claim on the undo/redo keys (the shortcut then fires)."""
        claims_undo = (
            event.type() == QEvent.Type.ShortcutOverride
            and isinstance(event, QKeyEvent)
            and any(event.matches(key) for key in self._KEYS)
        )
        if claims_undo:
            event.ignore()
        return claims_undo


def _finite(value: Any) -> float | None:
    """`value` as a finite float, or None (NaN, infinities, not a number at all)."""
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return number if math.isfinite(number) else None


class FieldBinding(QObject):
    """Keeps one field's controls and the document in step, in both directions.

    Parameters
    ----------
    spec : FieldSpec
        The field.
    document : LeafDocument
        Where edits go and changes come from.
    root : QWidget
        The widget tree holding the controls, found by object name.

    Signals
    -------
    rejected(str)
        An edit the model refused, with the reason (the model kept its value).
    """

    rejected = Signal(str)

    def __init__(self, spec: FieldSpec, document: LeafDocument, root: QWidget) -> None:
        super().__init__(root)
        self.spec = spec
        self._document = document
        suffix = spec.object_suffix
        self.slider = root.findChild(QSlider, f"slider_{suffix}")
        self.spin: QDoubleSpinBox | SeedSpinBox | None = root.findChild(
            QDoubleSpinBox, f"spin_{suffix}"
        ) or root.findChild(SeedSpinBox, f"spin_{suffix}")
        self.combo = root.findChild(QComboBox, f"combo_{suffix}")
        if self.spin is None and self.combo is None:
            raise LookupError(f"no control named spin_{suffix} or combo_{suffix} in the .ui")
        if self.slider is not None:
            self.slider.setRange(0, SLIDER_STEPS)
            self.slider.valueChanged.connect(self._on_slider)
        if self.spin is not None:
            self.spin.valueChanged.connect(self._on_spin)
            self._undo_filter = _DocumentUndoFilter(self)
            self.spin.installEventFilter(self._undo_filter)
            self.spin.lineEdit().installEventFilter(self._undo_filter)
        if self.combo is not None:
            self.combo.addItems(list(METHOD_CHOICES))
            self.combo.currentTextChanged.connect(self._on_combo)
        document.params_changed.connect(self._on_params_changed)
        self.refresh()

    @property
    def control(self) -> QAbstractSpinBox | QComboBox:
        """The control that holds the value (the spin box, or the combo box)."""
        control = self.spin if self.spin is not None else self.combo
        assert control is not None  # checked in __init__
        return control

    # -- document -> controls ----------------------------------------------------------------
    def refresh(self) -> None:
        """Show the document's value (without echoing it back as an edit)."""
        value = get_field(self._document.params, self.spec.path)
        if self.combo is not None:
            with QSignalBlocker(self.combo):
                self.combo.setCurrentText(str(value))
            return
        if isinstance(self.spin, SeedSpinBox):
            with QSignalBlocker(self.spin):
                self.spin.setValue(int(value))  # clamped to what the box can show
            return
        ui_value = _finite(value)
        if ui_value is None or self.spin is None:
            return  # the model holds only finite values; nothing sensible to show otherwise
        ui_value *= self.spec.scale
        with QSignalBlocker(self.spin):
            self.spin.setValue(ui_value)  # a value beyond the box's range shows clamped
        self._sync_slider(self.spin.value())

    def _sync_slider(self, ui_value: float) -> None:
        if self.slider is None:
            return
        span = self.spec.maximum - self.spec.minimum
        fraction = _finite((ui_value - self.spec.minimum) / span) if span else None
        if fraction is None:
            return
        position = round(min(1.0, max(0.0, fraction)) * SLIDER_STEPS)
        with QSignalBlocker(self.slider):
            self.slider.setValue(position)

    def _on_params_changed(self, field: str) -> None:
        if field in (ALL_FIELDS, self.spec.path):
            self.refresh()

    # -- controls -> document ----------------------------------------------------------------
    def _on_slider(self, position: int) -> None:
        span = self.spec.maximum - self.spec.minimum
        fraction = min(1.0, max(0.0, position / SLIDER_STEPS))
        # The spin box rounds to its decimals and emits valueChanged -> _on_spin.
        if isinstance(self.spin, QDoubleSpinBox):
            self.spin.setValue(self.spec.minimum + span * fraction)

    def _on_spin(self, ui_value: object) -> None:
        if isinstance(self.spin, SeedSpinBox):
            try:
                seed = int(ui_value)  # type: ignore[call-overload]
            except (TypeError, ValueError, OverflowError):
                self._refuse(f"{ui_value!r} is not a whole number")
                return
            self._commit(max(self.spin.minimum(), min(self.spin.maximum(), seed)))
            return
        number = _finite(ui_value)
        if number is None or self.spin is None:
            self._refuse(f"{ui_value!r} is not a finite number")
            return
        number = min(self.spin.maximum(), max(self.spin.minimum(), number))
        self._commit(number / self.spec.scale)
        self._sync_slider(self.spin.value())  # what the box shows: the model's, if refused

    def _on_combo(self, text: str) -> None:
        if text in METHOD_CHOICES:
            self._commit(text)
        else:
            self._refuse(f"{text!r} is not one of {', '.join(METHOD_CHOICES)}")

    def _commit(self, value: object) -> None:
        try:
            self._document.set_param(self.spec.path, value)
        except (ValueError, TypeError, OverflowError) as error:
            # Out of range for the model (e.g. an angle clamp): say why, keep the model's value.
            self._refuse(str(error))
        else:
            self.control.setToolTip(self.spec.tooltip)

    def _refuse(self, reason: str) -> None:
        message = f"{self.spec.name}: {reason}; kept {self._shown_value()}"
        self.control.setToolTip(f"{self.spec.tooltip}\n\nRejected: {reason}")
        self.refresh()
        self.rejected.emit(message)

    def _shown_value(self) -> str:
        value = get_field(self._document.params, self.spec.path)
        if isinstance(value, float):
            return f"{value * self.spec.scale:.{max(self.spec.decimals, 2)}f}{self.spec.unit}"
        return str(value)


class ToggleBinding(QObject):
    """Keeps one boolean field's check box ``check_<suffix>`` and the document in step.

    Parameters
    ----------
    spec : FieldSpec
        The field (of kind ``"toggle"``).
    document : LeafDocument
        Where edits go and changes come from.
    root : QWidget
        The widget tree holding the check box, found by object name.

    Signals
    -------
    rejected(str)
        An edit the model refused, with the reason (the model kept its value).
    """

    rejected = Signal(str)

    def __init__(self, spec: FieldSpec, document: LeafDocument, root: QWidget) -> None:
        super().__init__(root)
        self.spec = spec
        self._document = document
        check = root.findChild(QCheckBox, f"check_{spec.object_suffix}")
        if check is None:
            raise LookupError(f"no QCheckBox named check_{spec.object_suffix} in the .ui")
        self.check: QCheckBox = check
        check.toggled.connect(self._on_toggled)
        document.params_changed.connect(self._on_params_changed)
        self.refresh()

    def refresh(self) -> None:
        """Show the document's value (without echoing it back as an edit)."""
        with QSignalBlocker(self.check):
            self.check.setChecked(bool(get_field(self._document.params, self.spec.path)))

    def _on_params_changed(self, field: str) -> None:
        if field in (ALL_FIELDS, self.spec.path):
            self.refresh()

    def _on_toggled(self, checked: bool) -> None:
        try:
            self._document.set_param(self.spec.path, bool(checked))
        except (ValueError, TypeError, OverflowError) as error:
            self.check.setToolTip(f"{self.spec.tooltip}\n\nRejected: {error}")
            self.refresh()
            self.rejected.emit(f"{self.spec.name}: {error}; kept {self.check.isChecked()}")
        else:
            self.check.setToolTip(self.spec.tooltip)


def bind_fields(
    root: QWidget, document: LeafDocument, specs: tuple[FieldSpec, ...] = FIELDS
) -> dict[str, FieldBinding]:
    """Bind every field in `specs` but the toggles to its controls under `root`, by object name.

    The toggles (kind ``"toggle"``) are bound by :func:`bind_toggles`.

    Returns
    -------
    dict of str to FieldBinding
        The bindings by field path (they live as children of `root`).
    """
    return {
        spec.path: FieldBinding(spec, document, root) for spec in specs if spec.kind != "toggle"
    }


def bind_toggles(
    root: QWidget, document: LeafDocument, specs: tuple[FieldSpec, ...] = FIELDS
) -> dict[str, ToggleBinding]:
    """Bind every toggle in `specs` to its check box under `root`, by object name.

    Returns
    -------
    dict of str to ToggleBinding
        The bindings by field path (they live as children of `root`).
    """
    return {
        spec.path: ToggleBinding(spec, document, root) for spec in specs if spec.kind == "toggle"
    }
