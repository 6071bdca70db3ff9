"""The Help menu: the documentation link, the About box, About Qt."""

from __future__ import annotations

import tomllib
import warnings as warnings_module
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from PySide6.QtCore import Qt, QUrl
from PySide6.QtGui import QAction, QDesktopServices, QKeySequence
from PySide6.QtWidgets import QApplication, QLabel, QMenu
from pytestqt.qtbot import QtBot

import leafstudio
from leafstudio.gui.about import (
    AboutDialog,
    about_html,
    about_text,
    docs_url,
    homepage_from_metadata,
)
from leafstudio.gui.main_window import MainWindow
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.gui

SAMPLE_MODEL = samples_dir() / "cornus_sample_leaf.json"
REPO_ROOT = Path(leafstudio.__file__).resolve().parent.parent
PAPER_TITLE = "Research on natural movement simulation of leaf based on noise"


class UrlRecorder:
    """Stands in for QDesktopServices.openUrl: records the URL, launches nothing."""

    def __init__(self) -> None:
        self.urls: list[QUrl] = []

    def __call__(self, url: QUrl) -> bool:
        self.urls.append(QUrl(url))
        return True


@pytest.fixture
def opened(monkeypatch: pytest.MonkeyPatch) -> UrlRecorder:
    recorder = UrlRecorder()
    monkeypatch.setattr(QDesktopServices, "openUrl", recorder)
    return recorder


@pytest.fixture
def window(window: Any, warnings: Any, opened: UrlRecorder) -> Iterator[Any]:
    """The shared window (tests/gui/conftest.py), with no browser opened and no warning."""
    yield window
    assert warnings.calls == []


def action(win: MainWindow, name: str) -> QAction:
    found = win.findChild(QAction, name)
    assert found is not None, name
    return found


def test_help_is_the_last_menu_with_docs_and_about(window: MainWindow) -> None:
    menus = [a.menu() for a in window.menuBar().actions() if a.menu() is not None]
    last = menus[-1]
    assert isinstance(last, QMenu)
    assert last.objectName() == "menu_help"
    assert last.title() == "&Help"
    names = [a.objectName() for a in last.actions() if not a.isSeparator()]
    assert names[:2] == ["action_docs", "action_about"]
    assert "action_about_qt" in names
    docs = action(window, "action_docs")
    assert QKeySequence("F1") in docs.shortcuts()
    assert docs.isEnabled()
    # On the window too, so F1 works wherever the focus is.
    for name in ("action_docs", "action_about", "action_about_qt"):
        assert action(window, name) in window.actions()


def test_about_text_names_version_licence_and_paper() -> None:
    text = about_text()
    assert f"LeafStudio {leafstudio.__version__}" in text
    assert "MIT" in text
    assert PAPER_TITLE in text
    assert "Lin Yanmei & He Dongjian" in text
    assert "Journal of Northwest A&F University, 2007" in text
    for library in ("Qt", "PySide6", "numpy", "OpenCV", "moderngl"):
        assert library in text
    assert "not installed" not in text  # every one of them is, in the test environment


def test_the_licence_is_the_one_pyproject_declares() -> None:
    pyproject = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert pyproject["project"]["license"] == {"text": "MIT"}
    assert pyproject["project"]["version"] == leafstudio.__version__


def test_about_html_escapes_and_links_the_docs() -> None:
    url = QUrl("https://example.invalid/docs?a=1&b=2")
    rich = about_html(url)
    assert "A&amp;F" in rich
    assert 'href="https://example.invalid/docs?a=1&amp;b=2"' in rich


def test_about_action_opens_a_dialog_with_the_version(qtbot: QtBot, window: MainWindow) -> None:
    action(window, "action_about").trigger()  # returns at once: the box is open()ed
    dialog = window.findChild(AboutDialog)
    assert dialog is not None
    qtbot.waitExposed(dialog)
    assert dialog.isVisible()
    assert dialog.isModal()
    label = dialog.findChild(QLabel, "label_about")
    assert label is not None
    assert leafstudio.__version__ in label.text()
    assert "MIT" in label.text()
    assert docs_url().toString(QUrl.ComponentFormattingOption.FullyEncoded) in label.text()
    # A second trigger raises the same box rather than stacking another.
    action(window, "action_about").trigger()
    assert window.findChildren(AboutDialog) == [dialog]
    dialog.reject()
    assert not dialog.isVisible()
    qtbot.waitUntil(lambda: not window.findChildren(AboutDialog))  # deleted on close


def test_docs_url_is_a_local_file_in_a_checkout() -> None:
    url = docs_url()
    assert url.isValid()
    assert url.isLocalFile()
    path = Path(url.toLocalFile())
    assert path.exists()
    assert path.is_relative_to(REPO_ROOT)


def test_docs_url_falls_back_to_packaged_readme(tmp_path: Path) -> None:
    package = tmp_path / "site-packages" / "leafstudio"
    (package / "_data").mkdir(parents=True)
    assert docs_url(package, distribution="no-such-distribution-xyz").isEmpty()
    readme = package / "_data" / "README.md"
    readme.write_text("# LeafStudio\n", encoding="utf-8")
    url = docs_url(package, distribution="no-such-distribution-xyz")
    assert url.isLocalFile()
    assert Path(url.toLocalFile()) == readme.resolve()


def test_homepage_from_metadata_prefers_documentation() -> None:
    urls = ["Source, https://src.example", "Documentation, https://docs.example"]
    assert homepage_from_metadata(urls, "https://home.example") == "https://docs.example"
    assert homepage_from_metadata(["Bug Tracker, https://bugs.example"], None) == (
        "https://bugs.example"
    )
    assert homepage_from_metadata([], "https://home.example") == "https://home.example"
    assert homepage_from_metadata([], "UNKNOWN") is None
    assert homepage_from_metadata([], None) is None


def test_docs_action_opens_docs_url(window: MainWindow, opened: UrlRecorder) -> None:
    action(window, "action_docs").trigger()
    assert opened.urls == [docs_url()]


def test_f1_opens_the_docs_from_anywhere_in_the_window(
    qtbot: QtBot, window: MainWindow, opened: UrlRecorder
) -> None:
    # Xvfb has no window manager to activate windows, and shortcuts need an active one.
    with warnings_module.catch_warnings():
        warnings_module.simplefilter("ignore", DeprecationWarning)
        QApplication.setActiveWindow(window)
    window.view3d.setFocus()
    qtbot.keyClick(window.view3d, Qt.Key.Key_F1)
    assert opened.urls == [docs_url()]
    spin = window.params_panel.bindings["helix_coupling"].spin  # a docked panel's editor
    assert spin is not None
    spin.setFocus()
    qtbot.keyClick(spin.lineEdit(), Qt.Key.Key_F1)
    assert opened.urls == [docs_url(), docs_url()]
