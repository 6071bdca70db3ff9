"""The leaf's pose at time t: the paper's eq. (9)-(13) and the rigid transform they make.

The leaf's local frame (docs/leaf-model.md, "Conventions"): origin at the petiole base, X
across the blade,
Y the blade's normal, Z along the petiole. As LeafStudio reads the paper:

- x(t) = Wx Nx(t), eq. (9): the swing toward +-X, a rotation about Y;
- y(t) = Wy Ny(t), eq. (10): the flap toward +-Y, a rotation about X;
- R(t) = WR NR(t) + a x(t), eq. (13): the roll about the petiole axis Z;
- Sx(t) = Dx Nx(t), Sy(t) = Dy Ny(t), eq. (11), (12): displacements along X and Y.

All rotations pivot at the petiole base. The transform maps leaf-local points to the rest
frame: roll first (about the leaf's own petiole), then flap, then swing, then the shift,
``M = T(Sx, Sy, 0) Ry(x) Rx(y) Rz(R)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.motion.params import MotionParams

__all__ = [
    "FloatArray",
    "LeafPose",
    "leaf_pose",
    "phased_times",
    "pose_transform",
    "scaled_pose",
    "scatter_leaf_phases",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LeafPose:
    """Angles, shifts and transforms of one or many leaves at one or many times.

    Every array has the shape ``leaves + times``: the shape of the times asked for, preceded by
    the number of leaves when per-leaf phases were given.

    Attributes
    ----------
    angle_x_rad, angle_y_rad, roll_rad : ndarray
        x(t), y(t), R(t) of eq. (9), (10), (13).
    shift_x_cm, shift_y_cm : ndarray
        Sx(t), Sy(t) of eq. (11), (12).
    noise_x, noise_y, noise_roll : ndarray
        The channel values Nx, Ny, NR in [-1, 1] that made them.
    transform : ndarray, shape ``(..., 4, 4)``
        Leaf-local to rest-frame rigid transforms (column vectors: ``p_rest = M @ p_local``).
    """

    angle_x_rad: FloatArray
    angle_y_rad: FloatArray
    roll_rad: FloatArray
    shift_x_cm: FloatArray
    shift_y_cm: FloatArray
    noise_x: FloatArray
    noise_y: FloatArray
    noise_roll: FloatArray
    transform: FloatArray


def leaf_pose(
    params: MotionParams, t: ArrayLike, *, leaf_phase_s: ArrayLike | None = None
) -> LeafPose:
    """Pose of a leaf (or of many leaves) at time(s) `t`, by eq. (9)-(13).

    Parameters
    ----------
    params : MotionParams
        Amplitudes, helix coupling and the three noise channels.
    t : array_like of float
        Times in seconds, >= 0, any shape.
    leaf_phase_s : array_like, shape (n_leaves,) or (n_leaves, 3), keyword-only, optional
        Per-leaf time offsets (>= 0) into the channels, one for all three or one per channel
        (x, y, roll). Many leaves share the channels' endless signals, each at its own offset:
        the way a tree's thousands of leaves get independent-looking motion at the cost of one
        leaf's noise (see :func:`scatter_leaf_phases`).

    Returns
    -------
    LeafPose
        Arrays of shape ``t.shape``, or ``(n_leaves,) + t.shape`` with `leaf_phase_s`.

    Examples
    --------
    >>> pose = leaf_pose(MotionParams(), [0.0, 0.5, 1.0])
    >>> pose.angle_x_rad.shape, pose.transform.shape
    ((3,), (3, 4, 4))
    """
    times = np.asarray(t, dtype=np.float64)
    tx, ty, tr = phased_times(times, leaf_phase_s)

    nx = params.channel_x.sample(tx)
    ny = params.channel_y.sample(ty)
    nr = params.channel_roll.sample(tr)
    x = params.max_angle_x_rad * nx  # eq. (9)
    y = params.max_angle_y_rad * ny  # eq. (10)
    shift_x = params.max_shift_x_cm * nx  # eq. (11)
    shift_y = params.max_shift_y_cm * ny  # eq. (12)
    roll = params.max_roll_rad * nr + params.helix_coupling * x  # eq. (13)
    return LeafPose(
        angle_x_rad=x,
        angle_y_rad=y,
        roll_rad=roll,
        shift_x_cm=shift_x,
        shift_y_cm=shift_y,
        noise_x=nx,
        noise_y=ny,
        noise_roll=nr,
        transform=pose_transform(x, y, roll, shift_x, shift_y),
    )


def phased_times(
    times: FloatArray, leaf_phase_s: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The times the channels x, y, roll read: `times`, or per leaf `times` + its phases.

    `leaf_phase_s` has shape ``(n_leaves,)`` (one phase for all three channels) or
    ``(n_leaves, 3)``; the results then have shape ``(n_leaves, *times.shape)``.

    Raises
    ------
    ValueError
        For another shape, or a phase that is not finite or is negative.
    """
    if leaf_phase_s is None:
        return times, times, times
    phases = np.asarray(leaf_phase_s, dtype=np.float64)
    if phases.ndim == 1:
        phases = np.repeat(phases[:, None], 3, axis=1)
    if phases.ndim != 2 or phases.shape[1] != 3:
        raise ValueError(
            f"leaf_phase_s: must have shape (n_leaves,) or (n_leaves, 3), got {phases.shape}"
        )
    if not np.all(np.isfinite(phases)) or (phases.size and phases.min() < 0):
        raise ValueError("leaf_phase_s: must be finite and >= 0")
    expand = (slice(None),) + (None,) * times.ndim
    tx, ty, tr = (times[None, ...] + phases[:, i][expand] for i in range(3))
    return tx, ty, tr


