"""The plant renderer: instanced leaves are the leaves drawn one by one, where they should be.

* the per-frame instance matrices put model point p at ``attach + scale F (pose @ p)``,
  checked point by point (1e-9), and the float32 columns uploaded are those matrices;
* one instanced draw of N leaves gives the image of drawing each leaf separately, with the
  same transforms, through the same renderer (depth kept between the draws);
* a leaf placed off-screen contributes no pixel; moving one leaf changes pixels only near
  its old and new place;
* one blade placed at the render frame's origin covers what the leaf renderer's blade covers
  (the texture's alpha, not the coarse mesh, draws the edge);
* the blade's per-instance light (``plant.vert``, :func:`blade_light`) gives the image of
  ``scene.vert``'s per-vertex lighting of the same triangles; the GPU blur of the ground
  silhouette is the CPU one (:meth:`ShadowTextures.blur`) texel for texel;
* the ground shows the plant's shadow; release frees every GPU object.

GL errors after each test are caught by the conftest's hygiene fixture.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import moderngl
import numpy as np
import numpy.typing as npt
import pytest

from leafstudio.geometry.phyllotaxis import LeafPlacements, Phyllotaxis, Stem, arrange
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel, Petiole
from leafstudio.motion.coherent import plant_poses
from leafstudio.paths import samples_dir
from leafstudio.render import LeafRenderer, OrbitCamera, RenderSettings, plant_gl
from leafstudio.render._scene_gl import GROUND_SHADOW_TEXELS, ShadowTextures
from leafstudio.render.plant_instances import (
    PLANT_TO_RENDER,
    InstanceBuilder,
    instance_matrices,
    plant_blade_mesh,
)
from leafstudio.render.plant_renderer import (
    PlantLeaves,
    PlantRenderer,
    instanced_source,
    plant_camera,
)
from leafstudio.render.shaders import shader_source

MakeFbo = Callable[..., moderngl.Framebuffer]
W, H = 320, 240
BARE = RenderSettings(show_ground=False, transparent_background=True)


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return load_leaf(samples_dir() / "cornus_sample_leaf.json")


@pytest.fixture(scope="module")
def stem() -> Stem:
    return Stem(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 30.0]]), radius_cm=0.3)


@pytest.fixture(scope="module")
def placements(stem: Stem) -> LeafPlacements:
    phyllo = Phyllotaxis(node_count=8, first_node_cm=4.0, last_node_cm=28.0, scale=0.6)
    return arrange(stem, phyllo)


@pytest.fixture(scope="module")
def poses(model: LeafModel, placements: LeafPlacements) -> npt.NDArray[np.float64]:
    seeds = np.arange(len(placements))
    pose = plant_poses(model.motion, placements.attach_cm, seeds, [0.7], frames=placements.frames)
    return np.asarray(pose.transform[0])


@pytest.fixture
def renderer(gl_ctx: moderngl.Context) -> Iterator[PlantRenderer]:
    r = PlantRenderer(gl_ctx, dataclasses.replace(BARE))
    yield r
    r.release()


def _read(fbo: moderngl.Framebuffer) -> npt.NDArray[np.uint8]:
    w, h = fbo.size
    img = np.frombuffer(fbo.read(components=4), dtype=np.uint8).reshape(h, w, 4)
    return img[::-1].copy()


def _subset(model: LeafModel, p: LeafPlacements, idx: npt.ArrayLike) -> PlantLeaves:
    i = np.asarray(idx)
    return PlantLeaves(model, p.attach_cm[i], p.frames[i], p.scale[i])


def _camera(renderer: PlantRenderer) -> OrbitCamera:
    assert renderer.scene is not None
    return plant_camera(renderer.scene, W / H)


# -- the matrices ---------------------------------------------------------------------------


def test_instance_matrices_place_points_as_the_placement_and_pose_say(
    model: LeafModel, placements: LeafPlacements, poses: npt.NDArray[np.float64]
) -> None:
    mats = instance_matrices(placements.attach_cm, placements.frames, placements.scale, poses)
    points = np.asarray(model.outline_cm, dtype=np.float64)[:7]
    for i in (0, 3, len(placements) - 1):
        for p in points:
            posed = (poses[i] @ np.append(p, 1.0))[:3]
            expected = placements.attach_cm[i] + placements.scale[i] * placements.frames[i] @ posed
            got = (mats[i] @ np.append(p, 1.0))[:3]
            np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-9)
    rest = instance_matrices(placements.attach_cm, placements.frames, placements.scale)
    p = points[0]
    expected = placements.attach_cm[2] + placements.scale[2] * placements.frames[2] @ p
    np.testing.assert_allclose((rest[2] @ np.append(p, 1.0))[:3], expected, atol=1e-9)


def test_uploaded_columns_are_the_render_frame_matrices(
    placements: LeafPlacements, poses: npt.NDArray[np.float64]
) -> None:
    args = (placements.attach_cm, placements.frames, placements.scale)
    builder = InstanceBuilder.of(*args, basis=PLANT_TO_RENDER)
    cols = builder.columns(poses)
    assert cols.dtype == np.float32 and cols.shape == (len(placements), 4, 4)
    expected = PLANT_TO_RENDER @ instance_matrices(*args, poses)
    np.testing.assert_allclose(cols.transpose(0, 2, 1), expected, atol=1e-5)
    out = np.zeros_like(cols)
    assert builder.columns(poses, out=out) is out
    with pytest.raises(ValueError, match="poses"):
        builder.columns(poses[:-1])


def test_plant_mesh_is_coarse_and_upward(model: LeafModel) -> None:
    v, n, uv, tris = plant_blade_mesh(model)
    assert len(tris) < len(model.mesh.triangles) / 10
    a, b, c = (v[tris[:, k]] for k in range(3))
    assert np.all(np.cross(b - a, c - a)[:, 1] > 0.0)
    assert np.all((uv >= 0.0) & (uv <= 1.0)) and np.allclose(n, [0.0, 1.0, 0.0])


def test_instanced_source_needs_the_model_uniform() -> None:
    assert "in mat4 u_model;" in instanced_source("scene.vert")
    with pytest.raises(ValueError, match="u_model"):
        instanced_source("flat.vert")


# -- the pictures ---------------------------------------------------------------------------


def test_instanced_image_equals_leaves_drawn_one_by_one(
    renderer: PlantRenderer,
    make_fbo: MakeFbo,
    model: LeafModel,
    placements: LeafPlacements,
    poses: npt.NDArray[np.float64],
) -> None:
    fbo = make_fbo(W, H)
    renderer.set_plant([PlantLeaves.of(model, placements)])
    camera = _camera(renderer)
    renderer.render(fbo, camera, [poses])
    together = _read(fbo)
    assert (together[..., 3] > 0).mean() > 0.02  # the plant is in view

    fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    for i in range(len(placements)):
        renderer.set_plant([_subset(model, placements, [i])])
        renderer.render(fbo, camera, [poses[i : i + 1]], clear=False)
    one_by_one = _read(fbo)
    diff = np.abs(together.astype(int) - one_by_one.astype(int)).max(axis=2)
    assert (diff > 1).mean() < 1e-4, f"{(diff > 1).sum()} pixels differ"


def test_off_screen_leaf_contributes_nothing(
    renderer: PlantRenderer,
    make_fbo: MakeFbo,
    model: LeafModel,
    placements: LeafPlacements,
    poses: npt.NDArray[np.float64],
) -> None:
    fbo = make_fbo(W, H)
    renderer.set_plant([PlantLeaves.of(model, placements)])
    camera = _camera(renderer)
    renderer.render(fbo, camera, [poses])
    base = _read(fbo)
    right = camera.basis()[0]
    far = camera.target_cm + 3.0 * camera.distance_cm * right  # in the near depth, aside
    plant_far = (PLANT_TO_RENDER[:3, :3].T @ far)[None]
    pixel = camera.project(far[None], (W, H))[0]
    assert pixel[0] > 2 * W and -1.0 < pixel[2] < 1.0  # off to the right, within depth
    attach = np.vstack([placements.attach_cm, plant_far])
    frames = np.concatenate([placements.frames, placements.frames[:1]])
    scale = np.append(placements.scale, placements.scale[0])
    renderer.set_plant([PlantLeaves(model, attach, frames, scale)])
    renderer.render(fbo, camera, [np.concatenate([poses, poses[:1]])])
    np.testing.assert_array_equal(_read(fbo), base)


def test_moving_one_leaf_changes_only_pixels_near_it(
    renderer: PlantRenderer,
    make_fbo: MakeFbo,
    model: LeafModel,
    placements: LeafPlacements,
    poses: npt.NDArray[np.float64],
) -> None:
    fbo = make_fbo(W, H)
    renderer.set_plant([PlantLeaves.of(model, placements)])
    camera = _camera(renderer)
    renderer.render(fbo, camera, [poses])
    before = _read(fbo)
    k = 5
    moved = poses.copy()
    moved[k, :3, 3] += [1.5, 0.0, 0.0]  # along the leaf's own X
    renderer.render(fbo, camera, [moved])
    after = _read(fbo)
    changed = np.argwhere(np.abs(before.astype(int) - after.astype(int)).max(axis=2) > 0)
    assert len(changed) > 20  # the leaf did move on screen

    # leaf k's reach, before and after, projected: every changed pixel is inside it
    v, _, _, _ = plant_blade_mesh(model)
    pts = np.vstack([v, model.petiole.centreline_cm])
    args = (
        placements.attach_cm[k : k + 1],
        placements.frames[k : k + 1],
        placements.scale[k : k + 1],
    )
    box: list[npt.NDArray[np.float64]] = []
    for pose in (poses[k : k + 1], moved[k : k + 1]):
        m = (PLANT_TO_RENDER @ instance_matrices(*args, pose))[0]
        box.append(camera.project((np.c_[pts, np.ones(len(pts))] @ m.T)[:, :3], (W, H)))
    proj = np.vstack(box)
    x0, y0 = proj[:, :2].min(axis=0) - 2.0
    x1, y1 = proj[:, :2].max(axis=0) + 2.0
    rows, cols = changed[:, 0] + 0.5, changed[:, 1] + 0.5
    assert np.all((cols >= x0) & (cols <= x1) & (rows >= y0) & (rows <= y1))
    assert (x1 - x0) * (y1 - y0) < 0.25 * W * H  # "near": a small part of the frame


def test_one_leaf_covers_what_the_leaf_renderer_covers(
    gl_ctx: moderngl.Context, renderer: PlantRenderer, make_fbo: MakeFbo, model: LeafModel
) -> None:
    fbo = make_fbo(W, H)
    # the blade alone (the plant view's petiole is coarser by design)
    model = dataclasses.replace(model, petiole=Petiole.absent())
    # frame F = R^T: the leaf's local frame is the render frame, as in LeafRenderer
    frames = PLANT_TO_RENDER[:3, :3].T[None]
    renderer.set_plant([PlantLeaves(model, np.zeros((1, 3)), frames, np.ones(1))])
    camera = OrbitCamera(pitch_deg=80.0).frame_model(model, aspect=W / H)
    renderer.render(fbo, camera, [np.eye(4)[None]])
    plant = _read(fbo)[..., 3] > 127
    leaf = LeafRenderer(gl_ctx, dataclasses.replace(BARE, rigid_petiole=True))
    try:
        leaf.set_model(model)
        leaf.render(fbo, None, camera)
        alone = _read(fbo)[..., 3] > 127
    finally:
        leaf.release()
    iou = (plant & alone).sum() / (plant | alone).sum()
    assert alone.mean() > 0.05 and iou > 0.97, iou


def test_per_instance_light_gives_scene_vert_per_vertex_light(
    gl_ctx: moderngl.Context,
    renderer: PlantRenderer,
    make_fbo: MakeFbo,
    model: LeafModel,
    placements: LeafPlacements,
    poses: npt.NDArray[np.float64],
) -> None:
    fbo = make_fbo(W, H)
    model = dataclasses.replace(model, petiole=Petiole.absent())  # the blade's program only
    renderer.set_plant([PlantLeaves.of(model, placements)])
    camera = _camera(renderer)
    renderer.render(fbo, camera, [poses])
    plant = _read(fbo)
    assert (plant[..., 3] > 0).mean() > 0.02

    # the reference: scene.vert's lighting, per vertex, of the same mesh and matrices
    prog = gl_ctx.program(
        vertex_shader=instanced_source("scene.vert"), fragment_shader=shader_source("leaf.frag")
    )
    v, n, uv, tris = plant_blade_mesh(model)
    args = (placements.attach_cm, placements.frames, placements.scale)
    cols = InstanceBuilder.of(*args, basis=PLANT_TO_RENDER).columns(poses)
    vbo = gl_ctx.buffer(np.hstack([v, n, uv]).astype(np.float32).tobytes())
    ibo = gl_ctx.buffer(tris.astype(np.int32).tobytes())
    inst = gl_ctx.buffer(cols.tobytes())
    vao = gl_ctx.vertex_array(
        prog,
        [(vbo, "3f 3f 2f", "in_position", "in_normal", "in_uv"), (inst, "16f/i", "u_model")],
        index_buffer=ibo,
        index_element_size=4,
    )
    try:
        sun = renderer.settings.sun_unit()
        view_proj = camera.view_projection(W / H)
        plant_gl.set_light_uniforms(prog, renderer.settings, view_proj, camera.eye_cm, sun)
        for name, value in (("u_texture", 0), ("u_rigid", True), ("u_alpha_to_coverage", False)):
            if name in prog:
                prog[name].value = value
        renderer._groups[0].texture.use(0)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        gl_ctx.enable_only(moderngl.DEPTH_TEST)
        vao.render(moderngl.TRIANGLES, vertices=tris.size, instances=len(placements))
        reference = _read(fbo)
    finally:
        for obj in (vao, inst, ibo, vbo, prog):
            obj.release()
    diff = np.abs(plant.astype(int) - reference.astype(int)).max(axis=2)
    assert (diff > 1).mean() < 1e-4, f"{(diff > 1).sum()} pixels differ"


@pytest.mark.parametrize("sigma", [0.0, 0.43, 1.7, 3.0])
def test_gpu_blur_is_the_cpu_blur(gl_ctx: moderngl.Context, sigma: float) -> None:
    owned: list[Any] = []
    shadows = ShadowTextures(gl_ctx, owned)
    blur = plant_gl.GpuBlur(gl_ctx, shadows, owned)
    try:
        size = GROUND_SHADOW_TEXELS
        rng = np.random.default_rng(3)
        cover = np.where(rng.random((size, size)) < 0.05, 255, 0).astype(np.uint8)
        cover[40:120, 30:200] = 255
        shadows.silhouette.write(cover.tobytes())
        images = []
        for run in (shadows.blur, blur.blur):
            run(sigma)
            images.append(np.frombuffer(shadows.blurred.read(alignment=1), dtype=np.uint8))
        np.testing.assert_array_equal(images[1], images[0])
        box = (20, 30, 140, 150)  # the blur of part of the texture: that part, unchanged
        shadows.blurred.write(np.zeros(size * size, dtype=np.uint8).tobytes())
        blur.blur(sigma, box)
        part = np.frombuffer(shadows.blurred.read(alignment=1), dtype=np.uint8)
        full = images[0].reshape(size, size)[30:150, 20:140]
        np.testing.assert_array_equal(part.reshape(size, size)[30:150, 20:140], full)
    finally:
        for obj in reversed(owned):
            obj.release()


def test_ground_shows_the_plant_shadow(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    model: LeafModel,
    placements: LeafPlacements,
    stem: Stem,
) -> None:
    images = []
    for shadow in (False, True):
        with PlantRenderer(gl_ctx, RenderSettings(show_shadow=shadow)) as r:
            r.set_plant([PlantLeaves.of(model, placements)], stem=stem)
            fbo = make_fbo(W, H)
            r.render(fbo, _camera(r))
            images.append(_read(fbo)[..., :3].astype(int))
    darker = (images[0] - images[1]).sum(axis=2) > 30
    assert darker.mean() > 0.005  # the shadow darkens part of the ground
    assert (images[1] - images[0]).sum(axis=2).max() <= 3  # and brightens nothing


def test_release_frees_everything(
    gl_ctx: moderngl.Context, model: LeafModel, placements: LeafPlacements, stem: Stem
) -> None:
    r = PlantRenderer(gl_ctx)
    static = len(r.gpu_objects)
    for _ in range(3):
        r.set_plant([PlantLeaves.of(model, placements)], stem=stem)
    assert r.counts == (len(placements),)
    with pytest.raises(ValueError, match="distinct"):
        r.set_plant([PlantLeaves.of(model, placements)] * 2)
    assert r.counts == (len(placements),)  # the refused call left the plant as it was
    held = len(r.gpu_objects)
    r.set_plant([])
    assert len(r.gpu_objects) == static < held
    r.set_plant([PlantLeaves.of(model, placements)], stem=stem)
    objs = r.gpu_objects
    r.release()
    r.release()
    assert all(_released(o) for o in objs)
    with pytest.raises(RuntimeError):
        r.render(gl_ctx.extra["parking_fbo"], OrbitCamera())


def _released(obj: object) -> bool:
    return type(getattr(obj, "mglo", None)).__name__ == "InvalidObject"


def test_shadow_card_casts_the_blade_meshs_silhouette(
    gl_ctx: moderngl.Context, make_fbo: MakeFbo, model: LeafModel
) -> None:
    """The texture's card, cut by the alpha, covers the pixels the blade mesh covers."""
    from leafstudio.render.plant_groups import ModelGroup, instanced_vao
    from leafstudio.render.plant_instances import plant_shadow_card

    one = PlantLeaves(model, np.zeros((1, 3)), np.eye(3)[None], np.ones(1))
    with PlantRenderer(gl_ctx, dataclasses.replace(BARE)) as r:
        group = ModelGroup(gl_ctx, r._programs, r.settings, None, one)
        prog = r._programs[1]  # the shadow pass's program
        ident = gl_ctx.buffer(np.eye(4, dtype="f4").tobytes())
        v, _, uv, tris = plant_blade_mesh(model)
        cv, _, cuv, ctris = plant_shadow_card(model)
        lo = np.minimum(v.min(axis=0), cv.min(axis=0))
        hi = np.maximum(v.max(axis=0), cv.max(axis=0))
        # Looking down -Y: leaf x -> clip x, leaf z -> clip y, every leaf point in view.
        proj = np.zeros((4, 4))
        proj[0, 0], proj[0, 3] = 2 / (hi[0] - lo[0]), -(hi[0] + lo[0]) / (hi[0] - lo[0])
        proj[1, 2], proj[1, 3] = 2 / (hi[2] - lo[2]), -(hi[2] + lo[2]) / (hi[2] - lo[2])
        proj[3, 3] = 1.0
        covers = []
        objects: list[Any] = [ident]
        try:
            for verts, tex, tri in ((v, uv, tris), (cv, cuv, ctris)):
                vbo = gl_ctx.buffer(np.hstack([verts, tex]).astype("f4").tobytes())
                ibo = gl_ctx.buffer(np.asarray(tri, "i4").tobytes())
                vao = instanced_vao(
                    gl_ctx, prog, vbo, [("in_position", 3), ("in_uv", 2)], ident, ibo
                )
                objects += [vao, ibo, vbo]
                fbo = make_fbo(400, 400)
                fbo.use()
                fbo.clear(0.0, 0.0, 0.0, 0.0)
                gl_ctx.disable(moderngl.DEPTH_TEST)
                r._programs[1]["u_view_proj"].write(np.ascontiguousarray(proj.T, "f4").tobytes())
                group.texture.use(0)
                vao.render(moderngl.TRIANGLES, vertices=int(np.size(tri)))
                covers.append(_read(fbo)[..., 0] > 127)
        finally:
            for obj in reversed(objects):
                obj.release()
            group.release()
    mesh, card = covers
    assert mesh.mean() > 0.1  # the leaf fills a good part of the view
    rows, cols = np.nonzero(mesh | card)
    px_cm = (hi - lo)[[0, 2]] / 400.0  # one screen pixel, leaf x and z
    z_cm = hi[2] - (rows + 0.5) * px_cm[1]
    blade = z_cm > np.asarray(model.outline_cm)[:, 2].min() + 2.0 * px_cm[1]
    only_mesh = (mesh & ~card)[rows, cols]
    only_card = (card & ~mesh)[rows, cols]
    # On the blade the card adds nothing, and misses under 2 % of the mesh's pixels: those
    # by the texture's edge, where the mesh's skirt reads clamped texture coordinates.
    assert not np.any(only_card & blade)
    assert only_mesh.sum() < 0.02 * mesh.sum()
    # Below the blade the card casts the scan's petiole, which the mesh leaves out.
    assert only_card.sum() > 0.01 * mesh.sum()
