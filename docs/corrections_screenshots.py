"""Make the README's pictures of the correction tools from the real app: ``docs/correct-*.png``.

Run it under a display with OpenGL 3.3 (on a headless machine: ``xvfb-run -s "-screen 0
1280x1024x24" python docs/corrections_screenshots.py``). It opens the bundled sample scan,
activates each correction tool of the scan panel in turn and, with real mouse events on the
plot, shows a gesture under way: a "Not leaf" brush stroke across the blade, an exclusion
rectangle over the tip, the tip marker being dragged, an outline vertex being dragged out.
The scan panel is floated and made large (:data:`PANEL_SIZE_PX`); each picture is its plot
(with the help line) and the tool bar, grabbed before the button is released; the gesture
is then dropped (as Esc does), so nothing is digitized again. It writes

* ``correct-brush.png``, ``correct-exclude.png``, ``correct-markers.png``,
  ``correct-outline.png`` (at most :data:`MAX_WIDTH_PX` wide, optimised PNG of
  :data:`COLOURS` colours).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from PIL import Image
from PySide6.QtCore import QEventLoop, QPoint, QPointF, QRect, Qt, QTimer
from PySide6.QtGui import QImage
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication

if TYPE_CHECKING:
    from leafstudio.gui.main_window import MainWindow

HERE = Path(__file__).resolve().parent
#: Widest picture written, pixels.
MAX_WIDTH_PX = 1200
#: The scan panel's size (width, height) while the pictures are taken, pixels.
PANEL_SIZE_PX = (760, 1000)
#: Colours of the palette each picture is saved with.
COLOURS = 256
#: The pictures, by tool.
NAMES = {
    "not_leaf": "correct-brush.png",
    "exclude": "correct-exclude.png",
    "move": "correct-markers.png",
    "outline": "correct-outline.png",
}

Point = tuple[float, float]


def _wait(seconds: float) -> None:
    loop = QEventLoop()
    QTimer.singleShot(round(seconds * 1000), loop.quit)
    loop.exec()


def _wait_until(done: Callable[[], bool], timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError("the sample scan was not digitized in time")
        _wait(0.05)


def _save(image: QImage, out: Path) -> Path:
    """`image` as an optimised palette PNG at `out`, no wider than :data:`MAX_WIDTH_PX`."""
    rgb = image.convertToFormat(QImage.Format.Format_RGB888)
    width, height = rgb.width(), rgb.height()
    data = np.frombuffer(rgb.constBits(), np.uint8).reshape(height, rgb.bytesPerLine())
    picture = Image.fromarray(np.ascontiguousarray(data[:, : 3 * width]).reshape(height, width, 3))
    if width > MAX_WIDTH_PX:
        picture = picture.resize(
            (MAX_WIDTH_PX, round(height * MAX_WIDTH_PX / width)), Image.Resampling.LANCZOS
        )
    out.parent.mkdir(parents=True, exist_ok=True)
    # 256 colours keep the file small; an octree palette keeps the markers' own colours.
    picture.quantize(COLOURS, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE).save(
        out, optimize=True
    )
    return out


class _Shooter:
    """Drives one window's scan panel: zooms, presses, drags and grabs."""

    def __init__(self, window: MainWindow) -> None:
        self.window = window
        self.panel = window.scan_panel
        self.tools = self.panel.correct_tools
        self.viewport = self.panel.plot.viewport()

    def where(self, point_rc: Point) -> QPoint:
        box = self.panel.plot.getViewBox()
        scene = box.mapViewToScene(QPointF(point_rc[1], point_rc[0]))
        return QPoint(self.panel.plot.mapFromScene(scene))

    def zoom(self, centre_rc: Point, span_px: float) -> None:
        row, col = centre_rc
        half = span_px / 2
        self.panel.plot.getViewBox().setRange(
            xRange=(col - half, col + half), yRange=(row - half, row + half), padding=0.0
        )
        _wait(0.2)

    def drag(self, tool: str, points_rc: list[Point], out: Path) -> Path:
        """With `tool` active, press at the first point, move through the rest, grab, drop."""
        self.tools.start(tool)
        _wait(0.2)
        where = [self.where(p) for p in points_rc]
        QTest.mousePress(self.viewport, Qt.MouseButton.LeftButton, pos=where[0])
        for spot in where[1:]:
            QTest.mouseMove(self.viewport, spot)
            _wait(0.02)
        _wait(0.3)
        bar = self.tools.bar
        bottom = bar.mapTo(self.panel, QPoint(0, bar.height())).y()
        image = self.panel.grab(QRect(0, 0, self.panel.width(), bottom)).toImage()
        self.tools.leave()  # drops the gesture: nothing is digitized again
        QTest.mouseRelease(self.viewport, Qt.MouseButton.LeftButton, pos=where[-1])
        _wait(0.1)
        return _save(image, out)


