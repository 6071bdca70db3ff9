"""The 3D view: the leaf moving in the wind, in a QOpenGLWidget drawn with moderngl.

Qt's widget framebuffer is not FBO 0: each frame wraps it with
``ctx.detect_framebuffer(self.defaultFramebufferObject())`` (moderngl's way into a host
toolkit's framebuffer). The
view follows the shared :class:`~leafstudio.gui.clock.AnimationClock`, draws the document's
leaf (by its generation number, never by object identity) and the wind of
:class:`~leafstudio.gui.live_motion.LiveMotion`. In split mode it shows the same wind with and
without helix coupling (a = 0) side by side, the paper's Fig. 2, each half labelled.
"""

from __future__ import annotations

from concurrent.futures import Future
from typing import Protocol

import moderngl
import numpy as np
from numpy.typing import NDArray
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QMouseEvent, QResizeEvent, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QLabel, QWidget

from leafstudio._pools import LazyPool
from leafstudio.gui.clock import AnimationClock
from leafstudio.gui.document import LeafDocument
from leafstudio.gui.live_motion import LiveMotion, blade_ready
from leafstudio.model import LeafModel
from leafstudio.motion import DeformParams, MotionParams, motion_pose, wind_pose
from leafstudio.render import LeafRenderer
from leafstudio.render._deform_gl import packed_fields
from leafstudio.render.camera import OrbitCamera
from leafstudio.render.renderer import capped_texture

__all__ = [
    "BACKGROUND_RGB",
    "VIEW_TEXTURE_PX",
    "LeafView3D",
    "OrbitView",
]

#: Longest side of the blade texture the view uploads (``RenderSettings.max_texture_px``).
VIEW_TEXTURE_PX = 2048
#: Background colour of the view (a pale sky).
BACKGROUND_RGB = (0.86, 0.90, 0.95)


def _view_texture(rgba: NDArray[np.uint8]) -> NDArray[np.uint8]:
    return capped_texture(rgba, VIEW_TEXTURE_PX)


_Packed = tuple[NDArray[np.float32], NDArray[np.float32] | None]


def _view_parts(
    leaf: LeafModel,
    reduced: NDArray[np.uint8] | None,
    blade: DeformParams | None,
) -> tuple[NDArray[np.uint8], _Packed | None]:
    """What an arriving leaf needs before it is drawn, made off the GUI thread.

    Its texture for the view (`reduced` when it is the drawn leaf's) and its blade's mode
    fields (None for a rigid blade).
    """
    texture = _view_texture(leaf.texture_rgba) if reduced is None else reduced
    return texture, None if blade is None else packed_fields(leaf, blade)


#: One thread that prepares textures of arriving leaves.
_texture_pool = LazyPool(1, "leafstudio-texture")

_LABEL_STYLE = (
    "QLabel { background: rgba(255, 255, 255, 200); color: #203020; border-radius: 4px;"
    " padding: 3px 8px; font-weight: bold; }"
)


class _Releasable(Protocol):
    """A renderer: GL objects released together."""

    def release(self) -> None: ...


def _overlay_label(parent: QWidget, name: str) -> QLabel:
    label = QLabel(parent)
    label.setObjectName(name)
    label.setStyleSheet(_LABEL_STYLE)
    label.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)
    label.hide()
    return label


class OrbitView(QOpenGLWidget):
    """A moderngl view on Qt's context with an orbit camera: what the leaf and plant views share.

    Mouse: left drag orbits, right or middle drag pans, the wheel zooms, a double click calls
    :meth:`reset_camera`. When Qt's context goes, :meth:`_release_gl` releases the renderer
    with that context current. Subclasses set :attr:`renderer` (None until ``initializeGL``),
    connect ``_release_gl`` to the context's ``aboutToBeDestroyed`` and define
    :meth:`reset_camera`.

    Parameters
    ----------
    parent : QWidget, optional
        Qt parent.

    Attributes
    ----------
    camera : OrbitCamera
        What the view shows; the mouse moves it.
    renderer : object with ``release()``, or None
        What draws the view (released with Qt's context).
    """

    renderer: _Releasable | None

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.camera = OrbitCamera()
        self._last_mouse: QPointF | None = None

    def reset_camera(self) -> None:
        """Frame the view's subject again (each view says how)."""
        raise NotImplementedError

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
        """Frame the subject again (:meth:`reset_camera`)."""
        self.reset_camera()

    def wheelEvent(self, event: QWheelEvent) -> None:
        """Zoom in or out."""
        steps = event.angleDelta().y() / 120.0
        self.camera.zoom(1.1**steps)
        self.update()


