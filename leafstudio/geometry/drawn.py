"""The leaf's surfaces as drawn and exported: pure numpy, no GL, Qt or OpenCV.

The renderer (:mod:`leafstudio.render.renderer`) and the glTF export
(:mod:`leafstudio.io.gltf`) both take their geometry from here, so the exported leaf is the
leaf the app shows:

* :func:`blade_as_drawn` / :func:`blade_with_skirt`: the blade mesh grown by a thin skirt
  (:data:`SKIRT_TEXELS`) past its simplified outline. The mesh's outline is the
  Douglas-Peucker polygon, whose straight edges cut across the leaf's true edge; the skirt
  puts that edge inside the geometry, so the scan's alpha (cut at 0.5, the glTF
  material's ``alphaCutoff``), not the polygon, draws the outline, teeth and all.
* :func:`petiole_as_drawn` / :func:`petiole_geometry`: the paper's ``gluCylinder`` along
  the petiole's centreline (:func:`~leafstudio.geometry.mesh.petiole_tube`), at least
  :data:`MIN_PETIOLE_STACKS` x :data:`MIN_PETIOLE_SLICES` fine. A cap closes its free end,
  so the tube is a solid stalk from every side rather than an open pipe, and a short taper
  continues it into the midrib, so it flows into the blade instead of ending in a cut-off
  disc. Each vertex carries its arc-length fraction ``s`` for the renderer's bend.
* :func:`petiole_uv`: texture coordinates of leaf-frame points through the model's image
  mapping (the skirt's, and the renderer's petiole, which wears the scan's own petiole).

The functions read a :class:`~leafstudio.model.LeafModel` and its
:class:`~leafstudio.model.Petiole` through the structural types :class:`TexturedBlade` and
:class:`PetioleShape`: the layers contract keeps :mod:`leafstudio.geometry` and
:mod:`leafstudio.model` independent of each other, so this module does not import the model.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.mesh import petiole_tube

__all__ = [
    "MERGE_RADII",
    "MERGE_RINGS",
    "MIN_PETIOLE_SLICES",
    "MIN_PETIOLE_STACKS",
    "SKIRT_TEXELS",
    "BladeMesh",
    "ImageMapping",
    "PetioleShape",
    "TexturedBlade",
    "blade_as_drawn",
    "blade_with_skirt",
    "petiole_arc_fraction",
    "petiole_as_drawn",
    "petiole_geometry",
    "petiole_uv",
    "vertex_normals",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
I32 = NDArray[np.int32]


class ImageMapping(Protocol):
    """What is read of a :class:`~leafstudio.model.LeafFrame`: scale and leaf -> image map."""

    @property
    def px_per_cm(self) -> float:
        """Scan pixels per leaf-frame centimetre."""
        ...

    def to_image_px(self, points_cm: ArrayLike) -> F64:
        """Leaf-frame points (N, 3) to image ``(row, col)`` pixels (N, 2)."""
        ...


class BladeMesh(Protocol):
    """What is read of a :class:`~leafstudio.model.LaminaMesh`."""

    @property
    def vertices_cm(self) -> F64:
        """(V, 3) leaf-frame vertices."""
        ...

    @property
    def uv(self) -> F64:
        """(V, 2) texture coordinates, v = 0 at the texture's first row."""
        ...

    @property
    def triangles(self) -> I32:
        """(T, 3) indices, counter-clockwise seen from +Y."""
        ...


class TexturedBlade(Protocol):
    """What is read of a :class:`~leafstudio.model.LeafModel`: mesh, frame, texture crop."""

    @property
    def mesh(self) -> BladeMesh:
        """The blade's triangulation."""
        ...

    @property
    def frame(self) -> ImageMapping:
        """The leaf frame in the scan."""
        ...

    @property
    def texture_rgba(self) -> NDArray[np.uint8]:
        """(h, w, 4) the scan cropped at `texture_origin_px`, alpha the tissue mask."""
        ...

    @property
    def texture_origin_px(self) -> tuple[int, int]:
        """``(row, col)`` of the texture's first texel in the scan."""
        ...


class PetioleShape(Protocol):
    """What is read of a :class:`~leafstudio.model.Petiole`."""

    @property
    def centreline_cm(self) -> F64:
        """(K, 3) from the free base to the junction with the blade."""
        ...

    @property
    def base_radius_cm(self) -> float:
        """Radius at the base."""
        ...

    @property
    def top_radius_cm(self) -> float:
        """Radius at the junction."""
        ...

    @property
    def slices(self) -> int:
        """The model's subdivisions around the tube."""
        ...

    @property
    def stacks(self) -> int:
        """The model's subdivisions along it."""
        ...


