"""Draw a whole plant: many leaves sharing a leaf model, one instanced draw per model.

:class:`PlantRenderer` is the plant view's counterpart of
:class:`~leafstudio.render.renderer.LeafRenderer` (issue 17). For each distinct
:class:`~leafstudio.model.LeafModel` it uploads one coarse blade mesh and one petiole tube
(:mod:`leafstudio.render.plant_instances`) and one texture; every frame it uploads one
instance buffer of 4 x 4 matrices (``PLANT_TO_RENDER . T(attach) . scale F . pose(t)``,
built by :class:`~leafstudio.render.plant_instances.InstanceBuilder`, vectorised) and draws
the blade and the petiole each with **one** instanced call.

The shading is the leaf renderer's own: the programs are ``shaders/scene.vert`` with its
``uniform mat4 u_model`` turned into a per-instance attribute (:func:`instanced_source`;
nothing else of the shader changes) and ``shaders/leaf.frag`` / ``shaders/shadow.frag`` as
they are: the textured, double-sided blade cut out of the scan's alpha (``discard`` below
0.5, alpha-to-coverage with MSAA), sun plus sky hemisphere, the petiole tube. The ground and
its soft shadow are the leaf renderer's too (``ScenePrograms.ground``, ``ShadowTextures``):
all instances are drawn once more, instanced, into the ground-aligned silhouette texture,
which is blurred on the CPU.

Limits of this first version: the pose is rigid (eq. 9-13; no blade deformation), and the
petiole moves with the blade's matrix (``u_rigid``: the paper's motion; the leaf view's bend
needs each leaf's rest placement too). An optional stem is drawn as a tube with the petiole
program (one instance).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.mesh import petiole_tube
from leafstudio.geometry.phyllotaxis import LeafPlacements, Stem
from leafstudio.model import LeafModel
from leafstudio.render._scene_gl import (
    GAMMA,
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
from leafstudio.render.plant_instances import (
    PLANT_TO_RENDER,
    InstanceBuilder,
    plant_blade_mesh,
    plant_petiole_mesh,
)
from leafstudio.render.renderer import RenderSettings, Scene
from leafstudio.render.shaders import DefineValue, shader_source

__all__ = ["PLANT_TEXTURE_PX", "PlantLeaves", "PlantRenderer", "instanced_source", "plant_camera"]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

#: Longest texture side uploaded for the plant view when ``settings.max_texture_px`` is 0.
PLANT_TEXTURE_PX = 512
#: The declaration :func:`instanced_source` turns into a per-instance attribute.
_MODEL_UNIFORM = "uniform mat4 u_model;"
#: How far a leaf may move from rest, as a fraction of its size, for the scene's bounds.
_MOTION_MARGIN = 0.3
_STEM_SLICES = 8


def instanced_source(name: str, defines: dict[str, DefineValue] | None = None) -> str:
    """`name`'s source (:func:`shader_source`) with ``u_model`` a per-instance ``mat4`` input.

    Raises
    ------
    ValueError
        If the shader does not declare ``uniform mat4 u_model;`` exactly once.
    """
    src = shader_source(name, defines)
    if src.count(_MODEL_UNIFORM) != 1:
        raise ValueError(f"shader {name!r}: expected one {_MODEL_UNIFORM!r} to instance")
    return src.replace(_MODEL_UNIFORM, "in mat4 u_model;")


@dataclass(frozen=True)
class PlantLeaves:
    """One leaf model and where its M instances sit (plant coordinates, +Z up, cm).

    Attributes
    ----------
    model : LeafModel
    attach_cm : ndarray, shape (M, 3)
    frames : ndarray, shape (M, 3, 3)
    scale : ndarray, shape (M,)
        As :class:`~leafstudio.geometry.phyllotaxis.LeafPlacements`: model point p sits at
        ``attach_cm + scale * frames @ p`` (before its pose).
    """

    model: LeafModel
    attach_cm: F64
    frames: F64
    scale: F64

    @classmethod
    def of(cls, model: LeafModel, placements: LeafPlacements) -> PlantLeaves:
        """Every leaf of `placements` wearing `model`."""
        return cls(model, placements.attach_cm, placements.frames, placements.scale)

    def __len__(self) -> int:
        return int(np.shape(self.attach_cm)[0])


class _Group:
    """The GPU side of one model: meshes, texture, instance buffer and their VAOs."""

    def __init__(self, renderer: PlantRenderer, leaves: PlantLeaves) -> None:
        ctx, progs = renderer.ctx, renderer._programs
        self.builder = InstanceBuilder.of(
            leaves.attach_cm, leaves.frames, leaves.scale, basis=PLANT_TO_RENDER
        )
        self.count = len(self.builder)
        self.objects: list[Any] = []
        self.data = self.builder.columns()
        self.instances = self._own(ctx.buffer(self.data.tobytes()))
        model = leaves.model
        cap = renderer.settings.max_texture_px or PLANT_TEXTURE_PX
        self.texture = self._own(blade_texture(ctx, capped_texture(model.texture_rgba, cap)))
        # One mip level per lookup (a leaf is small on screen): a software rasteriser pays
        # for every texel fetched, and trilinear filtering fetches twice as many.
        self.texture.filter = (moderngl.LINEAR_MIPMAP_NEAREST, moderngl.LINEAR)
        v, n, uv, tris = plant_blade_mesh(model, renderer.tolerance_cm)
        self.blade = self._mesh(ctx, np.hstack([v, n, uv]), tris, progs[:2], with_arc=False)
        petiole = plant_petiole_mesh(model)
        self.petiole: tuple[int, tuple[moderngl.VertexArray, ...]] | None = None
        if petiole is not None:
            pv, pn, puv, arc, pt = petiole
            data = np.hstack([pv, pn, puv, arc[:, None]])
            self.petiole = self._mesh(ctx, data, pt, progs[2:], with_arc=True)

    def _own(self, obj: Any) -> Any:
        self.objects.append(obj)
        return obj

    def _mesh(
        self,
        ctx: moderngl.Context,
        data: F64,
        triangles: NDArray[np.int32],
        programs: Sequence[moderngl.Program],
        *,
        with_arc: bool,
    ) -> tuple[int, tuple[moderngl.VertexArray, ...]]:
        vbo = self._own(ctx.buffer(np.ascontiguousarray(data, np.float32).tobytes()))
        ibo = self._own(ctx.buffer(np.ascontiguousarray(triangles, np.int32).tobytes()))
        layout = [("in_position", 3), ("in_normal", 3), ("in_uv", 2)]
        layout += [("in_arc", 1)] if with_arc else []
        vaos = tuple(
            self._own(_instanced_vao(ctx, prog, vbo, layout, self.instances, ibo))
            for prog in programs
        )
        return int(triangles.size), vaos

    def upload(self, poses: ArrayLike | None) -> None:
        """Build this frame's instance matrices from `poses` and write them."""
        self.builder.columns(poses, out=self.data)
        self.instances.write(self.data.tobytes())

    def release(self) -> None:
        for obj in reversed(self.objects):
            obj.release()
        self.objects.clear()