class LeafView3D(OrbitView):
    """Animated 3D view of the document's leaf; mouse: left orbit, right/middle pan, wheel zoom.

    Parameters
    ----------
    document : LeafDocument
        The leaf.
    live : LiveMotion
        The motion parameters to draw.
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
        self,
        document: LeafDocument,
        live: LiveMotion,
        clock: AnimationClock,
        parent: QWidget | None = None,
    ) -> None:
        super().__init__(parent)
        self.setObjectName("view3d")
        self.setMinimumSize(200, 150)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self._document = document
        self._live = live
        self._clock = clock
        self._split = False
        self.ctx: moderngl.Context | None = None
        self.renderer: LeafRenderer | None = None
        self.renderer_name = "none"
        #: The document generation whose leaf the renderer holds (-1: none yet).
        self.drawn_generation = -1
        self._pending: (
            tuple[int, LeafModel, Future[tuple[NDArray[np.uint8], _Packed | None]], object] | None
        ) = None
        #: The texture of the leaf drawn, and its reduction for the view.
        self._reduced: tuple[NDArray[np.uint8], NDArray[np.uint8]] | None = None
        #: The flutter wavelength the drawn leaf's mode fields were made for (None: rigid).
        self._blade_key: float | None = None
        self._frames_before_swap = 0
        self.gl_errors: list[str] = []
        self.frames_drawn = 0
        # The two halves of the helix comparison, and a line while a scan is digitized.
        self.split_labels = (
            _overlay_label(self, "label_split_left"),
            _overlay_label(self, "label_split_right"),
        )
        self.status_label = _overlay_label(self, "label_view_status")
        document.leaf_changed.connect(self._on_leaf_changed)
        live.changed.connect(self._on_params_changed)
        clock.ticked.connect(self._on_tick)

    # -- public ------------------------------------------------------------------------------
    @property
    def split(self) -> bool:
        """True when showing with (left) and without (right) helix coupling."""
        return self._split

    def set_split(self, split: bool) -> None:
        """Show the paper's Fig. 2 comparison (a as set | a = 0) or a single view."""
        self._split = bool(split)
        self._update_split_labels()
        self._frame()
        self.update()

    def set_status(self, text: str) -> None:
        """Show `text` over the view (e.g. "Digitizing oak.jpg… 40 %"); "" hides it."""
        self.status_label.setText(text)
        self.status_label.setVisible(bool(text))
        self._place_labels()

    def _update_split_labels(self) -> None:
        a = self._live.params.helix_coupling
        left, right = self.split_labels
        left.setText(f"a = {a:.2f} (helix coupling)")
        right.setText("a = 0 (no coupling)")
        for label in self.split_labels:
            label.setVisible(self._split)
        self._place_labels()

    def _place_labels(self) -> None:
        margin = 8
        half = self.width() // 2
        for index, label in enumerate(self.split_labels):
            label.adjustSize()
            label.move(index * half + (half - label.width()) // 2, margin)
        self.status_label.adjustSize()
        empty = self.renderer is None or self.renderer.model is None
        bottom = self.height() - self.status_label.height() - margin
        self.status_label.move(
            (self.width() - self.status_label.width()) // 2,
            (self.height() - self.status_label.height()) // 2 if empty else bottom,
        )

    def resizeEvent(self, event: QResizeEvent) -> None:
        """Keep the overlay labels in place."""
        super().resizeEvent(event)
        self._place_labels()

    def reset_camera(self) -> None:
        """Frame the leaf again."""
        self._frame()
        self.update()

    def export_camera(self, size: tuple[int, int]) -> OrbitCamera:
        """The camera an export of `size` (width, height) uses: what the view shows now.

        Its framing is the view's (one half of it in split mode), widened only where the
        export is narrower than the view, so nothing seen in the view is cut off.
        """
        return self.camera.seen_at(self._aspect(), max(1, size[0]) / max(1, size[1]))

    def _aspect(self) -> float:
        width = max(1, self.width() // (2 if self._split else 1))
        return width / max(1, self.height())

    def _frame(self) -> None:
        model = self._document.leaf
        if model is not None:
            self.camera.frame_model(model, aspect=self._aspect())
        else:
            self.camera.reset()

    # -- document / clock --------------------------------------------------------------------
    def _on_leaf_changed(self) -> None:
        leaf = self._document.leaf
        if leaf is None or self.renderer is None:
            self.update()  # paintGL takes the document's leaf up when it can
            return
        # Reduce the new leaf's texture on a thread (PIL releases the GIL) and keep drawing
        # the previous leaf meanwhile: a big scan's leaf then arrives without a stalled frame.
        generation = self._document.generation
        bending = self._blade_of()  # (None: the blade is rigid)
        if self._reduced is not None and self._reduced[0] is leaf.texture_rgba:
            # The texture drawn (a rebuild that moved a landmark): nothing to reduce or
            # upload; only the blade's fields are made (on the thread too).
            future = _texture_pool().submit(_view_parts, leaf, self._reduced[1], bending)
            self._frames_before_swap = 0
        else:
            future = _texture_pool().submit(_view_parts, leaf, None, bending)
            # ... and for one frame at least: the panels redraw for the new leaf now, so its
            # upload goes in the frame after, not in the same stall.
            self._frames_before_swap = 1
        self._pending = (generation, leaf, future, bending)
        self.update()

    def _swap_in_pending(self) -> None:
        """Upload the arriving leaf once its texture is ready (at once if nothing is drawn)."""
        if self.renderer is None:
            return
        if self._pending is None:
            caught_up = self.drawn_generation == self._document.generation
            if not caught_up and self._document.leaf is not None:
                self._on_leaf_changed()  # never left behind: catch up with the document
            if self._pending is None:
                return
        generation, leaf, texture, blade = self._pending
        if generation != self._document.generation:
            self._pending = None  # superseded: the newer leaf is taken up next frame
            self.update()
            return
        nothing_drawn = self.renderer.model is None
        if not nothing_drawn and (self._frames_before_swap > 0 or not texture.done()):
            self._frames_before_swap -= 1
            self.update()  # look again next frame
            return
        self._pending = None
        reduced, packed = texture.result()
        self._reduced = (leaf.texture_rgba, reduced)
        self._set_model(leaf, self._live.params, packed if blade == self._blade_of() else None)
        self.drawn_generation = generation
        self._frame()

    def _blade_of(self) -> DeformParams | None:
        """The blade drawn now: its deformation settings, or None when it is rigid."""
        blade = self._live.params.deform
        return blade if blade.enabled else None

    def _set_model(
        self, leaf: LeafModel, params: MotionParams, packed: _Packed | None = None
    ) -> None:
        """Draw `leaf`, with the mode fields of `params`' blade (none for a rigid one).

        `packed`: the fields made beforehand for that blade (made here when None).
        """
        assert self.renderer is not None and self._reduced is not None
        blade = params.deform if params.deform.enabled else None
        self.renderer.set_model(
            leaf, texture_rgba=self._reduced[1], deform=blade, packed_fields=packed
        )
        self._blade_key = None if blade is None else blade.flutter_wavelength_cm

    def _match_blade(self, params: MotionParams) -> None:
        """Make the drawn leaf's mode fields again when the blade's settings changed them."""
        blade = params.deform
        key = blade.flutter_wavelength_cm if blade.enabled else None
        model = self.renderer.model if self.renderer is not None else None
        if model is not None and self._reduced is not None and key != self._blade_key:
            self._set_model(model, params)  # (the texture is kept: the same array)

    def settle(self) -> None:
        """Finish switching to the document's leaf now (tests, screenshots)."""
        if self._pending is not None:
            self._pending[2].result()
        self.update()

    def _on_params_changed(self, _field: str) -> None:
        if self._split:
            self._update_split_labels()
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
        self.drawn_generation = -1
        self._frame()
        self.context().aboutToBeDestroyed.connect(self._release_gl)

    def paintGL(self) -> None:
        """Draw one frame into Qt's framebuffer (one or two viewports)."""
        if self.ctx is None or self.renderer is None:
            return
        self._swap_in_pending()
        fbo = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        fbo.use()
        width = round(self.width() * self.devicePixelRatioF())
        height = round(self.height() * self.devicePixelRatioF())
        fbo.viewport = (0, 0, width, height)
        fbo.clear(*BACKGROUND_RGB, 1.0, depth=1.0)
        time_s = self._clock.time_s
        params = self._live.params
        if self.renderer.model is not None:
            if self._split:
                half = width // 2
                views = [
                    ((0, 0, half, height), params),
                    ((half, 0, width - half, height), params.with_changes(helix_coupling=0.0)),
                ]
            else:
                views = [((0, 0, width, height), params)]
            self._match_blade(params)
            for index, (viewport, view_params) in enumerate(views):
                fbo.viewport = viewport
                # The pose in the leaf's wind, with the blade's bend, fold and flutter once
                # their noise is ready (drawn on the noise thread; flat until then).
                bends = None
                if view_params.deform.enabled and blade_ready(view_params, time_s, time_s):
                    posed, bends = motion_pose(view_params, time_s)
                else:
                    posed = wind_pose(view_params, view_params.wind, time_s)
                pose = np.asarray(posed.transform, dtype=np.float64)
                # The renderer's clear covers the whole framebuffer: only the first view clears.
                self.renderer.render(fbo, pose, self.camera, clear=index == 0, deform_weights=bends)
            fbo.viewport = (0, 0, width, height)
        self.gl_errors.append(self.ctx.error)
        del self.gl_errors[:-10]
        self.frames_drawn += 1
        self.frame_drawn.emit(time_s)
