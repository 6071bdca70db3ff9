"""Export a leaf model as binary glTF 2.0 (``.glb``): textured blade, petiole and wind motion.

:func:`export_gltf` writes one self-contained ``.glb`` (JSON and binary chunk, texture
embedded as PNG) that Blender, three.js, model-viewer and the Khronos glTF-Validator read.
The file is built with :mod:`pygltflib`; no Qt, GL or OpenCV is imported.

Geometry
--------
The exported leaf is the leaf the app shows: both meshes come from
:mod:`leafstudio.geometry.drawn`, the functions the renderer draws with.

* ``lamina``: :func:`~leafstudio.geometry.drawn.blade_as_drawn`, the blade mesh grown by a
  thin skirt (:data:`~leafstudio.geometry.drawn.SKIRT_TEXELS` texels of the scan) past its
  simplified (Douglas-Peucker) outline, with positions, normals and uv from that one
  function. The polygon's straight edges cut across the leaf's true edge; the skirt puts
  that edge inside the geometry, so the texture's alpha, cut at :data:`ALPHA_CUTOFF` by the
  viewer as by the renderer, draws the scanned outline (teeth included), not the polygon.
  The skirt's own texels are transparent, so it shows nothing of itself.
* ``petiole``: :func:`~leafstudio.geometry.drawn.petiole_as_drawn`, the paper's
  ``gluCylinder`` along the petiole's centreline, capped at its free base (a solid stalk,
  not an open pipe) and tapering past the junction into the midrib (so it flows into the
  blade instead of ending in a cut-off disc), tessellated as finely as the renderer's.

Frame mapping
-------------
glTF is in **metres** with **+Y up**, and a viewer's default camera looks from +Z. The leaf
frame is in centimetres with Y the blade's normal and Z along the petiole (see
:mod:`leafstudio.model`). The file maps one onto the other so the leaf stands up facing the
camera, exactly as the scanner's viewer saw it:

* **units**: every length (vertex positions, the animated translation) is written in metres,
  ``metres = cm * 0.01`` (:data:`METRES_PER_CM`), so no node carries a scale;
* **axes**: the root node ``leaf_frame`` holds the constant rotation
  :data:`LEAF_TO_GLTF_ROTATION` (a half turn about ``(0, 1, 1) / sqrt(2)``), which takes leaf
  **+Z** (the petiole, towards the blade) to glTF **+Y** (up), leaf **+Y** (the front
  face's normal) to glTF **+Z** (towards the default camera) and leaf **+X** to glTF **-X**
  (the viewer's left, as in the scan);
* Blender's importer turns glTF +Y-up into its +Z-up (glTF +Z becomes Blender -Y): the leaf
  stands tip up along Blender +Z with its scanned face towards **Front view** (numpad 1),
  showing the scan unmirrored; in three.js the default camera sees the same.

Node tree::

    leaf_frame   rotation LEAF_TO_GLTF_ROTATION (static): rest leaf frame -> glTF
    └── leaf     animated rotation + translation: the motion's rigid transform M(t)
        ├── lamina   mesh "lamina" (the textured blade and its edge skirt)
        └── petiole  mesh "petiole" (capped, tapered tube; only when the model has one)

Motion
------
The ``leaf`` node's pivot is the petiole base (the leaf frame's origin), and its animation
"wind" is :func:`leafstudio.motion.leaf_pose` baked at ``fps`` keyframes per second over
``seconds`` (times ``i / fps``, ``i = 0 .. floor(seconds * fps)``): one ``rotation`` sampler
(unit quaternions ``(x, y, z, w)``, sign-continuous so slerp takes the short way) and one
``translation`` sampler (the shift ``(Sx, Sy, 0)`` of eq. (11), (12), in metres), both
``LINEAR``. So at every keyframe a point ``p`` of the mesh, in metres, lands in glTF at
``LEAF_TO_GLTF_ROTATION @ (R(t) @ p + S(t) * 0.01)`` with ``M(t) = [R(t) S(t); 0 1]`` the
paper's single model matrix (eq. 9-13). Between keyframes viewers slerp, which differs from
evaluating the noise there by far less than a frame's motion.

By default the whole leaf is rigid: blade and petiole move together under M(t), as in the
paper's OpenGL matrix stack. With ``deform`` the blade bends by six morph targets with an
animated ``weights`` channel and the petiole is skinned (base fixed, top on the blade), as
:mod:`leafstudio.io._gltf_deform` describes; with ``wind`` the pose is
:func:`~leafstudio.motion.wind_pose`; with ``loop_s`` the clip loops (``docs/blender.md``).

Materials
---------
``lamina``: the scan as ``baseColorTexture`` (PNG, sRGB, straight alpha), ``alphaMode``
``"MASK"`` with ``alphaCutoff`` 0.5 (the tissue mask cuts the outline), ``doubleSided``,
metallic 0, roughness 0.8. ``petiole``: a plain green-brown (:data:`PETIOLE_BASE_COLOR`),
opaque and double-sided (the renderer culls no faces either). The renderer colours the
petiole with the scan's own texels; the export keeps the plain colour, so only the
petiole's shading, not its shape, differs from the app's.
"""

