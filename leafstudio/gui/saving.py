"""The Save / Save As / unsaved-changes flow the leaf's and the plant's windows share.

Each window keeps its own ``save_to`` (what it writes), ``ask_save_path`` (its dialog) and
``suggested_save_path``; these helpers are the steps around them that are the same for both:
Save goes to Save As for a document with no file or a read-only one, Save As adds ``.json``
to a name without a suffix and refuses a read-only or bundled file, a dirty document is not
dropped without asking Save, Discard or Cancel, and the window's title names the file, says
when Save makes a copy and marks unsaved changes.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtWidgets import QMessageBox, QWidget

from leafstudio.gui.files import is_read_only

__all__ = ["ask_before_discarding", "save_or_save_as", "save_to_chosen", "show_document_title"]


def save_or_save_as(
    path: Path | None,
    read_only: bool,
    save_to: Callable[[Path], bool],
    save_as: Callable[[], bool],
) -> bool:
    """Save: to `path` when it may be written, else Save As (a file is asked for).

    Parameters
    ----------
    path : Path or None
        The document's file, if it has one.
    read_only : bool
        True when the document must not be written back to `path`.
    save_to, save_as : callable
        The window's own steps; their result is returned.

    Returns
    -------
    bool
        True when the document was saved.
    """
    if path is None or read_only or is_read_only(path):
        return save_as()
    return save_to(path)


def save_to_chosen(parent: QWidget, chosen: Path | None, save_to: Callable[[Path], bool]) -> bool:
    """Save As, once the dialog answered: `chosen` (``.json`` added without a suffix).

    Parameters
    ----------
    parent : QWidget
        The window (a refusal's message box belongs to it).
    chosen : Path or None
        The dialog's answer; None (cancelled) saves nothing.
    save_to : callable
        Writes the document to a path; its result is returned.

    Returns
    -------
    bool
        False when cancelled, or for a read-only or bundled file (refused with a warning,
        nothing written); else what `save_to` returns.
    """
    if chosen is None:
        return False
    path = chosen if chosen.suffix else chosen.with_suffix(".json")
    if is_read_only(path):
        QMessageBox.warning(
            parent,
            "LeafStudio",
            f"Could not save {path}:\n\nthe file is read-only or part of LeafStudio; "
            "choose another name.",
        )
        return False
    return save_to(path)


def ask_before_discarding(
    parent: QWidget, dirty: bool, what: str, save: Callable[[], bool]
) -> bool:
    """Ask before unsaved changes are lost (Save, Discard, Cancel); True when fine to go on.

    Parameters
    ----------
    parent : QWidget
        The window asking.
    dirty : bool
        Whether the document has unsaved changes (False: nothing is asked).
    what : str
        The document as the question names it (``"The leaf"``, ``"The plant"``).
    save : callable
        Save (the answer Save): its result is returned.

    Returns
    -------
    bool
        True when clean, discarded or saved; False when cancelled or the save failed.
    """
    if not dirty:
        return True
    answer = QMessageBox.question(
        parent,
        "LeafStudio",
        f"{what} has unsaved changes. Save them first?",
        QMessageBox.StandardButton.Save
        | QMessageBox.StandardButton.Discard
        | QMessageBox.StandardButton.Cancel,
        QMessageBox.StandardButton.Save,
    )
    if answer == QMessageBox.StandardButton.Save:
        return save()
    return answer == QMessageBox.StandardButton.Discard


def show_document_title(
    window: QWidget, path: Path | None, read_only: bool, dirty: bool, *, untitled: str, app: str
) -> None:
    """Title `window` after its document: ``"NAME[*] — APP"``, modified when `dirty`.

    Parameters
    ----------
    window : QWidget
        The document's window.
    path : Path or None
        The document's file (None: `untitled` names it).
    read_only : bool
        True when Save makes a copy (the title says so).
    dirty : bool
        Whether there are unsaved changes (Qt shows the ``[*]`` then).
    untitled, app : str
        The name of a document without a file; the application's name after the dash.
    """
    name = path.name if path is not None else untitled
    if path is not None and read_only:
        name += " (read-only: Save makes a copy)"
    window.setWindowTitle(f"{name}[*] — {app}")
    window.setWindowModified(dirty)
