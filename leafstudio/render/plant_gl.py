"""GL helpers of the plant renderer: the shadow's GPU blur, buffer rewrites, clears, lights.

Split from :mod:`leafstudio.render.plant_renderer` (which uses them all); the blur gives
:meth:`~leafstudio.render._scene_gl.ShadowTextures.blur`'s result without reading the
texture back.
"""

from __future__ import annotations

from typing import Any

import moderngl
import numpy as np
from numpy.typing import NDArray

from leafstudio.render._scene_gl import GAMMA, GROUND_SHADOW_TEXELS, ShadowTextures, set_uniform
from leafstudio.render.renderer import RenderSettings
from leafstudio.render.shaders import shader_source

__all__ = [
    "MAX_BLUR_RADIUS",
    "TRUNCATE_SIGMAS",
    "GpuBlur",
    "can_copy_into",
    "clear_frame",
    "rewrite_buffer",
    "set_light_uniforms",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: ``gaussian_filter``'s kernel reach in sigmas; ``plant_blur.frag``'s taps, each side.
TRUNCATE_SIGMAS = 4.0
#: Widest blur done on the GPU, in taps each side (wider ones use the CPU blur).
MAX_BLUR_RADIUS = 32


class GpuBlur:
    """:meth:`ShadowTextures.blur`, on the GPU (``plant_blur.frag``): no read-back stall."""

    def __init__(self, ctx: moderngl.Context, shadows: ShadowTextures, owned: list[Any]) -> None:
        self.ctx, self.shadows, self.owned = ctx, shadows, owned
        self.passes: dict[int, tuple[moderngl.Program, moderngl.VertexArray]] = {}
        size = GROUND_SHADOW_TEXELS
        self.middle = ctx.texture((size, size), 1, dtype="f4")
        self.middle_fbo = ctx.framebuffer(color_attachments=[self.middle])
        self.out_fbo = ctx.framebuffer(color_attachments=[shadows.blurred])
        owned += [self.middle, self.middle_fbo, self.out_fbo]

    def _pass(self, radius: int) -> tuple[moderngl.Program, moderngl.VertexArray]:
        """The blur program of `radius` taps each side (compiled once) and its VAO."""
        if radius not in self.passes:
            prog = self.ctx.program(
                vertex_shader=shader_source("plant_blur.vert"),
                fragment_shader=shader_source("plant_blur.frag", {"RADIUS": radius}),
            )
            vao = self.ctx.vertex_array(prog, [])
            self.owned += [prog, vao]
            self.passes[radius] = (prog, vao)
        return self.passes[radius]

    def blur(self, sigma_texels: float, box: tuple[int, int, int, int] | None = None) -> None:
        """Blur the silhouette into ``blurred`` as scipy's ``gaussian_filter`` would.

        Only over the texels `box` ``(x0, y0, x1, y1)`` (all if None): the rest of
        ``blurred`` is left as it was (the receiver reads `box` only).
        """
        radius = int(TRUNCATE_SIGMAS * sigma_texels + 0.5) if sigma_texels > 0.0 else 0
        if radius > MAX_BLUR_RADIUS:
            self.shadows.blur(sigma_texels)
            return
        size = GROUND_SHADOW_TEXELS
        x0, y0, x1, y1 = (0, 0, size, size) if box is None else box
        ya, yb = max(y0 - radius, 0), min(y1 + radius, size)
        self.middle_fbo.viewport = (x0, ya, x1 - x0, yb - ya)
        self.out_fbo.viewport = (x0, y0, x1 - x0, y1 - y0)
        x = np.arange(-radius, radius + 1, dtype=np.float64)
        kernel = np.exp(-0.5 * x**2 / sigma_texels**2) if radius else np.ones(1)
        prog, vao = self._pass(radius)
        weights = prog.get("u_weights", None)
        if isinstance(weights, moderngl.Uniform):
            weights.write((kernel / kernel.sum()).astype(np.float32).tobytes())
        set_uniform(prog, "u_source", 0)
        passes = (
            (self.shadows.silhouette, self.middle_fbo, (1, 0)),
            (self.middle, self.out_fbo, (0, 1)),
        )
        for source, target, step in passes:
            target.use()
            source.use(0)
            set_uniform(prog, "u_step", step)
            vao.render(moderngl.TRIANGLES, vertices=3)


def rewrite_buffer(buffer: moderngl.Buffer, data: bytes) -> None:
    """Replace `buffer`'s contents without waiting for draws still reading the old ones.

    Orphaning first gives the write fresh storage: a software rasteriser otherwise finishes
    the previous frame before the write returns.
    """
    buffer.orphan()
    buffer.write(data)


def clear_frame(fbo: moderngl.Framebuffer, settings: RenderSettings) -> None:
    """Clear `fbo`'s colour (the background, or transparent) and depth."""
    if settings.transparent_background:
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    else:
        fbo.clear(*settings.background_srgb, 1.0, depth=1.0)


def can_copy_into(fbo: moderngl.Framebuffer) -> bool:
    """Whether a backdrop of RGBA8 + 24-bit depth at `fbo`'s samples copies into all of it.

    (A framebuffer of unknown attachments, e.g. a window's, draws its ground instead.)
    """
    colours, depth = fbo.color_attachments, fbo.depth_attachment
    if not colours or len(colours) != 1 or depth is None or fbo.viewport != (0, 0, *fbo.size):
        return False
    colour = colours[0]
    return bool(colour.components == 4 and colour.dtype == "f1")


def set_light_uniforms(
    prog: moderngl.Program, settings: RenderSettings, view_proj: F32, eye: F64, sun: F64
) -> None:
    """View and lighting (what LeafRenderer sets, less the pose) for a colour program."""
    set_uniform(prog, "u_view_proj", view_proj)
    set_uniform(prog, "u_eye", eye.astype(np.float32))
    set_uniform(prog, "u_sun_dir", sun.astype(np.float32))
    set_uniform(prog, "u_sun_rgb", tuple(settings.sun_rgb))
    set_uniform(prog, "u_sun_srgb", tuple(np.asarray(settings.sun_rgb) ** (1.0 / GAMMA)))
    set_uniform(prog, "u_sky_rgb", tuple(settings.sky_rgb))
    set_uniform(prog, "u_bounce_rgb", tuple(settings.bounce_rgb))
    set_uniform(prog, "u_translucency", float(settings.translucency))
    set_uniform(prog, "u_underside_saturation", float(settings.underside_saturation))
    set_uniform(prog, "u_underside_lift", float(settings.underside_lift) ** (1.0 / GAMMA))