from __future__ import annotations

import io
import math
import numbers
import os
from pathlib import Path
from typing import Final

import numpy as np
import pygltflib  # type: ignore[import-untyped]
from numpy.typing import ArrayLike, NDArray
from PIL import Image
from scipy.spatial.transform import Rotation

import leafstudio
from leafstudio.geometry.drawn import blade_as_drawn, petiole_as_drawn
from leafstudio.io._atomic import atomic_write
from leafstudio.io._gltf_deform import (
    ClipMotion,
    add_morph_targets,
    add_skinned_petiole,
    add_weights_channels,
    blade_fields,
    clip_motion,
    loop_times_s,
)
from leafstudio.model import LeafModel, Petiole
from leafstudio.motion import DeformParams, WindParams

__all__ = [
    "ALPHA_CUTOFF",
    "LEAF_TO_GLTF_QUATERNION_XYZW",
    "LEAF_TO_GLTF_ROTATION",
    "MAX_KEYFRAMES",
    "METRES_PER_CM",
    "PETIOLE_BASE_COLOR",
    "ROUGHNESS",
    "ClipMotion",
    "clip_motion",
    "export_gltf",
    "keyframe_times_s",
    "rotation_quaternions_xyzw",
]

FloatArray = NDArray[np.float64]

#: Metres in one centimetre: glTF lengths are metres, the leaf frame's are centimetres.
METRES_PER_CM: Final = 0.01

#: Most keyframes :func:`export_gltf` bakes (``floor(seconds * fps) + 1``).
MAX_KEYFRAMES: Final = 100_000

#: Rotation (3, 3) from the rest leaf frame to glTF: columns are the images of leaf X, Y, Z.
LEAF_TO_GLTF_ROTATION: Final[FloatArray] = np.array(
    [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]], dtype=np.float64
)
LEAF_TO_GLTF_ROTATION.flags.writeable = False

#: The same rotation as a glTF quaternion ``(x, y, z, w)``: a half turn about (0, 1, 1)/sqrt(2).
LEAF_TO_GLTF_QUATERNION_XYZW: Final = (0.0, math.sqrt(0.5), math.sqrt(0.5), 0.0)

#: Linear RGBA base colour of the petiole (about sRGB #6f7a3e, a green-brown).
PETIOLE_BASE_COLOR: Final = (0.16, 0.20, 0.05, 1.0)

#: Roughness of both materials (a leaf is matt but not chalky).
ROUGHNESS: Final = 0.8

#: Alpha below which the blade's texture cuts the surface away.
ALPHA_CUTOFF: Final = 0.5

_FLOAT: Final = pygltflib.FLOAT
_ARRAY_BUFFER: Final = pygltflib.ARRAY_BUFFER
_ELEMENT_ARRAY_BUFFER: Final = pygltflib.ELEMENT_ARRAY_BUFFER
_LINEAR_FILTER: Final = 9729
_LINEAR_MIPMAP_LINEAR: Final = 9987
_CLAMP_TO_EDGE: Final = 33071


