"""Locate LeafStudio's data folders without importing Qt.

The product keeps three folders beside the package rather than inside it:

``ui/``
    Qt Designer ``.ui`` files, the single source of each window's layout.
``resources/``
    Icons, the stylesheet and the default leaf texture.
``samples/``
    A sample scan and the leaf model built from it.

Two layouts are supported, tried in this order:

1. **Source checkout** (including an editable install): the folders are the
   top-level ``ui/``, ``resources/`` and ``samples/`` of the repository, i.e.
   siblings of the ``leafstudio`` package. The repository root is recognised by
   its ``pyproject.toml``, so a stray ``site-packages/resources`` left by some
   other distribution is never mistaken for ours.
2. **Installed wheel**: ``pyproject.toml`` maps each folder into the package
   as ``leafstudio/_data/<name>`` (for example ``ui/`` ships as
   ``leafstudio/_data/ui``), so it lands in ``site-packages`` with the code.

Every other module asks this one for these paths; nothing else hard-codes where
the folders live.
"""

from __future__ import annotations

from pathlib import Path
from typing import Final, Literal

__all__ = ["is_bundled", "resources_dir", "samples_dir", "ui_dir"]

_PACKAGE_DIR: Final[Path] = Path(__file__).resolve().parent
_REPO_ROOT: Final[Path] = _PACKAGE_DIR.parent

_DataFolder = Literal["ui", "resources", "samples"]


def _candidates(name: _DataFolder) -> tuple[Path, Path]:
    """Return the checkout and the installed-wheel location of a data folder."""
    return _REPO_ROOT / name, _PACKAGE_DIR / "_data" / name


def _data_dir(name: _DataFolder) -> Path:
    """Resolve one top-level data folder.

    Parameters
    ----------
    name : {"ui", "resources", "samples"}
        The folder's name at the repository root.

    Returns
    -------
    pathlib.Path
        Absolute path of an existing directory.

    Raises
    ------
    FileNotFoundError
        If the folder exists neither in a source checkout nor in the installed
        package.

    """
    checkout, installed = _candidates(name)
    if (_REPO_ROOT / "pyproject.toml").is_file() and checkout.is_dir():
        return checkout
    if installed.is_dir():
        return installed
    raise FileNotFoundError(
        f"LeafStudio's {name!r} folder was not found. Looked for the source-checkout folder "
        f"{checkout} (beside a pyproject.toml) and the installed-package folder {installed}. "
        f"Reinstall LeafStudio, or run it from a complete checkout."
    )


def ui_dir() -> Path:
    """Return the folder of Qt Designer ``.ui`` files.

    Returns
    -------
    pathlib.Path
        ``<repo>/ui`` in a source checkout, ``leafstudio/_data/ui`` in an
        installed wheel.

    Raises
    ------
    FileNotFoundError
        If neither location exists.

    Examples
    --------
    >>> ui_dir().name
    'ui'

    """
    return _data_dir("ui")


def resources_dir() -> Path:
    """Return the folder of the icons and the stylesheet.

    Returns
    -------
    pathlib.Path
        ``<repo>/resources`` in a source checkout,
        ``leafstudio/_data/resources`` in an installed wheel.

    Raises
    ------
    FileNotFoundError
        If neither location exists.

    Examples
    --------
    >>> resources_dir().name
    'resources'

    """
    return _data_dir("resources")


def samples_dir() -> Path:
    """Return the folder holding the sample scan and its leaf model.

    Returns
    -------
    pathlib.Path
        ``<repo>/samples`` in a source checkout,
        ``leafstudio/_data/samples`` in an installed wheel.

    Raises
    ------
    FileNotFoundError
        If neither location exists.

    Examples
    --------
    >>> samples_dir().name
    'samples'

    """
    return _data_dir("samples")


def is_bundled(path: Path | str) -> bool:
    """True for a file that ships with LeafStudio (the samples, anything in the package).

    Such a file is a template, never a user's document: the application saves an edited copy
    elsewhere instead of overwriting it (an installed package is shared by every later run).
    """
    try:
        resolved = Path(path).resolve()
        roots = (samples_dir().resolve(), Path(__file__).resolve().parent)
    except (OSError, RuntimeError):
        return False
    return any(resolved.is_relative_to(root) for root in roots)
