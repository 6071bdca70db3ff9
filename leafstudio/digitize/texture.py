"""The leaf's texture: the scan cropped to the leaf, with alpha and no background halo.

Two things spoil a cut-out leaf texture. The alpha edge: a hard 0/1 mask looks jagged, so
alpha is the mask blurred by a Gaussian of :data:`ALPHA_SIGMA_PX` (an anti-aliased ramp about
one pixel wide, centred on the pixel edges, where the mesh's outline lies). And the colour
under (semi-)transparent texels: bilinear filtering and mipmaps mix neighbouring texels, so
any background colour left there - and the scan's own light fringe in the outermost tissue
pixels - shows as a pale halo. So every texel that is not well inside the tissue (within
``bleed_px`` of its edge, or outside it, holes included) takes the colour of the nearest
interior tissue texel (a nearest-neighbour "bleed" through OpenCV's labelled distance
transform), and the background never reaches the texture at all.

UV convention (:func:`texture_coordinates`): ``u`` runs along columns and ``v`` along rows,
``v = 0`` at the *first row* of the texture array (the top of the scan). That is glTF's
convention (origin at the image's top-left), and OpenGL's as well when the array is
uploaded as it is (row 0 first, e.g. ``ctx.texture((w, h), 4, rgba.tobytes())`` in moderngl),
since OpenGL puts the first row of the data at ``t = 0``. Do not flip the image on upload.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
UInt8Array = NDArray[np.uint8]

#: Gaussian sigma (px) of the alpha edge.
ALPHA_SIGMA_PX = 0.6
#: Outermost tissue pixels (px) whose colour is replaced by the interior's.
DEFAULT_BLEED_PX = 2.0

__all__ = ["ALPHA_SIGMA_PX", "DEFAULT_BLEED_PX", "leaf_texture", "texture_coordinates"]


def _as_rgb8(image: ArrayLike) -> UInt8Array:
    """RGB uint8 from uint8/uint16/bool/float ([0, 1]) images, grey or with alpha."""
    img = np.asarray(image)
    if img.ndim == 2:
        img = np.repeat(img[:, :, None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ValueError(f"rgb: must have shape (H, W), (H, W, 3) or (H, W, 4), got {img.shape}")
    img = img[:, :, :3]
    if img.dtype == np.uint8:
        return img
    if img.dtype == np.bool_:
        return img.astype(np.uint8) * np.uint8(255)
    if img.dtype == np.uint16:
        return np.asarray((img.astype(np.float64) / 257.0).round(), dtype=np.uint8)
    if np.issubdtype(img.dtype, np.floating):
        return np.asarray((np.clip(img, 0.0, 1.0) * 255.0).round(), dtype=np.uint8)
    if np.issubdtype(img.dtype, np.integer):
        return np.asarray(np.clip(img, 0, 255), dtype=np.uint8)
    raise ValueError(f"rgb: unsupported dtype {img.dtype}")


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
    image = _as_rgb8(rgb)
    tissue = np.asarray(mask).astype(bool)
    if tissue.shape != image.shape[:2]:
        raise ValueError(f"mask: shape {tissue.shape} differs from the image's {image.shape[:2]}")
    if int(pad_px) < 0 or not (float(bleed_px) >= 0.0 and math.isfinite(bleed_px)):
        raise ValueError("pad_px and bleed_px must be >= 0")
    rows = np.nonzero(tissue.any(axis=1))[0]
    cols = np.nonzero(tissue.any(axis=0))[0]
    if rows.size == 0:
        raise ValueError("mask: holds no tissue")
    pad = int(pad_px)
    row0, col0 = int(rows[0]) - pad, int(cols[0]) - pad
    h, w = int(rows[-1]) - row0 + 1 + pad, int(cols[-1]) - col0 + 1 + pad

    # The crop, zero-padded where it runs past the image.
    src_r0, src_c0 = max(row0, 0), max(col0, 0)
    src_r1, src_c1 = min(row0 + h, image.shape[0]), min(col0 + w, image.shape[1])
    dst = (slice(src_r0 - row0, src_r1 - row0), slice(src_c0 - col0, src_c1 - col0))
    crop_mask = np.zeros((h, w), np.uint8)
    crop_mask[dst] = tissue[src_r0:src_r1, src_c0:src_c1]
    # RGBA texels, viewed as one uint32 each so the colour gathers below are single loads.
    rgba = np.zeros((h, w, 4), np.uint8)
    rgba[(*dst, slice(0, 3))] = image[src_r0:src_r1, src_c0:src_c1]
    packed = rgba.view(np.uint32)[:, :, 0]

    # Interior tissue: farther than bleed_px from the background (distance to the nearest
    # background pixel centre; the outermost tissue ring is at distance 1).
    inside = cv2.distanceTransform(crop_mask, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    interior = inside > float(bleed_px)
    if not interior.any():  # a sliver thinner than the fringe: trust all of it
        interior = crop_mask > 0
    # Nearest interior texel of every texel: a labelled distance transform whose sources
    # (zero pixels) are the interior texels, each with its own label; an interior texel is
    # its own nearest source, so it keeps its colour.
    sources = np.where(interior, np.uint8(0), np.uint8(255))
    _, labels = cv2.distanceTransformWithLabels(
        sources, cv2.DIST_L2, cv2.DIST_MASK_5, labelType=cv2.DIST_LABEL_PIXEL
    )
    lut = np.zeros(int(labels.max()) + 1, np.uint32)
    lut[labels[interior]] = packed[interior]
    rgba = np.ascontiguousarray(lut[labels]).view(np.uint8).reshape(h, w, 4)

    soft = cv2.GaussianBlur(
        crop_mask.astype(np.float32), (0, 0), ALPHA_SIGMA_PX, borderType=cv2.BORDER_CONSTANT
    )
    alpha = np.clip(np.rint(soft * 255.0), 0, 255).astype(np.uint8)
    # The Gaussian's far tail (a few 1/255 steps) is noise: the ramp is the first ring of
    # texels on either side of the edge.
    alpha[alpha <= 2] = 0
    alpha[alpha >= 253] = 255
    rgba[:, :, 3] = alpha
    return rgba, (row0, col0)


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
