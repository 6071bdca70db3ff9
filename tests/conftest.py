"""Suite-wide pytest configuration.

* Every test is marked by the folder it lives in (``tests/core`` -> ``core``,
  ``tests/render`` -> ``render``, ``tests/gui`` -> ``gui``), so ``-m core`` runs the
  pure-numpy suite on a machine with no display, GL or Qt, and test modules never
  have to repeat the marker by hand.
* ``shared_dir`` / ``scans_dir`` give tests the real scans that live *beside* the
  checkout (``../shared/scans``, or ``$LEAFSTUDIO_SHARED_DIR``) and skip cleanly where that
  folder is absent, unless ``LEAFSTUDIO_REQUIRE_SCANS=1`` (CI sets it, as it sets
  ``LEAFSTUDIO_REQUIRE_GL``): then a missing folder fails every test that needs it, so a run
  cannot pass with the real-data tests silently skipped.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

TESTS_DIR = Path(__file__).resolve().parent
REPO_ROOT = TESTS_DIR.parent
SHARED_DIR = Path(os.environ.get("LEAFSTUDIO_SHARED_DIR") or REPO_ROOT.parent / "shared")
SCANS_DIR = SHARED_DIR / "scans"
REQUIRE_SCANS = os.environ.get("LEAFSTUDIO_REQUIRE_SCANS") == "1"


def _missing(reason: str) -> None:
    """Skip the test for want of real data, or fail it where real data is required."""
    if REQUIRE_SCANS:
        pytest.fail(f"{reason} (LEAFSTUDIO_REQUIRE_SCANS=1: real data is required here)")
    pytest.skip(reason)


# Folder under tests/ -> marker registered in pyproject.toml.
FOLDER_MARKERS = {"core": pytest.mark.core, "render": pytest.mark.render, "gui": pytest.mark.gui}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        try:
            relative = item.path.resolve().relative_to(TESTS_DIR)
        except ValueError:  # collected from outside tests/ (e.g. a doctest module)
            continue
        marker = FOLDER_MARKERS.get(relative.parts[0]) if len(relative.parts) > 1 else None
        if marker is not None:
            item.add_marker(marker)


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The ``../shared`` folder beside the checkout (skips the test if absent)."""
    if not SHARED_DIR.is_dir():
        _missing(
            f"../shared not found ({SHARED_DIR}): tests on real data need the shared data "
            "folder beside the checkout"
        )
    return SHARED_DIR


@pytest.fixture(scope="session")
def scans_dir() -> Path:
    """The real leaf scans in ``../shared/scans`` (skips the test if absent)."""
    if not SCANS_DIR.is_dir():
        _missing(
            "../shared/scans not found: real-scan tests need the shared data folder beside "
            f"the checkout (looked in {SCANS_DIR})"
        )
    return SCANS_DIR
