"""The leafstudio command line."""

from __future__ import annotations

import io
import subprocess
import sys

import numpy as np
import pytest

from leafstudio.cli import main
from leafstudio.motion import MotionParams, leaf_pose


def test_help_lists_the_subcommands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        main(["--help"])
    assert done.value.code == 0
    out = capsys.readouterr().out
    for command in ("motion", "digitize", "export", "sheet"):
        assert command in out


def test_motion_prints_the_pose_of_eq_9_to_13(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["motion", "--seconds", "2", "--fps", "10"]) == 0
    table = np.loadtxt(io.StringIO(capsys.readouterr().out), delimiter=",", skiprows=1)
    assert table.shape == (21, 9)
    pose = leaf_pose(MotionParams(), np.arange(21) / 10.0)
    np.testing.assert_allclose(table[:, 1], np.degrees(pose.angle_x_rad), atol=1e-6)
    np.testing.assert_allclose(table[:, 3], np.degrees(pose.roll_rad), atol=1e-6)
    np.testing.assert_allclose(table[:, 8], pose.noise_roll, atol=1e-6)


def test_motion_options_reach_the_channels(capsys: pytest.CaptureFixture[str]) -> None:
    main(["motion", "--seconds", "1", "--hurst", "0.3", "--method", "exact", "--seed", "9"])
    table = np.loadtxt(io.StringIO(capsys.readouterr().out), delimiter=",", skiprows=1)
    params = MotionParams()
    channel = params.channel_y.__class__(
        0.3, params.channel_y.period_s, params.channel_y.phase_s, 10, "exact"
    )
    t = np.arange(31) / 30.0  # the printed times are rounded to 1 us
    np.testing.assert_allclose(table[:, 0], t, atol=1e-6)
    np.testing.assert_allclose(table[:, 7], channel.sample(t), atol=1e-6)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["motion", "--hurst", "1.5"], "hurst: must be in (0, 1)"),
        (["motion", "--seconds", "-1"], "--seconds: must be > 0"),
        (["motion", "--fps", "nan"], "--fps: must be > 0"),
        (["motion", "--seconds", "1e9", "--fps", "1000"], "at most"),
        (["motion", "--helix", "99"], "helix_coupling"),
    ],
)
def test_bad_values_exit_2_with_a_one_line_message(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_python_dash_m_runs_the_same_command() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "leafstudio", "motion", "--seconds", "0.5", "--fps", "4"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.splitlines()[0].startswith("t_s,x_deg")
    assert len(done.stdout.splitlines()) == 4