#: The petiole is tessellated at least this finely, so its bend is a smooth curve even
#: when the model's gluCylinder stacks (a few) would draw it as a polyline.
MIN_PETIOLE_STACKS = 24
MIN_PETIOLE_SLICES = 12
#: How far (in texels of the scan) the blade's geometry reaches past its simplified
#: outline, so the texture's alpha, not the polygon, draws the edge (see blade_with_skirt).
#: The digitiser's outline stays within a few texels of the tissue's edge.
SKIRT_TEXELS = 6.0
#: Length of the petiole's taper into the blade, in top radii (see petiole_geometry).
MERGE_RADII = 4.0
#: Rings of that taper.
MERGE_RINGS = 6


def petiole_arc_fraction(stacks: int, slices: int) -> F32:
    """Arc-length fraction s of each vertex of :func:`petiole_tube`'s output (ring by ring).

    The tube's rings are equally spaced in arc length from the base (s = 0) to the
    junction (s = 1), `slices` vertices each.
    """
    rings = np.arange(stacks + 1, dtype=np.float64) / stacks
    return np.repeat(rings, slices).astype(np.float32)


def petiole_uv(model: TexturedBlade, points_cm: ArrayLike) -> F64:
    """Texture coordinates of leaf-frame points, by the model's image mapping.

    The texture is the scan cropped at ``model.texture_origin_px``, so a point maps
    through ``model.frame.to_image_px`` (ignoring y) and the crop to
    ``u = (col - col0 + 0.5) / w``, ``v = (row - row0 + 0.5) / h`` (v = 0 at the first row,
    the blade mesh's convention), clamped to [0, 1]. Used for the blade's skirt vertices
    (:func:`blade_with_skirt`) and, by the renderer, to colour the petiole tube with the
    scan's own petiole: each tube vertex takes the texel under its (x, z).
    """
    rc = model.frame.to_image_px(points_cm)
    h, w = model.texture_rgba.shape[:2]
    row0, col0 = model.texture_origin_px
    u = (rc[:, 1] - col0 + 0.5) / w
    v = (rc[:, 0] - row0 + 0.5) / h
    return np.asarray(np.clip(np.stack([u, v], axis=1), 0.0, 1.0), dtype=np.float64)


def blade_with_skirt(model: TexturedBlade, width_cm: float) -> tuple[F64, F64, F64, I32]:
    """The blade mesh grown by a thin skirt past its outline, for the texture to cut.

    The mesh's outline is the *simplified* outline (Douglas-Peucker): its straight edges
    cut across the leaf's true edge, which the scan's alpha holds to the texel. A skirt of
    `width_cm` outside every boundary edge (outer outline and holes) puts the true edge
    inside the geometry, so the alpha cut-out (the renderer's ``discard`` below 0.5, a glTF
    viewer's ``alphaCutoff``) draws the leaf's own outline, teeth and all, instead of the
    polygon. Outside the tissue the skirt's texels are transparent, so it adds nothing
    visible of its own.

    Parameters
    ----------
    model : TexturedBlade
        The leaf (a :class:`~leafstudio.model.LeafModel`): its mesh, frame and texture
        mapping.
    width_cm : float
        How far the skirt reaches past the boundary (>= 0; 0 returns the mesh as it is).

    Returns
    -------
    vertices : ndarray, shape (V', 3)
        The mesh's vertices, then one offset copy of each boundary vertex.
    normals : ndarray, shape (V', 3)
        Area-weighted vertex normals (a skirt vertex takes its boundary vertex's).
    uv : ndarray, shape (V', 2)
        The mesh's uv, then the skirt vertices' by the model's image mapping
        (:func:`petiole_uv`).
    triangles : ndarray, shape (T', 3), int32
        The mesh's triangles, then two per boundary edge, all counter-clockwise seen
        from +Y like the mesh's.
    """
    mesh = model.mesh
    vertices = mesh.vertices_cm
    tris = mesh.triangles
    normals = vertex_normals(vertices, tris)
    if not width_cm > 0.0:
        return vertices, normals, mesh.uv, tris
    # Boundary edges: those used by exactly one triangle, kept in that triangle's order.
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    opposite = np.concatenate([tris[:, 2], tris[:, 0], tris[:, 1]])
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    single = counts[inverse.ravel()] == 1
    bedges, bopp = edges[single], opposite[single]
    if len(bedges) == 0:
        return vertices, normals, mesh.uv, tris
    a, b, c = vertices[bedges[:, 0]], vertices[bedges[:, 1]], vertices[bopp]
    d = b - a
    edge_n = np.stack([d[:, 2], np.zeros(len(d)), -d[:, 0]], axis=1)  # perpendicular in xz
    edge_n /= np.maximum(np.linalg.norm(edge_n, axis=1, keepdims=True), 1e-12)
    inward = np.einsum("ij,ij->i", edge_n, c - a) > 0.0
    edge_n[inward] *= -1.0
    boundary = np.unique(bedges)
    slot = np.full(len(vertices), -1, dtype=np.int64)
    slot[boundary] = np.arange(len(boundary))
    vert_n = np.zeros((len(boundary), 3))
    for k in range(2):
        np.add.at(vert_n, slot[bedges[:, k]], edge_n)
    vert_n /= np.maximum(np.linalg.norm(vert_n, axis=1, keepdims=True), 1e-12)
    # Miter: keep the skirt's width along each edge's normal, up to twice at sharp corners.
    cosine = np.ones(len(boundary))
    for k in range(2):
        dots = np.einsum("ij,ij->i", vert_n[slot[bedges[:, k]]], edge_n)
        np.minimum.at(cosine, slot[bedges[:, k]], dots)
    reach = width_cm / np.clip(cosine, 0.5, 1.0)
    skirt = vertices[boundary] + vert_n * reach[:, None]
    first = len(vertices)
    sa, sb = first + slot[bedges[:, 0]], first + slot[bedges[:, 1]]
    new_tris = np.concatenate(
        [np.stack([bedges[:, 0], bedges[:, 1], sb], 1), np.stack([bedges[:, 0], sb, sa], 1)]
    )
    all_v = np.concatenate([vertices, skirt])
    # Wind the skirt like the mesh: counter-clockwise seen from +Y.
    t = all_v[new_tris]
    up = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])[:, 1]
    new_tris[up < 0.0] = new_tris[up < 0.0][:, ::-1]
    return (
        all_v,
        np.concatenate([normals, normals[boundary]]),
        np.concatenate([mesh.uv, petiole_uv(model, skirt)]),
        np.concatenate([tris, new_tris]).astype(np.int32),
    )


