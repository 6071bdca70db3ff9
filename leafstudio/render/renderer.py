"""Draw a leaf model in any pose: textured blade, bending petiole, ground and soft shadow.

:class:`LeafRenderer` owns the GPU side of one :class:`~leafstudio.model.LeafModel` on one
moderngl context, and draws it into whatever framebuffer it is given (an offscreen MSAA
framebuffer, Qt's widget framebuffer wrapped by ``ctx.detect_framebuffer``, ...). It imports
no Qt.

The picture (paper section 1 and 2.2, as docs/leaf-model.md's conventions read them):

* The blade is the model's triangulated outline textured with the scan; the scan's alpha
  (the tissue mask) cuts out the true edge, holes and teeth: ``discard`` below 0.5 without
  MSAA, alpha-to-coverage with a sharpened alpha when the framebuffer is multisampled.
  Both sides are drawn; the underside is lit with the flipped normal and tinted paler, and
  light from behind shines through a little (``shaders/scene.vert``, ``shaders/leaf.frag``).
* The petiole is the paper's ``gluCylinder`` bent along its centreline. Its base stays
  fixed and its top follows the blade (``shaders/scene.vert``); with
  ``RenderSettings.rigid_petiole`` it moves with the blade's single matrix as in the paper.
* The blade bends (``docs/motion-beyond.md``): with ``set_model(model, deform=...)`` the six
  mode fields D_k and normal fields N_k ride as vertex attributes (the petiole gets the
  blade's, so the blade stays on it) and ``render(..., deform_weights=w)`` passes the six
  weights w_k(t) as uniforms; the vertex shader adds ``sum w_k D_k`` before the pose and
  lights with ``normalize(n0 + sum w_k N_k)``, and the shadow pass deforms alike. With no
  weights (or all zero) the rigid programs draw: today's pixels exactly.
* One directional sun and a sky/ground hemisphere light the scene (per vertex: the rigid
  blade is flat and the sun directional); a ground plane below the leaf catches its soft shadow
  (the silhouette projected along the sun and blurred), so the flap (eq. 10) reads in
  depth.

Every GPU object is created and released explicitly (the session's contexts use
``gc_mode=None``): :meth:`LeafRenderer.set_model` releases the previous model's objects,
:meth:`LeafRenderer.release` everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.drawn import blade_as_drawn, petiole_as_drawn, petiole_uv
from leafstudio.model import LeafModel
from leafstudio.motion import LeafPose
from leafstudio.motion.deform_params import DeformParams, DeformWeights
from leafstudio.render._deform_gl import deform_fields, leaf_draws, weights_vector
from leafstudio.render._scene_gl import (
    GAMMA,
    GL_SAMPLE_ALPHA_TO_COVERAGE,
    GL_SAMPLE_ALPHA_TO_ONE,
    GROUND_SHADOW_TEXELS,
    Mesh,
    ScenePrograms,
    ShadowTextures,
    blade_texture,
    capped_texture,
    ground_vertices,
    linear_to_srgb,
    pose_matrix,
    set_uniform,
    srgb_to_linear,
)
from leafstudio.render.camera import OrbitCamera, bounding_sphere, motion_envelope_cm

__all__ = [
    "GROUND_SHADOW_TEXELS",
    "LeafRenderer",
    "RenderSettings",
    "Scene",
    "capped_texture",
    "linear_to_srgb",
    "srgb_to_linear",
]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]


@dataclass
class RenderSettings:
    """What the renderer draws and how the scene is lit; change fields between frames.

    Parameters
    ----------
    rigid_petiole : bool
        False (default): the petiole bends, its base fixed and its top on the blade.
        True: the paper's motion, the petiole moving with the blade under one matrix.
    show_ground : bool
        Draw the ground plane (with the shadow when `show_shadow`).
    show_shadow : bool
        The leaf's shadow on the ground.
    transparent_background : bool
        Clear to transparent black instead of `background_srgb` (and draw no ground):
        the leaf alone, its alpha its coverage, for compositing or masks.
    background_srgb : tuple of float
        The backdrop the ground fades into.
    ground_srgb : tuple of float
        The ground's colour (a pale, matte surface, so the shadow reads).
    sun_direction : tuple of float
        Towards the sun, rest frame (+Y up); normalised when used.
    sun_rgb : tuple of float
        The sun's linear radiance.
    sky_rgb, bounce_rgb : tuple of float
        Linear ambient light from above (sky) and from below (light off the ground).
    translucency : float
        Fraction of the sun transmitted through the blade when it is behind it.
    underside_saturation : float
        The underside's colour is its top texture's, desaturated to this fraction.
    underside_lift : float
        ... and brightened by this factor (in linear light).
    shadow_softness_cm : float
        Width of the shadow's penumbra on the ground (its blur).
    shadow_strength : float
        How much of the sun the leaf blocks in the umbra (1 = all; a leaf lets some through).
    sky_occlusion : float
        How much of the sky light the leaf hides from the ground in its umbra.
    ground_gap : float
        Height of the leaf's lowest reach above the ground, as a fraction of the radius of
        its motion envelope.
    max_texture_px : int
        Longest side of the blade texture uploaded (0: the model's full resolution). Larger
        textures are box-reduced by an integer factor first: an interactive view shows a
        leaf a few hundred pixels tall, and software GL builds mipmaps of a 3000-pixel
        texture in ~0.1 s.
    """

    rigid_petiole: bool = False
    show_ground: bool = True
    show_shadow: bool = True
    transparent_background: bool = False
    background_srgb: tuple[float, float, float] = (0.84, 0.88, 0.90)
    ground_srgb: tuple[float, float, float] = (0.80, 0.78, 0.73)
    sun_direction: tuple[float, float, float] = (-0.25, 1.0, -0.55)
    sun_rgb: tuple[float, float, float] = (0.98, 0.95, 0.88)
    sky_rgb: tuple[float, float, float] = (0.34, 0.37, 0.42)
    bounce_rgb: tuple[float, float, float] = (0.24, 0.23, 0.19)
    translucency: float = 0.5
    underside_saturation: float = 0.45
    underside_lift: float = 2.0
    shadow_softness_cm: float = 0.3
    shadow_strength: float = 0.7
    sky_occlusion: float = 0.2
    ground_gap: float = 0.25
    max_texture_px: int = 0

    def sun_unit(self) -> F64:
        """`sun_direction` normalised (straight up if it is zero)."""
        d = np.asarray(self.sun_direction, dtype=np.float64)
        n = float(np.linalg.norm(d))
        return d / n if n > 0.0 and math.isfinite(n) else np.array([0.0, 1.0, 0.0])


@dataclass(frozen=True)
class Scene:
    """Where the renderer puts the ground and the leaf's shadow for one model.

    Attributes
    ----------
    centre_cm : ndarray, shape (3,)
        Centre of the bounding sphere of the leaf's motion envelope.
    radius_cm : float
        Its radius.
    ground_y_cm : float
        Height of the ground plane.
    """

    centre_cm: F64
    radius_cm: float
    ground_y_cm: float

    @classmethod
    def for_model(cls, model: LeafModel, settings: RenderSettings) -> Scene:
        """The scene around `model`'s motion envelope (see :func:`motion_envelope_cm`)."""
        points = motion_envelope_cm(model)
        centre, radius = bounding_sphere(points)
        ground = float(points[:, 1].min()) - settings.ground_gap * radius
        return cls(centre, radius, ground)

    def ground_shadow_region(self, sun_unit: F64) -> tuple[float, float, float, float]:
        """``(x0, z0, width, depth)`` of the ground that the leaf's shadow can fall on.

        The envelope sphere's shadow along the sun onto the ground plane: an ellipse
        ``R / sun_y`` long in the sun's azimuth, ``R`` across; this is its bounding square,
        grown by 10 %.
        """
        c = self.centre_cm
        sy = max(float(sun_unit[1]), 0.2)
        foot = c - sun_unit * (float(c[1]) - self.ground_y_cm) / sy
        half = 1.1 * self.radius_cm / sy
        return (float(foot[0]) - half, float(foot[2]) - half, 2.0 * half, 2.0 * half)

    def shadow_projection(self, sun_unit: F64) -> F32:
        """Rest frame -> clip space of the ground-shadow texture (an oblique projection).

        A point ``p`` casts its shadow at ``q = p - sun (p_y - g) / sun_y`` on the ground
        plane ``y = g``; ``q``'s ``(x, z)`` inside :meth:`ground_shadow_region` map to
        the texture's ``[-1, 1]^2`` (x to its columns, z to its rows).
        """
        x0, z0, w, d = self.ground_shadow_region(sun_unit)
        sy = max(float(sun_unit[1]), 0.2)
        kx, kz = float(sun_unit[0]) / sy, float(sun_unit[2]) / sy
        g = self.ground_y_cm
        m = np.zeros((4, 4), dtype=np.float64)
        # q_x = p_x - kx (p_y - g); ndc_x = 2 (q_x - x0) / w - 1; likewise z -> ndc_y.
        m[0] = [2.0 / w, -2.0 * kx / w, 0.0, 2.0 * (kx * g - x0) / w - 1.0]
        m[1] = [0.0, -2.0 * kz / d, 2.0 / d, 2.0 * (kz * g - z0) / d - 1.0]
        m[3, 3] = 1.0
        return m.astype(np.float32)


class LeafRenderer:
    """Draws one leaf model with moderngl; no Qt.

    Parameters
    ----------
    ctx : moderngl.Context
        The context to draw with; it must be current whenever a method is called.
    settings : RenderSettings, optional
        Scene options; :attr:`settings` may be changed between frames.

    Examples
    --------
    The offscreen helpers in :mod:`leafstudio.render.offscreen` wrap this; directly::

        renderer = LeafRenderer(ctx)
        renderer.set_model(model)
        camera = OrbitCamera().frame_model(model, aspect=w / h)
        renderer.render(fbo, leaf_pose(model.motion, t), camera)
        ...
        renderer.release()
    """

    def __init__(self, ctx: moderngl.Context, settings: RenderSettings | None = None) -> None:
        self.ctx = ctx
        self.settings = settings if settings is not None else RenderSettings()
        self._static: list[Any] = []
        self._model: LeafModel | None = None
        self._scene: Scene | None = None
        self._scene_key: tuple[int, float] | None = None
        self._blade: Mesh | None = None
        self._petiole: Mesh | None = None
        self._texture: moderngl.Texture | None = None
        #: The array given as ``texture_rgba`` that the texture was made from, if any.
        self._source: NDArray[np.uint8] | None = None
        self._shadow_key: tuple[Any, ...] | None = None
        self._region = (0.0, 0.0, 1.0, 1.0)
        self._released = False

        self._programs = ScenePrograms(ctx, self._static)
        # The ground, placed per model and sun (see _place_ground): the square the shadow
        # can fall on, drawn by the shadow-receiving program, and the frame around it, by
        # the plain one (texture lookups are what a software rasteriser pays most for).
        self._ground_vbo = ctx.buffer(reserve=30 * 3 * 4)
        self._ground_vaos = tuple(
            ctx.vertex_array(prog, [(self._ground_vbo, "3f", "in_position")])
            for prog in (self._programs.ground, self._programs.ground_plain)
        )
        self._ground_key: tuple[Any, ...] | None = None
        self._static += [self._ground_vbo, *self._ground_vaos]
        # The leaf's silhouette projected onto the ground, and its blurred copy.
        self._shadows = ShadowTextures(ctx, self._static)

    # -- model ----------------------------------------------------------------------------

    @property
    def model(self) -> LeafModel | None:
        """The model being drawn (None before :meth:`set_model`)."""
        return self._model

    @property
    def scene(self) -> Scene | None:
        """Ground height and envelope of the current model (None without a model)."""
        return self._scene

    @property
    def gpu_objects(self) -> tuple[Any, ...]:
        """Every GPU object this renderer holds now (programs, buffers, VAOs, textures...)."""
        model: list[Any] = []
        for mesh in (self._blade, self._petiole):
            if mesh is not None:
                model += mesh.objects
        if self._texture is not None:
            model.append(self._texture)
        return (*self._static, *model)

    def set_model(
        self,
        model: LeafModel | None,
        *,
        texture_rgba: NDArray[np.uint8] | None = None,
        deform: DeformParams | None = None,
        packed_fields: tuple[NDArray[np.float32], NDArray[np.float32] | None] | None = None,
    ) -> None:
        """Upload `model` (blade mesh, texture, petiole tube); release the previous one's.

        Parameters
        ----------
        model : LeafModel or None
            None just releases the current model.
        texture_rgba : ndarray, keyword-only, optional
            The blade texture to upload instead of ``model.texture_rgba``, already reduced
            by the caller (``capped_texture(model.texture_rgba, settings.max_texture_px)``,
            e.g. on another thread while the previous leaf is still drawn). The very array
            the model drawn was given keeps its GL texture (nothing is uploaded).
        deform : DeformParams, keyword-only, optional
            Upload the blade's and the petiole's mode fields (with this flutter wavelength),
            so that :meth:`render` can bend the blade. None: the rigid leaf only.
        packed_fields : tuple of ndarray, keyword-only, optional
            Those fields made beforehand, off this thread
            (:func:`~leafstudio.render._deform_gl.packed_fields` of `model` and `deform`).
        """
        self._check_alive()
        # The same texture array as the model drawn (a rebuild that moved a landmark): its
        # GL texture stays, nothing is uploaded again.
        kept = self._texture if texture_rgba is not None and texture_rgba is self._source else None
        if kept is not None:
            self._texture = None  # (not released with the old model)
        self._release_model()
        self._texture = kept
        if model is None:
            self._release_model()
            return
        ctx = self.ctx
        try:
            # Blade: position, normal, uv (v = 0 at the texture's first row: uploading the
            # array unflipped puts that row at t = 0, so the scan is right side up).
            verts, normals, uv, tris = blade_as_drawn(model)  # skirted (geometry.drawn)
            fields, programs = deform_fields(self._programs, model, deform, packed_fields)
            self._blade = Mesh(
                ctx,
                (self._programs.blade, self._programs.blade_shadow),
                np.hstack([verts, normals, uv]).astype(np.float32),
                tris,
                [("in_position", 3), ("in_normal", 3), ("in_uv", 2)],
                fields=fields[0],
                deform_programs=programs[0],
            )
            if kept is None:
                source = texture_rgba
                if texture_rgba is None:
                    texture_rgba = capped_texture(model.texture_rgba, self.settings.max_texture_px)
                self._texture = blade_texture(ctx, texture_rgba)
                self._source = source

            pet = model.petiole
            if pet.present:
                v, n, t, s = petiole_as_drawn(pet)  # capped and tapered
                self._petiole = Mesh(
                    ctx,
                    (self._programs.petiole, self._programs.petiole_shadow),
                    np.hstack([v, n, petiole_uv(model, v), s[:, None]]).astype(np.float32),
                    t,
                    [("in_position", 3), ("in_normal", 3), ("in_uv", 2), ("in_arc", 1)],
                    fields=fields[1],
                    deform_programs=programs[1],
                )
        except BaseException:
            self._release_model()
            raise
        self._model = model
        self._update_scene()

    def _update_scene(self) -> None:
        assert self._model is not None
        scene = Scene.for_model(self._model, self.settings)
        self._scene = scene
        self._ground_key = None
        self._shadow_key = None
        self._scene_key = (id(self._model), self.settings.ground_gap)

    def _release_model(self) -> None:
        for mesh in (self._petiole, self._blade):
            if mesh is not None:
                mesh.release()
        if self._texture is not None:
            self._texture.release()
        self._blade = self._petiole = None
        self._texture = None
        self._source = None
        self._model = None
        self._scene = None
        self._shadow_key = None

    # -- drawing --------------------------------------------------------------------------

    def _place_ground(self, region: tuple[float, float, float, float]) -> None:
        """Write the ground's two parts: `region` (6 vertices) and the frame around it (24)."""
        assert self._scene is not None
        key = (region, self._scene.ground_y_cm, self._scene.radius_cm)
        if key == self._ground_key:
            return
        self._ground_vbo.write(ground_vertices(self._scene, region).tobytes())
        self._ground_key = key

    def _shadow_pass(self, model_m: F32, sun: F64, weights: F32 | None) -> None:
        """The leaf's silhouette projected along the sun onto the ground, then blurred.

        The silhouette is rasterised into a ground-aligned texture, read back, blurred by a
        Gaussian of the penumbra's width on the CPU (:meth:`ShadowTextures.blur`) and
        uploaded for the ground to read with one bilinear lookup per pixel.
        """
        assert self._scene is not None and self._blade is not None and self._texture is not None
        settings = self.settings
        region = self._scene.ground_shadow_region(sun)
        key = (
            model_m.tobytes(),
            None if weights is None else weights.tobytes(),
            sun.tobytes(),
            settings.rigid_petiole,
            region,
            settings.shadow_softness_cm,
        )
        if key == self._shadow_key:
            return  # the camera moved, the leaf did not: the shadow is still right
        projection = self._scene.shadow_projection(sun)
        self._shadows.silhouette_fbo.use()
        self._shadows.silhouette_fbo.clear(0.0, 0.0, 0.0, 0.0)
        self.ctx.disable(moderngl.DEPTH_TEST)
        self._texture.use(0)
        for prog, vao, mesh, _ in reversed(
            leaf_draws(self._petiole, self._blade, weights, shadow=True)
        ):
            set_uniform(prog, "u_model", model_m)
            set_uniform(prog, "u_view_proj", projection)
            set_uniform(prog, "u_rigid", bool(settings.rigid_petiole))
            vao.render(moderngl.TRIANGLES, vertices=mesh.count)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self._shadows.blur(settings.shadow_softness_cm / (region[2] / GROUND_SHADOW_TEXELS) / 2.0)
        self._region = region
        self._shadow_key = key

    def render(
        self,
        fbo: moderngl.Framebuffer,
        pose: LeafPose | ArrayLike | None,
        camera: OrbitCamera,
        *,
        clear: bool = True,
        deform_weights: DeformWeights | ArrayLike | None = None,
    ) -> None:
        """Draw the leaf at `pose` seen by `camera` into `fbo` (its viewport).

        Parameters
        ----------
        fbo : moderngl.Framebuffer
            Any framebuffer with a depth attachment: single-sampled or multisampled (then
            the blade's edge is anti-aliased by alpha-to-coverage), offscreen or Qt's.
        pose : LeafPose, array_like (4, 4) or None
            The leaf's transform, leaf-local to rest frame (eq. 9-13): a 4 x 4 matrix or a
            :class:`~leafstudio.motion.LeafPose` evaluated at one time. None: at rest.
        camera : OrbitCamera
            The view; its aspect comes from the framebuffer's viewport.
        clear : bool, keyword-only
            Clear colour and depth first (to the background, or transparent).
        deform_weights : DeformWeights or array_like (6,), keyword-only, optional
            The blade's six mode weights at this time (``deform_weights`` of
            :mod:`leafstudio.motion.deform_params`, in ``FIELD_NAMES`` order); needs the
            fields uploaded by ``set_model(..., deform=...)``. None or all zero: the rigid
            leaf, drawn by the rigid programs.

        Notes
        -----
        Sets the GL state it needs (depth test on, no culling, no blending) and leaves
        alpha-to-coverage off afterwards. The shadow is redrawn only when the pose, the weights,
        the sun or the petiole mode changed, not when only the camera moves.

        Raises
        ------
        ValueError
            For a bad pose, weights that are not six finite numbers, or non-zero weights
            for a model uploaded without ``deform``.
        """
        self._check_alive()
        settings = self.settings
        model_m = pose_matrix(pose)
        weights = weights_vector(deform_weights, self._blade)
        _, _, width, height = fbo.viewport
        view_proj = camera.view_projection(width / max(height, 1))
        sun = settings.sun_unit()
        if self._model is not None and self._scene_key != (id(self._model), settings.ground_gap):
            self._update_scene()  # the ground gap setting changed
        scene = self._scene
        ground = self._ground_visible(camera)
        shadow = ground and settings.show_shadow

        self.ctx.enable_only(moderngl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        if shadow:
            self._shadow_pass(model_m, sun, weights)

        fbo.use()
        if clear:
            self._clear(fbo)
        if self._blade is None or self._texture is None:
            return
        self._draw_leaf(fbo, model_m, view_proj, camera, sun, weights)
        if ground and scene is not None:
            self._draw_ground(view_proj, sun, shadow, scene)

    def _ground_visible(self, camera: OrbitCamera) -> bool:
        """Whether this frame draws the ground: a model, ground on, opaque, seen from above."""
        scene = self._scene
        return (
            scene is not None
            and self.settings.show_ground
            and not self.settings.transparent_background
            # from below, the ground would hide the leaf: it is seen from above only
            and float(camera.eye_cm[1]) > scene.ground_y_cm
        )

    def _clear(self, fbo: moderngl.Framebuffer) -> None:
        """Clear `fbo`'s colour (to the background, or transparent black) and depth."""
        if self.settings.transparent_background:
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        else:
            fbo.clear(*self.settings.background_srgb, 1.0, depth=1.0)

    def _draw_leaf(
        self,
        fbo: moderngl.Framebuffer,
        model_m: F32,
        view_proj: F32,
        camera: OrbitCamera,
        sun: F64,
        weights: F32 | None,
    ) -> None:
        """The colour pass: the petiole, then the blade (alpha-to-coverage when MSAA)."""
        assert self._blade is not None and self._texture is not None
        ctx = self.ctx
        sun_f = sun.astype(np.float32)
        eye = camera.eye_cm.astype(np.float32)
        self._texture.use(0)
        multisampled = fbo.samples > 0
        for prog, vao, mesh, blade in leaf_draws(self._petiole, self._blade, weights, shadow=False):
            self._set_leaf_uniforms(prog, model_m, view_proj, eye, sun_f)
            a2c = multisampled and blade
            set_uniform(prog, "u_alpha_to_coverage", a2c)
            if a2c:
                ctx.enable_direct(GL_SAMPLE_ALPHA_TO_COVERAGE)
                ctx.enable_direct(GL_SAMPLE_ALPHA_TO_ONE)
            vao.render(moderngl.TRIANGLES, vertices=mesh.count)
            if a2c:
                ctx.disable_direct(GL_SAMPLE_ALPHA_TO_COVERAGE)
                ctx.disable_direct(GL_SAMPLE_ALPHA_TO_ONE)

    def _set_leaf_uniforms(
        self, prog: moderngl.Program, model_m: F32, view_proj: F32, eye: F32, sun_f: F32
    ) -> None:
        """Pose, view and the lighting settings, for the blade's or the petiole's program."""
        settings = self.settings
        set_uniform(prog, "u_model", model_m)
        set_uniform(prog, "u_view_proj", view_proj)
        set_uniform(prog, "u_rigid", bool(settings.rigid_petiole))
        set_uniform(prog, "u_eye", eye)
        set_uniform(prog, "u_sun_dir", sun_f)
        set_uniform(prog, "u_sun_rgb", tuple(settings.sun_rgb))
        set_uniform(prog, "u_sun_srgb", tuple(np.asarray(settings.sun_rgb) ** (1.0 / GAMMA)))
        set_uniform(prog, "u_sky_rgb", tuple(settings.sky_rgb))
        set_uniform(prog, "u_bounce_rgb", tuple(settings.bounce_rgb))
        set_uniform(prog, "u_translucency", float(settings.translucency))
        set_uniform(prog, "u_underside_saturation", float(settings.underside_saturation))
        set_uniform(prog, "u_underside_lift", float(settings.underside_lift) ** (1.0 / GAMMA))

    def _draw_ground(self, view_proj: F32, sun: F64, shadow: bool, scene: Scene) -> None:
        settings = self.settings
        self._place_ground(self._region if shadow else scene.ground_shadow_region(sun))
        albedo = srgb_to_linear(settings.ground_srgb)
        sky = np.asarray(settings.sky_rgb, dtype=np.float64)
        sun_light = np.asarray(settings.sun_rgb, dtype=np.float64) * max(float(sun[1]), 0.0)
        lit = linear_to_srgb(albedo * (sky + sun_light))
        umbra = linear_to_srgb(
            albedo
            * (sky * (1.0 - settings.sky_occlusion) + sun_light * (1.0 - settings.shadow_strength))
        )
        self._shadows.blurred.use(1)
        for prog in (self._programs.ground, self._programs.ground_plain):
            set_uniform(prog, "u_view_proj", view_proj)
            set_uniform(prog, "u_shadow_on", bool(shadow))
            set_uniform(prog, "u_region", self._region)
            set_uniform(prog, "u_lit_srgb", tuple(float(c) for c in lit))
            set_uniform(prog, "u_umbra_srgb", tuple(float(c) for c in umbra))
            set_uniform(prog, "u_background", tuple(settings.background_srgb))
            set_uniform(prog, "u_centre", (float(scene.centre_cm[0]), float(scene.centre_cm[2])))
            set_uniform(prog, "u_fade", (2.0 * scene.radius_cm, 5.5 * scene.radius_cm))
        receiver, plain = self._ground_vaos
        if shadow:
            receiver.render(moderngl.TRIANGLES, vertices=6)
            plain.render(moderngl.TRIANGLES, first=6, vertices=24)
        else:
            plain.render(moderngl.TRIANGLES, vertices=30)

    # -- lifetime -------------------------------------------------------------------------

    def _check_alive(self) -> None:
        if self._released:
            raise RuntimeError("LeafRenderer: used after release()")

    def release(self) -> None:
        """Release every GPU object (idempotent); the renderer is unusable afterwards."""
        if self._released:
            return
        self._release_model()
        for obj in reversed(self._static):
            obj.release()
        self._static.clear()
        self._released = True

    def __enter__(self) -> LeafRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
