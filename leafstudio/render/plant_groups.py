"""The plant renderer's per-model part: one leaf model's meshes, texture and instances.

:class:`ModelGroup` holds what :class:`~leafstudio.render.plant_renderer.PlantRenderer`
draws for one :class:`PlantLeaves` entry with one instanced call each for its blade and its
petiole; :func:`instanced_source` and :func:`flat_light_source` make the shader sources it
uses from the leaf renderer's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.geometry.phyllotaxis import LeafPlacements
from leafstudio.model import LeafModel
from leafstudio.render._scene_gl import blade_texture, capped_texture
from leafstudio.render.plant_gl import rewrite_buffer
from leafstudio.render.plant_instances import (
    PLANT_TO_RENDER,
    InstanceBuilder,
    blade_light,
    leaf_sphere_cm,
    near_to_far,
    plant_blade_mesh,
    plant_petiole_mesh,
    plant_shadow_card,
)
from leafstudio.render.renderer import RenderSettings
from leafstudio.render.shaders import DefineValue, shader_source

__all__ = [
    "PLANT_TEXTURE_PX",
    "ModelGroup",
    "PlantLeaves",
    "flat_light_source",
    "instanced_source",
    "instanced_vao",
]

F64 = NDArray[np.float64]

#: Longest texture side uploaded for the plant view when ``settings.max_texture_px`` is 0.
PLANT_TEXTURE_PX = 512
#: The declaration :func:`instanced_source` turns into a per-instance attribute.
_MODEL_UNIFORM = "uniform mat4 u_model;"
#: leaf.frag's light inputs, made ``flat`` for ``plant.vert`` (one value per leaf).
_LIGHT_INPUTS = ("in vec3 v_light_front;", "in vec3 v_light_back;")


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


def flat_light_source() -> str:
    """``leaf.frag`` (the blade) with its light inputs ``flat``, as ``plant.vert`` writes them."""
    src = shader_source("leaf.frag")
    for decl in _LIGHT_INPUTS:
        if src.count(decl) != 1:
            raise ValueError(f"leaf.frag: expected one {decl!r}")
        src = src.replace(decl, f"flat {decl}")
    return src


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


class ModelGroup:
    """The GPU side of one model: meshes, texture, instance buffer and their VAOs."""

    def __init__(
        self,
        ctx: moderngl.Context,
        progs: Sequence[moderngl.Program],
        settings: RenderSettings,
        tolerance_cm: float | None,
        leaves: PlantLeaves,
    ) -> None:
        self.builder = InstanceBuilder.of(
            leaves.attach_cm, leaves.frames, leaves.scale, basis=PLANT_TO_RENDER
        )
        self.count = len(self.builder)
        self.sphere = leaf_sphere_cm(leaves.model)
        self.objects: list[Any] = []
        self.data = self.builder.columns()
        self.sorted = self.data.copy()
        self.light = np.zeros((self.count, 6), dtype=np.float32)
        self.instances = self._own(ctx.buffer(self.data.tobytes()))
        self.lights = self._own(ctx.buffer(self.light.tobytes()))
        model = leaves.model
        cap = settings.max_texture_px or PLANT_TEXTURE_PX
        self.texture = self._own(blade_texture(ctx, capped_texture(model.texture_rgba, cap)))
        # One mip level per lookup (a leaf is small on screen): a software rasteriser pays
        # for every texel fetched, and trilinear filtering fetches twice as many.
        self.texture.filter = (moderngl.LINEAR_MIPMAP_NEAREST, moderngl.LINEAR)
        v, n, uv, tris = plant_blade_mesh(model, tolerance_cm)
        self.blade = self._mesh(ctx, np.hstack([v, n, uv]), tris, progs[:1], with_arc=False)
        cv, cn, cuv, ctris = plant_shadow_card(model)  # the shadow pass's caster
        self.card = self._mesh(ctx, np.hstack([cv, cn, cuv]), ctris, progs[1:2], with_arc=False)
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
            self._own(instanced_vao(ctx, prog, vbo, layout, self.instances, ibo, self.lights))
            for prog in programs
        )
        return int(triangles.size), vaos

    def upload(self, poses: ArrayLike | None) -> None:
        """Build this frame's instance matrices from `poses` (written by :meth:`write`)."""
        self.builder.columns(poses, out=self.data)

    def write(self, eye: F64, settings: RenderSettings, sun: F64) -> None:
        """Write the instances nearest to `eye` first, with each blade's light."""
        order = near_to_far(self.data, eye)
        np.take(self.data, order, axis=0, out=self.sorted)
        rewrite_buffer(self.instances, self.sorted.tobytes())
        blade_light(
            self.sorted,
            sun,
            settings.sun_rgb,
            settings.sky_rgb,
            settings.bounce_rgb,
            settings.translucency,
            out=self.light,
        )
        rewrite_buffer(self.lights, self.light.tobytes())

    def release(self) -> None:
        """Release this model's GPU objects (its meshes, texture and instance buffers)."""
        for obj in reversed(self.objects):
            obj.release()
        self.objects.clear()


def instanced_vao(
    ctx: moderngl.Context,
    program: moderngl.Program,
    vbo: moderngl.Buffer,
    layout: Sequence[tuple[str, int]],
    instances: moderngl.Buffer,
    ibo: moderngl.Buffer,
    lights: moderngl.Buffer | None = None,
) -> moderngl.VertexArray:
    """A VAO of interleaved float32 vertices plus one ``mat4 u_model`` per instance.

    And, where `program` reads them, ``in_light_front`` / ``in_light_back`` per instance
    from `lights` (:func:`blade_light`'s layout).
    """
    fmt: list[str] = []
    names: list[str] = []
    for name, width in layout:
        present = isinstance(program.get(name, None), moderngl.Attribute)
        fmt.append(f"{width}f" if present else f"{width}x4")
        names += [name] if present else []
    content = [(vbo, " ".join(fmt), *names), (instances, "16f/i", "u_model")]
    if lights is not None and isinstance(program.get("in_light_front", None), moderngl.Attribute):
        content.append((lights, "3f 3f/i", "in_light_front", "in_light_back"))
    return ctx.vertex_array(program, content, index_buffer=ibo, index_element_size=4)
