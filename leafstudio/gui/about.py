"""The Help menu: LeafStudio's documentation, the About box and Qt's own About box.

:func:`install_help_menu` adds the menu to a main window. What the menu shows is decided by
two plain functions that tests call directly: :func:`docs_url` (where the documentation is)
and :func:`about_text` (what the About box says).
"""

from __future__ import annotations

import html
import importlib
import importlib.metadata
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Final

import numpy as np
import PySide6
from PySide6.QtCore import Qt, QUrl, qVersion
from PySide6.QtGui import QAction, QDesktopServices, QKeySequence
from PySide6.QtWidgets import (
    QApplication,
    QDialog,
    QDialogButtonBox,
    QLabel,
    QMainWindow,
    QMenu,
    QVBoxLayout,
    QWidget,
)

import leafstudio

__all__ = [
    "AboutDialog",
    "about_html",
    "about_text",
    "docs_url",
    "homepage_from_metadata",
    "install_help_menu",
    "show_about",
]

APP_NAME: Final = "LeafStudio"
#: The distribution whose metadata names the project's homepage.
DISTRIBUTION: Final = "leafstudio"
#: As ``license`` in pyproject.toml says.
LICENCE: Final = "MIT"
SUMMARY: Final = "Turns a scanned leaf into a 3D leaf that moves naturally in the wind."
PAPER: Final = (
    'Lin Yanmei & He Dongjian, "Research on natural movement simulation of leaf based on '
    'noise", Journal of Northwest A&F University, 2007'
)

_PACKAGE_DIR: Final[Path] = Path(leafstudio.__file__).resolve().parent

#: Project-URL labels, best first, normalised as PEP 753 does (lower case, no punctuation).
_URL_LABELS: Final = ("documentation", "docs", "homepage", "home", "source", "repository")


def _normalised_label(label: str) -> str:
    return re.sub(r"[^a-z0-9]", "", label.lower())


def homepage_from_metadata(project_urls: Iterable[str], home_page: str | None) -> str | None:
    """Pick the project's documentation or homepage from its core metadata.

    Parameters
    ----------
    project_urls : iterable of str
        The ``Project-URL`` fields, each ``"Label, URL"``.
    home_page : str or None
        The legacy ``Home-page`` field.

    Returns
    -------
    str or None
        The URL labelled as documentation, else homepage, else source (see
        ``_URL_LABELS``), else the first ``Project-URL``, else `home_page`; None when there
        is none of them.

    Examples
    --------
    >>> homepage_from_metadata(["Source, https://a.example", "Docs, https://b.example"], None)
    'https://b.example'

    """
    labelled: dict[str, str] = {}
    first: str | None = None
    for field in project_urls:
        label, sep, url = field.partition(",")
        url = url.strip() if sep else label.strip()
        if not url:
            continue
        labelled.setdefault(_normalised_label(label) if sep else "", url)
        first = first or url
    for label in _URL_LABELS:
        if label in labelled:
            return labelled[label]
    if first is not None:
        return first
    if home_page and home_page.strip() and home_page.strip().upper() != "UNKNOWN":
        return home_page.strip()
    return None


