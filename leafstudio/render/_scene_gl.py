"""GL resources of :class:`~leafstudio.render.renderer.LeafRenderer`: programs, meshes, textures.

The renderer decides what to draw each frame; this module creates and fills what it draws
with: the six shader programs (:class:`ScenePrograms`, and the four ``DEFORM`` ones of the
bending blade, :class:`DeformPrograms`, compiled when first needed), an uploaded mesh, its
deformation fields and its VAOs (:class:`Mesh`), the blade texture, the ground's vertex
buffer (:func:`ground_vertices`) and the ground shadow's textures (:class:`ShadowTextures`).
Every object made is appended to a list the caller releases, in reverse, when it is done
(the contexts use ``gc_mode=None``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import gaussian_filter

from leafstudio.motion import LeafPose
from leafstudio.render.shaders import DefineValue, shader_source

if TYPE_CHECKING:
    from leafstudio.render.renderer import Scene

__all__ = [
    "DEFORM_LAYOUT",
    "GAMMA",
    "GL_SAMPLE_ALPHA_TO_COVERAGE",
    "GL_SAMPLE_ALPHA_TO_ONE",
    "GROUND_SHADOW_TEXELS",
    "DeformPrograms",
    "Mesh",
    "ScenePrograms",
    "ShadowTextures",
    "blade_texture",
    "capped_texture",
    "deform_vertex_data",
    "ground_vertices",
    "linear_to_srgb",
    "pose_matrix",
    "set_uniform",
    "srgb_to_linear",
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


def srgb_to_linear(rgb: ArrayLike) -> F64:
    """The sRGB transfer function's inverse, element-wise on values in [0, 1]."""
    c = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
    return np.asarray(
        np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4), dtype=np.float64
    )


def linear_to_srgb(rgb: ArrayLike) -> F64:
    """The sRGB transfer function, element-wise (values clipped to [0, 1])."""
    c = np.clip(np.asarray(rgb, dtype=np.float64), 0.0, 1.0)
    return np.asarray(
        np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055), dtype=np.float64
    )


def capped_texture(rgba: NDArray[np.uint8], max_px: int) -> NDArray[np.uint8]:
    """`rgba` box-reduced by the smallest integer factor that brings its sides to `max_px`.

    Colour is averaged weighted by alpha (PIL's premultiplied reduce), so the transparent
    surround lends the edge none of its colour; ``max_px <= 0`` returns `rgba` as it is.
    """
    factor = math.ceil(max(rgba.shape[:2]) / max_px) if max_px > 0 else 1
    if factor <= 1:
        return np.ascontiguousarray(rgba)
    from PIL import Image

    reduced = Image.fromarray(np.ascontiguousarray(rgba), "RGBA").reduce(factor)
    return np.asarray(reduced, dtype=np.uint8)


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


#: The deformation's vertex attributes, in the order of :func:`deform_vertex_data`'s columns.
DEFORM_LAYOUT: tuple[tuple[str, int], ...] = (
    *((f"in_d{k}", 3) for k in range(6)),
    *((f"in_n{k}", 3) for k in range(6)),
)


