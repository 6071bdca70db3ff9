"""The README's "Use it from Python" block runs as it is and does what it says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from leafstudio.io import load_leaf
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.render

README = Path(__file__).resolve().parents[2] / "README.md"


def python_block() -> str:
    text = README.read_text("utf-8")
    section = text.split("### Use it from Python", 1)[1]
    found = re.search(r"```python\n(.*?)```", section, re.S)
    assert found, "README: no python block under 'Use it from Python'"
    return found.group(1)


def test_the_readme_python_block_runs(tmp_path: Path, gl_ctx: object) -> None:
    block = python_block()
    assert len([line for line in block.splitlines() if line.strip()]) <= 14
    (tmp_path / "samples").symlink_to(samples_dir())
    code = block + "\nimport numpy as np\nnp.save('image.npy', image)\n"
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "cm2" in done.stdout and "warnings ()" in done.stdout
    saved = load_leaf(tmp_path / "leaf.json")
    assert saved.motion.max_angle_x_rad == 0.25 and saved.motion.helix_coupling == 0.8
    assert (tmp_path / "leaf.glb").read_bytes()[:4] == b"glTF"
    image = np.load(tmp_path / "image.npy")
    assert image.shape == (480, 640, 4) and image.dtype == np.uint8
    assert np.ptp(image[..., :3]) > 50  # a picture, not a blank frame