def _installed_homepage(distribution: str) -> str | None:
    """Return the homepage named in an installed distribution's metadata, if any."""
    try:
        meta = importlib.metadata.metadata(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None
    home_pages = meta.get_all("Home-page") or [None]
    return homepage_from_metadata(meta.get_all("Project-URL") or [], home_pages[0])


def docs_url(package_dir: Path | None = None, distribution: str = DISTRIBUTION) -> QUrl:
    """Say where LeafStudio's documentation is.

    Tried in this order, the same two layouts as :mod:`leafstudio.paths`:

    1. **Source checkout** (the package's parent holds ``pyproject.toml``):
       ``docs/README.md``, else the ``README.md`` at the repository root (it links every
       page of ``docs/``), else the ``docs/`` folder itself.
    2. **Installed package**: the documentation or homepage URL of the distribution's
       metadata (``Project-URL``, ``Home-page``), else a ``README.md`` shipped in the
       package data (``leafstudio/_data/``).

    Parameters
    ----------
    package_dir : pathlib.Path, optional
        The ``leafstudio`` package folder; by default the one imported.
    distribution : str, optional
        The distribution whose metadata is read.

    Returns
    -------
    QUrl
        A ``file:`` URL or the homepage; an empty (invalid) QUrl when nothing was found.

    """
    package = (package_dir or _PACKAGE_DIR).resolve()
    root = package.parent
    if (root / "pyproject.toml").is_file():
        docs = root / "docs"
        for candidate in (docs / "README.md", root / "README.md"):
            if candidate.is_file():
                return QUrl.fromLocalFile(str(candidate))
        if docs.is_dir():
            return QUrl.fromLocalFile(str(docs))
    homepage = _installed_homepage(distribution)
    if homepage is not None:
        url = QUrl(homepage)
        if url.isValid() and not url.isRelative():
            return url
    data = package / "_data"
    for candidate in (data / "docs" / "README.md", data / "README.md"):
        if candidate.is_file():
            return QUrl.fromLocalFile(str(candidate))
    return QUrl()


def _module_version(name: str) -> str:
    """Import a module (lazily: OpenCV is slow to load) and return its ``__version__``."""
    try:
        module = importlib.import_module(name)
    except ImportError:
        return "not installed"
    return str(getattr(module, "__version__", "unknown"))


def _component_versions() -> list[tuple[str, str]]:
    return [
        ("Qt", qVersion()),
        ("PySide6", PySide6.__version__),
        ("numpy", np.__version__),
        ("OpenCV", _module_version("cv2")),
        ("moderngl", _module_version("moderngl")),
    ]


def _docs_location(url: QUrl) -> str:
    if not url.isValid() or url.isEmpty():
        return "not found"
    return url.toLocalFile() if url.isLocalFile() else url.toString()


def about_text(url: QUrl | None = None) -> str:
    """Return what the About box says, as plain text.

    Parameters
    ----------
    url : QUrl, optional
        The documentation's location; by default :func:`docs_url`.

    Returns
    -------
    str
        The application's name and version, what it does, the paper it implements, its
        licence, the versions of the libraries it runs on and where the documentation is.

    """
    versions = ", ".join(f"{name} {version}" for name, version in _component_versions())
    return "\n".join(
        [
            f"{APP_NAME} {leafstudio.__version__}",
            SUMMARY,
            f"It implements {PAPER}.",
            f"Licence: {LICENCE}",
            f"Built on {versions}",
            f"Documentation: {_docs_location(docs_url() if url is None else url)}",
        ]
    )


def about_html(url: QUrl | None = None) -> str:
    """Return the About box's rich text: :func:`about_text` with a clickable docs link.

    Parameters
    ----------
    url : QUrl, optional
        The documentation's location; by default :func:`docs_url`.

    Returns
    -------
    str
        Qt rich text (an HTML subset).

    """
    url = docs_url() if url is None else url
    *lines, _docs_line = about_text(url).split("\n")
    title, *rest = lines
    paragraphs = [f"<h3>{html.escape(title)}</h3>"]
    paragraphs += [f"<p>{html.escape(line)}</p>" for line in rest]
    if url.isValid() and not url.isEmpty():
        href = html.escape(url.toString(QUrl.ComponentFormattingOption.FullyEncoded), quote=True)
        label = html.escape(_docs_location(url))
        paragraphs.append(f'<p>Documentation: <a href="{href}">{label}</a></p>')
    else:
        paragraphs.append("<p>Documentation: not found</p>")
    return "\n".join(paragraphs)


class AboutDialog(QDialog):
    """LeafStudio's About box: :func:`about_html` and a Close button.

    Parameters
    ----------
    parent : QWidget, optional
        Qt parent; the dialog is modal to its window when opened with ``open()``.

    """

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setObjectName("dialog_about")
        self.setWindowTitle(f"About {APP_NAME}")
        self.label = QLabel(about_html())
        self.label.setObjectName("label_about")
        self.label.setTextFormat(Qt.TextFormat.RichText)
        self.label.setWordWrap(True)
        self.label.setOpenExternalLinks(True)  # through QDesktopServices.openUrl
        self.label.setTextInteractionFlags(Qt.TextInteractionFlag.TextBrowserInteraction)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.reject)
        layout = QVBoxLayout(self)
        layout.addWidget(self.label)
        layout.addWidget(buttons)
        self.setMinimumWidth(460)


def show_about(parent: QWidget) -> AboutDialog:
    """Open the About box without blocking, or raise the one already open.

    Parameters
    ----------
    parent : QWidget
        The window the box belongs to.

    Returns
    -------
    AboutDialog
        The dialog, opened with ``open()`` (window-modal, returns at once); it is deleted
        when closed.

    """
    for existing in parent.findChildren(AboutDialog):
        if existing.isVisible():
            existing.raise_()
            existing.activateWindow()
            return existing
    dialog = AboutDialog(parent)
    dialog.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
    dialog.open()
    return dialog


def _open_docs(window: QMainWindow) -> None:
    url = docs_url()
    if not QDesktopServices.openUrl(url):
        window.statusBar().showMessage(f"Could not open the documentation: {url.toString()}", 6000)


def install_help_menu(window: QMainWindow) -> QMenu:
    """Add the Help menu at the end of a window's menu bar.

    Its actions are also added to the window itself, so their shortcuts (F1 for the
    documentation) work wherever the focus is in it.

    Parameters
    ----------
    window : QMainWindow
        The window; its menu bar gets the menu.

    Returns
    -------
    QMenu
        The menu, object name ``menu_help``, with the actions ``action_docs``,
        ``action_about`` and ``action_about_qt``.

    """
    menu = window.menuBar().addMenu("&Help")
    menu.setObjectName("menu_help")

    action_docs = QAction(f"{APP_NAME} &Documentation", window)
    action_docs.setObjectName("action_docs")
    shortcuts = QKeySequence.keyBindings(QKeySequence.StandardKey.HelpContents)
    if QKeySequence("F1") not in shortcuts:
        shortcuts.append(QKeySequence("F1"))
    action_docs.setShortcuts(shortcuts)
    action_docs.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
    action_docs.setStatusTip("Open LeafStudio's documentation")
    action_docs.setEnabled(docs_url().isValid())
    action_docs.triggered.connect(lambda: _open_docs(window))

    action_about = QAction(f"&About {APP_NAME}", window)
    action_about.setObjectName("action_about")
    action_about.setMenuRole(QAction.MenuRole.AboutRole)
    action_about.setStatusTip("Version, licence and the paper LeafStudio implements")
    action_about.triggered.connect(lambda: show_about(window))

    action_about_qt = QAction("About &Qt", window)
    action_about_qt.setObjectName("action_about_qt")
    action_about_qt.setMenuRole(QAction.MenuRole.AboutQtRole)
    action_about_qt.triggered.connect(lambda: QApplication.aboutQt())

    menu.addAction(action_docs)
    menu.addSeparator()
    menu.addAction(action_about)
    menu.addAction(action_about_qt)
    window.addActions([action_docs, action_about, action_about_qt])
    return menu
