"""The main window's file handling: dialog filters, read-only checks, save folder, recent files.

These are the parts of :class:`~leafstudio.gui.main_window.MainWindow` that deal with
paths and QSettings only; :mod:`leafstudio.gui.main_window` re-exports the public names.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QSettings, QStandardPaths
from PySide6.QtWidgets import QFileDialog, QMenu, QWidget

from leafstudio.paths import is_bundled

__all__ = [
    "MAX_RECENT",
    "MODEL_FILTER",
    "MODEL_SUFFIXES",
    "SCAN_FILTER",
    "add_recent_file",
    "ask_open_file",
    "ask_save_file",
    "fill_recent_menu",
    "is_read_only",
    "recent_files",
    "suggested_save_path",
    "user_folder",
]

#: Suffixes opened as leaf models; anything else is treated as a scan.
MODEL_SUFFIXES = (".json",)
SCAN_FILTER = "Scans (*.png *.jpg *.jpeg *.tif *.tiff *.bmp *.webp);;All files (*)"
MODEL_FILTER = "Leaf models (*.json);;All files (*)"
#: Recent files remembered, at most.
MAX_RECENT = 8
_SETTINGS_RECENT = "recent_files"


def is_read_only(path: Path) -> bool:
    """True when `path` must not be overwritten: a bundled file, or one without write permission.

    The permission bits count even for a superuser, who could write anyway: a file the user
    made read-only is treated as one.
    """
    if is_bundled(path):
        return True
    try:
        mode = path.stat().st_mode
    except OSError:
        return False  # not there (yet): saving creates it
    return not (mode & stat.S_IWUSR) or not os.access(path, os.W_OK)


def user_folder() -> Path:
    """Where a new document is suggested to go: the user's Documents folder, or home."""
    documents = QStandardPaths.writableLocation(QStandardPaths.StandardLocation.DocumentsLocation)
    for candidate in (Path(documents) if documents else None, Path.home()):
        if candidate is not None and candidate.is_dir() and os.access(candidate, os.W_OK):
            return candidate
    return Path.cwd()


def suggested_save_path(path: Path | None, scan: Path | None, read_only: bool) -> Path:
    """Where Save As proposes to save a document.

    Parameters
    ----------
    path : Path or None
        The document's file, if it has one.
    scan : Path or None
        The scan the document was digitized from, if any.
    read_only : bool
        True when the document must not be written back to `path`.

    Returns
    -------
    Path
        `path` itself when it may be overwritten; else ``<stem>.json`` (the file's stem,
        ``<scan stem>_leaf`` or ``leaf``) beside a writable, unbundled scan, or in
        :func:`user_folder`.
    """
    if path is not None:
        stem = path.stem
    elif scan is not None:
        stem = f"{scan.stem}_leaf"
    else:
        stem = "leaf"
    if path is not None and not read_only and not is_read_only(path):
        return path
    if scan is not None and not is_bundled(scan) and os.access(scan.parent, os.W_OK):
        folder = scan.parent
    else:
        folder = user_folder()
    return folder / f"{stem}.json"


def ask_open_file(parent: QWidget, title: str, name_filter: str) -> Path | None:
    """An Open file dialog titled `title`; the chosen file, or None when cancelled."""
    name, _ = QFileDialog.getOpenFileName(parent, title, "", name_filter)
    return Path(name) if name else None


def ask_save_file(parent: QWidget, title: str, suggested: str, name_filter: str) -> Path | None:
    """A Save file dialog titled `title`, starting at `suggested`; None when cancelled."""
    name, _ = QFileDialog.getSaveFileName(parent, title, suggested, name_filter)
    return Path(name) if name else None


def recent_files() -> list[str]:
    """Recently opened or saved files (from QSettings), newest first."""
    value = QSettings().value(_SETTINGS_RECENT, [])
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value] if isinstance(value, list) else []


def add_recent_file(path: Path) -> None:
    """Put `path` first in the recent files, keeping at most :data:`MAX_RECENT`."""
    files = [str(path)] + [f for f in recent_files() if f != str(path)]
    settings = QSettings()
    settings.setValue(_SETTINGS_RECENT, files[:MAX_RECENT])
    settings.sync()


def fill_recent_menu(menu: QMenu, open_path: Callable[[Path], object]) -> None:
    """Refill `menu` with the recent files, each opening through `open_path`.

    The menu is disabled when there are none.
    """
    menu.clear()
    for name in recent_files():
        action = menu.addAction(Path(name).name)
        action.setToolTip(name)
        action.setData(name)
        action.triggered.connect(lambda _checked=False, n=name: open_path(Path(n)))
    menu.setEnabled(not menu.isEmpty())
