"""Thousands of random edits through the real widgets: nothing raises, nothing leaks (issue 11).

A user drags sliders, types whatever comes to mind into the spin boxes (``inf``, ``nan``,
``1e308``, 24 nines, a 5000-digit paste), picks every generator, applies presets, turns the
wind strength, undoes and redoes, and now and then reopens the sample, while the animation
keeps playing. The test replays a fixed random script of such edits and checks, after each
one, that the document's parameters are finite and inside the model's limits and that the
panel shows them; at checkpoints, that the views caught up with the document; at the end,
that no exception reached Qt's event loop and that resident memory stayed within
:data:`MEMORY_BUDGET_MB` of where it was after a warm-up.

Run it with ``-s`` to see the figures (baseline and final VmRSS, edits per second).
"""

from __future__ import annotations

import gc
import math
import random
import sys
import time
import traceback
import warnings as warnings_module
from collections import Counter
from collections.abc import Callable
from types import TracebackType
from typing import Any

import pytest
from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QDoubleSpinBox, QWidget
from pytestqt.qtbot import QtBot

from leafstudio.gui.binding import FieldBinding
from leafstudio.gui.document import get_field
from leafstudio.gui.fields import FIELDS, METHOD_CHOICES, SLIDER_STEPS
from leafstudio.gui.main_window import MainWindow
from leafstudio.gui.presets import BUILTIN_PRESETS
from leafstudio.gui.spinboxes import SeedSpinBox
from leafstudio.motion import MotionParams
from leafstudio.motion.params import MAX_ANGLE_RAD, MAX_HELIX_COUPLING, MAX_SHIFT_CM
from leafstudio.noise import NoiseChannel
from leafstudio.noise.channel import MAX_PERIOD_S, METHODS, SEGMENT_STORE
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.gui

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"

#: The script's random seed (the same edits on every run).
SEED = 20261217
#: Edits in all, and how many of them come before the memory baseline is read.
EDITS = 5000
WARMUP_EDITS = 200
#: Resident memory may grow by at most this much between the baseline and the end (issue 11).
MEMORY_BUDGET_MB = 300.0
#: Reopen the sample (answering "Discard" to the unsaved-changes question) every this many edits.
RELOAD_EVERY = 500
#: Let the event loop run (timers, the 3D view, the plots, finished noise jobs) this often.
PUMP_EVERY = 4
#: Let it run for a few frames' time this often.
WAIT_EVERY = 50
WAIT_MS = 20
#: Wait for the views to show the document's parameters (``LiveMotion.settle``) this often.
SETTLE_EVERY = 250

NAN, INF = math.nan, math.inf
#: Extreme values handed to ``QDoubleSpinBox.setValue`` (plus each box's range, overshot).
HOSTILE_FLOATS = (
    NAN,
    INF,
    -INF,
    1e308,
    -1e308,
    0.0,
    -0.0,
    -1.0,
    -5.0,
    -1e-300,
    1e-300,
    5e-324,
    1e-12,
    0.005,
)
#: Texts typed into a spin box's line edit (then Enter).
HOSTILE_TEXTS = (
    "inf",
    "-inf",
    "nan",
    "NaN",
    "1e308",
    "-1e308",
    "-5",
    "0",
    "-0",
    "999999999999999999999999",
    "abc",
    "",
    " ",
    "1,5",
    "0x10",
    "1e-400",
    "12.345.6",
    "--1",
    "+3",
)
#: Texts pasted (Ctrl+V) into a spin box: non-ASCII (QTest cannot type it), or very long.
PASTED_TEXTS = (
    "\u221e",  # the infinity sign
    "\u22125",  # a minus sign, then 5
    "\uff11\uff12",  # full-width 12
    "1e308",
    "9" * 5000,
    "0." + "0" * 400 + "1",
    "nan",
    "\t7\n",
)
#: Seeds given to the seed boxes' setValue: 64-bit and beyond, negative.
HUGE_SEEDS = (2**63 - 1, 2**62 + 7, 2**63, 2**64, 10**30, -1, -(2**63), 0, 1, 999_999)
#: Seeds typed (digits only get in; the rest is refused as it is typed).
SEED_TEXTS = (
    str(2**63 - 1),
    str(2**62 + 7),
    "1" + "0" * 30,
    "-5",
    "abc",
    "1e308",
    "inf",
    "00000000000000000000000000042",
    "",
    "18446744073709551616",
)
#: Values handed straight to ``LeafDocument.set_param`` (one more kind of edit).
DIRECT_VALUES: tuple[object, ...] = (
    NAN,
    INF,
    -INF,
    1e308,
    -1e308,
    1e-300,  # a period this short would need 1e302 segments a minute (refused)
    0.005,  # ... and one of 5 ms more than the segment store holds (refused)
    0,
    -1,
    0.5,
    1.0,
    2**63 - 1,
    2**63,
    10**30,
    True,
    None,
    "0.3",
    "rmd",
    "exact",
    "spectral",
    "bogus",
)


