"""The blade's deformation modes as per-vertex fields: bend, fold and flutter (pure numpy).

A deformed leaf is linear in its mode fields (``docs/motion-beyond.md``):

::

    p(t) = p0 + sum_k w_k(t) D_k(p0)        n(t) = normalize(n0 + sum_k w_k(t) N_k(p0))

with the six weights ``theta, theta**2, alpha, alpha**2, f_s, f_c`` of
:func:`~leafstudio.motion.deform_params.deform_weights` (:data:`FIELD_NAMES`). The renderer
passes ``D_k`` and ``N_k`` as vertex attributes and ``w_k`` as uniforms; glTF writes them as
morph targets (POSITION and NORMAL deltas) with animated weights. The deformation acts in the
leaf's local frame, before the pose of eq. (9)-(13).

The fields live on the **blade frame** (:class:`BladeFrame`): the junction j (where the
petiole meets the blade; the origin for a leaf without one), the midrib direction e_u (j to
the tip, in the blade's plane), e_w = Y x e_u across it, the blade's length L (largest u) and
half-width W (largest |w|). With ``u = (p - j).e_u``, ``w = (p - j).e_w``, ``u+ = max(u, 0)``
and ``r(u) = smoothstep(u+ / (RAMP_FRACTION L))``:

- bend (weight theta): ``Y u+**2 / (2 L)``; bend2 (theta**2): ``-e_u u+**3 / (6 L**2)``. The
  arc of constant curvature theta / L to second order: the midrib keeps its length to
  ``theta**4 / 8`` (0.05 % at the tip at 0.25 rad).
- fold (alpha): ``Y r w**2 / (2 W)``; fold2 (alpha**2): ``-e_w r**2 w**3 / (6 W**2)``: a cup
  about the midrib whose edge (at |w| = W) slopes by alpha, to second order again.
- flutter (f_s, f_c): ``Y r (w / W)**2 sin(k u)`` and ``... cos(k u)``, ``k = 2 pi /
  wavelength``: zero on the midrib, growing towards the edge.

Every field vanishes, with its first derivatives, for u <= 0: the blade's base, the junction
and the whole petiole tube stay where they are, and the blade stays attached. The petiole is
given fields by the same functions (:func:`petiole_mode_fields`): zero on the tube, the
blade's own on the taper that continues it into the midrib. The petiole's bend under the pose
is the renderer's (``shaders/scene.vert``): linear blend skinning between the fixed base and
the posed leaf with weight ``smoothstep(s)`` of the arc fraction s (:func:`petiole_skin_weights`,
:func:`pose_petiole_points`); glTF's skinning with two joints is the same formula, applied,
as there, after the morph targets.

Normal fields are the exact normals' Taylor coefficients: for a field of Jacobian G the
normal is ``normalize(cof(I + w G) n0)``; :func:`mode_normal_fields` differentiates it at
w = 0 (first order, and second order for the squared weights), so lighting follows the bend.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.drawn import (
    ImageMapping,
    PetioleShape,
    TexturedBlade,
    blade_as_drawn,
    petiole_as_drawn,
)
from leafstudio.motion.deform_params import FIELD_NAMES, DeformParams, DeformWeights

__all__ = [
    "FIELD_NAMES",
    "RAMP_FRACTION",
    "BladeFrame",
    "DeformFields",
    "DeformParams",
    "DeformableLeaf",
    "blade_frame",
    "blade_frame_of",
    "blade_mode_fields",
    "deform_normals",
    "deform_points",
    "edge_strain",
    "flipped_triangles",
    "mode_fields",
    "mode_normal_fields",
    "petiole_mode_fields",
    "petiole_skin_weights",
    "pose_petiole_points",
    "subdivide",
    "vertices_per_wavelength",
]

F64 = NDArray[np.float64]
I32 = NDArray[np.int32]

#: The fold and the flutter grow from 0 at the junction to full over this fraction of L.
RAMP_FRACTION = 0.25
#: Step of the finite differences that give the fields' Jacobians, as a fraction of L.
_JACOBIAN_STEP = 1e-5
#: Weight step of the normals' Taylor coefficients (radians or centimetres).
_NORMAL_STEP = 1e-3
_Y = np.array([0.0, 1.0, 0.0])


class LeafMapping(ImageMapping, Protocol):
    """What is read of a :class:`~leafstudio.model.LeafFrame` here: both directions."""

    def to_leaf_cm(self, points_px: ArrayLike) -> F64:
        """Image points ``(row, col)`` (N, 2) to leaf-frame points (N, 3)."""
        ...


class LeafPoints(Protocol):
    """What is read of a :class:`~leafstudio.model.Landmarks`."""

    @property
    def junction_px(self) -> tuple[float, float]:
        """Where the petiole meets the blade."""
        ...

    @property
    def tip_px(self) -> tuple[float, float]:
        """The blade's tip."""
        ...


