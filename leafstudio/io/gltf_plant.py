"""Export a plant (issue 17) as binary glTF 2.0: its leaf models, its stem and its coherent wind.

:func:`export_plant_gltf` writes one self-contained ``.glb`` for a
:class:`~leafstudio.plant.Plant`: every distinct leaf model becomes one mesh, built by the
functions of :mod:`leafstudio.io.gltf` that build a single leaf's (textured blade as drawn,
capped petiole; the texture embedded as PNG), and every leaf instance one node that refers to
its model's mesh. The stem is one more mesh and node, a tube of the stem's radius along
``Stem.points_cm``.

Frame mapping
-------------
glTF is in **metres** with **+Y up**; the plant frame is in centimetres with +Z up
(:mod:`leafstudio.geometry.phyllotaxis`). Every length is written in metres (``cm * 0.01``,
:data:`~leafstudio.io.gltf.METRES_PER_CM`) and the plant frame is turned by
:data:`PLANT_TO_GLTF_ROTATION` (a quarter turn about X): plant +Z (up) to glTF +Y, plant +Y
to glTF -Z, plant +X to glTF +X. The node tree is flat: the scene's roots are ``stem`` and one
node ``leaf_<i>`` per instance, in the plant's order, none of them nested.

Motion
------
Instance i, attached at ``a_i`` (cm) with rotation ``F_i`` (:meth:`Plant.frames`) and scale
``s_i``, puts a point ``p`` of its leaf model (leaf frame, cm) at ``a_i + s_i F_i M_i(t) p`` in
the plant, where ``M_i(t) = [R_i(t) S_i(t); 0 1]`` is its rigid eq. (9)-(13) pose from
:func:`~leafstudio.motion.coherent.plant_poses` (the plant's motion, coherent wind, seeds and
frames). Its node carries that whole placement as TRS: constant uniform ``scale`` ``s_i``, and
``rotation`` ``Q F_i R_i(t)`` and ``translation`` ``0.01 Q (a_i + s_i F_i S_i(t))`` baked as
``LINEAR`` keyframes (one animation ``wind``; sign-continuous quaternions), with ``Q`` =
:data:`PLANT_TO_GLTF_ROTATION`. So at every keyframe a mesh vertex ``p_m`` (metres) lands in
glTF at ``Q (0.01 a_i + s_i F_i (R_i p_m + 0.01 S_i))``.

With ``loop_s = T`` the clip loops seamlessly: keys at ``loop_frame_times(T, fps)``
(:func:`~leafstudio.motion.loop_frame_times`, poses from ``plant_poses(..., loop_s=T)``, every
leaf periodic in T) and one more at ``t = T`` holding the first key's rotation and translation
again, bit for bit, so a player wrapping at the clip's end shows no seam.

This first version is **rigid per leaf**: the plant's blade deformation
(``motion.deform``) is not exported (no morph targets, no skinned petiole).

Pure numpy and pygltflib: no Qt, GL or OpenCV (checked by import-linter).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Final

import numpy as np
import pygltflib  # type: ignore[import-untyped]
from numpy.typing import NDArray

import leafstudio
from leafstudio.geometry.phyllotaxis import Stem
from leafstudio.io._atomic import atomic_write
from leafstudio.io._gltf_deform import loop_times_s
from leafstudio.io.gltf import (
    METRES_PER_CM,
    ROUGHNESS,
    _add_lamina,
    _add_petiole,
    _GlbBuilder,
    keyframe_times_s,
    rotation_quaternions_xyzw,
)
from leafstudio.io.plant_json import FORMAT, MAX_PLANT_FILE_BYTES, load_plant_leaves
from leafstudio.model import LeafModel
from leafstudio.motion.coherent import plant_poses
from leafstudio.plant import Plant

__all__ = [
    "MAX_PLANT_KEYS",
    "PLANT_TO_GLTF_QUATERNION_XYZW",
    "PLANT_TO_GLTF_ROTATION",
    "STEM_BASE_COLOR",
    "STEM_SIDES",
    "export_plant_gltf",
    "is_plant_file",
    "stem_tube",
]

FloatArray = NDArray[np.float64]

#: Most keyframes times leaves :func:`export_plant_gltf` bakes (about 128 MB of poses).
MAX_PLANT_KEYS: Final = 1_000_000

#: Rotation (3, 3) from the plant frame (+Z up) to glTF (+Y up): columns are plant X, Y, Z.
PLANT_TO_GLTF_ROTATION: Final[FloatArray] = np.array(
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]], dtype=np.float64
)
PLANT_TO_GLTF_ROTATION.flags.writeable = False

#: The same rotation as a glTF quaternion ``(x, y, z, w)``: -90 degrees about X.
PLANT_TO_GLTF_QUATERNION_XYZW: Final = (-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))

#: Linear RGBA base colour of the stem (a woody green-brown).
STEM_BASE_COLOR: Final = (0.12, 0.10, 0.04, 1.0)

#: Sides of the stem's tube.
STEM_SIDES: Final = 12

#: Bytes of a too-large file searched for the plant format's name.
_SNIFF_BYTES: Final = 65_536
#: The format field of a plant file, as text (for a file that is not valid JSON).
_FORMAT_FIELD: Final = re.compile(rb'"format"\s*:\s*"' + re.escape(FORMAT.encode()) + rb'"')


def is_plant_file(path: str | os.PathLike[str]) -> bool:
    """Whether `path` is a regular file whose top-level ``"format"`` is ``"leafstudio-plant"``.

    Parameters
    ----------
    path : path-like
        Any file (a leaf model, a plant, anything else).

    Returns
    -------
    bool
        True for a JSON object with ``"format": "leafstudio-plant"``, for a file that is not
        valid JSON but holds the text ``"format": "leafstudio-plant"``, and for a file over
        :data:`~leafstudio.io.plant_json.MAX_PLANT_FILE_BYTES` whose first 64 KiB name that
        format (so :func:`~leafstudio.io.load_plant` reports its size). False for everything
        else, unreadable or missing files included: their loader reports those. Never raises.
    """
    import json

    file = Path(os.fspath(path))
    try:
        if not file.is_file():
            return False
        with file.open("rb") as stream:
            data = stream.read(MAX_PLANT_FILE_BYTES + 1)
    except (OSError, ValueError):
        return False
    marker = f'"{FORMAT}"'.encode()
    if len(data) > MAX_PLANT_FILE_BYTES:
        return marker in data[:_SNIFF_BYTES]
    if marker not in data:
        return False
    try:
        document = json.loads(data)
    except (ValueError, RecursionError):  # a broken plant file: let load_plant say what broke
        return _FORMAT_FIELD.search(data) is not None
    return isinstance(document, dict) and document.get("format") == FORMAT


def export_plant_gltf(
    plant: Plant,
    plant_path: str | os.PathLike[str],
    path: str | os.PathLike[str],
    *,
    seconds: float = 10.0,
    fps: float = 30.0,
    models: Mapping[str, LeafModel] | None = None,
    loop_s: float | None = None,
) -> None:
    """Write `plant` as binary glTF 2.0, every leaf's coherent-wind pose baked as keyframes.

    Parameters
    ----------
    plant : Plant
        The plant: stem, leaf instances, shared motion and coherent wind.
    plant_path : path-like
        The plant's file; its leaf model references start from its folder
        (:func:`~leafstudio.io.load_plant_leaves`).
    path : path-like
        The ``.glb`` to write (not ``.gltf``). Written atomically, as
        :func:`~leafstudio.io.export_gltf` writes.
    seconds, fps : float, keyword-only
        Keyframes at ``i / fps`` for ``i = 0 .. floor(seconds * fps)``
        (:func:`~leafstudio.io.gltf.keyframe_times_s`), and at most :data:`MAX_PLANT_KEYS`
        keyframes times leaves.
    models : mapping of str to LeafModel, keyword-only, optional
        The leaf models by reference, as :func:`~leafstudio.io.load_plant_leaves` returns
        them (loaded from `plant_path` when omitted). Models that are the same object share
        one mesh.
    loop_s : float, keyword-only, optional
        A seamless loop of this length T in seconds (replacing `seconds`; module notes): keys
        at ``loop_frame_times(loop_s, fps)`` and at ``t = loop_s``, whose rotation and
        translation are the first key's, exactly. ``loop_s * fps`` must be a whole number of
        frames. None (default): the endless wind, the file as without the argument.

    Raises
    ------
    ValueError
        Naming the argument: `plant` not a Plant, `path` ending in ``.gltf``, bad `seconds`,
        `fps` or `loop_s` (``loop_s * fps`` not whole), too many keyframes; a
        :class:`~leafstudio.io.LeafModelError` (a ValueError) naming the plant file and the
        leaf file when a leaf model does not load; what ``plant_poses`` raises (without a
        loop, a leaf too far downwind for the plant's ``lead_s``).
    OSError
        When the file cannot be written: FileNotFoundError ``"<path>: folder <folder> does
        not exist"`` before any work when `path`'s folder is missing.

    Notes
    -----
    Rigid leaves only (module notes).
    """
    if not isinstance(plant, Plant):
        raise ValueError(f"plant: must be a Plant, got {type(plant).__name__}")
    target = Path(os.fspath(path))
    if target.suffix.lower() == ".gltf":
        raise ValueError(f"path: export_plant_gltf writes binary glTF, use .glb, got {target}")
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():  # before the work, not after it
        raise FileNotFoundError(f"{target}: folder {folder} does not exist")
    times_s = keyframe_times_s(seconds, fps) if loop_s is None else loop_times_s(loop_s, fps)
    if len(times_s) * len(plant.leaves) > MAX_PLANT_KEYS:
        raise ValueError(
            f"seconds, fps: {len(times_s)} keyframes x {len(plant.leaves)} leaves is more than "
            f"{MAX_PLANT_KEYS} leaf keyframes; export fewer seconds or a lower fps"
        )
    if models is None:
        models = load_plant_leaves(plant, plant_path)
    missing = sorted({leaf.model for leaf in plant.leaves} - set(models))
    if missing:
        raise ValueError(f"models: no leaf model for reference {missing[0]!r}")
    atomic_write(target, _build_plant_glb(plant, models, times_s, loop_s))


def stem_tube(
    stem: Stem, sides: int = STEM_SIDES
) -> tuple[FloatArray, FloatArray, NDArray[np.int32]]:
    """An open tube of the stem's radius along its axis, in plant centimetres.

    Parameters
    ----------
    stem : Stem
        The stem (N points).
    sides : int
        Vertices round each ring, >= 3.

    Returns
    -------
    vertices_cm : ndarray, shape (N * sides, 3)
        Ring j holds the points ``points_cm[j] + radius_cm (cos u n_j + sin u b_j)``, u =
        ``2 pi k / sides``, with ``(n_j, b_j)`` a frame perpendicular to the axis at point j
        (the mean of its segments' directions), transported along the axis without twist.
    normals : ndarray, shape (N * sides, 3)
        The unit outward normals ``cos u n_j + sin u b_j``.
    triangles : ndarray of int32, shape (2 * (N - 1) * sides, 3)
        Counter-clockwise seen from outside.
    """
    points = np.asarray(stem.points_cm, dtype=np.float64)
    steps = np.diff(points, axis=0)
    steps /= np.linalg.norm(steps, axis=1, keepdims=True)
    tangents = np.concatenate([steps[:1], steps[:-1] + steps[1:], steps[-1:]])
    lengths = np.linalg.norm(tangents, axis=1)
    padded = np.concatenate([steps, steps[-1:]])  # a vertex where the axis turns back
    tangents = np.where(lengths[:, None] > 1e-9, tangents, padded)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals_n = np.empty_like(points)
    normal = _perpendicular(tangents[0])
    for j, tangent in enumerate(tangents):
        normal = normal - (normal @ tangent) * tangent
        size = float(np.linalg.norm(normal))
        normal = normal / size if size > 1e-9 else _perpendicular(tangent)
        normals_n[j] = normal
    binormals = np.cross(tangents, normals_n)
    u = 2.0 * np.pi * np.arange(sides) / sides
    radial = (
        np.cos(u)[None, :, None] * normals_n[:, None, :]
        + np.sin(u)[None, :, None] * binormals[:, None, :]
    ).reshape(-1, 3)
    vertices = np.repeat(points, sides, axis=0) + stem.radius_cm * radial
    ring = np.arange(sides)
    nxt = (ring + 1) % sides
    base = (np.arange(len(points) - 1) * sides)[:, None]
    a, b = base + ring, base + nxt
    c, d = a + sides, b + sides
    quads = np.stack([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=2)
    return vertices, radial, quads.reshape(-1, 3).astype(np.int32)


def _perpendicular(tangent: FloatArray) -> FloatArray:
    """A unit vector perpendicular to the unit `tangent`."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(tangent[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    normal = np.cross(tangent, helper)
    result: FloatArray = normal / np.linalg.norm(normal)
    return result


# ---------------------------------------------------------------------------------------------
# building the file


def _build_plant_glb(
    plant: Plant,
    models: Mapping[str, LeafModel],
    times_s: FloatArray,
    loop_s: float | None = None,
) -> bytes:
    """Assemble the ``.glb``: asset, model meshes, stem, instance nodes, scene, animation.

    With `loop_s`, the last of `times_s` is ``loop_s``, whose key repeats the first.
    """
    builder = _GlbBuilder()
    gltf = builder.gltf
    gltf.asset = pygltflib.Asset(
        version="2.0",
        generator=f"LeafStudio {leafstudio.__version__} (pygltflib {pygltflib.__version__})",
    )
    mesh_of: dict[int, int] = {}  # id(model) -> mesh
    for reference, model in models.items():
        if id(model) not in mesh_of:
            mesh_of[id(model)] = _add_model_mesh(builder, reference, model)
    roots = [_add_stem(builder, plant.stem)]
    if plant.leaves:
        rotations, translations_m = _instance_keys(plant, times_s, loop_s)
        scales = [leaf.scale for leaf in plant.leaves]
        for i, leaf in enumerate(plant.leaves):
            roots.append(
                builder.node(
                    f"leaf_{i}",
                    mesh=mesh_of[id(models[leaf.model])],
                    rotation=[float(v) for v in rotations[i, 0].astype(np.float32)],
                    translation=[float(v) for v in translations_m[i, 0].astype(np.float32)],
                    scale=[float(np.float32(scales[i]))] * 3,
                )
            )
        _add_plant_animation(builder, roots[1:], times_s, rotations, translations_m)
    gltf.scenes.append(pygltflib.Scene(name=plant.name, nodes=roots))
    gltf.scene = 0
    return builder.to_bytes()


def _instance_keys(
    plant: Plant, times_s: FloatArray, loop_s: float | None = None
) -> tuple[FloatArray, FloatArray]:
    """Each instance's node rotation (M, T, 4) and translation in metres (M, T, 3).

    With `loop_s` the poses loop, and the last key (at ``t = loop_s``) is the first's pose
    copied, so its rotation matrix and translation are bitwise the first key's.
    """
    attach_cm = np.stack([leaf.attach_cm for leaf in plant.leaves])
    seeds = np.array([leaf.seed for leaf in plant.leaves], dtype=np.int64)
    scales = np.array([leaf.scale for leaf in plant.leaves])
    frames = plant.frames()
    posed_s = times_s if loop_s is None else times_s[:-1]
    pose = plant_poses(
        plant.motion, attach_cm, seeds, posed_s, plant.coherent, frames=frames, loop_s=loop_s
    ).transform  # (T, M, 4, 4), each leaf in its own frame
    if loop_s is not None:
        pose = np.concatenate([pose, pose[:1]])  # t = loop_s: the first frame again
    placed = PLANT_TO_GLTF_ROTATION @ frames  # (M, 3, 3): leaf frame -> glTF axes
    rotation = np.einsum("mij,tmjk->mtik", placed, pose[:, :, :3, :3])
    shift_cm = attach_cm[:, None, :] + scales[:, None, None] * np.einsum(
        "mij,tmj->mti", frames, pose[:, :, :3, 3]
    )
    translations_m = np.einsum("ij,mtj->mti", PLANT_TO_GLTF_ROTATION, shift_cm) * METRES_PER_CM
    quaternions = np.stack([rotation_quaternions_xyzw(r) for r in rotation])
    return quaternions, translations_m


def _add_model_mesh(builder: _GlbBuilder, reference: str, model: LeafModel) -> int:
    """One mesh for `model`: its lamina primitive (textured) and its petiole's; return it.

    Reuses :mod:`leafstudio.io.gltf`'s builders, which assume a file of one leaf (sampler,
    texture and material 0): their indices are pointed at what they just added, one sampler
    is shared, and the nodes they add are dropped (the instances refer to the mesh).
    """
    gltf = builder.gltf
    lamina_node = _add_lamina(builder, model)
    mesh_index = gltf.nodes.pop(lamina_node).mesh
    if len(gltf.samplers) > 1:
        gltf.samplers.pop()  # every texture keeps sampler 0
    gltf.materials[-1].pbrMetallicRoughness.baseColorTexture.index = len(gltf.textures) - 1
    mesh = gltf.meshes[mesh_index]
    mesh.primitives[0].material = len(gltf.materials) - 1
    mesh.name = reference
    if model.petiole.present:
        petiole_node = _add_petiole(builder, model.petiole)
        petiole_mesh = gltf.nodes.pop(petiole_node).mesh
        mesh.primitives.extend(gltf.meshes.pop(petiole_mesh).primitives)
    return int(mesh_index)


def _add_stem(builder: _GlbBuilder, stem: Stem) -> int:
    """The stem's material, mesh (in glTF axes, metres) and node; return the node."""
    gltf = builder.gltf
    gltf.materials.append(
        pygltflib.Material(
            name="stem",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorFactor=list(STEM_BASE_COLOR),
                metallicFactor=0.0,
                roughnessFactor=ROUGHNESS,
            ),
            doubleSided=True,
        )
    )
    vertices_cm, normals, triangles = stem_tube(stem)
    mesh = builder.mesh(
        "stem",
        vertices_cm @ PLANT_TO_GLTF_ROTATION.T * METRES_PER_CM,
        normals @ PLANT_TO_GLTF_ROTATION.T,
        triangles=triangles,
        material=len(gltf.materials) - 1,
    )
    return builder.node("stem", mesh=mesh)


def _add_plant_animation(
    builder: _GlbBuilder,
    nodes: list[int],
    times_s: FloatArray,
    rotations: FloatArray,
    translations_m: FloatArray,
) -> None:
    """Add the ``wind`` animation: linear rotation and translation keys on every leaf node."""
    times = builder.floats(times_s, "SCALAR", bounds=True)
    samplers, channels = [], []
    for i, node in enumerate(nodes):
        for path, values, kind in (
            ("rotation", rotations[i], "VEC4"),
            ("translation", translations_m[i], "VEC3"),
        ):
            output = builder.floats(values, kind)
            samplers.append(
                pygltflib.AnimationSampler(input=times, output=output, interpolation="LINEAR")
            )
            channels.append(
                pygltflib.AnimationChannel(
                    sampler=len(samplers) - 1,
                    target=pygltflib.AnimationChannelTarget(node=node, path=path),
                )
            )
    builder.gltf.animations.append(
        pygltflib.Animation(name="wind", samplers=samplers, channels=channels)
    )