# -- what must hold after every edit -----------------------------------------------------------
def params_problems(params: MotionParams) -> list[str]:
    """Every way `params` breaks the model's limits (an empty list when it keeps them)."""
    problems: list[str] = []
    if not isinstance(params, MotionParams):
        return [f"params is {params!r}, not MotionParams"]

    def number(name: str, value: object, low: float, high: float) -> None:
        if isinstance(value, bool) or not isinstance(value, float | int):
            problems.append(f"{name} = {value!r} is not a number")
        elif not math.isfinite(value) or not low <= value <= high:
            problems.append(f"{name} = {value!r} is outside [{low}, {high}]")

    for name in ("max_angle_x_rad", "max_angle_y_rad", "max_roll_rad"):
        number(name, getattr(params, name), 0.0, MAX_ANGLE_RAD)
    for name in ("max_shift_x_cm", "max_shift_y_cm"):
        number(name, getattr(params, name), 0.0, MAX_SHIFT_CM)
    number("helix_coupling", params.helix_coupling, -MAX_HELIX_COUPLING, MAX_HELIX_COUPLING)
    for name in ("channel_x", "channel_y", "channel_roll"):
        channel = getattr(params, name)
        if not isinstance(channel, NoiseChannel):
            problems.append(f"{name} = {channel!r} is not a NoiseChannel")
            continue
        hurst = channel.hurst
        if not (isinstance(hurst, float) and math.isfinite(hurst) and 0.0 < hurst < 1.0):
            problems.append(f"{name}.hurst = {hurst!r} is not in (0, 1)")
        period = channel.period_s
        if not (isinstance(period, float) and math.isfinite(period)):
            problems.append(f"{name}.period_s = {period!r} is not finite")
        elif not 0.0 < period <= MAX_PERIOD_S:
            problems.append(f"{name}.period_s = {period!r} is not in (0, {MAX_PERIOD_S}]")
        phase = channel.phase_s
        if not (isinstance(phase, float) and math.isfinite(phase) and phase >= 0.0):
            problems.append(f"{name}.phase_s = {phase!r} is not finite and >= 0")
        seed = channel.seed
        if type(seed) is not int or not 0 <= seed < 2**63:
            problems.append(f"{name}.seed = {seed!r} is not an int in [0, 2**63)")
        if channel.method not in METHODS:
            problems.append(f"{name}.method = {channel.method!r} is not one of {METHODS}")
    return problems


def display_problems(window: MainWindow) -> list[str]:
    """Every control of the panel that does not show the document's value."""
    problems: list[str] = []
    params = window.document.params
    for path, binding in window.params_panel.bindings.items():
        value = get_field(params, path)
        spec = binding.spec
        if binding.combo is not None:
            if binding.combo.currentText() != value:
                shown = binding.combo.currentText()
                problems.append(f"{path}: combo shows {shown!r}, the model has {value!r}")
            continue
        spin = binding.spin
        if isinstance(spin, SeedSpinBox):
            shown = min(spin.maximum(), max(spin.minimum(), value))
            if spin.value() != shown or spin.text() != str(shown):
                problems.append(f"{path}: seed box shows {spin.text()!r}, the model has {value}")
            continue
        assert isinstance(spin, QDoubleSpinBox)
        expected = min(spin.maximum(), max(spin.minimum(), value * spec.scale))
        tolerance = 0.5 * 10.0 ** -spin.decimals() + 1e-9
        if not abs(spin.value() - expected) <= tolerance:
            problems.append(
                f"{path}: spin box shows {spin.value()!r}, the model has {value!r} "
                f"(x {spec.scale:g} = {value * spec.scale!r})"
            )
        if binding.slider is not None:
            span = spec.maximum - spec.minimum
            fraction = min(1.0, max(0.0, (spin.value() - spec.minimum) / span))
            # A slider position stands for a band of spin values one rounding step wide.
            slack = SLIDER_STEPS * tolerance / span + 1.0
            if abs(binding.slider.value() - fraction * SLIDER_STEPS) > slack:
                problems.append(
                    f"{path}: slider at {binding.slider.value()}, the spin box at "
                    f"{spin.value()!r} (position {fraction * SLIDER_STEPS:.1f})"
                )
    return problems


