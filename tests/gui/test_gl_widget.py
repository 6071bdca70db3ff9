"""Qt + moderngl work together in a real window on Xvfb (Mesa llvmpipe).

The pattern under test is the one LeafStudio's 3D view uses: moderngl attaches to the
context Qt made current in ``initializeGL``, and ``paintGL`` wraps Qt's widget
framebuffer each frame with ``detect_framebuffer(self.defaultFramebufferObject())``
(Qt's framebuffer is not FBO 0; drawing to 0 draws nowhere).
"""

from __future__ import annotations

import moderngl
import numpy as np
import numpy.typing as npt
from PySide6.QtGui import QImage, QSurfaceFormat
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from pytestqt.qtbot import QtBot

WIDTH, HEIGHT = 320, 240
CLEAR_RGB = (0.2, 0.6, 0.3)
TRIANGLE_RGB = (1.0, 0.8, 0.2)
# Apex up, base down, in normalised device coordinates: covers 0.5 of the 4.0 NDC area.
TRIANGLE_NDC = np.array([[-0.5, -0.5], [0.5, -0.5], [0.0, 0.5]], dtype="f4")
TRIANGLE_FRACTION = 0.5 / 4.0

VERTEX_SHADER = """
#version 330
in vec2 in_pos;
void main() {
    gl_Position = vec4(in_pos, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330
uniform vec3 color;
out vec4 frag_color;
void main() {
    frag_color = vec4(color, 1.0);
}
"""


class TriangleWidget(QOpenGLWidget):
    """Clears to ``CLEAR_RGB`` and draws one ``TRIANGLE_RGB`` triangle with moderngl."""

    def __init__(self) -> None:
        super().__init__()
        self.ctx: moderngl.Context | None = None
        self.paint_count = 0
        self.gl_errors: list[str] = []

    def initializeGL(self) -> None:
        self.ctx = moderngl.create_context(require=330)
        self.program = self.ctx.program(
            vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER
        )
        self.program["color"].value = TRIANGLE_RGB
        self.vbo = self.ctx.buffer(TRIANGLE_NDC.tobytes())
        self.vao = self.ctx.vertex_array(self.program, [(self.vbo, "2f", "in_pos")])
        # Release GL objects while their context still exists and is current.
        self.context().aboutToBeDestroyed.connect(self._release_gl)

    def paintGL(self) -> None:
        assert self.ctx is not None
        fbo = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        fbo.use()
        self.ctx.clear(*CLEAR_RGB, 1.0)
        self.vao.render(moderngl.TRIANGLES)
        self.gl_errors.append(self.ctx.error)
        self.paint_count += 1

    def _release_gl(self) -> None:
        self.makeCurrent()
        for obj in (self.vao, self.vbo, self.program):
            obj.release()
        self.doneCurrent()


def _to_rgb_array(image: QImage) -> npt.NDArray[np.uint8]:
    """Rows top to bottom, as Qt's image has them (a copy: the QImage's memory is freed)."""
    image = image.convertToFormat(QImage.Format.Format_RGBA8888)
    rows = np.frombuffer(image.constBits(), dtype=np.uint8, count=image.sizeInBytes())
    rows = rows.reshape(image.height(), image.bytesPerLine())
    rgba = rows[:, : image.width() * 4].reshape(image.height(), image.width(), 4)
    return rgba[..., :3].copy()


def _matches(
    rgb: npt.NDArray[np.uint8], color: tuple[float, float, float]
) -> npt.NDArray[np.bool_]:
    target = np.round(np.array(color) * 255)
    return np.all(np.abs(rgb.astype(float) - target) <= 2.0, axis=-1)


def test_moderngl_draws_into_a_qopenglwidget(qtbot: QtBot) -> None:
    widget = TriangleWidget()
    qtbot.addWidget(widget)
    widget.resize(WIDTH, HEIGHT)
    widget.show()
    qtbot.waitExposed(widget)
    qtbot.waitUntil(lambda: widget.paint_count > 0, timeout=10_000)

    # The context Qt made is the one conftest.py asked for, and moderngl sees it.
    fmt = widget.context().format()
    assert (fmt.majorVersion(), fmt.minorVersion()) >= (3, 3)
    assert fmt.profile() == QSurfaceFormat.OpenGLContextProfile.CoreProfile
    assert widget.ctx is not None and widget.ctx.version_code >= 330

    rgb = _to_rgb_array(widget.grabFramebuffer())  # repaints through paintGL
    assert set(widget.gl_errors) == {"GL_NO_ERROR"}
    assert rgb.shape[:2] == (
        round(HEIGHT * widget.devicePixelRatioF()),
        round(WIDTH * widget.devicePixelRatioF()),
    )

    is_clear = _matches(rgb, CLEAR_RGB)
    is_triangle = _matches(rgb, TRIANGLE_RGB)
    total = rgb.shape[0] * rgb.shape[1]
    # Nothing else was drawn: every pixel is one of the two colours (no MSAA here).
    assert (is_clear | is_triangle).sum() == total
    assert is_clear.mean() > 0.8
    assert abs(is_triangle.mean() - TRIANGLE_FRACTION) <= 0.1 * TRIANGLE_FRACTION

    # Not upside down: the base (widest row) is in the lower half, the apex at the top.
    row_widths = is_triangle.sum(axis=1)
    covered_rows = np.flatnonzero(row_widths)
    assert int(np.argmax(row_widths)) > rgb.shape[0] // 2
    assert row_widths[covered_rows[0]] < 0.1 * row_widths.max()
