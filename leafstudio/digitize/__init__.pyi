# The digitizer's lazy names (read by lazy_loader.attach_stub at import, and by type checkers).
from .build import build_leaf, build_leaves
from .doubt import region_warnings
from .overlay import contact_sheet, draw_overlay
from .petiole import PetioleSplit, split_petiole
from .read import Scan, ScanError, read_scan
from .scale import ScaleEstimate, find_scale
from .segment import LeafRegion, NoLeafFoundError, segment_leaves
from .texture import TextureParts, texture_coordinates, texture_parts

__all__ = [
    "LeafRegion",
    "NoLeafFoundError",
    "PetioleSplit",
    "ScaleEstimate",
    "Scan",
    "ScanError",
    "TextureParts",
    "build_leaf",
    "build_leaves",
    "contact_sheet",
    "draw_overlay",
    "find_scale",
    "read_scan",
    "region_warnings",
    "segment_leaves",
    "split_petiole",
    "texture_coordinates",
    "texture_parts",
]
