"""The leaf model: what digitising a scan produces and what the renderer draws.

Everything here is plain data (frozen dataclasses holding read-only numpy arrays) plus the
one piece of arithmetic every layer has to agree on, the mapping between image pixels and
the leaf's local frame (:class:`LeafFrame`). Pure numpy: no Qt, GL or OpenCV.

Coordinate conventions
----------------------
Image
    Pixels are indexed ``(row, col)``; row grows downwards, col to the right. Pixel
    ``(r, c)`` is the unit square centred on the integer point ``(r, c)``, so its corners are
    at half-integers and the whole image spans ``[-0.5, rows - 0.5] x [-0.5, cols - 0.5]``.
Leaf frame (paper section 2.2; docs/leaf-model.md, "Conventions"), in centimetres
    * origin: the petiole's free end (its base, where it would join the twig); for a leaf
      with no visible petiole, the base of the blade;
    * **Z**: along the petiole towards the blade (see :class:`LeafFrame` for which in-image
      direction that is);
    * **Y**: the blade's normal, pointing *out of the scan towards the person looking at
      it* (the scanner's viewer);
    * **X** = Y x Z, so (X, Y, Z) is right-handed. Seen by the scanner's viewer with the
      leaf tip up, +X points to the viewer's **left**.

    The scanned leaf is flat, so the blade and the petiole lie in the plane y = 0.
Orientation
    "Counter-clockwise" always means counter-clockwise *as the scanner's viewer sees it*,
    i.e. seen from +Y. In ``(row, col)`` coordinates that is a positive shoelace area when
    row is taken as the first and col as the second coordinate (the pair (down, right) is a
    rotation of the screen's (right, up), so it keeps orientation). The leaf frame's pair
    ``(x, z)`` is *left*-handed seen from +Y (x cross z = -y), so the same ring has a
    negative shoelace area in ``(x, z)`` and a positive one in ``(z, x)``. Triangles wound
    counter-clockwise have ``(v1 - v0) x (v2 - v0)`` along +Y: the face the viewer saw is
    the front face under OpenGL's default ``glFrontFace(GL_CCW)``.

Scale
    Geometry (mesh, petiole, outline) is always in centimetres. When the scan has no known
    scale (``ScaleInfo.px_per_cm is None``), the geometry uses a *nominal* scale that makes
    the blade :data:`NOMINAL_BLADE_LENGTH_CM` long (the middle of the paper's 6-13 cm
    *Cornus walteri* blades), so the renderer always gets a sanely sized leaf; the nominal
    scale is recorded in :attr:`LeafFrame.px_per_cm` and :attr:`ScaleInfo.note`, and the
    :class:`Measurements` stay in pixels (``unit="px"``) because a nominal scale measures
    nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_count, check_non_negative, check_positive
from leafstudio.motion import MotionParams

__all__ = [
    "MAX_WARNING_CODE_CHARS",
    "MAX_WARNING_MESSAGE_CHARS",
    "NOMINAL_BLADE_LENGTH_CM",
    "SCALE_SOURCES",
    "WARNING_CODES",
    "FloatArray",
    "IntArray",
    "LaminaMesh",
    "Landmarks",
    "LeafFrame",
    "LeafModel",
    "LeafWarning",
    "Measurements",
    "Petiole",
    "ScaleInfo",
    "SourceScan",
    "UInt8Array",
    "nominal_px_per_cm",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int32]
UInt8Array = NDArray[np.uint8]

#: Blade length (cm) that sets the nominal geometric scale of a scan with no known scale.
NOMINAL_BLADE_LENGTH_CM = 10.0

#: Where a scale can come from (:attr:`ScaleInfo.source`): the user's value, graph paper
#: under the leaf, the file's DPI tag, or none.
SCALE_SOURCES = ("user", "grid", "dpi-tag", "none")


def nominal_px_per_cm(blade_length_px: float) -> float:
    """The nominal scale used for geometry when a scan has no known scale.

    Parameters
    ----------
    blade_length_px : float
        The blade's length (junction to tip) in pixels; must be > 0.

    Returns
    -------
    float
        Pixels per centimetre that make the blade :data:`NOMINAL_BLADE_LENGTH_CM` long.

    Examples
    --------
    >>> nominal_px_per_cm(1200.0)
    120.0
    """
    return check_positive(blade_length_px, "blade_length_px") / NOMINAL_BLADE_LENGTH_CM


# ---------------------------------------------------------------------------------------------
# small validators


def _points(value: ArrayLike, name: str, width: int, *, min_rows: int = 0) -> FloatArray:
    """A read-only finite float64 copy of shape (N, width), N >= min_rows."""
    arr = np.array(value, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(0, width)
    if arr.ndim != 2 or arr.shape[1] != width:
        raise ValueError(f"{name}: must have shape (N, {width}), got {arr.shape}")
    if arr.shape[0] < min_rows:
        raise ValueError(f"{name}: needs at least {min_rows} points, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    arr.flags.writeable = False
    return arr


def _point(value: ArrayLike, name: str) -> tuple[float, float]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: must be a finite (row, col) pair, got {value!r}")
    return (float(arr[0]), float(arr[1]))


# ---------------------------------------------------------------------------------------------
# provenance


@dataclass(frozen=True)
class ScaleInfo:
    """How many pixels make a centimetre, and where that number came from.

    Parameters
    ----------
    px_per_cm : float or None
        The scan's scale; ``None`` when it is unknown (then measurements stay in pixels and
        geometry uses a nominal scale, see the module notes).
    source : str
        Where the scale came from, one of :data:`SCALE_SOURCES`: ``"user"`` (a value the
        user gave), ``"grid"`` (graph paper under the leaf), ``"dpi-tag"`` (the file's DPI
        metadata), or ``"none"`` (no scale: `px_per_cm` is None).
    note : str
        Free text for the user: caveats, conflicts between sources, the nominal scale used.
    """

    px_per_cm: float | None
    source: str
    note: str = ""

    def __post_init__(self) -> None:
        if self.px_per_cm is not None:
            object.__setattr__(self, "px_per_cm", check_positive(self.px_per_cm, "px_per_cm"))
        if self.source not in SCALE_SOURCES:
            choices = ", ".join(f'"{c}"' for c in SCALE_SOURCES)
            raise ValueError(f"source: must be one of {choices}, got {self.source!r}")
        if (self.px_per_cm is None) != (self.source == "none"):
            raise ValueError("source must be 'none' exactly when px_per_cm is None")

    @property
    def known(self) -> bool:
        """True when the scale is a measured one (measurements can be in cm)."""
        return self.px_per_cm is not None

    @classmethod
    def from_dpi(cls, dpi: float, note: str = "") -> ScaleInfo:
        """The scale of a flatbed scan whose file says `dpi` dots per inch (2.54 cm an inch)."""
        return cls(check_positive(dpi, "dpi") / 2.54, "dpi-tag", note)

    @classmethod
    def unknown(cls, geometry_px_per_cm: float | None = None, note: str = "") -> ScaleInfo:
        """No scale; the note records the nominal scale the geometry uses, if given.

        Examples
        --------
        >>> ScaleInfo.unknown(120.0).note
        'no scale: measurements in px; geometry at a nominal 120 px/cm (a 10 cm blade)'
        """
        text = "no scale: measurements in px"
        if geometry_px_per_cm is not None:
            nominal = check_positive(geometry_px_per_cm, "geometry_px_per_cm")
            text += (
                f"; geometry at a nominal {nominal:.4g} px/cm "
                f"(a {NOMINAL_BLADE_LENGTH_CM:g} cm blade)"
            )
        return cls(None, "none", f"{text}; {note}" if note else text)


@dataclass(frozen=True)
class SourceScan:
    """Which image the model was made from.

    Parameters
    ----------
    path : str or None
        The file, if there was one.
    size_px : tuple of int
        ``(rows, cols)`` of the image, i.e. (height, width).
    sha256 : str or None
        Hex digest of the file's bytes, to recognise the scan later.
    """

    path: str | None
    size_px: tuple[int, int]
    sha256: str | None = None

    def __post_init__(self) -> None:
        if len(self.size_px) != 2:
            raise ValueError(f"size_px: must be (rows, cols), got {self.size_px!r}")
        rows, cols = (check_count(v, "size_px", 1) for v in self.size_px)
        object.__setattr__(self, "size_px", (rows, cols))
        if self.sha256 is not None and (
            len(self.sha256) != 64 or any(ch not in "0123456789abcdef" for ch in self.sha256)
        ):
            raise ValueError(f"sha256: must be 64 lower-case hex digits, got {self.sha256!r}")


# ---------------------------------------------------------------------------------------------
# the image <-> leaf frame mapping


@dataclass(frozen=True)
class LeafFrame:
    """Where the leaf frame sits in the image, and the scale its centimetres use.

    Parameters
    ----------
    base_px : tuple of float
        ``(row, col)`` of the frame's origin in the image: the petiole's free end, or the
        blade's base when there is no petiole.
    axis_px : tuple of float
        Unit ``(d_row, d_col)``: the image direction of +Z. The digitiser uses the petiole's
        chord (base to junction) when there is a petiole and the midrib (base to tip)
        otherwise. It is normalised here.
    px_per_cm : float
        The scale the geometry uses: the measured one, or the nominal one of
        :func:`nominal_px_per_cm` when the scan has no scale.

    Notes
    -----
    With ``u = axis_px``, ``b = base_px`` and ``s = px_per_cm``, an image point
    ``p = (row, col)`` with ``d = p - b`` maps to

    ::

        z = (d_row * u_row + d_col * u_col) / s
        x = (d_col * u_row - d_row * u_col) / s
        y = 0

    This is the rotation that takes +Z to ``u``, +Y out of the image towards the viewer and
    X = Y x Z. For a leaf lying tip-up (``u = (-1, 0)``): ``z = -d_row / s`` (up is +Z) and
    ``x = -d_col / s`` (+X is the viewer's left). The map reverses the orientation of the
    pair (row, col) -> (x, z) (Jacobian determinant -1), which is why a ring that is
    counter-clockwise seen from +Y has a positive area in (row, col) but a negative one in
    (x, z); see the module notes.

    Examples
    --------
    >>> frame = LeafFrame(base_px=(100.0, 50.0), axis_px=(-1.0, 0.0), px_per_cm=10.0)
    >>> frame.to_leaf_cm([[80.0, 40.0]]).tolist()  # 2 cm up and 1 cm to the viewer's left
    [[1.0, 0.0, 2.0]]
    >>> frame.to_image_px([[1.0, 0.0, 2.0]]).tolist()
    [[80.0, 40.0]]
    """

    base_px: tuple[float, float]
    axis_px: tuple[float, float]
    px_per_cm: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "base_px", _point(self.base_px, "base_px"))
        u = np.asarray(_point(self.axis_px, "axis_px"))
        norm = float(np.hypot(u[0], u[1]))
        if norm < 1e-12:
            raise ValueError("axis_px: must be a non-zero direction")
        object.__setattr__(self, "axis_px", (float(u[0] / norm), float(u[1] / norm)))
        object.__setattr__(self, "px_per_cm", check_positive(self.px_per_cm, "px_per_cm"))

    def to_leaf_cm(self, points_px: ArrayLike) -> FloatArray:
        """Map image points ``(row, col)`` (N, 2) to leaf-frame ``(x, y, z)`` (N, 3) in cm."""
        p = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
        d_row = p[:, 0] - self.base_px[0]
        d_col = p[:, 1] - self.base_px[1]
        u_row, u_col = self.axis_px
        out = np.zeros((p.shape[0], 3))
        out[:, 0] = (d_col * u_row - d_row * u_col) / self.px_per_cm
        out[:, 2] = (d_row * u_row + d_col * u_col) / self.px_per_cm
        return out

    def to_image_px(self, points_cm: ArrayLike) -> FloatArray:
        """Map leaf-frame points (N, 3) (or (N, 2) as ``(x, z)``) back to image ``(row, col)``.

        The y coordinate, if given, is ignored (the image is the plane y = 0).
        """
        q = np.asarray(points_cm, dtype=np.float64)
        q = q.reshape(-1, q.shape[-1]) if q.size else q.reshape(0, 3)
        if q.shape[1] == 3:
            x, z = q[:, 0], q[:, 2]
        elif q.shape[1] == 2:
            x, z = q[:, 0], q[:, 1]
        else:
            raise ValueError(f"points_cm: must have shape (N, 3) or (N, 2), got {q.shape}")
        u_row, u_col = self.axis_px
        x_px, z_px = x * self.px_per_cm, z * self.px_per_cm
        # Inverse of the rotation in to_leaf_cm (its matrix is symmetric and orthogonal).
        d_row = z_px * u_row - x_px * u_col
        d_col = z_px * u_col + x_px * u_row
        return np.stack([d_row + self.base_px[0], d_col + self.base_px[1]], axis=1)


# ---------------------------------------------------------------------------------------------
# geometry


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
        line = _points(self.centreline_cm, "centreline_cm", 3, min_rows=2 if self.present else 0)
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
        vertices = _points(self.vertices_cm, "vertices_cm", 3, min_rows=3)
        uv = _points(self.uv, "uv", 2)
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


# ---------------------------------------------------------------------------------------------
# measurements and overlays


@dataclass(frozen=True)
class Measurements:
    """What the scan measures, in ``unit`` (lengths) and ``unit``^2 (areas).

    Parameters
    ----------
    blade_length : float
        Junction (or blade base) to tip.
    blade_width : float
        Widest extent of the blade across the midrib.
    tissue_area : float
        Leaf tissue (blade and petiole), holes excluded.
    filled_area : float
        Tissue with its holes filled.
    perimeter : float
        Length of the leaf's outer boundary.
    petiole_length : float
        Arc length of the petiole's centreline (0 when there is none).
    unit : {"cm", "px"}
        ``"px"`` when the scan has no known scale.
    """

    blade_length: float
    blade_width: float
    tissue_area: float
    filled_area: float
    perimeter: float
    petiole_length: float
    unit: Literal["cm", "px"]

    def __post_init__(self) -> None:
        for name in (
            "blade_length",
            "blade_width",
            "tissue_area",
            "filled_area",
            "perimeter",
            "petiole_length",
        ):
            object.__setattr__(self, name, check_non_negative(getattr(self, name), name))
        if self.unit not in ("cm", "px"):
            raise ValueError(f"unit: must be 'cm' or 'px', got {self.unit!r}")
        if self.filled_area < self.tissue_area * (1.0 - 1e-9):
            raise ValueError("filled_area: must be >= tissue_area")

    @classmethod
    def from_px(
        cls,
        *,
        blade_length_px: float,
        blade_width_px: float,
        tissue_area_px: float,
        filled_area_px: float,
        perimeter_px: float,
        petiole_length_px: float,
        px_per_cm: float | None,
    ) -> Measurements:
        """Measurements from pixel values: converted to cm when `px_per_cm` is known.

        A nominal scale must not be passed here; with ``px_per_cm=None`` the values stay in
        pixels (``unit="px"``).
        """
        k = 1.0 if px_per_cm is None else 1.0 / check_positive(px_per_cm, "px_per_cm")
        return cls(
            blade_length=blade_length_px * k,
            blade_width=blade_width_px * k,
            tissue_area=tissue_area_px * k * k,
            filled_area=filled_area_px * k * k,
            perimeter=perimeter_px * k,
            petiole_length=petiole_length_px * k,
            unit="px" if px_per_cm is None else "cm",
        )


@dataclass(frozen=True, eq=False)
class Landmarks:
    """Points and lines in image pixels ``(row, col)``, for drawing overlays on the scan.

    Parameters
    ----------
    contour_px : ndarray, shape (N, 2)
        The leaf's outer boundary as traced from the mask.
    polygon_px : ndarray, shape (M, 2)
        The simplified outer outline of the blade that was triangulated (counter-clockwise,
        no repeated closing point).
    petiole_centreline_px : ndarray, shape (K, 2)
        Base to junction; empty when there is no petiole.
    junction_px, base_px, tip_px : tuple of float
        Where the petiole meets the blade, the petiole's free end (the blade's base when
        there is no petiole) and the blade's tip.
    midrib_px : ndarray, shape (P, 2)
        Junction to tip: 2 points, or a polyline.
    polygon_holes_px : tuple of ndarray
        The holes of the simplified outline (clockwise rings).
    """

    contour_px: FloatArray
    polygon_px: FloatArray
    petiole_centreline_px: FloatArray
    junction_px: tuple[float, float]
    base_px: tuple[float, float]
    tip_px: tuple[float, float]
    midrib_px: FloatArray
    polygon_holes_px: tuple[FloatArray, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "contour_px", _points(self.contour_px, "contour_px", 2))
        object.__setattr__(self, "polygon_px", _points(self.polygon_px, "polygon_px", 2))
        object.__setattr__(
            self,
            "petiole_centreline_px",
            _points(self.petiole_centreline_px, "petiole_centreline_px", 2),
        )
        object.__setattr__(self, "midrib_px", _points(self.midrib_px, "midrib_px", 2, min_rows=2))
        for name in ("junction_px", "base_px", "tip_px"):
            object.__setattr__(self, name, _point(getattr(self, name), name))
        object.__setattr__(
            self,
            "polygon_holes_px",
            tuple(_points(h, "polygon_holes_px", 2, min_rows=3) for h in self.polygon_holes_px),
        )


# ---------------------------------------------------------------------------------------------
# doubt


#: The warnings the digitiser gives, by code: what each says when the result may be wrong.
WARNING_CODES: dict[str, str] = {
    "touches_border": "touches the image border: the leaf may be cut off",
    "merged": "looks like several leaves or objects that touch, taken as one",
    "thin_lines": "is made of thin lines (a frame, a drawing, a crack), not a leaf blade",
    "regular_pattern": (
        "has the straight edges and right angles of a made object (a grid, a chart, a "
        "checkerboard), not a leaf"
    ),
}

#: Longest warning code and message accepted (a file can't hold a novel here).
MAX_WARNING_CODE_CHARS = 64
MAX_WARNING_MESSAGE_CHARS = 1000


@dataclass(frozen=True)
class LeafWarning:
    """Something about a digitised leaf that may make it wrong: the digitiser is unsure.

    Parameters
    ----------
    code : str
        A stable name for the kind of doubt, e.g. one of :data:`WARNING_CODES`; codes this
        version does not know (from a newer file) are kept.
    message : str
        What to tell the user, with the figures that raised the doubt.

    Examples
    --------
    >>> LeafWarning.of("touches_border").message
    'touches the image border: the leaf may be cut off'
    """

    code: str
    message: str

    def __post_init__(self) -> None:
        for name, limit in (
            ("code", MAX_WARNING_CODE_CHARS),
            ("message", MAX_WARNING_MESSAGE_CHARS),
        ):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise ValueError(f"{name}: must be a non-empty string, got {value!r}")
            if len(value) > limit or "\n" in value:
                raise ValueError(f"{name}: must be one line of at most {limit} characters")

    @classmethod
    def of(cls, code: str, detail: str = "") -> LeafWarning:
        """The warning of a known `code`, its standard message followed by `detail`."""
        if code not in WARNING_CODES:
            raise ValueError(f"code: must be one of {sorted(WARNING_CODES)}, got {code!r}")
        text = WARNING_CODES[code]
        return cls(code, f"{text} ({detail})" if detail else text)


# ---------------------------------------------------------------------------------------------
# the whole leaf


@dataclass(frozen=True, eq=False)
class LeafModel:
    """One digitised leaf: geometry in the leaf frame, its texture, measurements and motion.

    Parameters
    ----------
    outline_cm : ndarray, shape (N, 3)
        The blade's simplified outer outline in the leaf frame (y = 0), counter-clockwise
        seen from +Y, no repeated closing point: for drawing the leaf's edge.
    mesh : LaminaMesh
        The blade, triangulated and textured.
    petiole : Petiole
        The petiole tube (possibly absent).
    texture_rgba : ndarray, shape (H, W, 4), uint8
        The scan cropped to the leaf; alpha is the tissue mask with an anti-aliased edge
        and the colour under transparent texels is bled from the tissue (no background halo).
    measurements : Measurements
        In cm when the scale is known, otherwise in px.
    scale : ScaleInfo
        The scan's scale and where it came from.
    source : SourceScan
        Which scan.
    landmarks : Landmarks
        Image-space points for overlays.
    frame : LeafFrame
        The image <-> leaf frame mapping the geometry was made with.
    motion : MotionParams
        How the leaf moves (default: a gentle breeze).
    texture_origin_px : tuple of int
        ``(row, col)`` of the texture's first texel in the scan (may be negative when the
        texture was padded past the image's edge).
    warnings : tuple of LeafWarning
        Why the digitiser is unsure of this leaf (empty when it is not): a leaf cut by the
        image border, touching leaves taken as one, a made object taken as a leaf.

    Notes
    -----
    Compared by identity (``eq=False``): it holds arrays.
    """

    outline_cm: FloatArray
    mesh: LaminaMesh
    petiole: Petiole
    texture_rgba: UInt8Array
    measurements: Measurements
    scale: ScaleInfo
    source: SourceScan
    landmarks: Landmarks
    frame: LeafFrame
    motion: MotionParams = field(default_factory=MotionParams)
    texture_origin_px: tuple[int, int] = (0, 0)
    warnings: tuple[LeafWarning, ...] = ()

    def __post_init__(self) -> None:
        warnings = tuple(self.warnings)
        if not all(isinstance(w, LeafWarning) for w in warnings):
            raise ValueError("warnings: must be LeafWarning objects")
        object.__setattr__(self, "warnings", warnings)
        outline = _points(self.outline_cm, "outline_cm", 3, min_rows=3)
        object.__setattr__(self, "outline_cm", outline)
        tex = np.asarray(self.texture_rgba)
        if tex.ndim != 3 or tex.shape[2] != 4 or tex.shape[0] < 1 or tex.shape[1] < 1:
            raise ValueError(f"texture_rgba: must have shape (H, W, 4), got {tex.shape}")
        if tex.dtype != np.uint8:
            raise ValueError(f"texture_rgba: must be uint8, got {tex.dtype}")
        tex = tex.copy()
        tex.flags.writeable = False
        object.__setattr__(self, "texture_rgba", tex)
        checks: tuple[tuple[str, type], ...] = (
            ("mesh", LaminaMesh),
            ("petiole", Petiole),
            ("measurements", Measurements),
            ("scale", ScaleInfo),
            ("source", SourceScan),
            ("landmarks", Landmarks),
            ("frame", LeafFrame),
            ("motion", MotionParams),
        )
        for name, kind in checks:
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name}: must be a {kind.__name__}, got {getattr(self, name)!r}")
        if (self.measurements.unit == "cm") != self.scale.known:
            raise ValueError("measurements must be in cm exactly when the scale is known")
        if self.scale.known and self.scale.px_per_cm != self.frame.px_per_cm:
            raise ValueError("frame.px_per_cm must be the scan's scale when the scale is known")
        origin = self.texture_origin_px
        object.__setattr__(self, "texture_origin_px", (int(origin[0]), int(origin[1])))
