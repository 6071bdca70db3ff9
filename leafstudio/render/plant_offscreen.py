"""Headless rendering of a whole plant: stills (PNG) and clips (MP4, GIF) in its coherent wind.

The plant counterpart of :mod:`leafstudio.render.offscreen` (issue 17), with its context,
writers and rules: an EGL standalone context (software Mesa is fine), a multisampled
framebuffer resolved and read back each frame, ``.png`` / ``.mp4`` / ``.gif`` written by
the same encoders with the same fixed settings, to a temporary name renamed into place (a
failed render leaves nothing under the requested name), at most
:data:`~leafstudio.render.offscreen.MAX_CLIP_FRAMES` frames. The same plant, models, times
and size give the same pixels and the same bytes.

Every leaf instance is drawn by :class:`~leafstudio.render.plant_renderer.PlantRenderer`
(one instanced draw per distinct leaf model, the stem, the ground and the soft shadow) in the
pose :func:`~leafstudio.motion.coherent.plant_poses` gives it at frame time t: the paper's
eq. (9)-(13) in the plant's one coherent wind, each leaf rigid. The camera is
:func:`~leafstudio.render.plant_renderer.plant_camera`, aimed at the plant's bounding sphere
(every leaf's reach) for the frame's aspect.

A clip loops (``loop_s = T``) with frames at ``loop_frame_times(T, fps)`` and every leaf
posed by ``plant_poses(..., loop_s=T)``, periodic in T: the frame after the last is the
first again, and ``render_plant_still(..., t_s=T, loop_s=T)`` is the clip's frame 0.

Never in a process whose Qt widgets use GLX contexts on the same thread (the
``leafstudio render`` command runs here; the tests pass their own context or a child process).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping

import moderngl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio.model import LeafModel
from leafstudio.motion import loop_frame_times
from leafstudio.motion.coherent import plant_poses
from leafstudio.plant import Plant
from leafstudio.render.camera import OrbitCamera
from leafstudio.render.offscreen import (
    OffscreenBase,
    check_clip_path,
    check_size,
    clip_frames,
    clip_times_s,
    standalone_context,
    write_clip,
)
from leafstudio.render.plant_renderer import PlantLeaves, PlantRenderer, plant_camera
from leafstudio.render.renderer import RenderSettings

__all__ = [
    "PlantOffscreen",
    "plant_leaves",
    "plant_transforms",
    "render_plant_clip",
    "render_plant_still",
]

UInt8Image = NDArray[np.uint8]
FloatArray = NDArray[np.float64]
#: ``progress(frames_done, frames_total)``, called after each frame of a clip.
ProgressCallback = Callable[[int, int], None]


def plant_leaves(
    plant: Plant, models: Mapping[str, LeafModel]
) -> tuple[list[PlantLeaves], list[NDArray[np.intp]]]:
    """The plant's instances grouped by leaf model, for :meth:`PlantRenderer.set_plant`.

    Parameters
    ----------
    plant : Plant
    models : mapping of str to LeafModel
        Each instance's model by reference (:func:`~leafstudio.io.load_plant_leaves`);
        references naming the same object share one group.

    Returns
    -------
    leaves : list of PlantLeaves
        One per distinct model object, in the order of its first instance: the attachment
        points, frames (:meth:`Plant.frames`) and scales of its instances.
    indices : list of ndarray of intp
        For each group, which instances of ``plant.leaves`` it holds (ascending).

    Raises
    ------
    ValueError
        ``models: no leaf model for reference ...`` when an instance's model is missing.
    """
    missing = sorted({leaf.model for leaf in plant.leaves} - set(models))
    if missing:
        raise ValueError(f"models: no leaf model for reference {missing[0]!r}")
    order: dict[int, list[int]] = {}
    for i, leaf in enumerate(plant.leaves):
        order.setdefault(id(models[leaf.model]), []).append(i)
    frames = plant.frames()
    attach = np.array([leaf.attach_cm for leaf in plant.leaves], dtype=np.float64).reshape(-1, 3)
    scale = np.array([leaf.scale for leaf in plant.leaves], dtype=np.float64)
    groups, indices = [], []
    for members in order.values():
        index = np.asarray(members, dtype=np.intp)
        model = models[plant.leaves[members[0]].model]
        groups.append(PlantLeaves(model, attach[index], frames[index], scale[index]))
        indices.append(index)
    return groups, indices


def plant_transforms(plant: Plant, t_s: ArrayLike, loop_s: float | None = None) -> FloatArray:
    """Every leaf's rigid eq. (9)-(13) pose at each time, shape (T, M, 4, 4), leaf frame.

    ``plant_poses(plant.motion, attach, seeds, t_s, plant.coherent, frames=plant.frames(),
    loop_s=loop_s).transform``. Raises what :func:`plant_poses` raises (ValueError naming the
    argument: a negative time, a bad `loop_s`, without a loop a leaf too far downwind).
    """
    times = np.asarray(t_s, dtype=np.float64).reshape(-1)
    m = len(plant.leaves)
    attach = np.array([leaf.attach_cm for leaf in plant.leaves], dtype=np.float64).reshape(m, 3)
    seeds = np.array([leaf.seed for leaf in plant.leaves], dtype=np.int64)
    pose = plant_poses(
        plant.motion, attach, seeds, times, plant.coherent, frames=plant.frames(), loop_s=loop_s
    )
    transforms: FloatArray = pose.transform
    return transforms


class PlantOffscreen(OffscreenBase[PlantRenderer]):
    """A :class:`PlantRenderer` holding one plant, with its own framebuffers.

    Parameters
    ----------
    ctx : moderngl.Context
        Current whenever a method is called.
    plant : Plant
    models : mapping of str to LeafModel
        As :func:`plant_leaves`.
    size : (width, height)
        Frame size in pixels.
    samples : int, keyword-only
        MSAA samples, 0 or up to ``ctx.max_samples`` (more are clamped).
    settings : RenderSettings, optional
    camera : OrbitCamera, optional
        Default: :func:`plant_camera` of the plant's scene for this aspect.

    Notes
    -----
    Frames come back as ``(height, width, 4)`` uint8 RGBA, top row first.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        plant: Plant,
        models: Mapping[str, LeafModel],
        size: tuple[int, int],
        *,
        samples: int = 4,
        settings: RenderSettings | None = None,
        camera: OrbitCamera | None = None,
    ) -> None:
        if not isinstance(plant, Plant):
            raise ValueError(f"plant: must be a Plant, got {type(plant).__name__}")
        if samples < 0:
            raise ValueError(f"samples: must be >= 0, got {samples}")
        self.ctx, self.plant, self.size = ctx, plant, check_size(size)
        groups, self._indices = plant_leaves(plant, models)
        self.samples = min(int(samples), int(ctx.max_samples))
        self._previous_fbo = ctx.fbo  # bound again before our framebuffers go
        self._objects = []
        self.renderer = PlantRenderer(ctx, settings)
        try:
            self.renderer.set_plant(groups, stem=plant.stem)
            self._make_framebuffers()
        except BaseException:
            self.release()
            raise
        scene = self.renderer.scene
        assert scene is not None  # set_plant sets it
        w, h = self.size
        self.camera = camera if camera is not None else plant_camera(scene, w / h)

    def render(self, transforms: ArrayLike) -> UInt8Image:
        """One frame with every leaf at its pose: `transforms` (M, 4, 4), the plant's order."""
        poses = np.asarray(transforms, dtype=np.float64)
        self.renderer.render(self._msaa, self.camera, [poses[index] for index in self._indices])
        return self._read_back()

    def render_at(self, t_s: float, loop_s: float | None = None) -> UInt8Image:
        """The frame at time `t_s` (looped with `loop_s`): :func:`plant_transforms`, drawn."""
        return self.render(plant_transforms(self.plant, [t_s], loop_s)[0])


