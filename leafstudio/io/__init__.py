"""Leaf model files (JSON save/load, format version 4; 1-3 still load), glTF export, plant files.

Imports no Qt, GL or OpenCV (checked by import-linter).
"""

from leafstudio.io.gltf import export_gltf
from leafstudio.io.gltf_plant import export_plant_gltf
from leafstudio.io.leaf_json import FORMAT, VERSION, LeafModelError, load_leaf, save_leaf
from leafstudio.io.plant_json import load_plant, load_plant_leaves, save_plant

__all__ = [
    "FORMAT",
    "VERSION",
    "LeafModelError",
    "export_gltf",
    "export_plant_gltf",
    "load_leaf",
    "load_plant",
    "load_plant_leaves",
    "save_leaf",
    "save_plant",
]