def export_gltf(
    model: LeafModel,
    path: str | os.PathLike[str],
    *,
    seconds: float = 10.0,
    fps: float = 30.0,
    deform: DeformParams | None = None,
    wind: WindParams | None = None,
    loop_s: float | None = None,
) -> None:
    """Write `model` as binary glTF 2.0 with its motion baked as keyframes.

    Parameters
    ----------
    model : LeafModel
        The leaf: blade mesh and texture, petiole, and the motion to bake (paper eq. 9-13).
    path : str or os.PathLike
        The ``.glb`` file to write (any suffix but ``.gltf``, which names the JSON flavour).
        Written atomically: a temporary file in the same folder is fsynced and renamed over
        `path`, so a crash leaves the old file or the new one, never half of one.
    seconds : float, keyword-only
        Length of the baked animation, > 0.
    fps : float, keyword-only
        Keyframes per second, > 0; keyframe ``i`` is at ``i / fps`` seconds, for
        ``i = 0 .. floor(seconds * fps)``. That must make 2 to :data:`MAX_KEYFRAMES` keys.
    deform : DeformParams, keyword-only, optional
        Bend the blade: six morph targets with an animated ``weights`` channel, and the
        petiole skinned so its base stays and its top follows the blade (module notes of
        :mod:`leafstudio.io._gltf_deform`). None: today's rigid leaf, the same file.
    wind : WindParams, keyword-only, optional
        Bake :func:`~leafstudio.motion.wind_pose` in this wind (and scale the modes by it).
    loop_s : float, keyword-only, optional
        A seamless loop of this length (replacing `seconds`): keys at
        ``loop_frame_times(loop_s, fps)`` and at ``t = loop_s``, which holds the first
        frame's pose and weights again; every channel and the gusts loop. ``loop_s * fps``
        must be a whole number.

    Raises
    ------
    ValueError
        Naming the argument: `model` not a LeafModel, `path` ending in ``.gltf``, `seconds`
        or `fps` not a finite number > 0, or fewer than 2 or more than
        :data:`MAX_KEYFRAMES` keyframes.
    OSError
        When the file cannot be written (e.g. the folder does not exist).

    Notes
    -----
    See the module notes for the frame mapping (cm -> m, leaf frame -> glTF +Y up), the
    node tree and the rigid-leaf simplification.

    Examples
    --------
    >>> from leafstudio.digitize.build import build_leaf
    >>> model = build_leaf("samples/cornus_sample_scan.png")  # doctest: +SKIP
    >>> export_gltf(model, "leaf.glb", seconds=5.0, fps=24.0)  # doctest: +SKIP
    """
    if not isinstance(model, LeafModel):
        raise ValueError(f"model: must be a LeafModel, got {type(model).__name__}")
    target = Path(os.fspath(path))
    if target.suffix.lower() == ".gltf":
        raise ValueError(f"path: export_gltf writes binary glTF, use a .glb suffix, got {target}")
    if loop_s is None:
        times_s = keyframe_times_s(seconds, fps)
    else:
        times_s = loop_times_s(_positive_finite(loop_s, "loop_s"), _positive_finite(fps, "fps"))
        if len(times_s) > MAX_KEYFRAMES:
            raise ValueError(f"loop_s, fps: at most {MAX_KEYFRAMES} keyframes")
    motion = clip_motion(model.motion, times_s, deform=deform, wind=wind, loop_s=loop_s)
    data = _build_glb(model, motion.times_s, motion.transforms, motion.weights, deform)
    atomic_write(target, data)


def keyframe_times_s(seconds: float, fps: float) -> FloatArray:
    """The keyframe times ``i / fps`` for ``i = 0 .. floor(seconds * fps)``, in seconds.

    Parameters
    ----------
    seconds : float
        Animation length, finite and > 0.
    fps : float
        Keyframes per second, finite and > 0.

    Returns
    -------
    ndarray, shape (n,)
        ``2 <= n <= MAX_KEYFRAMES``; the last time is ``<= seconds`` (equal when
        ``seconds * fps`` is a whole number, up to rounding).

    Raises
    ------
    ValueError
        Naming the argument, as :func:`export_gltf`.

    Examples
    --------
    >>> keyframe_times_s(0.1, 30.0).tolist()
    [0.0, 0.03333333333333333, 0.06666666666666667, 0.1]
    """
    seconds_f = _positive_finite(seconds, "seconds")
    fps_f = _positive_finite(fps, "fps")
    product = seconds_f * fps_f
    if not math.isfinite(product) or product >= MAX_KEYFRAMES:
        raise ValueError(
            f"seconds, fps: seconds * fps + 1 keyframes must be at most {MAX_KEYFRAMES}, "
            f"got seconds={seconds_f!r}, fps={fps_f!r}"
        )
    # A relative tolerance so that e.g. 0.3 s at 10 fps (2.9999999999999996) keeps its key at 0.3.
    intervals = math.floor(product * (1.0 + 1e-12))
    if intervals < 1:
        raise ValueError(
            f"seconds, fps: need at least 2 keyframes (seconds * fps >= 1), "
            f"got seconds={seconds_f!r}, fps={fps_f!r}"
        )
    times = np.arange(intervals + 1, dtype=np.float64) / fps_f
    if not np.all(np.diff(times.astype(np.float32)) > 0.0):
        raise ValueError(
            f"seconds, fps: keyframe times {1.0 / fps_f!r} s apart up to {times[-1]!r} s "
            "are not distinct in float32"
        )
    return times


