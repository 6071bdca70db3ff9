"""The scan panel: the scan with what the digitizer found drawn over it, settings, measurements.

Contour, polygon vertices, petiole centreline, junction and tip come from
``model.landmarks`` (image pixels, (row, col)). The digitize settings shown are the document's;
a change (or a picked leaf) is an undo step of the document that asks for the scan to be
digitized again (:attr:`LeafDocument.digitize_requested`). So is each hand correction made
with the panel's correction tools (:mod:`leafstudio.gui.correct_tools`: brushes, exclusion
rectangle, marker drags, outline edits), which become the settings' corrections. While a
scan is being digitized the panel shows its preview, made on a thread.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from numpy.typing import NDArray
from PySide6.QtCore import QPointF, QSignalBlocker, Qt, QTimer
from PySide6.QtGui import QKeySequence, QShortcut
from PySide6.QtWidgets import (
    QApplication,
    QCheckBox,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from leafstudio._pools import LazyPool
from leafstudio.gui.builder import DigitizeSettings, ScanBuilder
from leafstudio.gui.correct_tools import CorrectionTools
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.set_scale import SetScaleTool
from leafstudio.gui.spinboxes import AutoSpinBox
from leafstudio.gui.tasks import PREVIEW_MAX_PX, ScanPreview, scan_preview
from leafstudio.gui.uifile import child, load_ui
from leafstudio.model import LeafModel
from leafstudio.model.corrections import Corrections

__all__ = [
    "CM_PER_INCH",
    "MAX_DISPLAY_PX",
    "PREVIEW_POLL_MS",
    "REBUILD_DELAY_MS",
    "SETTING_NAMES",
    "ScanPanel",
    "settings_text",
]

#: Milliseconds after the last settings change before the digitizer re-runs.
REBUILD_DELAY_MS = 400
#: Largest side of the scan shown (bigger scans are shown reduced).
MAX_DISPLAY_PX = PREVIEW_MAX_PX
#: Milliseconds between looks at a preview being made.
PREVIEW_POLL_MS = 30
#: CM per inch, for the resolution the digitizer's scale amounts to.
CM_PER_INCH = 2.54

#: One thread that makes previews of scans being digitized (PIL releases the GIL).
_preview_pool = LazyPool(1, "leafstudio-preview")

#: What each setting's undo step is called.
SETTING_NAMES = {
    "dpi": "Resolution",
    "px_per_cm": "Scale",
    "tolerance_mm": "Tolerance",
    "full_resolution": "Full resolution",
}


def _xy(points_rc: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(x, y) = (col, row) of (row, col) points, closed rings left as given."""
    pts = np.asarray(points_rc, dtype=np.float64).reshape(-1, 2)
    return pts[:, 1], pts[:, 0]


def _closed(points_rc: NDArray[np.float64]) -> NDArray[np.float64]:
    pts = np.asarray(points_rc, dtype=np.float64).reshape(-1, 2)
    return np.vstack([pts, pts[:1]]) if len(pts) else pts


def _auto(value: float) -> float | None:
    return None if value <= 0 else value


