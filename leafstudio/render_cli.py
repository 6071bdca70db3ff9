"""``leafstudio render``: a leaf model or a plant to a still (PNG) or a clip (MP4, GIF) in the wind.

::

    leafstudio render LEAF.json -o OUT.(png|mp4|gif) [--seconds S] [--fps F] [--size WxH] [--t T]
    leafstudio render PLANT.json -o OUT.(png|mp4|gif) [the same options, and --loop]

A ``.png`` is the leaf at time ``--t``; ``.mp4`` and ``.gif`` are ``--seconds`` of its
motion (paper eq. 9-13) at ``--fps``, with a progress bar on stderr. The same model (its
motion seeds) and options give the same bytes. A plant file (``docs/plant.md``, recognised by
:func:`~leafstudio.io.gltf_plant.is_plant_file` as the export command does) is drawn whole, every
leaf in its coherent wind (:mod:`leafstudio.render.plant_offscreen`), with the same options,
outputs and exit codes. :func:`run_render` does the work; :func:`add_render_parser` describes
the options for ``leafstudio.cli``.

Times are bounded for every command that animates (``render``, ``export``, ``motion``):
``--seconds`` and ``--t`` are at most :data:`MAX_SECONDS` (an hour, as a noise channel's
phase and period), so neither the frame count nor the span of time a command works through
can grow without bound; :func:`check_seconds_fps` gives the one-line message.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

__all__ = [
    "LOOP_HELP",
    "MAX_SECONDS",
    "add_render_parser",
    "check_seconds_fps",
    "check_time",
    "living_options",
    "parse_size",
    "run_render",
]

#: Longest span of time a command animates or samples, in seconds (an hour, the longest
#: period and phase of a noise channel). It bounds the work of a clip whatever its frame rate:
#: every segment of noise over the span is drawn, however sparse the frames.
MAX_SECONDS = 3600.0

_SIZE = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> ``(1280, 720)``.

    Raises
    ------
    ValueError
        Unless the text is ``WIDTHxHEIGHT`` with both between 16 and the renderer's limit.

    Examples
    --------
    >>> parse_size("640x360")
    (640, 360)
    """
    from leafstudio.render.offscreen import MAX_SIZE_PX

    match = _SIZE.match(text)
    if match is None:
        raise ValueError(f"--size: expected WIDTHxHEIGHT such as 1280x720, got {text!r}")
    w, h = int(match.group(1)), int(match.group(2))
    if not (16 <= w <= MAX_SIZE_PX and 16 <= h <= MAX_SIZE_PX):
        raise ValueError(f"--size: width and height must be in 16..{MAX_SIZE_PX}, got {w}x{h}")
    return w, h