def rotation_quaternions_xyzw(matrices: ArrayLike) -> FloatArray:
    """Unit quaternions ``(x, y, z, w)`` of rotation matrices, sign-continuous along axis 0.

    Parameters
    ----------
    matrices : array_like, shape (n, 3, 3) or (n, 4, 4)
        Rotation matrices (column vectors), or rigid transforms whose upper-left 3x3 block is
        used.

    Returns
    -------
    ndarray, shape (n, 4)
        Normalised quaternions, glTF's component order. The first has ``w >= 0``; each next
        one has its sign flipped when its dot product with the previous one is negative, so
        that interpolating neighbours (slerp) takes the short way round.

    Examples
    --------
    >>> half_turn_about_z = [[[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]]
    >>> rotation_quaternions_xyzw(half_turn_about_z).round(6).tolist()
    [[0.0, 0.0, 1.0, 0.0]]
    """
    m = np.asarray(matrices, dtype=np.float64)
    if m.ndim != 3 or m.shape[1:] not in ((3, 3), (4, 4)):
        raise ValueError(f"matrices: must have shape (n, 3, 3) or (n, 4, 4), got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError("matrices: contains NaN or infinite values")
    if m.shape[0] == 0:
        return np.zeros((0, 4))
    q = np.asarray(Rotation.from_matrix(m[:, :3, :3]).as_quat(), dtype=np.float64)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    if q[0, 3] < 0.0:
        q[0] = -q[0]
    # s_i = s_(i-1) * sign(q_i . q_(i-1)) keeps every neighbouring dot product >= 0.
    steps = np.where(np.einsum("ij,ij->i", q[1:], q[:-1]) < 0.0, -1.0, 1.0)
    signs = np.concatenate([[1.0], np.cumprod(steps)])
    return np.asarray(q * signs[:, None], dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# building the file


class _GlbBuilder:
    """Collects buffer views and accessors over one binary blob (4-byte aligned)."""

    def __init__(self) -> None:
        self.gltf = pygltflib.GLTF2()
        self._blob = bytearray()

    def _view(self, data: bytes, target: int | None) -> int:
        self._blob.extend(b"\0" * (-len(self._blob) % 4))
        view = pygltflib.BufferView(
            buffer=0, byteOffset=len(self._blob), byteLength=len(data), target=target
        )
        self._blob.extend(data)
        self.gltf.bufferViews.append(view)
        return len(self.gltf.bufferViews) - 1

    def floats(
        self,
        values: ArrayLike,
        kind: str,
        *,
        target: int | None = None,
        bounds: bool = False,
    ) -> int:
        """A float32 accessor of type `kind` ("SCALAR", "VEC2", ...); min/max when `bounds`."""
        arr = np.ascontiguousarray(values, dtype="<f4")
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}[kind]
        arr = arr.reshape(-1, width)
        accessor = pygltflib.Accessor(
            bufferView=self._view(arr.tobytes(), target),
            componentType=_FLOAT,
            count=int(arr.shape[0]),
            type=kind,
        )
        if bounds:
            accessor.min = [float(v) for v in arr.min(axis=0)]
            accessor.max = [float(v) for v in arr.max(axis=0)]
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def bytes_vec4(self, values: ArrayLike) -> int:
        """An unsigned-byte VEC4 vertex accessor (a skin's ``JOINTS_0``)."""
        arr = np.ascontiguousarray(values, dtype="u1").reshape(-1, 4)
        accessor = pygltflib.Accessor(
            bufferView=self._view(arr.tobytes(), _ARRAY_BUFFER),
            componentType=pygltflib.UNSIGNED_BYTE,
            count=int(arr.shape[0]),
            type=pygltflib.VEC4,
        )
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def indices(self, triangles: ArrayLike) -> int:
        """An element-array accessor: uint16 when every index is below 65535, else uint32."""
        tri = np.asarray(triangles).reshape(-1)
        # 65535 (0xFFFF) is the primitive-restart value, which glTF forbids as an index.
        if tri.size == 0 or int(tri.max()) < 65535:
            arr = np.ascontiguousarray(tri, dtype="<u2")
            component = pygltflib.UNSIGNED_SHORT
        else:
            arr = np.ascontiguousarray(tri, dtype="<u4")
            component = pygltflib.UNSIGNED_INT
        accessor = pygltflib.Accessor(
            bufferView=self._view(arr.tobytes(), _ELEMENT_ARRAY_BUFFER),
            componentType=component,
            count=int(arr.size),
            type=pygltflib.SCALAR,
        )
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    def image_png(self, png: bytes, name: str) -> int:
        """An image stored in the binary chunk."""
        image = pygltflib.Image(bufferView=self._view(png, None), mimeType="image/png", name=name)
        self.gltf.images.append(image)
        return len(self.gltf.images) - 1

    def mesh(
        self,
        name: str,
        positions_m: FloatArray,
        normals: FloatArray,
        triangles: NDArray[np.int32],
        material: int,
        uv: FloatArray | None = None,
    ) -> int:
        """A one-primitive triangle mesh (TEXCOORD_0 when `uv` is given)."""
        attributes = pygltflib.Attributes(
            POSITION=self.floats(positions_m, "VEC3", target=_ARRAY_BUFFER, bounds=True),
            NORMAL=self.floats(normals, "VEC3", target=_ARRAY_BUFFER),
        )
        if uv is not None:
            attributes.TEXCOORD_0 = self.floats(uv, "VEC2", target=_ARRAY_BUFFER)
        primitive = pygltflib.Primitive(
            attributes=attributes,
            indices=self.indices(triangles),
            material=material,
            mode=pygltflib.TRIANGLES,
        )
        self.gltf.meshes.append(pygltflib.Mesh(name=name, primitives=[primitive]))
        return len(self.gltf.meshes) - 1

    def node(self, name: str, **fields: object) -> int:
        """Append a node and return its index."""
        self.gltf.nodes.append(pygltflib.Node(name=name, **fields))
        return len(self.gltf.nodes) - 1

    def to_bytes(self) -> bytes:
        """The finished GLB (header, JSON chunk, BIN chunk)."""
        self._blob.extend(b"\0" * (-len(self._blob) % 4))
        self.gltf.buffers = [pygltflib.Buffer(byteLength=len(self._blob))]
        self.gltf.set_binary_blob(bytes(self._blob))
        return b"".join(self.gltf.save_to_bytes())


def _build_glb(
    model: LeafModel,
    times_s: FloatArray,
    transforms: FloatArray,
    weights: FloatArray,
    deform: DeformParams | None,
) -> bytes:
    """Assemble the whole ``.glb``: asset, blade, petiole, node tree, scene and animation."""
    builder = _GlbBuilder()
    gltf = builder.gltf
    gltf.asset = pygltflib.Asset(
        version="2.0",
        generator=f"LeafStudio {leafstudio.__version__} (pygltflib {pygltflib.__version__})",
    )
    lamina = _add_lamina(builder, model)
    children = [lamina]
    if deform is not None:
        add_morph_targets(builder, gltf.nodes[lamina].mesh, *blade_fields(model, deform))
    elif model.petiole.present:
        children.append(_add_petiole(builder, model.petiole))

    # Motion: M(t) = [R S; 0 1] per keyframe (eq. 9-13), rotation and shift (in metres).
    quaternions = rotation_quaternions_xyzw(transforms)
    translations_m = transforms[:, :3, 3] * METRES_PER_CM
    leaf = builder.node(
        "leaf",
        children=children,
        rotation=[float(v) for v in quaternions[0].astype(np.float32)],
        translation=[float(v) for v in translations_m[0].astype(np.float32)],
    )
    root_children = [leaf]
    morphed = [lamina] if deform is not None else []
    petiole_node: int | None = None
    if deform is not None and model.petiole.present:
        base = builder.node("petiole_base")
        root_children.append(base)
        mesh = gltf.nodes[_add_petiole(builder, model.petiole)].mesh
        gltf.nodes.pop()  # the plain node; the skinned one is a scene root
        petiole_node = add_skinned_petiole(builder, model, deform, mesh, (base, leaf))
        morphed.append(petiole_node)
    root = builder.node(
        "leaf_frame",
        children=root_children,
        rotation=[float(v) for v in LEAF_TO_GLTF_QUATERNION_XYZW],
    )
    roots = [root] if petiole_node is None else [root, petiole_node]
    gltf.scenes.append(pygltflib.Scene(name="leaf", nodes=roots))
    gltf.scene = 0
    _add_wind_animation(builder, leaf, times_s, quaternions, translations_m)
    if morphed:
        add_weights_channels(builder, morphed, weights)
    return builder.to_bytes()


def _add_lamina(builder: _GlbBuilder, model: LeafModel) -> int:
    """Add the blade's sampler, texture, material (index 0), mesh and node; return the node."""
    gltf = builder.gltf
    gltf.samplers.append(
        pygltflib.Sampler(
            magFilter=_LINEAR_FILTER,
            minFilter=_LINEAR_MIPMAP_LINEAR,
            wrapS=_CLAMP_TO_EDGE,
            wrapT=_CLAMP_TO_EDGE,
        )
    )
    image = builder.image_png(_png_bytes(model.texture_rgba), "leaf scan")
    gltf.textures.append(pygltflib.Texture(sampler=0, source=image, name="leaf scan"))
    gltf.materials.append(
        pygltflib.Material(
            name="lamina",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorTexture=pygltflib.TextureInfo(index=0),
                metallicFactor=0.0,
                roughnessFactor=ROUGHNESS,
            ),
            alphaMode=pygltflib.MASK,
            alphaCutoff=ALPHA_CUTOFF,
            doubleSided=True,
        )
    )
    # The blade as the renderer draws it: the mesh and its edge skirt, for the alpha to cut.
    blade_cm, blade_normals, blade_uv, blade_triangles = blade_as_drawn(model)
    lamina_mesh = builder.mesh(
        "lamina",
        blade_cm * METRES_PER_CM,
        blade_normals,
        uv=blade_uv,
        triangles=blade_triangles,
        material=0,
    )
    return builder.node("lamina", mesh=lamina_mesh)


