"""LeafStudio: a scanned leaf becomes a 3D leaf moving naturally in the wind.

After Lin Yanmei & He Dongjian, "Research on natural movement simulation of leaf based on
noise" (Journal of Northwest A&F University, 2007). See ``docs/`` and ``README.md``.

The top level is lazy (as napari's and scikit-image's are): ``import leafstudio`` costs
almost nothing, and each name below imports its layer on first use.

Digitize a scan
    :func:`build_leaf`, :func:`build_leaves` (stages in :mod:`leafstudio.digitize`)
Leaf model files
    :class:`LeafModel`, :func:`load_leaf`, :func:`save_leaf`, :func:`export_gltf` (glTF 2.0)
Plant files (a stem with leaf instances, issue 17)
    :func:`load_plant`, :func:`save_plant`, :func:`export_plant_gltf` (glTF 2.0)
Wind and motion (paper section 2)
    :class:`MotionParams`, :class:`NoiseChannel`, :func:`leaf_pose`
The living leaf (beyond the paper: the blade bends, the wind gusts)
    :class:`DeformParams`, :class:`WindParams`, :func:`motion_pose`
Pictures
    :func:`render_still`, :func:`render_clip` (headless OpenGL)

Examples
--------
>>> import leafstudio
>>> sorted(leafstudio.__all__)[:3]
['DeformParams', 'LeafModel', 'MotionParams']
"""

import lazy_loader as _lazy

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = _lazy.attach_stub(__name__, __file__)
