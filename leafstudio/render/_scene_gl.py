"""GL resources of :class:`~leafstudio.render.renderer.LeafRenderer`: programs, meshes, textures.

The renderer decides what to draw each frame; this module creates and fills what it draws
with: the six shader programs (:class:`ScenePrograms`), an uploaded mesh and its VAOs
(:class:`Mesh`), the blade texture, the ground's vertex buffer (:func:`ground_vertices`) and
the ground shadow's textures (:class:`ShadowTextures`). Every object made is appended to a
list the caller releases, in reverse, when it is done (the contexts use ``gc_mode=None``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import gaussian_filter

from leafstudio.motion import LeafPose
from leafstudio.render.shaders import DefineValue, shader_source

if TYPE_CHECKING:
    from leafstudio.render.renderer import Scene

__all__ = [
    "GAMMA",
    "GL_SAMPLE_ALPHA_TO_COVERAGE",
    "GL_SAMPLE_ALPHA_TO_ONE",
    "GROUND_SHADOW_TEXELS",
    "Mesh",
    "ScenePrograms",
    "ShadowTextures",
    "blade_texture",
    "ground_vertices",
    "pose_matrix",
    "set_uniform",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: glEnable names moderngl has no flag for.
GL_SAMPLE_ALPHA_TO_COVERAGE = 0x809E
GL_SAMPLE_ALPHA_TO_ONE = 0x809F
#: Texels per side of the ground-aligned texture holding the leaf's projected silhouette.
GROUND_SHADOW_TEXELS = 256
#: Gamma of the encoding the shaders multiply light in (sRGB is close to a 2.2 power law).
GAMMA = 2.2


def pose_matrix(pose: LeafPose | ArrayLike | None) -> F32:
    """`pose` as one finite float32 4 x 4 matrix (identity for None).

    Raises
    ------
    ValueError
        When `pose` is not one 4 x 4 transform or has NaN or infinite entries.
    """
    if pose is None:
        return np.eye(4, dtype=np.float32)
    m = np.asarray(pose.transform if isinstance(pose, LeafPose) else pose, dtype=np.float64)
    if m.shape != (4, 4):
        raise ValueError(
            f"pose: need one 4x4 transform (a LeafPose at one time), got shape {m.shape}"
        )
    if not np.all(np.isfinite(m)):
        raise ValueError("pose: transform has NaN or infinite entries")
    return m.astype(np.float32)


def set_uniform(program: moderngl.Program, name: str, value: Any) -> None:
    """Set a uniform if the program has it (the compiler drops unused ones).

    A 2-D array is written as a column-major float32 matrix, a 1-D array as a float tuple,
    anything else as it is.
    """
    member = program.get(name, None)
    if not isinstance(member, moderngl.Uniform):
        return
    if isinstance(value, np.ndarray) and value.ndim == 2:
        member.write(np.ascontiguousarray(value.T, dtype=np.float32).tobytes())
    elif isinstance(value, np.ndarray):
        member.value = tuple(float(x) for x in value)
    else:
        member.value = value


def _vertex_array(
    ctx: moderngl.Context,
    program: moderngl.Program,
    buffer: moderngl.Buffer,
    layout: list[tuple[str, int]],
    index_buffer: moderngl.Buffer,
) -> moderngl.VertexArray:
    """A VAO for an interleaved float32 buffer; attributes the program lacks are skipped."""
    fmt: list[str] = []
    names: list[str] = []
    for name, width in layout:
        if isinstance(program.get(name, None), moderngl.Attribute):
            fmt.append(f"{width}f")
            names.append(name)
        else:
            fmt.append(f"{width}x4")
    return ctx.vertex_array(
        program, [(buffer, " ".join(fmt), *names)], index_buffer=index_buffer, index_element_size=4
    )


class Mesh:
    """One uploaded mesh: its buffers and a VAO for the colour and the shadow programs.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to upload to.
    programs : (moderngl.Program, moderngl.Program)
        The colour program (``vaos[0]``) and the shadow program (``vaos[1]``).
    data : ndarray, shape (N, sum of widths), float32
        Interleaved vertex attributes, in `layout`'s order.
    triangles : ndarray, int32
        Vertex indices, three per triangle.
    layout : list of (str, int)
        Attribute names and widths (floats).
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: tuple[moderngl.Program, moderngl.Program],
        data: F32,
        triangles: NDArray[np.int32],
        layout: list[tuple[str, int]],
    ) -> None:
        self.vbo = ctx.buffer(np.ascontiguousarray(data, dtype=np.float32).tobytes())
        self.ibo = ctx.buffer(np.ascontiguousarray(triangles, dtype=np.int32).tobytes())
        self.count = int(triangles.size)
        self.vaos = tuple(_vertex_array(ctx, p, self.vbo, layout, self.ibo) for p in programs)

    @property
    def objects(self) -> tuple[Any, ...]:
        """The GPU objects it holds (VAOs first, in release order)."""
        return (*self.vaos, self.ibo, self.vbo)

    def release(self) -> None:
        """Release its VAOs and buffers."""
        for obj in self.objects:
            obj.release()