def _shown(value: float) -> str:
    """`value` for a message: ``repr`` of a float, at most 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else f"{text[:20]}...({len(text)} characters)"


def check_seconds_fps(
    seconds: float, fps: float, max_frames: int, *, endpoint: bool = False
) -> int:
    """Check a command's ``--seconds`` and ``--fps``; return its number of frames.

    Parameters
    ----------
    seconds : float
        Span of time, finite, > 0 and at most :data:`MAX_SECONDS`.
    fps : float
        Frames (keyframes, rows) per second, finite and > 0.
    max_frames : int
        Most frames the command makes.
    endpoint : bool, keyword-only
        True when the frames are ``i / fps`` for ``i = 0 .. floor(seconds * fps)`` (both ends,
        as ``motion`` and ``export``); False for ``round(seconds * fps)`` frames, at least one
        (a clip of ``render``).

    Returns
    -------
    int
        The number of frames, 1 to `max_frames`.

    Raises
    ------
    ValueError
        A one-line message naming ``--seconds`` or ``--fps``.

    Examples
    --------
    >>> check_seconds_fps(2.0, 30.0, 1000), check_seconds_fps(2.0, 30.0, 1000, endpoint=True)
    (60, 61)
    """
    seconds_f, fps_f = float(seconds), float(fps)
    if not (math.isfinite(seconds_f) and seconds_f > 0.0):
        raise ValueError(f"--seconds: must be > 0 and finite, got {_shown(seconds_f)}")
    if seconds_f > MAX_SECONDS:
        raise ValueError(f"--seconds: at most {MAX_SECONDS:g} s (an hour), got {_shown(seconds_f)}")
    if not (math.isfinite(fps_f) and fps_f > 0.0):
        raise ValueError(f"--fps: must be > 0 and finite, got {_shown(fps_f)}")
    product = seconds_f * fps_f
    if math.isfinite(product):
        frames = math.floor(product) + 1 if endpoint else max(1, round(product))
        if frames <= max_frames:
            return frames
    raise ValueError(
        f"--seconds x --fps: at most {max_frames} frames, "
        f"got {_shown(seconds_f)} s x {_shown(fps_f)} fps"
    )


def check_time(t: float) -> float:
    """Check a still's ``--t``: finite, in [0, :data:`MAX_SECONDS`]; return it as a float.

    Raises
    ------
    ValueError
        A one-line message naming ``--t``.
    """
    t_f = float(t)
    if not (math.isfinite(t_f) and 0.0 <= t_f <= MAX_SECONDS):
        raise ValueError(f"--t: must be finite and in [0, {MAX_SECONDS:g}] s, got {_shown(t_f)}")
    return t_f


def add_render_parser(commands: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``render`` subcommand to `commands` (``parser.add_subparsers()``)."""
    render = commands.add_parser(
        "render",
        help="render a leaf model or a plant as a still (PNG) or a clip in the wind (MP4, GIF)",
        description="Render LEAF.json with its wind motion: OUT.png is the leaf at --t, "
        "OUT.mp4 and OUT.gif are --seconds of motion at --fps. A plant file (PLANT.json, "
        "docs/plant.md) renders the whole plant, stem and every leaf in its coherent wind, "
        "with the same options. Deterministic: the same file and options write the same bytes.",
    )
    render.add_argument(
        "model", metavar="LEAF.json", help="a leaf model file or a plant file (PLANT.json)"
    )
    render.add_argument("-o", "--out", required=True, metavar="OUT", help=".png, .mp4 or .gif")
    render.add_argument(
        "--seconds", type=float, default=5.0, help="clip length, at most 3600 (default 5)"
    )
    render.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    render.add_argument("--size", default="1280x720", help="WIDTHxHEIGHT (default 1280x720)")
    render.add_argument(
        "--t", type=float, default=0.0, help="time of a still, 0 to 3600 s (default 0)"
    )
    render.add_argument("--loop", action="store_true", help=LOOP_HELP)


#: The ``render`` command's ``--loop`` help.
LOOP_HELP = (
    "make a seamless loop of --seconds: the frame after the last equals the first (every "
    "channel and the gusts loop, and for a leaf every mode of the blade too; a plant's leaves "
    "are rigid); --seconds x --fps must be whole"
)


def living_options(model: Any, *, seconds: float, fps: float, loop: bool) -> dict[str, Any]:
    """The keyword arguments that animate `model` as the app does, for export and clips.

    ``seconds``, ``fps``, the model's own ``deform`` and ``wind`` (read with
    ``getattr(model.motion, ..., None)``) and ``loop_s`` (``seconds`` when `loop`, else
    None). A switched-off deformation and the still reference wind (``WindParams()``, whose
    pose is eq. 9-13) are passed as None, so a rigid leaf's file and clip are today's, byte
    for byte.
    """
    from leafstudio.motion import WindParams

    deform = getattr(model.motion, "deform", None)
    wind = getattr(model.motion, "wind", None)
    return {
        "seconds": seconds,
        "fps": fps,
        "deform": deform if deform is not None and deform.enabled else None,
        "wind": None if wind is None or wind == WindParams() else wind,
        "loop_s": float(seconds) if loop else None,
    }