class PresentPetiole(PetioleShape, Protocol):
    """A :class:`~leafstudio.model.Petiole`, which may be absent."""

    @property
    def present(self) -> bool:
        """Whether the scan shows a petiole."""
        ...


class DeformableLeaf(TexturedBlade, Protocol):
    """What is read of a :class:`~leafstudio.model.LeafModel` to deform it."""

    @property
    def frame(self) -> LeafMapping:
        """The leaf frame in the scan."""
        ...

    @property
    def landmarks(self) -> LeafPoints:
        """The junction and the tip."""
        ...

    @property
    def petiole(self) -> PresentPetiole:
        """The petiole (possibly absent)."""
        ...


@dataclass(frozen=True)
class BladeFrame:
    """Where the modes are measured from (module docstring): junction, midrib, size.

    Attributes
    ----------
    junction_cm : ndarray, shape (3,)
        j, the blade's base on the petiole.
    axis : ndarray, shape (3,)
        e_u, unit, along the midrib towards the tip (in the plane y = 0).
    across : ndarray, shape (3,)
        e_w = Y x e_u.
    length_cm : float
        L, the blade's largest u (> 0).
    half_width_cm : float
        W, the blade's largest |w| (> 0).
    """

    junction_cm: F64
    axis: F64
    across: F64
    length_cm: float
    half_width_cm: float

    @property
    def ramp_cm(self) -> float:
        """Length over which the fold and flutter grow from the junction."""
        return RAMP_FRACTION * self.length_cm


@dataclass(frozen=True)
class DeformFields:
    """The six mode fields of some vertices (:data:`FIELD_NAMES` order).

    Attributes
    ----------
    positions : ndarray, shape (6, V, 3)
        D_k, leaf-frame centimetres per unit weight.
    normals : ndarray, shape (6, V, 3)
        N_k, normal change per unit weight.
    """

    positions: F64
    normals: F64


def blade_frame(vertices_cm: ArrayLike, junction_cm: ArrayLike, tip_cm: ArrayLike) -> BladeFrame:
    """The blade frame of a blade mesh, from its junction and tip (leaf-frame cm).

    The midrib direction is the junction-to-tip chord in the plane y = 0 (+Z when the two
    coincide); L and W are measured on `vertices_cm` (at least 1e-6 cm).
    """
    v = np.asarray(vertices_cm, dtype=np.float64).reshape(-1, 3)
    j = np.asarray(junction_cm, dtype=np.float64).reshape(3).copy()
    chord = np.asarray(tip_cm, dtype=np.float64).reshape(3) - j
    chord[1] = 0.0
    norm = float(np.linalg.norm(chord))
    axis = chord / norm if norm > 1e-9 else np.array([0.0, 0.0, 1.0])
    across = np.cross(_Y, axis)
    d = v - j
    length = max(float((d @ axis).max(initial=0.0)), 1e-6)
    half_width = max(float(np.abs(d @ across).max(initial=0.0)), 1e-6)
    return BladeFrame(j, axis, across, length, half_width)


