"""The lazy public API: what ``import leafstudio`` offers, and what it does not import."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import scipy.signal

import leafstudio
import leafstudio.digitize
from leafstudio.noise import welch_spectrum

pytestmark = pytest.mark.core

TOP_LEVEL = {
    "build_leaf": "leafstudio.digitize.build",
    "build_leaves": "leafstudio.digitize.build",
    "load_leaf": "leafstudio.io.leaf_json",
    "save_leaf": "leafstudio.io.leaf_json",
    "export_gltf": "leafstudio.io.gltf",
    "load_plant": "leafstudio.io.plant_json",
    "save_plant": "leafstudio.io.plant_json",
    "export_plant_gltf": "leafstudio.io.gltf_plant",
    "LeafModel": "leafstudio.model",
    "MotionParams": "leafstudio.motion.params",
    "NoiseChannel": "leafstudio.noise.channel",
    "leaf_pose": "leafstudio.motion.pose",
    "DeformParams": "leafstudio.motion.deform_params",
    "WindParams": "leafstudio.motion.wind",
    "motion_pose": "leafstudio.motion.living",
    "render_still": "leafstudio.render.offscreen",
    "render_clip": "leafstudio.render.offscreen",
}
STAGES = ("read_scan", "segment_leaves", "find_scale", "split_petiole", "texture_parts")
RENDER = {
    "render_still": "leafstudio.render.offscreen",
    "render_clip": "leafstudio.render.offscreen",
    "render_plant_still": "leafstudio.render.plant_offscreen",
    "render_plant_clip": "leafstudio.render.plant_offscreen",
}


def modules_after(statement: str) -> set[str]:
    code = f"import sys\n{statement}\nprint('\\n'.join(sorted(sys.modules)))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(done.stdout.split())


def test_every_public_name_is_the_object_of_its_module() -> None:
    assert sorted(leafstudio.__all__) == sorted(TOP_LEVEL)
    for name, module in TOP_LEVEL.items():
        obj = getattr(leafstudio, name)
        assert obj.__module__ == module, name
        assert name in dir(leafstudio)
    for name in STAGES:
        assert name in leafstudio.digitize.__all__
        assert callable(getattr(leafstudio.digitize, name))
    with pytest.raises(AttributeError):
        leafstudio.no_such_name  # noqa: B018


def test_the_render_layer_offers_the_leaf_and_the_plant_renderers() -> None:
    import leafstudio.render

    for name, module in RENDER.items():
        assert name in leafstudio.render.__all__, name
        obj = getattr(leafstudio.render, name)
        assert callable(obj) and obj.__module__ == module, name


def test_import_leafstudio_loads_no_layer_and_noise_no_scipy() -> None:
    top = modules_after("import leafstudio")
    assert not {"numpy", "cv2", "PySide6", "moderngl", "scipy"} & top
    noise = modules_after("import leafstudio.noise")
    assert "numpy" in noise
    assert not {m for m in noise if m == "scipy" or m.startswith("scipy.")}
    # The first name used imports its layer, and only what that needs.
    motion = modules_after("import leafstudio\nleafstudio.MotionParams()")
    assert "leafstudio.motion.params" in motion and "cv2" not in motion


@pytest.mark.parametrize(
    ("n", "nperseg", "fs"), [(5000, 1024, 60.0), (777, 100, 1.0), (64, 16, 2.0)]
)
def test_the_welch_spectrum_is_scipys(n: int, nperseg: int, fs: float) -> None:
    x = np.cumsum(np.random.default_rng(n).standard_normal(n))
    f, power = welch_spectrum(x, fs=fs, nperseg=nperseg)
    f_ref, power_ref = scipy.signal.welch(x, fs=fs, nperseg=nperseg, detrend="linear")
    np.testing.assert_allclose(f, f_ref, rtol=1e-12)
    np.testing.assert_allclose(power, power_ref, rtol=1e-9, atol=1e-12 * power_ref.max())
