"""The motion-parameter panel: every MotionParams field, presets and an overall wind strength.

The layout is ``ui/params_panel.ui`` (loaded at runtime with QUiLoader): the paper's amplitudes
and channels, then the living blade (``deform.*``) and the wind (``wind.*``). Each field's
label, range, step, decimals, unit and tooltip come from its
:class:`~leafstudio.gui.fields.FieldSpec` (:func:`show_field_specs`), and its controls are
bound to the document by object name (:func:`leafstudio.gui.binding.bind_fields`,
:func:`~leafstudio.gui.binding.bind_toggles`). A field whose toggle is off
(:attr:`~leafstudio.gui.fields.FieldSpec.enabled_by`: the blade's settings while the blade is
off, the gusts' while gusts are off) has its controls greyed out.
"""

from __future__ import annotations

from PySide6.QtCore import QSignalBlocker, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGroupBox,
    QInputDialog,
    QLabel,
    QScrollArea,
    QSlider,
    QSpinBox,
    QTabWidget,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from leafstudio.gui.binding import FieldBinding, ToggleBinding, bind_fields, bind_toggles
from leafstudio.gui.document import ALL_FIELDS, LeafDocument, get_field
from leafstudio.gui.fields import CHANNELS, FIELDS, LIVING_CHANNELS, FieldSpec
from leafstudio.gui.presets import (
    BUILTIN_PRESETS,
    delete_user_preset,
    save_user_preset,
    user_presets,
)
from leafstudio.gui.uifile import child as _child
from leafstudio.gui.uifile import load_ui

__all__ = ["ParamsPanel", "field_widgets", "show_field_specs"]

_CUSTOM = "(custom)"

#: The object-name prefixes of a field's widgets.
_PREFIXES = ("label", "slider", "spin", "combo", "check")


def field_widgets(root: QWidget, spec: FieldSpec) -> list[QWidget]:
    """The widgets of `spec` under `root` (its label, slider, spin, combo or check box)."""
    suffix = spec.object_suffix
    found = (root.findChild(QWidget, f"{prefix}_{suffix}") for prefix in _PREFIXES)
    return [widget for widget in found if widget is not None]


def show_field_specs(root: QWidget, specs: tuple[FieldSpec, ...] = FIELDS) -> None:
    """Give each field's widgets under `root` what its FieldSpec says they show.

    For every spec, ``label_<suffix>`` gets the label and tooltip; ``slider_<suffix>``,
    ``spin_<suffix>`` and ``combo_<suffix>`` (those present) get the tooltip; a
    ``QDoubleSpinBox`` also gets the decimals, the range (:attr:`FieldSpec.spin_range`), the
    single step and the unit as its suffix. The seed boxes keep their own 64-bit range. A
    toggle's check box ``check_<suffix>`` gets the label as its text and the tooltip. The
    ``group_<channel>`` box of each channel with a setting in `specs` gets its title from
    :data:`~leafstudio.gui.fields.CHANNELS`, and the ``tab_<suffix>`` page of each such blade
    channel its tab's title from :data:`~leafstudio.gui.fields.LIVING_CHANNELS`. Call it
    before binding (:func:`~leafstudio.gui.binding.bind_fields`), so that the first value
    shown is clamped to the right range.

    Raises
    ------
    LookupError
        When a field has no label (a toggle no check box), a channel no group box or tab,
        under `root`.
    """
    for spec in specs:
        if spec.kind == "toggle":
            check = _child(root, QCheckBox, f"check_{spec.object_suffix}")
            check.setText(spec.label)
            check.setToolTip(spec.tooltip)
            continue
        _show_spec(root, spec)
    shown = {spec.path.rpartition(".")[0] for spec in specs}
    for channel, title in CHANNELS:
        if channel in shown:
            _child(root, QGroupBox, f"group_{channel}").setTitle(title)
    for channel, title in LIVING_CHANNELS:
        if channel not in shown:
            continue
        page = _child(root, QWidget, f"tab_{channel.replace('.', '__')}")
        tabs = page.parentWidget()
        while tabs is not None and not isinstance(tabs, QTabWidget):
            tabs = tabs.parentWidget()
        if tabs is None:
            raise LookupError(f"tab_{channel}: not a page of a QTabWidget")
        tabs.setTabText(tabs.indexOf(page), title)


def _show_spec(root: QWidget, spec: FieldSpec) -> None:
    suffix = spec.object_suffix
    label = _child(root, QLabel, f"label_{suffix}")
    label.setText(spec.label)
    label.setToolTip(spec.tooltip)
    for prefix in ("slider", "spin", "combo"):
        widget = root.findChild(QWidget, f"{prefix}_{suffix}")
        if widget is not None:
            widget.setToolTip(spec.tooltip)
    spin = root.findChild(QDoubleSpinBox, f"spin_{suffix}")
    if spin is not None:
        spin.setDecimals(spec.decimals)  # first: the range is rounded to the decimals
        spin.setRange(*spec.spin_range)
        spin.setSingleStep(spec.step)
        spin.setSuffix(spec.unit)


