"""Frame rate of the app's Plant mode: a 100-leaf branch animating live in the real window.

The main window opens the sample leaf; File > New Plant makes a plant of it; the stem is set
to 60 cm and the generator to ``--leaves`` nodes (one leaf each, a golden-angle spiral), the
camera framed on it, and the plant window (1280x800, its 3D view with ground and soft shadow,
the chosen leaf's signals plotted live) animates for ``--seconds`` per round. Each round
prints the frames the plant view drew per second (``PlantView.frames_drawn``), the longest
gap between two frames, and the GUI process's CPU time per frame (all its threads, llvmpipe's
included). Target (issue 17): >= 30 fps with 100 leaves on software GL.

Run under a display: ``xvfb-run -a -s "-screen 0 1280x800x24" python
benchmarks/bench_plant_gui.py [--leaves N] [--seconds S] [--rounds R]``. Asserts nothing.
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time

TARGET_FPS = 30.0


def _spin(app: object, seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()  # type: ignore[attr-defined]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--leaves", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument(
        "--pause-leaf", action="store_true", help="pause the main window's leaf animation"
    )
    args = parser.parse_args()
    if not os.environ.get("DISPLAY"):
        print("no DISPLAY: run under xvfb-run -a -s '-screen 0 1280x800x24'", file=sys.stderr)
        return 2

    from leafstudio.gui.app import ensure_application
    from leafstudio.gui.main_window import MainWindow
    from leafstudio.paths import samples_dir

    app = ensure_application(["bench-plant-gui"])
    app.setApplicationName("LeafStudioBench")  # keep the user's own settings untouched
    main_window = MainWindow()
    main_window.resize(1280, 800)
    main_window.show()
    if not main_window.open_path(samples_dir() / "cornus_sample_leaf.json"):
        print("could not open the sample leaf", file=sys.stderr)
        return 1
    main_window.wait_loaded()
    if not main_window.plant_mode.new_plant():
        print("File > New Plant made no plant", file=sys.stderr)
        return 1
    window = main_window.plant_mode.window
    assert window is not None
    window.resize(1280, 800)
    window.document.set_param("stem.length_cm", 60.0)
    window.document.set_param("generator.node_count", args.leaves)
    _spin(app, 1.0)
    window.view.reset_camera()
    if args.pause_leaf:
        main_window.clock.pause()
    _spin(app, 2.0)  # warm: noise segments, first uploads
    view, plant = window.view, window.document.plant
    assert plant is not None
    print(
        f"plant view {view.width()}x{view.height()}, {len(plant.leaves)} leaves, "
        f"load average {os.getloadavg()[0]:.2f}"
    )
    stamps: list[float] = []
    view.frame_drawn.connect(lambda _t: stamps.append(time.perf_counter()))
    for r in range(args.rounds):
        stamps.clear()
        cpu0, t0 = time.process_time(), time.perf_counter()
        _spin(app, args.seconds)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - t0
        n = len(stamps)
        gaps = [b - a for a, b in itertools.pairwise(stamps)]
        fps = n / wall
        mark = "ok" if fps >= TARGET_FPS else "BELOW"
        print(
            f"round {r + 1}: {fps:5.1f} fps (target >= {TARGET_FPS:.0f}: {mark}), longest gap "
            f"{1e3 * max(gaps, default=0.0):.0f} ms, CPU {1e3 * cpu / max(n, 1):.1f} ms per frame"
        )
    window.close_without_asking()
    main_window.close_without_asking()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
