"""Leaf model files: JSON save/load (format version 2; version 1 still loads) and glTF export.

Imports no Qt, GL or OpenCV (checked by import-linter).
"""

from leafstudio.io.gltf import export_gltf
from leafstudio.io.leaf_json import FORMAT, VERSION, LeafModelError, load_leaf, save_leaf

__all__ = ["FORMAT", "VERSION", "LeafModelError", "export_gltf", "load_leaf", "save_leaf"]
