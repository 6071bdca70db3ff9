"""A plant: a stem with leaf instances that refer to digitized leaf models (issue 17).

:class:`Plant` (:mod:`leafstudio.plant.document`) is the document: the stem, the
:class:`LeafInstance` objects on it (each naming a leaf model file relative to the plant file's
folder), the phyllotaxis that generated them if any, and the wind they share.
:mod:`leafstudio.io.plant_json` reads and writes it (``docs/plant.md``).

Pure numpy: no Qt, GL or OpenCV (checked by import-linter).
"""

from leafstudio.plant.document import LeafInstance, Plant

__all__ = ["LeafInstance", "Plant"]
