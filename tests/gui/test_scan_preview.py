"""The scan panel's preview: reduced, upright, in the digitizer's pixel frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from leafstudio.digitize.read import read_scan
from leafstudio.gui.tasks import scan_preview


def _photo(path: Path, size: tuple[int, int], orientation: int) -> Path:
    rng = np.random.default_rng(0)
    pixels = np.zeros((size[1], size[0], 3), dtype=np.uint8)
    pixels[: size[1] // 4, : size[0] // 3] = (200, 30, 30)  # a red block in the top-left
    pixels += rng.integers(0, 10, size=pixels.shape, dtype=np.uint8)
    exif = Image.Exif()
    exif[0x0112] = orientation
    Image.fromarray(pixels).save(path, format="JPEG", quality=92, exif=exif.tobytes())
    return path


@pytest.mark.parametrize("orientation", [1, 3, 6, 8])
def test_preview_is_upright_and_in_the_digitizers_frame(tmp_path: Path, orientation: int) -> None:
    path = _photo(tmp_path / f"o{orientation}.jpg", (1800, 1200), orientation)
    scan = read_scan(path)
    preview = scan_preview(path, max_px=500)
    assert preview.full_shape == scan.rgb.shape[:2]
    assert max(preview.rgb.shape[:2]) <= 500
    # Same aspect, and the same picture: the reduced scan matches the digitizer's, block-averaged.
    rows, cols = preview.rgb.shape[:2]
    assert rows / cols == pytest.approx(scan.rgb.shape[0] / scan.rgb.shape[1], rel=0.02)
    reduced = np.asarray(
        Image.fromarray(scan.rgb).resize((cols, rows), Image.Resampling.BOX), dtype=np.float64
    )
    assert np.abs(reduced - preview.rgb).mean() < 6.0


def test_preview_of_a_small_scan_is_the_scan(tmp_path: Path) -> None:
    path = tmp_path / "small.png"
    pixels = np.random.default_rng(1).integers(0, 256, size=(120, 90, 3), dtype=np.uint8)
    Image.fromarray(pixels).save(path)
    preview = scan_preview(path)
    assert preview.full_shape == (120, 90)
    np.testing.assert_array_equal(preview.rgb, pixels)


def test_preview_of_a_non_image_raises_oserror(tmp_path: Path) -> None:
    path = tmp_path / "notes.png"
    path.write_text("not an image")
    with pytest.raises(OSError):
        scan_preview(path)
