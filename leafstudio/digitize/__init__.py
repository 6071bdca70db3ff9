"""Digitize: a leaf scan becomes a leaf model (OpenCV).

The stages, each usable on its own (lazy: each imports its module on first use):

read
    :func:`read_scan` -> :class:`Scan` (pixels, DPI tag, identity); :class:`ScanError`
segment
    :func:`segment_leaves` -> :class:`LeafRegion` per leaf; :class:`NoLeafFoundError`
scale
    :func:`find_scale` -> :class:`ScaleEstimate` (graph paper, the DPI tag, or unknown)
petiole and blade
    :func:`split_petiole` -> :class:`PetioleSplit`
texture
    :func:`texture_parts` -> :class:`TextureParts` (RGBA crop), :func:`texture_coordinates`
doubt
    :func:`region_warnings` (why a found leaf may be wrong)
all together
    :func:`build_leaf`, :func:`build_leaves`; overlays :func:`draw_overlay`,
    :func:`contact_sheet`
"""

import lazy_loader as _lazy

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
