"""Offscreen stills and clips, and ``leafstudio render``: right sizes, same bytes every time.

Rendering is deterministic and the encoders run with fixed settings, so rendering the
same leaf twice must give byte-identical PNG, MP4 and GIF files.
"""

from __future__ import annotations

import dataclasses
import io
import subprocess
import sys
from pathlib import Path

import moderngl
import numpy as np
import pytest
from PIL import Image

from leafstudio.io import load_leaf, save_leaf
from leafstudio.model import LeafModel
from leafstudio.paths import samples_dir
from leafstudio.render.offscreen import clip_times_s, render_clip, render_still
from leafstudio.render_cli import parse_size, run_render

SAMPLE = samples_dir() / "cornus_sample_leaf.json"


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return load_leaf(SAMPLE)


def test_still_is_deterministic_and_sized(gl_ctx: moderngl.Context, model: LeafModel) -> None:
    a = render_still(model, 1.25, (320, 180), ctx=gl_ctx)
    b = render_still(model, 1.25, (320, 180), ctx=gl_ctx)
    assert a.shape == (180, 320, 4) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert (a[..., 3] == 255).all()
    # Another time, another pose: a different picture.
    assert not np.array_equal(a, render_still(model, 3.0, (320, 180), ctx=gl_ctx))


def test_still_in_its_own_context_leaves_the_callers_current(
    gl_ctx: moderngl.Context, model: LeafModel
) -> None:
    own = render_still(model, 0.5, (160, 90), samples=0)  # creates and releases an EGL context
    shared = render_still(model, 0.5, (160, 90), samples=0, ctx=gl_ctx)
    assert np.array_equal(own, shared)
    # The session context is still current: this would fail (or crash) otherwise.
    fbo = gl_ctx.simple_framebuffer((4, 4))
    fbo.use()
    fbo.clear(1.0, 0.0, 0.0, 1.0)
    assert fbo.read(components=4)[:4] == b"\xff\x00\x00\xff"
    fbo.release()
    gl_ctx.extra["parking_fbo"].use()


def test_clip_times() -> None:
    assert len(clip_times_s(5.0, 30.0)) == 150
    assert len(clip_times_s(0.01, 30.0)) == 1
    with pytest.raises(ValueError):
        clip_times_s(0.0, 30.0)
    with pytest.raises(ValueError):
        clip_times_s(1.0, float("nan"))


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_clip_bytes_are_identical_for_the_same_seed(
    gl_ctx: moderngl.Context, model: LeafModel, tmp_path: Path, suffix: str
) -> None:
    calls: list[tuple[int, int]] = []
    first, second = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    n = render_clip(
        model, 0.6, 10.0, (161, 91), first, ctx=gl_ctx, progress=lambda d, t: calls.append((d, t))
    )
    assert n == 6 and calls == [(i, 6) for i in range(1, 7)]
    render_clip(model, 0.6, 10.0, (161, 91), second, ctx=gl_ctx)
    assert first.read_bytes() == second.read_bytes()
    assert first.stat().st_size > 1000
    assert not list(tmp_path.glob(".*")), "no temporary files left behind"
    if suffix == ".gif":
        with Image.open(first) as gif:
            assert getattr(gif, "n_frames", 1) == 6 and gif.size == (161, 91)
    else:
        import imageio_ffmpeg  # type: ignore[import-untyped]

        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(first))
        assert frames == 6
    # A different seed moves the leaf differently: different bytes.
    other = tmp_path / f"c{suffix}"
    channel = dataclasses.replace(model.motion.channel_x, seed=99)
    moved = dataclasses.replace(model, motion=model.motion.with_changes(channel_x=channel))
    render_clip(moved, 0.6, 10.0, (161, 91), other, ctx=gl_ctx)
    assert other.read_bytes() != first.read_bytes()


def test_clip_refuses_other_suffixes(model: LeafModel, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="mp4"):
        render_clip(model, 1.0, 10.0, (64, 36), tmp_path / "a.png")


def test_parse_size() -> None:
    assert parse_size("1280x720") == (1280, 720)
    assert parse_size(" 64 X 48 ") == (64, 48)
    for bad in ("1280", "1280x", "x720", "0x10", "1280x720x3", "99999x10", "-5x10"):
        with pytest.raises(ValueError, match="--size"):
            parse_size(bad)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ({"out": "a.mov"}, "unknown output type '.mov'"),
        ({"out": "a"}, "unknown output type"),
        ({"out": "a.png", "size": "12x"}, "--size"),
        ({"out": "a.mp4", "fps": 0.0}, "fps"),
        ({"out": "a.png", "t": -1.0}, "--t"),
        ({"out": "missing/a.png"}, "does not exist"),
    ],
)
def test_cli_errors_are_one_line_and_return_2(
    tmp_path: Path, args: dict[str, object], message: str
) -> None:
    err = io.StringIO()
    out = tmp_path / str(args.pop("out"))
    assert run_render(SAMPLE, out, stderr=err, **args) == 2  # type: ignore[arg-type]
    text = err.getvalue()
    assert text.count("\n") == 1 and message in text and text.startswith("leafstudio render: ")
    assert not out.exists()


def test_cli_unreadable_model_returns_2(tmp_path: Path) -> None:
    broken = tmp_path / "leaf.json"
    broken.write_text("{not json")
    err = io.StringIO()
    assert run_render(broken, tmp_path / "a.png", stderr=err) == 2
    assert err.getvalue().startswith("leafstudio render: cannot read the model: ")
    assert err.getvalue().count("\n") == 1


@pytest.mark.slow
def test_cli_png_and_clip_are_deterministic_across_processes(
    tmp_path: Path, model: LeafModel
) -> None:
    """The command as a user runs it, in fresh processes: same bytes twice."""
    leaf = tmp_path / "leaf.json"
    save_leaf(model, leaf)
    script = (
        "import sys; from leafstudio.render_cli import run_render; "
        "sys.exit(run_render(sys.argv[1], sys.argv[2], seconds=0.4, fps=10, size='96x64', t=2.0))"
    )
    outputs: dict[str, list[bytes]] = {".png": [], ".mp4": []}
    for run in range(2):
        for suffix, chunks in outputs.items():
            out = tmp_path / f"run{run}{suffix}"
            done = subprocess.run(
                [sys.executable, "-c", script, str(leaf), str(out)],
                capture_output=True,
                text=True,
                timeout=120,
                check=False,
            )
            assert done.returncode == 0, done.stderr
            if suffix == ".mp4":
                assert "4/4 frames" in done.stderr  # the progress bar
            chunks.append(out.read_bytes())
    for chunks in outputs.values():
        assert chunks[0] == chunks[1]
    with Image.open(io.BytesIO(outputs[".png"][0])) as png:
        assert png.size == (96, 64) and png.mode == "RGBA"