def scaled_pose(
    params: MotionParams,
    noise: tuple[FloatArray, FloatArray, FloatArray],
    scale: FloatArray,
    lean_x_rad: FloatArray,
    lean_y_rad: FloatArray,
) -> LeafPose:
    """Eq. (9)-(13) from the channels' values, amplitudes scaled, swing and flap leaning.

    The pose in a wind (:func:`~leafstudio.motion.wind_pose`, a plant's leaves).

    ``x = Wx a Nx + lean_x``, ``y = Wy a Ny + lean_y``, ``Sx = Dx a Nx``, ``Sy = Dy a Ny``,
    ``R = WR a NR + a_helix x``, with ``noise = (Nx, Ny, NR)`` and ``a = scale``; every array
    broadcasts against the others.
    """
    nx, ny, nr = noise
    x = params.max_angle_x_rad * nx * scale + lean_x_rad  # eq. (9), scaled and leaning
    y = params.max_angle_y_rad * ny * scale + lean_y_rad  # eq. (10)
    shift_x = params.max_shift_x_cm * nx * scale  # eq. (11)
    shift_y = params.max_shift_y_cm * ny * scale  # eq. (12)
    roll = params.max_roll_rad * nr * scale + params.helix_coupling * x  # eq. (13)
    return LeafPose(
        angle_x_rad=x,
        angle_y_rad=y,
        roll_rad=roll,
        shift_x_cm=shift_x,
        shift_y_cm=shift_y,
        noise_x=nx,
        noise_y=ny,
        noise_roll=nr,
        transform=pose_transform(x, y, roll, shift_x, shift_y),
    )