def beyond_panel(window: MainWindow) -> list[str]:
    """Fields whose model value lies outside what their spin box can show (it shows it clamped)."""
    out: list[str] = []
    for path, binding in window.params_panel.bindings.items():
        spin = binding.spin
        if spin is not None:
            value = get_field(window.document.params, path)
            if isinstance(value, float):
                value *= binding.spec.scale  # seeds stay ints: a float would round past 2**63
            if not spin.minimum() <= value <= spin.maximum():
                out.append(path)
    return out


def resident_mb() -> float:
    """This process's resident set size (VmRSS), MB, after a full garbage collection."""
    gc.collect()
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise OSError("no VmRSS in /proc/self/status")


class ExceptionNet:
    """A second net beside pytest-qt's: records every exception that reaches sys.excepthook."""

    def __init__(self) -> None:
        self.caught: list[str] = []
        self._previous = sys.excepthook

    def __enter__(self) -> ExceptionNet:
        self._previous = sys.excepthook
        sys.excepthook = self._hook
        return self

    def __exit__(self, *_exc: object) -> None:
        sys.excepthook = self._previous

    def _hook(
        self, kind: type[BaseException], error: BaseException, tb: TracebackType | None
    ) -> None:
        self.caught.append("".join(traceback.format_exception(kind, error, tb)))
        self._previous(kind, error, tb)  # pytest-qt's hook: it fails the test too


