"""The bending blade on real GL: rigid pixels unchanged, the bend seen and lit, the shadow too.

* deformation off (no weights, all-zero weights, ``DeformParams.rigid()``'s weights) draws
  exactly the rigid renderer's pixels, bit for bit, with and without MSAA;
* a bent blade covers other pixels than the flat one, where the CPU projection of the
  deformed outline says (IoU);
* the shading follows the normals: under a sun from the blade's tip side, curling the tip
  up (+Y) and drooping it down light the tip region differently, and in opposite senses;
* the shadow pass deforms as the colour pass does (the ground's shadow moves);
* weights without uploaded fields are refused.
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

from leafstudio.geometry.deform import blade_frame_of, mode_fields
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel, Petiole
from leafstudio.motion.deform_params import DeformParams, deform_weights
from leafstudio.paths import samples_dir
from leafstudio.render import LeafRenderer, OrbitCamera, RenderSettings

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
    w, h = fbo.size
    if fbo.samples:
        resolved = make_fbo(w, h)
        ctx.copy_framebuffer(dst=resolved, src=fbo)
        fbo = resolved
    data = np.frombuffer(fbo.read(components=4, alignment=1), dtype=np.uint8)
    return data.reshape(h, w, 4)[::-1].copy()


def _bend(theta: float) -> npt.NDArray[np.float64]:
    """Weights of a pure midrib bend of `theta` radians (second order included)."""
    return np.array([theta, theta * theta, 0.0, 0.0, 0.0, 0.0])


def _frame(
    renderer: LeafRenderer,
    fbo: moderngl.Framebuffer,
    camera: OrbitCamera,
    ctx: moderngl.Context,
    make_fbo: MakeFbo,
    weights: Any = None,
) -> npt.NDArray[Any]:
    renderer.render(fbo, None, camera, deform_weights=weights)
    return _read(fbo, ctx, make_fbo)


@pytest.mark.parametrize("samples", [0, 4])
def test_deformation_off_draws_the_rigid_pixels_bit_for_bit(
    model: LeafModel, gl_ctx: moderngl.Context, make_fbo: MakeFbo, samples: int
) -> None:
    fbo = make_fbo(W, H, samples=min(samples, gl_ctx.max_samples))
    camera = OrbitCamera().frame_model(model, aspect=W / H)
    with LeafRenderer(gl_ctx) as rigid, LeafRenderer(gl_ctx) as living:
        rigid.set_model(model)
        living.set_model(model, deform=DeformParams())
        expected = _frame(rigid, fbo, camera, gl_ctx, make_fbo)
        off = deform_weights(DeformParams.rigid(), np.array(1.7))
        for weights in (None, np.zeros(6), off):
            got = _frame(living, fbo, camera, gl_ctx, make_fbo, weights)
            assert np.array_equal(got, expected)
        # ... and the rigid renderer drawing after a bent frame is back to the same pixels
        _frame(living, fbo, camera, gl_ctx, make_fbo, _bend(0.4))
        assert np.array_equal(_frame(living, fbo, camera, gl_ctx, make_fbo), expected)


def _deformed_mesh_mask(
    model: LeafModel, weights: npt.NDArray[np.float64], camera: OrbitCamera
) -> npt.NDArray[np.bool_]:
    """The deformed blade mesh (CPU fields), its triangles projected and filled."""
    frame = blade_frame_of(model)
    rest = np.asarray(model.mesh.vertices_cm, dtype=np.float64)
    fields = mode_fields(frame, rest, DeformParams().flutter_wavelength_cm)
    moved = rest + np.einsum("k,kvc->vc", weights, fields)
    xy = camera.project(moved, (W, H))[:, :2] - 0.5
    image = Image.new("L", (W, H), 0)
    draw = ImageDraw.Draw(image)
    for tri in np.asarray(model.mesh.triangles):
        draw.polygon([(float(xy[i, 0]), float(xy[i, 1])) for i in tri], fill=1)
    return np.asarray(image, dtype=bool)


def _iou(a: npt.NDArray[np.bool_], b: npt.NDArray[np.bool_]) -> float:
    return float((a & b).sum() / max((a | b).sum(), 1))


def test_a_bent_blade_covers_where_its_deformed_outline_projects(
    model: LeafModel, renderer: LeafRenderer, gl_ctx: moderngl.Context, make_fbo: MakeFbo
) -> None:
    renderer.settings = RenderSettings(transparent_background=True)
    renderer.set_model(dataclasses.replace(model, petiole=Petiole.absent()), deform=DeformParams())
    fbo = make_fbo(W, H)
    # From the side and a little above, so that the bend moves the blade across the image.
    camera = OrbitCamera(yaw_deg=-90.0, pitch_deg=20.0).frame_model(model, aspect=W / H)
    bent_w = _bend(0.6)
    flat = _frame(renderer, fbo, camera, gl_ctx, make_fbo)[..., 3] > 0
    bent = _frame(renderer, fbo, camera, gl_ctx, make_fbo, bent_w)[..., 3] > 0
    assert _iou(flat, bent) < 0.9  # the bend is seen
    expected = _deformed_mesh_mask(model, bent_w, camera)
    assert _iou(bent, expected) > _iou(flat, expected) + 0.05
    assert _iou(bent, expected) > 0.9


def _tip_region(model: LeafModel, camera: OrbitCamera) -> npt.NDArray[np.bool_]:
    """Pixels of the flat blade's far half (u > L / 2), where the bend tilts the surface."""
    frame = blade_frame_of(model)
    outline = np.asarray(model.outline_cm, dtype=np.float64)
    u = (outline - frame.junction_cm) @ frame.axis
    keep = outline[u > 0.5 * frame.length_cm]
    xy = camera.project(keep, (W, H))[:, :2] - 0.5
    image = Image.new("L", (W, H), 0)
    ImageDraw.Draw(image).polygon([(float(x), float(y)) for x, y in xy], fill=1)
    return np.asarray(image, dtype=bool)


