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
* ``dabasler_hand_mask`` is the hand-made reference mask of ``dabasler__167_12453_A.jpeg``,
  for the segmenter's tests and the correction tools' GUI tests alike.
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


DABASLER_167 = "dabasler__167_12453_A.jpeg"


@pytest.fixture(scope="session")
def dabasler_hand_mask(scans_dir: Path):  # type: ignore[no-untyped-def]
    """The leaf of dabasler 167, drawn by hand: a lightness cut and two cuts decided by eye.

    The leaf is dark green (L about 24), the bed white (L about 87), the tape strips cream
    (L about 77): L < 55, half-way between leaf and bed, takes the leaf and its lobe tip where
    it lies over the tape, and leaves the tape out. The cuts, read off crops of the scan:
    columns below 400 hold the green paint-chip strip (it ends at column ~300) and columns
    from 2515 the black scanner edge (it starts at column 2510-2532 down the page); rows
    380..3200 hold the whole leaf (rows 423..3120). The leaf is the largest piece left.
    Returns a bool array of the scan's (upright) shape.
    """
    import cv2
    import numpy as np

    from leafstudio.digitize.read import read_scan

    rgb = read_scan(scans_dir / DABASLER_167).rgb
    lightness = cv2.cvtColor(rgb, cv2.COLOR_RGB2LAB)[..., 0].astype(np.float64) * (100 / 255)
    dark = lightness < 55.0
    cut = np.zeros_like(dark)
    cut[380:3200, 400:2515] = True
    _, labels, stats, _ = cv2.connectedComponentsWithStats(
        (dark & cut).view(np.uint8), connectivity=8
    )
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    mask = np.asarray(labels == largest)
    mask.setflags(write=False)
    return mask
