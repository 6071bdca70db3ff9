"""The plant mode's parameters: sliders with spin boxes, each edit an undo step (issue 17).

:data:`PLANT_FIELDS` lists the plant's parameters as :class:`~leafstudio.gui.fieldspec.
FieldSpec` (paths of :func:`~leafstudio.gui.plant_document.plant_with`): the phyllotaxis
generator's, the stem's length and radius, the coherent wind's front speed and own share,
and the shared wind's direction, speed and gusts (the leaf panel's own specs). A
:class:`PlantFieldBinding` keeps one field's controls and the
:class:`~leafstudio.gui.plant_document.PlantDocument` in step both ways (edits, undo, redo);
a value the plant refuses leaves the plant as it was and is reported (:attr:`PlantParamsPanel.
rejected`). The panel also holds the leaf chooser ("Leaf #") of the signals panel.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from PySide6.QtCore import QObject, QSignalBlocker, Qt, Signal
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QScrollArea,
    QSlider,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from leafstudio.geometry.phyllotaxis import PATTERNS
from leafstudio.gui.fields_living import WIND_MODEL_FIELDS
from leafstudio.gui.fieldspec import DEG, SLIDER_STEPS, FieldSpec
from leafstudio.gui.plant_document import PlantDocument
from leafstudio.gui.spinboxes import SeedSpinBox
from leafstudio.motion.wind import MAX_SPEED_M_S

__all__ = ["PLANT_FIELDS", "PLANT_GROUPS", "PlantFieldBinding", "PlantParamsPanel"]


def _spec(
    path: str, label: str, unit: str, span: tuple[float, float], tip: str, **kw: Any
) -> FieldSpec:
    """A number field: slider span `span` in user units (``scale`` x stored value)."""
    step = kw.pop("step", (span[1] - span[0]) / 100.0)
    return FieldSpec(
        path, label, unit, kw.pop("scale", 1.0), *span, step, kw.pop("decimals", 2), tip, **kw
    )


def _wind(path: str) -> FieldSpec:
    spec = next(s for s in WIND_MODEL_FIELDS if s.path == path)
    return dataclasses.replace(spec, path=f"motion.{path}")


#: The plant's parameters, in groups as the panel shows them (title, specs).
PLANT_GROUPS: tuple[tuple[str, tuple[FieldSpec, ...]], ...] = (
    (
        "Leaves",
        (
            FieldSpec(
                "generator.pattern", "Pattern", "", 1.0, 0.0, 0.0, 1.0, 0,
                "How the leaves are arranged: spiral (one per node, turned by the divergence), "
                "alternate, opposite (decussate pairs) or whorled.", kind="choice",
            ),
            _spec("generator.node_count", "Nodes", "", (1.0, 200.0), "Number of nodes along "
                  "the stem (one leaf each, two when opposite, the whorl's count when whorled).",
                  step=1.0, decimals=0, box_range=(1.0, 5000.0)),
            _spec("generator.whorl_count", "Leaves per whorl", "", (2.0, 8.0), "Leaves at "
                  "each node of a whorled plant.", step=1.0, decimals=0, box_range=(2.0, 64.0)),
            _spec("generator.divergence_rad", "Divergence", " °", (0.0, 360.0), "The angle "
                  "round the stem from one node's leaf to the next's (spiral; 137.5° golden).",
                  scale=DEG, step=0.5, decimals=1),
            _spec("generator.petiole_angle_rad", "Petiole angle", " °", (0.0, 180.0), "The "
                  "angle between the stem and each petiole.", scale=DEG, step=1.0, decimals=1),
            _spec("generator.scale", "Leaf size", " x", (0.05, 3.0), "Every leaf's size "
                  "relative to its leaf model.", step=0.01),
            _spec("generator.size_jitter", "Size variation", " %", (0.0, 90.0), "Each leaf's "
                  "size varies by up to this much either way (seeded).", scale=100.0, step=1.0,
                  decimals=0),
            _spec("generator.angle_jitter_rad", "Angle variation", " °", (0.0, 45.0), "Each "
                  "leaf's azimuth and petiole angle vary by up to this much (seeded).",
                  scale=DEG, step=0.5, decimals=1, box_range=(0.0, 180.0)),
            FieldSpec("generator.seed", "Seed", "", 1.0, 0.0, 0.0, 1.0, 0, "Seed of the "
                      "variations and of every leaf's own noise.", kind="integer"),
        ),
    ),
    (
        "Stem",
        (
            _spec("stem.length_cm", "Stem length", " cm", (5.0, 200.0), "The stem's length; "
                  "the leaves keep their places along it.", step=0.5, decimals=1,
                  box_range=(0.5, 2000.0)),
            _spec("stem.radius_cm", "Stem radius", " cm", (0.05, 3.0), "The stem's radius: the "
                  "leaves attach on its surface.", step=0.05, box_range=(0.01, 50.0)),
        ),
    ),
    (
        "Wind",
        (
            _wind("wind.azimuth_rad"),
            _wind("wind.speed_m_s"),
            _wind("wind.gusts"),
            _spec("coherent.front_speed_m_s", "Front speed", " m/s", (0.5, 20.0), "How fast a "
                  "gust crosses the plant: a leaf d m downwind meets it d / v s later.",
                  step=0.1, decimals=1, box_range=(0.1, MAX_SPEED_M_S)),
            _spec("coherent.own_share", "Own share", "", (0.0, 1.0), "s: each leaf's own noise "
                  "against the shared wind, G = sqrt(1 - s²) shared + s own.", step=0.01),
        ),
    ),
)  # fmt: skip

#: Every plant parameter, in the panel's order.
PLANT_FIELDS: tuple[FieldSpec, ...] = tuple(spec for _, specs in PLANT_GROUPS for spec in specs)


class PlantFieldBinding(QObject):
    """Keeps one plant parameter's controls and the document in step, in both directions.

    Parameters
    ----------
    spec : FieldSpec
        The parameter (its path, units and range).
    document : PlantDocument
        Where edits go and changes come from.
    parent : QWidget
        The row's parent; the controls are made here (:attr:`widgets`).

    Signals
    -------
    rejected(str)
        An edit the plant refused, with the reason (the plant kept its value).
    """

    rejected = Signal(str)

    def __init__(self, spec: FieldSpec, document: PlantDocument, parent: QWidget) -> None:
        super().__init__(parent)
        self.spec = spec
        self._document = document
        self.slider: QSlider | None = None
        self.spin: QDoubleSpinBox | SeedSpinBox | None = None
        self.combo: QComboBox | None = None
        self.check: QCheckBox | None = None
        self.widgets: list[QWidget] = self._make(spec, parent)
        for widget in self.widgets:
            widget.setToolTip(spec.tooltip)
            widget.setObjectName(f"{type(widget).__name__}_{spec.object_suffix}")
        document.plant_changed.connect(self._on_plant_changed)
        self.refresh()

    def _make(self, spec: FieldSpec, parent: QWidget) -> list[QWidget]:
        if spec.kind == "choice":
            self.combo = QComboBox(parent)
            self.combo.addItems(list(PATTERNS))
            self.combo.currentTextChanged.connect(self._commit)
            return [self.combo]
        if spec.kind == "toggle":
            self.check = QCheckBox(spec.label, parent)
            self.check.toggled.connect(self._commit)
            return [self.check]
        if spec.kind == "integer":
            self.spin = SeedSpinBox(parent)
            self.spin.valueChanged.connect(self._commit)
            return [self.spin]
        self.slider = QSlider(Qt.Orientation.Horizontal, parent)
        self.slider.setRange(0, SLIDER_STEPS)
        self.slider.valueChanged.connect(self._on_slider)
        spin = QDoubleSpinBox(parent)
        spin.setRange(*spec.spin_range)
        spin.setDecimals(spec.decimals)
        spin.setSingleStep(spec.step)
        spin.setSuffix(spec.unit)
        spin.setKeyboardTracking(False)
        spin.valueChanged.connect(self._on_spin)
        self.spin = spin
        return [self.slider, spin]

    # -- document -> controls -------------------------------------------------------------------
    def refresh(self) -> None:
        """Show the document's value (without echoing it back as an edit)."""
        value = self._document.value(self.spec.path)
        plant = self._document.plant
        generated = plant is not None and plant.generator is not None
        fixed = self.spec.path.startswith(("generator.", "stem.")) and not generated
        for widget in self.widgets:
            widget.setEnabled(plant is not None and not fixed)
        if value is None:
            return
        controls = (self.combo, self.check, self.spin, self.slider)
        blockers = [QSignalBlocker(control) for control in controls if control is not None]
        self._show(value)
        del blockers

    def _show(self, value: Any) -> None:
        if self.combo is not None:
            self.combo.setCurrentText(str(value))
        elif self.check is not None:
            self.check.setChecked(bool(value))
        elif isinstance(self.spin, SeedSpinBox):
            self.spin.setValue(int(value))
        elif isinstance(self.spin, QDoubleSpinBox):
            self.spin.setValue(float(value) * self.spec.scale)
            self._sync_slider(self.spin.value())

    def _sync_slider(self, ui_value: float) -> None:
        if self.slider is None:
            return
        span = self.spec.maximum - self.spec.minimum
        fraction = min(1.0, max(0.0, (ui_value - self.spec.minimum) / span)) if span else 0.0
        with QSignalBlocker(self.slider):
            self.slider.setValue(round(fraction * SLIDER_STEPS))

    def _on_plant_changed(self, path: str) -> None:
        if path in ("", self.spec.path):
            self.refresh()

    # -- controls -> document -------------------------------------------------------------------
    def _on_slider(self, position: int) -> None:
        fraction = min(1.0, max(0.0, position / SLIDER_STEPS))
        if isinstance(self.spin, QDoubleSpinBox):  # it rounds, then emits valueChanged
            self.spin.setValue(
                self.spec.minimum + (self.spec.maximum - self.spec.minimum) * fraction
            )

    def _on_spin(self, ui_value: float) -> None:
        if not math.isfinite(ui_value):
            self._refuse(f"{ui_value!r} is not a finite number")
            return
        self._commit(ui_value / self.spec.scale)
        if self.spin is not None and isinstance(self.spin, QDoubleSpinBox):
            self._sync_slider(self.spin.value())

    def _commit(self, value: object) -> None:
        if self._document.plant is None:
            return
        try:
            self._document.set_param(self.spec.path, value, self.spec.name)
        except (ValueError, TypeError, OverflowError) as error:
            self._refuse(str(error))

    def _refuse(self, reason: str) -> None:
        self.refresh()
        self.rejected.emit(f"{self.spec.name}: {reason}; kept the plant as it was")


