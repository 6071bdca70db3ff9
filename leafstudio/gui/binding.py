"""One binding helper: Designer object names <-> document fields (after glue-qt).

A control named ``spin_<suffix>``, ``slider_<suffix>`` or ``combo_<suffix>`` (the suffix is a
field path with ``.`` spelled ``__``, see :mod:`leafstudio.gui.fields`) edits that field of the
:class:`~leafstudio.gui.document.LeafDocument` and follows it when it changes, with no
hand-written slot per control.
"""

from __future__ import annotations

from PySide6.QtCore import QEvent, QObject, QSignalBlocker
from PySide6.QtGui import QKeyEvent, QKeySequence
from PySide6.QtWidgets import QComboBox, QDoubleSpinBox, QSlider, QSpinBox, QWidget

from leafstudio.gui.document import ALL_FIELDS, LeafDocument, get_field
from leafstudio.gui.fields import FIELDS, METHOD_CHOICES, SLIDER_STEPS, FieldSpec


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
    """

    def __init__(self, spec: FieldSpec, document: LeafDocument, root: QWidget) -> None:
        super().__init__(root)
        self.spec = spec
        self._document = document
        suffix = spec.object_suffix
        self.slider = root.findChild(QSlider, f"slider_{suffix}")
        self.spin: QDoubleSpinBox | QSpinBox | None = root.findChild(
            QDoubleSpinBox, f"spin_{suffix}"
        ) or root.findChild(QSpinBox, f"spin_{suffix}")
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

    # -- document -> controls ----------------------------------------------------------------
    def refresh(self) -> None:
        """Show the document's value (without echoing it back as an edit)."""
        value = get_field(self._document.params, self.spec.path)
        if self.combo is not None:
            with QSignalBlocker(self.combo):
                self.combo.setCurrentText(str(value))
            return
        ui_value = float(value) * self.spec.scale
        if isinstance(self.spin, QDoubleSpinBox):
            with QSignalBlocker(self.spin):
                self.spin.setValue(ui_value)
        elif isinstance(self.spin, QSpinBox):
            with QSignalBlocker(self.spin):
                self.spin.setValue(round(ui_value))
        self._sync_slider(ui_value)

    def _sync_slider(self, ui_value: float) -> None:
        if self.slider is None:
            return
        span = self.spec.maximum - self.spec.minimum
        position = round((ui_value - self.spec.minimum) / span * SLIDER_STEPS)
        with QSignalBlocker(self.slider):
            self.slider.setValue(max(0, min(SLIDER_STEPS, position)))

    def _on_params_changed(self, field: str) -> None:
        if field in (ALL_FIELDS, self.spec.path):
            self.refresh()

    # -- controls -> document ----------------------------------------------------------------
    def _on_slider(self, position: int) -> None:
        span = self.spec.maximum - self.spec.minimum
        ui_value = self.spec.minimum + span * position / SLIDER_STEPS
        # The spin box rounds to its decimals and emits valueChanged -> _on_spin.
        if isinstance(self.spin, QDoubleSpinBox):
            self.spin.setValue(ui_value)
        elif isinstance(self.spin, QSpinBox):
            self.spin.setValue(round(ui_value))

    def _on_spin(self, ui_value: float) -> None:
        stored: float | int = ui_value / self.spec.scale
        if self.spec.kind == "integer":
            stored = round(ui_value)
        self._commit(stored)
        self._sync_slider(float(ui_value))

    def _on_combo(self, text: str) -> None:
        self._commit(text)

    def _commit(self, value: object) -> None:
        try:
            self._document.set_param(self.spec.path, value)
        except ValueError as error:
            # Out of range for the model (e.g. an angle clamp): show the reason, keep the value.
            target = self.spin or self.combo
            if target is not None:
                target.setToolTip(f"{self.spec.tooltip}\n\nRejected: {error}")
            self.refresh()


def bind_fields(
    root: QWidget, document: LeafDocument, specs: tuple[FieldSpec, ...] = FIELDS
) -> dict[str, FieldBinding]:
    """Bind every field in `specs` to its controls under `root`, found by object name.

    Returns
    -------
    dict of str to FieldBinding
        The bindings by field path (they live as children of `root`).
    """
    return {spec.path: FieldBinding(spec, document, root) for spec in specs}
