"""The digitizer's one RGB conversion rule (:func:`leafstudio.digitize.imaging.as_rgb8`)."""

from __future__ import annotations

import numpy as np
import pytest

from leafstudio.digitize.imaging import as_rgb8
from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment.images import _as_rgb_uint8

RNG = np.random.default_rng(20261219)


def test_alpha_is_composited_on_white() -> None:
    colour = RNG.integers(0, 256, (6, 7, 3), dtype=np.uint8)
    alpha = RNG.integers(0, 256, (6, 7, 1), dtype=np.uint8)
    out = as_rgb8(np.concatenate([colour, alpha], axis=2)).astype(np.float64)
    a = alpha / 255.0
    expected = colour * a + 255.0 * (1.0 - a)
    assert np.max(np.abs(out - expected)) <= 0.5 + 1e-6
    grey_alpha = np.dstack([colour[..., 0], np.zeros((6, 7), np.uint8)])
    assert np.all(as_rgb8(grey_alpha) == 255)  # fully transparent grey is the paper


def test_sample_types_map_by_their_range() -> None:
    v16 = np.arange(0, 65536, 7, dtype=np.uint16).reshape(1, -1)
    assert np.array_equal(as_rgb8(v16)[0, :, 0], np.rint(v16[0] / 257).astype(np.uint8))
    big_endian = v16.astype(">u2")
    assert np.array_equal(as_rgb8(big_endian), as_rgb8(v16))
    as_int32 = v16.astype(np.int32)  # Pillow's "I" mode holding 16-bit grey
    assert np.array_equal(as_rgb8(as_int32), as_rgb8(v16))
    floats = np.array([[-0.5, 0.0, 0.5, 1.0, 7.0]])
    assert as_rgb8(floats)[0, :, 1].tolist() == [0, 0, 128, 255, 255]
    assert as_rgb8(np.array([[True, False]]))[0, :, 2].tolist() == [255, 0]


def test_plain_uint8_rgb_is_not_copied() -> None:
    rgb = RNG.integers(0, 256, (4, 5, 3), dtype=np.uint8)
    assert as_rgb8(rgb) is rgb
    opaque = np.dstack([rgb, np.full((4, 5), 255, np.uint8)])
    assert np.array_equal(as_rgb8(opaque), rgb)


@pytest.mark.parametrize(
    ("array", "words"),
    [
        (np.zeros((4, 4, 5), np.uint8), "shape"),
        (np.zeros((0, 4, 3), np.uint8), "zero-size"),
        (np.full((2, 2), np.inf), "NaN or infinite"),
        (np.zeros((2, 2, 3), np.complex64), "dtype"),
    ],
)
def test_unusable_arrays_are_refused(array: np.ndarray, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        as_rgb8(array)


def test_reader_segmenter_and_rule_agree() -> None:
    """The reader and the segmenter's working image are the one rule, not two."""
    for image in (
        RNG.random((9, 8, 4)),
        RNG.integers(0, 65536, (9, 8, 2), dtype=np.uint16),
        RNG.integers(0, 256, (9, 8), dtype=np.uint8),
    ):
        expected = as_rgb8(image)
        assert np.array_equal(read_scan(image).rgb, expected)
        assert np.array_equal(_as_rgb_uint8(image), expected)
