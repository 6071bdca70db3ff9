# The lazy top level's names (read by lazy_loader.attach_stub at import, and by type checkers).
from .digitize.build import build_leaf, build_leaves
from .io.gltf import export_gltf
from .io.gltf_plant import export_plant_gltf
from .io.leaf_json import load_leaf, save_leaf
from .io.plant_json import load_plant, save_plant
from .model import LeafModel
from .motion.deform_params import DeformParams
from .motion.living import motion_pose
from .motion.params import MotionParams
from .motion.pose import leaf_pose
from .motion.wind import WindParams
from .noise.channel import NoiseChannel
from .render.offscreen import render_clip, render_still

__version__: str

__all__ = [
    "DeformParams",
    "LeafModel",
    "MotionParams",
    "NoiseChannel",
    "WindParams",
    "build_leaf",
    "build_leaves",
    "export_gltf",
    "export_plant_gltf",
    "leaf_pose",
    "load_leaf",
    "load_plant",
    "motion_pose",
    "render_clip",
    "render_still",
    "save_leaf",
    "save_plant",
]