def deform_vertex_data(positions: ArrayLike, normals: ArrayLike) -> F32:
    """The six D_k and six N_k fields (each (6, V, 3)) as one (V, 36) float32 array.

    Columns follow :data:`DEFORM_LAYOUT`: ``in_d0 .. in_d5`` then ``in_n0 .. in_n5``.
    """
    d = np.asarray(positions, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    if d.shape != n.shape or d.ndim != 3 or d.shape[0] != 6 or d.shape[2] != 3:
        raise ValueError(f"fields: need two (6, V, 3) arrays, got {d.shape} and {n.shape}")
    stacked = np.concatenate([d, n], axis=0)  # (12, V, 3)
    return np.ascontiguousarray(stacked.transpose(1, 0, 2).reshape(d.shape[1], 36), np.float32)


def _buffer_format(
    program: moderngl.Program, buffer: moderngl.Buffer, layout: Sequence[tuple[str, int]]
) -> tuple[Any, ...]:
    """One VAO content entry for an interleaved float32 buffer; absent attributes skipped."""
    fmt: list[str] = []
    names: list[str] = []
    for name, width in layout:
        if isinstance(program.get(name, None), moderngl.Attribute):
            fmt.append(f"{width}f")
            names.append(name)
        else:
            fmt.append(f"{width}x4")
    return (buffer, " ".join(fmt), *names)


def _vertex_array(
    ctx: moderngl.Context,
    program: moderngl.Program,
    buffers: Sequence[tuple[moderngl.Buffer, Sequence[tuple[str, int]]]],
    index_buffer: moderngl.Buffer,
) -> moderngl.VertexArray:
    """A VAO over interleaved float32 buffers; attributes the program lacks are skipped."""
    content = [_buffer_format(program, buffer, layout) for buffer, layout in buffers]
    return ctx.vertex_array(program, content, index_buffer=index_buffer, index_element_size=4)


class Mesh:
    """One uploaded mesh: its buffers and VAOs for the colour and the shadow programs.

    With `fields` (the deformation's, :func:`deform_vertex_data`) a second buffer holds
    them and :attr:`deform_vaos` draws with the ``DEFORM`` programs; :attr:`vaos` are the
    rigid programs' either way.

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
    fields : ndarray, shape (N, 36), float32, optional
        The deformation's per-vertex fields (:data:`DEFORM_LAYOUT`).
    deform_programs : (moderngl.Program, moderngl.Program), optional
        The ``DEFORM`` colour and shadow programs; needed with `fields`.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        programs: tuple[moderngl.Program, moderngl.Program],
        data: F32,
        triangles: NDArray[np.int32],
        layout: list[tuple[str, int]],
        *,
        fields: F32 | None = None,
        deform_programs: tuple[moderngl.Program, moderngl.Program] | None = None,
    ) -> None:
        self.vbo = ctx.buffer(np.ascontiguousarray(data, dtype=np.float32).tobytes())
        self.ibo = ctx.buffer(np.ascontiguousarray(triangles, dtype=np.int32).tobytes())
        self.count = int(triangles.size)
        self.vaos = tuple(_vertex_array(ctx, p, [(self.vbo, layout)], self.ibo) for p in programs)
        self.fields_vbo: moderngl.Buffer | None = None
        self.deform_vaos: tuple[moderngl.VertexArray, ...] = ()
        if fields is not None:
            if deform_programs is None or fields.shape != (len(data), 36):
                raise ValueError(f"fields: need deform programs and shape ({len(data)}, 36)")
            self.fields_vbo = ctx.buffer(np.ascontiguousarray(fields, np.float32).tobytes())
            buffers = [(self.vbo, layout), (self.fields_vbo, DEFORM_LAYOUT)]
            self.deform_vaos = tuple(
                _vertex_array(ctx, p, buffers, self.ibo) for p in deform_programs
            )

    @property
    def deformable(self) -> bool:
        """Whether the mesh carries deformation fields (:attr:`deform_vaos`)."""
        return self.fields_vbo is not None

    @property
    def objects(self) -> tuple[Any, ...]:
        """The GPU objects it holds (VAOs first, in release order)."""
        extra = () if self.fields_vbo is None else (self.fields_vbo,)
        return (*self.deform_vaos, *self.vaos, self.ibo, self.vbo, *extra)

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
        self._program = program
        self._deformed: DeformPrograms | None = None

    def deformed(self) -> DeformPrograms:
        """The four ``DEFORM`` programs, compiled on first use (a rigid session never pays)."""
        if self._deformed is None:
            program = self._program
            deform: dict[str, DefineValue] = {"DEFORM": None}
            self._deformed = DeformPrograms(
                blade=program("scene.vert", "leaf.frag", deform),
                petiole=program("scene.vert", "leaf.frag", {**deform, "PETIOLE": None}),
                blade_shadow=program(
                    "scene.vert", "shadow.frag", {**deform, "SHADOW": None, "ALPHA_TEST": None}
                ),
                petiole_shadow=program(
                    "scene.vert", "shadow.frag", {**deform, "SHADOW": None, "PETIOLE": None}
                ),
            )
            for prog in self._deformed:
                set_uniform(prog, "u_texture", 0)
        return self._deformed


class DeformPrograms(NamedTuple):
    """The blade's and the petiole's colour and shadow programs compiled with ``DEFORM``."""

    blade: moderngl.Program
    petiole: moderngl.Program
    blade_shadow: moderngl.Program
    petiole_shadow: moderngl.Program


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
