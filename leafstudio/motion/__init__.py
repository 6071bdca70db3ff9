"""Leaf motion (paper section 2.2 and beyond): swing, flap, roll, shifts, the blade, the wind.

:class:`MotionParams` holds W, D, a and the three channels, the blade's deformation
(:class:`DeformParams`) and the wind (:class:`WindParams`); :func:`leaf_pose` evaluates
eq. (9)-(13) and the leaf's rigid transform at any times, for one leaf or many;
:func:`wind_pose` does so in a wind with gusts, and :func:`motion_pose` gives one leaf's pose
and deformation weights (:func:`deform_weights`) in its own wind, looped if asked
(:func:`loop_frame_times`). :func:`plant_poses` poses a plant's many leaves in one
:class:`CoherentWind` (shared gusts that travel across it, plus each leaf's own noise).
:func:`motion_to_dict` and :func:`motion_from_dict`
(:mod:`leafstudio.motion.codec`) are the one plain-data form of the parameters, for files
and presets; :data:`WEATHER_PRESETS` are the winds from calm to storm.

Pure numpy: no Qt, GL or OpenCV import (checked by import-linter).
"""

from leafstudio.motion.codec import MotionDictError, motion_from_dict, motion_to_dict
from leafstudio.motion.coherent import CoherentWind, plant_poses
from leafstudio.motion.deform_params import DeformParams, DeformWeights, deform_weights
from leafstudio.motion.living import motion_pose, wind_pose
from leafstudio.motion.loop import loop_frame_times
from leafstudio.motion.params import MotionParams
from leafstudio.motion.pose import LeafPose, leaf_pose, pose_transform, scatter_leaf_phases
from leafstudio.motion.weather import WEATHER_PRESETS, WeatherPreset, apply_preset
from leafstudio.motion.wind import REFERENCE_SPEED_M_S, WindParams, WindResponse, wind_response

__all__ = [
    "REFERENCE_SPEED_M_S",
    "WEATHER_PRESETS",
    "CoherentWind",
    "DeformParams",
    "DeformWeights",
    "LeafPose",
    "MotionDictError",
    "MotionParams",
    "WeatherPreset",
    "WindParams",
    "WindResponse",
    "apply_preset",
    "deform_weights",
    "leaf_pose",
    "loop_frame_times",
    "motion_from_dict",
    "motion_pose",
    "motion_to_dict",
    "plant_poses",
    "pose_transform",
    "scatter_leaf_phases",
    "wind_pose",
    "wind_response",
]
