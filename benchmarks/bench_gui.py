"""Smoothness of the LeafStudio window: fps, CPU per frame, longest gap between frames.

Phases in the real window (1280x800, sample leaf, plots on), in this order in one run:

1. **idle**: the wind blows for ``--seconds``;
2. **drag Wx**: the Wx swing slider (``slider_max_angle_x_rad``) is dragged across its whole
   range in ``--drag-steps`` steps, one every ``--step-ms`` of wall time (a QTimer calling
   ``QSlider.setValue``, which delivers ``valueChanged`` as a drag does); the reference cost
   of a parameter that needs no new noise;
3. **drag H**: the same with the H slider of channel Nx (``slider_channel_x__hurst``) at the
   default period: every step is a *new* value of H (never seen before in the run), which
   needs new noise;
4. **drag H 60s**: the period of Nx is set to 60 s through its spin box
   (``spin_channel_x__period_s``), left to settle for ``--settle`` seconds (reported as
   ``period 60s``), then H is dragged again along another path of new values;
5. **digitizing**: the wind blows while a large scan (default: the 3307x4677
   ``leafareavision__raw_img1.jpg`` in ``shared/scans/`` beside the checkout) is digitized in
   the worker, until one second after the new leaf arrived (so showing it counts too). The 3D
   view must keep animating: the longest frame gap says whether the work starves the GUI
   thread.

A drag is measured from one step interval before its first step (so the first step's stall
is a gap between two counted frames) until ``--after`` seconds after its last (so a slow
first frame after the last step counts). H and Wx are put back to their values after the
drags, and the period to its default, before digitizing. The summary line gives each H
phase's longest gap over the Wx phase's, with PASS/FAIL against the targets of issue 11:
ratio <= 2 and gap <= 100 ms; idle >= 30 fps.

Frames are counted when the 3D view finishes ``paintGL`` (``frame_drawn``); CPU per frame is
the GUI process's CPU time (all threads, llvmpipe's included) over the frames drawn. The
digitizer runs in a worker process (``leafstudio.gui.worker``); its CPU time over the build
is printed beside (Linux ``/proc``).

Run under a display: ``xvfb-run -a -s "-screen 0 1280x800x24" python benchmarks/bench_gui.py``.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

from PySide6.QtCore import QEventLoop, QTimer
from PySide6.QtWidgets import QDoubleSpinBox, QSlider, QWidget

#: The checkout's root (this file is ``benchmarks/bench_gui.py`` in it).
CHECKOUT = Path(__file__).resolve().parents[1]
DEFAULT_SCAN = CHECKOUT.parent / "shared" / "scans" / "leafareavision__raw_img1.jpg"
#: Seconds the digitizing phase goes on after the new leaf arrived.
AFTER_BUILT_S = 1.0
#: Every phase, in the order they run.
PHASES = ("idle", "wx", "h", "h60", "digitizing")
#: The period of Nx in the slow H phase, s.
SLOW_PERIOD_S = 60.0
#: Targets of issue 11: longest H gap over longest Wx gap, longest H gap (s), idle fps.
TARGET_RATIO = 2.0
TARGET_GAP_S = 0.100
TARGET_IDLE_FPS = 30.0
#: Seeds the H paths: random-looking but the same in every run.
PATH_SEED = 11

WX_SLIDER = "slider_max_angle_x_rad"
H_SLIDER = "slider_channel_x__hurst"
H_SPIN = "spin_channel_x__hurst"
PERIOD_SPIN = "spin_channel_x__period_s"

W = TypeVar("W", bound=QWidget)


class FrameMeter:
    """Wall time of every frame, and process CPU time between start and stop."""

    def __init__(self) -> None:
        self.stamps: list[float] = []
        self._cpu0 = self._wall0 = 0.0
        self.cpu_s = self.wall_s = 0.0

    def on_frame(self, _time_s: float) -> None:
        self.stamps.append(time.perf_counter())

    def start(self) -> None:
        self.stamps.clear()
        self._cpu0, self._wall0 = time.process_time(), time.perf_counter()

    def stop(self) -> None:
        self.cpu_s = time.process_time() - self._cpu0
        self.wall_s = time.perf_counter() - self._wall0

    def gaps(self) -> list[float]:
        """Every gap between two frames, in s."""
        return [b - a for a, b in zip(self.stamps, self.stamps[1:], strict=False)]

    def longest_gap_s(self) -> float:
        """The longest gap between two frames, s (NaN with fewer than two frames)."""
        return max(self.gaps(), default=float("nan"))

    def long_gaps(self, limit_s: float, origin: float) -> list[tuple[float, float]]:
        """(end of the gap relative to `origin`, gap) of every gap over `limit_s`, in s."""
        return [
            (b - origin, b - a)
            for a, b in zip(self.stamps, self.stamps[1:], strict=False)
            if b - a > limit_s
        ]

    def fps(self) -> float:
        return len(self.stamps) / self.wall_s if self.wall_s else float("nan")

    def report(self, name: str) -> str:
        frames = len(self.stamps)
        longest = self.longest_gap_s() * 1000
        cpu = self.cpu_s / frames * 1000 if frames else float("nan")
        return (
            f"{name:>11}: {self.fps():6.1f} fps over {self.wall_s:5.1f} s, "
            f"CPU {cpu:6.1f} ms/frame, longest gap {longest:6.1f} ms ({frames} frames)"
        )


def _process_cpu_s(pid: int) -> float:
    """User + system CPU seconds of process `pid` so far (Linux), NaN where unknown."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _worker_cpu_s() -> float:
    from leafstudio.gui.worker import worker_process

    return sum(_process_cpu_s(pid) for pid in worker_process().pids())


