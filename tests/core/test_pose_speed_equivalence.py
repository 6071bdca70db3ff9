"""The fast pose paths give the values of the plain ones they replaced (issue 17, pose speed).

``pose_transform`` now takes small angles' sines from a polynomial and cosines from
``sqrt(1 - sin**2)``, and the noise's vectorised interpolation skips a divisor that is exactly
1 when the interpolation loss is 0. The references below are the former implementations,
kept here verbatim in their arithmetic.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pytest

from leafstudio.motion import MotionParams, pose_transform
from leafstudio.motion.coherent import plant_poses
from leafstudio.motion.pose import _sines_cosines
from leafstudio.noise import NoiseChannel

F64 = npt.NDArray[np.float64]


def _reference_transform(x: F64, y: F64, r: F64, sx: F64, sy: F64) -> F64:
    """The former ``pose_transform``: ``np.sin``/``np.cos`` and a zero-filled matrix."""
    x, y, r, sx, sy = np.broadcast_arrays(
        *(np.asarray(a, dtype=np.float64) for a in (x, y, r, sx, sy))
    )
    cx, snx = np.cos(x), np.sin(x)
    cy, sny = np.cos(y), np.sin(y)
    cr, snr = np.cos(r), np.sin(r)
    m = np.zeros((*x.shape, 4, 4), dtype=np.float64)
    a00, a01, a02 = cx, snx * sny, snx * cy
    a10, a11, a12 = 0.0, cy, -sny
    a20, a21, a22 = -snx, cx * sny, cx * cy
    m[..., 0, 0] = cr * a00 + snr * a01
    m[..., 1, 0] = snr * a11
    m[..., 2, 0] = cr * a20 + snr * a21
    m[..., 0, 1] = -snr * a00 + cr * a01
    m[..., 1, 1] = cr * a11 - snr * a10
    m[..., 2, 1] = -snr * a20 + cr * a21
    m[..., 0, 2] = a02
    m[..., 1, 2] = a12
    m[..., 2, 2] = a22
    m[..., 0, 3] = sx
    m[..., 1, 3] = sy
    m[..., 3, 3] = 1.0
    return m


@pytest.mark.parametrize("reach_rad", [0.05, 0.6, 1.0, 2.5, 6.0])
def test_pose_transform_matches_the_reference_within_1e_12(reach_rad: float) -> None:
    rng = np.random.default_rng(17)
    angles = [rng.uniform(-reach_rad, reach_rad, (3, 500)) for _ in range(3)]
    shifts = [rng.normal(size=(3, 500)) for _ in range(2)]
    fast = pose_transform(*angles, *shifts)
    reference = _reference_transform(*angles, *shifts)
    assert fast.shape == (3, 500, 4, 4) and fast.flags.c_contiguous
    np.testing.assert_allclose(fast, reference, rtol=0.0, atol=1e-12)
    np.testing.assert_array_equal(fast[..., 3, :], reference[..., 3, :])  # exact bottom row
    np.testing.assert_array_equal(fast[..., :, 3], reference[..., :, 3])  # exact shift


def test_pose_transform_of_scalars_and_at_rest() -> None:
    m = pose_transform(0.3, -0.2, 0.1, 1.0, 2.0)
    assert m.shape == (4, 4)
    np.testing.assert_allclose(m, _reference_transform(0.3, -0.2, 0.1, 1.0, 2.0), atol=1e-15)
    np.testing.assert_array_equal(pose_transform(0.0, 0.0, 0.0, 0.0, 0.0), np.eye(4))


def test_small_angle_sines_and_cosines_are_within_a_few_ulp() -> None:
    x = np.linspace(-1.0, 1.0, 100_001)
    sines, cosines = _sines_cosines(x)
    np.testing.assert_allclose(sines, np.sin(x), rtol=0.0, atol=4e-16)
    np.testing.assert_allclose(cosines, np.cos(x), rtol=0.0, atol=6e-16)
    wide = np.array([-3.0, 0.5, 2.0])  # beyond the polynomial's range: numpy's own
    sines, cosines = _sines_cosines(wide)
    np.testing.assert_array_equal(sines, np.sin(wide))
    np.testing.assert_array_equal(cosines, np.cos(wide))


def _reference_gaussian(channel: NoiseChannel, times: F64) -> F64:
    """G by the scalar formula with the former divisor ``sqrt(1 - 2 f (1 - f) loss)``."""
    loss = channel.interpolation_loss
    ppp = 2.0 * ((1 << channel.levels) // 8)
    out = np.empty(times.size)
    for i, t in enumerate(times):
        v = (float(t) + channel.phase_s) / channel.period_s
        k = math.floor(v)
        r = v - k
        total = 0.0
        for segment_k, offset, weight_r in ((k, 0.0, r), (k - 1, 1.0, 1.0 - r)):
            values, start = channel.segment(segment_k)
            position = start + (r + offset) * ppp
            index = int(position)
            f = position - index
            left, right = float(values[index]), float(values[index + 1])
            line = (left + f * (right - left)) / math.sqrt(1.0 - 2.0 * f * (1.0 - f) * loss)
            x = weight_r * (math.pi / 2.0)
            x2 = x * x
            acc = 1.0 / math.factorial(15) * -1.0
            for j in range(6, -1, -1):
                acc = acc * x2 + (-1.0) ** j / math.factorial(2 * j + 1)
            total += acc * x * line
        out[i] = total
    return out


@pytest.mark.parametrize("hurst", [0.05, 0.75])
def test_vector_noise_is_bitwise_the_former_formula_with_and_without_loss(hurst: float) -> None:
    channel = NoiseChannel(hurst=hurst, period_s=5.0, phase_s=0.4, seed=11)
    times = np.random.default_rng(3).uniform(0.0, 60.0, 400)
    if hurst == 0.75:
        assert channel.interpolation_loss == 0.0  # the skipped divisor is exactly 1 here
    else:
        assert channel.interpolation_loss > 0.0
    np.testing.assert_array_equal(channel.gaussian(times), _reference_gaussian(channel, times))


def test_plant_poses_transforms_match_the_reference_of_their_angles() -> None:
    rng = np.random.default_rng(5)
    attach = rng.uniform(-30.0, 30.0, (2_000, 3))
    pose = plant_poses(MotionParams(), attach, np.arange(2_000), np.array([0.0, 1.0 / 30, 7.5]))
    reference = _reference_transform(
        pose.angle_x_rad, pose.angle_y_rad, pose.roll_rad, pose.shift_x_cm, pose.shift_y_cm
    )
    np.testing.assert_allclose(pose.transform, reference, rtol=0.0, atol=1e-12)
