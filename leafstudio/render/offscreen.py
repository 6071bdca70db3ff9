"""Headless rendering: stills (PNG) and clips (MP4, GIF) of a leaf moving in the wind.

An EGL standalone context (software Mesa is fine) renders into a multisampled framebuffer
that is resolved and read back each frame. Rendering is deterministic (same model, seed,
times and size give the same pixels) and the encoders run with fixed settings, so the
same call writes the same bytes:

* ``.png``: Pillow, no timestamps.
* ``.mp4``: H.264 (libx264, CRF 18, preset medium, one thread, ``yuv420p``) by the ffmpeg
  that the ``imageio-ffmpeg`` wheel ships, with ffmpeg's ``bitexact`` flags and no
  metadata, so no version string or creation time varies between runs. Odd sizes are padded
  by one row or column (repeating the edge), as 4:2:0 chroma needs even ones.
* ``.gif``: Pillow, one 256-colour palette for the whole clip (taken from frames spread
  over it) so colours do not flicker from frame to frame, Floyd-Steinberg dithering.

The blade bends (``deform``), the leaf moves in a wind (``wind``) and a clip loops
(``loop_s``: frames at ``loop_frame_times``, the frame after the last is the first) when
asked; the motion comes from :func:`leafstudio.io.gltf.clip_motion`, the same samples the
glTF export bakes. Without them, the rigid leaf of eq. 9-13, pixel for pixel as before.

Files are written to a temporary name beside the target and renamed into place, so a
failed or interrupted render never leaves a truncated file under the requested name.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Generic, Protocol, Self, TypeVar

import moderngl
import numpy as np
from numpy.typing import NDArray
from PIL import Image

from leafstudio.io.gltf import clip_motion
from leafstudio.model import LeafModel
from leafstudio.motion import DeformParams, WindParams, loop_frame_times
from leafstudio.render.camera import OrbitCamera
from leafstudio.render.clip_files import (
    CLIP_SUFFIXES,
    MP4_CRF,
    atomic_target,
    check_clip_path,
    write_clip,
)
from leafstudio.render.renderer import LeafRenderer, RenderSettings

__all__ = [
    "CLIP_SUFFIXES",
    "MAX_CLIP_FRAMES",
    "MAX_SIZE_PX",
    "MP4_CRF",
    "STILL_SUFFIXES",
    "OffscreenBase",
    "OffscreenRenderer",
    "check_clip_path",
    "check_size",
    "clip_frames",
    "clip_times_s",
    "render_clip",
    "render_still",
    "standalone_context",
    "write_clip",
    "write_png",
]

UInt8Image = NDArray[np.uint8]
#: ``progress(frames_done, frames_total)``, called after each frame of a clip.
ProgressCallback = Callable[[int, int], None]

STILL_SUFFIXES = (".png",)
#: Largest width or height accepted (a safe renderbuffer size on any GL 3.3 driver).
MAX_SIZE_PX = 8192
#: Longest clip accepted, in frames (an hour at 30 fps).
MAX_CLIP_FRAMES = 108_000


def clip_times_s(seconds: float, fps: float) -> NDArray[np.float64]:
    """Frame times of a clip: ``i / fps`` for ``i = 0 .. round(seconds * fps) - 1``.

    Parameters
    ----------
    seconds : float
        Length of the clip, > 0.
    fps : float
        Frames per second, > 0.

    Returns
    -------
    ndarray
        At least one time.

    Examples
    --------
    >>> clip_times_s(0.1, 30.0).tolist()
    [0.0, 0.03333333333333333, 0.06666666666666667]
    """
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise ValueError(f"seconds: must be finite and > 0, got {seconds!r}")
    if not (math.isfinite(fps) and fps > 0.0):
        raise ValueError(f"fps: must be finite and > 0, got {fps!r}")
    frames = max(1, round(seconds * fps))
    if frames > MAX_CLIP_FRAMES:
        raise ValueError(f"seconds x fps: at most {MAX_CLIP_FRAMES} frames, got {frames}")
    return np.arange(frames, dtype=np.float64) / fps


def check_size(size: tuple[int, int]) -> tuple[int, int]:
    """`size` as ``(width, height)`` integers in 1..:data:`MAX_SIZE_PX`, or ValueError."""
    if len(size) != 2:
        raise ValueError(f"size: must be (width, height), got {size!r}")
    w, h = (int(v) for v in size)
    if not (1 <= w <= MAX_SIZE_PX and 1 <= h <= MAX_SIZE_PX) or (w, h) != tuple(size):
        raise ValueError(f"size: width and height must be integers in 1..{MAX_SIZE_PX}, got {size}")
    return w, h


# ---------------------------------------------------------------------------------------------
# the context


class _EglCurrent:
    """Save and restore whichever EGL context is current on this thread.

    Creating a standalone context makes it current and releasing it leaves none current,
    which would silently break a caller that has its own EGL context current (the test
    session's, or an application's). glcontext does not expose the current context, so
    this asks libEGL directly.
    """

    EGL_DRAW, EGL_READ = 0x3059, 0x305A

    def __init__(self) -> None:
        self._lib: Any = None
        name = ctypes.util.find_library("EGL") or "libEGL.so.1"
        try:
            lib = ctypes.CDLL(name)
            for fn in ("eglGetCurrentContext", "eglGetCurrentDisplay", "eglGetCurrentSurface"):
                getattr(lib, fn).restype = ctypes.c_void_p
            lib.eglGetCurrentSurface.argtypes = [ctypes.c_int]
            lib.eglMakeCurrent.argtypes = [ctypes.c_void_p] * 4
            lib.eglMakeCurrent.restype = ctypes.c_uint
            self._lib = lib
        except (OSError, AttributeError):  # no libEGL: nothing can be current
            self._lib = None
        self._saved: tuple[Any, Any, Any, Any] | None = None

    def save(self) -> None:
        lib = self._lib
        if lib is None:
            return
        context = lib.eglGetCurrentContext()
        if context:
            self._saved = (
                lib.eglGetCurrentDisplay(),
                lib.eglGetCurrentSurface(self.EGL_DRAW),
                lib.eglGetCurrentSurface(self.EGL_READ),
                context,
            )

    def restore(self) -> None:
        if self._lib is not None and self._saved is not None:
            self._lib.eglMakeCurrent(*self._saved)
        self._saved = None


@contextmanager
def standalone_context(ctx: moderngl.Context | None) -> Iterator[moderngl.Context]:
    """`ctx` as it is, or a new EGL context released afterwards (the caller's restored).

    Never in a process whose Qt widgets use GLX contexts on the same thread (libglvnd
    refuses to switch between them): the CLI and the tests run it in a child process.
    """
    if ctx is not None:
        yield ctx
        return
    current = _EglCurrent()
    current.save()
    try:
        own = moderngl.create_standalone_context(require=330, backend="egl")  # type: ignore[arg-type]
    except Exception:
        current.restore()
        raise
    try:
        yield own
    finally:
        own.release()
        current.restore()


class _Releasable(Protocol):
    def release(self) -> None: ...


_RendererT = TypeVar("_RendererT", bound=_Releasable)


class OffscreenBase(Generic[_RendererT]):
    """What the leaf's and the plant's offscreen renderers share: framebuffers, frames, release.

    A subclass sets ``ctx``, ``size``, ``samples`` (MSAA, 0: none), ``renderer`` (with a
    ``release()``), ``_previous_fbo`` (``ctx.fbo`` first) and ``_objects`` (``[]``), calls
    ``_make_framebuffers()``, draws into ``_msaa`` and returns ``_read_back()``. Leaving it
    as a context manager releases everything.
    """

    ctx: moderngl.Context
    size: tuple[int, int]
    samples: int
    renderer: _RendererT
    _previous_fbo: moderngl.Framebuffer | None
    _objects: list[Any]
    _resolved: moderngl.Framebuffer
    _msaa: moderngl.Framebuffer

    def _make_framebuffers(self) -> None:
        """The resolved framebuffer and, with samples, the multisampled one drawn into."""
        self._resolved = self._framebuffer(0)
        self._msaa = self._framebuffer(self.samples) if self.samples > 0 else self._resolved

    def _framebuffer(self, samples: int) -> moderngl.Framebuffer:
        colour = self.ctx.renderbuffer(self.size, 4, samples=samples)
        self._objects.append(colour)
        depth = self.ctx.depth_renderbuffer(self.size, samples=samples)
        self._objects.append(depth)
        fbo = self.ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
        self._objects.append(fbo)
        return fbo

    def _read_back(self) -> UInt8Image:
        """The frame drawn into ``_msaa``, resolved, as RGBA rows top first."""
        if self._msaa is not self._resolved:
            self.ctx.copy_framebuffer(dst=self._resolved, src=self._msaa)
        w, h = self.size
        data = self._resolved.read(components=4, alignment=1)
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 4)[::-1].copy()

    def release(self) -> None:
        """Release the renderer and the framebuffers (idempotent), binding the one before."""
        if self._objects and self._previous_fbo is not None:
            self._previous_fbo.use()
        self.renderer.release()
        for obj in reversed(self._objects):
            if obj is not None:
                obj.release()
        self._objects.clear()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


class OffscreenRenderer(OffscreenBase[LeafRenderer]):
    """A :class:`LeafRenderer` with its own framebuffers, returning frames as arrays.

    Parameters
    ----------
    ctx : moderngl.Context
        A current context (e.g. an EGL standalone one).
    size : (width, height)
        Frame size in pixels.
    samples : int, keyword-only
        MSAA samples, 0 (none) or 2, 4, ... up to ``ctx.max_samples`` (more are clamped).
    settings : RenderSettings, optional

    Notes
    -----
    Frames come back as ``(height, width, 4)`` uint8 RGBA, top row first (an image, not
    GL's bottom-up rows).
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        size: tuple[int, int],
        *,
        samples: int = 4,
        settings: RenderSettings | None = None,
    ) -> None:
        self.ctx = ctx
        self.size = check_size(size)
        if samples < 0:
            raise ValueError(f"samples: must be >= 0, got {samples}")
        self.samples = min(int(samples), int(ctx.max_samples))
        # Bound again before our framebuffers go: moderngl re-binds the last framebuffer
        # used whenever it makes a new one, and binding a released one is a GL error.
        self._previous_fbo = ctx.fbo
        self.renderer = LeafRenderer(ctx, settings)
        self._objects = []
        self._make_framebuffers()

    @property
    def settings(self) -> RenderSettings:
        """The renderer's settings (mutable)."""
        return self.renderer.settings

    def set_model(self, model: LeafModel, *, deform: DeformParams | None = None) -> None:
        """Upload `model` (releasing the previous one), with its mode fields for `deform`."""
        self.renderer.set_model(model, deform=deform)

    def render(self, pose: Any, camera: OrbitCamera, *, deform_weights: Any = None) -> UInt8Image:
        """One frame at `pose` (a 4 x 4 transform or a one-time LeafPose) as RGBA.

        `deform_weights`: the six mode weights of this frame (see :meth:`LeafRenderer.render`).
        """
        self.renderer.render(self._msaa, pose, camera, deform_weights=deform_weights)
        return self._read_back()


def _camera_for(model: LeafModel, size: tuple[int, int], camera: OrbitCamera | None) -> OrbitCamera:
    return (
        camera if camera is not None else OrbitCamera().frame_model(model, aspect=size[0] / size[1])
    )


# ---------------------------------------------------------------------------------------------
# stills and clips


def render_still(
    model: LeafModel,
    t_s: float,
    size: tuple[int, int] = (1280, 720),
    *,
    samples: int = 4,
    camera: OrbitCamera | None = None,
    settings: RenderSettings | None = None,
    ctx: moderngl.Context | None = None,
    deform: DeformParams | None = None,
    wind: WindParams | None = None,
) -> UInt8Image:
    """The leaf at time `t_s` of its motion (paper eq. 9-13), as an RGBA image.

    Parameters
    ----------
    model : LeafModel
        The leaf and its motion parameters.
    t_s : float
        Time in seconds (>= 0).
    size : (width, height)
        Pixels.
    samples : int, keyword-only
        MSAA samples (0 = off; default 4).
    camera : OrbitCamera, optional
        Default: :meth:`OrbitCamera.frame_model` for this size.
    settings : RenderSettings, optional
        Scene options.
    ctx : moderngl.Context, optional
        A current context to use; default: a new EGL standalone context, released after
        (any EGL context current before stays current).
    deform, wind : keyword-only, optional
        Bend the blade / pose it in this wind (:func:`~leafstudio.io.gltf.clip_motion`).

    Returns
    -------
    ndarray, shape (height, width, 4), uint8
        Top row first.
    """
    if not (math.isfinite(t_s) and t_s >= 0.0):
        raise ValueError(f"t_s: must be finite and >= 0, got {t_s!r}")
    size = check_size(size)
    motion = clip_motion(model.motion, np.array([float(t_s)]), deform=deform, wind=wind)
    with (
        standalone_context(ctx) as context,
        OffscreenRenderer(context, size, samples=samples, settings=settings) as off,
    ):
        off.set_model(model, deform=deform)
        cam = _camera_for(model, size, camera)
        return off.render(motion.transforms[0], cam, deform_weights=motion.weights[0])


def write_png(rgba: UInt8Image, path: str | os.PathLike[str]) -> Path:
    """Write an RGBA (or RGB) uint8 image as PNG, atomically; returns the path."""
    target = Path(path)
    with atomic_target(target) as tmp:
        Image.fromarray(np.ascontiguousarray(rgba)).save(tmp, format="PNG")
    return target


def render_clip(
    model: LeafModel,
    seconds: float,
    fps: float,
    size: tuple[int, int],
    path: str | os.PathLike[str],
    *,
    samples: int = 4,
    camera: OrbitCamera | None = None,
    settings: RenderSettings | None = None,
    progress: ProgressCallback | None = None,
    ctx: moderngl.Context | None = None,
    deform: DeformParams | None = None,
    wind: WindParams | None = None,
    loop_s: float | None = None,
) -> int:
    """Render `seconds` of the leaf's motion at `fps` to an ``.mp4`` or ``.gif`` file.

    Parameters
    ----------
    model : LeafModel
        The leaf and its motion parameters (the channels' seeds fix the motion).
    seconds, fps : float
        Clip length and frame rate; frames at :func:`clip_times_s`.
    size : (width, height)
        Pixels.
    path : path-like
        The file; its suffix picks the format (see the module notes).
    samples : int, keyword-only
        MSAA samples.
    camera : OrbitCamera, optional
        Default: :meth:`OrbitCamera.frame_model` for this size.
    settings : RenderSettings, optional
        Scene options.
    progress : callable, optional
        ``progress(done, total)`` after each frame.
    ctx : moderngl.Context, optional
        As for :func:`render_still`.
    deform, wind : keyword-only, optional
        Bend the blade / move the leaf in this wind.
    loop_s : float, keyword-only, optional
        A seamless loop of this length (replacing `seconds`): frames at
        ``loop_frame_times(loop_s, fps)``; the frame after the last equals the first, so a
        player repeating the clip shows no seam. ``loop_s * fps`` must be whole.

    Returns
    -------
    int
        The number of frames written.

    Raises
    ------
    ValueError
        For a suffix other than ``.mp4`` / ``.gif``, or bad times or size.
    RuntimeError
        If ffmpeg fails.
    """
    target = check_clip_path(path)
    size = check_size(size)
    times = clip_times_s(seconds, fps) if loop_s is None else loop_frame_times(loop_s, fps)
    motion = clip_motion(model.motion, times, deform=deform, wind=wind, loop_s=loop_s)
    transforms, weights = motion.transforms, motion.weights if deform is not None else None
    total = len(times)

    with (
        standalone_context(ctx) as context,
        OffscreenRenderer(context, size, samples=samples, settings=settings) as off,
    ):
        off.set_model(model, deform=deform)
        cam = _camera_for(model, size, camera)

        def frame(i: int) -> UInt8Image:
            return off.render(
                transforms[i], cam, deform_weights=None if weights is None else weights[i]
            )

        write_clip(target, clip_frames(frame, total, progress), frame, total, size, fps)
    return total


def clip_frames(
    frame: Callable[[int], UInt8Image], total: int, progress: ProgressCallback | None = None
) -> Iterator[UInt8Image]:
    """Frames ``frame(0)`` .. ``frame(total - 1)``, calling ``progress(done, total)`` after each."""
    for i in range(total):
        yield frame(i)
        if progress is not None:
            progress(i + 1, total)
