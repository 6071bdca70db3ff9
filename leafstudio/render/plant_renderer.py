"""Draw a whole plant: many leaves sharing a leaf model, one instanced draw per model.

:class:`PlantRenderer` is the plant view's counterpart of
:class:`~leafstudio.render.renderer.LeafRenderer` (issue 17). For each distinct
:class:`~leafstudio.model.LeafModel` it uploads one coarse blade mesh and one petiole tube
(:mod:`leafstudio.render.plant_instances`) and one texture; every frame it uploads one
instance buffer of 4 x 4 matrices (``PLANT_TO_RENDER . T(attach) . scale F . pose(t)``,
built by :class:`~leafstudio.render.plant_instances.InstanceBuilder`, vectorised) and draws
the blade and the petiole each with **one** instanced call.

The shading is the leaf renderer's: the petiole (and stem) use ``shaders/scene.vert`` with
``u_model`` a per-instance attribute (:func:`instanced_source`) and ``leaf.frag``; the blade,
flat and rigid here, uses ``shaders/plant.vert``, which takes ``scene.vert``'s diffuse terms
per instance from the CPU (:func:`~leafstudio.render.plant_instances.blade_light`, the same
values, computed once per leaf instead of once per vertex) and evaluates the highlight per
vertex as ``scene.vert`` does, with ``leaf.frag`` (light inputs ``flat``). Instances are
drawn nearest first, so the depth test rejects hidden fragments early. The ground is the
leaf renderer's (``ScenePrograms.ground``): drawn once into a backdrop image (colour and
depth) copied into the frame instead of a clear while camera, sun and settings stay, and
only the shadow's receiver, over where the leaves' shadows can fall, is drawn each frame.
The soft shadow: the blades (petioles are too thin to matter) drawn instanced into the
ground-aligned silhouette texture, blurred on the GPU (``plant_blur.frag``: the CPU blur's
exact result, without the read-back stall).

Limits of this first version: the pose is rigid (eq. 9-13; no blade deformation), and the
petiole moves with the blade's matrix (``u_rigid``: the paper's motion; the leaf view's bend
needs each leaf's rest placement too). An optional stem is drawn as a tube with the petiole
program (one instance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.mesh import petiole_tube
from leafstudio.geometry.phyllotaxis import Stem
from leafstudio.model import LeafModel
from leafstudio.render._scene_gl import (
    GL_SAMPLE_ALPHA_TO_COVERAGE,
    GL_SAMPLE_ALPHA_TO_ONE,
    GROUND_SHADOW_TEXELS,
    ScenePrograms,
    ShadowTextures,
    blade_texture,
    capped_texture,
    ground_vertices,
    linear_to_srgb,
    set_uniform,
    srgb_to_linear,
)
from leafstudio.render.camera import OrbitCamera
from leafstudio.render.plant_gl import (
    TRUNCATE_SIGMAS,
    GpuBlur,
    can_copy_into,
    clear_frame,
    rewrite_buffer,
    set_light_uniforms,
)
from leafstudio.render.plant_groups import (
    PLANT_TEXTURE_PX,
    ModelGroup,
    PlantLeaves,
    flat_light_source,
    instanced_source,
    instanced_vao,
)
from leafstudio.render.plant_instances import (
    PLANT_TO_RENDER,
    plant_bounds,
    shadow_bounds,
)
from leafstudio.render.renderer import RenderSettings, Scene
from leafstudio.render.shaders import DefineValue, shader_source

__all__ = ["PLANT_TEXTURE_PX", "PlantLeaves", "PlantRenderer", "instanced_source", "plant_camera"]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: How far a leaf may move from rest, as a fraction of its size, for the scene's bounds.
_MOTION_MARGIN = 0.3
_STEM_SLICES = 8


def plant_camera(scene: Scene, aspect: float, *, yaw_deg: float = -70.0) -> OrbitCamera:
    """An :class:`OrbitCamera` aimed at `scene`'s centre, far enough to see its sphere."""
    half = math.radians(30.0) / 2.0
    half_min = min(half, math.atan(math.tan(half) * aspect))
    distance = 1.05 * scene.radius_cm / math.sin(half_min)
    return OrbitCamera(
        yaw_deg=yaw_deg, pitch_deg=20.0, distance_cm=distance, target_cm=scene.centre_cm
    )


