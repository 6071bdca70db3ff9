"""What the segmentation hands back: leaf regions, and picking one of them.

:class:`LeafRegion` holds one leaf's masks cropped to its bounding box;
:func:`pick_region` chooses the region under (or nearest to) a point;
:class:`NoLeafFoundError` says there was none to choose.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from leafstudio.digitize.imaging import fill_holes

__all__ = [
    "LeafRegion",
    "NoLeafFoundError",
    "pick_region",
]


class NoLeafFoundError(ValueError):
    """No leaf-like region was found in the image."""


@dataclass(frozen=True, eq=False, repr=False)
class LeafRegion:
    """One leaf (or several that touch) as found in a scan.

    The masks are stored cropped to :attr:`bbox`; :attr:`mask` and :attr:`filled_mask`
    expand them to the full image on each access (so a scan with many leaves does not hold
    many full-size masks). Use :attr:`crop_mask` with :attr:`slices` for work near the leaf.

    Attributes
    ----------
    crop_mask : ndarray of bool
        Leaf tissue inside :attr:`bbox`; holes in the blade are False.
    crop_filled : ndarray of bool
        :attr:`crop_mask` with every enclosed hole filled (the outline's interior).
    bbox : tuple of int
        ``(min_row, min_col, max_row, max_col)``, max exclusive (scikit-image's convention).
    image_shape : tuple of int
        ``(H, W)`` of the image the region was found in.
    area_px : int
        Tissue pixels (holes excluded).
    label : int
        1 for the largest region of an image, 2 for the next, ...
    crop_rim : ndarray of bool, optional
        The colour bleed round the outline (:mod:`~leafstudio.digitize.segment.rim`) inside
        :attr:`bbox`: pixels the leaf rule takes that unmix as mostly bed. They are not
        tissue, but the leaf's shape (petiole, junction, axis) is read with them
        (:attr:`crop_structure`), as the leaf rule found it. None: no rim.
    """

    crop_mask: NDArray[np.bool_]
    crop_filled: NDArray[np.bool_]
    bbox: tuple[int, int, int, int]
    image_shape: tuple[int, int]
    area_px: int
    label: int
    crop_rim: NDArray[np.bool_] | None = None
    _cache: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def mask(self) -> NDArray[np.bool_]:
        """Full-size ``(H, W)`` tissue mask (holes False); a new array on each access."""
        return self._expand(self.crop_mask)

    @property
    def filled_mask(self) -> NDArray[np.bool_]:
        """Full-size ``(H, W)`` mask with the blade's holes filled; a new array each access."""
        return self._expand(self.crop_filled)

    @property
    def filled_area_px(self) -> int:
        """Pixels inside the outline, holes included."""
        return int(np.count_nonzero(self.crop_filled))

    @property
    def slices(self) -> tuple[slice, slice]:
        """``(rows, cols)`` slices of :attr:`bbox`, for ``image[region.slices]``."""
        r0, c0, r1, c1 = self.bbox
        return slice(r0, r1), slice(c0, c1)

    @property
    def centroid(self) -> tuple[float, float]:
        """``(row, col)`` centre of the tissue pixels."""
        if "centroid" not in self._cache:
            rows, cols = np.nonzero(self.crop_mask)
            self._cache["centroid"] = (
                float(rows.mean() + self.bbox[0]),
                float(cols.mean() + self.bbox[1]),
            )
        centroid: tuple[float, float] = self._cache["centroid"]
        return centroid

    @property
    def is_one_piece(self) -> bool:
        """Whether :attr:`crop_mask` is one 8-connected component (labelled once, then kept)."""
        if "one_piece" not in self._cache:
            count = cv2.connectedComponents(self.crop_mask.view(np.uint8), connectivity=8)[0]
            self._cache["one_piece"] = count == 2
        one: bool = self._cache["one_piece"]
        return one

    @property
    def crop_structure(self) -> NDArray[np.bool_]:
        """The leaf rule's pixels in :attr:`bbox`: the tissue and its rim (the leaf's shape)."""
        if self.crop_rim is None:
            return self.crop_mask
        if "structure" not in self._cache:
            self._cache["structure"] = self.crop_mask | self.crop_rim
        structure: NDArray[np.bool_] = self._cache["structure"]
        return structure

    @property
    def crop_structure_filled(self) -> NDArray[np.bool_]:
        """:attr:`crop_structure` with every enclosed hole filled."""
        if self.crop_rim is None:
            return self.crop_filled
        if "structure_filled" not in self._cache:
            self._cache["structure_filled"] = fill_holes(self.crop_structure)
        filled: NDArray[np.bool_] = self._cache["structure_filled"]
        return filled

    @property
    def structure_is_one_piece(self) -> bool:
        """Whether :attr:`crop_structure` is one 8-connected component."""
        if self.crop_rim is None:
            return self.is_one_piece
        if "structure_one_piece" not in self._cache:
            count = cv2.connectedComponents(self.crop_structure.view(np.uint8), connectivity=8)[0]
            self._cache["structure_one_piece"] = count == 2
        one: bool = self._cache["structure_one_piece"]
        return one

    def distance_to(self, row: float, col: float) -> float:
        """Distance in pixels from ``(row, col)`` to the nearest tissue pixel (0 on it)."""
        r0, c0, r1, c1 = self.bbox
        ri, ci = round(row), round(col)
        if r0 <= ri < r1 and c0 <= ci < c1 and self.crop_mask[ri - r0, ci - c0]:
            return 0.0
        if "outline" not in self._cache:
            contours, _ = cv2.findContours(
                self.crop_mask.astype(np.uint8), cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE
            )
            points = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(np.float64)
            self._cache["outline"] = points + np.array([c0, r0], dtype=np.float64)
        outline: NDArray[np.float64] = self._cache["outline"]
        return float(np.hypot(outline[:, 1] - row, outline[:, 0] - col).min())

    def _expand(self, crop: NDArray[np.bool_]) -> NDArray[np.bool_]:
        full = np.zeros(self.image_shape, dtype=bool)
        full[self.slices] = crop
        return full

    def __repr__(self) -> str:
        return (
            f"LeafRegion(label={self.label}, bbox={self.bbox}, area_px={self.area_px}, "
            f"image_shape={self.image_shape})"
        )


def pick_region(regions: list[LeafRegion], pick: tuple[float, float] | None) -> LeafRegion:
    """The region under (or nearest to) ``pick = (row, col)``; the first (largest) if None."""
    if pick is None:
        return regions[0]
    row, col = float(pick[0]), float(pick[1])
    best, best_distance = regions[0], np.inf
    for region in regions:
        distance = region.distance_to(row, col)
        if distance < best_distance:
            best, best_distance = region, distance
        if distance == 0.0:
            break
    return best
