"""Make the README screenshot of the real LeafStudio window: ``docs/screenshot.png``.

Run it under a display with OpenGL 3.3 (on a headless machine: ``xvfb-run -s "-screen 0
1280x800x24" python docs/screenshot.py``). It opens the bundled sample leaf, lets the
wind blow for a few seconds so the plots fill, and grabs the whole window.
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


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python docs/screenshot.py [--out PATH] [--seconds S] [--split]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE / "screenshot.png")
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--split", action="store_true", help="show the Fig. 2 comparison")
    args = parser.parse_args(argv)
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        print(
            "no DISPLAY: run under xvfb-run -s '-screen 0 1280x800x24' python docs/screenshot.py",
            file=sys.stderr,
        )
        return 2
    print(make_screenshot(args.out, seconds=args.seconds, split=args.split))
    return 0


if __name__ == "__main__":
    sys.exit(main())