def pose_transform(
    angle_x_rad: ArrayLike,
    angle_y_rad: ArrayLike,
    roll_rad: ArrayLike,
    shift_x_cm: ArrayLike,
    shift_y_cm: ArrayLike,
) -> FloatArray:
    """``T(Sx, Sy, 0) Ry(x) Rx(y) Rz(R)`` as ``(..., 4, 4)`` arrays, vectorised.

    Parameters
    ----------
    angle_x_rad : array_like
        Swing x, rotation about Y.
    angle_y_rad : array_like
        Flap y, rotation about X.
    roll_rad : array_like
        Roll R, rotation about Z.
    shift_x_cm, shift_y_cm : array_like
        Translation along X and Y.

    Returns
    -------
    ndarray, shape ``broadcast(...) + (4, 4)``
    """
    x, y, r, sx, sy = np.broadcast_arrays(
        *(
            np.asarray(a, dtype=np.float64)
            for a in (angle_x_rad, angle_y_rad, roll_rad, shift_x_cm, shift_y_cm)
        )
    )
    (snx, sny, snr), (cx, cy, cr) = _sines_cosines(np.stack([x, y, r]))
    m = np.empty((*x.shape, 4, 4), dtype=np.float64)
    flat = m.reshape(-1, 16)
    # A = Ry(x) Rx(y), columns a0 = (cx, 0, -sx), a1 = (sx sy, cy, cx sy), a2 = (sx cy, -sy,
    # cx cy); then M[:, :3] = [cr a0 + sr a1, -sr a0 + cr a1, a2].
    a01 = snx * sny
    a21 = cx * sny
    cols = (
        cr * cx + snr * a01,  # m00
        cr * a01 - snr * cx,  # m01
        snx * cy,  # m02
        sx,  # m03
        snr * cy,  # m10
        cr * cy,  # m11
        -sny,  # m12
        sy,  # m13
        snr * a21 - cr * snx,  # m20
        cr * a21 + snr * snx,  # m21
        cx * cy,  # m22
    )
    for j, value in enumerate(cols):
        flat[:, j] = value.reshape(-1)
    flat[:, 11:15] = 0.0
    flat[:, 15] = 1.0
    return m


#: Up to this size of angle (radians) sines are a Taylor polynomial (through x**17: its error
#: is below 1e-17 there) and cosines ``sqrt(1 - sin**2)`` (cos >= 0.54 there, so within a few
#: ulp); beyond it, ``np.sin`` and ``np.cos``.
_SMALL_ANGLE_RAD = 1.0
#: Taylor coefficients of sin(x) / x in powers of x**2, highest first (x**16 down to 1).
_SIN_TAYLOR = tuple((-1.0) ** j / math.factorial(2 * j + 1) for j in range(8, -1, -1))


def _sines_cosines(angles: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(sin, cos)`` of `angles`, elementwise, each within a few ulp of ``np.sin``/``np.cos``.

    Small angles (all within :data:`_SMALL_ANGLE_RAD`, as leaves' swings and rolls are) take
    no transcendental call: a polynomial and one square root are several times faster.
    """
    if not angles.size or float(np.abs(angles).max()) > _SMALL_ANGLE_RAD:
        return np.sin(angles), np.cos(angles)
    x2 = angles * angles
    sines = x2 * _SIN_TAYLOR[0]
    for c in _SIN_TAYLOR[1:-1]:
        sines += c
        sines *= x2
    sines += _SIN_TAYLOR[-1]
    sines *= angles
    cosines = np.multiply(sines, sines)
    np.subtract(1.0, cosines, out=cosines)
    np.sqrt(cosines, out=cosines)
    return sines, cosines


def scatter_leaf_phases(n_leaves: int, *, seed: int = 0, spread_s: float = 60.0) -> FloatArray:
    """Per-leaf, per-channel time offsets for :func:`leaf_pose`: uniform in [0, spread_s).

    Parameters
    ----------
    n_leaves : int
        Number of leaves.
    seed : int, keyword-only
        Seed of the offsets (the same seed gives the same tree).
    spread_s : float, keyword-only
        Offsets are drawn from [0, spread_s). Leaves further apart than a channel's period move
        independently; nearer ones move alike, as neighbouring leaves in one gust do.

    Returns
    -------
    ndarray, shape (n_leaves, 3)
    """
    if n_leaves < 0:
        raise ValueError(f"n_leaves: must be >= 0, got {n_leaves}")
    if not np.isfinite(spread_s) or spread_s <= 0:
        raise ValueError(f"spread_s: must be finite and > 0, got {spread_s!r}")
    return np.random.default_rng(seed).uniform(0.0, spread_s, size=(n_leaves, 3))
