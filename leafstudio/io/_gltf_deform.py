"""The living leaf in glTF: the clip's motion, morph targets for the modes, a skinned petiole.

:func:`clip_motion` samples what a clip shows at its frames: the pose (eq. 9-13, or
:func:`~leafstudio.motion.wind_pose` in a wind, looped when asked) and the blade's six mode
weights (:func:`~leafstudio.motion.deform_weights`). The renderer's clips and the glTF export
both use it, so the file is what the app shows.

In the file (``docs/blender.md``):

* ``lamina`` carries six morph targets (:data:`~leafstudio.geometry.deform.FIELD_NAMES`,
  named in ``mesh.extras.targetNames``): POSITION deltas ``D_k * 0.01`` (metres per unit
  weight) and NORMAL deltas ``N_k``; an animation channel ``weights`` plays ``w_k(t)``.
* ``petiole`` carries the blade's fields on its taper as the same six targets and is skinned
  to two joints, ``petiole_base`` (fixed, under ``leaf_frame``) and ``leaf`` (the posed leaf),
  with weights ``(1 - w, w)``, ``w = smoothstep(s)`` of its arc fraction: glTF applies the
  morph targets, then the skin, exactly :func:`~leafstudio.geometry.deform.pose_petiole_points`
  of the deformed tube. Both inverse bind matrices are the identity (the mesh is in the
  leaf frame, where both joints sit at rest). A skinned mesh's node must be a scene root
  without a transform, so ``petiole`` is the scene's second root.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Final

import numpy as np
import pygltflib  # type: ignore[import-untyped]
from numpy.typing import NDArray

from leafstudio.geometry.deform import (
    FIELD_NAMES,
    blade_mode_fields,
    petiole_mode_fields,
    petiole_skin_weights,
)
from leafstudio.geometry.drawn import petiole_as_drawn
from leafstudio.model import LeafModel
from leafstudio.motion import (
    DeformParams,
    MotionParams,
    WindParams,
    deform_weights,
    leaf_pose,
    loop_frame_times,
    wind_pose,
)

if TYPE_CHECKING:
    from leafstudio.io.gltf import _GlbBuilder

__all__ = [
    "ClipMotion",
    "add_morph_targets",
    "add_skinned_petiole",
    "add_weights_channels",
    "blade_fields",
    "clip_motion",
    "loop_times_s",
    "weights_track",
]

FloatArray = NDArray[np.float64]
_METRES_PER_CM: Final = 0.01


class ClipMotion:
    """A clip's motion at its frames.

    Attributes
    ----------
    times_s : ndarray, shape (n,)
        The frame times.
    transforms : ndarray, shape (n, 4, 4)
        The leaf's pose M(t), leaf frame to rest frame (centimetres).
    weights : ndarray, shape (n, 6)
        The six mode weights (zeros without deformation), ``FIELD_NAMES`` order.
    """

    def __init__(self, times_s: FloatArray, transforms: FloatArray, weights: FloatArray) -> None:
        self.times_s = times_s
        self.transforms = transforms
        self.weights = weights


def clip_motion(
    motion: MotionParams,
    times_s: FloatArray,
    *,
    deform: DeformParams | None = None,
    wind: WindParams | None = None,
    loop_s: float | None = None,
) -> ClipMotion:
    """The pose and the mode weights at `times_s`.

    With `wind` and `loop_s` both None the pose is :func:`~leafstudio.motion.leaf_pose`
    (eq. 9-13, today's motion, exactly); otherwise :func:`~leafstudio.motion.wind_pose` in
    `wind` (default: the reference wind without gusts, eq. 9-13 again), looped with
    `loop_s`. The weights are :func:`~leafstudio.motion.deform_weights` of `deform` in the
    same wind and loop, zero when `deform` is None.
    """
    times = np.asarray(times_s, dtype=np.float64)
    if wind is None and loop_s is None:
        transforms = leaf_pose(motion, times).transform
    else:
        transforms = wind_pose(motion, wind or WindParams(), times, loop_s=loop_s).transform
    if deform is None:
        weights = np.zeros((len(times), len(FIELD_NAMES)))
    else:
        weights = deform_weights(deform, times, wind=wind, loop_s=loop_s).stacked
    return ClipMotion(times, np.asarray(transforms, dtype=np.float64), weights)


def loop_times_s(loop_s: float, fps: float) -> FloatArray:
    """A looping clip's keyframes: :func:`~leafstudio.motion.loop_frame_times` and ``t = T``.

    The last key, at ``loop_s``, holds the first frame's pose again, so a player that wraps
    at the clip's end shows frames ``0 .. n - 1`` and then frame 0: the seam is one frame.
    Raises ValueError (naming ``loop_s * fps``) unless ``loop_s * fps`` is a whole number
    of at least one frame.
    """
    frames = loop_frame_times(loop_s, fps)
    return np.concatenate([frames, [float(loop_s)]])


def add_morph_targets(
    builder: _GlbBuilder, mesh: int, positions_cm: FloatArray, normals: FloatArray
) -> None:
    """Give `mesh`'s one primitive the six targets (fields of shape (6, V, 3))."""
    targets = []
    for k in range(len(FIELD_NAMES)):
        targets.append(
            {
                "POSITION": builder.floats(
                    positions_cm[k] * _METRES_PER_CM,
                    "VEC3",
                    target=pygltflib.ARRAY_BUFFER,
                    bounds=True,
                ),
                "NORMAL": builder.floats(normals[k], "VEC3", target=pygltflib.ARRAY_BUFFER),
            }
        )
    gltf_mesh = builder.gltf.meshes[mesh]
    gltf_mesh.primitives[0].targets = targets
    gltf_mesh.weights = [0.0] * len(FIELD_NAMES)
    gltf_mesh.extras = {"targetNames": list(FIELD_NAMES)}


def blade_fields(model: LeafModel, deform: DeformParams) -> tuple[FloatArray, FloatArray]:
    """The blade's (as drawn) position and normal fields, each (6, V, 3)."""
    _, fields = blade_mode_fields(model, deform)
    return fields.positions, fields.normals


def add_skinned_petiole(
    builder: _GlbBuilder,
    model: LeafModel,
    deform: DeformParams,
    mesh: int,
    joints: tuple[int, int],
) -> int:
    """Morph targets and a two-joint skin for the petiole's `mesh`; return its node.

    `joints` are the nodes ``petiole_base`` (fixed) and ``leaf`` (posed).
    """
    frame, _ = blade_mode_fields(model, deform)
    fields = petiole_mode_fields(model, frame, deform)
    add_morph_targets(builder, mesh, fields.positions, fields.normals)
    _, _, _, arc = petiole_as_drawn(model.petiole)
    w = petiole_skin_weights(arc).astype(np.float32)
    weights = np.zeros((len(w), 4), dtype=np.float32)
    weights[:, 1] = w
    weights[:, 0] = np.float32(1.0) - w  # sums to 1 in float32 too
    joint_ids = np.zeros((len(w), 4), dtype=np.uint8)
    joint_ids[:, 1] = w > 0.0  # a joint of zero weight must be joint 0
    primitive = builder.gltf.meshes[mesh].primitives[0]
    primitive.attributes.JOINTS_0 = builder.bytes_vec4(joint_ids)
    primitive.attributes.WEIGHTS_0 = builder.floats(weights, "VEC4", target=pygltflib.ARRAY_BUFFER)
    identity = np.tile(np.eye(4, dtype=np.float32).reshape(1, 16), (2, 1))
    skin = pygltflib.Skin(
        name="petiole",
        joints=list(joints),
        inverseBindMatrices=builder.floats(identity, "MAT4"),
    )
    builder.gltf.skins.append(skin)
    return builder.node("petiole", mesh=mesh, skin=len(builder.gltf.skins) - 1)


def weights_track(weights: FloatArray) -> FloatArray:
    """The ``weights`` sampler's output: the n x 6 weights, key by key (n * 6 scalars)."""
    w = np.asarray(weights, dtype=np.float64)
    if not np.all(np.isfinite(w)) or not math.isfinite(float(np.abs(w).max(initial=0.0))):
        raise ValueError("weights: must be finite")
    return w.reshape(-1)


def add_weights_channels(builder: _GlbBuilder, nodes: list[int], weights: FloatArray) -> None:
    """Animate the morph weights of `nodes` (one ``weights`` channel each, LINEAR keys)."""
    animation = builder.gltf.animations[0]
    times = animation.samplers[0].input
    output = builder.floats(weights_track(weights), "SCALAR")
    animation.samplers.append(
        pygltflib.AnimationSampler(input=times, output=output, interpolation="LINEAR")
    )
    sampler = len(animation.samplers) - 1
    for node in nodes:
        animation.channels.append(
            pygltflib.AnimationChannel(
                sampler=sampler, target=pygltflib.AnimationChannelTarget(node=node, path="weights")
            )
        )