# -- the edits -----------------------------------------------------------------------------------
class Script:
    """The random edits, each done as a user does it (widgets, keys, actions, menus)."""

    def __init__(self, qtbot: QtBot, window: MainWindow, rng: random.Random) -> None:
        self.qtbot = qtbot
        self.window = window
        self.rng = rng
        self.bindings: list[FieldBinding] = list(window.params_panel.bindings.values())
        self.sliders = [b for b in self.bindings if b.slider is not None]
        self.spins = [b for b in self.bindings if isinstance(b.spin, QDoubleSpinBox)]
        self.seeds = [b for b in self.bindings if isinstance(b.spin, SeedSpinBox)]
        self.combos = [b for b in self.bindings if b.combo is not None]
        self.refused: list[str] = []  # what the panel reported as rejected
        window.params_panel.rejected.connect(self.refused.append)
        self.kinds: Counter[str] = Counter()
        self.edits: list[tuple[str, Callable[[], None], float]] = [
            ("slider", self.slider, 22),
            ("spin value", self.spin_value, 14),
            ("spin hostile", self.spin_hostile, 8),
            ("spin typed", self.spin_typed, 8),
            ("seed value", self.seed_value, 6),
            ("seed typed", self.seed_typed, 4),
            ("paste", self.paste, 1),
            ("method", self.method, 6),
            ("preset", self.preset, 3),
            ("wind strength", self.wind_strength, 4),
            ("undo", self.undo, 10),
            ("redo", self.redo, 6),
            ("undo burst", self.undo_burst, 1),
            ("undo key", self.undo_key, 1.5),
            ("set_param", self.set_param, 5),
        ]
        self._weights = [weight for _name, _edit, weight in self.edits]

    def step(self) -> str:
        name, edit, _weight = self.rng.choices(self.edits, self._weights)[0]
        edit()
        self.kinds[name] += 1
        return name

    # -- sliders and spin boxes --------------------------------------------------------------
    def slider(self) -> None:
        binding = self.rng.choice(self.sliders)
        position = self.rng.choice(
            [0, SLIDER_STEPS, -7, SLIDER_STEPS + 7, *[self.rng.randint(0, SLIDER_STEPS)] * 6]
        )
        assert binding.slider is not None
        binding.slider.setValue(position)

    def spin_value(self) -> None:
        binding = self.rng.choice(self.spins)
        spin = binding.spin
        assert isinstance(spin, QDoubleSpinBox)
        spin.setValue(self.rng.uniform(spin.minimum(), spin.maximum()))

    def spin_hostile(self) -> None:
        binding = self.rng.choice(self.spins)
        spin = binding.spin
        assert isinstance(spin, QDoubleSpinBox)
        value = self.rng.choice(
            [*HOSTILE_FLOATS, spin.maximum() * 10, spin.minimum() - 1, spin.maximum() + 1e-9]
        )
        spin.setValue(value)

    def _type(self, spin: QDoubleSpinBox | SeedSpinBox, text: str) -> None:
        line = spin.lineEdit()
        line.selectAll()
        if text:
            self.qtbot.keyClicks(line, text)
        self.qtbot.keyClick(line, Qt.Key.Key_Return)

    def spin_typed(self) -> None:
        binding = self.rng.choice(self.spins)
        spin = binding.spin
        assert isinstance(spin, QDoubleSpinBox)
        if self.rng.random() < 0.5:
            text = self.rng.choice(HOSTILE_TEXTS)
        else:
            value = self.rng.uniform(spin.minimum() - 1, spin.maximum() + 1)
            text = f"{value:.{self.rng.randint(0, 4)}f}"
        self._type(spin, text)

    def seed_value(self) -> None:
        spin = self.rng.choice(self.seeds).spin
        assert isinstance(spin, SeedSpinBox)
        if self.rng.random() < 0.5:
            spin.setValue(self.rng.choice(HUGE_SEEDS))
        else:
            spin.setValue(self.rng.randint(0, spin.maximum()))

    def seed_typed(self) -> None:
        spin = self.rng.choice(self.seeds).spin
        assert isinstance(spin, SeedSpinBox)
        if self.rng.random() < 0.7:
            text = self.rng.choice(SEED_TEXTS)
        else:
            text = str(self.rng.randint(0, 10**7))
        self._type(spin, text)

    def paste(self) -> None:
        """Paste a text (5000 digits: past Python's int() limit for strings) and press Enter."""
        spin = self.rng.choice(self.seeds + self.spins).spin
        assert spin is not None
        QApplication.clipboard().setText(self.rng.choice(PASTED_TEXTS))
        line = spin.lineEdit()
        line.selectAll()
        self.qtbot.keyClick(line, Qt.Key.Key_V, Qt.KeyboardModifier.ControlModifier)
        self.qtbot.keyClick(line, Qt.Key.Key_Return)

    def method(self) -> None:
        combo = self.rng.choice(self.combos).combo
        assert combo is not None
        if self.rng.random() < 0.8:
            combo.setCurrentText(self.rng.choice(METHOD_CHOICES))
        else:
            combo.setCurrentIndex(self.rng.choice([-1, 0, 1, 2, combo.count(), 99]))

    # -- panel-wide edits ---------------------------------------------------------------------
    def preset(self) -> None:
        self.window.params_panel.apply_preset(self.rng.choice(list(BUILTIN_PRESETS)))

    def wind_strength(self) -> None:
        panel = self.window.params_panel
        percent = self.rng.choice([10, 300, 100, -50, 0, 1000, *[self.rng.randint(10, 300)] * 4])
        if self.rng.random() < 0.5:
            panel.spin_wind_strength.setValue(percent)
        else:
            panel.slider_wind_strength.setValue(percent)

    # -- undo and redo ------------------------------------------------------------------------
    def undo(self) -> None:
        stack = self.window.document.undo_stack
        if self.rng.random() < 0.5:
            stack.undo()
        else:
            self.window.action_undo.trigger()

    def redo(self) -> None:
        stack = self.window.document.undo_stack
        if self.rng.random() < 0.5:
            stack.redo()
        else:
            self.window.action_redo.trigger()

    def undo_burst(self) -> None:
        stack = self.window.document.undo_stack
        for _ in range(self.rng.randint(2, 40)):
            stack.undo()
        for _ in range(self.rng.randint(0, 40)):
            self.window.action_redo.trigger()

    def undo_key(self) -> None:
        """Ctrl+Z (or Ctrl+Shift+Z) on the 3D view or in a focused spin box, as typed."""
        stack = self.window.document.undo_stack
        redo = self.rng.random() < 0.4
        target: QWidget = self.window.view3d
        if self.rng.random() < 0.5:
            spin = self.rng.choice(self.spins).spin
            assert spin is not None
            spin.setFocus()
            target = spin.lineEdit()
        modifiers = Qt.KeyboardModifier.ControlModifier
        if redo:
            modifiers |= Qt.KeyboardModifier.ShiftModifier
        could, index = (stack.canRedo() if redo else stack.canUndo()), stack.index()
        self.qtbot.keyClick(target, Qt.Key.Key_Z, modifiers)
        if could:
            assert stack.index() == index + (1 if redo else -1), (
                f"{'Ctrl+Shift+Z' if redo else 'Ctrl+Z'} on {target.objectName() or target} "
                "did not reach the document's undo stack"
            )

    # -- straight to the document ---------------------------------------------------------------
    def set_param(self) -> None:
        document = self.window.document
        spec = self.rng.choice(FIELDS)
        before = document.params
        value = self.rng.choice(DIRECT_VALUES)
        try:
            document.set_param(spec.path, value)
        except ValueError:
            assert document.params == before, f"a refused {spec.path} = {value!r} changed params"