def test_shading_follows_the_bend_and_its_sign(
    model: LeafModel, renderer: LeafRenderer, gl_ctx: moderngl.Context, make_fbo: MakeFbo
) -> None:
    # A low sun ahead of the tip (along the midrib). Curling the tip up (+Y) tilts the far
    # half's normal back towards the petiole, away from the sun; drooping it tilts it
    # towards the sun. Seen from straight above, the tip region barely moves.
    frame = blade_frame_of(model)
    sun = tuple(float(c) for c in 2.0 * frame.axis + np.array([0.0, 1.0, 0.0]))
    renderer.settings = RenderSettings(show_ground=False, sun_direction=sun, translucency=0.0)
    renderer.set_model(model, deform=DeformParams())
    fbo = make_fbo(W, H)
    camera = OrbitCamera(yaw_deg=0.0, pitch_deg=89.0).frame_model(model, aspect=W / H)
    region = _tip_region(model, camera)
    flat = _frame(renderer, fbo, camera, gl_ctx, make_fbo)
    up = _frame(renderer, fbo, camera, gl_ctx, make_fbo, _bend(0.5))
    down = _frame(renderer, fbo, camera, gl_ctx, make_fbo, _bend(-0.5))
    both = region & (flat[..., 3] > 0) & (up[..., 3] > 0) & (down[..., 3] > 0)
    assert both.sum() > 500

    def luma(image: npt.NDArray[Any]) -> float:
        rgb = image[..., :3].astype(np.float64)
        return float((rgb @ np.array([0.2126, 0.7152, 0.0722]))[both].mean())

    assert luma(down) > luma(flat) + 2.0 > luma(up) + 4.0


def test_the_shadow_pass_deforms_as_the_colour_pass(
    model: LeafModel, renderer: LeafRenderer, gl_ctx: moderngl.Context, make_fbo: MakeFbo
) -> None:
    renderer.set_model(model, deform=DeformParams())
    fbo = make_fbo(W, H)
    camera = OrbitCamera().frame_model(model, aspect=W / H)
    renderer.render(fbo, None, camera)
    flat_shadow = renderer._shadows.silhouette.read(alignment=1)
    renderer.render(fbo, None, camera, deform_weights=_bend(0.6))
    bent_shadow = np.frombuffer(renderer._shadows.silhouette.read(alignment=1), np.uint8) > 0
    flat = np.frombuffer(flat_shadow, np.uint8) > 0
    assert bent_shadow.sum() > 100
    assert _iou(flat, bent_shadow) < 0.97


def test_weights_need_uploaded_fields_and_six_finite_numbers(
    model: LeafModel, renderer: LeafRenderer, make_fbo: MakeFbo
) -> None:
    renderer.set_model(model)
    fbo = make_fbo(W, H)
    camera = OrbitCamera().frame_model(model, aspect=W / H)
    renderer.render(fbo, None, camera, deform_weights=np.zeros(6))  # zero: rigid, fine
    with pytest.raises(ValueError, match="deform_weights"):
        renderer.render(fbo, None, camera, deform_weights=_bend(0.2))
    renderer.set_model(model, deform=DeformParams())
    with pytest.raises(ValueError, match="deform_weights"):
        renderer.render(fbo, None, camera, deform_weights=[0.1, np.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="deform_weights"):
        renderer.render(fbo, None, camera, deform_weights=[0.1, 0.0])
