"""The two specifications of a synthetic scan: the leaf (:class:`LeafSpec`) and the scan.

:class:`LeafSpec` fixes the leaf's true shape in centimetres and its colour, :class:`ScanSpec`
how it is scanned (resolution, background, defects). Both validate their fields on
construction and raise :class:`ValueError` for any value the generator cannot draw. The
choices they accept are :data:`SHAPES`, :data:`COLOURS` and :data:`BACKGROUNDS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

__all__ = [
    "BACKGROUNDS",
    "CM_PER_INCH",
    "COLOURS",
    "GRID_INKS",
    "GRID_ROTATION_MAX_DEG",
    "SHAPES",
    "LeafSpec",
    "ScanSpec",
    "check_positive",
]

#: Blade outlines :class:`LeafSpec` can draw.
SHAPES: Final = ("ovate", "elliptic", "lanceolate", "cordate", "lobed", "serrated-ovate")
#: Leaf colours :class:`LeafSpec` can paint.
COLOURS: Final = ("green", "yellow", "autumn-red", "brown", "near-black")
#: Backgrounds :class:`ScanSpec` can lay the leaf on.
BACKGROUNDS: Final = ("white", "offwhite", "light-grey", "graph-paper", "blue", "black")
#: Inks (with their paper) :class:`ScanSpec` can print graph paper in.
GRID_INKS: Final = ("cyan-green", "light-blue")
#: Largest tilt of the graph paper's lines :class:`ScanSpec` draws, degrees either way.
GRID_ROTATION_MAX_DEG: Final = 20.0

#: Centimetres per inch (``px_per_cm = dpi / CM_PER_INCH``).
CM_PER_INCH: Final = 2.54


def check_positive(value: float, name: str) -> None:
    """Raise :class:`ValueError` unless ``value`` is a finite number > 0.

    Parameters
    ----------
    value : float
        The value to check.
    name : str
        The parameter's name, quoted in the message.
    """
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")


def _check_non_negative(value: float, name: str) -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: must be a finite number >= 0, got {value!r}")


def _check_choice(value: str, name: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name}: must be one of {', '.join(choices)}; got {value!r}")


def _check_cuneate(angle_deg: float, shape: str) -> None:
    if not (isinstance(angle_deg, int | float) and 0.0 <= angle_deg < 60.0):
        raise ValueError(f"cuneate_base_deg: must be in [0, 60), got {angle_deg!r}")
    if angle_deg > 0 and shape in ("cordate", "lobed"):
        raise ValueError(f"cuneate_base_deg: a {shape} blade has no cuneate base")


@dataclass(frozen=True)
class LeafSpec:
    """The true shape of a synthetic leaf, in centimetres.

    Parameters
    ----------
    blade_length_cm : float
        Junction to tip, along the (straight) midrib.
    blade_width_cm : float
        Widest extent of the blade perpendicular to the midrib.
    shape : str
        One of :data:`SHAPES`: ``"ovate"`` (widest below the middle, acuminate tip, like the
        paper's *Cornus walteri*), ``"elliptic"``, ``"lanceolate"``, ``"cordate"`` (basal lobes
        reaching back past the junction), ``"lobed"`` (palmate, five lobes, like a maple) or
        ``"serrated-ovate"`` (ovate with forward-pointing marginal teeth).
    petiole_length_cm : float
        Length of the petiole along its centreline; 0 means no petiole.
    petiole_width_cm : float
        Nominal petiole width (it flares a little where it joins the blade).
    petiole_curvature_per_cm : float
        Signed curvature of the petiole centreline, 1/cm (the reciprocal of its bend radius);
        positive bends it towards +v, i.e. to the right on screen when the tip points up
        (``rotation_deg = 0``).
    cuneate_base_deg : float
        0 (the default) keeps the shape's own base. Above 0, a pinnate blade (any shape
        but ``"cordate"`` and ``"lobed"``) gets a cuneate (wedge) base: its edges leave the
        junction as straight lines at this angle to the midrib, starting from the petiole's
        flared width there (``1.5 x petiole_width_cm``, or nothing without a petiole), and
        join the shape's own outline where that is wider. So the silhouette's width, which
        is the petiole's up to the junction, starts growing from it exactly there.
    holes : int
        Number of round insect holes in the blade (placed at random, clear of the margin,
        the midrib and each other).
    colour : str
        One of :data:`COLOURS`.
    """

    blade_length_cm: float = 10.0
    blade_width_cm: float = 6.0
    shape: str = "ovate"
    petiole_length_cm: float = 4.0
    petiole_width_cm: float = 0.25
    petiole_curvature_per_cm: float = 0.0
    cuneate_base_deg: float = 0.0
    holes: int = 0
    colour: str = "green"

    def __post_init__(self) -> None:
        check_positive(self.blade_length_cm, "blade_length_cm")
        check_positive(self.blade_width_cm, "blade_width_cm")
        _check_choice(self.shape, "shape", SHAPES)
        _check_non_negative(self.petiole_length_cm, "petiole_length_cm")
        check_positive(self.petiole_width_cm, "petiole_width_cm")
        kappa = self.petiole_curvature_per_cm
        if not (isinstance(kappa, int | float) and math.isfinite(kappa)):
            raise ValueError(f"petiole_curvature_per_cm: must be finite, got {kappa!r}")
        # The inner side of the flared petiole must not fold over itself.
        if abs(kappa) * 0.75 * self.petiole_width_cm >= 1.0:
            raise ValueError(
                "petiole_curvature_per_cm: the bend radius must exceed the petiole width "
                f"(|k| * 0.75 * width < 1); got k={kappa!r}, width={self.petiole_width_cm!r}"
            )
        _check_cuneate(self.cuneate_base_deg, self.shape)
        if isinstance(self.holes, bool) or not isinstance(self.holes, int) or self.holes < 0:
            raise ValueError(f"holes: must be an integer >= 0, got {self.holes!r}")
        _check_choice(self.colour, "colour", COLOURS)


@dataclass(frozen=True)
class ScanSpec:
    """How the synthetic leaf is scanned.

    Parameters
    ----------
    dpi : float
        Scan resolution, dots per inch (``px_per_cm = dpi / 2.54``).
    background : str
        One of :data:`BACKGROUNDS`: ``"white"`` (scanner lid), ``"offwhite"`` (paper with a
        slight lighting gradient), ``"light-grey"`` (grey lid), ``"graph-paper"``, ``"blue"``
        (coloured card) or ``"black"`` (black cloth).
    grid_period_mm : float
        Graph paper only: the *minor* grid period. Heavier lines fall every 10 mm and medium
        ones every 5 mm wherever those are whole numbers of minor cells (otherwise a heavy line
        every fifth minor line), like printed 1 mm coordinate paper. The true period in pixels
        is reported as :attr:`SyntheticScan.grid_period_px`.
    grid_ink : str
        Graph paper only, one of :data:`GRID_INKS`: ``"cyan-green"`` (RGB (86, 168, 158) on
        white (247, 247, 241) paper) or ``"light-blue"`` (a faint (200, 215, 235) on
        light-grey (225, 225, 222) paper).
    grid_contrast : float
        Graph paper only: the ink's opacity relative to print at full strength, in (0, 1];
        a line's colour is ``paper + grid_contrast * opacity * (ink - paper)``, so 0.2 on
        ``"light-blue"`` leaves the heaviest lines a few grey levels off the paper.
    grid_rotation_deg : float
        Graph paper only: the tilt of the grid against the image axes (positive =
        counter-clockwise on screen), at most :data:`GRID_ROTATION_MAX_DEG` either way; the
        period is measured across the lines.
    rotation_deg : float
        Orientation of the leaf on the page: 0 = tip up, positive = counter-clockwise on
        screen.
    margin_cm : float
        Clear background around the leaf's bounding box on every side.
    blur_px : float
        Standard deviation of the optical Gaussian blur, pixels (0 = none).
    jpeg_quality : int or None
        JPEG quality (1-100) of a compression round trip, None for none.
    noise_std : float
        Standard deviation of the Gaussian sensor noise, 8-bit units.
    dust : int
        Number of dust specks and fibres scattered on the background (never on the leaf).
    shadow : bool
        Whether the leaf casts a soft drop shadow (down and to the right) on the background.
    """

    dpi: float = 150.0
    background: str = "white"
    grid_period_mm: float = 1.0
    grid_ink: str = "cyan-green"
    grid_contrast: float = 1.0
    grid_rotation_deg: float = 0.0
    rotation_deg: float = 0.0
    margin_cm: float = 2.0
    blur_px: float = 0.7
    jpeg_quality: int | None = None
    noise_std: float = 2.0
    dust: int = 0
    shadow: bool = False

    def __post_init__(self) -> None:
        check_positive(self.dpi, "dpi")
        _check_choice(self.background, "background", BACKGROUNDS)
        check_positive(self.grid_period_mm, "grid_period_mm")
        _check_choice(self.grid_ink, "grid_ink", GRID_INKS)
        check_positive(self.grid_contrast, "grid_contrast")
        if self.grid_contrast > 1.0:
            raise ValueError(f"grid_contrast: must be in (0, 1], got {self.grid_contrast!r}")
        tilt = self.grid_rotation_deg
        if not (isinstance(tilt, int | float) and abs(tilt) <= GRID_ROTATION_MAX_DEG):
            raise ValueError(
                f"grid_rotation_deg: must be within +-{GRID_ROTATION_MAX_DEG:g}, got {tilt!r}"
            )
        if not math.isfinite(self.rotation_deg):
            raise ValueError(f"rotation_deg: must be finite, got {self.rotation_deg!r}")
        _check_non_negative(self.margin_cm, "margin_cm")
        _check_non_negative(self.blur_px, "blur_px")
        quality = self.jpeg_quality
        if quality is not None and (
            isinstance(quality, bool) or not isinstance(quality, int) or not 1 <= quality <= 100
        ):
            raise ValueError(f"jpeg_quality: must be None or an integer 1-100, got {quality!r}")
        _check_non_negative(self.noise_std, "noise_std")
        if isinstance(self.dust, bool) or not isinstance(self.dust, int) or self.dust < 0:
            raise ValueError(f"dust: must be an integer >= 0, got {self.dust!r}")
