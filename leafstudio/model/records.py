"""What a leaf records besides its geometry: scale, source scan, measurements, landmarks."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from leafstudio._checks import check_count, check_non_negative, check_positive
from leafstudio.model._arrays import FloatArray, finite_points, image_point
from leafstudio.model.frame import NOMINAL_BLADE_LENGTH_CM

__all__ = [
    "SCALE_SOURCES",
    "Landmarks",
    "Measurements",
    "ScaleInfo",
    "SourceScan",
]

#: Where a scale can come from (:attr:`ScaleInfo.source`): the user's value, graph paper
#: under the leaf, the file's DPI tag, none, or a reference square of known side beside the
#: leaves (added after the first four; files with any of them load unchanged).
SCALE_SOURCES = ("user", "grid", "dpi-tag", "none", "reference-square")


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
        user gave), ``"reference-square"`` (a square of known side laid beside the leaves),
        ``"grid"`` (graph paper under the leaf), ``"dpi-tag"`` (the file's DPI metadata), or
        ``"none"`` (no scale: `px_per_cm` is None).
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
        object.__setattr__(self, "contour_px", finite_points(self.contour_px, "contour_px", 2))
        object.__setattr__(self, "polygon_px", finite_points(self.polygon_px, "polygon_px", 2))
        object.__setattr__(
            self,
            "petiole_centreline_px",
            finite_points(self.petiole_centreline_px, "petiole_centreline_px", 2),
        )
        object.__setattr__(
            self, "midrib_px", finite_points(self.midrib_px, "midrib_px", 2, min_rows=2)
        )
        for name in ("junction_px", "base_px", "tip_px"):
            object.__setattr__(self, name, image_point(getattr(self, name), name))
        object.__setattr__(
            self,
            "polygon_holes_px",
            tuple(
                finite_points(h, "polygon_holes_px", 2, min_rows=3) for h in self.polygon_holes_px
            ),
        )
