"""The exported leaf is the leaf the app shows: the glTF's silhouette is the renderer's.

The sample leaf, held still (every motion amplitude 0, so every pose is the rest pose), is
drawn by the product's :class:`~leafstudio.render.LeafRenderer` from the front (looking
down on the blade's top side), and its mask taken from the alpha of a transparent
background. The same leaf is exported with :func:`~leafstudio.io.gltf.export_gltf`, read
back with pygltflib, and its meshes in their unanimated pose (the nodes' own transforms,
no animation applied) are rasterised with the same camera by a minimal GL program that
samples the file's base-colour texture with the file's sampler and discards texels below
the material's ``alphaCutoff``, as a glTF viewer does. The two masks must agree (IoU >=
0.98).

So the test can fail: the old export's geometry (the bare lamina mesh, with no skirt past
its simplified outline, and the open tube) rasterised the same way must miss a measurable
part of the app's silhouette (about 0.8 % here: an IoU near 0.99, which the threshold alone
would let pass) and the export at least ten times less; and the glTF mask shifted by three
pixels must fall below the threshold.
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import moderngl
import numpy as np
import numpy.typing as npt
import pygltflib
import pytest
from PIL import Image

from leafstudio.geometry.mesh import petiole_tube
from leafstudio.io import load_leaf
from leafstudio.io.gltf import export_gltf
from leafstudio.model import LeafModel
from leafstudio.paths import samples_dir
from leafstudio.render import LeafRenderer, OrbitCamera, RenderSettings

pytestmark = pytest.mark.render

MakeFbo = Callable[..., moderngl.Framebuffer]
Mask = npt.NDArray[np.bool_]
F64 = npt.NDArray[np.float64]

#: About one screen pixel per texel of the sample's scan, so the skirt's few texels show.
W, H = 960, 540
MIN_IOU = 0.98
#: glTF (metres, +Y up, leaf +Z up and leaf +Y towards +Z) back to the leaf's rest frame in
#: centimetres, written out from the documented mapping rather than taken from the exporter.
GLTF_TO_REST_CM = 100.0 * np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]).T

_DTYPES = {
    pygltflib.FLOAT: "<f4",
    pygltflib.UNSIGNED_INT: "<u4",
    pygltflib.UNSIGNED_SHORT: "<u2",
    pygltflib.UNSIGNED_BYTE: "u1",
}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}
_FILTERS = {
    9728: moderngl.NEAREST,
    9729: moderngl.LINEAR,
    9984: moderngl.NEAREST_MIPMAP_NEAREST,
    9985: moderngl.LINEAR_MIPMAP_NEAREST,
    9986: moderngl.NEAREST_MIPMAP_LINEAR,
    9987: moderngl.LINEAR_MIPMAP_LINEAR,
}

VERTEX_SHADER = """
#version 330 core
uniform mat4 u_mvp;
in vec3 in_position;
in vec2 in_uv;
out vec2 v_uv;
void main() {
    v_uv = in_uv;
    gl_Position = u_mvp * vec4(in_position, 1.0);
}
"""
FRAGMENT_SHADER = """
#version 330 core
uniform sampler2D u_texture;
uniform bool u_alpha_mask;
uniform float u_alpha_cutoff;
in vec2 v_uv;
out vec4 f_color;
void main() {
    if (u_alpha_mask && texture(u_texture, v_uv).a < u_alpha_cutoff) discard;
    f_color = vec4(1.0);
}
"""


@dataclass
class Surface:
    """One triangle primitive in the leaf's rest frame (cm), and how its texture cuts it."""

    vertices_cm: F64
    triangles: npt.NDArray[np.int64]
    uv: F64
    alpha_cutoff: float | None  # None: opaque
    texture_rgba: npt.NDArray[np.uint8] | None = None
    min_filter: int = moderngl.LINEAR_MIPMAP_LINEAR
    mag_filter: int = moderngl.LINEAR


@pytest.fixture(scope="module")
def still_leaf() -> LeafModel:
    model = load_leaf(samples_dir() / "cornus_sample_leaf.json")
    motion = model.motion.with_changes(
        max_angle_x_rad=0.0,
        max_angle_y_rad=0.0,
        max_roll_rad=0.0,
        max_shift_x_cm=0.0,
        max_shift_y_cm=0.0,
        helix_coupling=0.0,
    )
    return dataclasses.replace(model, motion=motion)


@pytest.fixture(scope="module")
def camera(still_leaf: LeafModel) -> OrbitCamera:
    # The front view: straight down on the blade's top side (+Y), tip to the right.
    return OrbitCamera(yaw_deg=-90.0, pitch_deg=90.0).frame_model(still_leaf, aspect=W / H)


