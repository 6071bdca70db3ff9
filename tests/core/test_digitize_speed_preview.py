"""The reduced-scale JPEG look of the digitizer's speed work gives the results of the long way.

A large JPEG is decoded at 1/f scale first and the coarse half of the segmentation done on
that copy while the full picture decodes (``read_scan_staged``, ``coarse_look``,
``segment_leaves(..., look=)``); the scan itself and the leaves must come out as without it.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from leafstudio.digitize import build
from leafstudio.digitize.petiole import _centroid
from leafstudio.digitize.read import read_scan, read_scan_staged
from leafstudio.digitize.segment import CoarseLook, coarse_factor, coarse_look, segment_leaves


def _scan(height: int, width: int, seed: int = 0) -> np.ndarray:
    """An off-white, slightly noisy bed with a veined green leaf, a petiole and dust."""
    rng = np.random.default_rng(seed)
    scan = np.full((height, width, 3), 238, np.uint8)
    mask = np.zeros((height, width), np.uint8)
    cy, cx = height // 2 - height // 10, width // 2
    cv2.ellipse(mask, (cx, cy), (width // 5, height // 4), 10, 0, 360, 1, -1)
    cv2.line(mask, (cx, cy + height // 4 - 10), (cx + 20, cy + height // 4 + height // 8), 1, 9)
    scan[mask > 0] = (52, 118, 40)
    for k in range(-6, 7):  # veins, a little darker than the blade
        y = cy + k * height // 30
        cv2.line(scan, (cx, y), (cx + width // 6, y - height // 25), (40, 95, 30), 3)
    cv2.circle(scan, (cx - width // 12, cy), height // 60, (238, 238, 238), -1)  # a hole
    for _ in range(40):  # dust
        y, x = int(rng.integers(0, height)), int(rng.integers(0, width))
        cv2.circle(scan, (x, y), int(rng.integers(1, 4)), (120, 120, 120), -1)
    noise = rng.normal(0.0, 2.0, scan.shape)
    return np.clip(scan + noise, 0, 255).astype(np.uint8)


def _coarse_only(shape: tuple[int, int]) -> tuple[int, int]:
    """The factors of a staged read with one copy, at the segmentation's coarse scale."""
    return coarse_factor(shape), 1


def _coarse_look(copy: np.ndarray, working: object, shape: tuple[int, int]) -> CoarseLook:
    """The segmentation's coarse half of the copy (the second copy unused)."""
    return coarse_look(copy, shape)


def _jpeg(path: Path, rgb: np.ndarray, **save: object) -> Path:
    Image.fromarray(rgb).save(path, quality=92, dpi=(300, 300), **save)  # type: ignore[arg-type]
    return path


def _same_scan(a, b) -> None:  # type: ignore[no-untyped-def]
    assert a.sha256 == b.sha256 and a.dpi == b.dpi and a.size_px == b.size_px
    assert a.format == b.format and dict(a.exif) == dict(b.exif) and a.bit_depth == b.bit_depth
    np.testing.assert_array_equal(a.rgb, b.rgb)


@pytest.mark.parametrize(("height", "width"), [(2100, 1500), (4100, 2900)])
def test_previewed_read_is_read_scan_and_its_look_segments_alike(
    tmp_path: Path, height: int, width: int
) -> None:
    path = _jpeg(tmp_path / "leaf.jpg", _scan(height, width))
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, look = read_scan_staged(path, _coarse_only, _coarse_look, pool)
    plain = read_scan(path)
    _same_scan(scan, plain)
    assert look is not None and look.shape == (height, width)
    quick, slow = segment_leaves(scan.rgb, look=look), segment_leaves(plain.rgb)
    assert len(quick) == len(slow) == 1
    # The copy is the box average to within a few levels: at most a few pixels differ.
    assert abs(quick[0].area_px - slow[0].area_px) <= 1e-4 * slow[0].area_px + 8
    assert np.count_nonzero(quick[0].mask ^ slow[0].mask) <= 1e-4 * slow[0].area_px + 8


def test_the_reduced_decode_is_close_to_the_box_average(tmp_path: Path) -> None:
    rgb = _scan(2100, 1500)
    path = _jpeg(tmp_path / "leaf.jpg", rgb)
    seen: list[np.ndarray] = []

    def keep(preview: np.ndarray, working: object, shape: tuple[int, int]) -> tuple[int, int]:
        seen.append(preview)
        return shape

    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, shape = read_scan_staged(path, _coarse_only, keep, pool)
    f = coarse_factor(scan.rgb.shape)
    h, w = scan.rgb.shape[0] // f, scan.rgb.shape[1] // f
    box = cv2.resize(scan.rgb[: h * f, : w * f], (w, h), interpolation=cv2.INTER_AREA)
    assert shape == (2100, 1500) and seen[0].shape == box.shape
    difference = np.abs(seen[0].astype(int) - box.astype(int))
    assert difference.mean() < 1.0 and np.percentile(difference, 99) <= 6


