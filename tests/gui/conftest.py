"""Qt fixtures for ``tests/gui``: real windows on Xvfb, OpenGL 3.3 core, isolated settings.

* The default ``QSurfaceFormat`` (OpenGL 3.3 core, 24-bit depth) is set in
  :func:`pytest_configure`, i.e. before pytest-qt's ``qapp`` fixture creates the
  ``QApplication``; Qt ignores a default format set after that.
* ``QT_QPA_PLATFORM=offscreen`` is dropped (with a warning): that platform gives a
  ``QOpenGLWidget`` no OpenGL context here. pytest-xvfb starts Xvfb and sets
  ``DISPLAY`` instead.
  Without any display the GUI tests are skipped rather than letting Qt abort the
  whole run, unless ``LEAFSTUDIO_REQUIRE_GL=1`` (set by ``.ci/run``) makes that an
  error.
* Every test gets its own ``QSettings`` store under ``tmp_path`` and test
  organisation/application names, so nothing reads or writes a developer's real
  preferences (after mne-qt-browser's ``_isolated_qsettings``).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from PySide6.QtCore import QCoreApplication, QSettings, Qt
from PySide6.QtGui import QSurfaceFormat
from PySide6.QtWidgets import QApplication, QMessageBox
from pytest_xvfb import Xvfb
from pytestqt.qtbot import QtBot

GL_VERSION = (3, 3)
REQUIRE_GL_ENV = "LEAFSTUDIO_REQUIRE_GL"
TEST_ORGANIZATION = "LeafStudioTests"
TEST_DOMAIN = "tests.leafstudio.invalid"
TEST_APPLICATION = "LeafStudioTest"


def gl_surface_format() -> QSurfaceFormat:
    """The surface format the application will ask for: OpenGL 3.3 core profile."""
    fmt = QSurfaceFormat()
    fmt.setRenderableType(QSurfaceFormat.RenderableType.OpenGL)
    fmt.setVersion(*GL_VERSION)
    fmt.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    fmt.setDepthBufferSize(24)
    fmt.setStencilBufferSize(8)
    return fmt


def pytest_configure(config: pytest.Config) -> None:
    if os.environ.get("QT_QPA_PLATFORM", "").startswith("offscreen"):
        del os.environ["QT_QPA_PLATFORM"]
        config.issue_config_time_warning(
            pytest.PytestConfigWarning(
                "ignoring QT_QPA_PLATFORM=offscreen for tests/gui: that platform gives "
                "QOpenGLWidget no OpenGL context; the GUI tests use pytest-xvfb's display"
            ),
            stacklevel=2,
        )
    if QCoreApplication.instance() is not None:
        raise pytest.UsageError(
            "a QApplication already exists before tests/gui/conftest.py could set the default "
            "OpenGL surface format; something created it at import time"
        )
    QSurfaceFormat.setDefaultFormat(gl_surface_format())
    # Recommended for QOpenGLWidget: one share group for every top-level window.
    QCoreApplication.setAttribute(Qt.ApplicationAttribute.AA_ShareOpenGLContexts)
    # Containers and CI often lack XDG_RUNTIME_DIR; Qt then prints "QStandardPaths:
    # XDG_RUNTIME_DIR not set" whenever something asks for the runtime location.
    if not os.environ.get("XDG_RUNTIME_DIR"):
        runtime_dir = tempfile.mkdtemp(prefix="leafstudio-xdg-runtime-")  # mode 0700
        atexit.register(shutil.rmtree, runtime_dir, ignore_errors=True)
        os.environ["XDG_RUNTIME_DIR"] = runtime_dir


@pytest.fixture(scope="session", autouse=True)
def _require_display(xvfb: Xvfb | None) -> None:
    """Skip (or, under CI, fail) the GUI tests when there is no display to open windows on."""
    if xvfb is not None and xvfb.colordepth < 24:
        pytest.fail(
            f"Xvfb runs at {xvfb.colordepth}-bit colour (pytest-xvfb's default is 16): Mesa's GLX "
            "then cannot make a QOpenGLWidget's context current. Set xvfb_colordepth = 24 in "
            "[tool.pytest.ini_options] (or pass -o xvfb_colordepth=24)."
        )
    if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
        return
    reason = "no DISPLAY for the GUI tests: install the 'xvfb' package so pytest-xvfb can start one"
    if os.environ.get(REQUIRE_GL_ENV, "") not in ("", "0"):
        pytest.fail(f"{reason} [{REQUIRE_GL_ENV} is set, so this is an error]")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def qapp_cls(_require_display: None) -> type[QApplication]:
    """pytest-qt's hook for the application class, used here to order the display check first.

    Creating a ``QApplication`` with no display makes Qt abort the whole process, so
    ``qapp`` must not be set up before :func:`_require_display` has had its say.
    """
    return QApplication


@pytest.fixture(autouse=True)
def _isolated_qsettings(
    qapp: QApplication, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> Iterator[Path]:
    """Point every ``QSettings`` of this test at a fresh folder under ``tmp_path``.

    Requests ``qapp`` so the application exists first: pytest-qt renames it when it
    creates it, which would otherwise undo the test names set here.
    """
    settings_dir = tmp_path / "qsettings"
    settings_dir.mkdir()
    monkeypatch.setenv("XDG_CONFIG_HOME", str(settings_dir))

    previous_names = (
        QCoreApplication.organizationName(),
        QCoreApplication.organizationDomain(),
        QCoreApplication.applicationName(),
    )
    QCoreApplication.setOrganizationName(TEST_ORGANIZATION)
    QCoreApplication.setOrganizationDomain(TEST_DOMAIN)
    QCoreApplication.setApplicationName(TEST_APPLICATION)
    QSettings.setDefaultFormat(QSettings.Format.IniFormat)
    # On Unix NativeFormat is also an INI file, but it has its own path table entry.
    for fmt in (QSettings.Format.NativeFormat, QSettings.Format.IniFormat):
        QSettings.setPath(fmt, QSettings.Scope.UserScope, str(settings_dir / "user"))
        QSettings.setPath(fmt, QSettings.Scope.SystemScope, str(settings_dir / "system"))

    for probe in (QSettings(), QSettings(TEST_ORGANIZATION, TEST_APPLICATION)):
        assert Path(probe.fileName()).is_relative_to(settings_dir), (
            f"QSettings isolation failed ({probe.fileName()}); refusing to touch real settings"
        )
    yield settings_dir

    organization, domain, application = previous_names
    QCoreApplication.setOrganizationName(organization)
    QCoreApplication.setOrganizationDomain(domain)
    QCoreApplication.setApplicationName(application)


class Recorder:
    """Stands in for QMessageBox's static functions: records, never blocks."""

    def __init__(self, answer: QMessageBox.StandardButton) -> None:
        self.calls: list[str] = []
        self.answer = answer

    def __call__(self, _parent: object, _title: str, text: str, *_args: object) -> object:
        self.calls.append(text)
        return self.answer