class _ProgressBar:
    """``[#####.....]  45/150 frames  2.1 s`` on one line of a terminal (or a log)."""

    def __init__(self, stream: TextIO, label: str, width: int = 30) -> None:
        self.stream, self.label, self.width = stream, label, width
        self.start = time.monotonic()
        self.tty = bool(getattr(stream, "isatty", lambda: False)())
        self._last_decile = -1

    def __call__(self, done: int, total: int) -> None:
        fraction = done / total if total else 1.0
        if not self.tty:  # a log: one line per tenth, not a carriage-return storm
            decile = int(fraction * 10)
            if decile == self._last_decile and done != total:
                return
            self._last_decile = decile
        filled = round(self.width * fraction)
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.monotonic() - self.start
        end = "\n" if (done == total or not self.tty) else ""
        self.stream.write(f"\r{self.label} [{bar}] {done}/{total} frames {elapsed:.1f} s{end}")
        self.stream.flush()


def run_render(
    model_path: str | Path,
    out: str | Path,
    *,
    seconds: float = 5.0,
    fps: float = 30.0,
    size: str = "1280x720",
    t: float = 0.0,
    loop: bool = False,
    stderr: TextIO | None = None,
) -> int:
    """Render the leaf model or plant at `model_path` to `out`; the ``leafstudio render`` command.

    Parameters
    ----------
    model_path : path-like
        A leaf model file (``leafstudio.io.load_leaf``) or a plant file
        (``leafstudio.io.load_plant``, its leaf models from its folder).
    out : path-like
        ``.png`` (a still at `t`), ``.mp4`` or ``.gif`` (a clip).
    seconds, fps : float, keyword-only
        Clip length (at most :data:`MAX_SECONDS`) and frame rate (clips only).
    size : str, keyword-only
        ``"WIDTHxHEIGHT"``.
    t : float, keyword-only
        Time of the still, in seconds (0 to :data:`MAX_SECONDS`).
    loop : bool, keyword-only
        Clips only: a seamless loop of `seconds` (``seconds * fps`` whole frames).
    stderr : text stream, keyword-only
        Where errors and the progress bar go (default ``sys.stderr``).

    Returns
    -------
    int
        0 on success; 2 with a one-line message on stderr for a bad size, an unknown
        suffix, bad times, a model or plant that cannot be read (a missing or broken leaf
        model file, a reference outside the plant's folder), a plant whose wind has not
        reached a leaf, or a folder that does not exist; 1 when rendering or encoding itself
        fails (no OpenGL, ffmpeg error). Nothing is written unless it returns 0.
    """
    err = sys.stderr if stderr is None else stderr
    target = Path(out)
    from leafstudio.io.gltf_plant import is_plant_file

    try:
        output = _checked_output(target, size, seconds=seconds, fps=fps, t=t, loop=loop)
    except (ValueError, OSError) as error:
        print(f"{_PREFIX}: {error}", file=err)
        return 2
    job = _plant_job if is_plant_file(model_path) else _leaf_job
    try:
        draw = job(Path(model_path), output)
    except _BadInputError as error:
        print(f"{_PREFIX}: {error}", file=err)
        return 2
    try:
        draw(_ProgressBar(err, target.name))
    except Exception as error:  # no EGL context, a GL or ffmpeg failure: report, don't trace
        print(
            f"{_PREFIX}: rendering {target.name} failed: {type(error).__name__}: {error}",
            file=err,
        )
        return 1
    return 0


_PREFIX = "leafstudio render"
#: What renders once the inputs are read: ``draw(progress)``, raising when rendering fails.
_Draw = Callable[[Callable[[int, int], None]], object]


class _BadInputError(Exception):
    """An input that cannot be rendered: its one-line message, exit code 2."""


@dataclass(frozen=True)
class _Output:
    """What one render writes, checked (:func:`_checked_output`): the file, size and times.

    Attributes
    ----------
    target : Path
        The output file (its suffix picks still or clip).
    dims : (width, height)
        Pixels.
    seconds, fps : float
        The clip's length and frame rate.
    t : float
        The still's time.
    loop : bool
        A clip that loops over `seconds`.
    """

    target: Path
    dims: tuple[int, int]
    seconds: float
    fps: float
    t: float
    loop: bool

    @property
    def still(self) -> bool:
        """True for a still (``.png``), False for a clip."""
        return _is_still(self.target)


