"""Leaf model files (JSON save/load, format version 4; 1-3 still load), glTF export, plant files.

Imports no Qt, GL or OpenCV (checked by import-linter). The package is lazy: ``import
leafstudio.io`` imports none of its submodules, and each name below imports the one it comes
from on first use (so a batch that only saves leaf models never loads the glTF exporters and
``pygltflib``). ``from leafstudio.io import save_leaf`` works as for an eager package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

#: The submodule each public name is imported from on first use.
_SOURCES = {
    "FORMAT": "leafstudio.io.leaf_json",
    "VERSION": "leafstudio.io.leaf_json",
    "LeafModelError": "leafstudio.io.leaf_json",
    "export_gltf": "leafstudio.io.gltf",
    "export_plant_gltf": "leafstudio.io.gltf_plant",
    "load_leaf": "leafstudio.io.leaf_json",
    "load_plant": "leafstudio.io.plant_json",
    "load_plant_leaves": "leafstudio.io.plant_json",
    "save_leaf": "leafstudio.io.leaf_json",
    "save_plant": "leafstudio.io.plant_json",
}


def __getattr__(name: str) -> Any:
    """The public name `name`, imported from its submodule (then kept in this module).

    Raises
    ------
    AttributeError
        When `name` is none of :data:`__all__` (nor a submodule already imported).
    """
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(source), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the public ones included before their first use."""
    return sorted(set(globals()) | set(__all__))
