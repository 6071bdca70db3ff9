"""The leaf renderer draws what the model says, where the camera says, without leaking.

* the silhouette of the posed leaf matches the outline and petiole projected on the CPU
  with the same camera matrices (IoU >= 0.95, five poses);
* the texture is right side up and not mirrored;
* the underside looks different from the top: paler and less saturated;
* the bent petiole's base stays put while the blade moves; the paper's rigid petiole
  moves its base with the shifts;
* MSAA anti-aliases the blade's cut-out edge (alpha-to-coverage);
* 200 model reloads leave the number of live GPU objects unchanged.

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
from PIL import Image, ImageDraw

from leafstudio.geometry.mesh import petiole_tube
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel
from leafstudio.motion import leaf_pose
from leafstudio.paths import samples_dir
from leafstudio.render import LeafRenderer, OrbitCamera, RenderSettings
from leafstudio.render.renderer import capped_texture

MakeFbo = Callable[..., moderngl.Framebuffer]
W, H = 480, 270


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return load_leaf(samples_dir() / "cornus_sample_leaf.json")


@pytest.fixture
def renderer(gl_ctx: moderngl.Context) -> Iterator[LeafRenderer]:
    r = LeafRenderer(gl_ctx)
    yield r
    r.release()


def _read(fbo: moderngl.Framebuffer, ctx: moderngl.Context, make_fbo: MakeFbo) -> npt.NDArray[Any]:
    """RGBA, top row first; a multisampled framebuffer is resolved first."""
    w, h = fbo.size
    if fbo.samples:
        resolved = make_fbo(w, h)
        ctx.copy_framebuffer(dst=resolved, src=fbo)
        fbo = resolved
    data = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8)
    return data.reshape(h, w, 4)[::-1]


def _smoothstep(s: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _expected_mask(model: LeafModel, m: npt.NDArray[Any], camera: OrbitCamera) -> npt.NDArray[Any]:
    """The posed outline and bent petiole, projected with the camera and filled by Pillow."""
    image = Image.new("L", (W, H), 0)
    draw = ImageDraw.Draw(image)

    def project(points: npt.NDArray[Any]) -> list[tuple[float, float]]:
        xy = camera.project(points, (W, H))[:, :2] - 0.5  # Pillow: pixel centres at integers
        return [(float(x), float(y)) for x, y in xy]

    blade = model.outline_cm @ m[:3, :3].T + m[:3, 3]
    draw.polygon(project(blade), fill=1)
    pet = model.petiole
    stacks, slices = 48, 16
    v, _, tris = petiole_tube(
        pet.centreline_cm, pet.base_radius_cm, pet.top_radius_cm, slices, stacks
    )
    s = np.repeat(np.arange(stacks + 1) / stacks, slices)
    w = _smoothstep(s)[:, None]
    bent = (1.0 - w) * v + w * (v @ m[:3, :3].T + m[:3, 3])  # the bend the renderer promises
    for tri in tris:
        draw.polygon(project(bent[tri]), fill=1)
    return np.asarray(image, dtype=bool)


@pytest.mark.parametrize("t_s", [0.0, 0.9, 2.3, 4.1, 7.7])
def test_silhouette_matches_the_projected_outline(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    renderer: LeafRenderer,
    model: LeafModel,
    t_s: float,
) -> None:
    # Stronger motion than the default breeze, so the five poses really differ.
    motion = model.motion.with_changes(
        max_angle_x_rad=0.35, max_angle_y_rad=0.45, max_roll_rad=0.3, max_shift_y_cm=0.8
    )
    leaf = dataclasses.replace(model, motion=motion)
    renderer.settings = RenderSettings(transparent_background=True)
    renderer.set_model(leaf)
    camera = OrbitCamera(yaw_deg=-60.0, pitch_deg=40.0).frame_model(leaf, aspect=W / H)
    m = leaf_pose(motion, t_s).transform
    fbo = make_fbo(W, H)
    renderer.render(fbo, m, camera)
    rendered = _read(fbo, gl_ctx, make_fbo)[..., 3] > 127
    expected = _expected_mask(leaf, m, camera)
    iou = (rendered & expected).sum() / (rendered | expected).sum()
    assert rendered.sum() > 0.05 * W * H, "the leaf should fill a good part of the frame"
    assert iou >= 0.95, f"IoU {iou:.3f} at t = {t_s}"


def test_texture_is_right_side_up_and_not_mirrored(
    gl_ctx: moderngl.Context, make_fbo: MakeFbo, renderer: LeafRenderer, model: LeafModel
) -> None:
    # Colour the texture by quadrant: first rows red, last rows blue; first columns get
    # green added. Then each visible leaf point must show its own quadrant's colour.
    tex = np.array(model.texture_rgba)
    h, w = tex.shape[:2]
    tex[..., :3] = 0
    tex[: h // 2, :, 0] = 255
    tex[h // 2 :, :, 2] = 255
    tex[:, : w // 2, 1] = 255
    leaf = dataclasses.replace(model, texture_rgba=tex)
    renderer.settings = RenderSettings(transparent_background=True)
    renderer.set_model(leaf)
    camera = OrbitCamera(yaw_deg=-90.0, pitch_deg=90.0).frame_model(leaf, aspect=W / H)
    fbo = make_fbo(W, H)
    renderer.render(fbo, None, camera)
    image = _read(fbo, gl_ctx, make_fbo).astype(int)

    # Sample mesh vertices well inside the blade; their texels' quadrant is known.
    rc = leaf.frame.to_image_px(leaf.mesh.vertices_cm) - np.array(leaf.texture_origin_px)
    xy = camera.project(leaf.mesh.vertices_cm, (W, H))
    checked = 0
    for (row, col), (x, y, _) in zip(rc, xy, strict=True):
        if min(abs(row - h / 2), abs(col - w / 2)) < 15:
            continue  # too near a quadrant border
        px = image[int(y), int(x)]
        if px[3] < 255:
            continue  # an edge pixel
        want_red = row < h / 2
        want_green = col < w / 2
        assert (px[0] > px[2]) == want_red, f"texel row {row:.0f} drew {px}"
        assert (px[1] > 96) == want_green, f"texel col {col:.0f} drew {px}"
        checked += 1
    assert checked > 200


def _leaf_pixels(rgba: npt.NDArray[Any]) -> npt.NDArray[np.float64]:
    return rgba[rgba[..., 3] > 250][:, :3].astype(np.float64) / 255.0


def _saturation(rgb: npt.NDArray[np.float64]) -> float:
    return float(np.mean(rgb.max(axis=1) - rgb.min(axis=1)))


@pytest.mark.parametrize("lighting", ["default", "symmetric"])
def test_underside_is_paler_than_the_top(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    renderer: LeafRenderer,
    model: LeafModel,
    lighting: str,
) -> None:
    settings = RenderSettings(transparent_background=True)
    if lighting == "symmetric":
        # The same light on both faces: the sun edge-on, the same ambient above and below.
        # What differs is then the underside's own colour only.
        settings.sun_direction = (1.0, 0.0, 0.0)
        settings.bounce_rgb = settings.sky_rgb
    renderer.settings = settings
    renderer.set_model(model)
    means = {}
    sats = {}
    for side, pitch in (("top", 89.0), ("under", -89.0)):
        camera = OrbitCamera(yaw_deg=-90.0, pitch_deg=pitch).frame_model(model, aspect=W / H)
        fbo = make_fbo(W, H)
        renderer.render(fbo, None, camera)
        pixels = _leaf_pixels(_read(fbo, gl_ctx, make_fbo))
        assert len(pixels) > 0.05 * W * H
        means[side] = pixels.mean(axis=0)
        sats[side] = _saturation(pixels)
    assert np.abs(means["top"] - means["under"]).max() > 0.03, means
    if lighting == "symmetric":
        luma = np.array([0.2126, 0.7152, 0.0722])
        assert means["under"] @ luma > means["top"] @ luma + 0.03, means
        assert sats["under"] < sats["top"], sats


def _motion_with_shifts(model: LeafModel) -> LeafModel:
    motion = model.motion.with_changes(
        max_angle_x_rad=0.3, max_angle_y_rad=0.35, max_shift_x_cm=0.6, max_shift_y_cm=0.6
    )
    return dataclasses.replace(model, motion=motion)


def _frames(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    renderer: LeafRenderer,
    leaf: LeafModel,
    camera: OrbitCamera,
    rigid: bool,
) -> list[npt.NDArray[Any]]:
    renderer.settings = RenderSettings(transparent_background=True, rigid_petiole=rigid)
    renderer.set_model(leaf)
    transforms = leaf_pose(leaf.motion, np.arange(100) / 10.0).transform
    fbo = make_fbo(W, H)
    frames = []
    for m in transforms:
        renderer.render(fbo, m, camera)
        frames.append(_read(fbo, gl_ctx, make_fbo).copy())
    return frames


def test_bent_petiole_keeps_its_base_while_the_blade_moves(
    gl_ctx: moderngl.Context, make_fbo: MakeFbo, renderer: LeafRenderer, model: LeafModel
) -> None:
    leaf = _motion_with_shifts(model)
    camera = OrbitCamera(yaw_deg=-90.0, pitch_deg=60.0).frame_model(leaf, aspect=W / H)
    # The base's pixels: around the centreline point one tube diameter from the free end
    # (the end itself is the tube's silhouette edge).
    line = leaf.petiole.centreline_cm
    step = np.linalg.norm(np.diff(line, axis=0), axis=1).cumsum()
    near_base = line[1 + int(np.searchsorted(step, 2.0 * leaf.petiole.base_radius_cm))]
    bx, by, _ = camera.project(near_base[None, :], (W, H))[0]
    window = (slice(int(by) - 1, int(by) + 2), slice(int(bx) - 1, int(bx) + 2))

    bent = _frames(gl_ctx, make_fbo, renderer, leaf, camera, rigid=False)
    base = np.stack([f[window].astype(int) for f in bent])
    assert base[..., 3].min() == 255, "the base window should lie on the petiole"
    assert np.abs(base - base[0]).max() <= 6, "the petiole's base moved"

    # The blade does move: its tip half's centroid travels many pixels.
    tip = camera.project(leaf.mesh.vertices_cm, (W, H))[:, 0].max()
    cols = np.arange(W)
    centroids = []
    for f in bent:
        mask = (f[..., 3] > 127) & (cols[None, :] > (bx + tip) / 2)
        ys, xs = np.nonzero(mask)
        centroids.append((xs.mean(), ys.mean()))
    travel = np.ptp(np.array(centroids), axis=0)
    assert travel.max() > 10.0, f"blade centroid range {travel} px"

    rigid = _frames(gl_ctx, make_fbo, renderer, leaf, camera, rigid=True)
    base_rigid = np.stack([f[window].astype(int) for f in rigid])
    assert np.abs(base_rigid - base_rigid[0]).max() > 60, "the rigid petiole's base should move"


@pytest.mark.parametrize("samples", [0, 4])
def test_msaa_antialiases_the_cut_out_edge(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    renderer: LeafRenderer,
    model: LeafModel,
    samples: int,
) -> None:
    renderer.settings = RenderSettings(transparent_background=True)
    renderer.set_model(model)
    camera = OrbitCamera().frame_model(model, aspect=W / H)
    fbo = make_fbo(W, H, samples=samples)
    renderer.render(fbo, None, camera)
    alpha = _read(fbo, gl_ctx, make_fbo)[..., 3]
    partial = ((alpha > 0) & (alpha < 255)).sum()
    if samples == 0:
        assert partial == 0, "without MSAA the alpha test gives hard edges"
    else:
        covered = (alpha == 255).sum()
        # The edge is anti-aliased: intermediate coverage along most of the perimeter.
        assert partial > 0.5 * np.sqrt(covered) * 4, f"{partial} partial pixels"


def test_scene_with_ground_and_shadow(
    gl_ctx: moderngl.Context, make_fbo: MakeFbo, renderer: LeafRenderer, model: LeafModel
) -> None:
    renderer.set_model(model)
    camera = OrbitCamera(yaw_deg=-90.0, pitch_deg=89.0).frame_model(model, aspect=W / H)
    shadowed = make_fbo(W, H)
    renderer.render(shadowed, None, camera)
    renderer.settings.show_shadow = False
    plain = make_fbo(W, H)
    renderer.render(plain, None, camera)
    a = _read(shadowed, gl_ctx, make_fbo).astype(int)
    b = _read(plain, gl_ctx, make_fbo).astype(int)
    assert (a[..., 3] == 255).all(), "an opaque picture"
    darker = (b[..., :3].sum(-1) - a[..., :3].sum(-1)) > 30
    assert darker.sum() > 0.02 * W * H, "the shadow should darken the ground"
    # From below the ground the leaf is still visible (the ground is not drawn).
    camera.orbit(0.0, -150.0)
    under = make_fbo(W, H)
    renderer.render(under, None, camera)
    c = _read(under, gl_ctx, make_fbo)
    background = np.round(np.array(renderer.settings.background_srgb) * 255)
    assert (np.abs(c[..., :3] - background).max(-1) > 20).sum() > 0.05 * W * H


@pytest.mark.slow
def test_gpu_objects_do_not_grow_over_200_reloads(
    gl_ctx: moderngl.Context,
    make_fbo: MakeFbo,
    model: LeafModel,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    fbo = make_fbo(64, 36)  # the test's own, made before counting starts
    created: list[Any] = []
    for name in (
        "buffer",
        "texture",
        "depth_texture",
        "renderbuffer",
        "depth_renderbuffer",
        "framebuffer",
        "vertex_array",
        "program",
    ):
        original = getattr(gl_ctx, name)

        def counting(*args: Any, _original: Any = original, **kwargs: Any) -> Any:
            obj = _original(*args, **kwargs)
            created.append(obj)
            return obj

        monkeypatch.setattr(gl_ctx, name, counting)

    def alive() -> int:
        return sum(type(o.mglo).__name__ != "InvalidObject" for o in created)

    no_petiole = dataclasses.replace(model, petiole=type(model.petiole).absent())
    renderer = LeafRenderer(gl_ctx)
    camera = OrbitCamera().frame_model(model, aspect=64 / 36)
    try:
        renderer.set_model(model)
        renderer.render(fbo, None, camera)
        baseline_alive = alive()
        baseline_held = len(renderer.gpu_objects)
        for i in range(200):
            renderer.set_model(no_petiole if i % 3 == 1 else model)
            if i % 20 == 0:
                renderer.render(fbo, None, camera)
        renderer.set_model(model)
        renderer.render(fbo, None, camera)
        assert len(renderer.gpu_objects) == baseline_held
        assert alive() == baseline_alive
        assert len(created) > 200 * 5, "the reloads should really create objects"
    finally:
        renderer.release()
    assert alive() == 0, "release() frees everything the renderer made"


def test_render_rejects_a_pose_of_many_times(
    make_fbo: MakeFbo, renderer: LeafRenderer, model: LeafModel
) -> None:
    renderer.set_model(model)
    camera = OrbitCamera().frame_model(model)
    with pytest.raises(ValueError, match="4x4"):
        renderer.render(make_fbo(32, 18), leaf_pose(model.motion, [0.0, 1.0]), camera)


def test_capped_texture_box_reduces_by_an_integer_factor() -> None:
    from leafstudio.render.renderer import capped_texture

    rng = np.random.default_rng(2)
    rgba = rng.integers(0, 256, size=(3000, 1200, 4), dtype=np.uint8)
    reduced = capped_texture(rgba, 2048)
    assert reduced.shape == (1500, 600, 4) and reduced.dtype == np.uint8
    # Each texel is its 2 x 2 box: alpha the plain mean, colour the alpha-weighted mean (so
    # transparent texels lend the edge none of their colour).
    box = rgba[:2, :2].reshape(4, 4).astype(np.float64)
    alpha = box[:, 3]
    np.testing.assert_allclose(reduced[0, 0, 3], alpha.mean(), atol=0.51)
    colour = (box[:, :3] * alpha[:, None]).sum(axis=0) / alpha.sum()
    np.testing.assert_allclose(reduced[0, 0, :3], colour, atol=1.0)  # 8-bit premultiplied
    assert capped_texture(rgba, 0).shape == rgba.shape
    assert capped_texture(rgba, 3000).shape == rgba.shape


def test_a_rebuilt_leaf_with_the_same_texture_array_keeps_its_gl_texture(
    renderer: LeafRenderer, model: LeafModel
) -> None:
    """A rebuild that moved a landmark gives a new model with the very texture array the
    window holds: nothing is uploaded again; another array is uploaded."""
    rgba = capped_texture(model.texture_rgba, 256)

    held: list[Any] = []  # (holding them: an id is never reused for another texture)

    def textures() -> set[int]:
        found = [o for o in renderer.gpu_objects if isinstance(o, moderngl.Texture)]
        held.extend(found)
        return {id(o) for o in found}

    renderer.set_model(model, texture_rgba=rgba)
    first = textures()
    moved = dataclasses.replace(model, measurements=model.measurements)
    renderer.set_model(moved, texture_rgba=rgba)
    assert renderer.model is moved
    assert textures() == first  # not one texture made or released
    renderer.set_model(moved, texture_rgba=rgba.copy())  # equal pixels, another array
    third = textures()
    assert len(third - first) == 1 and len(first - third) == 1  # the blade's, uploaded again
