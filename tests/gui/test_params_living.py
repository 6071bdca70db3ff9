"""The living blade's and the wind's parameters in the panel (issue 16), through real widgets.

Every ``deform.*`` and ``wind.*`` field has a control showing its FieldSpec; a slider, a typed
value or a click changes the document at that path as one undo step named by the field, and
undo gives back the exact MotionParams before it; values the box or the model cannot hold are
clamped or refused without raising; the blade's and the gusts' settings are greyed out while
their toggle is off; the built-in presets are the weathers of ``WEATHER_PRESETS`` without
scaling the paper's W and D a second time; a preset stored before the living blade still loads.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Iterator

import pytest
from PySide6.QtCore import QSettings, Qt
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QScrollArea,
    QSlider,
    QStyle,
    QStyleOptionButton,
    QWidget,
)
from pytestqt.qtbot import QtBot

from leafstudio.gui.document import (
    FIELD_NAMES,
    WIND_FIELDS,
    LeafDocument,
    get_field,
    set_field,
)
from leafstudio.gui.fields import LIVING_FIELDS, METHOD_CHOICES, SLIDER_STEPS, FieldSpec
from leafstudio.gui.fields_living import BLADE_TOGGLE, GUSTS_TOGGLE
from leafstudio.gui.params_panel import ParamsPanel, field_widgets
from leafstudio.gui.presets import BUILTIN_PRESETS, PRESET_CHANNEL_CHANGES
from leafstudio.gui.spinboxes import SEED_MAXIMUM, SeedSpinBox
from leafstudio.motion import MotionParams
from leafstudio.motion.weather import WEATHER_PRESETS

pytestmark = pytest.mark.gui

SPECS = {spec.path: spec for spec in LIVING_FIELDS}
NUMBERS = [spec for spec in LIVING_FIELDS if spec.kind == "number"]

#: The default breeze exactly as LeafStudio 0.1 stored it (no "deform", no "wind").
OLD_PRESET = (
    '{"max_angle_x_rad": 0.13962634015954636, "max_angle_y_rad": 0.20943951023931956, '
    '"max_roll_rad": 0.10471975511965978, "max_shift_x_cm": 0.2, "max_shift_y_cm": 0.3, '
    '"helix_coupling": 0.5, "channel_x": {"hurst": 0.75, "period_s": 5.0, "phase_s": 0.0, '
    '"seed": 1, "method": "rmd"}, "channel_y": {"hurst": 0.8, "period_s": 6.0, "phase_s": '
    '1.3, "seed": 2, "method": "rmd"}, "channel_roll": {"hurst": 0.7, "period_s": 4.0, '
    '"phase_s": 2.1, "seed": 3, "method": "rmd"}}'
)

#: Each built-in preset's H shift and tempo of the paper's channels, as before the wind model.
CHANNEL_CHANGES = {"calm": (0.1, 0.7), "gusty": (-0.2, 1.5), "storm": (-0.35, 2.5)}


@pytest.fixture
def panel(qtbot: QtBot) -> Iterator[ParamsPanel]:
    """A shown ParamsPanel on a fresh document (no leaf, no GL)."""
    document = LeafDocument()
    widget = ParamsPanel(document)
    qtbot.addWidget(widget)
    widget.resize(360, 800)
    widget.show()
    qtbot.waitExposed(widget)
    yield widget


def _doc(panel: ParamsPanel) -> LeafDocument:
    return panel._document


def _spin(panel: ParamsPanel, path: str) -> QDoubleSpinBox:
    spin = panel.bindings[path].spin
    assert isinstance(spin, QDoubleSpinBox), path
    return spin


def _one_step(panel: ParamsPanel, before: MotionParams, spec: FieldSpec, count: int) -> None:
    """The last edit was one undo step named by `spec`; undo gives `before`, redo the edit."""
    stack = _doc(panel).undo_stack
    after = _doc(panel).params
    assert stack.count() == count + 1, spec.path
    assert stack.undoText() == f"Change {spec.name}"
    stack.undo()
    assert _doc(panel).params == before, spec.path
    stack.redo()
    assert _doc(panel).params == after, spec.path


def _click(qtbot: QtBot, panel: ParamsPanel, check: QCheckBox) -> None:
    """Scroll `check` into view and click its indicator, as a user does."""
    scroll = panel.findChild(QScrollArea)
    assert scroll is not None
    scroll.ensureWidgetVisible(check)
    option = QStyleOptionButton()
    check.initStyleOption(option)
    box = check.style().subElementRect(QStyle.SubElement.SE_CheckBoxIndicator, option, check)
    assert not check.visibleRegion().intersected(box).isEmpty()
    qtbot.mouseClick(check, Qt.MouseButton.LeftButton, pos=box.center())


# -- the document's paths ------------------------------------------------------------------------
def test_paths_of_any_depth_are_read_and_rebuilt_with_validation() -> None:
    base = MotionParams()
    assert get_field(base, "deform.channel_bend.hurst") == base.deform.channel_bend.hurst
    assert get_field(base, "wind.gusts") is False
    changed = set_field(base, "deform.channel_bend.hurst", 0.3)
    assert changed.deform.channel_bend.hurst == 0.3
    assert changed == dataclasses.replace(
        base,
        deform=dataclasses.replace(
            base.deform, channel_bend=dataclasses.replace(base.deform.channel_bend, hurst=0.3)
        ),
    )
    assert base.deform.channel_bend.hurst != 0.3  # frozen: the original stays
    with pytest.raises(ValueError, match="hurst"):
        set_field(base, "deform.channel_bend.hurst", 1.5)  # NoiseChannel's own check
    with pytest.raises(ValueError, match="gust_min_m_s"):
        set_field(base, "wind.gust_min_m_s", base.wind.gust_max_m_s + 1.0)  # WindParams'
    with pytest.raises(ValueError, match="enabled"):
        set_field(base, "deform.enabled", 1)  # not a boolean
    for bad in ("deform.bogus", "wind.gusts.real", "channel_x._stats", "nope", "deform..x"):
        pattern = "^" + re.escape(bad) + ": no field"
        with pytest.raises(ValueError, match=pattern):
            set_field(base, bad, 1.0)
        with pytest.raises(ValueError, match=pattern):
            get_field(base, bad)
    assert FIELD_NAMES["deform.bend_rad"] == "Bend amplitude"
    document = LeafDocument()
    document.set_param("deform.bend_rad", 0.1)
    assert document.undo_stack.undoText() == "Change Bend amplitude"


# -- controls and specs --------------------------------------------------------------------------
def _control_problems(panel: ParamsPanel, spec: FieldSpec) -> list[str]:
    """Every way the controls of `spec` differ from it (an empty list when they agree)."""
    form, suffix = panel.form, spec.object_suffix
    if spec.kind == "toggle":
        check = form.findChild(QCheckBox, f"check_{suffix}")
        shown = None if check is None else (check.text(), check.toolTip())
        return [] if shown == (spec.label, spec.tooltip) else [f"check_{suffix}: {shown}"]
    problems = [
        f"{w.objectName()} toolTip"
        for w in field_widgets(form, spec)
        if w.toolTip() != spec.tooltip
    ]
    if spec.kind == "number":
        slider = form.findChild(QSlider, f"slider_{suffix}")
        spin = form.findChild(QDoubleSpinBox, f"spin_{suffix}")
        shown = (
            None if slider is None else (slider.minimum(), slider.maximum()),
            None if spin is None else (spin.minimum(), spin.maximum()),
            None if spin is None else (spin.suffix(), spin.decimals(), spin.singleStep()),
        )
        wanted = ((0, SLIDER_STEPS), spec.spin_range, (spec.unit, spec.decimals, spec.step))
    elif spec.kind == "integer":
        seed = form.findChild(SeedSpinBox, f"spin_{suffix}")
        shown = None if seed is None else (seed.minimum(), seed.maximum())
        wanted = (0, SEED_MAXIMUM)
    else:
        combo = form.findChild(QComboBox, f"combo_{suffix}")
        shown = None if combo is None else tuple(combo.itemText(i) for i in range(combo.count()))
        wanted = METHOD_CHOICES
    if shown != wanted:
        problems.append(f"{suffix}: shows {shown}, FieldSpec says {wanted}")
    return problems


def test_every_living_field_has_a_control_with_its_spec(panel: ParamsPanel) -> None:
    problems = [p for spec in LIVING_FIELDS for p in _control_problems(panel, spec)]
    assert not problems, "\n".join(problems)
    assert set(panel.bindings) | set(panel.toggles) >= set(SPECS)
    units = {spec.path: spec.unit for spec in LIVING_FIELDS}
    assert all(units[p] == " °" for p in units if p.endswith("_rad"))
    assert all(units[p] == " m/s" for p in units if p.endswith("_m_s"))
    assert all(units[p] == " cm" for p in units if p.endswith("_cm"))
    assert all(units[p] == " s" for p in units if p.endswith("_s") and not p.endswith("_m_s"))


def test_the_exact_rigid_motion_is_named_in_the_toggles_and_speed_tooltips() -> None:
    for path in (BLADE_TOGGLE, GUSTS_TOGGLE, "wind.speed_m_s"):
        tip = SPECS[path].tooltip
        assert "eq. (9)-(13) exactly" in tip and "3 m/s" in tip, path


def test_every_box_value_is_valid_and_the_boxes_reach_the_model_limits() -> None:
    base = MotionParams().with_changes(
        wind=MotionParams().wind.with_changes(gust_min_m_s=0.0, gust_max_m_s=60.0)
    )
    for spec in NUMBERS:
        low, high = spec.spin_range
        assert low <= spec.minimum <= spec.maximum <= high, spec.path
        for ui_value in (low, high):  # the box never offers a value the model refuses
            set_field(base, spec.path, ui_value / spec.scale)
        if spec.path.endswith(".hurst"):
            continue  # H in (0, 1): the box stops at [0.01, 0.99]
        for outside in (low - 1e-6 * max(1.0, abs(low)), high * (1 + 1e-9) + 1e-9):
            with pytest.raises(ValueError):
                set_field(base, spec.path, outside / spec.scale)


# -- edits ---------------------------------------------------------------------------------------
def test_moving_each_slider_is_one_named_undo_step(panel: ParamsPanel) -> None:
    document = _doc(panel)
    document.set_param(GUSTS_TOGGLE, True)
    for spec in NUMBERS:
        binding = panel.bindings[spec.path]
        assert binding.slider is not None
        position = 50 if spec.path == "wind.gust_min_m_s" else 730  # min stays below max
        before, count = document.params, document.undo_stack.count()
        binding.slider.setValue(position)
        spin = _spin(panel, spec.path)
        wanted_ui = spec.minimum + (spec.maximum - spec.minimum) * position / SLIDER_STEPS
        assert spin.value() == pytest.approx(wanted_ui, abs=0.5 * 10.0**-spec.decimals)
        value = get_field(document.params, spec.path)
        assert value == pytest.approx(spin.value() / spec.scale, rel=1e-12)
        assert document.params == set_field(before, spec.path, value)  # that field only
        _one_step(panel, before, spec, count)


@pytest.mark.parametrize(
    ("path", "text", "stored"),
    [
        ("wind.speed_m_s", "7.5", 7.5),
        ("deform.bend_rad", "20", math.radians(20.0)),
        ("deform.channel_flutter.period_s", "1.5", 1.5),
        ("wind.gust_rise_s", "0.75", 0.75),
    ],
)
def test_typing_a_value_is_one_named_undo_step(
    qtbot: QtBot, panel: ParamsPanel, path: str, text: str, stored: float
) -> None:
    document = _doc(panel)
    document.set_param(GUSTS_TOGGLE, True)
    before, count = document.params, document.undo_stack.count()
    spin = _spin(panel, path)
    spin.lineEdit().selectAll()
    qtbot.keyClicks(spin.lineEdit(), text)
    qtbot.keyClick(spin.lineEdit(), Qt.Key.Key_Return)
    assert get_field(document.params, path) == pytest.approx(stored, rel=1e-12)
    _one_step(panel, before, SPECS[path], count)


def test_out_of_range_values_are_clamped_or_refused_without_raising(
    qtbot: QtBot, panel: ParamsPanel
) -> None:
    document = _doc(panel)
    refused: list[str] = []
    panel.rejected.connect(refused.append)
    document.set_param(GUSTS_TOGGLE, True)
    speed = _spin(panel, "wind.speed_m_s")
    speed.setValue(1e308)
    assert document.params.wind.speed_m_s == 60.0  # clamped to the box, which the model holds
    speed.setValue(-5.0)
    assert document.params.wind.speed_m_s == 0.0
    speed.setValue(math.nan)  # Qt clamps NaN into the range; the model stays finite
    assert 0.0 <= document.params.wind.speed_m_s <= 60.0
    before = document.params
    speed.lineEdit().selectAll()
    qtbot.keyClicks(speed.lineEdit(), "nan")  # refused as it is typed
    qtbot.keyClick(speed.lineEdit(), Qt.Key.Key_Return)
    assert document.params == before
    lean = _spin(panel, "wind.lean_rad")
    lean.lineEdit().selectAll()
    qtbot.keyClicks(lean.lineEdit(), "500")  # the box takes no digit that leaves its range
    qtbot.keyClick(lean.lineEdit(), Qt.Key.Key_Return)
    assert 0.0 <= document.params.wind.lean_rad <= math.pi / 2
    before = document.params
    gust_min = _spin(panel, "wind.gust_min_m_s")
    gust_min.setValue(before.wind.gust_max_m_s + 5.0)  # the model refuses min > max
    assert document.params == before
    assert gust_min.value() == pytest.approx(before.wind.gust_min_m_s)
    assert refused and refused[-1].startswith("Gust peak min: gust_min_m_s")
    slider = panel.bindings["wind.gust_min_m_s"].slider
    assert slider is not None
    for position in (SLIDER_STEPS, 900):  # dragged past the max: it snaps back to the model's
        slider.setValue(position)
        assert document.params == before
        span = SPECS["wind.gust_min_m_s"].maximum - SPECS["wind.gust_min_m_s"].minimum
        assert slider.value() == round(gust_min.value() / span * SLIDER_STEPS)
    seed = panel.bindings["wind.gust_seed"].spin
    assert isinstance(seed, SeedSpinBox)
    seed.setValue(2**64)
    assert document.params.wind.gust_seed == SEED_MAXIMUM


def test_a_click_on_a_toggle_is_one_named_undo_step_and_greys_its_fields(
    qtbot: QtBot, panel: ParamsPanel
) -> None:
    document = _doc(panel)
    for toggle, wanted in ((GUSTS_TOGGLE, True), (BLADE_TOGGLE, False)):
        check = panel.toggles[toggle].check
        dependents = [spec for spec in LIVING_FIELDS if spec.enabled_by == toggle]
        assert dependents, toggle

        def greyed(dependents: list[FieldSpec] = dependents) -> set[bool]:
            return {w.isEnabled() for s in dependents for w in field_widgets(panel.form, s)}

        assert check.isChecked() is not wanted
        assert greyed() == {not wanted}
        before, count = document.params, document.undo_stack.count()
        _click(qtbot, panel, check)
        assert get_field(document.params, toggle) is wanted
        assert document.params == set_field(before, toggle, wanted)
        assert check.isChecked() is wanted
        assert greyed() == {wanted}
        _one_step(panel, before, SPECS[toggle], count)
        document.undo_stack.undo()
        assert check.isChecked() is not wanted and greyed() == {not wanted}
        document.undo_stack.redo()
        assert check.isChecked() is wanted and greyed() == {wanted}
    always_on = ("wind.speed_m_s", "wind.azimuth_rad", "wind.response_s", "wind.lean_rad")
    assert all(w.isEnabled() for p in always_on for w in field_widgets(panel.form, SPECS[p]))


def test_gust_controls_are_greyed_while_gusts_are_off(panel: ParamsPanel) -> None:
    document = _doc(panel)
    gust_paths = [spec.path for spec in LIVING_FIELDS if spec.enabled_by == GUSTS_TOGGLE]
    assert set(gust_paths) == {
        f"wind.gust_{name}"
        for name in ("interval_s", "min_m_s", "max_m_s", "rise_s", "fall_s", "seed")
    }
    assert not document.params.wind.gusts

    def enabled() -> set[bool]:
        return {w.isEnabled() for p in gust_paths for w in field_widgets(panel.form, SPECS[p])}

    assert enabled() == {False}
    panel.apply_preset("storm")  # a whole-params change turns them on
    assert enabled() == {True}
    document.undo_stack.undo()
    assert enabled() == {False}


# -- presets -------------------------------------------------------------------------------------
def _check_preset(panel: ParamsPanel, name: str) -> None:
    """`name` applied: its weather's wind and blade amplitudes, the base's W, D and a."""
    weather, base, params = WEATHER_PRESETS[name], MotionParams(), _doc(panel).params
    assert params == BUILTIN_PRESETS[name]
    assert params.wind == weather.wind
    deform = params.deform
    assert (deform.bend_rad, deform.fold_rad, deform.flutter_cm, deform.enabled) == (
        weather.bend_rad,
        weather.fold_rad,
        weather.flutter_cm,
        True,
    )
    for field, _ in (*WIND_FIELDS, ("helix_coupling", 0.0)):
        assert getattr(params, field) == getattr(base, field), (name, field)  # not scaled
    assert _spin(panel, "wind.speed_m_s").value() == pytest.approx(weather.wind.speed_m_s)
    assert panel.toggles[GUSTS_TOGGLE].check.isChecked() is weather.wind.gusts
    shift, tempo = CHANNEL_CHANGES.get(name, PRESET_CHANNEL_CHANGES[name])
    assert params.channel_x.hurst == pytest.approx(base.channel_x.hurst + shift)
    assert params.channel_roll.period_s == pytest.approx(base.channel_roll.period_s / tempo)
    assert _doc(panel).undo_stack.undoText() == f"Apply preset {name}"


def test_each_builtin_preset_is_its_weather_without_scaling_w_and_d(panel: ParamsPanel) -> None:
    combo = panel.combo_preset
    offered = [combo.itemText(i) for i in range(combo.count())]
    assert offered[1 : 1 + len(WEATHER_PRESETS)] == list(WEATHER_PRESETS)
    assert list(BUILTIN_PRESETS) == list(WEATHER_PRESETS)
    assert BUILTIN_PRESETS["breeze"] == MotionParams()  # the reference, exactly
    for name in WEATHER_PRESETS:
        _doc(panel).set_params(MotionParams(helix_coupling=-1.0))  # so every preset changes
        panel.apply_preset(name)
        _check_preset(panel, name)


def test_the_wind_strength_still_scales_only_w_and_d(panel: ParamsPanel) -> None:
    document = _doc(panel)
    panel.apply_preset("storm")
    storm = document.params
    assert storm.max_angle_y_rad == MotionParams().max_angle_y_rad  # not 4x, not 16x
    panel.spin_wind_strength.setValue(50)
    assert document.params.max_angle_y_rad == pytest.approx(storm.max_angle_y_rad / 2)
    assert document.params.max_shift_x_cm == pytest.approx(storm.max_shift_x_cm / 2)
    assert document.params.wind == storm.wind and document.params.deform == storm.deform
    assert "W and D" in panel.spin_wind_strength.toolTip()


def test_a_preset_saved_before_the_living_blade_still_loads(qtbot: QtBot) -> None:
    settings = QSettings()
    settings.setValue("presets/old breeze", OLD_PRESET)
    settings.sync()
    assert "deform" not in json.loads(OLD_PRESET) and "wind" not in json.loads(OLD_PRESET)
    document = LeafDocument()
    widget = ParamsPanel(document)
    qtbot.addWidget(widget)
    combo = widget.combo_preset
    assert "old breeze" in [combo.itemText(i) for i in range(combo.count())]
    widget.apply_preset("storm")
    widget.apply_preset("old breeze")
    assert document.params == MotionParams()
    bend = widget.bindings["deform.bend_rad"].spin
    assert isinstance(bend, QDoubleSpinBox)
    assert bend.value() == pytest.approx(math.degrees(MotionParams().deform.bend_rad), abs=0.05)
    assert not widget.toggles[GUSTS_TOGGLE].check.isChecked()
    assert isinstance(widget.form, QWidget)
