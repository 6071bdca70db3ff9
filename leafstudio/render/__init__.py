"""Rendering the leaf with OpenGL (moderngl): on screen, as stills and as clips.

* :mod:`~leafstudio.render.renderer`: :class:`LeafRenderer`, the textured, double-sided
  blade with its bending petiole, sun and sky light, a ground plane and the leaf's soft
  shadow, into any framebuffer (Qt's included).
* :mod:`~leafstudio.render.camera`: :class:`OrbitCamera`, pure numpy, shared with the GUI.
* the geometry as drawn (blade skirt, capped and tapered petiole tube) is pure numpy in
  :mod:`leafstudio.geometry.drawn`, shared with the glTF export.
* :mod:`~leafstudio.render.plant_renderer`: :class:`PlantRenderer`, a whole plant's leaves
  (:class:`PlantLeaves`) drawn with one instanced call per leaf model, the same shading,
  ground and shadow (rigid poses); the coarse meshes and per-leaf matrices are pure numpy in
  :mod:`~leafstudio.render.plant_instances`.
* :mod:`~leafstudio.render.offscreen`: stills (PNG) and clips (MP4, GIF) through a headless
  EGL context: :func:`render_still`, :func:`render_clip`.
* :mod:`~leafstudio.render.plant_offscreen`: the same for a whole plant in its coherent wind:
  :func:`render_plant_still`, :func:`render_plant_clip`.

This layer imports the model, motion, geometry and numpy, never Qt or OpenCV
(the import-linter contracts in pyproject.toml). The GLSL lives in ``shaders/`` and is
loaded by name
(:func:`~leafstudio.render.shaders.shader_source`).
"""

from leafstudio.render.camera import OrbitCamera, bounding_sphere, motion_envelope_cm
from leafstudio.render.offscreen import OffscreenRenderer, render_clip, render_still
from leafstudio.render.plant_offscreen import render_plant_clip, render_plant_still
from leafstudio.render.plant_renderer import PlantLeaves, PlantRenderer, plant_camera
from leafstudio.render.renderer import LeafRenderer, RenderSettings, Scene

__all__ = [
    "LeafRenderer",
    "OffscreenRenderer",
    "OrbitCamera",
    "PlantLeaves",
    "PlantRenderer",
    "RenderSettings",
    "Scene",
    "bounding_sphere",
    "motion_envelope_cm",
    "plant_camera",
    "render_clip",
    "render_plant_clip",
    "render_plant_still",
    "render_still",
]
