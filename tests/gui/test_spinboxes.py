"""SeedSpinBox and AutoSpinBox: real widgets, real key and wheel events (issue 11)."""

from __future__ import annotations

import math

import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QValidator, QWheelEvent
from PySide6.QtWidgets import QApplication, QDoubleSpinBox, QSpinBox, QWidget
from pytestqt.qtbot import QtBot

from leafstudio.gui.spinboxes import SEED_MAXIMUM, AutoSpinBox, SeedSpinBox
from leafstudio.gui.uifile import CUSTOM_WIDGETS, child, load_ui

pytestmark = pytest.mark.gui

SEED_NAMES = ("spin_channel_x__seed", "spin_channel_y__seed", "spin_channel_roll__seed")
AUTO_NAMES = ("spin_dpi", "spin_px_per_cm", "spin_tolerance")


def _seed_box(qtbot: QtBot) -> tuple[SeedSpinBox, list[object]]:
    box = SeedSpinBox()
    qtbot.addWidget(box)
    box.show()
    qtbot.waitExposed(box)
    emitted: list[object] = []
    box.valueChanged.connect(emitted.append)
    return box, emitted


def _type(qtbot: QtBot, box: QWidget, text: str) -> None:
    """Select the box's text, type `text` over it (key by key), press Enter."""
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClicks(box, text)
    qtbot.keyClick(box, Qt.Key.Key_Return)


def _wheel(box: QWidget, up: bool) -> None:
    delta = QPoint(0, 120 if up else -120)
    centre = QPointF(box.rect().center())
    event = QWheelEvent(
        centre,
        QPointF(box.mapToGlobal(box.rect().center())),
        QPoint(),
        delta,
        Qt.MouseButton.NoButton,
        Qt.KeyboardModifier.NoModifier,
        Qt.ScrollPhase.NoScrollPhase,
        False,
    )
    QApplication.sendEvent(box, event)


# -- SeedSpinBox ---------------------------------------------------------------------------------
def test_seed_range_is_the_models(qtbot: QtBot) -> None:
    box, _ = _seed_box(qtbot)
    assert (box.minimum(), box.maximum()) == (0, 2**63 - 1) == (0, SEED_MAXIMUM)
    assert box.value() == 0
    assert box.text() == "0"


@pytest.mark.parametrize("seed", [2**63 - 1, 2**62 + 12345, 2**31, 2**32 + 1, 1])
def test_huge_seed_set_and_read_back_exactly(qtbot: QtBot, seed: int) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(seed)
    assert box.value() == seed
    assert type(box.value()) is int
    assert box.text() == str(seed)
    assert emitted == [seed]
    assert type(emitted[0]) is int


@pytest.mark.parametrize(
    ("given", "expected"), [(-5, 0), (-(2**80), 0), (2**63, SEED_MAXIMUM), (10**40, SEED_MAXIMUM)]
)
def test_set_value_clamps_any_int(qtbot: QtBot, given: int, expected: int) -> None:
    box, _ = _seed_box(qtbot)
    box.setValue(7)
    box.setValue(given)
    assert box.value() == expected