def _add_petiole(builder: _GlbBuilder, petiole: Petiole) -> int:
    """Add the (present) petiole's material, mesh and node; return the node."""
    gltf = builder.gltf
    gltf.materials.append(
        pygltflib.Material(
            name="petiole",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorFactor=list(PETIOLE_BASE_COLOR),
                metallicFactor=0.0,
                roughnessFactor=ROUGHNESS,
            ),
            doubleSided=True,
        )
    )
    # The petiole as the renderer draws it: capped base, taper into the midrib (its
    # arc-length fractions drive the renderer's bend; the exported leaf is rigid).
    vertices_cm, normals, triangles, _ = petiole_as_drawn(petiole)
    petiole_mesh = builder.mesh(
        "petiole",
        vertices_cm * METRES_PER_CM,
        normals,
        triangles=triangles,
        material=len(gltf.materials) - 1,
    )
    return builder.node("petiole", mesh=petiole_mesh)


def _add_wind_animation(
    builder: _GlbBuilder,
    leaf: int,
    times_s: FloatArray,
    quaternions: FloatArray,
    translations_m: FloatArray,
) -> None:
    """Add the ``wind`` animation: linear rotation and translation keys on node `leaf`."""
    times = builder.floats(times_s, "SCALAR", bounds=True)
    rotations = builder.floats(quaternions, "VEC4")
    shifts = builder.floats(translations_m, "VEC3")
    builder.gltf.animations.append(
        pygltflib.Animation(
            name="wind",
            samplers=[
                pygltflib.AnimationSampler(input=times, output=rotations, interpolation="LINEAR"),
                pygltflib.AnimationSampler(input=times, output=shifts, interpolation="LINEAR"),
            ],
            channels=[
                pygltflib.AnimationChannel(
                    sampler=0, target=pygltflib.AnimationChannelTarget(node=leaf, path="rotation")
                ),
                pygltflib.AnimationChannel(
                    sampler=1,
                    target=pygltflib.AnimationChannelTarget(node=leaf, path="translation"),
                ),
            ],
        )
    )


def _png_bytes(rgba: NDArray[np.uint8]) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba, dtype=np.uint8)).save(buffer, format="PNG")
    return buffer.getvalue()


def _positive_finite(value: float, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: must be a real number, got {value!r}")
    result = float(value)
    if not math.isfinite(result) or result <= 0.0:
        raise ValueError(f"{name}: must be finite and > 0, got {result!r}")
    return result
