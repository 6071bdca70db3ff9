"""The 3D view: the leaf moving in the wind, in a QOpenGLWidget drawn with moderngl.

Qt's widget framebuffer is not FBO 0: each frame wraps it with
``ctx.detect_framebuffer(self.defaultFramebufferObject())`` (ARCHITECTURE.md, habit 5). The
view follows the shared :class:`~leafstudio.gui.clock.AnimationClock` and redraws from the
document. In split mode it shows the same wind with and without helix coupling (a = 0) side
by side, the paper's Fig. 2.
"""

from __future__ import annotations

from concurrent.futures import Future

import moderngl
import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QWidget

from leafstudio._pools import LazyPool
from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import LeafDocument
from leafstudio.model import LeafModel
from leafstudio.motion import leaf_pose
from leafstudio.render import LeafRenderer
from leafstudio.render.camera import OrbitCamera
from leafstudio.render.renderer import capped_texture

#: Longest side of the blade texture the view uploads (``RenderSettings.max_texture_px``).
VIEW_TEXTURE_PX = 2048
#: Background colour of the view (a pale sky).
BACKGROUND_RGB = (0.86, 0.90, 0.95)


def _view_texture(rgba: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return capped_texture(rgba, VIEW_TEXTURE_PX)


#: One thread that prepares textures of arriving leaves.
_texture_pool = LazyPool(1, "leafstudio-texture")


class LeafView3D(QOpenGLWidget):
    """Animated 3D view of the document's leaf; mouse: left orbit, right/middle pan, wheel zoom.

    Parameters
    ----------
    document : LeafDocument
        The leaf and its motion parameters.
    clock : AnimationClock
        The animation time.
    parent : QWidget, optional
        Qt parent.

    Signals
    -------
    frame_drawn(float)
        After each frame, with the animation time it showed.
    """

    frame_drawn = Signal(float)

    def __init__(
        self, document: LeafDocument, clock: AnimationClock, parent: QWidget | None = None
    ) -> None:
        super().__init__(parent)
        self.setObjectName("view3d")
        self.setMinimumSize(200, 150)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self._document = document
        self._clock = clock
        self._split = False
        self.ctx: moderngl.Context | None = None
        self.renderer: LeafRenderer | None = None
        self.renderer_name = "none"
        self.camera = OrbitCamera()
        self._model_dirty = True
        self._pending: tuple[LeafModel, Future[NDArray[np.uint8]]] | None = None
        self._frames_before_swap = 0
        self._last_mouse: QPointF | None = None
        self.gl_errors: list[str] = []
        self.frames_drawn = 0
        document.model_changed.connect(self._on_model_changed)
        document.params_changed.connect(self._on_params_changed)
        clock.ticked.connect(self._on_tick)

    # -- public ------------------------------------------------------------------------------
    @property
    def split(self) -> bool:
        """True when showing with (left) and without (right) helix coupling."""
        return self._split

    def set_split(self, split: bool) -> None:
        """Show the paper's Fig. 2 comparison (a as set | a = 0) or a single view."""
        self._split = bool(split)
        self._frame()
        self.update()

    def reset_camera(self) -> None:
        """Frame the leaf again."""
        self._frame()
        self.update()

    def _aspect(self) -> float:
        width = max(1, self.width() // (2 if self._split else 1))
        return width / max(1, self.height())

    def _frame(self) -> None:
        model = self._document.model
        if model is not None:
            self.camera.frame_model(model, aspect=self._aspect())
        else:
            self.camera.reset()

    # -- document / clock --------------------------------------------------------------------
    def _on_model_changed(self) -> None:
        model = self._document.model
        if model is None or self.renderer is None:
            self._model_dirty = True
            self.reset_camera()
            return
        # Reduce the new leaf's texture on a thread (PIL releases the GIL) and keep drawing
        # the previous leaf meanwhile: a big scan's leaf then arrives without a stalled frame.
        self._pending = (model, _texture_pool().submit(_view_texture, model.texture_rgba))
        # ... and for one frame at least: the panels redraw for the new leaf now, so its
        # upload goes in the frame after, not in the same stall.
        self._frames_before_swap = 1
        self.update()

    def _swap_in_pending(self) -> None:
        """Upload the arriving leaf once its texture is ready (at once if nothing is drawn)."""
        if self._pending is None or self.renderer is None:
            return
        model, texture = self._pending
        nothing_drawn = self.renderer.model is None
        if not nothing_drawn and (self._frames_before_swap > 0 or not texture.done()):
            self._frames_before_swap -= 1
            self.update()  # look again next frame
            return
        self._pending = None
        if model is self._document.model:
            self.renderer.set_model(model, texture_rgba=texture.result())
            self._model_dirty = False
            self._frame()

    def settle(self) -> None:
        """Finish switching to the document's leaf now (tests, screenshots)."""
        if self._pending is not None:
            self._pending[1].result()
        self.update()

    def _on_params_changed(self, _field: str) -> None:
        self.update()

    def _on_tick(self, _time_s: float) -> None:
        self.update()

    # -- GL ----------------------------------------------------------------------------------
    def initializeGL(self) -> None:
        """Attach moderngl to Qt's context and create the renderer."""
        self.ctx = moderngl.create_context(require=330)
        self.renderer = LeafRenderer(self.ctx)
        # A view a few hundred pixels tall needs no 3000-pixel texture, and its mipmaps
        # would cost software GL a visible stall when a big scan's leaf arrives.
        self.renderer.settings.max_texture_px = VIEW_TEXTURE_PX
        self.renderer_name = "leafstudio.render"
        self._model_dirty = True
        self._frame()
        self.context().aboutToBeDestroyed.connect(self._release_gl)

    def paintGL(self) -> None:
        """Draw one frame into Qt's framebuffer (one or two viewports)."""
        if self.ctx is None or self.renderer is None:
            return
        self._swap_in_pending()
        if self._model_dirty:
            self.renderer.set_model(self._document.model)
            self._model_dirty = False
        fbo = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        fbo.use()
        width = round(self.width() * self.devicePixelRatioF())
        height = round(self.height() * self.devicePixelRatioF())
        fbo.viewport = (0, 0, width, height)
        fbo.clear(*BACKGROUND_RGB, 1.0, depth=1.0)
        time_s = self._clock.time_s
        params = self._document.params
        if self._document.model is not None:
            if self._split:
                half = width // 2
                views = [
                    ((0, 0, half, height), params),
                    ((half, 0, width - half, height), params.with_changes(helix_coupling=0.0)),
                ]
            else:
                views = [((0, 0, width, height), params)]
            for index, (viewport, view_params) in enumerate(views):
                fbo.viewport = viewport
                pose = np.asarray(leaf_pose(view_params, time_s).transform, dtype=np.float64)
                # The renderer's clear covers the whole framebuffer: only the first view clears.
                self.renderer.render(fbo, pose, self.camera, clear=index == 0)
            fbo.viewport = (0, 0, width, height)
        self.gl_errors.append(self.ctx.error)
        del self.gl_errors[:-10]
        self.frames_drawn += 1
        self.frame_drawn.emit(time_s)

    def _release_gl(self) -> None:
        self.makeCurrent()
        if self.renderer is not None:
            self.renderer.release()
            self.renderer = None
        self.doneCurrent()

    # -- mouse -------------------------------------------------------------------------------
    def mousePressEvent(self, event: QMouseEvent) -> None:
        """Start an orbit (left button) or a pan (other buttons)."""
        self._last_mouse = event.position()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        """End the drag."""
        self._last_mouse = None

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        """Orbit or pan by the drag since the last event."""
        if self._last_mouse is None:
            return
        delta = event.position() - self._last_mouse
        self._last_mouse = event.position()
        scale = 1.0 / max(1, self.height())
        if event.buttons() & Qt.MouseButton.LeftButton:
            self.camera.orbit(-delta.x() * 180.0 * scale, delta.y() * 180.0 * scale)
        else:
            self.camera.pan(-delta.x() * scale, delta.y() * scale)
        self.update()

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:
        """Frame the leaf again."""
        self.reset_camera()

    def wheelEvent(self, event: QWheelEvent) -> None:
        """Zoom in or out."""
        steps = event.angleDelta().y() / 120.0
        self.camera.zoom(1.1**steps)
        self.update()
