"""The leaf's texture: the scan cropped to the leaf, with alpha and no background halo.

Two things spoil a cut-out leaf texture. The alpha edge: a hard 0/1 mask looks jagged, so
alpha is the mask blurred by a Gaussian of :data:`ALPHA_SIGMA_PX` (an anti-aliased ramp about
one pixel wide, centred on the pixel edges, where the mesh's outline lies). And the colour
under (semi-)transparent texels: bilinear filtering and mipmaps mix neighbouring texels, so
any background colour left there - and the scan's own light fringe in the outermost tissue
pixels - shows as a pale halo. So every texel that is not well inside the tissue (within
``bleed_px`` of its edge, or outside it, holes included) takes its colour from the interior
tissue texels around it, by *push-pull* (Gortler et al. 1996, "The Lumigraph", section 3.4):
the interior's colours, weighted by coverage, are averaged down an image pyramid until every
texel of the coarsest level has some, and each texel without colour of its own takes the
level above's, upsampled. The background never reaches the texture at all, and the fill
varies smoothly away from the leaf (which mipmaps like).

UV convention (:func:`texture_coordinates`): ``u`` runs along columns and ``v`` along rows,
``v = 0`` at the *first row* of the texture array (the top of the scan). That is glTF's
convention (origin at the image's top-left), and OpenGL's as well when the array is
uploaded as it is (row 0 first, e.g. ``ctx.texture((w, h), 4, rgba.tobytes())`` in moderngl),
since OpenGL puts the first row of the data at ``t = 0``. Do not flip the image on upload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final, TypeVar

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.digitize._bed_colour import trimmed_tissue
from leafstudio.digitize.imaging import as_rgb8
from leafstudio.digitize.work import upsampled_mask255
from leafstudio.model.doubt import LeafWarning

FloatArray = NDArray[np.float64]
UInt8Array = NDArray[np.uint8]

#: Gaussian sigma (px) of the alpha edge.
ALPHA_SIGMA_PX = 0.6
#: Outermost tissue pixels (px) whose colour is replaced by the interior's.
DEFAULT_BLEED_PX = 2.0
#: Share of a texture's opaque texels that may show the bed's colour without a warning.
BACKGROUND_MAX_FRACTION = 0.005

__all__ = [
    "ALPHA_SIGMA_PX",
    "BACKGROUND_MAX_FRACTION",
    "DEFAULT_BLEED_PX",
    "TextureParts",
    "background_warnings",
    "leaf_texture",
    "leaf_texture_of_working",
    "texture_coordinates",
    "texture_parts",
]


def _as_rgb8(image: ArrayLike) -> UInt8Array:
    """:func:`~leafstudio.digitize.imaging.as_rgb8`, integer types other than uint8/uint16 clipped.

    The texture also takes any other integer samples as 0..255, clipped (the shared rule
    refuses them).
    """
    img = np.asarray(image)
    if np.issubdtype(img.dtype, np.integer) and img.dtype not in (np.uint8, np.uint16):
        img = np.asarray(np.clip(img, 0, 255), dtype=np.uint8)
    return as_rgb8(img)


def leaf_texture(
    rgb: ArrayLike,
    mask: ArrayLike,
    *,
    pad_px: int = 4,
    bleed_px: float = DEFAULT_BLEED_PX,
) -> tuple[UInt8Array, tuple[int, int]]:
    """Cut the leaf out of the scan as an RGBA texture with a clean, anti-aliased edge.

    Parameters
    ----------
    rgb : array_like, shape (H, W, 3)
        The scan (uint8; uint16, bool and float in [0, 1] are converted; grey and RGBA are
        accepted).
    mask : array_like of bool, shape (H, W)
        Leaf tissue. Holes (False inside the leaf) become transparent.
    pad_px : int
        Transparent margin around the leaf's bounding box; it is kept even where the box
        touches the image's edge (the texture then starts before the image).
    bleed_px : float
        Tissue pixels within this distance of the edge get the colour of the interior
        (the scan's light fringe); 0 keeps every tissue pixel's own colour.

    Returns
    -------
    rgba : ndarray, shape (h, w, 4), uint8
        RGB bled from the interior wherever the texel is not interior tissue; alpha is the
        mask with a Gaussian edge: 255 inside, 0 outside, the ramp in the texels on either
        side of the edge (>= 128 exactly on the tissue).
    crop_offset : tuple of int
        ``(row0, col0)``: the image position of the texture's first texel (may be
        negative).

    Raises
    ------
    ValueError
        If the shapes disagree or the mask is empty.

    Examples
    --------
    >>> scan = np.full((50, 60, 3), 255, np.uint8)
    >>> leaf = np.zeros((50, 60), bool); leaf[10:40, 20:45] = True
    >>> scan[leaf] = (40, 120, 30)
    >>> rgba, (row0, col0) = leaf_texture(scan, leaf)
    >>> rgba.shape, (row0, col0), rgba[0, 0].tolist()
    ((38, 33, 4), (6, 16), [40, 120, 30, 0])
    """
    parts = texture_parts(rgb, mask, 1, pad_px=pad_px, bleed_px=bleed_px)
    return parts.rgba(), parts.origin


def leaf_texture_of_working(
    rgb: ArrayLike,
    mask: NDArray[np.bool_],
    factor: int,
    *,
    pad_px: int = 4,
    bleed_px: float = DEFAULT_BLEED_PX,
) -> tuple[UInt8Array, tuple[int, int]]:
    """:func:`leaf_texture` of a leaf found on a copy of ``rgb`` reduced by ``factor``.

    ``mask`` is the leaf at the reduced scale, ``(H // f, W // f)``; it is upsampled to
    ``rgb``'s resolution (:func:`~leafstudio.digitize.work.upsampled_mask`) and the texture
    cut from ``rgb`` itself. The fill under the edge and outside it is pulled at the reduced
    scale (from ``rgb``'s interior reduced by box averaging) and upsampled: it only has to
    vary smoothly, and that is a quarter of the work at ``factor`` 2. With ``factor`` 1
    this is :func:`leaf_texture`.
    """
    parts = texture_parts(rgb, mask, factor, pad_px=pad_px, bleed_px=bleed_px)
    return parts.rgba(), parts.origin


@dataclass(frozen=True, eq=False)
class TextureParts:
    """A leaf texture before its alpha channel is added (:meth:`rgba`).

    Made by :func:`texture_parts`, in two steps so that a build can make them on
    different threads.

    Attributes
    ----------
    colour : ndarray of uint8, shape (h, w, 3)
        The texture's colour: the scan's inside the tissue, bled outside it.
    tissue : ndarray of uint8, shape (h, w)
        The leaf's tissue in the texture, 0/1 (or 0/255 when ``scaled``).
    origin : tuple of int
        ``(row0, col0)``: the image position of the texture's first texel (may be
        negative).
    scaled : bool
        Whether ``tissue`` is 0/255.
    background_fraction : float
        The share of the tissue's texels whose colour is still the bed's (see
        :func:`background_warnings`).
    """

    colour: UInt8Array
    tissue: UInt8Array
    origin: tuple[int, int]
    scaled: bool = False
    background_fraction: float = 0.0

    def rgba(self) -> UInt8Array:
        """The texture: :attr:`colour` and the alpha edge of :attr:`tissue`."""
        return _with_alpha(self.colour, self.tissue, scaled=self.scaled)


def texture_parts(
    rgb: ArrayLike,
    mask: ArrayLike,
    factor: int = 1,
    *,
    pad_px: int = 4,
    bleed_px: float = DEFAULT_BLEED_PX,
) -> TextureParts:
    """:func:`leaf_texture` (``factor`` 1) or :func:`leaf_texture_of_working`, but the alpha."""
    image = _as_rgb8(rgb)
    f = int(factor)
    if f == 1:
        tissue = np.asarray(mask).astype(bool)
        if tissue.shape != image.shape[:2]:
            raise ValueError(
                f"mask: shape {tissue.shape} differs from the image's {image.shape[:2]}"
            )
        _check_margins(pad_px, bleed_px)
        crop_rgb, crop_mask, origin = _crop(image, tissue, int(pad_px))
        crop_mask, interior, share = _leaf_only(crop_rgb, crop_mask, float(bleed_px))
        return TextureParts(
            _push_pull(crop_rgb, interior), crop_mask, origin, background_fraction=share
        )
    small = np.asarray(mask, dtype=bool)
    if small.shape != (image.shape[0] // f, image.shape[1] // f):
        raise ValueError(
            f"mask: shape {small.shape} is not the image's {image.shape[:2]} reduced by {f}"
        )
    _check_margins(pad_px, bleed_px)
    # The texture's box, in whole working pixels: the leaf's blocks and the margin. (The
    # upsampled mask's edge runs along the blocks' outer sides, so its box is the blocks'.)
    x, y, bw, bh = cv2.boundingRect(small.view(np.uint8))
    if bw == 0 or bh == 0:
        raise ValueError("mask: holds no tissue")
    pad = -(-int(pad_px) // f)
    wy, wx, wh, ww = y - pad, x - pad, bh + 2 * pad, bw + 2 * pad
    window = _window(small.view(np.uint8), wy, wx, wh, ww) * np.uint8(255)
    row0, col0, h, w = f * wy, f * wx, f * wh, f * ww
    # At full resolution only what must be: the mask (0/255), the scan's window, the
    # interior, one colour buffer, the alpha and the result.
    tissue = upsampled_mask255(window, f)
    crop_rgb = _window(image, row0, col0, h, w)
    tissue, interior, share = _leaf_only(crop_rgb, tissue, float(bleed_px))
    known = interior.view(np.uint8) * np.uint8(255)
    colour = np.zeros((h, w, 3), np.uint8)
    cv2.copyTo(crop_rgb, known, colour)  # premultiplied by coverage (0 or 1)
    # The interior's colours and coverage box-averaged to the working scale, filled there
    # by push-pull, upsampled into the colour buffer; then the interior's own colours.
    summed = cv2.resize(colour, (ww, wh), interpolation=cv2.INTER_AREA)
    cover = np.asarray(cv2.resize(known, (ww, wh), interpolation=cv2.INTER_AREA), np.uint8)
    own = np.asarray(cv2.divide(summed, cv2.merge([cover, cover, cover]), scale=255.0), np.uint8)
    filled = _push_pull(own, cover > 0)
    cv2.resize(filled, (w, h), dst=colour, interpolation=cv2.INTER_LINEAR)
    cv2.copyTo(crop_rgb, known, colour)
    return TextureParts(colour, tissue, (row0, col0), scaled=True, background_fraction=share)


def _leaf_only(
    crop_rgb: UInt8Array, tissue: UInt8Array, bleed_px: float
) -> tuple[UInt8Array, NDArray[np.bool_], float]:
    """The tissue less the texels that show the bed, its interior, the bed share kept.

    The cut (:func:`~leafstudio.digitize._bed_colour.trimmed_tissue`) is made with the
    interior of the mask as given; the interior returned is the cut tissue's (its texels
    keep the scan's colour), and the share is of the cut tissue's texels that keep a bed
    colour there.
    """
    interior = _interior_or_all(tissue, bleed_px)
    trimmed, cut = trimmed_tissue(crop_rgb, tissue, interior, bleed_px)
    if cut.cut_px and cv2.countNonZero(trimmed):
        tissue = trimmed
        interior = _interior_or_all(tissue, bleed_px)
    return tissue, interior, cut.kept_fraction(tissue, interior)


def background_warnings(parts: TextureParts) -> tuple[LeafWarning, ...]:
    """``background_in_texture`` when too many of the texture's opaque texels show the bed.

    Too many is more than :data:`BACKGROUND_MAX_FRACTION` of them; otherwise none.

    The texture cuts from its alpha the texels that show the bed (its shadow along a
    margin, the bed through a hole) and gives its edge the interior's colour; the bed
    colour it still holds is that of small enclosed patches it cannot tell from tissue
    (``parts.background_fraction``).
    """
    share = parts.background_fraction
    if share <= BACKGROUND_MAX_FRACTION:
        return ()
    return (
        LeafWarning.of(
            "background_in_texture", f"{100 * share:.1f} % of the leaf's texels show the bed"
        ),
    )


def _window(array: UInt8Array, row0: int, col0: int, h: int, w: int) -> UInt8Array:
    """``array[row0 : row0 + h, col0 : col0 + w]``, zero where that runs past its edges.

    A view when the window lies inside the array.
    """
    r0, c0 = max(row0, 0), max(col0, 0)
    r1, c1 = min(row0 + h, array.shape[0]), min(col0 + w, array.shape[1])
    if (r0, c0, r1, c1) == (row0, col0, row0 + h, col0 + w):
        return array[r0:r1, c0:c1]
    out = np.zeros((h, w, *array.shape[2:]), array.dtype)
    if r1 > r0 and c1 > c0:
        out[r0 - row0 : r1 - row0, c0 - col0 : c1 - col0] = array[r0:r1, c0:c1]
    return out


def _check_margins(pad_px: int, bleed_px: float) -> None:
    if int(pad_px) < 0 or not (float(bleed_px) >= 0.0 and math.isfinite(bleed_px)):
        raise ValueError("pad_px and bleed_px must be >= 0")


def _crop(
    image: UInt8Array, tissue: NDArray[np.bool_], pad: int
) -> tuple[UInt8Array, UInt8Array, tuple[int, int]]:
    """The image and the mask (0/1) cropped to the tissue's box plus ``pad``, and its corner.

    Zero-padded where the box runs past the image.
    """
    x, y, bw, bh = cv2.boundingRect(tissue.view(np.uint8))
    if bw == 0 or bh == 0:
        raise ValueError("mask: holds no tissue")
    row0, col0 = y - pad, x - pad
    h, w = bh + 2 * pad, bw + 2 * pad
    src_r0, src_c0 = max(row0, 0), max(col0, 0)
    src_r1, src_c1 = min(row0 + h, image.shape[0]), min(col0 + w, image.shape[1])
    if (src_r0, src_c0, src_r1, src_c1) == (row0, col0, row0 + h, col0 + w):
        crop_rgb = np.ascontiguousarray(image[src_r0:src_r1, src_c0:src_c1])
        crop_mask = np.ascontiguousarray(tissue[src_r0:src_r1, src_c0:src_c1]).view(np.uint8)
        return crop_rgb, crop_mask, (row0, col0)
    dst = (slice(src_r0 - row0, src_r1 - row0), slice(src_c0 - col0, src_c1 - col0))
    crop_mask = np.zeros((h, w), np.uint8)
    crop_mask[dst] = tissue[src_r0:src_r1, src_c0:src_c1]
    crop_rgb = np.zeros((h, w, 3), np.uint8)
    crop_rgb[dst] = image[src_r0:src_r1, src_c0:src_c1]
    return crop_rgb, crop_mask, (row0, col0)


def _interior_or_all(crop_mask: UInt8Array, bleed_px: float) -> NDArray[np.bool_]:
    interior = _interior(crop_mask, bleed_px)
    if cv2.countNonZero(interior.view(np.uint8)) == 0:  # thinner than the fringe: all of it
        interior = crop_mask > 0
    return interior


def _with_alpha(colour: UInt8Array, crop_mask: UInt8Array, *, scaled: bool = False) -> UInt8Array:
    """RGBA: ``colour`` and the alpha edge of ``crop_mask`` (0/1; 0/255 when ``scaled``)."""
    soft = cv2.GaussianBlur(
        crop_mask if scaled else crop_mask * np.uint8(255),
        (0, 0),
        ALPHA_SIGMA_PX,
        borderType=cv2.BORDER_CONSTANT,
    )
    # The Gaussian's far tail (a few 1/255 steps) is noise: the ramp is the first ring of
    # texels on either side of the edge.
    alpha = np.asarray(cv2.LUT(soft, _ALPHA_TAILS, dst=soft))
    # The colour with an alpha channel added, then the alpha written into it (quicker than
    # interleaving the four channels with mixChannels).
    rgba = np.asarray(cv2.cvtColor(colour, cv2.COLOR_RGB2RGBA), dtype=np.uint8)
    return np.asarray(cv2.insertChannel(np.ascontiguousarray(alpha), rgba, 3), dtype=np.uint8)


#: Alpha lookup that zeroes the Gaussian's far tails (<= 2) and saturates its top (>= 253).
_ALPHA_TAILS: Final[UInt8Array] = np.clip(
    np.where(np.arange(256) >= 253, 255, np.where(np.arange(256) <= 2, 0, np.arange(256))), 0, 255
).astype(np.uint8)


def _interior(mask: UInt8Array, bleed_px: float) -> NDArray[np.bool_]:
    """Tissue farther than ``bleed_px`` from the background (pixel centre to pixel centre).

    That is the erosion of the mask by the disc of radius ``bleed_px``: a texel is interior
    when no background texel lies within that distance (the outermost tissue ring is at
    distance 1). Outside the array counts as tissue, as in OpenCV's distance transform.
    """
    if bleed_px < 1.0:
        return mask > 0
    if bleed_px > 8.0:  # a large disc: the exact distance transform is cheaper than erosion
        inside = cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        out: NDArray[np.bool_] = inside > bleed_px
        return out
    r = math.floor(bleed_px)
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    disc = (yy * yy + xx * xx <= bleed_px * bleed_px).astype(np.uint8)
    eroded = cv2.erode(mask, disc, borderType=cv2.BORDER_CONSTANT, borderValue=1)
    return np.asarray(eroded, dtype=np.uint8) > 0


def _push_pull(rgb: UInt8Array, known: NDArray[np.bool_]) -> UInt8Array:
    """``rgb`` where ``known``; elsewhere a push-pull fill from the known texels around.

    Pull: the known colours, premultiplied by their coverage, and the coverage itself are
    box-averaged 2 x 2 down a pyramid until no texel of the coarsest level is empty (or it is
    one texel). Push: from the top down, each level's empty texels take the level above's
    colour, upsampled bilinearly. The first level is made from the even part of the texture
    (a last odd row or column is left out of the pull - it is the transparent margin unless
    ``pad_px`` is 0 - but still filled), and the first and last steps run in 8 bits (the
    colour of a partly known 2 x 2 block is then within 2 steps of 255 of the exact mean).
    At least one texel must be known.
    """
    h, w = known.shape
    if h < 2 or w < 2:
        mean = rgb[known].mean(axis=0) if known.any() else np.zeros(3)
        out = np.empty_like(rgb)
        out[:] = np.rint(mean).astype(np.uint8)
        out[known] = rgb[known]
        return out
    k8 = known.view(np.uint8)
    even = (slice(0, h - h % 2), slice(0, w - w % 2))
    size = (w // 2, h // 2)
    premultiplied = cv2.copyTo(rgb, k8, np.zeros_like(rgb))
    colour8 = np.asarray(cv2.resize(premultiplied[even], size, interpolation=cv2.INTER_AREA))
    count = np.asarray(cv2.resize(k8[even] * np.uint8(64), size, interpolation=cv2.INTER_AREA))
    # Level 1 in 8 bits: its own colour where any texel is known (the mean times 4 / count).
    have8 = count > 0
    quarters = cv2.merge([count, count, count])  # 16 per known texel of the block
    own8 = np.asarray(cv2.divide(colour8, quarters, scale=64.0), dtype=np.uint8)
    colour = colour8.astype(np.float32)
    weight = count.astype(np.float32) * np.float32(1.0 / 64.0)
    levels: list[tuple[NDArray[np.float32], NDArray[np.float32]]] = []
    while weight.size > 1 and cv2.countNonZero(weight) < weight.size:
        half = ((weight.shape[1] + 1) // 2, (weight.shape[0] + 1) // 2)
        colour = np.asarray(cv2.resize(colour, half, interpolation=cv2.INTER_AREA))
        weight = np.asarray(cv2.resize(weight, half, interpolation=cv2.INTER_AREA))
        levels.append((colour, weight))
    if levels:
        colour, weight = levels[-1]
        filled = _own_colour(colour, weight)
        if cv2.countNonZero(weight) < weight.size:  # nothing known was pulled up here
            known_mean = cv2.mean(rgb, mask=k8)[:3]
            filled[weight <= 0] = np.asarray(known_mean, np.float32)
        for colour, weight in reversed(levels[:-1]):
            up = _upsampled(filled, weight.shape)
            own = _own_colour(colour, weight)
            filled = np.where((weight > 0)[:, :, np.newaxis], own, up).astype(np.float32)
        level1 = _upsampled(np.asarray(cv2.convertScaleAbs(filled), np.uint8), have8.shape)
        cv2.copyTo(own8, have8.view(np.uint8), level1)
    else:
        level1 = own8
    out8 = _upsampled(level1, known.shape)
    cv2.copyTo(rgb, k8, out8)  # the scan's own colours where known
    return out8


def _own_colour(colour: NDArray[np.float32], weight: NDArray[np.float32]) -> NDArray[np.float32]:
    """Premultiplied ``colour`` divided by its coverage (0 where there is none)."""
    safe = np.maximum(weight, np.float32(1e-30))[:, :, np.newaxis]
    return np.asarray(colour / safe, dtype=np.float32)


_Level = TypeVar("_Level", NDArray[np.uint8], NDArray[np.float32])


def _upsampled(level: _Level, shape: tuple[int, ...]) -> _Level:
    """``level`` upsampled 2x bilinearly, cut to ``shape`` (the finer level's, maybe odd).

    8-bit levels are interpolated in fixed point. The result is contiguous.
    """
    h, w = shape[:2]
    padded = cv2.copyMakeBorder(
        level,
        0,
        max(0, (h + 1) // 2 - level.shape[0]),
        0,
        max(0, (w + 1) // 2 - level.shape[1]),
        cv2.BORDER_REPLICATE,
    )
    size = (2 * padded.shape[1], 2 * padded.shape[0])
    up = np.asarray(cv2.resize(padded, size, interpolation=cv2.INTER_LINEAR), dtype=level.dtype)
    return up if up.shape[:2] == (h, w) else np.ascontiguousarray(up[:h, :w])


def texture_coordinates(
    points_px: ArrayLike,
    crop_offset: tuple[int, int],
    texture_shape: tuple[int, ...],
) -> FloatArray:
    """Texture coordinates of image points in a texture made by :func:`leaf_texture`.

    Parameters
    ----------
    points_px : array_like, shape (N, 2)
        Image points ``(row, col)``, pixel centres at integers.
    crop_offset : tuple of int
        ``(row0, col0)`` returned by :func:`leaf_texture`.
    texture_shape : tuple of int
        The texture's shape ``(h, w, ...)``.

    Returns
    -------
    ndarray, shape (N, 2)
        ``(u, v)`` in [0, 1]: ``u = (col - col0 + 0.5) / w``, ``v = (row - row0 + 0.5) / h``,
        so a texel's centre maps to its centre and the texture's outer edges to 0 and 1;
        ``v = 0`` is the texture's first row (see the module notes). Points outside the
        texture are clamped to its edge.

    Examples
    --------
    >>> texture_coordinates([[10.0, 20.0], [9.5, 19.5]], (10, 20), (4, 8, 4)).tolist()
    [[0.0625, 0.125], [0.0, 0.0]]
    """
    p = np.asarray(points_px, dtype=np.float64).reshape(-1, 2)
    h, w = int(texture_shape[0]), int(texture_shape[1])
    if h < 1 or w < 1:
        raise ValueError(f"texture_shape: must be positive, got {texture_shape!r}")
    u = (p[:, 1] - crop_offset[1] + 0.5) / w
    v = (p[:, 0] - crop_offset[0] + 0.5) / h
    return np.clip(np.stack([u, v], axis=1), 0.0, 1.0)