def _line(start: Point, end: Point, n: int) -> list[Point]:
    return [
        (start[0] + (end[0] - start[0]) * i / n, start[1] + (end[1] - start[1]) * i / n)
        for i in range(n + 1)
    ]


def make_screenshots(folder: Path) -> list[Path]:
    """Open the sample scan in a 1280x800 window (its scan panel floated), write the pictures.

    They go into `folder`, named by :data:`NAMES`; returns their paths.
    """
    from leafstudio.gui.app import create_window, ensure_application
    from leafstudio.paths import samples_dir

    app = ensure_application(["leafstudio-screenshot"])
    app.setApplicationName("LeafStudioScreenshot")  # keep the user's own settings untouched
    window = create_window()
    window.resize(1280, 800)
    window.show()
    scan = samples_dir() / "cornus_sample_scan.png"
    if not window.open_scan(scan):
        raise OSError(f"{scan}: could not open the sample scan")
    _wait_until(lambda: window.document.scan == scan and not window.builder.busy)
    dock = window.docks["dock_scan"]
    dock.setFloating(True)  # the scan panel alone, large: the plot gets the room
    dock.resize(PANEL_SIZE_PX[0], PANEL_SIZE_PX[1])
    dock.move(0, 0)
    _wait(0.5)
    leaf = window.document.leaf
    if leaf is None:
        raise RuntimeError("the sample scan gave no leaf")
    shooter = _Shooter(window)
    marks = leaf.landmarks
    polygon = np.asarray(marks.polygon_px, dtype=np.float64)
    contour = np.asarray(marks.contour_px, dtype=np.float64)
    low, high = contour.min(axis=0), contour.max(axis=0)
    size = float((high - low).max())  # the whole leaf, petiole included
    span = 1.15 * size
    # The leaf's middle, a little below the plot's: the help line covers the plot's top.
    whole = (float(low[0] + high[0]) / 2 - 0.05 * span, float(low[1] + high[1]) / 2)
    centre = polygon.mean(axis=0)
    blade = (float(centre[0]), float(centre[1]))
    blade_size = float(np.ptp(polygon, axis=0).max())
    tip = (float(marks.tip_px[0]), float(marks.tip_px[1]))
    out = []

    shooter.zoom(whole, span)
    shooter.tools.spin_radius.setValue(round(0.04 * blade_size))
    across = _line(
        (blade[0] - 0.1 * blade_size, blade[1] - 0.2 * blade_size),
        (blade[0] + 0.05 * blade_size, blade[1] + 0.2 * blade_size),
        16,
    )
    out.append(shooter.drag("not_leaf", across, folder / NAMES["not_leaf"]))

    # A rectangle over the blade's right margin, as if a label lay there.
    corner = (blade[0] - 0.15 * blade_size, blade[1] + 0.2 * blade_size)
    other = (blade[0] + 0.1 * blade_size, blade[1] + 0.55 * blade_size)
    out.append(shooter.drag("exclude", _line(corner, other, 8), folder / NAMES["exclude"]))

    shooter.zoom(whole, span)  # the three markers in view
    moved = (tip[0] + 0.08 * blade_size, tip[1] + 0.2 * blade_size)
    out.append(shooter.drag("move", _line(tip, moved, 8), folder / NAMES["move"]))

    index = len(polygon) // 4
    vertex = (float(polygon[index][0]), float(polygon[index][1]))
    away = polygon[index] - centre
    away = 0.08 * blade_size * away / np.hypot(*away)
    pulled = (vertex[0] + float(away[0]), vertex[1] + float(away[1]))
    shooter.zoom(whole, span)
    out.append(shooter.drag("outline", _line(vertex, pulled, 8), folder / NAMES["outline"]))

    window.document.mark_saved(window.document.path or folder / "unused.json")  # no question
    window.close()
    QApplication.processEvents()
    return out


def main(argv: list[str] | None = None) -> int:
    """Command line: ``python docs/corrections_screenshots.py [--out FOLDER]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=HERE, help="folder (default: docs/)")
    args = parser.parse_args(argv)
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        print(
            "no DISPLAY: run under xvfb-run -s '-screen 0 1280x1024x24' "
            "python docs/corrections_screenshots.py",
            file=sys.stderr,
        )
        return 2
    for path in make_screenshots(args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
