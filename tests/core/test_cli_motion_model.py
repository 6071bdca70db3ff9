"""``leafstudio motion --model FILE``: a model's own wind and blade; without it, as before."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import numpy as np
import pytest

from leafstudio.cli import main
from leafstudio.io import load_leaf, save_leaf
from leafstudio.motion import MotionParams, WindParams, leaf_pose, motion_pose, wind_response
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.core

SAMPLE = samples_dir() / "cornus_sample_leaf.json"
PAPER_HEADER = "t_s,x_deg,y_deg,roll_deg,shift_x_cm,shift_y_cm,noise_x,noise_y,noise_roll"


def _table(text: str) -> tuple[str, np.ndarray]:
    header, _, body = text.partition("\n")
    return header, np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2)


def test_without_a_model_it_prints_what_it_always_printed(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["motion", "--seconds", "3", "--fps", "5"]) == 0
    text = capsys.readouterr().out
    t = np.arange(16) / 5.0
    pose = leaf_pose(MotionParams(), t)
    expected = io.StringIO()
    columns = [t, *(np.degrees(a) for a in (pose.angle_x_rad, pose.angle_y_rad, pose.roll_rad))]
    columns += [pose.shift_x_cm, pose.shift_y_cm, pose.noise_x, pose.noise_y, pose.noise_roll]
    np.savetxt(expected, np.column_stack(columns), delimiter=",", fmt="%.6f")
    assert text == PAPER_HEADER + "\n" + expected.getvalue()


def test_a_model_gives_its_wind_driven_pose_and_deformation_weights(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    gusty = WindParams(speed_m_s=7.0, gusts=True, gust_interval_s=2.0, azimuth_rad=1.0)
    model = load_leaf(SAMPLE)
    motion = model.motion.with_changes(wind=gusty)
    save_leaf(dataclasses.replace(model, motion=motion), tmp_path / "gusty.json")
    assert (
        main(["motion", "--seconds", "20", "--fps", "10", "--model", str(tmp_path / "gusty.json")])
        == 0
    )
    header, table = _table(capsys.readouterr().out)
    assert header == PAPER_HEADER + ",bend_rad,fold_rad,flutter_sin_cm,flutter_cos_cm,wind_m_s"
    t = np.arange(201) / 10.0
    pose, weights = motion_pose(motion, t)
    np.testing.assert_allclose(table[:, 1], np.degrees(pose.angle_x_rad), atol=1e-6)
    np.testing.assert_allclose(table[:, 3], np.degrees(pose.roll_rad), atol=1e-6)
    np.testing.assert_allclose(table[:, 9], weights.bend_rad, atol=1e-6)
    np.testing.assert_allclose(table[:, 12], weights.flutter_cos_cm, atol=1e-6)
    np.testing.assert_allclose(table[:, 13], wind_response(gusty, t).speed_m_s, atol=1e-6)
    assert table[:, 13].max() > 7.5  # the gusts blow
    # the wind leans the leaf: not the paper's pose any more
    paper = leaf_pose(motion, t)
    assert np.abs(table[:, 1] - np.degrees(paper.angle_x_rad)).max() > 0.5


def test_a_version_1_model_moves_as_today_with_a_flat_blade(
    capsys: pytest.CaptureFixture[str],
) -> None:
    old = Path(__file__).resolve().parents[1] / "data" / "version1" / "cornus_sample_leaf.json"
    assert (
        main(["motion", "--seconds", "2", "--fps", "10", "--model", str(old), "--seed", "7"]) == 0
    )
    _, table = _table(capsys.readouterr().out)
    assert main(["motion", "--seconds", "2", "--fps", "10", "--seed", "7"]) == 0
    _, plain = _table(capsys.readouterr().out)
    np.testing.assert_array_equal(table[:, :9], plain)  # the v1 motion is the default one
    assert not table[:, 9:13].any()
    assert (table[:, 13] == 3.0).all()


def test_a_bad_model_is_one_line_and_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["motion", "--model", str(tmp_path / "none.json")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("leafstudio motion: ") and "none.json" in err and err.count("\n") == 1
