"""Frames per second of the leaf renderer at 1280x720, against a flat-shaded ceiling.

For the sample leaf in the default framing (``OrbitCamera().frame_model``), with the leaf
moving (a new pose, so a new shadow, every frame), the renderer's frame rate
without MSAA and with 4x MSAA, each beside a *bare draw* of the same triangles (blade and
petiole) flat-shaded into the same framebuffer in the same run: one matrix, one colour,
no texture, no ground, no shadow: what the GL can do with this geometry at this size at
best. The ratio says how much of that ceiling the full picture keeps. A third row per
setting, "deformed", draws the bending blade (the six mode fields as vertex attributes, new
weights every frame, the shadow pass deformed too: ``DeformParams()`` in the model's own
wind), beside the same ceiling; its ratio to the rigid renderer is printed too.

Timing brackets ``ctx.finish()`` so the GPU (llvmpipe's threads here) has really finished;
the best of several rounds is reported, as the least disturbed by the machine's other load.

Targets: >= 60 fps without MSAA, >= 30 fps with 4x MSAA.

Run: ``python benchmarks/bench_render.py [--frames N] [--rounds R] [--size WxH]``
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import moderngl
import numpy as np

from leafstudio.geometry.drawn import blade_with_skirt, petiole_geometry
from leafstudio.io import load_leaf
from leafstudio.io.gltf import clip_motion
from leafstudio.motion import DeformParams, leaf_pose
from leafstudio.paths import samples_dir
from leafstudio.render import LeafRenderer, OrbitCamera
from leafstudio.render.shaders import shader_source

TARGET_FPS = {0: 60.0, 4: 30.0}


def _fps(draw: Callable[[int], None], ctx: moderngl.Context, frames: int, rounds: int) -> float:
    draw(0)  # warm up: shader compilation, first-use allocations
    ctx.finish()
    best = float("inf")
    for _ in range(rounds):
        ctx.finish()
        start = time.perf_counter()
        for i in range(frames):
            draw(i)
        ctx.finish()
        best = min(best, time.perf_counter() - start)
    return frames / best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--size", default="1280x720")
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))

    model = load_leaf(samples_dir() / "cornus_sample_leaf.json")
    ctx = moderngl.create_standalone_context(require=330, backend="egl")  # type: ignore[arg-type]
    print(f"GL: {ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']}), {w}x{h}")
    renderer = LeafRenderer(ctx)
    renderer.set_model(model)
    living = LeafRenderer(ctx)
    living.set_model(model, deform=DeformParams())
    camera = OrbitCamera().frame_model(model, aspect=w / h)
    times = np.arange(args.frames) / 30.0
    poses = leaf_pose(model.motion, times).transform
    motion = clip_motion(model.motion, times, deform=DeformParams())
    bent_poses, weights = motion.transforms, motion.weights
    vp = camera.view_projection(w / h)

    # The ceiling: the same triangles the renderer draws, one flat colour.
    verts, _, _, tris = blade_with_skirt(model, 0.0)
    pv, _, pt, _ = petiole_geometry(model.petiole, 12, 24)
    all_v = np.concatenate([verts, pv]).astype("f4")
    all_t = np.concatenate([tris, pt + len(verts)]).astype("i4")
    flat = ctx.program(
        vertex_shader=shader_source("flat.vert"), fragment_shader=shader_source("flat.frag")
    )
    flat["u_color"].value = (0.2, 0.5, 0.2, 1.0)  # type: ignore[union-attr]
    vbo, ibo = ctx.buffer(all_v.tobytes()), ctx.buffer(all_t.tobytes())
    vao = ctx.vertex_array(flat, [(vbo, "3f", "in_position")], index_buffer=ibo)
    print(f"triangles: {len(all_t)} (blade and petiole)")

    # moderngl re-binds the last framebuffer used when it makes a new one: keep a live one
    # bound while the benchmark's framebuffers are released.
    parking = ctx.simple_framebuffer((1, 1))
    results = {}
    for samples in (0, 4):
        fbo = ctx.framebuffer(
            color_attachments=[ctx.renderbuffer((w, h), 4, samples=samples)],
            depth_attachment=ctx.depth_renderbuffer((w, h), samples=samples),
        )

        def full(i: int, fbo: moderngl.Framebuffer = fbo) -> None:
            renderer.render(fbo, poses[i % len(poses)], camera)

        def deformed(i: int, fbo: moderngl.Framebuffer = fbo) -> None:
            k = i % len(bent_poses)
            living.render(fbo, bent_poses[k], camera, deform_weights=weights[k])

        def bare(i: int, fbo: moderngl.Framebuffer = fbo) -> None:
            fbo.use()
            fbo.clear(0.8, 0.85, 0.9, 1.0, depth=1.0)
            ctx.enable_only(moderngl.DEPTH_TEST)
            mvp = vp.astype(np.float64) @ poses[i % len(poses)]
            flat["u_mvp"].write(np.ascontiguousarray(mvp.T, dtype="f4").tobytes())  # type: ignore[union-attr]
            vao.render(moderngl.TRIANGLES)

        ceiling = _fps(bare, ctx, args.frames, args.rounds)
        ours = _fps(full, ctx, args.frames, args.rounds)
        bent = _fps(deformed, ctx, args.frames, args.rounds)
        results[samples] = (min(ours, bent), ceiling)
        target = TARGET_FPS[samples]
        label = "no MSAA" if samples == 0 else f"{samples}x MSAA"
        for name, fps in (("renderer", ours), ("deformed", bent)):
            verdict = "ok" if fps >= target else "BELOW TARGET"
            print(
                f"{label:>8}: {name} {fps:7.1f} fps | flat ceiling {ceiling:7.1f} fps | "
                f"ratio {fps / ceiling:5.1%} | target >= {target:.0f} fps: {verdict}"
            )
        print(f"{label:>8}: deformed / rigid renderer {bent / ours:5.1%}")
        parking.use()
        for attachment in (fbo, *fbo.color_attachments, fbo.depth_attachment):
            if attachment is not None:
                attachment.release()
    error = ctx.error
    assert error == "GL_NO_ERROR", error
    for obj in (vao, vbo, ibo, flat, parking):
        obj.release()
    renderer.release()
    living.release()
    ctx.release()
    return 0 if all(results[s][0] >= TARGET_FPS[s] for s in results) else 1


if __name__ == "__main__":
    raise SystemExit(main())