def blade_as_drawn(model: TexturedBlade) -> tuple[F64, F64, F64, I32]:
    """The blade as the renderer draws it and the glTF export writes it.

    :func:`blade_with_skirt` with a skirt :data:`SKIRT_TEXELS` texels of the scan wide
    (``SKIRT_TEXELS / model.frame.px_per_cm`` cm): ``(vertices, normals, uv, triangles)``.
    """
    return blade_with_skirt(model, SKIRT_TEXELS / model.frame.px_per_cm)


def petiole_as_drawn(petiole: PetioleShape) -> tuple[F64, F64, I32, F32]:
    """The petiole as the renderer draws it and the glTF export writes it.

    :func:`petiole_geometry` (capped base, taper into the midrib) tessellated at the
    model's ``slices`` x ``stacks`` but at least :data:`MIN_PETIOLE_SLICES` x
    :data:`MIN_PETIOLE_STACKS`: ``(vertices, normals, triangles, arc)``. `petiole` must be
    present (it needs a centreline).
    """
    stacks = max(petiole.stacks, MIN_PETIOLE_STACKS)
    slices = max(petiole.slices, MIN_PETIOLE_SLICES)
    return petiole_geometry(petiole, slices, stacks)


def petiole_geometry(
    petiole: PetioleShape, slices: int, stacks: int, *, merge_radii: float = MERGE_RADII
) -> tuple[F64, F64, I32, F32]:
    """The petiole as drawn: the tube, a cap at its base, a taper into the midrib.

    :func:`~leafstudio.geometry.mesh.petiole_tube` is open at both ends, like
    ``gluCylinder``: seen end-on, or where the bend shows its base, a viewer looks into
    a hollow pipe. The cap (a disc fan over the base ring, facing away from the tube)
    closes the free end; the taper closes the other end inside the blade.

    Parameters
    ----------
    petiole : PetioleShape
        A present :class:`~leafstudio.model.Petiole`: its centreline and radii.
    slices, stacks : int
        Tessellation of :func:`~leafstudio.geometry.mesh.petiole_tube`.
    merge_radii : float, keyword-only
        Length of the taper past the junction, in top radii: a cone continuing the tube
        along its last tangent down to a point inside the blade, so the petiole flows into
        the midrib instead of ending in a cut-off disc (and covers the sliver of petiole
        tissue the blade's mesh holds at the junction). 0 caps the top with a disc.

    Returns
    -------
    vertices, normals : ndarray, shape (V, 3)
    triangles : ndarray, shape (T, 3), int32
        Counter-clockwise seen from outside.
    arc : ndarray, shape (V,), float32
        Arc-length fraction s of the tube (0 at the base, 1 at the junction); the cap has 0
        and the taper 1 (it moves with the blade).
    """
    v, n, t = petiole_tube(
        petiole.centreline_cm, petiole.base_radius_cm, petiole.top_radius_cm, slices, stacks
    )
    s = petiole_arc_fraction(stacks, slices)
    parts_v: list[F64] = [v]
    parts_n: list[F64] = [n]
    parts_t: list[NDArray[np.integer[Any]]] = [t]
    parts_s: list[F32] = [s]
    count = len(v)

    def ring(k: int) -> F64:
        return np.asarray(v[k * slices : (k + 1) * slices], dtype=np.float64)

    def fan(apex: F64, rim: F64, outward: F64, arc: float, normals: F64) -> None:
        nonlocal count
        j = np.arange(slices)
        tri = np.stack([np.zeros(slices, np.int64), 1 + j, 1 + (j + 1) % slices], 1)
        pts = np.vstack([apex, rim])
        tv = pts[tri]
        faces = np.cross(tv[:, 1] - tv[:, 0], tv[:, 2] - tv[:, 0])
        if float(faces.sum(axis=0) @ outward) < 0.0:
            tri = tri[:, ::-1]
        parts_v.append(pts)
        parts_n.append(normals)
        parts_t.append(tri + count)
        parts_s.append(np.full(slices + 1, arc, dtype=np.float32))
        count += slices + 1

    base, after = ring(0), ring(1)
    axis = base.mean(axis=0) - after.mean(axis=0)
    axis /= max(float(np.linalg.norm(axis)), 1e-12)
    fan(base.mean(axis=0), base, axis, 0.0, np.repeat(axis[None, :], slices + 1, axis=0))

    top, before = ring(stacks), ring(stacks - 1)
    centre = top.mean(axis=0)
    tangent = centre - before.mean(axis=0)
    tangent /= max(float(np.linalg.norm(tangent)), 1e-12)
    length = merge_radii * petiole.top_radius_cm
    if length <= 0.0:
        fan(centre, top, tangent, 1.0, np.repeat(tangent[None, :], slices + 1, axis=0))
    else:
        # Rings continuing the tube, narrowing as sqrt(1 - u) and flattening into the
        # blade's plane (y squashed towards 0.3 of the radius), like a midrib's base.
        offsets = top - centre
        u = np.linspace(0.0, 1.0, MERGE_RINGS + 1)[1:] * 0.9
        width = np.sqrt(1.0 - u)
        height = width * (1.0 - 0.7 * u)
        previous = stacks
        for k, (uk, wk, hk) in enumerate(zip(u, width, height, strict=True)):
            scale = np.array([wk, hk, wk])  # y is the blade's normal in the leaf frame
            rim = centre + tangent * (uk * length) + offsets * scale
            parts_v.append(rim)
            parts_n.append(n[stacks * slices : (stacks + 1) * slices])  # fixed up below
            parts_s.append(np.ones(slices, dtype=np.float32))
            start = count
            a = (previous * slices if k == 0 else start - slices) + np.arange(slices)
            b = (previous * slices if k == 0 else start - slices) + (np.arange(slices) + 1) % slices
            c = start + np.arange(slices)
            d = start + (np.arange(slices) + 1) % slices
            parts_t.append(np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)]))
            count += slices
        fan(centre + tangent * length, parts_v[-1], tangent, 1.0, np.zeros((slices + 1, 3)))
    vertices = np.concatenate(parts_v)
    triangles = np.concatenate(parts_t).astype(np.int32)
    normals = np.concatenate(parts_n)
    if length > 0.0:
        # The taper's normals from its own faces (smooth), the tube's as petiole_tube gave.
        first = len(v) + slices + 1  # after the tube and the base cap
        taper = np.arange(first, len(vertices))
        computed = vertex_normals(vertices, triangles)
        normals[taper] = computed[taper]
        # The seam ring keeps the tube's normals, so the tube shades into the taper smoothly.
    return vertices, normals, triangles, np.concatenate(parts_s)


def vertex_normals(vertices: F64, triangles: NDArray[np.int32]) -> F64:
    """Area-weighted unit vertex normals (+Y where a vertex has no area around it)."""
    v = vertices[triangles]
    face = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])  # area-weighted
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(length > 0.0, normals / np.where(length > 0.0, length, 1.0), [0, 1, 0])
    return np.asarray(normals, dtype=np.float64)
