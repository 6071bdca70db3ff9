"""The living leaf's motion: the paper's pose in the wind, with the blade's deformation.

:func:`wind_pose` is eq. (9)-(13) in a :class:`~leafstudio.motion.wind.WindParams` wind
(fluctuations scaled by the wind's strength, plus the leeward lean; ``docs/motion-beyond.md``),
and :func:`motion_pose` is what one leaf does at some times: the pose in its own wind and its
blade's deformation weights (:func:`~leafstudio.motion.deform_params.deform_weights`, scaled
by the same wind), both looped together when a clip length is given. With the default wind
(the reference speed, gusts off) and no loop, the pose is :func:`~leafstudio.motion.leaf_pose`'s
exactly; with ``DeformParams.rigid()`` every deformation weight is 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from leafstudio.motion.deform_params import DeformWeights, deform_weights
from leafstudio.motion.loop import sample_channel, wrap_times
from leafstudio.motion.params import MotionParams
from leafstudio.motion.pose import LeafPose, phased_times, scaled_pose
from leafstudio.motion.wind import WindParams, wind_response

__all__ = ["motion_pose", "wind_pose"]


def motion_pose(
    motion: MotionParams, t: ArrayLike, *, loop_s: float | None = None
) -> tuple[LeafPose, DeformWeights]:
    """One leaf's pose and blade deformation at times `t`, in the leaf's own wind.

    Parameters
    ----------
    motion : MotionParams
        The leaf's motion: W, D, a and the channels (eq. 9-13), ``motion.deform`` (the
        blade's modes) and ``motion.wind`` (the wind it is in).
    t : array_like of float
        Times in seconds, >= 0, any shape.
    loop_s : float, keyword-only, optional
        Loop everything (the paper's channels, the deformation channels and the gusts) with
        this period: the pose and weights at ``t = loop_s`` equal those at ``t = 0``.

    Returns
    -------
    pose : LeafPose
        ``wind_pose(motion, motion.wind, t, loop_s=loop_s)``: arrays of `t`'s shape.
    weights : DeformWeights
        ``deform_weights(motion.deform, t, wind=motion.wind, loop_s=loop_s)``: arrays of
        `t`'s shape, all exactly 0 when ``motion.deform.enabled`` is False.

    Raises
    ------
    ValueError
        For times that are negative or not finite, or a `loop_s` out of range.
    """
    pose = wind_pose(motion, motion.wind, t, loop_s=loop_s)
    weights = deform_weights(motion.deform, t, wind=motion.wind, loop_s=loop_s)
    return pose, weights


def wind_pose(
    motion: MotionParams,
    wind: WindParams,
    t: ArrayLike,
    *,
    leaf_phase_s: ArrayLike | None = None,
    loop_s: float | None = None,
) -> LeafPose:
    """The leaf's pose in `wind` at times `t`: eq. (9)-(13) scaled, plus the leeward lean.

    Parameters
    ----------
    motion : MotionParams
        The leaf's motion in the reference wind (W, D, a and the channels).
    wind : WindParams
        The wind and the leaf's response.
    t : array_like of float
        Times in seconds, >= 0, any shape.
    leaf_phase_s : array_like, keyword-only, optional
        Per-leaf channel offsets, as for :func:`~leafstudio.motion.leaf_pose`. The gusts are
        the wind's, so every leaf meets them at the same times.
    loop_s : float, keyword-only, optional
        Loop the channels and the gusts with this period (:mod:`leafstudio.motion.loop`).

    Returns
    -------
    LeafPose
        As :func:`~leafstudio.motion.leaf_pose` returns; equal to it when ``wind.gusts`` is
        off, ``wind.speed_m_s == REFERENCE_SPEED_M_S`` and `loop_s` is None.
    """
    times = np.asarray(t, dtype=np.float64)
    if loop_s is not None:
        times = wrap_times(times, loop_s)  # t = T reads exactly as t = 0, phases included
    tx, ty, tr = phased_times(times, leaf_phase_s)
    nx = sample_channel(motion.channel_x, tx, loop_s)
    ny = sample_channel(motion.channel_y, ty, loop_s)
    nr = sample_channel(motion.channel_roll, tr, loop_s)
    response = wind_response(wind, times, loop_s=loop_s)
    a = response.scale
    return scaled_pose(motion, (nx, ny, nr), a, response.lean_x_rad, response.lean_y_rad)