class PlantParamsPanel(QWidget):
    """The plant's parameters in groups, and the leaf chooser of the signals panel.

    Parameters
    ----------
    document : PlantDocument
        The plant edited.
    parent : QWidget, optional
        Qt parent.

    Signals
    -------
    rejected(str)
        An edit the plant refused (the reason).
    leaf_chosen(int)
        The leaf whose signals are plotted changed (0-based index).

    Attributes
    ----------
    bindings : dict of str to PlantFieldBinding
        One per parameter path.
    spin_leaf : QSpinBox
        "Leaf #", 1-based as the user reads it (1: the leaf nearest the stem's base).
    """

    rejected = Signal(str)
    leaf_chosen = Signal(int)

    def __init__(self, document: PlantDocument, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("plant_params_panel")
        self._document = document
        inner = QWidget()
        column = QVBoxLayout(inner)
        self.bindings: dict[str, PlantFieldBinding] = {}
        for title, specs in PLANT_GROUPS:
            box = QGroupBox(title, inner)
            form = QFormLayout(box)
            for spec in specs:
                binding = PlantFieldBinding(spec, document, box)
                binding.rejected.connect(self.rejected)
                self.bindings[spec.path] = binding
                row = QHBoxLayout()
                for widget in binding.widgets:
                    row.addWidget(widget, 1 if widget is binding.slider else 0)
                form.addRow("" if spec.kind == "toggle" else spec.label, row)
            column.addWidget(box)
        signals = QGroupBox("Signals", inner)
        form = QFormLayout(signals)
        self.spin_leaf = QSpinBox(signals)
        self.spin_leaf.setObjectName("spin_leaf")
        self.spin_leaf.setToolTip("The leaf whose Nx, Ny, NR the signals panel plots (1: lowest)")
        self.spin_leaf.setRange(1, 1)
        self.spin_leaf.valueChanged.connect(lambda value: self.leaf_chosen.emit(value - 1))
        self.label_leaves = QLabel(signals)
        row = QHBoxLayout()
        row.addWidget(self.spin_leaf)
        row.addWidget(self.label_leaves, 1)
        form.addRow("Leaf #", row)
        column.addWidget(signals)
        column.addStretch(1)
        scroll = QScrollArea(self)
        scroll.setWidgetResizable(True)
        scroll.setWidget(inner)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(scroll)
        document.plant_changed.connect(self._on_plant_changed)
        self._on_plant_changed("")

    @property
    def chosen_leaf(self) -> int:
        """The plotted leaf's index (0-based)."""
        return self.spin_leaf.value() - 1

    def choose_leaf(self, index: int) -> None:
        """Plot leaf `index` (0-based; clamped to the plant's leaves)."""
        self.spin_leaf.setValue(index + 1)

    def _on_plant_changed(self, _path: str) -> None:
        plant = self._document.plant
        count = 0 if plant is None else len(plant.leaves)
        self.spin_leaf.setRange(1, max(1, count))  # (clamps the value: emits leaf_chosen)
        self.spin_leaf.setEnabled(count > 0)
        self.label_leaves.setText(f"of {count}")
