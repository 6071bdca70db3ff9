"""Leaf motion (paper section 2.2): swing, flap, roll and shifts driven by wind noise.

:class:`MotionParams` holds W, D, a and the three channels; :func:`leaf_pose` evaluates
eq. (9)-(13) and the leaf's rigid transform at any times, for one leaf or many;
:func:`motion_to_dict` and :func:`motion_from_dict` (:mod:`leafstudio.motion.codec`) are the
one plain-data form of the parameters, for files and presets.

Pure numpy: no Qt, GL or OpenCV import (checked by import-linter).
"""

from leafstudio.motion.codec import MotionDictError, motion_from_dict, motion_to_dict
from leafstudio.motion.params import MotionParams
from leafstudio.motion.pose import LeafPose, leaf_pose, pose_transform, scatter_leaf_phases

__all__ = [
    "LeafPose",
    "MotionDictError",
    "MotionParams",
    "leaf_pose",
    "motion_from_dict",
    "motion_to_dict",
    "pose_transform",
    "scatter_leaf_phases",
]