def blade_frame_of(model: DeformableLeaf) -> BladeFrame:
    """The blade frame of a model: its petiole's end (or junction landmark) and tip."""
    if model.petiole.present:
        junction = np.asarray(model.petiole.centreline_cm, dtype=np.float64)[-1]
    else:
        junction = model.frame.to_leaf_cm([model.landmarks.junction_px])[0]
    tip = model.frame.to_leaf_cm([model.landmarks.tip_px])[0]
    return blade_frame(model.mesh.vertices_cm, junction, tip)


def _smoothstep(x: F64) -> F64:
    c = np.clip(x, 0.0, 1.0)
    return np.asarray(c * c * (3.0 - 2.0 * c), dtype=np.float64)


def mode_fields(frame: BladeFrame, points_cm: ArrayLike, wavelength_cm: float) -> F64:
    """The six displacement fields D_k at `points_cm` (N, 3): shape (6, N, 3), cm per weight."""
    p = np.asarray(points_cm, dtype=np.float64).reshape(-1, 3)
    d = p - frame.junction_cm
    u = d @ frame.axis
    w = d @ frame.across
    up = np.maximum(u, 0.0)
    length, width = frame.length_cm, frame.half_width_cm
    r = _smoothstep(up / frame.ramp_cm)
    profile = r * (w / width) ** 2
    k = 2.0 * math.pi / wavelength_cm
    y = _Y[None, :]
    fields = np.empty((len(FIELD_NAMES), len(p), 3))
    fields[0] = y * (up * up / (2.0 * length))[:, None]
    fields[1] = -frame.axis[None, :] * (up**3 / (6.0 * length * length))[:, None]
    fields[2] = y * (r * w * w / (2.0 * width))[:, None]
    fields[3] = -frame.across[None, :] * (r * r * w**3 / (6.0 * width * width))[:, None]
    fields[4] = y * (profile * np.sin(k * u))[:, None]
    fields[5] = y * (profile * np.cos(k * u))[:, None]
    return fields


def _jacobians(frame: BladeFrame, points: F64, wavelength_cm: float) -> F64:
    """dD_k/dp at `points`, shape (6, N, 3, 3) (row: the field's component), by central steps."""
    h = _JACOBIAN_STEP * frame.length_cm
    out = np.empty((len(FIELD_NAMES), len(points), 3, 3))
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = h
        ahead = mode_fields(frame, points + step, wavelength_cm)
        behind = mode_fields(frame, points - step, wavelength_cm)
        out[..., axis] = (ahead - behind) / (2.0 * h)
    return out


def _normal_under(jacobian: F64, normals: F64) -> F64:
    """Unit normals after the map of Jacobian ``I + jacobian`` (N, 3, 3): ``cof(F) n``."""
    f = np.eye(3)[None, :, :] + jacobian
    n = np.linalg.solve(np.swapaxes(f, 1, 2), normals[..., None])[..., 0]
    return np.asarray(n / np.linalg.norm(n, axis=1, keepdims=True), dtype=np.float64)


def mode_normal_fields(
    frame: BladeFrame, points_cm: ArrayLike, normals: ArrayLike, wavelength_cm: float
) -> F64:
    """The six normal fields N_k at `points_cm` of rest `normals` (unit): shape (6, N, 3).

    N for theta and alpha is the first derivative of the exact normal at 0, N for theta**2
    and alpha**2 half its second derivative (with the squared field's own first derivative),
    and N for f_s, f_c the first derivative: ``normalize(n0 + sum w_k N_k)`` is the exact
    normal to second order in theta and alpha and first order in the flutter.
    """
    p = np.asarray(points_cm, dtype=np.float64).reshape(-1, 3)
    n0 = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    g = _jacobians(frame, p, wavelength_cm)
    a = _NORMAL_STEP
    out = np.empty((len(FIELD_NAMES), len(p), 3))
    for first in (0, 2):  # (bend, bend2) and (fold, fold2): F = I + w G1 + w**2 G2
        plus = _normal_under(a * g[first] + a * a * g[first + 1], n0)
        minus = _normal_under(-a * g[first] + a * a * g[first + 1], n0)
        out[first] = (plus - minus) / (2.0 * a)
        out[first + 1] = (plus + minus - 2.0 * n0) / (2.0 * a * a)
    for single in (4, 5):
        plus = _normal_under(a * g[single], n0)
        minus = _normal_under(-a * g[single], n0)
        out[single] = (plus - minus) / (2.0 * a)
    return out


