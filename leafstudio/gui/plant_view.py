"""The plant mode's 3D view: every leaf of the plant in its coherent wind, live (issue 17).

A ``QOpenGLWidget`` drawn with :class:`~leafstudio.render.plant_renderer.PlantRenderer` on
Qt's own context (``moderngl.create_context()`` while Qt's is current, as
:class:`~leafstudio.gui.view3d.LeafView3D` does; never a standalone context), its mouse
handling and GL release those of :class:`~leafstudio.gui.view3d.OrbitView`. Each frame
poses every leaf with :func:`~leafstudio.motion.coherent.plant_poses` at the clock's time and
draws them with one instanced call per leaf model. The leaves are uploaded again only when
they (or the stem, or the models) changed: a wind edit changes the poses only. Mouse: left
drag orbits, right or middle drag pans, the wheel zooms, a double click frames the plant.
"""

from __future__ import annotations

import time
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import QWidget

from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.plant_document import PlantDocument
from leafstudio.gui.view3d import OrbitView
from leafstudio.motion.coherent import plant_poses
from leafstudio.render.plant_renderer import PlantLeaves, PlantRenderer, plant_camera

__all__ = ["PlantView"]


class PlantView(OrbitView):
    """Animated 3D view of the document's plant.

    Parameters
    ----------
    document : PlantDocument
        The plant.
    clock : AnimationClock
        The animation time.
    parent : QWidget, optional
        Qt parent.

    Signals
    -------
    frame_drawn(float)
        After each frame, with the animation time it showed.

    Attributes
    ----------
    frames_drawn : int
        Frames drawn so far.
    pose_s, draw_s : float
        Seconds the last frame spent posing the leaves and drawing them (CPU side).
    drawn_counts : tuple of int
        The leaves drawn of each model.
    gl_errors : list of str
        ``ctx.error`` after each of the last ten frames.
    """

    frame_drawn = Signal(float)

    def __init__(
        self, document: PlantDocument, clock: AnimationClock, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setObjectName("plant_view")
        self.setMinimumSize(200, 150)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self._document = document
        self._clock = clock
        self.ctx: moderngl.Context | None = None
        self.renderer: PlantRenderer | None = None
        self._framed = False
        self._drawn_key: tuple[Any, ...] | None = None
        self._groups: list[NDArray[np.intp]] = []
        self._arrays: tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64]] = (
            np.zeros((0, 3)),
            np.zeros(0, dtype=np.int64),
            np.zeros((0, 3, 3)),
        )
        self.frames_drawn = 0
        self.pose_s = 0.0
        self.draw_s = 0.0
        self.drawn_counts: tuple[int, ...] = ()
        self.gl_errors: list[str] = []
        document.plant_changed.connect(self._on_plant_changed)
        document.opened.connect(self._on_opened)
        clock.ticked.connect(self._on_tick)

    # -- document / clock ---------------------------------------------------------------------
    def _on_plant_changed(self, _path: str) -> None:
        self.update()

    def _on_opened(self) -> None:
        self._framed = False  # a new plant: framed again once uploaded
        self.update()

    def _on_tick(self, _time_s: float) -> None:
        self.update()

    def reset_camera(self) -> None:
        """Frame the whole plant again."""
        scene = self.renderer.scene if self.renderer is not None else None
        if scene is not None:
            self.camera = plant_camera(scene, self.width() / max(1, self.height()))
        self.update()

    def _key(self) -> tuple[Any, ...] | None:
        """What the uploaded leaves depend on: the leaves, the stem, the models' identities."""
        plant = self._document.plant
        if plant is None:
            return None
        models = tuple((ref, id(model)) for ref, model in self._document.models.items())
        return (self._document.generation, plant.leaves, plant.stem, models)

    def _upload(self) -> None:
        """Give the renderer the plant's leaves, one entry per distinct leaf model."""
        assert self.renderer is not None
        plant = self._document.plant
        key = self._key()
        if plant is None or key == self._drawn_key:
            return
        models = self._document.models
        attach, seeds, frames = self._document.leaf_arrays()
        scale = np.array([leaf.scale for leaf in plant.leaves], dtype=np.float64)
        by_model: dict[int, list[int]] = {}
        for i, leaf in enumerate(plant.leaves):
            by_model.setdefault(id(models[leaf.model]), []).append(i)
        owner = {id(model): model for model in models.values()}
        entries, groups = [], []
        for model_id, indices in by_model.items():
            index = np.asarray(indices, dtype=np.intp)
            entries.append(PlantLeaves(owner[model_id], attach[index], frames[index], scale[index]))
            groups.append(index)
        self.renderer.set_plant(entries, stem=plant.stem)
        self._groups = groups
        self._arrays = (attach, seeds, frames)
        self._drawn_key = key
        self.drawn_counts = self.renderer.counts
        if not self._framed:
            self._framed = True
            self.reset_camera()

    def _poses(self, time_s: float) -> list[NDArray[np.float64] | None]:
        """Each model's leaves' pose matrices at `time_s` (None: at rest, if unposable)."""
        plant = self._document.plant
        attach, seeds, frames = self._arrays
        if plant is None or not self._groups:
            return [None] * len(self._groups)
        try:
            pose = plant_poses(plant.motion, attach, seeds, [time_s], plant.coherent, frames=frames)
        except ValueError:  # a leaf so far downwind the wind has not reached it yet
            return [None] * len(self._groups)
        transform = pose.transform[0]
        return [transform[index] for index in self._groups]

    # -- GL -----------------------------------------------------------------------------------
    def initializeGL(self) -> None:
        """Attach moderngl to Qt's context and create the renderer."""
        self.ctx = moderngl.create_context(require=330)
        self.renderer = PlantRenderer(self.ctx)
        self._drawn_key = None
        self._framed = False
        self.context().aboutToBeDestroyed.connect(self._release_gl)

    def paintGL(self) -> None:
        """Pose the leaves at the clock's time and draw them into Qt's framebuffer."""
        if self.ctx is None or self.renderer is None:
            return
        fbo = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        fbo.use()
        width = round(self.width() * self.devicePixelRatioF())
        height = round(self.height() * self.devicePixelRatioF())
        fbo.viewport = (0, 0, width, height)
        self._upload()
        time_s = self._clock.time_s
        if self.renderer.scene is None:
            fbo.clear(*self.renderer.settings.background_srgb, 1.0, depth=1.0)
        else:
            start = time.perf_counter()
            poses = self._poses(time_s)
            middle = time.perf_counter()
            self.renderer.render(fbo, self.camera, poses)
            self.pose_s, self.draw_s = middle - start, time.perf_counter() - middle
        self.gl_errors.append(self.ctx.error)
        del self.gl_errors[:-10]
        self.frames_drawn += 1
        self.frame_drawn.emit(time_s)

    def _release_gl(self) -> None:
        super()._release_gl()
        self._drawn_key = None
