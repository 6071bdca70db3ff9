"""The scan panel: the scan with what the digitizer found drawn over it, settings, measurements.

Contour, polygon vertices, petiole centreline, junction and tip come from
``model.landmarks`` (image pixels, (row, col)); the digitize settings re-run the build in the
worker (:class:`~leafstudio.gui.builder.ScanBuilder`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from numpy.typing import NDArray
from PySide6.QtCore import QPointF, Qt, QTimer
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QApplication,
    QCheckBox,
    QDoubleSpinBox,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from leafstudio.gui.builder import DigitizeSettings, ScanBuilder
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.tasks import PREVIEW_MAX_PX, scan_preview
from leafstudio.gui.uifile import child, load_ui
from leafstudio.model import LeafModel

#: Milliseconds after the last settings change before the digitizer re-runs.
REBUILD_DELAY_MS = 400
#: Largest side of the scan shown (bigger scans are shown reduced).
MAX_DISPLAY_PX = PREVIEW_MAX_PX


def _xy(points_rc: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(x, y) = (col, row) of (row, col) points, closed rings left as given."""
    pts = np.asarray(points_rc, dtype=np.float64).reshape(-1, 2)
    return pts[:, 1], pts[:, 0]


def _closed(points_rc: NDArray[np.float64]) -> NDArray[np.float64]:
    pts = np.asarray(points_rc, dtype=np.float64).reshape(-1, 2)
    return np.vstack([pts, pts[:1]]) if len(pts) else pts


def _auto(value: float) -> float | None:
    return None if value <= 0 else value


