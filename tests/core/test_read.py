"""read_scan: any format or mode becomes 8-bit RGB the right way up; bad files fail clearly."""

from __future__ import annotations

import hashlib
import struct
import zlib
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from PIL import Image, ImageFile, ImageOps, TiffImagePlugin, features

from leafstudio.digitize.read import MAX_PIXELS, Scan, ScanError, read_scan


def pattern(height: int = 24, width: int = 36) -> np.ndarray:
    """An asymmetric RGB test card: a red/green gradient plus a blue block top-left."""
    rr, cc = np.mgrid[:height, :width]
    rgb = np.stack(
        [(rr * 255 // (height - 1)), (cc * 255 // (width - 1)), np.full_like(rr, 128)], axis=-1
    ).astype(np.uint8)
    rgb[:4, :6] = (0, 0, 255)  # the only pixels with blue > 128
    return rgb


def png_bytes(width: int, height: int, idat: bytes = b"\x00" * 10) -> bytes:
    """A hand-made PNG: any IHDR size (the IDAT need not match, as in a decompression bomb)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(idat))
        + chunk(b"IEND", b"")
    )


def png16_bytes(samples: np.ndarray) -> bytes:
    """A 16-bit RGB (3 channels) or RGBA (4) PNG, written by hand (Pillow cannot)."""
    height, width, channels = samples.shape
    colour_type = {3: 2, 4: 6}[channels]
    raw = b"".join(b"\x00" + row.astype(">u2").tobytes() for row in samples)

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", width, height, 16, colour_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )


def tiff16_bytes(samples: np.ndarray) -> bytes:
    """An uncompressed little-endian 16-bit RGB TIFF, written by hand (Pillow cannot)."""
    height, width, _ = samples.shape
    pixels = samples.astype("<u2").tobytes()
    entries = [  # (tag, type, count, value); type 3 = SHORT, 4 = LONG
        (256, 4, 1, width),
        (257, 4, 1, height),
        (258, 3, 3, 0),  # BitsPerSample: offset patched below
        (259, 3, 1, 1),  # no compression
        (262, 3, 1, 2),  # RGB
        (273, 4, 1, 0),  # StripOffsets: patched below
        (277, 3, 1, 3),
        (278, 4, 1, height),
        (279, 4, 1, len(pixels)),
        (284, 3, 1, 1),  # chunky
    ]
    ifd_size = 2 + 12 * len(entries) + 4
    bits_offset = 8 + ifd_size
    data_offset = bits_offset + 6
    out = bytearray(b"II*\x00" + struct.pack("<I", 8) + struct.pack("<H", len(entries)))
    for tag, kind, count, value in entries:
        if tag == 258:
            value = bits_offset
        elif tag == 273:
            value = data_offset
        packed = struct.pack("<HI", value, 0)[:4] if kind == 3 else struct.pack("<I", value)
        out += struct.pack("<HHI", tag, kind, count) + packed
    out += struct.pack("<I", 0) + struct.pack("<HHH", 16, 16, 16) + pixels
    return bytes(out)


# ---------------------------------------------------------------------------------------------
# Formats and modes


@pytest.mark.parametrize(
    ("suffix", "options", "lossless"),
    [
        (".png", {}, True),
        (".bmp", {}, True),
        (".tif", {}, True),
        (".tif", {"compression": "tiff_lzw"}, True),
        (".jpg", {"quality": 95}, False),
        (".webp", {"lossless": True}, True),
        (".webp", {"quality": 90}, False),
    ],
)
def test_8bit_rgb_formats_round_trip(
    tmp_path: Path, suffix: str, options: dict[str, object], lossless: bool
) -> None:
    if suffix == ".webp" and not features.check("webp"):
        pytest.skip("Pillow built without WebP")
    rgb = pattern()
    path = tmp_path / f"card{suffix}"
    Image.fromarray(rgb).save(path, **options)  # type: ignore[arg-type]
    scan = read_scan(path)
    assert scan.rgb.dtype == np.uint8 and scan.rgb.shape == rgb.shape
    assert scan.size_px == rgb.shape[:2]  # (rows, cols), as everywhere
    assert (scan.height, scan.width) == scan.size_px
    assert scan.path == path and scan.name == path.name
    if lossless:
        np.testing.assert_array_equal(scan.rgb, rgb)
    else:
        assert np.abs(scan.rgb.astype(int) - rgb).mean() < 6
    assert scan.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize(
    ("mode", "options"),
    [("RGB", {}), ("RGB", {"progressive": True}), ("RGB", {"subsampling": 0}), ("L", {})],
)
def test_jpeg_pixels_are_exactly_pillows(
    tmp_path: Path, mode: str, options: dict[str, object]
) -> None:
    # JPEGs are decoded by OpenCV (quicker to hand to numpy): the pixels must be Pillow's.
    rng = np.random.default_rng(5)
    rgb = np.clip(np.kron(pattern(), np.ones((4, 4, 1))) + rng.normal(0, 9, (96, 144, 3)), 0, 255)
    path = tmp_path / "card.jpg"
    Image.fromarray(rgb.astype(np.uint8)).convert(mode).save(path, quality=90, **options)  # type: ignore[arg-type]
    expected = np.asarray(Image.open(path).convert("RGB"))
    np.testing.assert_array_equal(read_scan(path).rgb, expected)
    # Bytes after the end-of-image marker: decoded by Pillow instead, to the same pixels.
    tail = tmp_path / "tail.jpg"
    tail.write_bytes(path.read_bytes() + b"trailing bytes")
    np.testing.assert_array_equal(read_scan(tail).rgb, expected)


def test_pixels_are_read_only_and_scan_is_frozen(tmp_path: Path) -> None:
    path = tmp_path / "card.png"
    Image.fromarray(pattern()).save(path)
    scan = read_scan(path)
    with pytest.raises(ValueError, match="read-only"):
        scan.rgb[0, 0] = 0
    with pytest.raises(AttributeError):
        scan.dpi = (1.0, 1.0)  # type: ignore[misc]


def test_16bit_png_and_tiff_colour_are_scaled_not_truncated(tmp_path: Path) -> None:
    # 257 * k is exactly k in 8 bits; Pillow alone would keep only the high byte (v >> 8),
    # which is also k here, so add values where rounding and truncation differ.
    values = np.array([0, 257, 257 * 100, 65535, 255, 32767, 40000, 65400])
    expect = np.rint(values * 255 / 65535).astype(np.uint8)
    assert expect[4] == 1 and (values[4] >> 8) == 0  # rounding vs truncation
    rgb16 = np.zeros((4, len(values), 3), np.uint16)
    rgb16[..., 0] = values
    rgb16[..., 1] = values[::-1]
    rgb16[..., 2] = 65535 - values
    for suffix, writer in ((".png", png16_bytes), (".tif", tiff16_bytes)):
        path = tmp_path / f"deep{suffix}"
        path.write_bytes(writer(rgb16))
        scan = read_scan(path)
        assert scan.bit_depth == 16
        np.testing.assert_array_equal(scan.rgb[0, :, 0], expect)
        np.testing.assert_array_equal(scan.rgb[0, :, 1], expect[::-1])
        np.testing.assert_array_equal(scan.rgb[0, :, 2], np.rint((65535 - values) * 255 / 65535))


def test_16bit_greyscale_png_and_tiff(tmp_path: Path) -> None:
    grey = np.array([[0, 1000, 32767, 65535]], np.uint16).repeat(3, axis=0)
    for suffix in (".png", ".tif"):
        path = tmp_path / f"grey16{suffix}"
        Image.fromarray(grey).save(path)  # uint16 -> Pillow mode "I;16"
        scan = read_scan(path)
        assert scan.rgb.shape == (3, 4, 3)
        expect = np.rint(grey[0] * (255 / 65535)).astype(np.uint8)
        for channel in range(3):
            np.testing.assert_array_equal(scan.rgb[0, :, channel], expect)


def test_16bit_rgba_composited_on_white(tmp_path: Path) -> None:
    rgba = np.zeros((2, 2, 4), np.uint16)
    rgba[..., 0] = 65535  # red
    rgba[0, 0, 3] = 65535  # opaque
    rgba[0, 1, 3] = 0  # transparent -> white
    rgba[1, :, 3] = 32768  # half -> pink
    path = tmp_path / "rgba16.png"
    path.write_bytes(png16_bytes(rgba))
    rgb = read_scan(path).rgb
    np.testing.assert_array_equal(rgb[0, 0], (255, 0, 0))
    np.testing.assert_array_equal(rgb[0, 1], (255, 255, 255))
    assert rgb[1, 0, 0] == 255 and 126 <= rgb[1, 0, 1] <= 129


def test_greyscale_palette_bilevel_and_alpha_modes(tmp_path: Path) -> None:
    rgb = pattern()
    grey = Image.fromarray(rgb).convert("L")
    grey.save(tmp_path / "grey.png")
    np.testing.assert_array_equal(
        read_scan(tmp_path / "grey.png").rgb, np.repeat(np.asarray(grey)[..., None], 3, axis=2)
    )

    palette = Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE, colors=16)
    palette.save(tmp_path / "palette.png")
    np.testing.assert_array_equal(
        read_scan(tmp_path / "palette.png").rgb, np.asarray(palette.convert("RGB"))
    )

    bilevel = Image.fromarray(rgb).convert("1")
    bilevel.save(tmp_path / "bilevel.png")
    out = read_scan(tmp_path / "bilevel.png").rgb
    assert set(np.unique(out)) <= {0, 255}

    rgba = np.zeros((2, 3, 4), np.uint8)
    rgba[..., 1] = 200
    rgba[0, 0, 3] = 255  # opaque green
    rgba[0, 1, 3] = 0  # transparent: white
    rgba[0, 2, 3] = 128
    Image.fromarray(rgba, "RGBA").save(tmp_path / "alpha.png")
    out = read_scan(tmp_path / "alpha.png").rgb
    np.testing.assert_array_equal(out[0, 0], (0, 200, 0))
    np.testing.assert_array_equal(out[0, 1], (255, 255, 255))
    alpha = 128 / 255  # c * alpha + white * (1 - alpha)
    assert out[0, 2, 0] == round(255 * (1 - alpha))
    assert out[0, 2, 1] == round(200 * alpha + 255 * (1 - alpha))

    la = Image.fromarray(rgba[..., [1, 3]], "LA")
    la.save(tmp_path / "la.png")
    np.testing.assert_array_equal(read_scan(tmp_path / "la.png").rgb[0, 1], (255, 255, 255))

    transparent = Image.new("P", (2, 1))
    transparent.putpalette([0, 0, 0, 10, 20, 30] + [0] * 762)
    transparent.putpixel((0, 0), 0)
    transparent.putpixel((1, 0), 1)
    transparent.info["transparency"] = 0
    transparent.save(tmp_path / "ptrans.png", transparency=0)
    np.testing.assert_array_equal(
        read_scan(tmp_path / "ptrans.png").rgb[0], [(255, 255, 255), (10, 20, 30)]
    )


def test_cmyk_jpeg(tmp_path: Path) -> None:
    Image.fromarray(pattern()).convert("CMYK").save(tmp_path / "cmyk.jpg", quality=95)
    scan = read_scan(tmp_path / "cmyk.jpg")
    assert scan.rgb.shape == (24, 36, 3)
    assert np.abs(scan.rgb.astype(int) - pattern()).mean() < 12


# ---------------------------------------------------------------------------------------------
# Orientation, resolution, EXIF


@pytest.mark.parametrize("orientation", range(1, 9))
def test_exif_orientation_matches_pillow_exif_transpose(tmp_path: Path, orientation: int) -> None:
    exif = Image.Exif()
    exif[0x0112] = orientation
    path = tmp_path / f"oriented{orientation}.png"
    Image.fromarray(pattern()).save(path, exif=exif, dpi=(300, 150))
    scan = read_scan(path)
    with Image.open(path) as image:
        expected = np.asarray(ImageOps.exif_transpose(image).convert("RGB"))
    np.testing.assert_array_equal(scan.rgb, expected)
    if orientation in (5, 6, 7, 8):  # turned by 90 degrees: the axes swap, and so do the DPIs
        assert scan.size_px == (36, 24)
        assert scan.dpi == pytest.approx((150, 300), abs=0.05)
    else:
        assert scan.size_px == (24, 36)
        assert scan.dpi == pytest.approx((300, 150), abs=0.05)


def test_exif_rotated_jpeg_is_turned_upright(tmp_path: Path) -> None:
    # A phone photo held upright is stored landscape with Orientation = 6 ("rotate 90 CW").
    stored = pattern(40, 60)
    exif = Image.Exif()
    exif[0x0112] = 6
    path = tmp_path / "phone.jpg"
    Image.fromarray(stored).save(path, exif=exif, quality=98)
    scan = read_scan(path)
    assert scan.rgb.shape == (60, 40, 3)
    # The blue block (4 x 6 px) was top-left in storage; turned 90 degrees clockwise it is
    # top-right and 6 x 4 px.
    assert scan.rgb[1:5, -3:, 2].mean() > 220
    assert scan.rgb[1:5, 1:4, 2].mean() < 160  # not top-left any more
    upright = np.rot90(stored, -1)
    assert np.abs(scan.rgb.astype(int) - upright).mean() < 4


def test_dpi_from_jpeg_png_tiff_and_bmp_tags(tmp_path: Path) -> None:
    image = Image.fromarray(pattern())
    image.save(tmp_path / "a.jpg", dpi=(300, 300))
    image.save(tmp_path / "a.png", dpi=(150, 150))
    image.save(tmp_path / "a.tif", dpi=(600, 600))
    image.save(tmp_path / "a.bmp", dpi=(200, 200))
    image.save(tmp_path / "none.jpg")  # JFIF density 1:1, unit "none": an aspect, not a dpi
    assert read_scan(tmp_path / "a.jpg").dpi == (300.0, 300.0)
    assert read_scan(tmp_path / "a.png").dpi == pytest.approx((150, 150), abs=0.05)
    assert read_scan(tmp_path / "a.tif").dpi == pytest.approx((600, 600))
    assert read_scan(tmp_path / "a.bmp").dpi == pytest.approx((200, 200), abs=0.5)
    assert read_scan(tmp_path / "none.jpg").dpi is None
    # Resolutions stated per centimetre: a TIFF with ResolutionUnit 3, a JFIF with unit 2.
    per_cm = TiffImagePlugin.ImageFileDirectory_v2()
    per_cm[282], per_cm[283], per_cm[296] = 118.11, 118.11, 3
    image.save(tmp_path / "cm.tif", tiffinfo=per_cm)
    assert read_scan(tmp_path / "cm.tif").dpi == pytest.approx((300, 300), abs=0.01)
    jfif = bytearray((tmp_path / "none.jpg").read_bytes())
    at = jfif.index(b"JFIF\x00") + 7  # units, then x and y density
    jfif[at : at + 5] = bytes([2]) + (118).to_bytes(2, "big") + (118).to_bytes(2, "big")
    (tmp_path / "cm.jpg").write_bytes(bytes(jfif))
    assert read_scan(tmp_path / "cm.jpg").dpi == pytest.approx((118 * 2.54, 118 * 2.54))


def test_exif_tags_are_kept_by_name(tmp_path: Path) -> None:
    exif = Image.Exif()
    exif[0x010F] = "NIKON"  # Make
    exif[0x0110] = "COOLPIX L830"  # Model
    exif.get_ifd(0x8769)[0x829A] = 1 / 30  # ExposureTime, in the Exif sub-IFD
    path = tmp_path / "camera.jpg"
    Image.fromarray(pattern()).save(path, exif=exif, dpi=(300, 300))
    scan = read_scan(path)
    assert scan.exif["Make"] == "NIKON" and scan.exif["Model"] == "COOLPIX L830"
    assert "ExposureTime" in scan.exif
    assert scan.format == "JPEG"


# ---------------------------------------------------------------------------------------------
# Arrays


def test_arrays_of_every_common_dtype() -> None:
    rgb = pattern()
    np.testing.assert_array_equal(read_scan(rgb).rgb, rgb)
    np.testing.assert_array_equal(read_scan(rgb.astype(np.uint16) * 257).rgb, rgb)
    np.testing.assert_array_equal(read_scan(rgb / 255.0).rgb, rgb)
    grey = read_scan(rgb[..., 0]).rgb
    np.testing.assert_array_equal(grey[..., 2], rgb[..., 0])
    rgba = np.dstack([rgb, np.zeros(rgb.shape[:2], np.uint8)])
    assert (read_scan(rgba).rgb == 255).all()  # fully transparent: white
    assert set(np.unique(read_scan(rgb[..., 0] > 100).rgb)) == {0, 255}
    scan = read_scan(rgb)
    assert scan.path is None and scan.dpi is None and scan.name == "<array>"
    assert scan.sha256 == read_scan(rgb.copy()).sha256 != read_scan(rgb[::-1]).sha256


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.zeros((0, 5, 3), np.uint8), "zero-size"),
        (np.zeros((4, 4, 5), np.uint8), "shape"),
        (np.zeros((4,), np.uint8), "shape"),
        (np.full((4, 4, 3), np.nan), "NaN"),
        (np.zeros((4, 4, 3), np.complex64), "dtype"),
    ],
)
def test_bad_arrays_raise_scan_error(array: np.ndarray, message: str) -> None:
    with pytest.raises(ScanError, match=message):
        read_scan(array)


def test_wrong_argument_type() -> None:
    with pytest.raises(ScanError, match="path or an array"):
        read_scan(12)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# Errors: each a ScanError (a ValueError), one line, naming the file


def assert_clear(error: pytest.ExceptionInfo[ScanError], path: Path, *words: str) -> None:
    message = str(error.value)
    assert isinstance(error.value, ValueError)
    assert "\n" not in message
    assert str(path) in message
    for word in words:
        assert word in message.lower(), message


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nowhere.png"
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path, "no such file")


def test_folder(tmp_path: Path) -> None:
    with pytest.raises(ScanError) as error:
        read_scan(tmp_path)
    assert_clear(error, tmp_path, "folder")


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.jpg"
    path.write_bytes(b"")
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path, "empty")


def test_not_an_image(tmp_path: Path) -> None:
    path = tmp_path / "notes.png"
    path.write_text("leaf 1: 23.4 cm2\n")
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path, "not an image")


@pytest.mark.parametrize("suffix", [".jpg", ".png"])
def test_truncated_file_fails_instead_of_coming_back_half_grey(tmp_path: Path, suffix: str) -> None:
    rng = np.random.default_rng(0)
    noisy = rng.integers(0, 256, (200, 300, 3), dtype=np.uint8)  # incompressible
    whole = tmp_path / f"whole{suffix}"
    Image.fromarray(noisy).save(whole)
    data = whole.read_bytes()
    path = tmp_path / f"cut{suffix}"
    path.write_bytes(data[: len(data) // 2])
    assert ImageFile.LOAD_TRUNCATED_IMAGES is False
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path, "truncated")


def test_corrupt_png_data(tmp_path: Path) -> None:
    whole = tmp_path / "whole.png"
    Image.fromarray(pattern(60, 80)).save(whole)
    data = bytearray(whole.read_bytes())
    start = data.index(b"IDAT") + 8
    data[start : start + 40] = bytes(40)  # wreck the compressed stream
    path = tmp_path / "corrupt.png"
    path.write_bytes(bytes(data))
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path)


def test_refuses_when_truncated_loading_was_switched_on(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "ok.png"
    Image.fromarray(pattern()).save(path)
    monkeypatch.setattr(ImageFile, "LOAD_TRUNCATED_IMAGES", True)
    with pytest.raises(ScanError, match="LOAD_TRUNCATED_IMAGES"):
        read_scan(path)


@pytest.mark.parametrize(
    ("width", "height", "words"),
    [
        (30_000, 30_000, ("too large", "900 mpx")),
        (15_000, 14_000, ("too large", "210 mpx")),  # over MAX_PIXELS by 5 %
        (400_000, 1, ("truncated", "400000 x 1 px")),  # 0.4 Mpx header, 10 bytes of data
    ],
)
def test_decompression_bomb_is_refused_from_its_header(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, width: int, height: int, words: tuple[str, ...]
) -> None:
    assert (width * height > MAX_PIXELS) == (words[0] == "too large")
    path = tmp_path / "bomb.png"
    path.write_bytes(png_bytes(width, height))
    decoded: list[str] = []
    pil_load, cv2_decode = ImageFile.ImageFile.load, cv2.imdecode

    def load(image: ImageFile.ImageFile) -> Any:
        decoded.append("Pillow")
        return pil_load(image)

    def imdecode(*args: Any) -> Any:
        decoded.append("OpenCV")
        return cv2_decode(*args)

    monkeypatch.setattr(ImageFile.ImageFile, "load", load)
    monkeypatch.setattr(cv2, "imdecode", imdecode)
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert decoded == []  # refused from the header: no decoder ran
    assert_clear(error, path, *words)


def test_zero_size_header(tmp_path: Path) -> None:
    path = tmp_path / "zero.png"
    path.write_bytes(png_bytes(0, 10))
    with pytest.raises(ScanError) as error:
        read_scan(path)
    assert_clear(error, path, "zero-size")


# ---------------------------------------------------------------------------------------------
# Real scans


def test_real_scans_metadata(scans_dir: Path) -> None:
    leafarea = read_scan(scans_dir / "leafarea__A1-01.jpeg")
    assert leafarea.dpi == (100.0, 100.0) and leafarea.size_px == (1169, 823)
    assert leafarea.exif.get("Model") == "LiDE 200"
    camera = read_scan(scans_dir / "plantcvmulti__O_HLP_1_P_LEAF_2022-12-07_09_32_15.jpg")
    assert camera.dpi == (300.0, 300.0) and "ExposureTime" in camera.exif
    assert camera.size_px == (3456, 4608)
    assert read_scan(scans_dir / "leafscanr__demo_image.jpg").dpi == (2400.0, 2400.0)
    assert read_scan(scans_dir / "plimanimages__leaf.jpg").dpi == (96.0, 96.0)
    assert read_scan(scans_dir / "leafareavision__prepared_img1.jpg").dpi is None
    # JFIF density unit 0 (aspect only) but EXIF XResolution 400: the EXIF value is used.
    assert read_scan(scans_dir / "leafareavision__raw_img1.jpg").dpi == (400.0, 400.0)
    mask = read_scan(scans_dir / "petioleborder__GinkgoBiloba_mask.png")  # palette PNG
    assert mask.rgb.shape == (1557, 1264, 3)
    assert set(np.unique(mask.rgb)) <= {0, 255}
    assert mask.dpi == pytest.approx((299.974, 299.974))


def test_real_scan_sha256_is_of_the_file(scans_dir: Path) -> None:
    path = scans_dir / "leafarea__A2.jpeg"
    scan = read_scan(path)
    assert isinstance(scan, Scan)
    assert scan.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