@pytest.fixture
def warnings(monkeypatch: pytest.MonkeyPatch) -> Recorder:
    """QMessageBox.warning, recorded (answered Ok)."""
    recorder = Recorder(QMessageBox.StandardButton.Ok)
    monkeypatch.setattr(QMessageBox, "warning", recorder)
    return recorder


@pytest.fixture
def questions(monkeypatch: pytest.MonkeyPatch) -> Recorder:
    """QMessageBox.question, recorded (answered Discard)."""
    recorder = Recorder(QMessageBox.StandardButton.Discard)
    monkeypatch.setattr(QMessageBox, "question", recorder)
    return recorder


@pytest.fixture
def window(qtbot: QtBot, warnings: Recorder, questions: Recorder) -> Iterator[Any]:
    """The main window on the bundled sample, shown, its first frame drawn."""
    from leafstudio.gui.main_window import MainWindow
    from leafstudio.paths import samples_dir

    win = MainWindow()
    qtbot.addWidget(win)
    assert win.open_path(samples_dir() / "cornus_sample_leaf.json")
    win.wait_loaded()
    win.show()
    qtbot.waitExposed(win)
    qtbot.waitUntil(lambda: win.view3d.frames_drawn > 0, timeout=10_000)
    yield win
    win.builder.wait(30_000)
    win.clock.pause()
    questions.answer = QMessageBox.StandardButton.Discard  # close without blocking
    win.close()
