"""``leafstudio export --loop`` and ``leafstudio render --loop``: clips that close on frame 0.

The export's last key (t = --seconds) holds the first key's pose and mode weights, the keys
are i / fps, and the seam step is within the clip's 99th percentile of steps; the model's
own deformation and wind are baked (morph weights animated). A loop must be a whole number
of frames, for both commands (exit 2, one line). The render test writes a small GIF of
--seconds x --fps frames in a child process (it skips without an EGL context).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from PIL import Image

from leafstudio.cli import main
from leafstudio.paths import samples_dir

SAMPLE = samples_dir() / "cornus_sample_leaf.json"


def _floats(gltf: pygltflib.GLTF2, index: int, width: int) -> np.ndarray:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    data = np.frombuffer(gltf.binary_blob(), "<f4", count=accessor.count * width, offset=start)
    return data.reshape(-1, width).astype(np.float64)


def test_export_loop_closes_on_the_first_key(tmp_path: Path) -> None:
    out = tmp_path / "loop.glb"
    assert (
        main(["export", str(SAMPLE), "-o", str(out), "--seconds", "4", "--fps", "15", "--loop"])
        == 0
    )
    gltf = pygltflib.GLTF2().load_binary(out)
    animation = gltf.animations[0]
    paths = {c.target.path: animation.samplers[c.sampler] for c in animation.channels}
    times = _floats(gltf, paths["rotation"].input, 1)[:, 0]
    np.testing.assert_allclose(times, np.arange(61) / 15.0, atol=1e-6)
    q = _floats(gltf, paths["rotation"].output, 4)
    shift = _floats(gltf, paths["translation"].output, 3)
    # the same rotation (up to the quaternion's sign) and shift at t = T as at t = 0
    assert abs(abs(float(q[-1] @ q[0])) - 1.0) < 1e-6
    np.testing.assert_allclose(shift[-1], shift[0], atol=1e-9)
    assert "weights" in paths  # the sample's blade bends: its morph weights are animated
    w = _floats(gltf, paths["weights"].output, 1).reshape(-1, 6)
    np.testing.assert_array_equal(w[-1], w[0])
    assert np.abs(w).max() > 0.0
    # the seam: no larger a step than the clip's own (rotation angle between keys)
    angles = 2.0 * np.arccos(np.clip(np.abs(np.einsum("ij,ij->i", q[1:], q[:-1])), 0.0, 1.0))
    weight_steps = np.abs(np.diff(w, axis=0)).max(axis=1)
    assert angles[-1] <= np.percentile(angles[:-1], 99)
    assert weight_steps[-1] <= np.percentile(weight_steps[:-1], 99)


@pytest.mark.parametrize("command", ["export", "render"])
def test_a_loop_must_be_whole_frames(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / ("x.glb" if command == "export" else "x.gif")
    argv = [command, str(SAMPLE), "-o", str(out), "--seconds", "1.01", "--fps", "30", "--loop"]
    assert main(argv) == 2
    assert "whole number" in capsys.readouterr().err
    assert not out.exists()


def test_render_loop_writes_seconds_times_fps_frames(tmp_path: Path) -> None:
    # In a child process: its EGL context must not share this one with Qt's GLX contexts.
    out = tmp_path / "loop.gif"
    argv = ["render", str(SAMPLE), "-o", str(out), "--seconds", "1", "--fps", "8"]
    done = subprocess.run(
        [sys.executable, "-m", "leafstudio", *argv, "--size", "64x48", "--loop"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if done.returncode == 1 and "failed" in done.stderr:
        pytest.skip(f"no OpenGL context to render with: {done.stderr.strip()}")
    assert done.returncode == 0, done.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 8
        assert gif.size == (64, 48)
