"""A minimal moderngl leaf drawer and orbit camera, used when ``leafstudio.render`` is absent.

It follows the renderer API the 3D view expects (``set_model``, ``render(fbo, pose, camera)``,
``release``) so :mod:`leafstudio.gui.view3d` works with either.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from leafstudio.model import LeafModel

FloatArray = NDArray[np.float64]
_SHADERS = Path(__file__).with_name("shaders")
LEAF_GREEN = (0.30, 0.55, 0.18)
_LIGHT = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> FloatArray:
    """OpenGL perspective projection matrix (column vectors)."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    out = np.zeros((4, 4))
    out[0, 0] = f / max(aspect, 1e-6)
    out[1, 1] = f
    out[2, 2] = (far + near) / (near - far)
    out[2, 3] = 2.0 * far * near / (near - far)
    out[3, 2] = -1.0
    return out


def look_at(eye: FloatArray, target: FloatArray, up: FloatArray) -> FloatArray:
    """View matrix looking from `eye` at `target` with `up` roughly up."""
    forward = target - eye
    forward = forward / np.linalg.norm(forward)
    side = np.cross(forward, up)
    side = side / np.linalg.norm(side)
    true_up = np.cross(side, forward)
    out = np.eye(4)
    out[0, :3], out[1, :3], out[2, :3] = side, true_up, -forward
    out[:3, 3] = -out[:3, :3] @ eye
    return out


class PlaceholderCamera:
    """Orbits a target in the leaf's rest frame, Z (the petiole) up on screen."""

    def __init__(self) -> None:
        self.target = np.array([0.0, 0.0, 7.0])
        self.distance_cm = 30.0
        self._home = (self.target.copy(), self.distance_cm)
        self.yaw_rad = 0.35
        self.pitch_rad = 0.25

    def eye(self) -> FloatArray:
        """Camera position."""
        c = math.cos(self.pitch_rad)
        offset = np.array(
            [c * math.sin(self.yaw_rad), c * math.cos(self.yaw_rad), math.sin(self.pitch_rad)]
        )
        result: FloatArray = self.target + self.distance_cm * offset
        return result

    def orbit(self, d_yaw_deg: float, d_pitch_deg: float) -> None:
        """Turn around the target (degrees, as ``leafstudio.render.camera.OrbitCamera``)."""
        self.yaw_rad += math.radians(d_yaw_deg)
        self.pitch_rad = max(-1.5, min(1.5, self.pitch_rad + math.radians(d_pitch_deg)))

    def zoom(self, factor: float) -> None:
        """Move toward (factor > 1) or away from (factor < 1) the target."""
        self.distance_cm = max(1.0, min(500.0, self.distance_cm / factor))

    def pan(self, dx: float, dy: float) -> None:
        """Slide the target right and up by fractions of the visible height."""
        view = look_at(self.eye(), self.target, np.array([0.0, 0.0, 1.0]))
        visible_cm = 2.0 * self.distance_cm * math.tan(math.radians(20.0))
        self.target = self.target - visible_cm * (dx * view[0, :3] + dy * view[1, :3])

    def reset(self) -> None:
        """Back to the framed view."""
        target, distance = self._home
        self.target, self.distance_cm = target.copy(), distance
        self.yaw_rad, self.pitch_rad = 0.35, 0.25

    def frame_model(self, model: LeafModel, **_options: object) -> None:
        """Aim at the leaf and back off until it fits."""
        points = np.vstack([model.mesh.vertices_cm, model.petiole.centreline_cm.reshape(-1, 3)])
        low, high = points.min(axis=0), points.max(axis=0)
        radius = max(1.0, float(np.linalg.norm(high - low)) / 2.0)
        self._home = ((low + high) / 2.0, 2.6 * radius)
        self.reset()

    def view_projection(self, aspect: float) -> FloatArray:
        """Projection x view."""
        view = look_at(self.eye(), self.target, np.array([0.0, 0.0, 1.0]))
        near = max(0.05, self.distance_cm / 100.0)
        result: FloatArray = perspective(40.0, aspect, near, self.distance_cm * 20.0) @ view
        return result


class PlaceholderRenderer:
    """Draws the leaf's blade mesh (textured, two-sided Lambert) with moderngl."""

    def __init__(self, ctx: moderngl.Context) -> None:
        self.ctx = ctx
        self.program = ctx.program(
            vertex_shader=(_SHADERS / "placeholder.vert").read_text(),
            fragment_shader=(_SHADERS / "placeholder.frag").read_text(),
        )
        self._vao: moderngl.VertexArray | None = None
        self._buffers: list[moderngl.Buffer] = []
        self._texture: moderngl.Texture | None = None

    def set_model(self, model: LeafModel | None) -> None:
        """Upload the leaf's mesh and texture (None: draw nothing)."""
        self._release_model()
        if model is None:
            return
        vertices = np.hstack([model.mesh.vertices_cm, model.mesh.uv]).astype("f4")
        vbo = self.ctx.buffer(vertices.tobytes())
        ibo = self.ctx.buffer(model.mesh.triangles.astype("i4").tobytes())
        self._buffers = [vbo, ibo]
        self._vao = self.ctx.vertex_array(
            self.program, [(vbo, "3f 2f", "in_position", "in_uv")], index_buffer=ibo
        )
        # v = 0 is the array's first row: upload unflipped (see LaminaMesh.uv).
        rgba = np.ascontiguousarray(model.texture_rgba)
        self._texture = self.ctx.texture((rgba.shape[1], rgba.shape[0]), 4, rgba.tobytes())
        self._texture.build_mipmaps()

    def render(
        self, fbo: moderngl.Framebuffer, pose: FloatArray, camera: Any, *, clear: bool = True
    ) -> None:
        """Draw the leaf at `pose` (leaf-local to rest frame, 4x4) seen by `camera`.

        `clear` is accepted for the renderer API; the 3D view clears the background itself.
        """
        fbo.use()
        if self._vao is None:
            return
        _x, _y, width, height = fbo.viewport
        mvp = camera.view_projection(width / max(height, 1)) @ pose
        # Column vectors in numpy; GLSL reads a mat4 column-major, so send the transpose.
        self._uniform("mvp").write(np.ascontiguousarray(mvp.T, dtype="f4").tobytes())
        normal = pose[:3, :3] @ np.array([0.0, 1.0, 0.0])
        self._uniform("shade").value = 0.35 + 0.65 * abs(float(normal @ _LIGHT))
        self._uniform("flat_colour").value = LEAF_GREEN
        self._uniform("use_texture").value = self._texture is not None
        if self._texture is not None:
            self._texture.use(0)
            self._uniform("leaf_texture").value = 0
        self.ctx.enable(moderngl.DEPTH_TEST)
        self._vao.render(moderngl.TRIANGLES)

    def _uniform(self, name: str) -> moderngl.Uniform:
        member = self.program[name]
        if not isinstance(member, moderngl.Uniform):
            raise TypeError(f"placeholder shader: {name} is not a uniform")
        return member

    def _release_model(self) -> None:
        for obj in [self._vao, self._texture, *self._buffers]:
            if obj is not None:
                obj.release()
        self._vao, self._texture, self._buffers = None, None, []

    def release(self) -> None:
        """Free every GL object (the context must be current)."""
        self._release_model()
        self.program.release()
