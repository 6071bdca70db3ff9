"""The leaf model: what digitising a scan produces and what the renderer draws.

Everything here is plain data (frozen dataclasses holding read-only numpy arrays) plus the
one piece of arithmetic every layer has to agree on, the mapping between image pixels and
the leaf's local frame (:class:`LeafFrame`). Pure numpy: no Qt, GL or OpenCV.

:class:`LeafModel` is defined here; its parts live in submodules, all re-exported:
:mod:`.frame` (:class:`LeafFrame`, the nominal scale), :mod:`.geometry` (:class:`Petiole`,
:class:`LaminaMesh`), :mod:`.records` (:class:`ScaleInfo`, :class:`SourceScan`,
:class:`Measurements`, :class:`Landmarks`) and :mod:`.doubt` (:class:`LeafWarning`).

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

import types
from dataclasses import dataclass, field

import numpy as np

from leafstudio.model._arrays import FloatArray, IntArray, UInt8Array, finite_points
from leafstudio.model.corrections import Corrections, CorrectionsMismatchError, Stroke
from leafstudio.model.doubt import (
    MAX_WARNING_CODE_CHARS,
    MAX_WARNING_MESSAGE_CHARS,
    WARNING_CODES,
    LeafWarning,
)
from leafstudio.model.frame import NOMINAL_BLADE_LENGTH_CM, LeafFrame, nominal_px_per_cm
from leafstudio.model.geometry import LaminaMesh, Petiole
from leafstudio.model.records import (
    SCALE_SOURCES,
    Landmarks,
    Measurements,
    ScaleInfo,
    SourceScan,
)
from leafstudio.motion import MotionParams

__all__ = [
    "MAX_WARNING_CODE_CHARS",
    "MAX_WARNING_MESSAGE_CHARS",
    "NOMINAL_BLADE_LENGTH_CM",
    "SCALE_SOURCES",
    "WARNING_CODES",
    "Corrections",
    "CorrectionsMismatchError",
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
    "Stroke",
    "UInt8Array",
    "nominal_px_per_cm",
]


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
    corrections : Corrections or None
        What the user corrected by hand on the scan (:mod:`leafstudio.model.corrections`),
        kept so a fresh digitization can apply it again; None when nothing was.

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
    corrections: Corrections | None = None

    def __post_init__(self) -> None:
        warnings = tuple(self.warnings)
        if not all(isinstance(w, LeafWarning) for w in warnings):
            raise ValueError("warnings: must be LeafWarning objects")
        object.__setattr__(self, "warnings", warnings)
        outline = finite_points(self.outline_cm, "outline_cm", 3, min_rows=3)
        object.__setattr__(self, "outline_cm", outline)
        tex = np.asarray(self.texture_rgba)
        if tex.ndim != 3 or tex.shape[2] != 4 or tex.shape[0] < 1 or tex.shape[1] < 1:
            raise ValueError(f"texture_rgba: must have shape (H, W, 4), got {tex.shape}")
        if tex.dtype != np.uint8:
            raise ValueError(f"texture_rgba: must be uint8, got {tex.dtype}")
        if tex.flags.writeable or tex.base is not None:  # (not a model's own texture)
            tex = tex.copy()
            tex.flags.writeable = False
        object.__setattr__(self, "texture_rgba", tex)
        checks: tuple[tuple[str, type | types.UnionType], ...] = (
            ("mesh", LaminaMesh),
            ("petiole", Petiole),
            ("measurements", Measurements),
            ("scale", ScaleInfo),
            ("source", SourceScan),
            ("landmarks", Landmarks),
            ("frame", LeafFrame),
            ("motion", MotionParams),
            ("corrections", Corrections | None),
        )
        for name, kind in checks:
            if not isinstance(getattr(self, name), kind):
                what = getattr(kind, "__name__", str(kind))
                raise ValueError(f"{name}: must be a {what}, got {getattr(self, name)!r}")
        if (self.measurements.unit == "cm") != self.scale.known:
            raise ValueError("measurements must be in cm exactly when the scale is known")
        if self.scale.known and self.scale.px_per_cm != self.frame.px_per_cm:
            raise ValueError("frame.px_per_cm must be the scan's scale when the scale is known")
        origin = self.texture_origin_px
        object.__setattr__(self, "texture_origin_px", (int(origin[0]), int(origin[1])))
