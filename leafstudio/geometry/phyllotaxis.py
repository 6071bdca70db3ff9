"""Leaves on a stem: the stem's polyline, the phyllotaxis pattern, and where each leaf sits.

A plant (issue 17) is a stem with leaves at nodes along it. This module is its pure-numpy
geometry, in **plant coordinates**: centimetres, right-handed, +Z up (the horizontal is the
X-Y plane, as :mod:`leafstudio.motion.coherent` assumes for the wind).

- :class:`Stem` is the stem's axis, a polyline, and its radius. Arc length ``s_cm`` runs
  from the first point. Along it the stem carries a rotation-minimising frame
  (:meth:`Stem.frame_at`): the tangent T, and a normal N and binormal B = T x N that do not
  twist about the stem (parallel transport, by two reflections per vertex). N starts as
  world +X made perpendicular to the first segment (+Y when that segment runs close to X),
  so for an upright stem azimuth 0 points along +X and azimuth pi/2 along +Y.
- :class:`Phyllotaxis` says how leaves are arranged: ``"spiral"`` (one leaf per node, each
  `divergence_rad` round from the last, the golden angle by default), ``"alternate"``
  (one per node, pi apart), ``"opposite"`` (pairs pi apart, each pair a quarter turn round
  from the last: decussate) or ``"whorled"`` (`whorl_count` k leaves per node, 2 pi / k
  apart, each whorl turned pi / k from the last).
- :func:`arrange` places them: :class:`LeafPlacements`.

Each leaf's frame (docs/leaf-model.md: origin at the petiole base, Z along the petiole, Y the
blade's normal, the scanned face; X = Y x Z) is placed with its origin on the stem's surface
at the leaf's azimuth, Z leaning out from the stem tangent T by the elevation e towards the
outward radial direction r, and Y in the plane of T and r, so the scanned face looks up the
stem and in towards it (the adaxial side)::

    r = cos(az) N + sin(az) B
    Z = cos(e) T + sin(e) r
    Y = sin(e) T - cos(e) r
    X = Y x Z = T x r

A leaf with a horizontal petiole (e = pi / 2) on an upright stem faces straight up.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from functools import cached_property
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_count, check_finite, check_positive

__all__ = [
    "GOLDEN_ANGLE_RAD",
    "PATTERNS",
    "LeafPlacements",
    "Pattern",
    "Phyllotaxis",
    "Stem",
    "arrange",
    "leaf_frames",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

Pattern = Literal["alternate", "opposite", "whorled", "spiral"]
#: The arrangements :class:`Phyllotaxis` knows.
PATTERNS: tuple[Pattern, ...] = ("alternate", "opposite", "whorled", "spiral")
#: The golden angle ``2 pi (1 - 1 / phi)``, about 137.5 degrees: the spiral's divergence.
GOLDEN_ANGLE_RAD = 2.0 * math.pi * (1.0 - 2.0 / (1.0 + math.sqrt(5.0)))
#: Most nodes and leaves per whorl accepted (far beyond any plant).
MAX_NODES = 100_000
MAX_WHORL = 64


def _read_only(values: ArrayLike, dtype: type = np.float64) -> NDArray[Any]:
    """A read-only copy of `values` as `dtype`."""
    array: NDArray[Any] = np.array(values, dtype=dtype, copy=True)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Stem:
    """A stem's axis (a polyline in plant centimetres) and its radius.

    Parameters
    ----------
    points_cm : ndarray, shape (N, 3)
        The axis's points, from the stem's base, N >= 2, finite, no two consecutive points
        equal (a copy is kept, read-only).
    radius_cm : float
        The stem's radius, > 0: leaves attach on the surface this far from the axis.

    Raises
    ------
    ValueError
        Naming the field: a shape other than (N >= 2, 3), a value that is not finite, a
        zero-length segment, or a radius that is not finite and > 0.

    Notes
    -----
    Equal when the points and radius are equal (hashable likewise).
    """

    points_cm: FloatArray
    radius_cm: float

    def __post_init__(self) -> None:
        try:
            points = np.array(self.points_cm, dtype=np.float64, copy=True)
        except (TypeError, ValueError) as error:
            raise ValueError(f"points_cm: must be an (N, 3) array of numbers ({error})") from None
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 2:
            raise ValueError(f"points_cm: must have shape (N >= 2, 3), got {points.shape}")
        if not np.all(np.isfinite(points)):
            raise ValueError("points_cm: must be finite")
        steps = np.diff(points, axis=0)
        lengths = np.sqrt(np.einsum("ij,ij->i", steps, steps))
        if not np.all(lengths > 0.0):
            first = int(np.flatnonzero(~(lengths > 0.0))[0])
            raise ValueError(f"points_cm: segment {first} has zero length (points repeat)")
        points.setflags(write=False)
        object.__setattr__(self, "points_cm", points)
        object.__setattr__(self, "radius_cm", check_positive(self.radius_cm, "radius_cm"))

    @cached_property
    def _arc_cm(self) -> FloatArray:
        """Arc length at each point, from 0 to the length."""
        steps = np.diff(self.points_cm, axis=0)
        lengths = np.sqrt(np.einsum("ij,ij->i", steps, steps))
        return _read_only(np.concatenate([[0.0], np.cumsum(lengths)]))

    @cached_property
    def _tangents(self) -> FloatArray:
        """Unit direction of each segment, shape (N - 1, 3)."""
        steps = np.diff(self.points_cm, axis=0)
        return _read_only(steps / np.linalg.norm(steps, axis=1)[:, None])

    @cached_property
    def _normals(self) -> FloatArray:
        """The transported normal N of each segment, shape (N - 1, 3)."""
        return _read_only(_transported_normals(self._tangents))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Stem):
            return NotImplemented
        return self.radius_cm == other.radius_cm and np.array_equal(self.points_cm, other.points_cm)

    def __hash__(self) -> int:
        return hash((self.points_cm.shape, self.points_cm.tobytes(), self.radius_cm))

    @property
    def length_cm(self) -> float:
        """The axis's arc length in centimetres (the sum of its segments)."""
        return float(self._arc_cm[-1])

    def _segment(self, s_cm: ArrayLike) -> tuple[FloatArray, IntArray]:
        """`s_cm` as floats, checked to lie on [0, length], and the segment of each."""
        s = np.asarray(s_cm, dtype=np.float64)
        if not np.all(np.isfinite(s)):
            raise ValueError("s_cm: must be finite")
        if s.size and (s.min() < 0.0 or s.max() > self.length_cm):
            raise ValueError(
                f"s_cm: must lie in [0, {self.length_cm:g}] (the stem's length), "
                f"got [{s.min():g}, {s.max():g}]"
            )
        index = np.searchsorted(self._arc_cm, s, side="right") - 1
        return s, np.clip(index, 0, len(self._tangents) - 1).astype(np.int64)

    def point_at(self, s_cm: ArrayLike) -> FloatArray:
        """The axis's point at arc length(s) `s_cm`: shape ``s.shape + (3,)``.

        Raises
        ------
        ValueError
            For an arc length that is not finite or lies outside [0, length_cm].
        """
        s, index = self._segment(s_cm)
        along = (s - self._arc_cm[index])[..., None]
        point: FloatArray = self.points_cm[index] + along * self._tangents[index]
        return point

    def tangent_at(self, s_cm: ArrayLike) -> FloatArray:
        """The unit tangent T at `s_cm` (the segment's direction; at a vertex, the next one's)."""
        _, index = self._segment(s_cm)
        tangent: FloatArray = self._tangents[index]
        return tangent

    def frame_at(self, s_cm: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The stem's rotation-minimising frame (T, N, B) at `s_cm`, each ``s.shape + (3,)``.

        T is the unit tangent, N the transported normal, B = T x N (module docstring).
        """
        _, index = self._segment(s_cm)
        tangent = self._tangents[index]
        normal = self._normals[index]
        return tangent, normal, np.cross(tangent, normal)


def _transported_normals(tangents: FloatArray) -> FloatArray:
    """Unit normals of the segments, parallel-transported from the first (no twist).

    From segment k to k + 1 the normal goes through the reflection across the plane normal
    to ``T_k + T_{k+1}`` (which sends ``T_k`` to ``-T_{k+1}``) and then across the plane
    normal to ``T_{k+1}``: together the smallest rotation taking ``T_k`` to ``T_{k+1}``.
    """
    first = tangents[0]
    reference = np.array([1.0, 0.0, 0.0]) if abs(first[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    normal = reference - np.dot(reference, first) * first
    normals = np.empty_like(tangents)
    normals[0] = normal / np.linalg.norm(normal)
    for k in range(1, len(tangents)):  # a loop over the stem's segments, not over leaves
        n = normals[k - 1]
        half = tangents[k - 1] + tangents[k]
        squared = float(np.dot(half, half))
        if squared > 1e-24:  # a stem folding straight back keeps its normal
            n = n - (2.0 * float(np.dot(n, half)) / squared) * half
        n = n - 2.0 * float(np.dot(n, tangents[k])) * tangents[k]
        n = n - float(np.dot(n, tangents[k])) * tangents[k]  # remove rounding's drift
        normals[k] = n / np.linalg.norm(n)
    return normals


@dataclass(frozen=True)
class Phyllotaxis:
    """How leaves are arranged along a stem (the module docstring has the patterns).

    Parameters
    ----------
    pattern : {"spiral", "alternate", "opposite", "whorled"}
        The arrangement; ``"spiral"`` by default.
    divergence_rad : float
        The angle round the stem from one node's leaf to the next's, for ``"spiral"`` only
        (the golden angle :data:`GOLDEN_ANGLE_RAD` by default; finite, |value| <= 2 pi).
    node_count : int
        Number of nodes, 1 to :data:`MAX_NODES`.
    first_node_cm, last_node_cm : float
        Arc lengths along the stem of the first and last node, 0 <= first <= last; the nodes
        are evenly spaced between them (checked against the stem's length by :func:`arrange`).
        One node sits at `first_node_cm`.
    petiole_angle_rad : float
        The angle between the stem's tangent and the petiole (leaf Z), in [0, pi]; about 50
        degrees by default.
    scale : float
        Every leaf's size factor, > 0.
    size_jitter : float
        Each leaf's scale is ``scale (1 + size_jitter u)``, u uniform in [-1, 1]; in [0, 0.9].
    angle_jitter_rad : float
        Azimuth and elevation each move by ``angle_jitter_rad u``, u uniform in [-1, 1]; in
        [0, pi] (the elevation is then clipped to [0, pi]).
    seed : int
        Seed of the jitter, 0 <= seed < 2**63: the same seed gives the same plant.
    whorl_count : int
        Leaves per node of a ``"whorled"`` plant, 2 to :data:`MAX_WHORL`.

    Raises
    ------
    ValueError
        Naming the field, for a value of the wrong type or out of its range.
    """

    pattern: Pattern = "spiral"
    divergence_rad: float = GOLDEN_ANGLE_RAD
    node_count: int = 10
    first_node_cm: float = 2.0
    last_node_cm: float = 20.0
    petiole_angle_rad: float = math.radians(50.0)
    scale: float = 1.0
    size_jitter: float = 0.0
    angle_jitter_rad: float = 0.0
    seed: int = 0
    whorl_count: int = 3

    def __post_init__(self) -> None:
        if self.pattern not in PATTERNS:
            raise ValueError(f"pattern: must be one of {', '.join(PATTERNS)}, got {self.pattern!r}")
        ranges = {
            "divergence_rad": (-2.0 * math.pi, 2.0 * math.pi),
            "first_node_cm": (0.0, math.inf),
            "last_node_cm": (0.0, math.inf),
            "petiole_angle_rad": (0.0, math.pi),
            "size_jitter": (0.0, 0.9),
            "angle_jitter_rad": (0.0, math.pi),
        }
        for name, (low, high) in ranges.items():
            value = check_finite(getattr(self, name), name)
            if not low <= value <= high:
                raise ValueError(f"{name}: must be in [{low:g}, {high:g}], got {value!r}")
            object.__setattr__(self, name, value)
        if self.last_node_cm < self.first_node_cm:
            raise ValueError(
                f"last_node_cm: must be >= first_node_cm ({self.first_node_cm:g}), "
                f"got {self.last_node_cm!r}"
            )
        object.__setattr__(self, "scale", check_positive(self.scale, "scale"))
        object.__setattr__(
            self, "node_count", check_count(self.node_count, "node_count", 1, MAX_NODES)
        )
        object.__setattr__(
            self, "whorl_count", check_count(self.whorl_count, "whorl_count", 2, MAX_WHORL)
        )
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ValueError(f"seed: must be an integer, got {seed!r}")
        if not 0 <= int(seed) < 2**63:
            raise ValueError(f"seed: must be in [0, 2**63), got {seed!r}")
        object.__setattr__(self, "seed", int(seed))

    @property
    def leaves_per_node(self) -> int:
        """1 for spiral and alternate, 2 for opposite, `whorl_count` for whorled."""
        return {"opposite": 2, "whorled": self.whorl_count}.get(self.pattern, 1)

    def _base_azimuths_rad(self) -> tuple[FloatArray, IntArray]:
        """Every leaf's azimuth before jitter (not wrapped) and its node, node by node."""
        per = self.leaves_per_node
        node = np.repeat(np.arange(self.node_count, dtype=np.int64), per)
        within = np.tile(np.arange(per, dtype=np.float64), self.node_count)
        j = node.astype(np.float64)
        if self.pattern == "spiral":
            azimuth = j * self.divergence_rad
        elif self.pattern == "alternate":
            azimuth = j * math.pi
        elif self.pattern == "opposite":
            azimuth = j * (math.pi / 2.0) + within * math.pi  # decussate pairs
        else:
            k = float(per)
            azimuth = j * (math.pi / k) + within * (2.0 * math.pi / k)
        return azimuth, node


@dataclass(frozen=True, eq=False)
class LeafPlacements:
    """Where :func:`arrange` put M leaves: arrays, one row per leaf, node by node.

    Attributes
    ----------
    attach_cm : ndarray, shape (M, 3)
        The petiole base (the leaf frame's origin) in plant centimetres: on the stem's
        *surface*, `radius_cm` from its axis along the leaf's outward radial direction.
    azimuth_rad : ndarray, shape (M,)
        The leaf's angle round the stem from the stem frame's N towards B, in [0, 2 pi).
    elevation_rad : ndarray, shape (M,)
        The angle between the stem's tangent and the petiole (the petiole angle, jittered),
        in [0, pi].
    scale : ndarray, shape (M,)
        The leaf's size factor.
    node : ndarray of int64, shape (M,)
        The node (0 = nearest the stem's base) the leaf grows from.
    frames : ndarray, shape (M, 3, 3)
        Proper rotations whose columns are the leaf frame's X, Y, Z in plant coordinates: a
        point ``p`` of the leaf model (cm) sits at ``attach_cm + scale * frames @ p``.

    Notes
    -----
    The arrays are read-only; equal when every array is equal.
    """

    attach_cm: FloatArray
    azimuth_rad: FloatArray
    elevation_rad: FloatArray
    scale: FloatArray
    node: IntArray
    frames: FloatArray

    def __post_init__(self) -> None:
        m = np.asarray(self.azimuth_rad).shape[0] if np.ndim(self.azimuth_rad) else -1
        shapes = {
            "attach_cm": (m, 3),
            "azimuth_rad": (m,),
            "elevation_rad": (m,),
            "scale": (m,),
            "node": (m,),
            "frames": (m, 3, 3),
        }
        for name, shape in shapes.items():
            dtype: type = np.int64 if name == "node" else np.float64
            value = _read_only(getattr(self, name), dtype)
            if value.shape != shape:
                raise ValueError(f"{name}: must have shape {shape} (M = {m}), got {value.shape}")
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return int(self.azimuth_rad.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LeafPlacements):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
        )


def _radial_and_frames(
    tangent: FloatArray,
    normal: FloatArray,
    binormal: FloatArray,
    azimuth_rad: FloatArray,
    elevation_rad: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """The outward radial r, (M, 3), and the leaf frames, (M, 3, 3), of the module docstring."""
    radial = np.cos(azimuth_rad)[:, None] * normal + np.sin(azimuth_rad)[:, None] * binormal
    ce, se = np.cos(elevation_rad)[:, None], np.sin(elevation_rad)[:, None]
    frames = np.empty((azimuth_rad.shape[0], 3, 3))
    frames[:, :, 0] = np.cross(tangent, radial)  # X = Y x Z
    frames[:, :, 1] = se * tangent - ce * radial  # Y: the scanned face, up and inwards
    frames[:, :, 2] = ce * tangent + se * radial  # Z: the petiole
    return radial, frames


def leaf_frames(
    stem: Stem, s_cm: ArrayLike, azimuth_rad: ArrayLike, elevation_rad: ArrayLike
) -> FloatArray:
    """The frames of leaves at arc lengths `s_cm` with these angles, as :func:`arrange` makes.

    Parameters
    ----------
    stem : Stem
        The stem whose frame (T, N, B) at `s_cm` the leaves sit in.
    s_cm, azimuth_rad, elevation_rad : array_like, shape (M,)
        Each leaf's arc length, azimuth about the stem (from N towards B) and angle between
        the stem's tangent and its petiole.

    Returns
    -------
    ndarray, shape (M, 3, 3)
        Columns X, Y, Z of each leaf frame in plant coordinates (module docstring); bitwise
        the ``frames`` :func:`arrange` gives for the same values.
    """
    s = np.asarray(s_cm, dtype=np.float64).reshape(-1)
    azimuth = np.asarray(azimuth_rad, dtype=np.float64).reshape(-1)
    elevation = np.asarray(elevation_rad, dtype=np.float64).reshape(-1)
    if not s.shape == azimuth.shape == elevation.shape:
        raise ValueError(
            f"azimuth_rad: s_cm, azimuth_rad and elevation_rad must have one shape (M,), got "
            f"{s.shape}, {azimuth.shape}, {elevation.shape}"
        )
    return _radial_and_frames(*stem.frame_at(s), azimuth, elevation)[1]


def arrange(stem: Stem, phyllotaxis: Phyllotaxis) -> LeafPlacements:
    """Place the leaves of `phyllotaxis` on `stem` (module docstring: frames and patterns).

    Parameters
    ----------
    stem : Stem
        The stem's axis and radius.
    phyllotaxis : Phyllotaxis
        The pattern, the nodes' arc lengths, the petiole angle, the size and the jitter.

    Returns
    -------
    LeafPlacements
        ``node_count * leaves_per_node`` leaves, node by node. Without jitter the azimuths
        are exactly the pattern's; with it, one ``numpy.random.default_rng(seed)`` stream
        draws the azimuth, elevation and size jitter (in that order, all leaves at once), so
        the same seed gives the same plant.

    Raises
    ------
    ValueError
        ``last_node_cm`` beyond the stem's length (naming the field).

    Examples
    --------
    >>> stem = Stem(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 30.0]]), radius_cm=0.3)
    >>> leaves = arrange(stem, Phyllotaxis(pattern="opposite", node_count=4))
    >>> leaves.frames.shape
    (8, 3, 3)
    """
    if not isinstance(stem, Stem):
        raise ValueError(f"stem: must be a Stem, got {stem!r}")
    if not isinstance(phyllotaxis, Phyllotaxis):
        raise ValueError(f"phyllotaxis: must be a Phyllotaxis, got {phyllotaxis!r}")
    p = phyllotaxis
    if p.last_node_cm > stem.length_cm:
        raise ValueError(
            f"last_node_cm: must be <= the stem's length ({stem.length_cm:g} cm), "
            f"got {p.last_node_cm!r}"
        )
    base, node = p._base_azimuths_rad()
    m = base.shape[0]
    jitter = np.random.default_rng(p.seed).uniform(-1.0, 1.0, size=(3, m))
    azimuth = np.mod(base + p.angle_jitter_rad * jitter[0], 2.0 * math.pi)
    elevation = np.clip(p.petiole_angle_rad + p.angle_jitter_rad * jitter[1], 0.0, math.pi)
    scale = p.scale * (1.0 + p.size_jitter * jitter[2])
    s = np.linspace(p.first_node_cm, p.last_node_cm, p.node_count)[node]
    radial, frames = _radial_and_frames(*stem.frame_at(s), azimuth, elevation)
    return LeafPlacements(
        attach_cm=stem.point_at(s) + stem.radius_cm * radial,
        azimuth_rad=azimuth,
        elevation_rad=elevation,
        scale=scale,
        node=node,
        frames=frames,
    )
