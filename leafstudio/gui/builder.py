"""Builds leaf models from scans in the worker process, so the window keeps animating."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject, Signal

from leafstudio.gui.tasks import BuiltScan, DigitizeSettings, ScanPreview, build_task
from leafstudio.gui.worker import TaskRunner
from leafstudio.model import LeafModel

__all__ = ["DigitizeSettings", "ScanBuilder", "is_leaf_model"]


class ScanBuilder(QObject):
    """Runs :func:`leafstudio.digitize.build.build_leaf` in the worker process.

    Only the newest build's result is reported: starting a build makes older ones stale.

    Signals
    -------
    started(str)
        A build of the scan began.
    progress(float, str)
        Fraction done and the stage, from the newest build.
    built(object, str)
        The LeafModel and the scan it came from (made with :attr:`settings`).
    failed(str, str)
        The scan and the one-line reason.
    """

    started = Signal(str)
    progress = Signal(float, str)
    built = Signal(object, str)
    failed = Signal(str, str)

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self._runner = TaskRunner(parent=self)
        self._runner.started.connect(self.started)
        self._runner.progress.connect(self.progress)
        self._runner.finished.connect(self._on_finished)
        self._runner.failed.connect(self.failed)
        self.settings = DigitizeSettings()
        #: True when the newest build opens its scan as a new document (not a re-run).
        self.new_document = False
        self._preview: tuple[str, ScanPreview] | None = None

    def preview_for(self, path: Path) -> ScanPreview | None:
        """The display preview the last build made of `path`, if it was that scan."""
        if self._preview is not None and self._preview[0] == str(path):
            return self._preview[1]
        return None

    def _on_finished(self, result: object, path: str) -> None:
        if isinstance(result, BuiltScan):
            if result.preview is not None:
                self._preview = (path, result.preview)
            self.built.emit(result.model, path)

    @property
    def busy(self) -> bool:
        """True while the newest build has not reported."""
        return self._runner.busy

    def build(
        self, path: Path, settings: DigitizeSettings | None = None, *, new_document: bool = False
    ) -> None:
        """Start building the leaf in `path` (results arrive through the signals).

        The digitizer makes geometry only: the motion parameters stay the window's.
        `new_document` says the scan is being opened (not digitized again); it is kept in
        :attr:`new_document` for whoever takes the result.
        """
        if settings is not None:
            self.settings = settings
        self.new_document = new_document
        self._runner.run(str(path), build_task, Path(path), self.settings)

    def wait(self, msecs: int = -1) -> bool:
        """Block until every build has finished (for shutdown and tests)."""
        return self._runner.wait(msecs)


def is_leaf_model(model: object) -> bool:
    """True for a :class:`LeafModel` (a helper for signal payloads typed ``object``)."""
    return isinstance(model, LeafModel)
