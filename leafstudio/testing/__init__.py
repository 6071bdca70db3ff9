"""LeafStudio's test oracle: synthetic leaf scans whose truth is known exactly.

This package is for the tests, the benchmarks and the bundled sample scan only; the product
(the digitizer, the GUI, the renderer, the CLI) never imports it. The digitizer's tests need
scans whose true outline, areas and lengths are known exactly. :func:`synthesize_scan` makes
them: the leaf is built as an analytic polygon in centimetres, rasterised with exact
anti-aliasing, textured, laid on a chosen background and put through the defects a flatbed
scanner adds (shadow, dust, blur, sensor noise, JPEG). The default leaf is the size of the
paper's *Cornus walteri* leaf (Lin & He 2007, §1), which was laid on graph paper and scanned.

Modules
-------
specs
    :class:`LeafSpec`, :class:`ScanSpec` and the choices they accept (:data:`SHAPES`,
    :data:`COLOURS`, :data:`BACKGROUNDS`).
shapes
    Blade outlines: pinnate profiles, palmate lobes, serrate teeth.
parts
    Petiole, veins, insect holes, and the whole leaf geometry in the leaf frame.
placement
    The rigid map from the leaf frame to pixel coordinates, and the image size.
raster
    The exact anti-aliased coverage rasteriser behind the truth masks.
paint
    Leaf colours and texture, backgrounds (graph paper included), dust, drop shadow.
scan
    :func:`synthesize_scan`, :class:`SyntheticScan`, :func:`side_by_side`, :func:`write_scan`.

Geometry
--------
The leaf is built in its own frame, in cm: the midrib runs along +u from the junction (where the
petiole meets the blade, at the origin) to the tip at ``u = blade_length_cm``; v runs across the
blade (to the right of the midrib when looking from the junction to the tip). This is the
paper's local frame (§2.2) seen from above: u is its Z, v its X. The petiole continues from the
junction backwards (towards -u), bending with a constant signed curvature, to its free end, the
*base*.

On the page, ``ScanSpec.rotation_deg = 0`` puts the tip straight up; a positive rotation turns
the leaf counter-clockwise as seen on screen. So the direction from junction to tip has the
on-screen angle ``90 + rotation_deg`` degrees, counted counter-clockwise from the +column axis,
i.e. ``atan2(-(tip_row - junction_row), tip_col - junction_col)``.

Pixel convention
----------------
Images are indexed (row, col). Pixel (i, j) is the unit square centred on the point (i, j), so
the image covers ``[-0.5, H - 0.5] x [-0.5, W - 0.5]`` in pixel coordinates. All ``*_px``
outputs use these continuous coordinates. A ring is "counter-clockwise in image view" (as seen
on screen, rows growing downwards) exactly when its shoelace area computed on (row, col) pairs
taken as (x, y) is positive.

Truth
-----
Lengths and areas are exact: they come from the polygons (shapely), not from pixel counts. The
masks are the polygons' pixel coverage thresholded at one half, the coverage itself being exact
along columns and sampled on 16 sub-rows per pixel row (see
:func:`leafstudio.testing.raster.coverage`).
"""

from leafstudio.testing.scan import SyntheticScan, side_by_side, synthesize_scan, write_scan
from leafstudio.testing.specs import BACKGROUNDS, COLOURS, SHAPES, LeafSpec, ScanSpec

__all__ = [
    "BACKGROUNDS",
    "COLOURS",
    "SHAPES",
    "LeafSpec",
    "ScanSpec",
    "SyntheticScan",
    "side_by_side",
    "synthesize_scan",
    "write_scan",
]