# -- the test ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_thousands_of_random_edits_raise_nothing_and_leak_nothing(
    qtbot: QtBot, window: MainWindow, warnings: Any
) -> None:
    rng = random.Random(SEED)
    script = Script(qtbot, window, rng)
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)
        QApplication.setActiveWindow(window)  # shortcuts need an active window (no WM on Xvfb)
    assert window.clock.playing
    frames_before = window.view3d.frames_drawn
    reloads = settles = 0
    baseline_mb = baseline_store_mib = math.nan
    trajectory: list[str] = []  # VmRSS at each reload, to tell a plateau from a leak
    clamped_views: Counter[str] = Counter()  # edits after which a box showed a clamped value
    window.live.settle()
    start_mb = resident_mb()  # where the app started, before any edit
    started = warm = time.perf_counter()
    with ExceptionNet() as net:
        for edit in range(1, EDITS + 1):
            kind = script.step()
            where = f"edit {edit} ({kind})"
            problems = params_problems(window.document.params)
            assert not problems, f"{where}: " + "; ".join(problems)
            if edit % PUMP_EVERY == 0:
                QApplication.processEvents()
            if edit % WAIT_EVERY == 0:
                qtbot.wait(WAIT_MS)
            problems = display_problems(window)
            assert not problems, f"{where}: " + "; ".join(problems)
            clamped_views.update(beyond_panel(window))
            if edit % SETTLE_EVERY == 0:
                window.live.settle()
                settles += 1
                assert window.live.params == window.document.params, where
                assert not window.live.pending, where
            if edit % RELOAD_EVERY == 0:
                trajectory.append(f"{edit}: {resident_mb():.0f}")
                assert window.open_model(SAMPLE_MODEL), where
                window.wait_loaded()
                reloads += 1
                assert window.document.undo_stack.count() == 0
                assert not window.document.dirty
            if edit == WARMUP_EDITS:
                window.live.settle()
                qtbot.wait(WAIT_MS)
                baseline_mb = resident_mb()
                baseline_store_mib = SEGMENT_STORE.nbytes / 2**20
                warm = time.perf_counter()
        window.live.settle()
        qtbot.wait(10 * WAIT_MS)  # the plots' throttled refill, a few frames
        assert window.live.params == window.document.params
        end_mb = resident_mb()
        finished = time.perf_counter()
    growth_mb = end_mb - baseline_mb
    rate = EDITS / (finished - started)
    print(
        f"\n[stress] {EDITS} edits in {finished - started:.1f} s ({rate:.0f} edits/s; "
        f"{(EDITS - WARMUP_EDITS) / (finished - warm):.0f}/s after warm-up), "
        f"{reloads} reloads, {settles} settles, {len(script.refused)} refusals reported, "
        f"{window.view3d.frames_drawn - frames_before} frames drawn"
        f"\n[stress] VmRSS at the start {start_mb:.0f} MB, "
        f"after {WARMUP_EDITS} edits {baseline_mb:.0f} MB, after {EDITS} "
        f"{end_mb:.0f} MB: {growth_mb:+.0f} MB (budget {MEMORY_BUDGET_MB:.0f} MB); "
        f"segment store {baseline_store_mib:.0f} -> {SEGMENT_STORE.nbytes / 2**20:.0f} MiB "
        f"({len(SEGMENT_STORE)} segments)"
        f"\n[stress] VmRSS (MB) by edit: {', '.join(trajectory)}"
        f"\n[stress] edits by kind: {dict(sorted(script.kinds.items()))}"
        f"\n[stress] edits after which a box showed the model's value clamped: "
        f"{dict(sorted(clamped_views.items()))}"
    )
    assert not net.caught, f"{len(net.caught)} exception(s) reached Qt:\n" + "\n".join(net.caught)
    assert not params_problems(window.document.params)
    assert warnings.calls == [], warnings.calls  # nothing failed to open
    # Every kind of edit ran, hostile values were refused out loud, the animation kept playing.
    assert set(script.kinds) == {name for name, _edit, _weight in script.edits}
    assert script.refused, "no hostile value was reported as refused"
    assert window.clock.playing
    assert window.view3d.frames_drawn > frames_before
    assert end_mb - start_mb < MEMORY_BUDGET_MB, (
        f"resident memory grew {end_mb - start_mb:.0f} MB over {EDITS} edits from the start "
        f"({start_mb:.0f} -> {end_mb:.0f} MB)"
    )
    assert growth_mb < MEMORY_BUDGET_MB, (
        f"resident memory grew {growth_mb:.0f} MB over {EDITS - WARMUP_EDITS} edits "
        f"({baseline_mb:.0f} -> {end_mb:.0f} MB)"
    )
