"""A plant's leaves for instanced drawing: coarse per-model meshes and per-leaf matrices.

Pure numpy (and shapely), no GL: what :class:`~leafstudio.render.plant_renderer.PlantRenderer`
uploads.

* :func:`instance_matrices` / :class:`InstanceBuilder`: each leaf's 4 x 4 transform
  ``T(attach) . scale F . pose`` (plant centimetres), so that a point ``p`` of the leaf model
  lands at ``attach + scale * F @ (pose @ p)`` (``LeafPlacements.frames`` F and the eq. 9-13
  pose of :func:`~leafstudio.motion.coherent.plant_poses`). The placement part is constant and
  precomputed; a frame costs one batched (M, 3, 3) @ (M, 3, 4) product.
* :data:`PLANT_TO_RENDER`: plant coordinates are +Z up (:mod:`leafstudio.geometry.phyllotaxis`),
  the renderer's rest frame +Y up (its ground, hemisphere light and camera); this rotation
  ``(x, y, z) -> (x, z, -y)`` takes one to the other.
* :func:`plant_blade_mesh`: the blade for the plant view, a coarser mesh than the leaf
  view's: the model's simplified outline (``outline_cm``) grown by the drawn skirt
  (:data:`~leafstudio.geometry.drawn.SKIRT_TEXELS`) plus the tolerance, Douglas-Peucker
  simplified at that tolerance (so the polygon still contains the outline and the texture's
  alpha, not the polygon, draws the edge) and triangulated without interior refinement
  (:func:`~leafstudio.geometry.mesh.triangulate_lamina`). It is flat: the rigid pose only.
* :func:`plant_petiole_mesh`: the petiole tube at a low tessellation, both ends capped (no
  taper into the midrib: a leaf in the plant view is a few dozen pixels long).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from shapely.geometry import Polygon

from leafstudio.geometry.drawn import SKIRT_TEXELS, petiole_geometry, petiole_uv
from leafstudio.geometry.mesh import triangulate_lamina
from leafstudio.geometry.phyllotaxis import Stem
from leafstudio.model import LeafModel

__all__ = [
    "PETIOLE_SLICES",
    "PETIOLE_STACKS",
    "PLANT_TO_RENDER",
    "TRANSMIT_TINT",
    "InstanceBuilder",
    "blade_light",
    "instance_matrices",
    "leaf_sphere_cm",
    "near_to_far",
    "plant_blade_mesh",
    "plant_bounds",
    "plant_petiole_mesh",
    "plant_shadow_card",
    "shadow_bounds",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I32 = NDArray[np.int32]

#: Plant coordinates (+Z up) to the renderer's rest frame (+Y up): (x, y, z) -> (x, z, -y).
PLANT_TO_RENDER: F64 = np.array(
    [[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
#: The plant view's petiole tessellation (around, along).
PETIOLE_SLICES = 4
PETIOLE_STACKS = 1
#: Default outline tolerance as a fraction of the blade's longest extent.
TOLERANCE_FRACTION = 0.01
#: The tint of sunlight transmitted through a blade (``scene.vert``'s ``TRANSMIT_TINT``).
TRANSMIT_TINT: F64 = np.array([1.05, 1.25, 0.45])
#: The light factor's encoding exponent (``scene.vert``: ``pow(light, 1 / 2.2)``).
_ENCODE = 1.0 / 2.2


def _checked_placement(
    attach_cm: ArrayLike, frames: ArrayLike, scale: ArrayLike
) -> tuple[F64, F64, F64]:
    attach = np.asarray(attach_cm, dtype=np.float64)
    m = attach.shape[0] if attach.ndim == 2 else -1
    f = np.asarray(frames, dtype=np.float64)
    s = np.asarray(scale, dtype=np.float64).reshape(-1)
    if attach.shape != (m, 3) or f.shape != (m, 3, 3) or s.shape != (m,):
        raise ValueError(
            f"attach_cm, frames, scale: need shapes (M, 3), (M, 3, 3), (M,), got "
            f"{attach.shape}, {f.shape}, {s.shape}"
        )
    if not (np.all(np.isfinite(attach)) and np.all(np.isfinite(f)) and np.all(np.isfinite(s))):
        raise ValueError("attach_cm, frames, scale: must be finite")
    return attach, f, s


def _checked_poses(poses: ArrayLike, m: int) -> F64:
    p = np.asarray(poses, dtype=np.float64)
    if p.shape != (m, 4, 4):
        raise ValueError(f"poses: need shape ({m}, 4, 4) (one time of plant_poses), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("poses: must be finite")
    return p


@dataclass(frozen=True)
class InstanceBuilder:
    """The constant part of M leaves' transforms, and the per-frame product with their poses.

    Leaf i's transform is ``basis . T(attach_i) . [scale_i F_i] . pose_i``: its 3 x 3 part
    ``linear_i = B scale_i F_i`` and offset ``offset_i = B attach_i + b`` (``basis = [B b]``)
    are kept; :meth:`columns` multiplies in the poses.

    Attributes
    ----------
    linear : ndarray, shape (M, 3, 3)
    offset : ndarray, shape (M, 3)
    """

    linear: F64
    offset: F64

    @classmethod
    def of(
        cls,
        attach_cm: ArrayLike,
        frames: ArrayLike,
        scale: ArrayLike,
        *,
        basis: ArrayLike | None = None,
    ) -> InstanceBuilder:
        """Precompute `basis` (4 x 4 affine, identity if None) times each leaf's placement.

        Raises
        ------
        ValueError
            For wrong shapes or non-finite values.
        """
        attach, f, s = _checked_placement(attach_cm, frames, scale)
        linear = s[:, None, None] * f
        offset = attach
        if basis is not None:
            b = np.asarray(basis, dtype=np.float64)
            if b.shape != (4, 4):
                raise ValueError(f"basis: need a 4x4 affine matrix, got shape {b.shape}")
            linear = np.matmul(b[:3, :3], linear)
            offset = attach @ b[:3, :3].T + b[:3, 3]
        return cls(np.ascontiguousarray(linear), np.ascontiguousarray(offset))

    def __len__(self) -> int:
        return int(self.linear.shape[0])

    def affine(self, poses: ArrayLike | None = None) -> F64:
        """The top three rows of every leaf's transform, float64 (M, 3, 4).

        `poses` as in :meth:`columns`.
        """
        if poses is None:
            return np.concatenate([self.linear, self.offset[:, :, None]], axis=2)
        top: F64 = np.matmul(self.linear, _checked_poses(poses, len(self))[:, :3, :])  # (M, 3, 4)
        top[:, :, 3] += self.offset
        return top

    def columns(self, poses: ArrayLike | None = None, out: F32 | None = None) -> F32:
        """Every leaf's transform, column-major float32 (M, 4, 4): ``out[i, c]`` is column c.

        Parameters
        ----------
        poses : array_like, shape (M, 4, 4), optional
            Each leaf's pose (leaf-local, eq. 9-13), e.g. ``plant_poses(...).transform[t]``;
            None: every leaf at rest.
        out : ndarray, float32 (M, 4, 4), optional
            Written in place and returned (no allocation of the result per frame).

        Returns
        -------
        ndarray
            The matrices as a GL ``mat4`` attribute reads them (four columns per instance).
        """
        m = len(self)
        if out is None or out.shape != (m, 4, 4) or out.dtype != np.float32:
            out = np.empty((m, 4, 4), dtype=np.float32)
        top = self.affine(poses)
        out[:, :, :3] = top.transpose(0, 2, 1)
        out[:, :3, 3] = 0.0
        out[:, 3, 3] = 1.0
        return out


def instance_matrices(
    attach_cm: ArrayLike,
    frames: ArrayLike,
    scale: ArrayLike,
    poses: ArrayLike | None = None,
    *,
    basis: ArrayLike | None = None,
) -> F64:
    """Each leaf's 4 x 4 transform ``basis . T(attach) . scale F . pose`` (row-major, float64).

    Parameters
    ----------
    attach_cm : array_like, shape (M, 3)
        Petiole bases, plant centimetres (``LeafPlacements.attach_cm``).
    frames : array_like, shape (M, 3, 3)
        Leaf frames (``LeafPlacements.frames``).
    scale : array_like, shape (M,)
        Size factors.
    poses : array_like, shape (M, 4, 4), optional
        Leaf-local poses at one time (``plant_poses(...).transform[t]``); None: at rest.
    basis : array_like (4, 4), keyword-only, optional
        Applied last (e.g. :data:`PLANT_TO_RENDER`); identity if None.

    Returns
    -------
    ndarray, shape (M, 4, 4)
        ``out[i] @ [p, 1] = [attach_i + scale_i F_i (pose_i @ [p, 1])_xyz, 1]`` for
        ``basis`` None: where leaf i's model point p sits in the plant.
    """
    builder = InstanceBuilder.of(attach_cm, frames, scale, basis=basis)
    out = np.zeros((len(builder), 4, 4), dtype=np.float64)
    out[:, :3, :] = builder.affine(poses)
    out[:, 3, 3] = 1.0
    return out


def blade_light(
    columns: F32,
    sun_dir: ArrayLike,
    sun_rgb: ArrayLike,
    sky_rgb: ArrayLike,
    bounce_rgb: ArrayLike,
    translucency: float,
    out: F32 | None = None,
) -> F32:
    """Each flat blade's encoded diffuse light, both sides, as ``scene.vert`` computes it.

    The plant view's blade is flat (normal: the leaf frame's +Y) and rigid and the sun is
    directional, so ``side_light()``'s terms (sun, sky/ground hemisphere, transmitted sun)
    are one value per leaf: computed here once per instance instead of once per vertex.

    Parameters
    ----------
    columns : ndarray, float32 (M, 4, 4)
        The instance matrices (:meth:`InstanceBuilder.columns`, render frame); column 1 is
        the posed blade normal (up to scale).
    sun_dir : array_like (3,)
        Unit vector towards the sun, render frame.
    sun_rgb, sky_rgb, bounce_rgb : array_like (3,)
        Linear radiances of the sun and the hemisphere's sky and ground halves.
    translucency : float
        Fraction of the sun transmitted through the blade.
    out : ndarray, float32 (M, 6), optional
        Written in place and returned.

    Returns
    -------
    ndarray, float32 (M, 6)
        ``[front rgb, back rgb]``, gamma-encoded (``light ** (1 / 2.2)``); front is the side
        the normal points to.
    """
    m = int(columns.shape[0])
    if out is None or out.shape != (m, 6) or out.dtype != np.float32:
        out = np.empty((m, 6), dtype=np.float32)
    normal = np.asarray(columns[:, 1, :3], dtype=np.float64)
    normal = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)
    sun = np.asarray(sun_dir, dtype=np.float64)
    sun_c, sky, bounce = (np.asarray(c, dtype=np.float64) for c in (sun_rgb, sky_rgb, bounce_rgb))
    ndl = (normal @ sun)[:, None]
    up = 0.5 + 0.5 * normal[:, 1:2]
    transmit = float(translucency) * TRANSMIT_TINT * sun_c
    for side, sign in ((slice(0, 3), 1.0), (slice(3, 6), -1.0)):
        hemi = bounce + (sky - bounce) * (0.5 + sign * (up - 0.5))
        lit = np.maximum(sign * ndl, 0.0) * sun_c + np.maximum(-sign * ndl, 0.0) * transmit
        out[:, side] = np.power(hemi + lit, _ENCODE)
    return out


def near_to_far(columns: F32, eye: ArrayLike) -> NDArray[np.intp]:
    """The instances' order, nearest to `eye` first (by their origins, render frame).

    Drawn in this order, the depth test rejects most hidden fragments before they are
    shaded (``columns`` as :meth:`InstanceBuilder.columns` returns them).
    """
    d = np.asarray(columns[:, 3, :3], dtype=np.float32) - np.asarray(eye, dtype=np.float32)
    return np.argsort(np.einsum("ij,ij->i", d, d), kind="stable")


def shadow_bounds(
    columns: F32, centre_cm: ArrayLike, radius_cm: float, sun_dir: ArrayLike, ground_y_cm: float
) -> tuple[float, float, float, float]:
    """``(x0, z0, x1, z1)``: the ground that the leaves' shadows along the sun can reach.

    Each leaf is bounded by a sphere (`centre_cm`, `radius_cm`, leaf frame, scaled with the
    instance); its shadow on the plane ``y = ground_y_cm`` (cast as
    :meth:`~leafstudio.render.renderer.Scene.shadow_projection` casts it, ``sun_y`` at least
    0.2) lies within ``radius / sun_y`` of the shadow of its centre.

    Parameters
    ----------
    columns : ndarray, float32 (M, 4, 4)
        The instance matrices (:meth:`InstanceBuilder.columns`, render frame), M >= 1.
    """
    cols = np.asarray(columns, dtype=np.float64)
    c = np.asarray(centre_cm, dtype=np.float64)
    points = np.einsum("mjk,j->mk", cols[:, :3, :3], c) + cols[:, 3, :3]
    reach = float(radius_cm) * np.linalg.norm(cols[:, 0, :3], axis=1)
    sun = np.asarray(sun_dir, dtype=np.float64)
    sy = max(float(sun[1]), 0.2)
    q = points - np.outer((points[:, 1] - float(ground_y_cm)) / sy, sun)
    grow = reach / sy
    lo_x, lo_z = float((q[:, 0] - grow).min()), float((q[:, 2] - grow).min())
    return lo_x, lo_z, float((q[:, 0] + grow).max()), float((q[:, 2] + grow).max())


def leaf_sphere_cm(model: LeafModel) -> tuple[F64, float]:
    """A sphere ``(centre_cm, radius_cm)`` (leaf frame) around the outline and petiole."""
    pts = np.asarray(model.outline_cm, dtype=np.float64)
    if model.petiole.present:
        pts = np.vstack([pts, model.petiole.centreline_cm])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    return centre, float(np.linalg.norm(pts - centre, axis=1).max())


def plant_bounds(
    leaves: Sequence[tuple[LeafModel, ArrayLike, ArrayLike, ArrayLike]],
    stem: Stem | None,
    ground_y_cm: float | None,
    gap: float,
    motion_margin: float,
) -> tuple[F64, float, float]:
    """``(centre_cm, radius_cm, ground_y_cm)`` (render frame) of a plant's reach.

    Parameters
    ----------
    leaves : sequence of (model, attach_cm, frames, scale)
        Each model's placements (:class:`~leafstudio.render.plant_renderer.PlantLeaves`).
    stem : Stem, optional
    ground_y_cm : float, optional
        Returned as given; None: just below the lowest reach (``0.02 gap`` radii).
    gap : float
        As ``RenderSettings.ground_gap``.
    motion_margin : float
        How far a leaf may move from rest, as a fraction of its size.
    """
    centres: list[F64] = []
    radii: list[F64] = []
    for model, attach_cm, frames, scale in leaves:
        c, r = leaf_sphere_cm(model)
        builder = InstanceBuilder.of(attach_cm, frames, scale, basis=PLANT_TO_RENDER)
        centres.append(builder.linear @ c + builder.offset)
        radii.append((1.0 + motion_margin) * r * np.abs(np.asarray(scale, np.float64)))
    if stem is not None:
        pts = stem.points_cm @ PLANT_TO_RENDER[:3, :3].T
        centres.append(pts)
        radii.append(np.full(len(pts), stem.radius_cm))
    if not centres:
        return np.zeros(3), 1.0, 0.0
    c_all, r_all = np.vstack(centres), np.concatenate(radii)
    lo, hi = (c_all - r_all[:, None]).min(axis=0), (c_all + r_all[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(float((np.linalg.norm(c_all - centre, axis=1) + r_all).max()), 1e-3)
    ground = float(lo[1]) - 0.02 * gap * radius if ground_y_cm is None else float(ground_y_cm)
    return centre, radius, ground


def _upward(vertices: F64, triangles: I32) -> I32:
    """`triangles` each made counter-clockwise seen from +Y (the leaf's scanned face)."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    ny = np.cross(b - a, c - a)[:, 1]
    flipped = triangles.copy()
    down = ny < 0.0
    flipped[down, 1], flipped[down, 2] = triangles[down, 2], triangles[down, 1]
    return flipped


def plant_blade_mesh(
    model: LeafModel, tolerance_cm: float | None = None
) -> tuple[F64, F64, F64, I32]:
    """The blade as the plant view draws it: a coarse, skirted, flat mesh of the outline.

    Parameters
    ----------
    model : LeafModel
        Its ``outline_cm`` (leaf frame, y = 0), frame (for the skirt width and the uv) and
        texture.
    tolerance_cm : float, optional
        Douglas-Peucker tolerance; default :data:`TOLERANCE_FRACTION` of the outline's
        longest extent. The polygon is grown by the skirt plus this first, so it contains
        the outline.

    Returns
    -------
    vertices : ndarray, shape (V, 3)
        Leaf frame, y = 0.
    normals : ndarray, shape (V, 3)
        All +Y.
    uv : ndarray, shape (V, 2)
        Texture coordinates (:func:`~leafstudio.geometry.drawn.petiole_uv`'s mapping).
    triangles : ndarray, shape (T, 3), int32
        Counter-clockwise seen from +Y.
    """
    xz = np.asarray(model.outline_cm, dtype=np.float64)[:, [0, 2]]
    extent = float(np.ptp(xz, axis=0).max())
    tol = TOLERANCE_FRACTION * extent if tolerance_cm is None else float(tolerance_cm)
    if not (tol >= 0.0 and np.isfinite(tol)):
        raise ValueError(f"tolerance_cm: must be finite and >= 0, got {tolerance_cm!r}")
    skirt = SKIRT_TEXELS / float(model.frame.px_per_cm)
    grown = Polygon(xz).buffer(0.0).buffer(skirt + tol, join_style="mitre")
    coarse = grown.simplify(tol, preserve_topology=True)
    if not isinstance(coarse, Polygon):  # a multi-part outline: its largest part
        coarse = max(getattr(coarse, "geoms", [grown]), key=lambda g: g.area)
    coarse = Polygon(coarse.exterior)
    v2, tris = triangulate_lamina(coarse, max_edge=1e6 * max(extent, 1e-6))
    vertices = np.column_stack([v2[:, 0], np.zeros(len(v2)), v2[:, 1]])
    normals = np.tile([0.0, 1.0, 0.0], (len(v2), 1))
    triangles = _upward(vertices, np.asarray(tris, dtype=np.int32))
    return vertices, normals, petiole_uv(model, vertices), triangles


def plant_shadow_card(model: LeafModel) -> tuple[F64, F64, F64, I32]:
    """The blade's shadow caster: its texture's rectangle in the leaf plane, two triangles.

    The plant view's blade is flat and its texture maps the plane y = 0 affinely (the scan
    through ``model.frame`` and the crop, :func:`~leafstudio.geometry.drawn.petiole_uv`), so
    the texture's four corners, placed in the leaf frame, make a parallelogram on which the
    alpha cut-out (``shadow.frag``'s ``ALPHA_TEST``) draws the leaf's silhouette as the
    blade mesh does, with 4 vertices instead of the mesh's: the shadow pass costs a
    software rasteriser its vertices, one set per leaf.

    Returns
    -------
    vertices, normals, uv, triangles
        As :func:`plant_blade_mesh`: (4, 3) leaf frame at y = 0, (4, 3) all +Y, (4, 2) the
        corners (0, 0), (1, 0), (1, 1), (0, 1), (2, 3) counter-clockwise seen from +Y.
    """
    h, w = model.texture_rgba.shape[:2]
    row0, col0 = model.texture_origin_px
    uv = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    # petiole_uv's u = (col - col0 + 0.5) / w, v = (row - row0 + 0.5) / h, inverted
    rows_cols = np.column_stack([uv[:, 1] * h + row0 - 0.5, uv[:, 0] * w + col0 - 0.5])
    vertices = model.frame.to_leaf_cm(rows_cols)
    vertices[:, 1] = 0.0
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    triangles = _upward(vertices, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32))
    return vertices, normals, uv, triangles


def plant_petiole_mesh(model: LeafModel) -> tuple[F64, F64, F64, F32, I32] | None:
    """The petiole tube at :data:`PETIOLE_SLICES` x :data:`PETIOLE_STACKS`, or None if absent.

    Returns
    -------
    tuple or None
        ``(vertices, normals, uv, arc, triangles)``, leaf frame (see
        :func:`~leafstudio.geometry.drawn.petiole_geometry`).
    """
    if not model.petiole.present:
        return None
    v, n, t, s = petiole_geometry(model.petiole, PETIOLE_SLICES, PETIOLE_STACKS, merge_radii=0.0)
    return v, n, petiole_uv(model, v), s, np.asarray(t, dtype=np.int32)