def _checked_output(
    target: Path, size: str, *, seconds: float, fps: float, t: float, loop: bool
) -> _Output:
    """The size, suffix, times and folder of `target` checked; return them as an output."""
    from leafstudio.motion import loop_frame_times
    from leafstudio.render.offscreen import (
        CLIP_SUFFIXES,
        MAX_CLIP_FRAMES,
        STILL_SUFFIXES,
        clip_times_s,
    )

    suffix = target.suffix.lower()
    dims = parse_size(size)
    if suffix not in STILL_SUFFIXES + CLIP_SUFFIXES:
        known = ", ".join(STILL_SUFFIXES + CLIP_SUFFIXES)
        raise ValueError(f"{target.name}: unknown output type {suffix or '(none)'!r}: use {known}")
    if suffix in CLIP_SUFFIXES:
        check_seconds_fps(seconds, fps, MAX_CLIP_FRAMES)
        clip_times_s(seconds, fps)  # the renderer's own rules too
        if loop:
            loop_frame_times(seconds, fps)  # a whole number of frames
    else:
        check_time(t)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise ValueError(f"{target}: folder {folder} does not exist")
    return _Output(target, dims, seconds=seconds, fps=fps, t=t, loop=loop)


def _is_still(target: Path) -> bool:
    from leafstudio.render.offscreen import STILL_SUFFIXES

    return target.suffix.lower() in STILL_SUFFIXES


def _leaf_job(path: Path, out: _Output) -> _Draw:
    """Read the leaf model (:class:`_BadInputError` if it cannot be); return what renders it."""
    from leafstudio.io import LeafModelError, load_leaf

    try:
        model = load_leaf(path)
    except LeafModelError as error:
        raise _BadInputError(f"cannot read the model: {error}") from error
    except (ValueError, OSError) as error:
        raise _BadInputError(str(error)) from error
    options = living_options(model, seconds=out.seconds, fps=out.fps, loop=out.loop)

    def draw(progress: Callable[[int, int], None]) -> object:
        from leafstudio.render.offscreen import render_clip, render_still, write_png

        if out.still:
            deform, wind = options["deform"], options["wind"]
            still = render_still(model, out.t, out.dims, deform=deform, wind=wind)
            return write_png(still, out.target)
        return render_clip(model, size=out.dims, path=out.target, progress=progress, **options)

    return draw


def _plant_job(path: Path, out: _Output) -> _Draw:
    """Read the plant and its leaf models, check its wind reaches every leaf; return the render.

    The still is at ``out.t``, a clip starts at 0 (looped: ``out.seconds`` long); a leaf the
    endless wind has not reached by then is a bad input (its lead, ``docs/plant.md``), named
    with the file.
    """
    from leafstudio.io import LeafModelError, load_plant, load_plant_leaves
    from leafstudio.render.plant_offscreen import plant_transforms

    still = out.still
    loop_s = float(out.seconds) if out.loop and not still else None
    try:
        plant = load_plant(path)
        models = load_plant_leaves(plant, path)
        plant_transforms(plant, [float(out.t) if still else 0.0], loop_s)
    except LeafModelError as error:  # names the plant file (and the leaf file) already
        raise _BadInputError(f"cannot read the plant: {error}") from error
    except (ValueError, OSError) as error:
        raise _BadInputError(f"{path.name}: {error}") from error

    def draw(progress: Callable[[int, int], None]) -> object:
        from leafstudio.render.offscreen import write_png
        from leafstudio.render.plant_offscreen import render_plant_clip, render_plant_still

        if still:
            return write_png(render_plant_still(plant, models, out.t, out.dims), out.target)
        return render_plant_clip(
            plant,
            models,
            seconds=out.seconds,
            fps=out.fps,
            size=out.dims,
            path=out.target,
            loop_s=loop_s,
            progress=progress,
        )

    return draw
