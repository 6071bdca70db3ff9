"""Builds leaf models from scans in the worker process, so the window keeps animating."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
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
        #: The last texture the worker sent, under its key (it is not sent twice).
        self._texture: tuple[str, NDArray[np.uint8]] | None = None
        self._request: tuple[Path, DigitizeSettings] | None = None

    def preview_for(self, path: Path) -> ScanPreview | None:
        """The display preview the last build made of `path`, if it was that scan."""
        if self._preview is not None and self._preview[0] == str(path):
            return self._preview[1]
        return None

    def _on_finished(self, result: object, path: str) -> None:
        if not isinstance(result, BuiltScan):
            return
        if result.preview is not None:
            self._preview = (path, result.preview)
        if result.texture_sent:
            model = _owning_texture(result.model)
            self._texture = (result.texture_key, model.texture_rgba)
        elif self._texture is not None and self._texture[0] == result.texture_key:
            model = result.with_texture(self._texture[1])
        else:  # (cannot happen: the key sent was this builder's) build it again, whole
            self._texture = None
            if self._request is not None:
                self._start(*self._request)
            return
        self.built.emit(model, path)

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
        :attr:`new_document` for whoever takes the result. The scan's preview is made again
        only then (or when there is none of it): a re-run keeps the one shown.
        """
        if settings is not None:
            self.settings = settings
        self.new_document = new_document
        self._start(Path(path), self.settings)

    def _start(self, path: Path, settings: DigitizeSettings) -> None:
        self._request = (path, settings)
        with_preview = self.new_document or self.preview_for(path) is None
        key = "" if self._texture is None else self._texture[0]
        self._runner.run(str(path), build_task, path, settings, with_preview, key)

    def wait(self, msecs: int = -1) -> bool:
        """Block until every build has finished (for shutdown and tests)."""
        return self._runner.wait(msecs)


def _owning_texture(model: LeafModel) -> LeafModel:
    """`model` as unpickled, given a read-only texture of its own (one copy).

    An unpickled model's texture is a writeable view of the pickle's buffer; a model made
    again with the texture it owns (:meth:`BuiltScan.with_texture`) then shares it.
    """
    rgba = model.texture_rgba
    if not rgba.flags.writeable and rgba.base is None:
        return model
    return dataclasses.replace(model, texture_rgba=rgba)  # (LeafModel copies it)


def is_leaf_model(model: object) -> bool:
    """True for a :class:`LeafModel` (a helper for signal payloads typed ``object``)."""
    return isinstance(model, LeafModel)