def _fields(frame: BladeFrame, vertices: F64, normals: F64, wavelength_cm: float) -> DeformFields:
    return DeformFields(
        positions=mode_fields(frame, vertices, wavelength_cm),
        normals=mode_normal_fields(frame, vertices, normals, wavelength_cm),
    )


def blade_mode_fields(
    model: DeformableLeaf, params: DeformParams | None = None
) -> tuple[BladeFrame, DeformFields]:
    """The blade frame and the mode fields of the blade *as drawn* (:func:`blade_as_drawn`).

    One field value per vertex of ``blade_as_drawn(model)`` (the mesh and its skirt), in
    that order, with the flutter wavelength of `params` (default :class:`DeformParams`).
    """
    wavelength = (params or DeformParams()).flutter_wavelength_cm
    frame = blade_frame_of(model)
    vertices, normals, _, _ = blade_as_drawn(model)
    return frame, _fields(frame, vertices, normals, wavelength)


def petiole_mode_fields(
    model: DeformableLeaf, frame: BladeFrame, params: DeformParams | None = None
) -> DeformFields:
    """The mode fields of the petiole as drawn (:func:`petiole_as_drawn`), vertex by vertex.

    The blade's own fields at the petiole's vertices: zero along the tube (u <= 0), the
    blade's displacement on the taper, so the blade stays on the petiole. `model` must have
    a petiole.
    """
    if not model.petiole.present:
        raise ValueError("petiole: the model has none")
    wavelength = (params or DeformParams()).flutter_wavelength_cm
    vertices, normals, _, _ = petiole_as_drawn(model.petiole)
    unit = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return _fields(frame, vertices, unit, wavelength)


def _weights(weights: DeformWeights | ArrayLike) -> F64:
    if isinstance(weights, DeformWeights):
        return weights.stacked
    return np.asarray(weights, dtype=np.float64)


def deform_points(rest_cm: ArrayLike, fields: F64, weights: DeformWeights | ArrayLike) -> F64:
    """``p0 + sum_k w_k D_k``: shape ``times + (V, 3)`` for weights of shape ``times + (6,)``."""
    w = _weights(weights)
    rest = np.asarray(rest_cm, dtype=np.float64)
    return np.asarray(rest + np.einsum("...k,kvc->...vc", w, fields), dtype=np.float64)


def deform_normals(rest: ArrayLike, fields: F64, weights: DeformWeights | ArrayLike) -> F64:
    """``normalize(n0 + sum_k w_k N_k)``, shaped as :func:`deform_points`."""
    n = deform_points(rest, fields, weights)
    return np.asarray(n / np.linalg.norm(n, axis=-1, keepdims=True), dtype=np.float64)


def petiole_skin_weights(arc: ArrayLike) -> F64:
    """The petiole's blend weight ``smoothstep(s)`` of arc fraction s: 0 at the base, 1 on top.

    glTF's skin with a fixed root joint and the ``leaf`` joint weights them ``(1 - w, w)``.
    """
    return _smoothstep(np.asarray(arc, dtype=np.float64))


def pose_petiole_points(points_cm: ArrayLike, arc: ArrayLike, transform: ArrayLike) -> F64:
    """Petiole points (deformed or rest, (V, 3)) under the pose `transform` (4, 4), as drawn.

    ``(1 - w) p + w (M p)`` with ``w = smoothstep(s)``: the base stays, the top moves with
    the blade (``shaders/scene.vert``); the blade itself is ``M p``.
    """
    p = np.asarray(points_cm, dtype=np.float64)
    m = np.asarray(transform, dtype=np.float64)
    posed = p @ m[:3, :3].T + m[:3, 3]
    w = petiole_skin_weights(arc)[:, None]
    return np.asarray((1.0 - w) * p + w * posed, dtype=np.float64)


