"""Making a synthetic scan: :func:`synthesize_scan`, its result, and writing it to disk.

:func:`synthesize_scan` builds the leaf (:mod:`~leafstudio.testing.shapes`,
:mod:`~leafstudio.testing.parts`), lays it on the page (:mod:`~leafstudio.testing.placement`),
rasterises it exactly (:mod:`~leafstudio.testing.raster`), paints it
(:mod:`~leafstudio.testing.paint`) and puts it through the scanner's defects. The result, a
:class:`SyntheticScan`, carries the exact truth with the picture. :func:`side_by_side` puts
several on one page and :func:`write_scan` saves one as a tagged PNG or JPEG.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import cv2
import numpy as np
from numpy.typing import NDArray
from PIL import Image, PngImagePlugin
from shapely.geometry import Polygon  # type: ignore[import-untyped, unused-ignore]

from leafstudio.testing.paint import cast_shadow, mix, paint_background, paint_leaf, scatter_dust
from leafstudio.testing.parts import leaf_geometry, tissue_of
from leafstudio.testing.placement import exterior_ccw, place_leaf, ring_start
from leafstudio.testing.raster import coverage_of
from leafstudio.testing.specs import CM_PER_INCH, LeafSpec, ScanSpec, check_positive

__all__ = ["SyntheticScan", "side_by_side", "synthesize_scan", "write_scan"]

FloatArray = NDArray[np.float64]
Float32Array = NDArray[np.float32]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class SyntheticScan:
    """A synthetic scan and the exact truth about the leaf in it.

    All ``*_px`` coordinates are continuous (row, col) pixel coordinates (pixel centres at
    integers); see :mod:`leafstudio.testing` for the conventions.

    Attributes
    ----------
    image_rgb : ndarray of uint8, shape (H, W, 3)
        The scan.
    mask : ndarray of bool, shape (H, W)
        True leaf tissue (blade and petiole; insect holes are False): the pixels more than half
        covered by it. A pointed tip is thinner than a pixel near its end, so the mask stops
        short of it (at 150 dpi by 0.02-0.07 cm depending on the shape); the lengths below
        are the polygon's.
    blade_mask : ndarray of bool, shape (H, W)
        Blade tissue only (holes False, petiole False outside the blade outline).
    px_per_cm : float
        ``dpi / 2.54``.
    outline_px : ndarray, shape (N, 2)
        Outer boundary of blade and petiole together, counter-clockwise in image view, not
        closed (the first point is not repeated), starting at the vertex nearest the base.
    blade_outline_px : ndarray, shape (M, 2)
        The blade outline alone, counter-clockwise in image view, not closed, starting at the
        tip.
    petiole_centreline_px : ndarray, shape (K, 2)
        The petiole centreline from its free end (the base) to the junction; shape (0, 2)
        when there is no petiole.
    junction_px, base_px, tip_px : tuple of float
        Where the petiole meets the blade, the petiole's free end (the junction when there is
        no petiole) and the blade tip.
    tissue_area_cm2 : float
        Exact area of the tissue (blade + petiole, holes excluded).
    filled_area_cm2 : float
        Exact area inside :attr:`outline_px` (holes filled).
    blade_area_cm2 : float
        Exact area of the blade tissue (holes excluded).
    blade_length_cm, blade_width_cm, petiole_length_cm : float
        The true dimensions (equal to the :class:`LeafSpec`'s).
    grid_period_px : float or None
        True minor grid period in pixels on graph paper, measured across the lines (which
        are tilted by ``scan.grid_rotation_deg`` against the image axes), else None.
    holes_px : ndarray, shape (n_holes, 3)
        Each insect hole's centre row, centre col and mean radius, pixels.
    leaf, scan : LeafSpec, ScanSpec
        The specifications the scan was made from.
    """

    image_rgb: NDArray[np.uint8]
    mask: BoolArray
    blade_mask: BoolArray
    px_per_cm: float
    outline_px: FloatArray
    blade_outline_px: FloatArray
    petiole_centreline_px: FloatArray
    junction_px: tuple[float, float]
    base_px: tuple[float, float]
    tip_px: tuple[float, float]
    tissue_area_cm2: float
    filled_area_cm2: float
    blade_area_cm2: float
    blade_length_cm: float
    blade_width_cm: float
    petiole_length_cm: float
    grid_period_px: float | None
    holes_px: FloatArray
    leaf: LeafSpec
    scan: ScanSpec

    @property
    def dpi(self) -> float:
        """Scan resolution in dots per inch."""
        return self.px_per_cm * CM_PER_INCH

    def truth(self) -> dict[str, object]:
        """The scalar truth and the specs as plain JSON-able values.

        Returns
        -------
        dict
            Keys ``dpi``, ``px_per_cm``, ``tissue_area_cm2``, ``filled_area_cm2``,
            ``blade_area_cm2``, ``blade_length_cm``, ``blade_width_cm``,
            ``petiole_length_cm``, ``grid_period_px``, ``junction_px``, ``base_px``,
            ``tip_px``, ``holes_px``, ``leaf`` and ``scan`` (the specs as dicts).
        """
        return {
            "dpi": self.dpi,
            "px_per_cm": self.px_per_cm,
            "tissue_area_cm2": self.tissue_area_cm2,
            "filled_area_cm2": self.filled_area_cm2,
            "blade_area_cm2": self.blade_area_cm2,
            "blade_length_cm": self.blade_length_cm,
            "blade_width_cm": self.blade_width_cm,
            "petiole_length_cm": self.petiole_length_cm,
            "grid_period_px": self.grid_period_px,
            "junction_px": list(self.junction_px),
            "base_px": list(self.base_px),
            "tip_px": list(self.tip_px),
            "holes_px": self.holes_px.tolist(),
            "leaf": dict(vars(self.leaf)),
            "scan": dict(vars(self.scan)),
        }


_DEFAULT_LEAF: Final = LeafSpec()
_DEFAULT_SCAN: Final = ScanSpec()


def synthesize_scan(
    leaf: LeafSpec = _DEFAULT_LEAF,
    scan: ScanSpec = _DEFAULT_SCAN,
    *,
    rng: np.random.Generator | int | None = None,
) -> SyntheticScan:
    """Make a synthetic flatbed scan of a leaf whose geometry is known exactly.

    The blade is a dense analytic polygon (an ovate, elliptic, lanceolate, cordate, palmate
    or serrate outline, see :class:`LeafSpec`), the petiole a flat-ended band around a curved
    centreline; they are placed on the page (:class:`ScanSpec`), rasterised with exact pixel
    coverage (anti-aliased edges), textured (lamina colour and mottling, paler veins, a fine
    vein network, necrotic rims round the holes, a shaded petiole) and laid on the background.
    The scanner's defects follow in the order they arise: drop shadow, dust, optical blur,
    sensor noise, JPEG compression.

    Parameters
    ----------
    leaf : LeafSpec
        The leaf (defaults to a 10 x 6 cm ovate blade on a 4 cm petiole, the size of the
        paper's *Cornus walteri* leaf, Lin & He 2007 §1).
    scan : ScanSpec
        Resolution, background and defects.
    rng : numpy.random.Generator, int or None, keyword-only
        Source of randomness (hole positions, textures, grid phase, dust, noise), passed to
        :func:`numpy.random.default_rng`. The same seed gives the same scan.

    Returns
    -------
    SyntheticScan
        The image and the exact truth: masks, outlines, key points, areas and lengths.

    Raises
    ------
    ValueError
        If the holes cannot be fitted into the blade.

    Examples
    --------
    >>> s = synthesize_scan(LeafSpec(holes=2), ScanSpec(dpi=100, background="black"), rng=0)
    >>> s.image_rgb.dtype, s.mask.shape == s.image_rgb.shape[:2]
    (dtype('uint8'), True)
    >>> round(s.blade_length_cm, 6), round(s.px_per_cm, 3)
    (10.0, 39.37)
    """
    rng = np.random.default_rng(rng)
    px_per_cm = scan.dpi / CM_PER_INCH
    geometry = leaf_geometry(leaf, rng)
    blade_tissue_cm, tissue_cm = tissue_of(geometry)
    px, shape = place_leaf(
        geometry,
        tissue_cm,
        blade_tissue_cm,
        rotation_deg=scan.rotation_deg,
        margin_cm=scan.margin_cm,
        px_per_cm=px_per_cm,
    )

    cov_tissue = coverage_of(px.tissue, shape)
    cov_blade_tissue = coverage_of(px.blade_tissue, shape)
    cov_blade_filled = coverage_of(px.blade, shape)
    mask = cov_tissue > 0.5
    blade_mask = cov_blade_tissue > 0.5

    background, grid_period_px = paint_background(
        scan.background,
        shape,
        px_per_cm,
        scan.grid_period_mm,
        rng,
        grid=(scan.grid_ink, scan.grid_contrast, scan.grid_rotation_deg),
    )
    if scan.shadow:
        cast_shadow(background, cov_tissue, px_per_cm)
    texture = paint_leaf(px, cov_blade_filled, mask, leaf, px_per_cm, rng)
    image = mix(background, texture, cov_tissue)
    if scan.dust:
        scatter_dust(image, mask, scan.dust, px_per_cm, rng)
    image_u8 = _optics_and_sensor(image, scan, rng)

    centreline_px = px.centreline
    base = (
        (float(centreline_px[0, 0]), float(centreline_px[0, 1]))
        if len(centreline_px)
        else px.junction
    )
    return SyntheticScan(
        image_rgb=image_u8,
        mask=mask,
        blade_mask=blade_mask,
        px_per_cm=px_per_cm,
        outline_px=ring_start(exterior_ccw(px.tissue), base),
        blade_outline_px=ring_start(exterior_ccw(px.blade), px.tip),
        petiole_centreline_px=centreline_px,
        junction_px=px.junction,
        base_px=base,
        tip_px=px.tip,
        tissue_area_cm2=float(tissue_cm.area),
        filled_area_cm2=float(Polygon(tissue_cm.exterior).area),
        blade_area_cm2=float(blade_tissue_cm.area),
        blade_length_cm=float(leaf.blade_length_cm),
        blade_width_cm=float(leaf.blade_width_cm),
        petiole_length_cm=float(leaf.petiole_length_cm),
        grid_period_px=grid_period_px,
        holes_px=px.holes,
        leaf=leaf,
        scan=scan,
    )


def _optics_and_sensor(
    image: Float32Array, scan: ScanSpec, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """The scanner's last defects, in order: optical blur, sensor noise, 8 bits, JPEG."""
    if scan.blur_px > 0:
        image = np.asarray(cv2.GaussianBlur(image, (0, 0), scan.blur_px), dtype=np.float32)
    if scan.noise_std > 0:
        image += scan.noise_std * rng.standard_normal(image.shape, dtype=np.float32)
    image_u8 = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if scan.jpeg_quality is not None:
        buffer = io.BytesIO()
        Image.fromarray(image_u8, "RGB").save(buffer, "JPEG", quality=scan.jpeg_quality)
        buffer.seek(0)
        with Image.open(buffer) as decoded:
            image_u8 = np.asarray(decoded.convert("RGB")).copy()
    return image_u8


def side_by_side(*scans: SyntheticScan) -> NDArray[np.uint8]:
    """The scans' pictures on one white page, left to right, top-aligned.

    Each leaf keeps its pixel coordinates shifted by the widths of the scans to its left
    (a multi-leaf page for :func:`~leafstudio.digitize.build.build_leaves` and ``pick``).
    """
    if not scans:
        raise ValueError("side_by_side: no scans")
    height = max(scan.image_rgb.shape[0] for scan in scans)
    columns = []
    for scan in scans:
        column = np.full((height, scan.image_rgb.shape[1], 3), 255, np.uint8)
        column[: scan.image_rgb.shape[0]] = scan.image_rgb
        columns.append(column)
    return np.concatenate(columns, axis=1)


def write_scan(
    scan: SyntheticScan,
    path: str | Path,
    *,
    dpi: float | None = None,
    jpeg_quality: int = 95,
    metadata: Mapping[str, str] | None = None,
) -> None:
    """Write a synthetic scan as an RGB PNG or JPEG with its DPI tag.

    Parameters
    ----------
    scan : SyntheticScan
        The scan to write.
    path : str or Path
        Destination; the suffix (``.png``, ``.jpg`` or ``.jpeg``) picks the format.
    dpi : float or None, keyword-only
        Resolution to record in the file (PNG ``pHYs``, JPEG JFIF density); None = the scan's
        own. Writing a different value makes a scan whose tag lies, as real ones sometimes do.
    jpeg_quality : int, keyword-only
        JPEG quality, 1-100 (JPEG only).
    metadata : mapping of str to str or None, keyword-only
        Text to embed: PNG text chunks, or a JPEG comment holding the mapping as JSON.

    Raises
    ------
    ValueError
        For an unsupported suffix or a non-positive dpi.

    Notes
    -----
    PNG stores resolution in whole pixels per metre and JFIF in whole dots per inch, so the
    tag reads back rounded (150 dpi -> 5906 px/m -> 150.01 dpi in PNG).
    """
    path = Path(path)
    dpi_value = scan.dpi if dpi is None else float(dpi)
    check_positive(dpi_value, "dpi")
    image = Image.fromarray(np.ascontiguousarray(scan.image_rgb), "RGB")
    suffix = path.suffix.lower()
    if suffix == ".png":
        info = PngImagePlugin.PngInfo()
        for key, value in (metadata or {}).items():
            info.add_text(key, value)
        image.save(path, "PNG", dpi=(dpi_value, dpi_value), pnginfo=info, optimize=True)
    elif suffix in (".jpg", ".jpeg"):
        extra: dict[str, object] = {}
        if metadata:
            extra["comment"] = json.dumps(dict(metadata))
        image.save(path, "JPEG", dpi=(dpi_value, dpi_value), quality=jpeg_quality, **extra)
    else:
        raise ValueError(f"path: unsupported suffix {path.suffix!r} (use .png, .jpg or .jpeg)")