def _check_still_time(t_s: float) -> float:
    t = float(t_s)
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"t_s: must be finite and >= 0, got {t_s!r}")
    return t


def render_plant_still(
    plant: Plant,
    models: Mapping[str, LeafModel],
    t_s: float,
    size: tuple[int, int] = (1280, 720),
    *,
    samples: int = 4,
    camera: OrbitCamera | None = None,
    settings: RenderSettings | None = None,
    ctx: moderngl.Context | None = None,
    loop_s: float | None = None,
) -> UInt8Image:
    """The plant at time `t_s` of its coherent wind, as an RGBA image.

    Parameters
    ----------
    plant : Plant
        Stem, leaf instances, shared motion and coherent wind.
    models : mapping of str to LeafModel
        The leaf models by reference (:func:`~leafstudio.io.load_plant_leaves`).
    t_s : float
        Time in seconds (>= 0).
    size : (width, height)
        Pixels, 1 to :data:`~leafstudio.render.offscreen.MAX_SIZE_PX` each.
    samples : int, keyword-only
        MSAA samples (0 = off; default 4).
    camera : OrbitCamera, optional
        Default: :func:`plant_camera` for this size.
    settings : RenderSettings, optional
        Scene options.
    ctx : moderngl.Context, optional
        A current context to use; default: a new EGL standalone context, released after
        (an EGL context current before stays current).
    loop_s : float, keyword-only, optional
        Pose the leaves in the wind looped with this period (the frame of a looping clip).

    Returns
    -------
    ndarray, shape (height, width, 4), uint8
        Top row first.

    Raises
    ------
    ValueError
        Naming the argument (a bad time, size or loop; a missing model; a leaf the wind has
        not reached at `t_s`), before any context is made.
    """
    t = _check_still_time(t_s)
    size = check_size(size)
    transforms = plant_transforms(plant, [t], loop_s)[0]
    plant_leaves(plant, models)  # a missing model: before the context
    with (
        standalone_context(ctx) as context,
        PlantOffscreen(
            context, plant, models, size, samples=samples, settings=settings, camera=camera
        ) as off,
    ):
        return off.render(transforms)


