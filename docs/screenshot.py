"""Make the README screenshot of the real LeafStudio window: ``docs/screenshot.png``.

Run it under a display with OpenGL 3.3 (on a headless machine: ``xvfb-run -s "-screen 0
1280x800x24" python docs/screenshot.py``). It opens the bundled sample leaf, lets the
wind blow for a few seconds so the plots fill, and grabs the whole window. With ``--plant``
it makes ``docs/plant.png`` instead: File > New Plant from that leaf, a 60 cm stem with 100
leaves, the plant window after a few seconds of wind.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from PySide6.QtCore import QEventLoop, QTimer

HERE = Path(__file__).resolve().parent


def _wait(seconds: float) -> None:
    loop = QEventLoop()
    QTimer.singleShot(round(seconds * 1000), loop.quit)
    loop.exec()


def make_screenshot(out: Path, *, seconds: float = 4.0, split: bool = False) -> Path:
    """Open the sample in a 1280x800 window, animate `seconds`, save the window to `out`."""
    from leafstudio.gui.app import create_window, ensure_application

    app = ensure_application(["leafstudio-screenshot"])
    app.setApplicationName("LeafStudioScreenshot")  # keep the user's own settings untouched
    window = create_window()
    window.resize(1280, 800)
    window.show()
    window.view3d.set_split(split)
    _wait(seconds)
    image = window.grab()
    out.parent.mkdir(parents=True, exist_ok=True)
    if not image.save(str(out)):
        raise OSError(f"{out}: could not write the screenshot")
    window.document.mark_saved(window.document.path or out)  # nothing to ask on close
    window.close()
    return out


def make_plant_screenshot(out: Path, *, leaves: int = 100, seconds: float = 4.0) -> Path:
    """File > New Plant from the sample leaf, `leaves` leaves, animate, save the plant window."""
    from leafstudio.gui.app import create_window, ensure_application

    app = ensure_application(["leafstudio-screenshot"])
    app.setApplicationName("LeafStudioScreenshot")  # keep the user's own settings untouched
    window = create_window()
    window.resize(1280, 800)
    window.show()
    window.wait_loaded()  # the sample leaf, which the plant is made from
    if not window.plant_mode.new_plant():
        raise RuntimeError("File > New Plant made no plant from the sample leaf")
    plant_window = window.plant_mode.window
    assert plant_window is not None
    plant_window.resize(1280, 800)
    plant_window.document.set_param("stem.length_cm", 60.0)  # a branch: room for 100 leaves
    plant_window.document.set_param("generator.node_count", leaves)
    _wait(1.0)
    plant_window.view.reset_camera()  # frame the grown plant, as a double-click does
    _wait(seconds)
    image = plant_window.grab()
    out.parent.mkdir(parents=True, exist_ok=True)
    if not image.save(str(out)):
        raise OSError(f"{out}: could not write the screenshot")
    plant_window.close_without_asking()
    window.document.mark_saved(window.document.path or out)
    window.close()
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python docs/screenshot.py [--out PATH] [--seconds S] [--split|--plant]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "screenshot.png")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--split", action="store_true", help="show the Fig. 2 comparison")
    parser.add_argument(
        "--plant", action="store_true", help="a 100-leaf plant in Plant mode (plant.png)"
    )
    args = parser.parse_args(argv)
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        print(
            "no DISPLAY: run under xvfb-run -s '-screen 0 1280x800x24' python docs/screenshot.py",
            file=sys.stderr,
        )
        return 2
    if args.plant:
        out = HERE / "plant.png" if args.out == HERE / "screenshot.png" else args.out
        print(make_plant_screenshot(out, seconds=args.seconds))
    else:
        print(make_screenshot(args.out, seconds=args.seconds, split=args.split))
    return 0


if __name__ == "__main__":
    sys.exit(main())