@pytest.fixture
def renderer(gl_ctx: moderngl.Context) -> Iterator[LeafRenderer]:
    r = LeafRenderer(gl_ctx, RenderSettings(transparent_background=True))
    yield r
    r.release()


def _read_alpha(fbo: moderngl.Framebuffer) -> Mask:
    data = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8)
    return np.asarray(data.reshape(H, W, 4)[::-1, :, 3] > 127)


def _iou(a: Mask, b: Mask) -> float:
    return float((a & b).sum() / (a | b).sum())


# ---------------------------------------------------------------------------------------------
# reading the .glb back


def _accessor(gltf: pygltflib.GLTF2, index: int) -> npt.NDArray[Any]:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    dtype = np.dtype(_DTYPES[accessor.componentType])
    width = _WIDTHS[accessor.type]
    assert view.byteStride in (None, dtype.itemsize * width)
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    data = np.frombuffer(gltf.binary_blob(), dtype, count=accessor.count * width, offset=start)
    return data.reshape(accessor.count, width)


def _local_matrix(node: pygltflib.Node) -> F64:
    """A node's local transform: its matrix, or translation . rotation . scale."""
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T  # column-major
    m = np.eye(4)
    if node.rotation is not None:
        x, y, z, w = node.rotation
        m[:3, :3] = [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    if node.scale is not None:
        m[:3, :3] = m[:3, :3] * np.asarray(node.scale, dtype=np.float64)[None, :]
    if node.translation is not None:
        m[:3, 3] = node.translation
    return m


def _texture(gltf: pygltflib.GLTF2, index: int) -> tuple[npt.NDArray[np.uint8], int, int]:
    """The texture's RGBA pixels (first row first) and its sampler's min and mag filters."""
    texture = gltf.textures[index]
    image = gltf.images[texture.source]
    view = gltf.bufferViews[image.bufferView]
    start = view.byteOffset or 0
    png = bytes(gltf.binary_blob()[start : start + view.byteLength])
    with Image.open(io.BytesIO(png)) as decoded:
        rgba = np.asarray(decoded.convert("RGBA"), dtype=np.uint8)
    sampler = gltf.samplers[texture.sampler] if texture.sampler is not None else None
    min_filter = _FILTERS.get(getattr(sampler, "minFilter", None) or 9987)
    mag_filter = _FILTERS.get(getattr(sampler, "magFilter", None) or 9729)
    assert min_filter is not None and mag_filter is not None
    return rgba, min_filter, mag_filter


def _glb_surfaces(path: Path) -> list[Surface]:
    """Every primitive of the default scene, posed by the nodes' own (unanimated) transforms."""
    gltf = pygltflib.GLTF2().load_binary(path)
    surfaces: list[Surface] = []

    def visit(index: int, parent: F64) -> None:
        node = gltf.nodes[index]
        world = parent @ _local_matrix(node)
        if node.mesh is not None:
            for primitive in gltf.meshes[node.mesh].primitives:
                assert primitive.mode in (None, pygltflib.TRIANGLES)
                positions = _accessor(gltf, primitive.attributes.POSITION).astype(np.float64)
                rest_cm = (positions @ world[:3, :3].T + world[:3, 3]) @ GLTF_TO_REST_CM.T
                triangles = _accessor(gltf, primitive.indices).reshape(-1, 3).astype(np.int64)
                material = gltf.materials[primitive.material]
                base = material.pbrMetallicRoughness.baseColorTexture
                uv_index = primitive.attributes.TEXCOORD_0
                uv = (
                    _accessor(gltf, uv_index).astype(np.float64)
                    if uv_index is not None
                    else np.zeros((len(positions), 2))
                )
                surface = Surface(rest_cm, triangles, uv, None)
                if material.alphaMode == pygltflib.MASK:
                    assert base is not None and base.texCoord in (None, 0)
                    cutoff = 0.5 if material.alphaCutoff is None else material.alphaCutoff
                    surface.alpha_cutoff = float(cutoff)
                    texture = _texture(gltf, base.index)
                    surface.texture_rgba, surface.min_filter, surface.mag_filter = texture
                else:
                    assert material.alphaMode in (None, pygltflib.OPAQUE)
                surfaces.append(surface)
        for child in node.children or []:
            visit(child, world)

    for root in gltf.scenes[gltf.scene or 0].nodes:
        visit(root, np.eye(4))
    return surfaces


# ---------------------------------------------------------------------------------------------
# rasterising surfaces as a glTF viewer would (alpha MASK: discard below the cutoff)


def _rasterise(
    ctx: moderngl.Context, fbo: moderngl.Framebuffer, camera: OrbitCamera, surfaces: list[Surface]
) -> Mask:
    program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
    owned: list[Any] = [program]
    try:
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable_only(moderngl.NOTHING)  # coverage only: no depth, no culling, no blending
        mvp = camera.view_projection(W / H)
        program["u_mvp"].write(np.ascontiguousarray(mvp.T, dtype=np.float32).tobytes())  # type: ignore[union-attr]
        program["u_texture"].value = 0  # type: ignore[union-attr]
        for surface in surfaces:
            data = np.hstack([surface.vertices_cm, surface.uv]).astype(np.float32)
            vbo = ctx.buffer(data.tobytes())
            ibo = ctx.buffer(surface.triangles.astype(np.int32).tobytes())
            vao = ctx.vertex_array(
                program, [(vbo, "3f 2f", "in_position", "in_uv")], index_buffer=ibo
            )
            owned += [vao, ibo, vbo]
            masked = surface.alpha_cutoff is not None and surface.texture_rgba is not None
            program["u_alpha_mask"].value = masked  # type: ignore[union-attr]
            if masked:
                assert surface.texture_rgba is not None and surface.alpha_cutoff is not None
                rgba = np.ascontiguousarray(surface.texture_rgba)
                h, w = rgba.shape[:2]
                # Rows uploaded first-row-first: glTF's uv (0, 0) is the image's first texel.
                texture = ctx.texture((w, h), 4, rgba.tobytes())
                owned.append(texture)
                texture.repeat_x = texture.repeat_y = False  # CLAMP_TO_EDGE, as exported
                texture.build_mipmaps()
                texture.filter = (surface.min_filter, surface.mag_filter)
                texture.use(0)
                program["u_alpha_cutoff"].value = surface.alpha_cutoff  # type: ignore[union-attr]
            vao.render(moderngl.TRIANGLES)
        return _read_alpha(fbo)
    finally:
        for obj in reversed(owned):
            obj.release()


def _old_export_surfaces(model: LeafModel) -> list[Surface]:
    """What the export wrote before: the bare lamina mesh (no skirt) and the open tube."""
    mesh = model.mesh
    pet = model.petiole
    tube_cm, _, tube_triangles = petiole_tube(
        pet.centreline_cm, pet.base_radius_cm, pet.top_radius_cm, pet.slices, pet.stacks
    )
    return [
        Surface(
            mesh.vertices_cm,
            mesh.triangles.astype(np.int64),
            mesh.uv,
            0.5,
            np.asarray(model.texture_rgba, dtype=np.uint8),
        ),
        Surface(tube_cm, tube_triangles.astype(np.int64), np.zeros((len(tube_cm), 2)), None),
    ]


# ---------------------------------------------------------------------------------------------
# the test


def test_exported_rest_pose_silhouette_matches_the_renderers(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    renderer: LeafRenderer,
    still_leaf: LeafModel,
    camera: OrbitCamera,
    tmp_path: Path,
) -> None:
    # The app: the product's renderer at rest, single-sampled (discard below alpha 0.5).
    renderer.set_model(still_leaf)
    fbo = make_fbo(W, H)
    renderer.render(fbo, None, camera)
    app = _read_alpha(fbo)
    assert app.sum() > 0.1 * W * H, "the leaf should fill a good part of the frame"

    # The export, read back and rasterised as a viewer would show it.
    path = tmp_path / "leaf.glb"
    export_gltf(still_leaf, path, seconds=1.0, fps=2.0)
    surfaces = _glb_surfaces(path)
    assert len(surfaces) == 2 and sum(s.alpha_cutoff is not None for s in surfaces) == 1
    exported = _rasterise(gl_ctx, make_fbo(W, H), camera, surfaces)
    iou = _iou(app, exported)
    assert iou >= MIN_IOU, f"exported silhouette IoU {iou:.4f} < {MIN_IOU}"

    # The threshold means something. (1) The old export (bare mesh, open tube) differs
    # measurably: it loses the tissue outside the simplified outline that the app shows,
    # and the export as it is must not (a regression to the bare mesh fails here).
    old = _rasterise(gl_ctx, make_fbo(W, H), camera, _old_export_surfaces(still_leaf))
    old_missing = int((app & ~old).sum())
    new_missing = int((app & ~exported).sum())
    assert old_missing > 0.004 * app.sum(), f"the old export misses only {old_missing} px"
    assert _iou(app, old) < iou
    assert new_missing <= old_missing / 10, (
        f"the export misses {new_missing} of the app's pixels, the bare mesh {old_missing}"
    )
    # (2) A silhouette off by a few pixels falls below the threshold.
    shifted_iou = _iou(app, np.roll(exported, (3, 3), axis=(0, 1)))
    assert shifted_iou < MIN_IOU, f"a 3-pixel shift still gives IoU {shifted_iou:.4f}"
