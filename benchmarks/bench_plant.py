"""Frames per second of the instanced plant renderer, against an instanced flat ceiling.

A plant of 100, 1,000 and 10,000 leaves (the sample leaf on a 60 cm stem, a golden-angle
spiral from :func:`~leafstudio.geometry.phyllotaxis.arrange`) at 1280x720, framed by
:func:`~leafstudio.render.plant_renderer.plant_camera`, the leaves moving (new poses of
:func:`~leafstudio.motion.coherent.plant_poses` every frame: the instance matrices are built
and uploaded and the shadow redrawn each frame). Each size prints two rows beside a *bare
instanced draw* of the same triangles (blade and petiole, one instanced call each, a static
instance buffer, one flat colour, no texture, no ground) into the same framebuffer in the
same run, the ceiling:

* ``full``: leaves, ground and the soft shadow (:class:`PlantRenderer` as the app would
  draw it);
* ``leaves``: the leaves only (no ground, no shadow pass).

Then the CPU pose cost per frame for 10,000 leaves: ``plant_poses`` at one time step plus
building the float32 instance matrices (:meth:`InstanceBuilder.columns`), in ms.

Timing brackets ``ctx.finish()``; the best of several rounds is reported, as the least
disturbed by the machine's other load.

Targets: >= 70 % of the ceiling at every size, >= 30 fps for 100 leaves, pose <= 3 ms for
10,000 leaves.

Run: ``python benchmarks/bench_plant.py [--frames N] [--rounds R] [--size WxH] [--samples S]``
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

import moderngl
import numpy as np

from leafstudio.geometry.phyllotaxis import LeafPlacements, Phyllotaxis, Stem, arrange
from leafstudio.io import load_leaf
from leafstudio.model import LeafModel
from leafstudio.motion.coherent import plant_poses
from leafstudio.paths import samples_dir
from leafstudio.render import RenderSettings
from leafstudio.render.plant_instances import (
    PLANT_TO_RENDER,
    InstanceBuilder,
    plant_blade_mesh,
    plant_petiole_mesh,
)
from leafstudio.render.plant_renderer import PlantLeaves, PlantRenderer, plant_camera
from leafstudio.render.shaders import shader_source

SIZES = (100, 1_000, 10_000)
TARGET_RATIO = 0.70
TARGET_FPS_100 = 30.0
TARGET_POSE_MS = 3.0


def _fps(draw: Callable[[int], None], ctx: moderngl.Context, frames: int, rounds: int) -> float:
    draw(0)  # warm up
    ctx.finish()
    best = float("inf")
    for _ in range(rounds):
        ctx.finish()
        start = time.perf_counter()
        for i in range(frames):
            draw(i + 1)
        ctx.finish()
        best = min(best, time.perf_counter() - start)
    return frames / best


def _plant(n: int) -> tuple[Stem, LeafPlacements]:
    stem = Stem(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 60.0]]), radius_cm=0.5)
    phyllo = Phyllotaxis(node_count=n, first_node_cm=6.0, last_node_cm=58.0, scale=0.5)
    return stem, arrange(stem, phyllo)


class _Ceiling:
    """The same triangles, instanced, flat: one program, a static instance buffer."""

    def __init__(self, ctx: moderngl.Context, model: LeafModel, leaves: LeafPlacements) -> None:
        v, _, _, tris = plant_blade_mesh(model)
        petiole = plant_petiole_mesh(model)
        verts, faces = [v], [tris]
        if petiole is not None:
            verts.append(petiole[0])
            faces.append(petiole[4] + len(v))
        self.prog = ctx.program(
            vertex_shader=shader_source("plant_flat.vert"),
            fragment_shader=shader_source("flat.frag"),
        )
        builder = InstanceBuilder.of(
            leaves.attach_cm, leaves.frames, leaves.scale, basis=PLANT_TO_RENDER
        )
        self.vbo = ctx.buffer(np.vstack(verts).astype("f4").tobytes())
        self.ibo = ctx.buffer(np.vstack(faces).astype("i4").tobytes())
        self.inst = ctx.buffer(builder.columns().tobytes())
        self.count, self.instances = int(np.vstack(faces).size), len(builder)
        self.vao = ctx.vertex_array(
            self.prog,
            [(self.vbo, "3f", "in_position"), (self.inst, "16f/i", "u_model")],
            index_buffer=self.ibo,
            index_element_size=4,
        )
        self.prog["u_color"].value = (0.2, 0.5, 0.2, 1.0)

    def draw(self, fbo: moderngl.Framebuffer, view_proj: np.ndarray) -> None:
        fbo.use()
        fbo.clear(0.84, 0.88, 0.90, 1.0, depth=1.0)
        self.prog["u_view_proj"].write(np.ascontiguousarray(view_proj.T, "f4").tobytes())
        self.vao.render(moderngl.TRIANGLES, vertices=self.count, instances=self.instances)

    def release(self) -> None:
        for obj in (self.vao, self.inst, self.ibo, self.vbo, self.prog):
            obj.release()


def _measure(
    ctx: moderngl.Context,
    fbo: moderngl.Framebuffer,
    ceiling: _Ceiling,
    settings: RenderSettings,
    model: LeafModel,
    leaves: LeafPlacements,
    stem: Stem,
    poses: np.ndarray,
    args: argparse.Namespace,
) -> tuple[float, float]:
    """(renderer fps, ceiling fps), the ceiling measured right before, same camera."""
    w, h = fbo.size
    with PlantRenderer(ctx, dataclasses.replace(settings)) as renderer:
        renderer.set_plant([PlantLeaves.of(model, leaves)], stem=stem)
        assert renderer.scene is not None
        camera = plant_camera(renderer.scene, w / h)
        vp = camera.view_projection(w / h)
        ctx.enable_only(moderngl.DEPTH_TEST)
        ceiling_fps = _fps(lambda i: ceiling.draw(fbo, vp), ctx, args.frames, args.rounds)
        fps = _fps(
            lambda i: renderer.render(fbo, camera, [poses[i % len(poses)]]),
            ctx,
            args.frames,
            args.rounds,
        )
    return fps, ceiling_fps


def _bench_size(
    ctx: moderngl.Context,
    fbo: moderngl.Framebuffer,
    model: LeafModel,
    n: int,
    args: argparse.Namespace,
) -> None:
    stem, leaves = _plant(n)
    times = np.arange(args.frames + 1) / 30.0
    poses = plant_poses(
        model.motion, leaves.attach_cm, np.arange(n), times, frames=leaves.frames
    ).transform
    ceiling = _Ceiling(ctx, model, leaves)
    rows: dict[str, float] = {"ceiling": 0.0}
    for label, settings in (
        ("full", RenderSettings()),
        ("leaves", RenderSettings(show_ground=False)),
    ):
        fps, ceiling_fps = _measure(ctx, fbo, ceiling, settings, model, leaves, stem, poses, args)
        rows[label] = fps
        rows["ceiling"] = max(rows["ceiling"], ceiling_fps)
    ceiling.release()
    tris = ceiling.count // 3 * n
    for label in ("full", "leaves"):
        ratio = rows[label] / rows["ceiling"]
        mark = "ok" if ratio >= TARGET_RATIO else "BELOW"
        extra = ""
        if n == 100:
            fps_mark = "ok" if rows[label] >= TARGET_FPS_100 else "BELOW"
            extra = f"  (target >= {TARGET_FPS_100:.0f} fps: {fps_mark})"
        print(
            f"{n:>6} leaves {label:<6} {rows[label]:7.1f} fps  ceiling {rows['ceiling']:7.1f} fps  "
            f"ratio {ratio:5.0%} (target >= {TARGET_RATIO:.0%}: {mark}){extra}  [{tris:,} tris]"
        )


def _pose_cost_ms(model: LeafModel, n: int, repeats: int = 30) -> tuple[float, float]:
    _, leaves = _plant(n)
    seeds = np.arange(n)
    builder = InstanceBuilder.of(
        leaves.attach_cm, leaves.frames, leaves.scale, basis=PLANT_TO_RENDER
    )
    out = builder.columns()
    pose_s, build_s = [], []
    for k in range(repeats + 1):
        t0 = time.perf_counter()
        pose = plant_poses(model.motion, leaves.attach_cm, seeds, [k / 30.0], frames=leaves.frames)
        t1 = time.perf_counter()
        builder.columns(pose.transform[0], out=out)
        t2 = time.perf_counter()
        if k:  # the first call pays for the noise segments
            pose_s.append(t1 - t0)
            build_s.append(t2 - t1)
    return 1e3 * float(np.median(pose_s)), 1e3 * float(np.median(build_s))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=20)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--samples", type=int, default=0)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))

    model = load_leaf(samples_dir() / "cornus_sample_leaf.json")
    ctx = moderngl.create_standalone_context(require=330, backend="egl")  # type: ignore[arg-type]
    print(
        f"GL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']}), {w}x{h}, {args.samples}x MSAA"
    )
    color = ctx.renderbuffer((w, h), 4, samples=args.samples)
    depth = ctx.depth_renderbuffer((w, h), samples=args.samples)
    fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
    for n in SIZES:
        _bench_size(ctx, fbo, model, n, args)
    pose_ms, build_ms = _pose_cost_ms(model, 10_000)
    total = pose_ms + build_ms
    mark = "ok" if total <= TARGET_POSE_MS else "ABOVE"
    print(
        f"pose cost, 10,000 leaves: plant_poses {pose_ms:.2f} ms + instance matrices "
        f"{build_ms:.2f} ms = {total:.2f} ms per frame (target <= {TARGET_POSE_MS:.0f} ms: {mark})"
    )
    for obj in (fbo, depth, color):
        obj.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
