"""The scans of a batch: files, folders and globs expanded; one model name for each scan.

Naming rule (``model`` column of the CSV): a scan's models are named after its path relative
to the common folder of all the batch's scans, without its suffix, folders joined by ``__``
(``a/leaf.jpg`` -> ``a__leaf``); a batch from one folder keeps the plain stems. When two scans
still get one name (``leaf.jpg`` and ``leaf.png``, or ``a__leaf.jpg`` beside ``a/leaf.jpg``),
every one after the first (in batch order) gets ``-`` and 8 hex digits of the sha256 of its
relative path added, so no model overwrites another's.
"""

from __future__ import annotations

import glob
import hashlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = ["IMAGE_SUFFIXES", "Inputs", "expand_inputs", "model_stems"]

#: The suffixes (lower case) of the files a folder or a glob contributes to a batch.
IMAGE_SUFFIXES = frozenset({".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp"})

_GLOB_CHARS = frozenset("*?[")


@dataclass(frozen=True)
class Inputs:
    """The scans of a batch in order (no path twice) and the arguments that gave none."""

    scans: list[str]
    #: ``(argument, one-line reason)`` for each folder or glob that holds no image file.
    problems: list[tuple[str, str]]


def _is_image(path: Path) -> bool:
    return path.suffix.lower() in IMAGE_SUFFIXES and not path.name.startswith(".")


def _folder_images(folder: Path, recursive: bool) -> list[str]:
    """The image files in `folder` (and below it, if `recursive`), sorted by path."""
    found: list[str] = []
    if recursive:
        for root, dirs, files in os.walk(folder):
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
            found.extend(str(Path(root) / f) for f in files if _is_image(Path(root) / f))
    else:
        found = [str(p) for p in folder.iterdir() if p.is_file() and _is_image(p)]
    return sorted(found, key=lambda p: Path(p).parts)


def _expanded(argument: str, recursive: bool) -> tuple[list[str], str | None]:
    """The scans one argument names, and why it names none (None when it names some)."""
    path = Path(argument)
    if path.is_dir():
        found = _folder_images(path, recursive)
        hint = "" if recursive else " (--recursive looks in its subfolders)"
        return found, None if found else f"{argument}: folder holds no image file{hint}"
    if not path.exists() and _GLOB_CHARS & set(argument):
        matches = glob.glob(argument, recursive=True)
        found = sorted(
            (m for m in matches if Path(m).is_file() and _is_image(Path(m))),
            key=lambda p: Path(p).parts,
        )
        return found, None if found else f"{argument}: matches no image file"
    return [argument], None  # a file (or a missing one: reading it says so)


def expand_inputs(arguments: Sequence[str], *, recursive: bool = False) -> Inputs:
    """The scans `arguments` name, in order, each path once.

    Parameters
    ----------
    arguments : sequence of str
        Files (taken whatever their suffix: a file that is not an image fails when read),
        folders (their image files, by suffix: :data:`IMAGE_SUFFIXES`; hidden files left out)
        and globs (``*``, ``?``, ``[...]``, and ``**`` for any depth of folders) that name no
        existing file.
    recursive : bool, keyword-only
        Folders contribute the image files of their subfolders too.

    Returns
    -------
    Inputs
        Each argument's scans in argument order, a folder's or a glob's sorted by path (so a
        batch is the same whatever order the file system lists them in); a path named twice
        (the same absolute path) is kept the first time only.
    """
    scans: list[str] = []
    problems: list[tuple[str, str]] = []
    seen: set[str] = set()
    for argument in arguments:
        found, problem = _expanded(argument, recursive)
        if problem is not None:
            problems.append((argument, problem))
        for scan in found:
            key = os.path.abspath(scan)
            if key not in seen:
                seen.add(key)
                scans.append(scan)
    return Inputs(scans, problems)


def _relative_parts(scans: Sequence[str]) -> list[tuple[str, ...]]:
    """Each scan's path relative to the common folder of all of them, as parts."""
    absolute = [Path(os.path.abspath(s)) for s in scans]
    try:
        root = Path(os.path.commonpath([str(p.parent) for p in absolute]))
    except ValueError:  # different drives (Windows)
        return [p.parts[1:] if p.is_absolute() else p.parts for p in absolute]
    return [p.relative_to(root).parts for p in absolute]


def model_stems(scans: Sequence[str]) -> list[str]:
    """The base name of each scan's models, unique within the batch (the module's rule)."""
    stems: list[str] = []
    taken: set[str] = set()
    for parts in _relative_parts(scans):
        relative = "/".join(parts)
        stem = "__".join((*parts[:-1], Path(parts[-1]).stem))
        if stem.casefold() in taken:  # casefold: one name on macOS and Windows
            tag = hashlib.sha256(relative.encode("utf-8", "surrogateescape")).hexdigest()
            stem = f"{stem}-{tag[:8]}"
        taken.add(stem.casefold())
        stems.append(stem)
    return stems