@pytest.mark.parametrize("kind", ["exif-rotated", "png", "small", "grey"])
def test_files_without_a_usable_copy_read_as_before(tmp_path: Path, kind: str) -> None:
    rgb = _scan(2100, 1500)
    if kind == "exif-rotated":
        exif = Image.Exif()
        exif[0x0112] = 6
        path = _jpeg(tmp_path / "leaf.jpg", rgb, exif=exif)
    elif kind == "png":
        path = tmp_path / "leaf.png"
        Image.fromarray(rgb).save(path)
    elif kind == "small":  # classified in full: no coarse copy
        path = _jpeg(tmp_path / "leaf.jpg", np.ascontiguousarray(rgb[::3, ::3]))
    else:
        path = tmp_path / "leaf.jpg"
        Image.fromarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)).save(path, quality=92)
    with ThreadPoolExecutor(max_workers=1) as pool:
        scan, look = read_scan_staged(path, _coarse_only, _coarse_look, pool)
    _same_scan(scan, read_scan(path))
    if kind == "grey":  # a grey JPEG has its copy too, grey made RGB
        assert look is not None
        quick, slow = segment_leaves(scan.rgb, look=look), segment_leaves(scan.rgb)
        assert [r.bbox for r in quick] == [r.bbox for r in slow]
    else:
        assert look is None


def test_read_errors_still_come_from_the_file(tmp_path: Path) -> None:
    path = _jpeg(tmp_path / "leaf.jpg", _scan(2100, 1500))
    data = path.read_bytes()
    broken = tmp_path / "broken.jpg"  # the end marker kept, the middle scrambled
    middle = bytearray(data)
    middle[len(data) // 3 : len(data) // 3 + 4000] = bytes(4000)
    broken.write_bytes(bytes(middle))
    with ThreadPoolExecutor(max_workers=1) as pool:
        try:
            plain = read_scan(broken)
        except ValueError as exc:
            with pytest.raises(type(exc)):
                read_scan_staged(broken, _coarse_only, _coarse_look, pool)
        else:
            scan, _ = read_scan_staged(broken, _coarse_only, _coarse_look, pool)
            _same_scan(scan, plain)


def test_a_look_must_fit_the_scan() -> None:
    rgb = _scan(2100, 1500)
    f = coarse_factor(rgb.shape)
    preview = cv2.resize(rgb[: 2100 // f * f, : 1500 // f * f], (1500 // f, 2100 // f))
    with pytest.raises(ValueError, match="preview"):
        coarse_look(preview[:-1], (2100, 1500))
    with pytest.raises(ValueError, match="preview"):
        coarse_look(preview[::4, ::4], (525, 375))  # a scan classified in full: no look
    look = coarse_look(preview, (2100, 1500))
    with pytest.raises(ValueError, match="look"):
        segment_leaves(rgb[:-4], look=look)


def test_build_from_a_path_matches_the_build_from_its_scan(scans_dir: Path) -> None:
    path = scans_dir / "leafareavision__raw_img1.jpg"
    quick = build.build_leaf(path)
    slow = build.build_leaf(read_scan(path))  # a Scan: no reduced copy
    # The path decodes the JPEG at 1/2 by DCT scaling, the Scan is box-reduced: a few edge
    # pixels of the working mask differ. Areas and lengths agree to 2e-4; the perimeter, a
    # 3-point-smoothed contour that follows those pixels, to 1e-3 (0.06 % measured).
    for name in ("tissue_area", "filled_area", "blade_length", "petiole_length"):
        a, b = getattr(quick.measurements, name), getattr(slow.measurements, name)
        assert a == pytest.approx(b, rel=2e-4), name
    assert quick.measurements.perimeter == pytest.approx(slow.measurements.perimeter, rel=1e-3)
    assert quick.petiole.present == slow.petiole.present
    assert quick.scale == slow.scale


def test_centroid_is_the_moments_centroid() -> None:
    rng = np.random.default_rng(3)
    for shape in [(1, 1), (7, 3), (400, 260)]:
        mask = rng.random(shape) < 0.4
        mask.flat[0] = True
        m = cv2.moments(mask.view(np.uint8), binaryImage=True)
        expected = np.array([m["m01"] / m["m00"], m["m10"] / m["m00"]])
        np.testing.assert_array_equal(_centroid(mask), expected)
    view = mask[::2, 1:]  # not contiguous
    np.testing.assert_array_equal(_centroid(view), _centroid(view.copy()))