class ParamsPanel(QWidget):
    """Edits the document's MotionParams; shows them back whenever they change.

    Parameters
    ----------
    document : LeafDocument
        The state the panel edits.
    parent : QWidget, optional
        Qt parent.

    Signals
    -------
    rejected(str)
        An edit the model refused, with the field, the reason and the value kept.
    """

    rejected = Signal(str)

    def __init__(self, document: LeafDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("params_panel")
        self._document = document
        self.form = load_ui("params_panel.ui")
        scroll = QScrollArea(self)
        scroll.setWidgetResizable(True)
        scroll.setWidget(self.form)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(scroll)

        show_field_specs(self.form)
        self.bindings: dict[str, FieldBinding] = bind_fields(self.form, document)
        self.toggles: dict[str, ToggleBinding] = bind_toggles(self.form, document)
        for binding in self.bindings.values():
            binding.rejected.connect(self.rejected)
        for toggle in self.toggles.values():
            toggle.rejected.connect(self.rejected)
        #: Each toggle's dependent widgets, greyed out while it is off.
        self._dependents: dict[str, list[QWidget]] = {path: [] for path in self.toggles}
        for spec in FIELDS:
            if spec.enabled_by:
                self._dependents[spec.enabled_by].extend(field_widgets(self.form, spec))
        self._show_enabled()
        self.combo_preset = _child(self.form, QComboBox, "combo_preset")
        self.slider_wind_strength = _child(self.form, QSlider, "slider_wind_strength")
        self.spin_wind_strength = _child(self.form, QSpinBox, "spin_wind_strength")
        self._wind_percent = 100
        self._scaling = False  # True while the wind-strength box itself changes the params
        self._fill_presets()
        self.combo_preset.activated.connect(self._on_preset_activated)
        _child(self.form, QToolButton, "button_save_preset").clicked.connect(self._save_preset)
        _child(self.form, QToolButton, "button_delete_preset").clicked.connect(self._delete_preset)
        self.slider_wind_strength.valueChanged.connect(self.spin_wind_strength.setValue)
        self.spin_wind_strength.valueChanged.connect(self._on_wind_strength)
        document.leaf_changed.connect(self._reset_wind_strength)
        # Any other change of the amplitudes (an edit, undo, redo) re-bases the strength at
        # 100 %: its next move scales what is there now, by the factor the box says.
        document.params_changed.connect(self._on_params_changed)

    # -- presets -----------------------------------------------------------------------------
    def _fill_presets(self, select: str = _CUSTOM) -> None:
        with QSignalBlocker(self.combo_preset):
            self.combo_preset.clear()
            self.combo_preset.addItem(_CUSTOM)
            self.combo_preset.addItems(list(BUILTIN_PRESETS))
            users = sorted(user_presets())
            if users:
                self.combo_preset.insertSeparator(self.combo_preset.count())
                self.combo_preset.addItems(users)
            self.combo_preset.setCurrentText(select)

    def apply_preset(self, name: str) -> None:
        """Set the parameters to the built-in or user preset `name` (one undo step).

        Raises
        ------
        KeyError
            When there is no such preset.
        """
        params = BUILTIN_PRESETS.get(name) or user_presets()[name]
        self._document.set_params(params, f"Apply preset {name}")
        self._reset_wind_strength()

    def _on_preset_activated(self, index: int) -> None:
        name = self.combo_preset.itemText(index)
        if name and name != _CUSTOM:
            self.apply_preset(name)

    def save_preset(self, name: str) -> None:
        """Store the current parameters as the user preset `name` (in QSettings)."""
        save_user_preset(name, self._document.params)
        self._fill_presets(name)

    def _save_preset(self) -> None:
        name, ok = QInputDialog.getText(self, "Save preset", "Preset name:")
        name = name.strip()
        if ok and name and name not in BUILTIN_PRESETS and name != _CUSTOM:
            self.save_preset(name)

    def _delete_preset(self) -> None:
        name = self.combo_preset.currentText()
        if name in user_presets():
            delete_user_preset(name)
            self._fill_presets()

    # -- wind strength -----------------------------------------------------------------------
    def _on_wind_strength(self, percent: int) -> None:
        with QSignalBlocker(self.slider_wind_strength):
            self.slider_wind_strength.setValue(percent)
        if percent != self._wind_percent and self._wind_percent > 0:
            factor = percent / self._wind_percent
            self._wind_percent = percent
            self._scaling = True
            try:
                self._document.scale_wind(factor)
            finally:
                self._scaling = False

    def _on_params_changed(self, field: str) -> None:
        if field in self._dependents or field == ALL_FIELDS:
            self._show_enabled()
        if not self._scaling and self._wind_percent != 100:
            self._reset_wind_strength()

    # -- greyed-out fields -------------------------------------------------------------------
    def _show_enabled(self) -> None:
        """Enable each toggle's dependent widgets exactly while the toggle is on."""
        for path, widgets in self._dependents.items():
            on = bool(get_field(self._document.params, path))
            for widget in widgets:
                widget.setEnabled(on)

    def _reset_wind_strength(self) -> None:
        self._wind_percent = 100
        for widget in (self.spin_wind_strength, self.slider_wind_strength):
            with QSignalBlocker(widget):
                widget.setValue(100)
