"""How fast a moved marker becomes the new leaf in the real window, on a 15 MP scan.

Issue 15: drag the tip, junction or base marker and the axis, lengths, mesh and 3D leaf follow
(<= 100 ms from release to the new leaf on a 15 MP scan, no GUI gap over 100 ms during it).

The window (1280x800) opens the 3307x4677 ``leafareavision__raw_img1.jpg`` of
``../shared/scans`` (or ``--scan``) and waits for its leaf; then, ``--drags`` times, the
Move markers tool drags the tip, the junction and the base marker in turn with real mouse
events (``QTest`` press, moves, release on the scan panel's viewport), each a few pixels
further than the last, and waits for the document's new leaf. Before the drags, the longest
frame gap of 2 s of the same window left alone is printed (the view's own frame time). For
each drag it prints the time from the release to the document's ``leaf_changed`` and the
longest gap between two frames of the 3D view from the press until 0.3 s after the new leaf.
The first build of the scan (a whole digitization, from an opened file) is printed beside, as
the baseline it replaces. Asserts nothing.

Run under a display:
``xvfb-run -a -s "-screen 0 1280x800x24" python benchmarks/bench_corrections.py``.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from pathlib import Path

from PySide6.QtCore import QEventLoop, QPoint, QPointF, Qt, QTimer
from PySide6.QtTest import QTest

CHECKOUT = Path(__file__).resolve().parents[1]
DEFAULT_SCAN = CHECKOUT.parent / "shared" / "scans" / "leafareavision__raw_img1.jpg"
#: Metered after each new leaf arrives (showing it counts), s.
AFTER_S = 0.3
TARGET_S = 0.100
MARKERS = ("tip", "junction", "base")


def _wait(seconds: float) -> None:
    loop = QEventLoop()
    QTimer.singleShot(round(seconds * 1000), loop.quit)
    loop.exec()


def _wait_for(signal: object, timeout_s: float) -> float | None:
    """Run the event loop until `signal` fires; the time it fired (perf_counter) or None."""
    fired: list[float] = []
    loop = QEventLoop()

    def on_signal(*_args: object) -> None:
        fired.append(time.perf_counter())
        loop.quit()

    signal.connect(on_signal)  # type: ignore[attr-defined]
    QTimer.singleShot(round(timeout_s * 1000), loop.quit)
    loop.exec()
    signal.disconnect(on_signal)  # type: ignore[attr-defined]
    return fired[0] if fired else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scan", type=Path, default=DEFAULT_SCAN)
    parser.add_argument("--drags", type=int, default=12, help="marker drags (default 12)")
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args(argv)
    if not args.scan.is_file():
        raise SystemExit(f"{args.scan}: not found (the real scans live in ../shared/scans)")

    from leafstudio.gui.app import create_window, ensure_application

    app = ensure_application(["leafstudio-bench"])
    app.setApplicationName("LeafStudioBench")
    window = create_window()
    window.resize(1280, 800)
    window.show()
    frames: list[float] = []
    window.view3d.frame_drawn.connect(lambda _t: frames.append(time.perf_counter()))
    _wait(1.0)

    start = time.perf_counter()
    window.open_scan(args.scan)
    if _wait_for(window.document.leaf_changed, args.timeout) is None:
        raise SystemExit(f"{args.scan.name}: no leaf within {args.timeout:.0f} s")
    opened_s = time.perf_counter() - start
    print(f"scan: {args.scan.name}; opened and digitized in {opened_s * 1000:.0f} ms (baseline)")
    _wait(1.0)
    panel = window.scan_panel
    panel.correct_tools.actions["move"].trigger()
    viewport = panel.plot.viewport()
    box = panel.plot.getViewBox()

    def view_point(rc: tuple[float, float]) -> QPoint:
        return QPoint(panel.plot.mapFromScene(box.mapViewToScene(QPointF(rc[1], rc[0]))))

    # The same window with nothing happening: its own longest frame gap, for comparison.
    frames.clear()
    _wait(2.0)
    idle_gap = max((b - a for a, b in itertools.pairwise(frames)), default=float("nan"))
    print(f"idle, Move markers on, 2 s: longest frame gap {idle_gap * 1000:.1f} ms")
    delays, gaps = [], []
    for i in range(args.drags):
        name = MARKERS[i % len(MARKERS)]
        leaf = window.document.leaf
        assert leaf is not None
        at = getattr(leaf.landmarks, f"{name}_px")
        span = 400.0
        box.setRange(
            xRange=(at[1] - span / 2, at[1] + span / 2),
            yRange=(at[0] - span / 2, at[0] + span / 2),
            padding=0.0,
        )
        _wait(0.2)
        grab = view_point((float(at[0]), float(at[1])))
        step = 4 + 2 * (i // len(MARKERS))
        target = grab + QPoint(step, step)
        frames.clear()
        pressed = time.perf_counter()
        QTest.mousePress(viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, grab)
        QTest.mouseMove(viewport, grab + QPoint(step // 2, step // 2))
        QTest.mouseMove(viewport, target)
        released = time.perf_counter()
        QTest.mouseRelease(
            viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, target
        )
        arrived = _wait_for(window.document.leaf_changed, args.timeout)
        if arrived is None:
            raise SystemExit(f"drag {i + 1} ({name}): no new leaf within {args.timeout:.0f} s")
        _wait(AFTER_S)
        stamps = [pressed, *(f for f in frames if f >= pressed)]
        gap = max((b - a for a, b in itertools.pairwise(stamps)), default=0.0)
        delays.append(arrived - released)
        gaps.append(gap)
        print(
            f"drag {i + 1:2d} ({name:8s}): release -> new leaf {delays[-1] * 1000:6.1f} ms, "
            f"longest frame gap {gap * 1000:6.1f} ms"
        )
    median, worst = statistics.median(delays), max(delays)
    verdict = "PASS" if worst <= TARGET_S and max(gaps) <= TARGET_S else "FAIL"
    print(
        f"release -> new leaf: median {median * 1000:.1f} ms, worst {worst * 1000:.1f} ms "
        f"(whole build {opened_s * 1000:.0f} ms, {opened_s / median:.0f}x); longest frame gap "
        f"{max(gaps) * 1000:.1f} ms; target <= {TARGET_S * 1000:.0f} ms each: {verdict}"
    )
    window.document.mark_saved(Path("bench.json"))
    window.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