class ScanPanel(QWidget):
    """Shows the current leaf's scan and landmarks; edits the digitize settings.

    Parameters
    ----------
    document : LeafDocument
        Supplies the model whose scan and landmarks are shown.
    builder : ScanBuilder
        Where a re-run of the digitizer goes.
    parent : QWidget, optional
        Qt parent.
    """

    def __init__(
        self, document: LeafDocument, builder: ScanBuilder, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setObjectName("scan_panel")
        self._document = document
        self._builder = builder
        self._shown_scan: str | None = None
        self._picking = False

        # The layout is ui/scan_panel.ui; the overlays are pyqtgraph items added here.
        self.form = load_ui("scan_panel.ui")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.form)
        self.plot = child(self.form, pg.PlotWidget, "plot")
        self.plot.setAspectLocked(True)
        self.plot.invertY(True)
        self.plot.hideAxis("left")
        self.plot.hideAxis("bottom")
        self.image = pg.ImageItem(axisOrder="row-major")
        self.plot.addItem(self.image)
        self.contour = self.plot.plot(pen=pg.mkPen("#ffd700", width=1.5))
        self.polygon = self.plot.plot(
            pen=pg.mkPen("#00bfff", width=1), symbol="o", symbolSize=5, symbolBrush="#00bfff"
        )
        self.petiole = self.plot.plot(pen=pg.mkPen("#ff4500", width=2))
        self.points = pg.ScatterPlotItem(size=10, pen=pg.mkPen("k"))
        self.plot.addItem(self.points)
        self.plot.scene().sigMouseClicked.connect(self._on_click)

        self.spin_dpi = child(self.form, QDoubleSpinBox, "spin_dpi")
        self.spin_px_per_cm = child(self.form, QDoubleSpinBox, "spin_px_per_cm")
        self.spin_tolerance = child(self.form, QDoubleSpinBox, "spin_tolerance")
        self.check_full_resolution = child(self.form, QCheckBox, "check_full_resolution")
        self.button_pick = child(self.form, QPushButton, "button_pick")
        self.button_pick.toggled.connect(self._set_picking)
        self.button_rebuild = child(self.form, QPushButton, "button_rebuild")
        self.button_rebuild.clicked.connect(self.rebuild)
        # A changed setting re-runs the digitizer by itself, once the user stops changing it.
        self._rebuild_timer = QTimer(self)
        self._rebuild_timer.setSingleShot(True)
        self._rebuild_timer.setInterval(REBUILD_DELAY_MS)
        self._rebuild_timer.timeout.connect(self._rebuild_if_changed)
        for spin in (self.spin_dpi, self.spin_px_per_cm, self.spin_tolerance):
            spin.setKeyboardTracking(False)  # valueChanged on Enter, focus-out or a step
            spin.valueChanged.connect(self._rebuild_timer.start)
        self.check_full_resolution.toggled.connect(self._rebuild_timer.start)
        self.status = child(self.form, QLabel, "status")
        self.table = child(self.form, QTableWidget, "measurements_table")
        copy = QShortcut(QKeySequence.StandardKey.Copy, self.table)
        copy.setContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
        copy.activated.connect(self.copy_measurements)
        layout_main = self.form.layout()
        if isinstance(layout_main, QVBoxLayout):  # the scan gets the room, the table the rest
            layout_main.setStretch(0, 3)
            layout_main.setStretch(layout_main.count() - 1, 1)

        document.model_changed.connect(self._on_model_changed)
        self._on_model_changed()

    # -- document -> view --------------------------------------------------------------------
    def _on_model_changed(self) -> None:
        model = self._document.model
        self._show_scan(model)
        self._show_landmarks(model)
        self._show_measurements(model)

    def scan_path(self) -> Path | None:
        """The current model's scan file, when it exists on disk."""
        model = self._document.model
        if model is None or model.source.path is None:
            return None
        path = Path(model.source.path)
        if not path.is_absolute() and self._document.path is not None:
            path = self._document.path.parent / path
        return path if path.is_file() else None

    def _show_scan(self, model: LeafModel | None) -> None:
        path = self.scan_path()
        key = str(path) if path is not None else None
        if key == self._shown_scan:
            return
        self._shown_scan = key
        if path is None:
            self.image.clear()
            self.status.setText("scan not found" if model is not None else "")
            return
        preview = self._builder.preview_for(path)
        if preview is None:
            try:
                preview = scan_preview(path, MAX_DISPLAY_PX)
            except OSError as error:
                self.image.clear()
                self.status.setText(f"{path.name}: {error}")
                return
        rows, cols = preview.full_shape
        self.image.setImage(preview.rgb, autoLevels=False, levels=(0, 255))
        # The landmarks are in full-resolution pixels: stretch the preview over that frame.
        self.image.setRect(0.0, 0.0, float(cols), float(rows))
        self.status.setText(path.name)

    def _show_landmarks(self, model: LeafModel | None) -> None:
        if model is None:
            for item in (self.contour, self.polygon, self.petiole):
                item.setData([], [])
            self.points.setData([])
            return
        marks = model.landmarks
        self.contour.setData(*_xy(_closed(marks.contour_px)))
        self.polygon.setData(*_xy(_closed(marks.polygon_px)))
        self.petiole.setData(*_xy(marks.petiole_centreline_px))
        spots = [
            {"pos": (marks.junction_px[1], marks.junction_px[0]), "brush": "#ff00ff"},
            {"pos": (marks.tip_px[1], marks.tip_px[0]), "brush": "#00ff00"},
            {"pos": (marks.base_px[1], marks.base_px[0]), "brush": "#ff4500"},
        ]
        self.points.setData(spots)
        # Fit the scan now and again as the panel is laid out, until the user pans or zooms.
        self.plot.enableAutoRange()

    def measurement_rows(self) -> list[tuple[str, str]]:
        """(name, value with unit) of the current model's measurements."""
        model = self._document.model
        if model is None:
            return []
        m = model.measurements
        unit = m.unit
        rows = [
            ("Blade length", f"{m.blade_length:.3f} {unit}"),
            ("Blade width", f"{m.blade_width:.3f} {unit}"),
            ("Tissue area", f"{m.tissue_area:.3f} {unit}²"),
            ("Filled area", f"{m.filled_area:.3f} {unit}²"),
            ("Perimeter", f"{m.perimeter:.3f} {unit}"),
            ("Petiole length", f"{m.petiole_length:.3f} {unit}"),
            ("Polygon vertices", str(len(model.landmarks.polygon_px))),
            ("Mesh triangles", str(len(model.mesh.triangles))),
            ("Scale", f"{model.scale.px_per_cm or 0:.2f} px/cm ({model.scale.source})"),
        ]
        return rows

    def _show_measurements(self, _model: LeafModel | None) -> None:
        rows = self.measurement_rows()
        self.table.setRowCount(len(rows))
        for r, (name, value) in enumerate(rows):
            self.table.setItem(r, 0, QTableWidgetItem(name))
            self.table.setItem(r, 1, QTableWidgetItem(value))

    def copy_measurements(self) -> str:
        """Copy the measurements to the clipboard as tab-separated text (Ctrl+C); return it."""
        text = "\n".join(f"{name}\t{value}" for name, value in self.measurement_rows())
        QApplication.clipboard().setText(text)
        return text

    # -- settings -> digitizer ---------------------------------------------------------------
    def settings(self) -> DigitizeSettings:
        """The digitize settings shown (0 reads as automatic)."""
        return DigitizeSettings(
            dpi=_auto(self.spin_dpi.value()),
            px_per_cm=_auto(self.spin_px_per_cm.value()),
            tolerance_mm=_auto(self.spin_tolerance.value()),
            pick=self._builder.settings.pick,
            full_resolution=self.check_full_resolution.isChecked(),
        )

    def rebuild(self, pick: tuple[float, float] | None = None) -> bool:
        """Re-run the digitizer on the current scan with the settings; False with no scan."""
        path = self.scan_path()
        if path is None:
            self.status.setText("no scan to digitize")
            return False
        settings = self.settings()
        if pick is not None:
            settings = dataclasses.replace(settings, pick=pick)
        self._shown_scan = None
        self._builder.build(path, settings, self._document.params)
        return True

    def _rebuild_if_changed(self) -> None:
        if self.settings() != self._builder.settings and self.scan_path() is not None:
            self.rebuild()

    def cancel_pending(self) -> None:
        """Forget a re-run scheduled by a settings change (the window is closing)."""
        self._rebuild_timer.stop()

    def _set_picking(self, on: bool) -> None:
        self._picking = on

    def _on_click(self, event: object) -> None:
        if not self._picking:
            return
        scene_pos = getattr(event, "scenePos", None)
        if scene_pos is None:
            return
        point: QPointF = self.plot.getViewBox().mapSceneToView(scene_pos())
        self.button_pick.setChecked(False)
        self.rebuild(pick=(point.y(), point.x()))