class ScenePrograms:
    """The renderer's shader programs, compiled once per context, their samplers bound.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to compile on.
    owned : list
        Each program is appended to it (the caller releases them).
    """

    def __init__(self, ctx: moderngl.Context, owned: list[Any]) -> None:
        def program(vs: str, fs: str, defines: dict[str, DefineValue]) -> moderngl.Program:
            prog = ctx.program(
                vertex_shader=shader_source(vs, defines),
                fragment_shader=shader_source(fs, defines),
            )
            owned.append(prog)
            return prog

        self.blade = program("scene.vert", "leaf.frag", {})
        self.petiole = program("scene.vert", "leaf.frag", {"PETIOLE": None})
        self.blade_shadow = program(
            "scene.vert", "shadow.frag", {"SHADOW": None, "ALPHA_TEST": None}
        )
        self.petiole_shadow = program(
            "scene.vert", "shadow.frag", {"SHADOW": None, "PETIOLE": None}
        )
        self.ground = program("ground.vert", "ground.frag", {"SHADOW_RECEIVER": None})
        self.ground_plain = program("ground.vert", "ground.frag", {})
        for prog in (self.blade, self.petiole, self.blade_shadow):
            set_uniform(prog, "u_texture", 0)
        set_uniform(self.petiole_shadow, "u_texture", 0)
        set_uniform(self.ground, "u_shadow", 1)


def blade_texture(ctx: moderngl.Context, rgba: NDArray[np.uint8]) -> moderngl.Texture:
    """`rgba` uploaded as the blade's mipmapped, clamped RGBA texture (first row at t = 0).

    The sRGB values are sampled as they are: the lighting multiplies them with an encoded
    light factor (``shaders/scene.vert``), and mipmaps average them as stored.
    """
    tex = np.ascontiguousarray(rgba)
    h, w = tex.shape[:2]
    texture = ctx.texture((w, h), 4, tex.tobytes())
    texture.repeat_x = False
    texture.repeat_y = False
    texture.build_mipmaps()
    texture.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    # No anisotropic filtering: on llvmpipe it doubles the blade's cost per pixel.
    return texture


def ground_vertices(scene: Scene, region: tuple[float, float, float, float]) -> F32:
    """The ground's 30 vertices, shape (30, 3): `region` (6) and the frame around it (24).

    The ground is a square ``12 R`` wide around the envelope's centre at the ground's
    height; `region` ``(x0, z0, width, depth)``, clipped to it, is its first two triangles
    and the four rectangles around that the other eight.
    """
    half = 6.0 * scene.radius_cm
    cx, cz = float(scene.centre_cm[0]), float(scene.centre_cm[2])
    outer = (cx - half, cz - half, cx + half, cz + half)
    x0, z0 = max(region[0], outer[0]), max(region[1], outer[1])
    x1, z1 = min(region[0] + region[2], outer[2]), min(region[1] + region[3], outer[3])
    rects = [
        (x0, z0, x1, z1),  # the region
        (outer[0], outer[1], x0, outer[3]),  # left of it
        (x1, outer[1], outer[2], outer[3]),  # right
        (x0, outer[1], x1, z0),  # in front
        (x0, z1, x1, outer[3]),  # behind
    ]
    y = scene.ground_y_cm
    tris = []
    for a0, b0, a1, b1 in rects:
        tris += [(a0, b0), (a1, b0), (a0, b1), (a1, b0), (a1, b1), (a0, b1)]
    return np.array([(a, y, b) for a, b in tris], dtype=np.float32)


class ShadowTextures:
    """The leaf's silhouette on the ground (rendered into) and its blurred copy (sampled).

    Both are :data:`GROUND_SHADOW_TEXELS` square, one 8-bit channel.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to create them on.
    owned : list
        The silhouette texture, its framebuffer and the blurred texture are appended to it.
    """

    def __init__(self, ctx: moderngl.Context, owned: list[Any]) -> None:
        size = GROUND_SHADOW_TEXELS
        self.silhouette = ctx.texture((size, size), 1, dtype="f1")
        self.silhouette_fbo = ctx.framebuffer(color_attachments=[self.silhouette])
        self.blurred = ctx.texture((size, size), 1, dtype="f1")
        self.blurred.repeat_x = False
        self.blurred.repeat_y = False
        self.blurred.filter = (moderngl.LINEAR, moderngl.LINEAR)
        owned += [self.silhouette, self.silhouette_fbo, self.blurred]

    def blur(self, sigma_texels: float) -> None:
        """Read the silhouette back, blur it by a Gaussian of `sigma_texels`, upload it.

        On the CPU: a fraction of a millisecond for 256 x 256 texels, and exact, where a
        blur shader would cost a software rasteriser more.
        """
        size = GROUND_SHADOW_TEXELS
        cover = np.frombuffer(self.silhouette.read(alignment=1), dtype=np.uint8)
        blurred = gaussian_filter(
            cover.reshape(size, size).astype(np.float32), sigma_texels, mode="constant"
        )
        self.blurred.write(np.clip(blurred + 0.5, 0, 255).astype(np.uint8).tobytes())