def _instanced_vao(
    ctx: moderngl.Context,
    program: moderngl.Program,
    vbo: moderngl.Buffer,
    layout: Sequence[tuple[str, int]],
    instances: moderngl.Buffer,
    ibo: moderngl.Buffer,
) -> moderngl.VertexArray:
    """A VAO of interleaved float32 vertices plus one ``mat4 u_model`` per instance."""
    fmt: list[str] = []
    names: list[str] = []
    for name, width in layout:
        present = isinstance(program.get(name, None), moderngl.Attribute)
        fmt.append(f"{width}f" if present else f"{width}x4")
        names += [name] if present else []
    content = [(vbo, " ".join(fmt), *names), (instances, "16f/i", "u_model")]
    return ctx.vertex_array(program, content, index_buffer=ibo, index_element_size=4)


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
        self._groups: list[_Group] = []
        self._stem: list[Any] = []
        self._stem_draw: tuple[int, moderngl.VertexArray, moderngl.Texture] | None = None
        self._scene: Scene | None = None
        self._released = False
        self._shadow_key: tuple[Any, ...] | None = None
        self._pose_version = 0
        self._region = (0.0, 0.0, 1.0, 1.0)
        defines: list[dict[str, DefineValue]] = [
            {},
            {"SHADOW": None, "ALPHA_TEST": None},
            {"PETIOLE": None},
            {"SHADOW": None, "PETIOLE": None},
        ]
        frags = ("leaf.frag", "shadow.frag", "leaf.frag", "shadow.frag")
        self._programs: tuple[moderngl.Program, ...] = tuple(
            self._keep(
                ctx.program(
                    vertex_shader=instanced_source("scene.vert", d),
                    fragment_shader=shader_source(f, d),
                )
            )
            for d, f in zip(defines, frags, strict=True)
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
        return (*self._static, *groups, *self._stem)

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
                self._groups.append(_Group(self, entry))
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
        vao = _instanced_vao(ctx, self._programs[2], vbo, layout, inst, ibo)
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
        Two instanced draws per model (petiole, blade) for the picture, two more for the
        shadow when the ground shows (redrawn only when the poses or the sun changed).
        """
        self._check_alive()
        if poses is not None:
            self.set_poses(poses)
        settings = self.settings
        _, _, width, height = fbo.viewport
        view_proj = camera.view_projection(width / max(height, 1))
        sun = settings.sun_unit()
        scene = self._scene
        ground = (
            scene is not None
            and settings.show_ground
            and not settings.transparent_background
            and float(camera.eye_cm[1]) > scene.ground_y_cm
        )
        shadow = ground and settings.show_shadow
        self.ctx.enable_only(moderngl.DEPTH_TEST)
        self.ctx.depth_func = "<"
        if shadow:
            self._shadow_pass(sun)
        fbo.use()
        if clear:
            if settings.transparent_background:
                fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            else:
                fbo.clear(*settings.background_srgb, 1.0, depth=1.0)
        self._draw_leaves(fbo, view_proj, camera, sun)
        if ground and scene is not None:
            self._draw_ground(view_proj, sun, shadow, scene)

    def _draws(self, shadow: bool) -> list[tuple[moderngl.VertexArray, int, int, Any, bool]]:
        """(vao, vertices, instances, texture, is_blade) of every instanced draw."""
        k = 1 if shadow else 0
        out: list[tuple[moderngl.VertexArray, int, int, Any, bool]] = []
        for g in self._groups:
            if g.petiole is not None:
                out.append((g.petiole[1][k], g.petiole[0], g.count, g.texture, False))
            out.append((g.blade[1][k], g.blade[0], g.count, g.texture, True))
        return out

    def _draw_leaves(
        self, fbo: moderngl.Framebuffer, view_proj: F32, camera: OrbitCamera, sun: F64
    ) -> None:
        ctx = self.ctx
        a2c_ok = fbo.samples > 0
        for prog in (self._programs[0], self._programs[2]):
            _set_light_uniforms(prog, self.settings, view_proj, camera.eye_cm, sun)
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
        for prog in (self._programs[1], self._programs[3]):
            set_uniform(prog, "u_view_proj", projection)
        for vao, vertices, instances, texture, _ in self._draws(shadow=True):
            texture.use(0)
            vao.render(moderngl.TRIANGLES, vertices=vertices, instances=instances)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self._shadows.blur(settings.shadow_softness_cm / (region[2] / GROUND_SHADOW_TEXELS) / 2.0)
        self._region = region
        self._shadow_key = key

    def _draw_ground(self, view_proj: F32, sun: F64, shadow: bool, scene: Scene) -> None:
        """The ground, as the leaf renderer draws it, under the plant's shadow."""
        settings = self.settings
        region = self._region if shadow else scene.ground_shadow_region(sun)
        self._ground_vbo.write(ground_vertices(scene, region).tobytes())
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
        if shadow:
            receiver.render(moderngl.TRIANGLES, vertices=6)
            plain.render(moderngl.TRIANGLES, first=6, vertices=24)
        else:
            plain.render(moderngl.TRIANGLES, vertices=30)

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


def _set_light_uniforms(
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


def _leaf_sphere_cm(model: LeafModel) -> tuple[F64, float]:
    """A sphere (leaf frame) around the model's outline and petiole."""
    pts = np.asarray(model.outline_cm, dtype=np.float64)
    if model.petiole.present:
        pts = np.vstack([pts, model.petiole.centreline_cm])
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    return centre, float(np.linalg.norm(pts - centre, axis=1).max())


def _plant_scene(
    leaves: Sequence[PlantLeaves], stem: Stem | None, ground_y_cm: float | None, gap: float
) -> Scene:
    """Bounding sphere of every leaf's reach (render frame) and the ground below them."""
    centres: list[F64] = []
    radii: list[F64] = []
    for entry in leaves:
        c, r = _leaf_sphere_cm(entry.model)
        builder = InstanceBuilder.of(
            entry.attach_cm, entry.frames, entry.scale, basis=PLANT_TO_RENDER
        )
        centres.append(builder.linear @ c + builder.offset)
        radii.append((1.0 + _MOTION_MARGIN) * r * np.abs(np.asarray(entry.scale, np.float64)))
    if stem is not None:
        pts = stem.points_cm @ PLANT_TO_RENDER[:3, :3].T
        centres.append(pts)
        radii.append(np.full(len(pts), stem.radius_cm))
    if not centres:
        return Scene(np.zeros(3), 1.0, 0.0)
    c_all, r_all = np.vstack(centres), np.concatenate(radii)
    lo, hi = (c_all - r_all[:, None]).min(axis=0), (c_all + r_all[:, None]).max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(float((np.linalg.norm(c_all - centre, axis=1) + r_all).max()), 1e-3)
    ground = float(lo[1]) - 0.02 * gap * radius if ground_y_cm is None else float(ground_y_cm)
    return Scene(centre, radius, ground)
