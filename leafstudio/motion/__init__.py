"""Leaf motion (paper section 2.2): swing, flap, roll and shifts driven by wind noise.

:class:`MotionParams` holds W, D, a and the three channels; :func:`leaf_pose` evaluates
eq. (9)-(13) and the leaf's rigid transform at any times, for one leaf or many.

Pure numpy: no Qt, GL or OpenCV import (checked by import-linter).
"""

from leafstudio.motion.params import MotionParams
from leafstudio.motion.pose import LeafPose, leaf_pose, pose_transform, scatter_leaf_phases

__all__ = ["LeafPose", "MotionParams", "leaf_pose", "pose_transform", "scatter_leaf_phases"]