class PlantRenderer:
    """Draws a plant's leaves, instanced, with the leaf renderer's shading; no Qt.

    Parameters
    ----------
    ctx : moderngl.Context
        Current whenever a method is called.
    settings : RenderSettings, optional
        Lighting, ground and shadow (``rigid_petiole`` is ignored: always rigid here).
    tolerance_cm : float, optional
        Outline tolerance of the plant view's blade mesh (:func:`plant_blade_mesh`).

    Examples
    --------
    ::

        renderer = PlantRenderer(ctx)
        renderer.set_plant([PlantLeaves.of(model, arrange(stem, phyllotaxis))], stem=stem)
        camera = plant_camera(renderer.scene, w / h)
        pose = plant_poses(model.motion, leaves.attach_cm, seeds, [t], frames=leaves.frames)
        renderer.render(fbo, camera, [pose.transform[0]])
        renderer.release()
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        settings: RenderSettings | None = None,
        *,
        tolerance_cm: float | None = None,
    ) -> None:
        self.ctx = ctx
        self.settings = settings if settings is not None else RenderSettings()
        self.tolerance_cm = tolerance_cm
        self._static: list[Any] = []
        self._groups: list[ModelGroup] = []
        self._stem: list[Any] = []
        self._stem_draw: tuple[int, moderngl.VertexArray, moderngl.Texture] | None = None
        self._scene: Scene | None = None
        self._released = False
        self._shadow_key: tuple[Any, ...] | None = None
        self._pose_version = 0
        self._region = (0.0, 0.0, 1.0, 1.0)
        self._backdrop: list[Any] = []  # the ground's image: colour, depth, framebuffer
        self._backdrop_key: tuple[Any, ...] | None = None
        self._receiver: tuple[float, float, float, float] | None = None
        petiole: dict[str, DefineValue] = {"PETIOLE": None}
        sources = (  # the blade, its shadow, the petiole (which casts none: too thin)
            (shader_source("plant.vert"), flat_light_source()),
            (
                shader_source("plant.vert", {"SHADOW": None}),
                shader_source("shadow.frag", {"ALPHA_TEST": None}),
            ),
            (instanced_source("scene.vert", petiole), shader_source("leaf.frag", petiole)),
        )
        self._programs: tuple[moderngl.Program, ...] = tuple(
            self._keep(ctx.program(vertex_shader=v, fragment_shader=f)) for v, f in sources
        )
        for prog in self._programs:
            set_uniform(prog, "u_texture", 0)
            set_uniform(prog, "u_rigid", True)
        self._scene_programs = ScenePrograms(ctx, self._static)  # the ground's programs
        self._ground_vbo = self._keep(ctx.buffer(reserve=30 * 3 * 4))
        grounds = (self._scene_programs.ground, self._scene_programs.ground_plain)
        self._ground_vaos = tuple(
            self._keep(ctx.vertex_array(p, [(self._ground_vbo, "3f", "in_position")]))
            for p in grounds
        )
        self._shadows = ShadowTextures(ctx, self._static)
        self._blur = GpuBlur(ctx, self._shadows, self._static)

    def _keep(self, obj: Any) -> Any:
        self._static.append(obj)
        return obj

    # -- the plant ------------------------------------------------------------------------

    @property
    def scene(self) -> Scene | None:
        """The plant's bounding sphere and ground height (render frame, +Y up), or None."""
        return self._scene

    @property
    def counts(self) -> tuple[int, ...]:
        """Instances of each model, in :meth:`set_plant`'s order."""
        return tuple(g.count for g in self._groups)

    @property
    def gpu_objects(self) -> tuple[Any, ...]:
        """Every GPU object held now."""
        groups = [obj for g in self._groups for obj in g.objects]
        return (*self._static, *groups, *self._stem, *self._backdrop)

    def set_plant(
        self,
        leaves: Sequence[PlantLeaves],
        *,
        stem: Stem | None = None,
        ground_y_cm: float | None = None,
    ) -> None:
        """Upload the plant (releasing the previous one): one group per distinct model.

        Parameters
        ----------
        leaves : sequence of PlantLeaves
            Each with a different model (put one model's leaves in one entry).
        stem : Stem, optional
            Drawn as a tube (plant coordinates).
        ground_y_cm : float, optional
            Height of the ground, render frame (= plant z); default: just below the lowest
            leaf and the stem's base.

        Raises
        ------
        ValueError
            For a model given twice or bad placement arrays.
        """
        self._check_alive()
        if len({id(entry.model) for entry in leaves}) != len(leaves):
            raise ValueError("leaves: one entry per distinct model (merge their placements)")
        self._release_plant()
        try:
            for entry in leaves:
                self._groups.append(
                    ModelGroup(self.ctx, self._programs, self.settings, self.tolerance_cm, entry)
                )
            if stem is not None:
                self._upload_stem(stem, leaves[0].model if leaves else None)
        except BaseException:
            self._release_plant()
            raise
        self._scene = _plant_scene(leaves, stem, ground_y_cm, self.settings.ground_gap)
        self._pose_version += 1

    def _upload_stem(self, stem: Stem, model: LeafModel | None) -> None:
        ctx = self.ctx
        points = stem.points_cm @ PLANT_TO_RENDER[:3, :3].T
        v, n, t = petiole_tube(points, stem.radius_cm, stem.radius_cm, _STEM_SLICES, 2)
        uv = np.full((len(v), 2), 0.5)
        if model is not None and model.petiole.present:  # the scan's petiole colour
            from leafstudio.geometry.drawn import petiole_uv

            uv[:] = petiole_uv(model, model.petiole.centreline_cm[:1])[0]
        data = np.hstack([v, n, uv, np.ones((len(v), 1))]).astype(np.float32)
        texel = np.array([[[95, 110, 60, 255]]], dtype=np.uint8)
        rgba = model.texture_rgba if model is not None and model.petiole.present else texel
        texture = blade_texture(ctx, capped_texture(rgba, 64))
        vbo = ctx.buffer(data.tobytes())
        ibo = ctx.buffer(np.ascontiguousarray(t, np.int32).tobytes())
        inst = ctx.buffer(np.eye(4, dtype=np.float32).tobytes())
        layout = [("in_position", 3), ("in_normal", 3), ("in_uv", 2), ("in_arc", 1)]
        vao = instanced_vao(ctx, self._programs[2], vbo, layout, inst, ibo)
        self._stem = [vao, ibo, vbo, inst, texture]
        self._stem_draw = (int(np.asarray(t).size), vao, texture)

    def set_poses(self, poses: Sequence[ArrayLike | None]) -> None:
        """Upload this frame's poses: one (M_k, 4, 4) array (or None, at rest) per model."""
        self._check_alive()
        if len(poses) != len(self._groups):
            raise ValueError(f"poses: need {len(self._groups)} entries, got {len(poses)}")
        for group, pose in zip(self._groups, poses, strict=True):
            group.upload(pose)
        self._pose_version += 1

    # -- drawing --------------------------------------------------------------------------

    def render(
        self,
        fbo: moderngl.Framebuffer,
        camera: OrbitCamera,
        poses: Sequence[ArrayLike | None] | None = None,
        *,
        clear: bool = True,
    ) -> None:
        """Draw the plant seen by `camera` into `fbo` (its viewport).

        Parameters
        ----------
        fbo : moderngl.Framebuffer
            With a depth attachment; single- or multisampled.
        camera : OrbitCamera
            Its aspect from the viewport.
        poses : sequence, optional
            :meth:`set_poses` first with these (None: keep the last uploaded).
        clear : bool, keyword-only
            Clear colour and depth first.

        Notes
        -----
        Two instanced draws per model (blade, petiole) for the picture, one more (blade) for
        the shadow when the ground shows (redrawn only when the poses or the sun changed).
        """
        self._check_alive()
        if poses is not None:
            self.set_poses(poses)
        settings = self.settings
        sun = settings.sun_unit()
        for group in self._groups:
            group.write(camera.eye_cm, settings, sun)
        _, _, width, height = fbo.viewport
        view_proj = camera.view_projection(width / max(height, 1))
        scene = self._scene
        ground = self._shows_ground(camera)
        shadow = ground and settings.show_shadow
        backdrop = ground and clear and can_copy_into(fbo)
        self.ctx.enable_only(moderngl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        if shadow:
            self._shadow_pass(sun)
        if backdrop and scene is not None:
            self._copy_backdrop(fbo, view_proj, sun, shadow, scene)
        fbo.use()
        if clear and not backdrop:
            clear_frame(fbo, settings)
        self._draw_leaves(fbo, view_proj, camera, sun)
        if ground and scene is not None:
            self._draw_ground(view_proj, sun, shadow, scene, backdrop=backdrop)

    def _shows_ground(self, camera: OrbitCamera) -> bool:
        """Whether the ground is drawn: wanted, opaque background, camera above it."""
        s, scene = self.settings, self._scene
        return (
            scene is not None
            and s.show_ground
            and not s.transparent_background
            and float(camera.eye_cm[1]) > scene.ground_y_cm
        )

    def _draw_ground(
        self, view_proj: F32, sun: F64, shadow: bool, scene: Scene, *, backdrop: bool
    ) -> None:
        """The ground after the leaves: all of it, or over a backdrop its shadow only."""
        if backdrop and (not shadow or self._receiver is None):
            return
        self._ground_uniforms(view_proj, sun, shadow, scene)
        receiver, plain = self._ground_vaos
        if backdrop and self._receiver is not None:
            # only where the shadow can fall, over the backdrop's ground, pulled forward
            rewrite_buffer(self._ground_vbo, ground_vertices(scene, self._receiver)[:6].tobytes())
            self.ctx.polygon_offset = (-1.0, -4.0)
            receiver.render(moderngl.TRIANGLES, vertices=6)
            self.ctx.polygon_offset = (0.0, 0.0)
        elif shadow:
            receiver.render(moderngl.TRIANGLES, vertices=6)
            plain.render(moderngl.TRIANGLES, first=6, vertices=24)
        else:
            plain.render(moderngl.TRIANGLES, vertices=30)

    def _copy_backdrop(
        self, fbo: moderngl.Framebuffer, view_proj: F32, sun: F64, shadow: bool, scene: Scene
    ) -> None:
        """Copy the unshadowed ground (colour and depth) into `fbo`: the frame's "clear".

        The ground costs a software rasteriser a full-frame fragment pass; it depends only
        on the camera, the sun, the settings and the scene, so it is drawn into an image of
        its own when one of those changed and copied the other frames. The leaves are then
        depth-tested against it; only the shadow's receiver is drawn each frame.
        """
        settings = self.settings
        key: tuple[Any, ...] = (fbo.size, fbo.samples, view_proj.tobytes(), sun.tobytes())
        key += (shadow, self._region)
        key += (repr(settings), scene.centre_cm.tobytes(), scene.radius_cm, scene.ground_y_cm)
        if key != self._backdrop_key:
            if (
                not self._backdrop
                or self._backdrop_key is None
                or key[:2] != self._backdrop_key[:2]
            ):
                self._release_backdrop()
                ctx, samples = self.ctx, fbo.samples
                colour = ctx.renderbuffer(fbo.size, 4, samples=samples, dtype="f1")
                depth = ctx.depth_renderbuffer(fbo.size, samples=samples)
                image = ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
                self._backdrop = [image, depth, colour]
            image = self._backdrop[0]
            image.use()
            image.clear(*settings.background_srgb, 1.0, depth=1.0)
            self._ground_uniforms(view_proj, sun, False, scene)
            self._ground_vaos[1].render(moderngl.TRIANGLES, vertices=30)
            self._backdrop_key = key
        self.ctx.copy_framebuffer(fbo, self._backdrop[0])

    def _release_backdrop(self) -> None:
        for obj in self._backdrop:
            obj.release()
        self._backdrop.clear()
        self._backdrop_key = None

    def _draws(self, shadow: bool) -> list[tuple[moderngl.VertexArray, int, int, Any, bool]]:
        """(vao, vertices, instances, texture, is_blade) of every instanced draw.

        The blades first (nearest instances first, :meth:`_Group.write`), then the petioles,
        mostly hidden behind them by then; the shadow pass draws the blades only.
        """
        out: list[tuple[moderngl.VertexArray, int, int, Any, bool]] = []
        for g in self._groups:
            mesh = g.card if shadow else g.blade  # the shadow: the texture's card
            out.append((mesh[1][0], mesh[0], g.count, g.texture, True))
        for g in self._groups:
            if g.petiole is not None and not shadow:
                out.append((g.petiole[1][0], g.petiole[0], g.count, g.texture, False))
        return out

    def _draw_leaves(
        self, fbo: moderngl.Framebuffer, view_proj: F32, camera: OrbitCamera, sun: F64
    ) -> None:
        ctx = self.ctx
        a2c_ok = fbo.samples > 0
        for prog in (self._programs[0], self._programs[2]):
            set_light_uniforms(prog, self.settings, view_proj, camera.eye_cm, sun)
        draws = self._draws(shadow=False)
        if self._stem_draw is not None:
            count, vao, texture = self._stem_draw
            draws.insert(0, (vao, count, 1, texture, False))
        for vao, vertices, instances, texture, blade in draws:
            texture.use(0)
            a2c = a2c_ok and blade
            set_uniform(vao.program, "u_alpha_to_coverage", a2c)
            if a2c:
                ctx.enable_direct(GL_SAMPLE_ALPHA_TO_COVERAGE)
                ctx.enable_direct(GL_SAMPLE_ALPHA_TO_ONE)
            vao.render(moderngl.TRIANGLES, vertices=vertices, instances=instances)
            if a2c:
                ctx.disable_direct(GL_SAMPLE_ALPHA_TO_COVERAGE)
                ctx.disable_direct(GL_SAMPLE_ALPHA_TO_ONE)

    def _shadow_pass(self, sun: F64) -> None:
        """All leaves' silhouettes along the sun onto the ground texture, then blurred."""
        assert self._scene is not None
        settings = self.settings
        region = self._scene.ground_shadow_region(sun)
        key = (self._pose_version, sun.tobytes(), region, settings.shadow_softness_cm)
        if key == self._shadow_key:
            return
        projection = self._scene.shadow_projection(sun)
        self._shadows.silhouette_fbo.use()
        self._shadows.silhouette_fbo.clear(0.0, 0.0, 0.0, 0.0)
        self.ctx.disable(moderngl.DEPTH_TEST)
        set_uniform(self._programs[1], "u_view_proj", projection)
        for vao, vertices, instances, texture, _ in self._draws(shadow=True):
            texture.use(0)
            vao.render(moderngl.TRIANGLES, vertices=vertices, instances=instances)
        self.ctx.enable(moderngl.DEPTH_TEST)
        texel = region[2] / GROUND_SHADOW_TEXELS
        sigma = settings.shadow_softness_cm / texel / 2.0
        self._receiver = self._receiver_rect(sun, region, (TRUNCATE_SIGMAS * sigma + 2.0) * texel)
        box = None
        if self._receiver is not None:  # its texels, and one more for the bilinear lookup
            x, z, w, d = self._receiver
            lo = np.floor((np.array([x, z]) - region[:2]) / texel).astype(int) - 1
            hi = np.ceil((np.array([x + w, z + d]) - region[:2]) / texel).astype(int) + 1
            lo, hi = np.clip(lo, 0, GROUND_SHADOW_TEXELS), np.clip(hi, 0, GROUND_SHADOW_TEXELS)
            box = (int(lo[0]), int(lo[1]), int(max(hi[0], lo[0])), int(max(hi[1], lo[1])))
        self._blur.blur(sigma, box)
        self._region = region
        self._shadow_key = key

    def _receiver_rect(
        self, sun: F64, region: tuple[float, float, float, float], margin_cm: float
    ) -> tuple[float, float, float, float] | None:
        """``(x0, z0, width, depth)``: the ground the blurred shadow can darken, or None."""
        assert self._scene is not None
        ground_y = self._scene.ground_y_cm
        boxes = [
            shadow_bounds(g.sorted, g.sphere[0], g.sphere[1], sun, ground_y)
            for g in self._groups
            if g.count
        ]
        if not boxes:
            return None
        x0 = max(min(b[0] for b in boxes) - margin_cm, region[0])
        z0 = max(min(b[1] for b in boxes) - margin_cm, region[1])
        x1 = min(max(b[2] for b in boxes) + margin_cm, region[0] + region[2])
        z1 = min(max(b[3] for b in boxes) + margin_cm, region[1] + region[3])
        return (x0, z0, x1 - x0, z1 - z0) if x1 > x0 and z1 > z0 else None

    def _ground_uniforms(self, view_proj: F32, sun: F64, shadow: bool, scene: Scene) -> None:
        """The ground's vertices and uniforms, as the leaf renderer draws it."""
        settings = self.settings
        region = self._region if shadow else scene.ground_shadow_region(sun)
        rewrite_buffer(self._ground_vbo, ground_vertices(scene, region).tobytes())
        albedo = srgb_to_linear(settings.ground_srgb)
        sky = np.asarray(settings.sky_rgb, dtype=np.float64)
        sun_light = np.asarray(settings.sun_rgb, dtype=np.float64) * max(float(sun[1]), 0.0)
        lit = linear_to_srgb(albedo * (sky + sun_light))
        umbra = linear_to_srgb(
            albedo
            * (sky * (1.0 - settings.sky_occlusion) + sun_light * (1.0 - settings.shadow_strength))
        )
        self._shadows.blurred.use(1)
        receiver, plain = self._ground_vaos
        for prog in (receiver.program, plain.program):
            set_uniform(prog, "u_view_proj", view_proj)
            set_uniform(prog, "u_shadow_on", bool(shadow))
            set_uniform(prog, "u_region", self._region)
            set_uniform(prog, "u_lit_srgb", tuple(float(c) for c in lit))
            set_uniform(prog, "u_umbra_srgb", tuple(float(c) for c in umbra))
            set_uniform(prog, "u_background", tuple(settings.background_srgb))
            set_uniform(prog, "u_centre", (float(scene.centre_cm[0]), float(scene.centre_cm[2])))
            set_uniform(prog, "u_fade", (2.0 * scene.radius_cm, 5.5 * scene.radius_cm))

    # -- lifetime -------------------------------------------------------------------------

    def _check_alive(self) -> None:
        if self._released:
            raise RuntimeError("PlantRenderer: used after release()")

    def _release_plant(self) -> None:
        for group in self._groups:
            group.release()
        self._groups.clear()
        for obj in self._stem:
            obj.release()
        self._stem.clear()
        self._stem_draw = None
        self._scene = None
        self._shadow_key = None
        self._release_backdrop()

    def release(self) -> None:
        """Release every GPU object (idempotent); the renderer is unusable afterwards."""
        if self._released:
            return
        self._release_plant()
        for obj in reversed(self._static):
            obj.release()
        self._static.clear()
        self._released = True

    def __enter__(self) -> PlantRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _plant_scene(
    leaves: Sequence[PlantLeaves], stem: Stem | None, ground_y_cm: float | None, gap: float
) -> Scene:
    """Bounding sphere of every leaf's reach (render frame) and the ground below them."""
    entries = [(e.model, e.attach_cm, e.frames, e.scale) for e in leaves]
    centre, radius, ground = plant_bounds(entries, stem, ground_y_cm, gap, _MOTION_MARGIN)
    return Scene(centre, radius, ground)