def _wait(seconds: float) -> None:
    loop = QEventLoop()
    QTimer.singleShot(round(seconds * 1000), loop.quit)
    loop.exec()


def _control(root: QWidget, kind: type[W], name: str) -> W:
    """The child of `root` of type `kind` named `name` (LookupError if none)."""
    widget = root.findChild(kind, name)
    if widget is None:
        raise LookupError(f"no {kind.__name__} named {name} in the params panel")
    return widget


def _drag(
    slider: QSlider, positions: Sequence[int], step_s: float, after_s: float, meter: FrameMeter
) -> None:
    """Set `slider` to each of `positions`, one every `step_s`, metering frames throughout.

    The meter starts one step interval before the first step and stops `after_s` after the
    last. A step that stalls the GUI thread delays the next one (as a real drag's events
    would wait in the queue).
    """
    loop = QEventLoop()
    pending = list(positions)
    timer = QTimer()
    timer.setInterval(round(step_s * 1000))

    def step() -> None:
        slider.setValue(pending.pop(0))
        if not pending:
            timer.stop()
            QTimer.singleShot(round(after_s * 1000), loop.quit)

    timer.timeout.connect(step)
    meter.start()
    timer.start()
    loop.exec()
    meter.stop()


def _settle(action: Callable[[], None], seconds: float, meter: FrameMeter) -> None:
    """Run `action` 0.1 s into a metered wait of `seconds` (plus whatever it blocks)."""
    meter.start()
    _wait(0.1)
    action()
    _wait(seconds)
    meter.stop()


def _sweep(steps: int, slider_steps: int) -> list[int]:
    """`steps` slider positions evenly across 0..`slider_steps`, ends included."""
    return [round(i * slider_steps / (steps - 1)) for i in range(steps)]


def _new_value_paths(
    spin: QDoubleSpinBox, slider_steps: int, steps: int, count: int
) -> list[list[int]]:
    """`count` paths of `steps` slider positions, each across the whole range.

    Every position shows a value of `spin` (rounded to its decimals) that no other position of
    any path shows, nor the spin box now: each step asks for a value never computed in this
    run. Paths alternate up and down the range; positions are jittered from an even spread by
    a fixed seed, so every run drags along the same paths.
    """
    lo, hi, decimals = spin.minimum(), spin.maximum(), spin.decimals()
    unit = 10.0**-decimals
    grid = [round(lo + i * unit, decimals) for i in range(round((hi - lo) / unit) + 1)]
    used = {round(spin.value(), decimals)}
    if len(grid) - len(used) < steps * count:
        raise ValueError(f"{spin.objectName()} has too few values for {count}x{steps} steps")
    rng = random.Random(PATH_SEED)
    paths = []
    for k in range(count):
        values = []
        for i in range(steps):
            frac = min(1.0, max(0.0, (i + rng.uniform(-0.35, 0.35)) / (steps - 1)))
            target = lo + frac * (hi - lo)
            value = min((v for v in grid if v not in used), key=lambda v: abs(v - target))
            used.add(value)
            values.append(value)
        values.sort(reverse=bool(k % 2))
        # The position at the middle of each value's span of positions (no rounding ties).
        paths.append([round((v - lo) / (hi - lo) * slider_steps) for v in values])
    return paths