def render_plant_clip(
    plant: Plant,
    models: Mapping[str, LeafModel],
    *,
    seconds: float,
    fps: float,
    size: tuple[int, int],
    path: str | os.PathLike[str],
    loop_s: float | None = None,
    progress: ProgressCallback | None = None,
    samples: int = 4,
    camera: OrbitCamera | None = None,
    settings: RenderSettings | None = None,
    ctx: moderngl.Context | None = None,
) -> int:
    """Render `seconds` of the plant in its coherent wind at `fps` to an ``.mp4`` or ``.gif``.

    Parameters
    ----------
    plant, models
        As :func:`render_plant_still`.
    seconds, fps : float, keyword-only
        Clip length and frame rate; frames at
        :func:`~leafstudio.render.offscreen.clip_times_s` (at most ``MAX_CLIP_FRAMES``).
    size : (width, height), keyword-only
        Pixels.
    path : path-like, keyword-only
        The file; its suffix picks the format (``.mp4`` or ``.gif``), written atomically.
    loop_s : float, keyword-only, optional
        A seamless loop of this length (replacing `seconds`): frames at
        ``loop_frame_times(loop_s, fps)``, the leaves posed looped, so the frame after the
        last equals the first. ``loop_s * fps`` must be whole.
    progress : callable, keyword-only, optional
        ``progress(done, total)`` after each frame.
    samples, camera, settings, ctx : keyword-only
        As for :func:`render_plant_still`.

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    ValueError
        For a suffix other than ``.mp4`` / ``.gif``, bad times, size or loop, a missing
        model, a leaf the wind has not reached at t = 0, before any context is made.
    RuntimeError
        If ffmpeg fails.
    """
    target = check_clip_path(path)
    size = check_size(size)
    times = clip_times_s(seconds, fps) if loop_s is None else loop_frame_times(loop_s, fps)
    plant_transforms(plant, times[:1], loop_s)  # the wind reaches every leaf: before the work
    plant_leaves(plant, models)
    total = len(times)
    with (
        standalone_context(ctx) as context,
        PlantOffscreen(
            context, plant, models, size, samples=samples, settings=settings, camera=camera
        ) as off,
    ):

        def frame(i: int) -> UInt8Image:
            return off.render_at(float(times[i]), loop_s)

        write_clip(target, clip_frames(frame, total, progress), frame, total, size, fps)
    return total
