"""Spin boxes no typed, pasted or stepped value can make raise: 64-bit seeds and "auto" scales.

* :class:`SeedSpinBox` edits a noise seed over the whole range the model accepts,
  ``0 <= seed < 2**63``; a ``QSpinBox`` holds a C ``int`` (32 bits) and overflows.
* :class:`AutoSpinBox` is a ``QDoubleSpinBox`` whose minimum, shown as its
  ``specialValueText`` ("auto"), means "let the digitizer decide"; its first step up
  from "auto" goes to the value the digitizer found rather than to
  ``minimum + singleStep``.

Both are used by the Designer files (promoted widgets, header
``leafstudio.gui.spinboxes``) and registered with ``QUiLoader`` by
:mod:`leafstudio.gui.uifile`.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable
from typing import SupportsIndex

from PySide6.QtCore import QPoint, QSize, Qt, Signal
from PySide6.QtGui import QValidator
from PySide6.QtWidgets import (
    QAbstractSpinBox,
    QDoubleSpinBox,
    QStyle,
    QStyleOptionSpinBox,
    QToolTip,
    QWidget,
)

__all__ = [
    "SEED_MAXIMUM",
    "SEED_MINIMUM",
    "AutoSpinBox",
    "SeedSpinBox",
]

#: Smallest seed the noise channels accept.
SEED_MINIMUM = 0
#: Largest seed the noise channels accept (``seed < 2**63``).
SEED_MAXIMUM = 2**63 - 1

_StepFlag = QAbstractSpinBox.StepEnabledFlag


class SeedSpinBox(QAbstractSpinBox):
    """An integer spin box over Python ints, by default the seed range ``[0, 2**63 - 1]``.

    Typing accepts ASCII digits only (surrounding blanks allowed); signs, letters,
    exponents, ``inf`` and ``nan`` are refused as they are typed. The typed text is
    committed on Enter and on focus-out (``editingFinished``), a number outside the range
    being clamped into it (with a tooltip saying so and :attr:`clamped` emitted); arrow
    buttons, Up/Down, PageUp/PageDown and the wheel step by :meth:`singleStep`, clamped
    to the range. Unlike ``QSpinBox`` there is no keyboard tracking: nothing is emitted
    while digits are being typed.

    Parameters
    ----------
    parent : QWidget or None
        The parent widget.

    Attributes
    ----------
    valueChanged : Signal(object)
        The new value, a Python ``int``, emitted only when the value really changes
        (``Signal(int)`` would overflow past ``2**31 - 1``).
    clamped : Signal(str)
        A short message, emitted when typed text outside the range was clamped.
    """

    valueChanged = Signal(object)  # noqa: N815 (the name QSpinBox uses)
    clamped = Signal(str)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self._minimum = SEED_MINIMUM
        self._maximum = SEED_MAXIMUM
        self._single_step = 1
        self._value = SEED_MINIMUM
        self.setInputMethodHints(Qt.InputMethodHint.ImhDigitsOnly)
        self.lineEdit().setText(self.textFromValue(self._value))
        self.editingFinished.connect(self._commit_text)

    # -- value and range ---------------------------------------------------------------------
    def value(self) -> int:
        """The current value (the last committed one; typed text counts once committed)."""
        return self._value

    def setValue(self, value: SupportsIndex) -> None:
        """Show `value`, clamped into ``[minimum(), maximum()]``; never raises for an int.

        Emits :attr:`valueChanged` when the clamped value differs from the current one.

        Parameters
        ----------
        value : int
            Any integer (``bool`` and numpy integers included), however large or negative.
        """
        new = self._bounded(operator.index(value))
        self.lineEdit().setText(self.textFromValue(new))
        if new != self._value:
            self._value = new
            self.valueChanged.emit(new)

    def minimum(self) -> int:
        """The smallest value."""
        return self._minimum

    def maximum(self) -> int:
        """The largest value."""
        return self._maximum

    def setMinimum(self, minimum: SupportsIndex) -> None:
        """Set the smallest value (the maximum is raised to it when below)."""
        lo = operator.index(minimum)
        self.setRange(lo, max(lo, self._maximum))

    def setMaximum(self, maximum: SupportsIndex) -> None:
        """Set the largest value (the minimum is lowered to it when above)."""
        hi = operator.index(maximum)
        self.setRange(min(hi, self._minimum), hi)

    def setRange(self, minimum: SupportsIndex, maximum: SupportsIndex) -> None:
        """Set the range, as ``QSpinBox.setRange`` does.

        A `maximum` below `minimum` is taken as `minimum`; the value is clamped into the
        new range (emitting :attr:`valueChanged` if that changes it).

        Parameters
        ----------
        minimum, maximum : int
            The bounds, any integers.
        """
        lo = operator.index(minimum)
        hi = max(lo, operator.index(maximum))
        self._minimum, self._maximum = lo, hi
        self.updateGeometry()  # the size hint follows the widest bound
        self.setValue(self._value)

    def singleStep(self) -> int:
        """The step of one arrow click or key press."""
        return self._single_step

    def setSingleStep(self, step: SupportsIndex) -> None:
        """Set the step of one arrow click or key press (negative steps are ignored)."""
        step = operator.index(step)
        if step >= 0:
            self._single_step = step

    # -- text --------------------------------------------------------------------------------
    def textFromValue(self, value: int) -> str:
        """The text shown for `value` (plain decimal digits, no group separators)."""
        return str(value)

    def _parse(self, text: str) -> tuple[int, bool] | None:
        """`text` as a value in range and whether it had to be clamped; None if no number.

        Never calls ``int`` on more digits than the bounds have: Python refuses to convert
        strings of over 4300 digits, and a paste can be any length.
        """
        digits = text.strip()
        if not digits or not (digits.isascii() and digits.isdigit()):
            return None
        significant = digits.lstrip("0") or "0"
        width = max(len(str(abs(self._minimum))), len(str(abs(self._maximum))))
        if len(significant) > width:
            return self._maximum, True
        number = int(significant)
        bounded = self._bounded(number)
        return bounded, bounded != number

    def validate(self, text: str, pos: int) -> tuple[QValidator.State, str, int]:
        """Refuse anything but digits while typing; a number out of range is intermediate.

        Parameters
        ----------
        text : str
            The text as it would be after the keystroke or paste.
        pos : int
            The cursor position.

        Returns
        -------
        tuple of (QValidator.State, str, int)
            ``Invalid`` (the edit is refused) unless `text` is blank or digits with
            optional surrounding blanks; ``Intermediate`` for blank text or a number
            outside the range (clamped by :meth:`fixup` on commit); else ``Acceptable``.
        """
        parsed = self._parse(text)
        if parsed is None:
            state = QValidator.State.Intermediate if not text.strip() else QValidator.State.Invalid
        else:
            state = QValidator.State.Intermediate if parsed[1] else QValidator.State.Acceptable
        return state, text, pos

    def fixup(self, text: str) -> str:
        """The committed form of `text`: clamped into range, else the current value's text.

        Parameters
        ----------
        text : str
            Text the validator found not acceptable.

        Returns
        -------
        str
            The digits of the clamped number, or of :meth:`value` when `text` has none.
        """
        parsed = self._parse(text)
        return self.textFromValue(self._value if parsed is None else parsed[0])

    def _commit_text(self) -> None:
        """Take the typed text as the value (Enter, focus-out, or before a step)."""
        text = self.lineEdit().text()
        parsed = self._parse(text)
        if parsed is None:  # blank: show the value again
            self.lineEdit().setText(self.textFromValue(self._value))
            return
        value, was_clamped = parsed
        self.setValue(value)
        if was_clamped:
            shown = text.strip()
            if len(shown) > 24:
                shown = f"{shown[:10]}…{shown[-6:]} ({len(shown)} digits)"
            message = f"{shown} is out of range [{self._minimum}, {self._maximum}]: set to {value}"
            if self.isVisible():
                QToolTip.showText(self.mapToGlobal(QPoint(0, self.height())), message, self)
            self.clamped.emit(message)

    # -- stepping ----------------------------------------------------------------------------
    def stepBy(self, steps: int) -> None:
        """Commit any typed text, then move by `steps` single steps, clamped to the range.

        Parameters
        ----------
        steps : int
            Number of steps (negative: down); ``wrapping()`` wraps around the range.
        """
        if self.lineEdit().text() != self.textFromValue(self._value):
            self._commit_text()
        target = self._value + steps * self._single_step
        if self.wrapping() and not self._minimum <= target <= self._maximum:
            span = self._maximum - self._minimum + 1
            target = self._minimum + (target - self._minimum) % span
        self.setValue(target)
        if self.style().styleHint(QStyle.StyleHint.SH_SpinBox_SelectOnStep, None, self):
            self.selectAll()

    def stepEnabled(self) -> QAbstractSpinBox.StepEnabledFlag:
        """Which of up and down can step: neither when read-only, none past the ends."""
        if self.isReadOnly():
            return _StepFlag.StepNone
        if self.wrapping():
            return _StepFlag.StepUpEnabled | _StepFlag.StepDownEnabled
        parsed = self._parse(self.lineEdit().text())
        current = self._value if parsed is None else parsed[0]
        flags = _StepFlag.StepNone
        if current < self._maximum:
            flags |= _StepFlag.StepUpEnabled
        if current > self._minimum:
            flags |= _StepFlag.StepDownEnabled
        return flags

    # -- size --------------------------------------------------------------------------------
    def sizeHint(self) -> QSize:
        """Wide enough for the widest bound (19 digits for the seed range) and the arrows."""
        self.ensurePolished()
        metrics = self.fontMetrics()
        widest = max(
            (self.textFromValue(self._minimum), self.textFromValue(self._maximum)),
            key=metrics.horizontalAdvance,
        )
        width = metrics.horizontalAdvance(widest + " ") + 2  # 2: the line edit's cursor
        height = self.lineEdit().sizeHint().height()
        option = QStyleOptionSpinBox()
        self.initStyleOption(option)
        return self.style().sizeFromContents(
            QStyle.ContentsType.CT_SpinBox, option, QSize(width, height), self
        )

    def _bounded(self, value: int) -> int:
        return min(self._maximum, max(self._minimum, value))


class AutoSpinBox(QDoubleSpinBox):
    """A ``QDoubleSpinBox`` whose minimum, shown as ``specialValueText``, means "auto".

    The first step up from "auto" (arrow click, Up key, PageUp, wheel) goes to
    :attr:`auto_value` (what the digitizer found), rounded to :meth:`decimals` and
    clamped into range, instead of ``minimum + singleStep``; when there is no
    :attr:`auto_value`, or it gives ``None``, a non-finite number or nothing above the
    minimum, the box steps as usual. A step down from "auto" stays "auto". Non-finite
    values never get in: ``setValue(nan)`` is ignored and ``±inf`` are clamped; typed
    text is validated by ``QDoubleSpinBox`` (which refuses "inf" and "1e308").

    Parameters
    ----------
    parent : QWidget or None
        The parent widget.

    Attributes
    ----------
    auto_value : callable returning float or None, or None
        Asked at each step up from "auto" for the value "auto" stands for now, e.g. the
        scale the digitizer found; ``None`` (the default) for plain stepping.
    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.auto_value: Callable[[], float | None] | None = None

    def is_auto(self) -> bool:
        """Whether the box shows its special value ("auto"): at the minimum, with a text."""
        return bool(self.specialValueText()) and self.value() <= self.minimum()

    def setValue(self, value: float) -> None:
        """Set `value` clamped into range (``QDoubleSpinBox`` rules); a NaN is ignored.

        Parameters
        ----------
        value : float
            The new value; ``±inf`` is clamped to the range.
        """
        value = float(value)
        if math.isnan(value):
            return
        super().setValue(value)

    def valueFromText(self, text: str) -> float:
        """``QDoubleSpinBox``'s reading of `text`, never a non-finite or out-of-range number."""
        value = super().valueFromText(text)
        if math.isnan(value):
            return self.value()
        return min(self.maximum(), max(self.minimum(), value))

    def stepBy(self, steps: int) -> None:
        """Step; the first step up from "auto" goes to :attr:`auto_value` when there is one.

        Parameters
        ----------
        steps : int
            Number of single steps (negative: down).
        """
        if steps > 0:
            self.interpretText()  # text typed but not committed counts, as in QDoubleSpinBox
            target = self._auto_target() if self.is_auto() else None
            if target is not None:
                self.setValue(target)
                if self.style().styleHint(QStyle.StyleHint.SH_SpinBox_SelectOnStep, None, self):
                    self.selectAll()
                return
        super().stepBy(steps)

    def _auto_target(self) -> float | None:
        """:attr:`auto_value`, rounded and clamped, if it is a usable value above "auto"."""
        if self.auto_value is None:
            return None
        found = self.auto_value()
        if found is None or not math.isfinite(found):
            return None
        target = min(self.maximum(), max(self.minimum(), round(float(found), self.decimals())))
        return target if target > self.minimum() else None