def _check(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0, help="idle phase, s")
    parser.add_argument("--scan", type=Path, default=DEFAULT_SCAN, help="scan to digitize")
    parser.add_argument("--timeout", type=float, default=120.0, help="digitizing limit, s")
    parser.add_argument(
        "--phases",
        default=",".join(PHASES),
        help=f"comma-separated phases to run, of {','.join(PHASES)} (default: all)",
    )
    parser.add_argument("--drag-steps", type=int, default=20, help="steps of every drag")
    parser.add_argument("--step-ms", type=float, default=100.0, help="wall time per drag step")
    parser.add_argument("--after", type=float, default=1.0, help="metered s after a drag")
    parser.add_argument("--settle", type=float, default=3.0, help="s to settle a new period")
    args = parser.parse_args(argv)
    phases = [p.strip() for p in args.phases.split(",") if p.strip()]
    unknown = sorted(set(phases) - set(PHASES))
    if unknown:
        parser.error(f"unknown phases {', '.join(unknown)}; choose from {', '.join(PHASES)}")
    if args.drag_steps < 2:
        parser.error("--drag-steps must be at least 2")

    from leafstudio.gui.app import create_window, ensure_application

    app = ensure_application(["leafstudio-bench"])
    app.setApplicationName("LeafStudioBench")
    window = create_window()
    window.resize(1280, 800)
    window.show()
    meter = FrameMeter()
    window.view3d.frame_drawn.connect(meter.on_frame)
    _wait(1.0)  # warm up: shaders, first segments of noise

    idle_fps = float("nan")
    if "idle" in phases:
        meter.start()
        _wait(args.seconds)
        meter.stop()
        idle_fps = meter.fps()
        print(meter.report("idle"))

    form = window.params_panel.form
    wx_slider = _control(form, QSlider, WX_SLIDER)
    h_slider = _control(form, QSlider, H_SLIDER)
    h_spin = _control(form, QDoubleSpinBox, H_SPIN)
    period_spin = _control(form, QDoubleSpinBox, PERIOD_SPIN)
    step_s, steps = args.step_ms / 1000, args.drag_steps
    longest: dict[str, float] = {}

    if "wx" in phases:
        start = wx_slider.value()
        _drag(wx_slider, _sweep(steps, wx_slider.maximum()), step_s, args.after, meter)
        longest["wx"] = meter.longest_gap_s()
        print(meter.report("drag Wx"))
        wx_slider.setValue(start)
        _wait(0.5)

    h_phases = [p for p in ("h", "h60") if p in phases]
    if h_phases:
        h_start, period_start = h_spin.value(), period_spin.value()
        # Both paths are drawn whichever phases run, so each phase drags the same path always.
        paths = dict(
            zip(("h", "h60"), _new_value_paths(h_spin, h_slider.maximum(), steps, 2), strict=True)
        )
        for phase in h_phases:
            if phase == "h60":
                _settle(lambda: period_spin.setValue(SLOW_PERIOD_S), args.settle, meter)
                print(meter.report(f"period {SLOW_PERIOD_S:.0f}s"), "(settling, not a target)")
            _drag(h_slider, paths[phase], step_s, args.after, meter)
            longest[phase] = meter.longest_gap_s()
            name = "drag H" if phase == "h" else f"drag H {SLOW_PERIOD_S:.0f}s"
            slow = len(meter.long_gaps(TARGET_GAP_S, 0.0))
            print(meter.report(name), f"[{slow} gaps over {TARGET_GAP_S * 1000:.0f} ms]")
        # Back to the sample's wind before digitizing (a new H and period: let it settle).
        h_spin.setValue(h_start)
        period_spin.setValue(period_start)
        _wait(args.settle)

    # The drags edited the leaf: make it clean, or opening the scan would ask to save it.
    window.document.mark_saved(window.document.path or Path("bench.json"))
    if "digitizing" in phases and args.scan.is_file():
        done: list[str] = []
        built_at: list[float] = []
        loop = QEventLoop()

        def finished(outcome: str) -> None:
            done.append(outcome)
            loop.quit()

        def built(*_args: object) -> None:
            # Keep measuring for a second after the leaf arrives: showing it (texture
            # upload, scan preview) is part of opening the scan.
            done.append("built")
            built_at.append(time.perf_counter())
            QTimer.singleShot(round(AFTER_BUILT_S * 1000), loop.quit)

        window.builder.built.connect(built)
        window.builder.failed.connect(lambda _p, m: finished(f"failed: {m}"))
        QTimer.singleShot(round(args.timeout * 1000), loop.quit)
        worker_cpu0 = _worker_cpu_s()
        meter.start()
        window.open_scan(args.scan)
        loop.exec()
        meter.stop()
        worker_cpu = _worker_cpu_s() - worker_cpu0
        print(meter.report("digitizing"), "->", done[0] if done else "timed out", args.scan.name)
        print(f"             digitizer worker process: {worker_cpu:5.2f} s CPU over the build")
        if built_at:
            gaps = meter.long_gaps(0.08, built_at[0])
            listed = ", ".join(f"{g * 1000:.0f} ms ending {t:+.2f} s" for t, g in gaps)
            print(f"             gaps over 80 ms (from the leaf's arrival): {listed or 'none'}")
    elif "digitizing" in phases:
        print(f" digitizing: skipped ({args.scan} not found)")

    summary = []
    if not math.isnan(idle_fps):
        summary.append(
            f"idle {idle_fps:.1f} fps >= {TARGET_IDLE_FPS:.0f}: "
            f"{_check(idle_fps >= TARGET_IDLE_FPS)}"
        )
    for phase in h_phases:
        gap = longest[phase]
        label = "H" if phase == "h" else f"H {SLOW_PERIOD_S:.0f}s"
        checks = [f"gap {gap * 1000:.0f} ms <= {TARGET_GAP_S * 1000:.0f}: "]
        ok = gap <= TARGET_GAP_S
        if "wx" in longest:
            ratio = gap / longest["wx"]
            ok = ok and ratio <= TARGET_RATIO
            checks.insert(0, f"{ratio:.1f}x Wx <= {TARGET_RATIO:.0f}, ")
        summary.append(f"{label} {''.join(checks)}{_check(ok)}")
    if summary:
        print("    summary: " + "; ".join(summary))
    window.document.mark_saved(window.document.path or Path("bench.json"))
    window.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
