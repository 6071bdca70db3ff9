"""Smoothness of the LeafStudio window: fps, CPU per frame, longest gap between frames.

Two phases in the real window (1280x800, sample leaf, plots on):

1. **idle**: the wind blows for ``--seconds``;
2. **digitizing**: the same while a large scan (default: the 3307x4677
   ``/work/shared/scans/leafareavision__raw_img1.jpg``) is digitized in the worker,
   until one second after the new leaf arrived (so showing it counts too). The 3D view
   must keep animating: the longest frame gap says whether the work starves the GUI thread.

Frames are counted when the 3D view finishes ``paintGL`` (``frame_drawn``); CPU per frame is
the GUI process's CPU time (all threads, llvmpipe's included) over the frames drawn. The
digitizer runs in a worker process (``leafstudio.gui.worker``); its CPU time over the build
is printed beside (Linux ``/proc``).

Run under a display: ``xvfb-run -s "-screen 0 1280x800x24" python benchmarks/bench_gui.py``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer

DEFAULT_SCAN = Path("/work/shared/scans/leafareavision__raw_img1.jpg")
#: Seconds the digitizing phase goes on after the new leaf arrived.
AFTER_BUILT_S = 1.0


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

    def long_gaps(self, limit_s: float, origin: float) -> list[tuple[float, float]]:
        """(end of the gap relative to `origin`, gap) of every gap over `limit_s`, in s."""
        return [
            (b - origin, b - a)
            for a, b in zip(self.stamps, self.stamps[1:], strict=False)
            if b - a > limit_s
        ]

    def report(self, name: str) -> str:
        frames = len(self.stamps)
        gaps = [b - a for a, b in zip(self.stamps, self.stamps[1:], strict=False)]
        longest = max(gaps, default=float("nan")) * 1000
        fps = frames / self.wall_s if self.wall_s else float("nan")
        cpu = self.cpu_s / frames * 1000 if frames else float("nan")
        return (
            f"{name:>11}: {fps:6.1f} fps over {self.wall_s:5.1f} s, "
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--scan", type=Path, default=DEFAULT_SCAN)
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args(argv)

    from leafstudio.gui.app import create_window, ensure_application

    app = ensure_application(["leafstudio-bench"])
    app.setApplicationName("LeafStudioBench")
    window = create_window()
    window.resize(1280, 800)
    window.show()
    meter = FrameMeter()
    window.view3d.frame_drawn.connect(meter.on_frame)
    _wait(1.0)  # warm up: shaders, first segments of noise

    meter.start()
    _wait(args.seconds)
    meter.stop()
    print(meter.report("idle"))

    if args.scan.is_file():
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
    else:
        print(f"digitizing: skipped ({args.scan} not found)")
    window.document.mark_saved(window.document.path or Path("bench.json"))
    window.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
