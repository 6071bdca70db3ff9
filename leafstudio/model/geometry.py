"""The leaf's geometry in the leaf frame: the petiole tube and the textured blade mesh."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from leafstudio._checks import check_count, check_non_negative, check_positive
from leafstudio.model._arrays import FloatArray, IntArray, finite_points

__all__ = [
    "LaminaMesh",
    "Petiole",
]


@dataclass(frozen=True, eq=False)
class Petiole:
    """The petiole, drawn as a tapered tube (the paper's ``gluCylinder``) along a centreline.

    Parameters
    ----------
    present : bool
        False when the scan shows no petiole; then every length is 0 and the centreline is
        empty (use :meth:`absent`).
    length_cm : float
        Arc length of the centreline, base to junction.
    base_radius_cm, top_radius_cm : float
        The tube's radius at the free end and at the blade (gluCylinder's ``base`` and
        ``top``).
    centreline_cm : ndarray, shape (K, 3)
        From the base (the leaf frame's origin, so the first point is (0, 0, 0)) to the
        junction with the blade, in the plane y = 0. K >= 2 when present, 0 otherwise.
    slices, stacks : int
        gluCylinder's subdivisions around and along the tube.

    Notes
    -----
    Compared by identity (``eq=False``): it holds arrays.
    """

    present: bool
    length_cm: float
    base_radius_cm: float
    top_radius_cm: float
    centreline_cm: FloatArray = field(default_factory=lambda: np.zeros((0, 3)))
    slices: int = 12
    stacks: int = 16

    def __post_init__(self) -> None:
        object.__setattr__(self, "present", bool(self.present))
        object.__setattr__(self, "slices", check_count(self.slices, "slices", 3))
        object.__setattr__(self, "stacks", check_count(self.stacks, "stacks", 1))
        for name in ("length_cm", "base_radius_cm", "top_radius_cm"):
            check = check_positive if self.present else check_non_negative
            object.__setattr__(self, name, check(getattr(self, name), name))
        line = finite_points(
            self.centreline_cm, "centreline_cm", 3, min_rows=2 if self.present else 0
        )
        object.__setattr__(self, "centreline_cm", line)
        if not self.present:
            if self.length_cm or self.base_radius_cm or self.top_radius_cm or line.shape[0]:
                raise ValueError("an absent petiole has zero length and radii, no centreline")
            return
        if float(np.abs(line[0]).max()) > 1e-6:
            raise ValueError("centreline_cm: must start at the leaf frame's origin (the base)")
        arc = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
        if abs(arc - self.length_cm) > 1e-6 * max(1.0, arc):
            raise ValueError(
                f"length_cm ({self.length_cm:g}) differs from the centreline's arc length ({arc:g})"
            )

    @classmethod
    def absent(cls) -> Petiole:
        """The petiole of a leaf whose scan shows none."""
        return cls(present=False, length_cm=0.0, base_radius_cm=0.0, top_radius_cm=0.0)


@dataclass(frozen=True, eq=False)
class LaminaMesh:
    """The blade as a triangle mesh in the leaf frame, textured by the scan.

    Parameters
    ----------
    vertices_cm : ndarray, shape (V, 3), float64
        Points ``(x, y, z)`` in the leaf frame; y = 0 for a flat scan. Boundary vertices
        follow the simplified outline and interior ones let the blade bend.
    uv : ndarray, shape (V, 2), float64
        Texture coordinates in [0, 1] into :attr:`LeafModel.texture_rgba`, with the
        convention of :func:`leafstudio.digitize.texture.texture_coordinates`
        (u along columns; v along rows, v = 0 at the texture array's first row, which is the
        glTF convention and OpenGL's when the array is uploaded unflipped).
    triangles : ndarray, shape (T, 3), int32
        Vertex indices, counter-clockwise seen from +Y (front face towards the viewer).

    Notes
    -----
    Compared by identity (``eq=False``): it holds arrays.
    """

    vertices_cm: FloatArray
    uv: FloatArray
    triangles: IntArray

    def __post_init__(self) -> None:
        vertices = finite_points(self.vertices_cm, "vertices_cm", 3, min_rows=3)
        uv = finite_points(self.uv, "uv", 2)
        if uv.shape[0] != vertices.shape[0]:
            raise ValueError(f"uv: needs one row per vertex ({vertices.shape[0]}), got {uv.shape}")
        if uv.size and (uv.min() < 0.0 or uv.max() > 1.0):
            raise ValueError("uv: must lie in [0, 1]")
        tri = np.asarray(self.triangles)
        if tri.ndim != 2 or tri.shape[1] != 3 or tri.shape[0] == 0:
            raise ValueError(f"triangles: must have shape (T, 3) with T >= 1, got {tri.shape}")
        if not np.issubdtype(tri.dtype, np.integer):
            raise ValueError(f"triangles: must hold integers, got {tri.dtype}")
        if tri.min() < 0 or tri.max() >= vertices.shape[0]:
            raise ValueError("triangles: index out of range")
        tri = tri.astype(np.int32)
        tri.flags.writeable = False
        object.__setattr__(self, "vertices_cm", vertices)
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "triangles", tri)

    def triangle_normals(self) -> FloatArray:
        """Unit normals (T, 3), ``(v1 - v0) x (v2 - v0)`` normalised (+Y for a flat blade)."""
        v = self.vertices_cm[self.triangles]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return np.asarray(n / np.where(length > 0.0, length, 1.0), dtype=np.float64)

    @property
    def area_cm2(self) -> float:
        """Total area of the triangles (cm^2)."""
        v = self.vertices_cm[self.triangles]
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return float(0.5 * np.linalg.norm(n, axis=1).sum())