def test_set_value_emits_only_on_a_real_change(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(0)
    box.setValue(2**40)
    box.setValue(2**40)
    box.setValue(2**70)  # clamped to the maximum: a change
    box.setValue(2**71)  # clamped to the maximum again: no change
    assert emitted == [2**40, SEED_MAXIMUM]


def test_typed_seed_above_two_to_the_31_commits_on_enter(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    seed = 2**62 + 12345
    _type(qtbot, box, str(seed))
    assert box.value() == seed
    assert emitted == [seed]
    assert all(type(v) is int for v in emitted)


def test_typing_emits_nothing_until_enter(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClicks(box, "4321")
    assert box.text() == "4321"
    assert emitted == []
    qtbot.keyClick(box, Qt.Key.Key_Enter)
    assert emitted == [4321]


def test_twenty_five_digits_clamp_to_the_maximum_on_enter(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    clamped: list[str] = []
    box.clamped.connect(clamped.append)
    _type(qtbot, box, "9" * 25)
    assert box.value() == SEED_MAXIMUM
    assert box.text() == str(SEED_MAXIMUM)
    assert emitted == [SEED_MAXIMUM]
    assert len(clamped) == 1
    assert str(SEED_MAXIMUM) in clamped[0]


def test_over_large_seed_clamps_on_focus_out(qtbot: QtBot) -> None:
    other = QSpinBox()
    qtbot.addWidget(other)
    box, emitted = _seed_box(qtbot)
    other.show()
    box.activateWindow()
    box.setFocus()
    qtbot.waitUntil(box.hasFocus)
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClicks(box, "1" + "0" * 30)
    box.clearFocus()  # a focus-out: editingFinished
    assert box.value() == SEED_MAXIMUM
    assert emitted == [SEED_MAXIMUM]


def test_pasted_five_thousand_digits_do_not_raise(qtbot: QtBot) -> None:
    # int() refuses strings over 4300 digits: the box must not call it on them.
    box, _ = _seed_box(qtbot)
    box.lineEdit().setText("7" * 5000)
    assert box.validate("7" * 5000, 5000)[0] == QValidator.State.Intermediate
    assert box.fixup("7" * 5000) == str(SEED_MAXIMUM)
    box.lineEdit().editingFinished.emit()  # no-op for the box, which listens to its own signal
    box.editingFinished.emit()
    assert box.value() == SEED_MAXIMUM


@pytest.mark.parametrize("text", ["inf", "-3", "1e9", "nan", "1e308", "abc", "0x10", "1.5"])
def test_non_digits_are_refused_while_typing(qtbot: QtBot, text: str) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(42)
    emitted.clear()
    _type(qtbot, box, text)
    digits = "".join(c for c in text if c.isascii() and c.isdigit())
    # Only the ASCII digits of `text` got in; a lone sign, letter, point or exponent never.
    expected = int(digits) if digits else 42
    assert box.value() == expected
    assert box.text() == str(expected)
    if text in ("inf", "nan", "abc"):
        assert emitted == []
        assert box.value() == 42


# QTest cannot type non-ASCII keys: the non-ASCII digits (which int() would take) go to validate.
@pytest.mark.parametrize("text", ["inf", "-3", "1e9", "nan", " 12x", "+5", "1 2", "١٢", "²", "1_0"])
def test_validator_refuses_non_digits(qtbot: QtBot, text: str) -> None:
    box, _ = _seed_box(qtbot)
    assert box.validate(text, len(text))[0] == QValidator.State.Invalid


@pytest.mark.parametrize(
    ("text", "state"),
    [
        ("", QValidator.State.Intermediate),
        ("  ", QValidator.State.Intermediate),
        ("12", QValidator.State.Acceptable),
        (" 12 ", QValidator.State.Acceptable),
        ("0009223372036854775807", QValidator.State.Acceptable),
        ("9223372036854775808", QValidator.State.Intermediate),
    ],
)
def test_validator_states(qtbot: QtBot, text: str, state: QValidator.State) -> None:
    box, _ = _seed_box(qtbot)
    assert box.validate(text, 0)[0] == state


def test_blank_text_reverts_on_enter(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(99)
    emitted.clear()
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(box, Qt.Key.Key_Delete)
    assert box.text() == ""
    qtbot.keyClick(box, Qt.Key.Key_Return)
    assert (box.value(), box.text(), emitted) == (99, "99", [])


def test_steps_at_the_top_stay_in_range_and_do_not_emit(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(SEED_MAXIMUM - 1)
    emitted.clear()
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == SEED_MAXIMUM
    assert not box.stepEnabled() & QSpinBox.StepEnabledFlag.StepUpEnabled
    assert box.stepEnabled() & QSpinBox.StepEnabledFlag.StepDownEnabled
    qtbot.keyClick(box, Qt.Key.Key_Up)
    qtbot.keyClick(box, Qt.Key.Key_PageUp)
    _wheel(box, up=True)
    box.stepBy(1000)  # called directly: clamped
    assert box.value() == SEED_MAXIMUM
    assert emitted == [SEED_MAXIMUM]
    qtbot.keyClick(box, Qt.Key.Key_PageDown)
    assert box.value() == SEED_MAXIMUM - 10


def test_steps_at_the_bottom_stay_in_range_and_do_not_emit(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setFocus()
    assert not box.stepEnabled() & QSpinBox.StepEnabledFlag.StepDownEnabled
    qtbot.keyClick(box, Qt.Key.Key_Down)
    qtbot.keyClick(box, Qt.Key.Key_PageDown)
    _wheel(box, up=False)
    box.stepBy(-5)
    assert box.value() == 0
    assert emitted == []
    _wheel(box, up=True)
    qtbot.keyClick(box, Qt.Key.Key_Up)
    qtbot.keyClick(box, Qt.Key.Key_PageUp)
    assert emitted == [1, 2, 12]


def test_single_step_and_arrow_click(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setSingleStep(2**40)
    box.setValue(2**50)
    emitted.clear()
    qtbot.keyClick(box, Qt.Key.Key_Down)
    assert emitted == [2**50 - 2**40]


def test_typed_text_counts_before_a_step(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setFocus()
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClicks(box, "500")
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == 501
    assert emitted == [500, 501]


def test_set_range(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setValue(2**40)
    box.setRange(10, 100)
    assert (box.minimum(), box.maximum(), box.value()) == (10, 100, 100)
    box.setRange(50, 20)  # a maximum below the minimum is the minimum (QSpinBox's rule)
    assert (box.minimum(), box.maximum(), box.value()) == (50, 50, 50)
    assert emitted == [2**40, 100, 50]
    box.setRange(0, SEED_MAXIMUM)
    assert box.value() == 50


def test_read_only_does_not_step(qtbot: QtBot) -> None:
    box, emitted = _seed_box(qtbot)
    box.setReadOnly(True)
    assert box.stepEnabled() == QSpinBox.StepEnabledFlag.StepNone
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert emitted == []


def test_size_hint_fits_nineteen_digits(qtbot: QtBot) -> None:
    box, _ = _seed_box(qtbot)
    needed = box.fontMetrics().horizontalAdvance("9" * 19)
    assert box.sizeHint().width() > needed
    box.setValue(SEED_MAXIMUM)
    box.resize(box.sizeHint())
    assert box.lineEdit().width() >= needed


# -- AutoSpinBox ---------------------------------------------------------------------------------
def _auto_box(
    qtbot: QtBot, *, decimals: int = 2, maximum: float = 2000.0, single_step: float = 1.0
) -> tuple[AutoSpinBox, list[float]]:
    box = AutoSpinBox()
    qtbot.addWidget(box)
    box.setDecimals(decimals)
    box.setMaximum(maximum)
    box.setSingleStep(single_step)
    box.setSuffix(" px/cm")
    box.setSpecialValueText("auto")
    box.setKeyboardTracking(False)
    box.show()
    qtbot.waitExposed(box)
    box.setFocus()
    emitted: list[float] = []
    box.valueChanged.connect(emitted.append)
    return box, emitted


def test_auto_box_starts_at_auto(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    assert box.value() == 0.0
    assert box.text() == "auto"
    assert box.is_auto()


def test_first_up_from_auto_goes_to_the_found_value(qtbot: QtBot) -> None:
    box, emitted = _auto_box(qtbot)
    box.auto_value = lambda: 37.8012
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == pytest.approx(37.8)
    assert box.text() == "37.80 px/cm"
    assert emitted == [pytest.approx(37.8)]
    qtbot.keyClick(box, Qt.Key.Key_Up)  # then ordinary steps
    assert box.value() == pytest.approx(38.8)


def test_first_wheel_up_from_auto_goes_to_the_found_value(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    box.auto_value = lambda: 37.8
    _wheel(box, up=True)
    assert box.value() == pytest.approx(37.8)


def test_first_arrow_click_from_auto_goes_to_the_found_value(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    box.auto_value = lambda: 37.8
    box.resize(box.sizeHint())
    # The up arrow: the upper half of the button strip at the right edge.
    up_arrow = QPoint(box.width() - 4, box.height() // 4)
    qtbot.mouseClick(box, Qt.MouseButton.LeftButton, pos=up_arrow)
    assert box.value() == pytest.approx(37.8)


def test_found_value_is_rounded_and_clamped(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot, decimals=0, maximum=4800.0)
    box.auto_value = lambda: 299.6
    box.stepBy(1)
    assert box.value() == 300.0
    box.setValue(0.0)
    box.auto_value = lambda: 1e9
    box.stepBy(1)
    assert box.value() == 4800.0


@pytest.mark.parametrize("found", [None, math.nan, math.inf, 0.0, -4.0, 0.001])
def test_no_usable_found_value_steps_as_usual(qtbot: QtBot, found: float | None) -> None:
    box, _ = _auto_box(qtbot, maximum=10.0, single_step=0.1)
    box.auto_value = lambda: found
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == pytest.approx(0.1)


def test_without_auto_value_steps_as_usual(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    assert box.auto_value is None
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == pytest.approx(1.0)


def test_down_from_auto_stays_auto(qtbot: QtBot) -> None:
    box, emitted = _auto_box(qtbot)
    box.auto_value = lambda: 37.8
    qtbot.keyClick(box, Qt.Key.Key_Down)
    qtbot.keyClick(box, Qt.Key.Key_PageDown)
    _wheel(box, up=False)
    box.stepBy(-3)
    assert box.value() == 0.0
    assert box.text() == "auto"
    assert emitted == []


def test_step_up_from_a_set_value_ignores_the_found_value(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    box.auto_value = lambda: 37.8
    box.setValue(5.0)
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == pytest.approx(6.0)


def test_typed_then_stepped_uses_the_typed_value(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    box.auto_value = lambda: 37.8
    qtbot.keyClick(box, Qt.Key.Key_A, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClicks(box, "12")
    qtbot.keyClick(box, Qt.Key.Key_Up)
    assert box.value() == pytest.approx(13.0)


def test_auto_value_is_asked_at_each_step_from_auto(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    found = iter([10.0, 20.0])
    box.auto_value = lambda: next(found)
    box.stepBy(1)
    assert box.value() == 10.0
    box.setValue(0.0)
    box.stepBy(1)
    assert box.value() == 20.0


@pytest.mark.parametrize("text", ["inf", "nan", "1e308", "-inf", "1e999", "99999999"])
def test_typed_extremes_give_a_finite_value_in_range(qtbot: QtBot, text: str) -> None:
    box, emitted = _auto_box(qtbot)
    _type(qtbot, box, text)
    for value in [box.value(), *emitted]:
        assert math.isfinite(value)
        assert box.minimum() <= value <= box.maximum()


@pytest.mark.parametrize(
    ("given", "expected"), [(math.inf, 2000.0), (-math.inf, 0.0), (1e308, 2000.0), (-1e308, 0.0)]
)
def test_set_value_clamps_infinities(qtbot: QtBot, given: float, expected: float) -> None:
    box, _ = _auto_box(qtbot)
    box.setValue(given)
    assert box.value() == expected


def test_set_value_ignores_nan(qtbot: QtBot) -> None:
    box, emitted = _auto_box(qtbot)
    box.setValue(12.5)
    box.setValue(math.nan)
    assert box.value() == 12.5
    assert emitted == [12.5]


def test_value_from_text_is_finite(qtbot: QtBot) -> None:
    box, _ = _auto_box(qtbot)
    for text in ("inf", "nan", "-inf", "1e308", ""):
        value = box.valueFromText(text)
        assert math.isfinite(value)
        assert 0.0 <= value <= 2000.0


# -- the Designer files ----------------------------------------------------------------------
def test_custom_widgets_are_registered() -> None:
    assert SeedSpinBox in CUSTOM_WIDGETS
    assert AutoSpinBox in CUSTOM_WIDGETS


def test_params_panel_seeds_are_seed_spin_boxes(qtbot: QtBot) -> None:
    form = load_ui("params_panel.ui")
    qtbot.addWidget(form)
    for name in SEED_NAMES:
        box = child(form, SeedSpinBox, name)
        assert type(box) is SeedSpinBox, name
        assert form.findChild(QSpinBox, name) is None
        # The .ui's QSpinBox-style minimum/maximum cannot hold 2**63 - 1: the box keeps its own.
        assert (box.minimum(), box.maximum()) == (0, 2**63 - 1)
        assert not box.keyboardTracking()
        assert box.toolTip().startswith("Random seed of N")
        box.setValue(2**62 + 12345)
        assert box.value() == 2**62 + 12345


def test_scan_panel_auto_boxes_keep_their_properties(qtbot: QtBot) -> None:
    form = load_ui("scan_panel.ui")
    qtbot.addWidget(form)
    boxes = {name: child(form, AutoSpinBox, name) for name in AUTO_NAMES}
    for name, box in boxes.items():
        assert type(box) is AutoSpinBox, name
        assert isinstance(box, QDoubleSpinBox)
        assert box.specialValueText() == "auto"
        assert box.minimum() == 0.0
        assert box.text() == "auto"
        assert box.auto_value is None
    scale = boxes["spin_px_per_cm"]
    assert (scale.suffix(), scale.maximum(), scale.decimals()) == (" px/cm", 2000.0, 2)
    dpi = boxes["spin_dpi"]
    assert (dpi.suffix(), dpi.maximum(), dpi.decimals()) == (" dpi", 4800.0, 0)
    tolerance = boxes["spin_tolerance"]
    assert (tolerance.suffix(), tolerance.maximum(), tolerance.singleStep()) == (" mm", 10.0, 0.1)
    scale.auto_value = lambda: 37.8
    scale.stepBy(1)
    assert scale.text() == "37.80 px/cm"