def _edges(triangles: ArrayLike) -> NDArray[np.int64]:
    t = np.asarray(triangles, dtype=np.int64)
    edges = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    return np.asarray(np.unique(edges, axis=0), dtype=np.int64)


def edge_strain(rest_cm: ArrayLike, deformed_cm: ArrayLike, triangles: ArrayLike) -> F64:
    """``|l / l0 - 1|`` of every mesh edge; `deformed_cm` may have leading time axes."""
    e = _edges(triangles)
    rest = np.asarray(rest_cm, dtype=np.float64)
    moved = np.asarray(deformed_cm, dtype=np.float64)
    l0 = np.linalg.norm(rest[e[:, 1]] - rest[e[:, 0]], axis=-1)
    l1 = np.linalg.norm(moved[..., e[:, 1], :] - moved[..., e[:, 0], :], axis=-1)
    return np.asarray(np.abs(l1 / np.maximum(l0, 1e-12) - 1.0), dtype=np.float64)


def flipped_triangles(rest_cm: ArrayLike, deformed_cm: ArrayLike, triangles: ArrayLike) -> int:
    """How many (triangle, time) pairs face against their rest normal (``n . n0 <= 0``)."""
    t = np.asarray(triangles, dtype=np.int64)
    rest = np.asarray(rest_cm, dtype=np.float64)
    moved = np.asarray(deformed_cm, dtype=np.float64)
    n0 = np.cross(rest[t[:, 1]] - rest[t[:, 0]], rest[t[:, 2]] - rest[t[:, 0]])
    a, b, c = (moved[..., t[:, i], :] for i in range(3))
    n1 = np.cross(b - a, c - a)
    return int(np.count_nonzero(np.einsum("...ij,ij->...i", n1, n0) <= 0.0))


def vertices_per_wavelength(
    vertices_cm: ArrayLike, triangles: ArrayLike, wavelength: float
) -> float:
    """The flutter's wavelength over the mesh's longest edge: its worst sampling."""
    v = np.asarray(vertices_cm, dtype=np.float64)
    e = _edges(triangles)
    longest = float(np.linalg.norm(v[e[:, 1]] - v[e[:, 0]], axis=1).max(initial=0.0))
    return math.inf if longest == 0.0 else wavelength / longest


def subdivide(vertices: ArrayLike, uv: ArrayLike, triangles: ArrayLike) -> tuple[F64, F64, I32]:
    """One 1-to-4 midpoint subdivision: every edge split once, shared edges shared.

    The blade's uv is an affine function of its (x, z) (the scan's mapping), so the midpoints'
    averaged uv is exact. Winding is kept. Returns ``(vertices, uv, triangles)``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    tex = np.asarray(uv, dtype=np.float64)
    t = np.asarray(triangles, dtype=np.int64)
    pairs = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    edges, inverse = np.unique(np.sort(pairs, axis=1), axis=0, return_inverse=True)
    mid = len(v) + inverse.reshape(3, -1)  # midpoint index of edge (0,1), (1,2), (2,0)
    m01, m12, m20 = mid
    new_v = np.concatenate([v, 0.5 * (v[edges[:, 0]] + v[edges[:, 1]])])
    new_uv = np.concatenate([tex, 0.5 * (tex[edges[:, 0]] + tex[edges[:, 1]])])
    new_t = np.concatenate(
        [
            np.stack([t[:, 0], m01, m20], 1),
            np.stack([m01, t[:, 1], m12], 1),
            np.stack([m20, m12, t[:, 2]], 1),
            np.stack([m01, m12, m20], 1),
        ]
    )
    return new_v, new_uv, new_t.astype(np.int32)
