"""FieldSpec is the one source of what the wind panel's widgets show (label, range, unit, tip).

``ui/params_panel.ui`` holds the layout and the object names; the panel gives each field's
widgets its FieldSpec's label, range, step, decimals, unit and tooltip. These tests check the
widgets of a real window show exactly the FieldSpec values, and that the .ui repeats none of
them (except the seed boxes' tooltips, which must then be equal). The living blade's and the
wind's fields (``deform.*``, ``wind.*``) are checked like the paper's; a toggle is a check box
showing the label itself.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Any

import pytest
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGroupBox,
    QLabel,
    QSlider,
    QTabWidget,
    QWidget,
)

from leafstudio.gui.fields import (
    CHANNELS,
    FIELDS,
    LIVING_CHANNELS,
    METHOD_CHOICES,
    SLIDER_STEPS,
    FieldSpec,
)
from leafstudio.gui.spinboxes import SEED_MAXIMUM, SeedSpinBox
from leafstudio.motion.params import MAX_ANGLE_RAD, MAX_HELIX_COUPLING, MAX_SHIFT_CM
from leafstudio.noise.channel import MAX_PERIOD_S, MAX_PHASE_S, MIN_PERIOD_S
from leafstudio.paths import ui_dir

pytestmark = pytest.mark.gui

#: What a field's widgets must not set in the .ui: FieldSpec says it.
SPEC_PROPERTIES = {"text", "toolTip", "decimals", "minimum", "maximum", "singleStep", "suffix"}


def _widget(root: QWidget, kind: type[Any], name: str) -> Any:
    widget = root.findChild(kind, name)
    assert widget is not None, f"no {kind.__name__} named {name}"
    return widget


def _problems(form: QWidget, spec: FieldSpec) -> list[str]:
    """Every way the widgets of `spec` differ from it."""
    suffix = spec.object_suffix
    out: list[str] = []

    def check(what: str, shown: object, wanted: object) -> None:
        if shown != wanted:
            out.append(f"{what}: shows {shown!r}, FieldSpec says {wanted!r}")

    if spec.kind == "toggle":
        box = _widget(form, QCheckBox, f"check_{suffix}")
        check(f"check_{suffix} text", box.text(), spec.label)
        check(f"check_{suffix} toolTip", box.toolTip(), spec.tooltip)
        return out
    label = _widget(form, QLabel, f"label_{suffix}")
    check(f"label_{suffix} text", label.text(), spec.label)
    check(f"label_{suffix} toolTip", label.toolTip(), spec.tooltip)
    if spec.kind == "number":
        slider = _widget(form, QSlider, f"slider_{suffix}")
        check(f"slider_{suffix} toolTip", slider.toolTip(), spec.tooltip)
        check(f"slider_{suffix} range", (slider.minimum(), slider.maximum()), (0, SLIDER_STEPS))
        spin = _widget(form, QDoubleSpinBox, f"spin_{suffix}")
        check(f"spin_{suffix} decimals", spin.decimals(), spec.decimals)
        check(f"spin_{suffix} range", (spin.minimum(), spin.maximum()), spec.spin_range)
        check(f"spin_{suffix} singleStep", spin.singleStep(), spec.step)
        check(f"spin_{suffix} suffix", spin.suffix(), spec.unit)
        check(f"spin_{suffix} toolTip", spin.toolTip(), spec.tooltip)
    elif spec.kind == "integer":
        seed = _widget(form, SeedSpinBox, f"spin_{suffix}")
        check(f"spin_{suffix} toolTip", seed.toolTip(), spec.tooltip)
        check(f"spin_{suffix} minimum", seed.minimum(), int(spec.minimum))
        check(f"spin_{suffix} maximum", seed.maximum(), SEED_MAXIMUM)
        check(f"spin_{suffix} decimals", spec.decimals, 0)
    else:
        combo = _widget(form, QComboBox, f"combo_{suffix}")
        check(f"combo_{suffix} toolTip", combo.toolTip(), spec.tooltip)
        items = tuple(combo.itemText(i) for i in range(combo.count()))
        check(f"combo_{suffix} items", items, METHOD_CHOICES)
    return out


def test_every_widget_shows_its_field_spec(window: Any) -> None:
    form = window.params_panel.form
    problems = [problem for spec in FIELDS for problem in _problems(form, spec)]
    assert not problems, "\n".join(problems)
    for channel, title in CHANNELS:
        assert _widget(form, QGroupBox, f"group_{channel}").title() == title
    tabs = _widget(form, QTabWidget, "tabs_deform_channels")
    for channel, title in LIVING_CHANNELS:
        page = _widget(form, QWidget, f"tab_{channel.replace('.', '__')}")
        assert tabs.tabText(tabs.indexOf(page)) == title


def test_the_spin_boxes_hold_every_value_the_model_can() -> None:
    degrees = math.degrees(MAX_ANGLE_RAD)
    wanted = {
        "max_angle_x_rad": (0.0, degrees),
        "max_shift_x_cm": (0.0, MAX_SHIFT_CM),
        "helix_coupling": (-MAX_HELIX_COUPLING, MAX_HELIX_COUPLING),
        "channel_x.period_s": (MIN_PERIOD_S, MAX_PERIOD_S),
        "channel_roll.phase_s": (0.0, MAX_PHASE_S),
    }
    specs = {spec.path: spec for spec in FIELDS}
    for path, (low, high) in wanted.items():
        assert specs[path].spin_range == pytest.approx((low, high)), path
    for spec in FIELDS:  # a slider spans part of its box, never more
        low, high = spec.spin_range
        assert low <= spec.minimum <= spec.maximum <= high, spec.path


def test_the_ui_file_repeats_no_field_spec_value() -> None:
    tree = ET.parse(ui_dir() / "params_panel.ui")
    widgets = {w.get("name"): w for w in tree.iter("widget")}
    repeated: list[str] = []
    for spec in FIELDS:
        suffix = spec.object_suffix
        assert f"{'check' if spec.kind == 'toggle' else 'label'}_{suffix}" in widgets, suffix
        for prefix in ("label", "slider", "spin", "combo", "check"):
            widget = widgets.get(f"{prefix}_{suffix}")
            if widget is None:
                continue
            for prop in widget.findall("property"):
                name = prop.get("name")
                if name not in SPEC_PROPERTIES:
                    continue
                if spec.kind == "integer" and prefix == "spin" and name == "toolTip":
                    # kept for a bare load_ui (test_spinboxes); it must equal the spec's
                    assert prop.findtext("string") == spec.tooltip, suffix
                    continue
                repeated.append(f"{prefix}_{suffix}.{name}")
    for channel, _ in CHANNELS:
        if widgets[f"group_{channel}"].find("property[@name='title']") is not None:
            repeated.append(f"group_{channel}.title")
    for channel, _ in LIVING_CHANNELS:
        page = widgets[f"tab_{channel.replace('.', '__')}"]
        if page.find("attribute[@name='title']") is not None:
            repeated.append(f"tab_{channel}.title")
    assert not repeated, f"set from fields.py, not the .ui: {repeated}"