def settings_text(before: DigitizeSettings, after: DigitizeSettings) -> str:
    """The undo text of a settings change: "Pick leaf", "Change Scale", ..."""
    if before.pick != after.pick:
        return "Pick leaf"
    changed = [
        name
        for field, name in SETTING_NAMES.items()
        if getattr(before, field) != getattr(after, field)
    ]
    return f"Change {' and '.join(changed) or 'digitizing'}"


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
        self._preview_job: tuple[str, Future[ScanPreview]] | None = None
        self._preview_timer = QTimer(self)
        self._preview_timer.setInterval(PREVIEW_POLL_MS)
        self._preview_timer.timeout.connect(self._check_preview)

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
        #: Set scale: two points clicked on the scan and the distance between them.
        self.scale_tool = SetScaleTool(self.plot, self)
        self.scale_tool.scale_chosen.connect(self.set_user_scale)
        #: Hand corrections: brushes, exclusion rectangle, marker drags, outline (a tool bar).
        self.correct_tools = CorrectionTools(self.plot, document, self)
        self.correct_tools.corrected.connect(self.apply_corrections)
        self.correct_tools.started.connect(self._on_correct_started)

        self.spin_dpi = child(self.form, AutoSpinBox, "spin_dpi")
        self.spin_px_per_cm = child(self.form, AutoSpinBox, "spin_px_per_cm")
        self.spin_tolerance = child(self.form, AutoSpinBox, "spin_tolerance")
        # The first step up from "auto" starts at what the digitizer found, not at 1.
        self.spin_px_per_cm.auto_value = self._found_px_per_cm
        self.spin_dpi.auto_value = self._found_dpi
        self.check_full_resolution = child(self.form, QCheckBox, "check_full_resolution")
        self.button_pick = child(self.form, QPushButton, "button_pick")
        self.button_pick.toggled.connect(self._set_picking)
        self.button_rebuild = child(self.form, QPushButton, "button_rebuild")
        self.button_rebuild.clicked.connect(lambda _checked=False: self.rebuild())
        # A changed setting re-runs the digitizer by itself, once the user stops changing it.
        self._rebuild_timer = QTimer(self)
        self._rebuild_timer.setSingleShot(True)
        self._rebuild_timer.setInterval(REBUILD_DELAY_MS)
        self._rebuild_timer.timeout.connect(self._commit_settings)
        for spin in (self.spin_dpi, self.spin_px_per_cm, self.spin_tolerance):
            spin.setKeyboardTracking(False)  # valueChanged on Enter, focus-out or a step
            spin.valueChanged.connect(self._rebuild_timer.start)
        self.check_full_resolution.toggled.connect(self._rebuild_timer.start)
        self.status = child(self.form, QLabel, "status")
        self.warnings = child(self.form, QLabel, "warnings")
        self.table = child(self.form, QTableWidget, "measurements_table")
        copy = QShortcut(QKeySequence.StandardKey.Copy, self.table)
        copy.setContext(Qt.ShortcutContext.WidgetWithChildrenShortcut)
        copy.activated.connect(self.copy_measurements)
        # Compact rows, so the measurements show whole beside the scan (else they scroll).
        rows = self.table.verticalHeader()
        rows.setDefaultSectionSize(self.table.fontMetrics().height() + 6)
        rows.setMinimumSectionSize(self.table.fontMetrics().height() + 2)
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(0, QHeaderView.ResizeMode.ResizeToContents)
        header.setStretchLastSection(True)
        layout_main = self.form.layout()
        if isinstance(layout_main, QVBoxLayout):  # the scan and the table share the room
            layout_main.insertWidget(1, self.correct_tools.bar)
            layout_main.setStretch(0, 5)
            layout_main.setStretch(layout_main.count() - 1, 4)

        document.leaf_changed.connect(self._on_leaf_changed)
        document.settings_changed.connect(self._show_settings)
        builder.started.connect(self._on_build_started)
        builder.failed.connect(self._on_build_failed)
        self._on_leaf_changed()
        self._show_settings()

    # -- document -> view --------------------------------------------------------------------
    def _on_leaf_changed(self) -> None:
        model = self._document.leaf
        shown = self._shown_scan
        self._show_scan(model)
        # The same scan digitized again (a setting, a correction) keeps the user's pan and zoom.
        self._show_landmarks(model, fit=shown is None or self._shown_scan != shown)
        self._show_measurements(model)
        self._show_warnings(model)

    def _show_warnings(self, model: LeafModel | None) -> None:
        """The badge that says the digitizer is unsure of this leaf, and why (else hidden)."""
        doubts = () if model is None else model.warnings
        self.warnings.setVisible(bool(doubts))
        if not doubts:
            self.warnings.clear()
            self.warnings.setToolTip("")
            return
        count = f"{len(doubts)} warning{'s' if len(doubts) > 1 else ''}"
        self.warnings.setText(
            f"⚠ {count}: the leaf may be wrong. It "
            + "; it ".join(w.message for w in doubts)
            + ". Check the outline over the scan."
        )
        self.warnings.setToolTip("\n".join(f"{w.code}: {w.message}" for w in doubts))

    def warning_codes(self) -> list[str]:
        """The codes of the warnings the badge shows (empty when it is hidden)."""
        model = self._document.leaf
        return [] if model is None else [w.code for w in model.warnings]

    def _show_settings(self) -> None:
        """Show the document's digitize settings (without echoing them back as an edit)."""
        settings = self._document.settings
        values = (
            (self.spin_dpi, settings.dpi),
            (self.spin_px_per_cm, settings.px_per_cm),
            (self.spin_tolerance, settings.tolerance_mm),
        )
        for spin, value in values:
            with QSignalBlocker(spin):
                spin.setValue(0.0 if value is None else value)
        with QSignalBlocker(self.check_full_resolution):
            self.check_full_resolution.setChecked(settings.full_resolution)

    def _found_px_per_cm(self) -> float | None:
        leaf = self._document.leaf
        return None if leaf is None else leaf.scale.px_per_cm

    def _found_dpi(self) -> float | None:
        px_per_cm = self._found_px_per_cm()
        return None if px_per_cm is None else px_per_cm * CM_PER_INCH

    def scan_path(self) -> Path | None:
        """The document's scan file, when it exists on disk."""
        scan = self._document.scan
        return scan if scan is not None and scan.is_file() else None

    def _on_build_started(self, path: str) -> None:
        """Show the scan being digitized (a new one: its preview, made on a thread)."""
        if path == self._shown_scan:
            self.status.setText(f"{Path(path).name}: digitizing…")
            return
        self.status.setText(f"{Path(path).name}: digitizing…")
        preview = self._builder.preview_for(Path(path))
        if preview is not None:
            self._set_preview(path, preview)
            return
        self._preview_job = (path, _preview_pool().submit(scan_preview, Path(path)))
        self._preview_timer.start()

    def _check_preview(self) -> None:
        if self._preview_job is None:
            self._preview_timer.stop()
            return
        path, future = self._preview_job
        if not future.done():
            return
        self._preview_job = None
        self._preview_timer.stop()
        if future.exception() is None and self._builder.busy:
            self._set_preview(path, future.result())
            for item in (self.contour, self.polygon, self.petiole):
                item.setData([], [])  # the previous leaf's marks do not belong on this scan
            self.points.setData([])
            self.table.setRowCount(0)

    def _on_build_failed(self, _path: str, _message: str) -> None:
        self._preview_job = None
        self._on_leaf_changed()  # back to the leaf that stays (and its scan, if it was left)

    def _set_preview(self, key: str, preview: ScanPreview) -> None:
        if key != self._shown_scan:
            self.scale_tool.cancel()  # its points were on the scan that is gone
            self.correct_tools.leave()
        rows, cols = preview.full_shape
        self.correct_tools.set_scan_size((rows, cols))
        self.image.setImage(preview.rgb, autoLevels=False, levels=(0, 255))
        # The landmarks are in full-resolution pixels: stretch the preview over that frame.
        self.image.setRect(0.0, 0.0, float(cols), float(rows))
        self._shown_scan = key
        self.plot.enableAutoRange()

    def _show_scan(self, model: LeafModel | None) -> None:
        path = self.scan_path()
        key = str(path) if path is not None else None
        if key == self._shown_scan:
            if path is not None:
                self.status.setText(path.name)  # no longer "digitizing…"
            return
        self.scale_tool.cancel()  # its points were on the scan that is gone
        self.correct_tools.leave()
        self._shown_scan = key
        if path is None:
            self.correct_tools.set_scan_size(None)
            self.image.clear()
            self.status.setText("scan not found" if model is not None else "")
            return
        preview = self._builder.preview_for(path)
        if preview is None:
            try:
                preview = scan_preview(path, MAX_DISPLAY_PX)
            except OSError as error:
                self.correct_tools.set_scan_size(None)
                self.image.clear()
                self.status.setText(f"{path.name}: {error}")
                return
        self._set_preview(key or "", preview)
        self.status.setText(path.name)

    def _show_landmarks(self, model: LeafModel | None, *, fit: bool = True) -> None:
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
        if fit:  # fit the scan now and again as the panel is laid out, until the user zooms
            self.plot.enableAutoRange()

    def measurement_rows(self) -> list[tuple[str, str]]:
        """(name, value with unit) of the current model's measurements."""
        model = self._document.leaf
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
        rows += [("Warning", w.message) for w in model.warnings]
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
        """The settings shown (0 reads as automatic), with the document's pick and corrections."""
        return DigitizeSettings(
            dpi=_auto(self.spin_dpi.value()),
            px_per_cm=_auto(self.spin_px_per_cm.value()),
            tolerance_mm=_auto(self.spin_tolerance.value()),
            pick=self._document.settings.pick,
            full_resolution=self.check_full_resolution.isChecked(),
            corrections=self._document.settings.corrections,
        )

    def settings_for_new_scan(self) -> DigitizeSettings:
        """The settings shown, for a scan opened now (no leaf picked or corrected in it yet)."""
        return dataclasses.replace(self.settings(), pick=None, corrections=None)

    def rebuild(self, pick: tuple[float, float] | None = None) -> bool:
        """Digitize the scan again: with a picked point (an undo step), or as it is set.

        Returns False when there is no scan.
        """
        if self.scan_path() is None:
            self.status.setText("no scan to digitize")
            return False
        if pick is None:
            if not self._commit_settings():
                self._document.request_digitize()
            return True
        before = self._document.settings
        after = dataclasses.replace(self.settings(), pick=pick)
        self._document.set_settings(after, settings_text(before, after))
        return True

    def _commit_settings(self) -> bool:
        """Make the settings shown the document's (one undo step); False if nothing changed."""
        self._rebuild_timer.stop()
        if self.scan_path() is None:
            return False
        before, after = self._document.settings, self.settings()
        return self._document.set_settings(after, settings_text(before, after))

    def start_set_scale(self) -> bool:
        """Start "Set scale": two points clicked on the scan, then their distance.

        Returns False (and says why) when no scan is shown. See :mod:`leafstudio.gui.set_scale`.
        """
        if self.scan_path() is None or self._shown_scan is None:
            self.scale_tool.message.emit("Set scale: open a scan first.", 0)
            return False
        self.button_pick.setChecked(False)
        self.correct_tools.leave()
        self.scale_tool.start()
        return True

    def set_user_scale(self, px_per_cm: float) -> bool:
        """Make `px_per_cm` the scan's scale (source "user"): one undo step, digitized again.

        The settings shown (with the document's pick) are kept, but for the scale: the
        resolution is cleared, the user scale is `px_per_cm`. Returns False when there is no
        scan or nothing changed.
        """
        self._rebuild_timer.stop()
        if self.scan_path() is None:
            return False
        after = dataclasses.replace(self.settings(), px_per_cm=px_per_cm, dpi=None)
        return self._document.set_settings(after, "Set scale")

    def apply_corrections(self, corrections: Corrections, text: str) -> bool:
        """Make `corrections` the scan's hand corrections: one undo step named `text`.

        The settings shown (with the document's pick) are kept; the scan is digitized again
        with every correction. Returns False when there is no scan or nothing changed.
        """
        self._rebuild_timer.stop()
        if self.scan_path() is None:
            return False
        after = dataclasses.replace(self.settings(), corrections=corrections)
        return self._document.set_settings(after, text)

    def _on_correct_started(self) -> None:
        self.button_pick.setChecked(False)  # one kind of click at a time
        self.scale_tool.cancel()

    def cancel_pending(self) -> None:
        """Forget a re-run scheduled by a settings change (the window is closing)."""
        self._rebuild_timer.stop()

    def _set_picking(self, on: bool) -> None:
        self._picking = on
        if on:
            self.scale_tool.cancel()  # one kind of click at a time
            self.correct_tools.leave()

    def _on_click(self, event: object) -> None:
        if not self._picking:
            return
        scene_pos = getattr(event, "scenePos", None)
        if scene_pos is None:
            return
        point: QPointF = self.plot.getViewBox().mapSceneToView(scene_pos())
        self.button_pick.setChecked(False)
        self.rebuild(pick=(point.y(), point.x()))
