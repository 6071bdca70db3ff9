"""Clip and still files: the MP4 and GIF encoders with fixed settings, atomic targets.

Used by the leaf's and the plant's off-screen renderers (:mod:`leafstudio.render.offscreen`,
:mod:`leafstudio.render.plant_offscreen`), whose module notes give the settings: MP4 is
H.264 by the ``imageio-ffmpeg`` wheel's ffmpeg (CRF :data:`MP4_CRF`, preset medium, one
thread, ``bitexact``, no metadata), GIF one 256-colour palette for the whole clip with
Floyd-Steinberg dithering. Every file is written to a temporary name beside its target
and renamed into place (:func:`atomic_target`), so a failed or interrupted write never
leaves a truncated file under the requested name.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

__all__ = ["CLIP_SUFFIXES", "MP4_CRF", "atomic_target", "check_clip_path", "write_clip"]

UInt8Image = NDArray[np.uint8]

CLIP_SUFFIXES = (".mp4", ".gif")
#: x264's constant rate factor for MP4 clips (18: visually lossless for this content).
MP4_CRF = 18


def check_clip_path(path: str | os.PathLike[str]) -> Path:
    """`path` as a Path if its suffix is a clip's (``.mp4``, ``.gif``), else ValueError."""
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in CLIP_SUFFIXES:
        raise ValueError(
            f"{target.name}: clips are {' or '.join(CLIP_SUFFIXES)} (a still is .png), "
            f"got {suffix or 'no suffix'!r}"
        )
    return target


def write_clip(
    target: Path,
    frames: Iterator[UInt8Image],
    frame: Callable[[int], UInt8Image],
    total: int,
    size: tuple[int, int],
    fps: float,
) -> None:
    """Encode `frames` (`total` of them, `size`) at `fps` into `target`, atomically.

    The suffix (:func:`check_clip_path`) picks the encoder, with the fixed settings of the
    module notes; `frame(i)` renders frame i again (the GIF's palette samples frames).
    """
    with atomic_target(target) as tmp:
        if target.suffix.lower() == ".mp4":
            _write_mp4(frames, tmp, size, fps)
        else:
            _write_gif(frames, frame, total, tmp, fps)


def _write_mp4(frames: Iterator[UInt8Image], path: Path, size: tuple[int, int], fps: float) -> None:
    try:
        import imageio_ffmpeg  # type: ignore[import-untyped]
    except ImportError as error:  # pragma: no cover - a declared dependency
        raise RuntimeError("MP4 output needs the imageio-ffmpeg package") from error
    w, h = size
    even = (w + w % 2, h + h % 2)
    writer = imageio_ffmpeg.write_frames(
        str(path),
        even,
        fps=fps,
        codec="libx264",
        pix_fmt_in="rgb24",
        pix_fmt_out="yuv420p",
        quality=None,
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=[
            "-crf",
            str(MP4_CRF),
            "-preset",
            "medium",
            "-threads",
            "1",
            "-fflags",
            "+bitexact",
            "-flags:v",
            "+bitexact",
            "-map_metadata",
            "-1",
            "-f",
            "mp4",
        ],
    )
    writer.send(None)  # start ffmpeg
    try:
        for frame in frames:
            rgb = frame[..., :3]
            if even != (w, h):
                rgb = np.pad(rgb, ((0, even[1] - h), (0, even[0] - w), (0, 0)), mode="edge")
            writer.send(np.ascontiguousarray(rgb))
    except OSError as error:
        raise RuntimeError(f"ffmpeg failed while writing {path.name}: {error}") from error
    finally:
        writer.close()


def _write_gif(
    frames: Iterator[UInt8Image],
    frame: Callable[[int], UInt8Image],
    total: int,
    path: Path,
    fps: float,
) -> None:
    # One palette for the whole clip, so colours do not flicker: from up to 8 frames spread
    # over it (rendered once more here; rendering is deterministic), side by side.
    picks = np.unique(np.linspace(0, total - 1, min(total, 8)).round().astype(int))
    mosaic = Image.fromarray(np.concatenate([frame(int(i))[..., :3] for i in picks], axis=1))
    palette = mosaic.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    quantized = (
        Image.fromarray(np.ascontiguousarray(f[..., :3])).quantize(
            palette=palette, dither=Image.Dither.FLOYDSTEINBERG
        )
        for f in frames
    )
    first = next(quantized)
    duration_ms = max(20, round(1000.0 / fps / 10.0) * 10)  # GIF delays are centiseconds
    first.save(
        path,
        format="GIF",
        save_all=True,
        append_images=quantized,
        duration=duration_ms,
        loop=0,
        optimize=False,
        disposal=1,
    )


@contextmanager
def atomic_target(target: Path) -> Iterator[Path]:
    """A temporary path beside `target` (same suffix) that replaces it on success."""
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"{target}: folder {folder} does not exist")
    fd, name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=folder)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o644 & ~_umask())
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
