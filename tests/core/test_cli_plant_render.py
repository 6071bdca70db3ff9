"""``leafstudio render PLANT.json``: a plant file renders as a still or a (looping) clip.

The renders run the command in a child process (its EGL context must not share this process
with Qt's GLX contexts; skipped without an EGL context). The bad inputs run in this process
and must stop before any context is made (a guard fails the test otherwise): exit 2, one line
naming the file and the problem, nothing written. A failure while rendering is exit 1.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import leafstudio.render.plant_offscreen as plant_offscreen
from leafstudio.cli import main
from leafstudio.paths import samples_dir

SAMPLE_PLANT = samples_dir() / "cornus_sample_plant.json"
LEAF_FILE = "cornus_sample_leaf.json"


def _render(argv: list[str]) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        [sys.executable, "-m", "leafstudio", "render", *argv],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    if done.returncode == 1 and "failed" in done.stderr:
        pytest.skip(f"no OpenGL context to render with: {done.stderr.strip()}")
    return done


def test_the_sample_plant_renders_as_a_png(tmp_path: Path) -> None:
    out = tmp_path / "plant.png"
    done = _render([str(SAMPLE_PLANT), "-o", str(out), "--size", "160x90", "--t", "1.5"])
    assert done.returncode == 0, done.stderr
    with Image.open(out) as png:
        assert png.size == (160, 90) and png.mode == "RGBA"
        rgb = np.asarray(png.convert("RGB")).astype(np.int32)
    green = (rgb[..., 1] > rgb[..., 0] + 12) & (rgb[..., 1] > rgb[..., 2] + 12)
    assert green[:, 53:107].sum() > 150  # the leaves, in the middle third
    assert [p.name for p in tmp_path.iterdir()] == ["plant.png"]


def test_a_looped_plant_gif_has_seconds_times_fps_frames(tmp_path: Path) -> None:
    out = tmp_path / "plant.gif"
    argv = [str(SAMPLE_PLANT), "-o", str(out), "--size", "160x90", "--seconds", "1"]
    done = _render([*argv, "--fps", "6", "--loop"])
    assert done.returncode == 0, done.stderr
    assert "6/6 frames" in done.stderr  # the progress bar
    with Image.open(out) as gif:
        assert gif.n_frames == 6 and gif.size == (160, 90)
        frames = []
        for i in range(gif.n_frames):
            gif.seek(i)
            frames.append(np.asarray(gif.convert("RGB")))
    assert any(np.any(f != frames[0]) for f in frames[1:])  # the leaves move


@pytest.fixture
def no_context(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail the test if the command gets as far as making a GL context."""

    def refuse(ctx: object) -> None:
        raise AssertionError("a bad input reached the renderer")

    monkeypatch.setattr(plant_offscreen, "standalone_context", refuse)


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["render", *argv])
    return code, capsys.readouterr().err


def _plant_with(tmp_path: Path, name: str, **changes: object) -> Path:
    """The sample plant saved as `name` in `tmp_path` with its leaf file, top-level keys changed."""
    shutil.copyfile(samples_dir() / LEAF_FILE, tmp_path / LEAF_FILE)
    document = json.loads(SAMPLE_PLANT.read_text())
    document.update(changes)
    path = tmp_path / name
    path.write_text(json.dumps(document))
    return path


def test_a_missing_leaf_file_names_both_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_context: None
) -> None:
    plant_file = tmp_path / "shoot.json"
    shutil.copyfile(SAMPLE_PLANT, plant_file)  # without its leaf file
    out = tmp_path / "x.png"
    code, err = _run([str(plant_file), "-o", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("leafstudio render: cannot read the plant: shoot.json")
    assert LEAF_FILE in err and "no such file" in err
    assert not out.exists()


def test_a_reference_outside_the_folder_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_context: None
) -> None:
    inner = tmp_path / "inner"
    inner.mkdir()
    document = json.loads(SAMPLE_PLANT.read_text())
    document["leaves"][3]["model"] = f"../{LEAF_FILE}"
    plant_file = inner / "escape.json"
    plant_file.write_text(json.dumps(document))
    shutil.copyfile(samples_dir() / LEAF_FILE, tmp_path / LEAF_FILE)  # there, but outside
    out = tmp_path / "x.gif"
    code, err = _run([str(plant_file), "-o", str(out), "--seconds", "1"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "escape.json" in err and "leaves[3].model" in err and "inside" in err
    assert not out.exists()


def test_a_leaf_the_wind_has_not_reached_names_the_plant(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], no_context: None
) -> None:
    coherent = json.loads(SAMPLE_PLANT.read_text())["coherent"] | {"lead_s": 0.0}
    plant_file = _plant_with(tmp_path, "calm.json", coherent=coherent)
    out = tmp_path / "x.png"
    code, err = _run([str(plant_file), "-o", str(out)], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("leafstudio render: calm.json: t_s: ") and "lead_s" in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"format": "leafstudio-plant", "version": 1, ', "not valid JSON"),
        ('{"format": "leafstudio-plant", "version": 99}', "version"),
    ],
)
def test_a_broken_plant_file_is_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    no_context: None,
    text: str,
    expected: str,
) -> None:
    plant_file = tmp_path / "broken.json"
    plant_file.write_text(text)
    out = tmp_path / "x.mp4"
    code, err = _run([str(plant_file), "-o", str(out), "--seconds", "1"], capsys)
    assert code == 2 and err.count("\n") == 1
    assert "broken.json" in err and expected in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("extra", "out_name", "expected"),
    [
        (["--size", "10x10"], "x.png", "--size"),
        ([], "x.bmp", "unknown output type"),
        (["--seconds", "0"], "x.gif", "--seconds"),
        (["--t", "-1"], "x.png", "--t"),
        (["--seconds", "1.01", "--fps", "30", "--loop"], "x.gif", "whole number"),
    ],
)
def test_bad_options_exit_2_and_write_nothing(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    no_context: None,
    extra: list[str],
    out_name: str,
    expected: str,
) -> None:
    out = tmp_path / out_name
    code, err = _run([str(SAMPLE_PLANT), "-o", str(out), *extra], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("leafstudio render: ") and expected in err
    assert not out.exists()


def test_a_failing_render_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(plant_offscreen, "render_plant_still", broken)
    out = tmp_path / "x.png"
    code, err = _run([str(SAMPLE_PLANT), "-o", str(out)], capsys)
    assert code == 1 and err.count("\n") == 1
    assert err == "leafstudio render: rendering x.png failed: RuntimeError: no EGL display\n"
    assert not out.exists()
