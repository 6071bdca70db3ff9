"""From the leaf frame to the page: where the leaf lies in the image, in pixel coordinates.

:func:`place_leaf` turns the leaf frame (u along the midrib, v across, cm) into continuous
(row, col) pixel coordinates by a rigid map (rotation ``90 + rotation_deg`` degrees
counter-clockwise on screen, then a shift), and sizes the image to the leaf's bounding box plus
the margins. The conventions are those of :mod:`leafstudio.testing`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely  # type: ignore[import-untyped, unused-ignore]
from numpy.typing import NDArray
from shapely.geometry import Polygon  # type: ignore[import-untyped, unused-ignore]
from shapely.geometry.polygon import orient  # type: ignore[import-untyped, unused-ignore]

from leafstudio.testing.parts import LeafGeometry

__all__ = ["PixelGeometry", "exterior_ccw", "place_leaf", "ring_start"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PixelGeometry:
    """The leaf geometry in (row, col) pixel coordinates."""

    tissue: Polygon
    blade: Polygon
    blade_tissue: Polygon
    petiole: Polygon | None
    centreline: FloatArray
    veins: list[tuple[Polygon, float]]
    holes: FloatArray
    tip: tuple[float, float]
    junction: tuple[float, float]
    across: tuple[float, float]  # unit (row, col) vector along +v


class _Placement:
    """Rigid map from the leaf frame (u, v cm) to continuous pixel coordinates (row, col)."""

    def __init__(self, rotation_deg: float, px_per_cm: float) -> None:
        alpha = math.radians(90.0 + rotation_deg)
        self.cos, self.sin = math.cos(alpha), math.sin(alpha)
        self.px_per_cm = px_per_cm
        self.offset = (0.0, 0.0)  # (row, col) of the leaf origin

    def page(self, uv: FloatArray) -> FloatArray:
        """Leaf frame -> page (x right, y up), cm."""
        u, v = uv[..., 0], uv[..., 1]
        # u points along angle alpha on screen, v 90 degrees clockwise from it.
        x = u * self.cos + v * self.sin
        y = u * self.sin - v * self.cos
        return np.stack([x, y], axis=-1)

    def to_px(self, uv: FloatArray) -> FloatArray:
        """Leaf frame (u, v cm) -> continuous pixel coordinates (row, col)."""
        xy = self.page(uv)
        rows = self.offset[0] - xy[..., 1] * self.px_per_cm
        cols = self.offset[1] + xy[..., 0] * self.px_per_cm
        return np.stack([rows, cols], axis=-1)

    def polygon_px(self, polygon: Polygon) -> Polygon:
        """A leaf-frame polygon mapped vertex by vertex into pixel coordinates."""
        return shapely.transform(polygon, self.to_px)


def ring_start(ring: FloatArray, target: tuple[float, float]) -> FloatArray:
    """Rotate a ring so that it starts at the vertex nearest ``target``."""
    i = int(np.argmin(np.hypot(ring[:, 0] - target[0], ring[:, 1] - target[1])))
    return np.roll(ring, -i, axis=0)


def exterior_ccw(polygon: Polygon) -> FloatArray:
    """Exterior ring, counter-clockwise in image view (positive (row, col) shoelace), open."""
    ring = np.asarray(orient(polygon, sign=1.0).exterior.coords, dtype=np.float64)[:-1]
    return ring


def place_leaf(
    geometry: LeafGeometry,
    tissue_cm: Polygon,
    blade_tissue_cm: Polygon,
    *,
    rotation_deg: float,
    margin_cm: float,
    px_per_cm: float,
) -> tuple[PixelGeometry, tuple[int, int]]:
    """Lay the leaf on the page and express its geometry in pixels.

    Parameters
    ----------
    geometry : LeafGeometry
        The leaf in its own frame (cm).
    tissue_cm, blade_tissue_cm : shapely Polygon
        Blade and petiole tissue, and blade tissue alone, holes cut out (leaf frame, cm).
    rotation_deg : float, keyword-only
        Orientation on the page: 0 = tip up, positive = counter-clockwise on screen.
    margin_cm : float, keyword-only
        Clear background around the tissue's bounding box on every side.
    px_per_cm : float, keyword-only
        Scan resolution.

    Returns
    -------
    PixelGeometry
        The geometry in continuous (row, col) pixel coordinates; its centreline runs from
        the petiole's free end to the junction.
    tuple of int
        The image's ``(height, width)``.
    """
    placement = _Placement(rotation_deg, px_per_cm)
    page = placement.page(np.asarray(tissue_cm.exterior.coords))
    x_min, y_min = page.min(axis=0)
    x_max, y_max = page.max(axis=0)
    margin = margin_cm
    height = math.ceil((y_max - y_min + 2 * margin) * px_per_cm) + 1
    width = math.ceil((x_max - x_min + 2 * margin) * px_per_cm) + 1
    placement.offset = ((y_max + margin) * px_per_cm, (margin - x_min) * px_per_cm)

    holes_px = np.zeros((len(geometry.hole_circles), 3))
    if len(geometry.hole_circles):
        holes_px[:, :2] = placement.to_px(geometry.hole_circles[:, :2])
        holes_px[:, 2] = geometry.hole_circles[:, 2] * px_per_cm
    junction = tuple(float(a) for a in placement.to_px(np.array([0.0, 0.0])))
    tip = tuple(float(a) for a in placement.to_px(np.asarray(geometry.tip)))
    centreline_px = placement.to_px(geometry.centreline)[::-1].copy()
    px = PixelGeometry(
        tissue=placement.polygon_px(tissue_cm),
        blade=placement.polygon_px(geometry.blade),
        blade_tissue=placement.polygon_px(blade_tissue_cm),
        petiole=None if geometry.petiole is None else placement.polygon_px(geometry.petiole),
        centreline=centreline_px,
        veins=[(placement.polygon_px(v), w) for v, w in geometry.veins],
        holes=holes_px,
        tip=(tip[0], tip[1]),
        junction=(junction[0], junction[1]),
        # +v is (sin a, -cos a) on screen (x right, y up), i.e. (cos a, sin a) in (row, col).
        across=(placement.cos, placement.sin),
    )
    return px, (height, width)
