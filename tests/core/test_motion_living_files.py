"""The living leaf in files and in time: format 4 writes the blade and the wind, 1-3 load rigid.

Also :func:`leafstudio.motion.motion_pose` (wind_pose and deform_weights together, looped
together) and the wind_pose re-export kept in leafstudio.motion.wind.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from leafstudio.io import LeafModelError, load_leaf, save_leaf
from leafstudio.motion import (
    DeformParams,
    MotionParams,
    WindParams,
    deform_weights,
    leaf_pose,
    motion_pose,
    wind_pose,
)
from leafstudio.noise import NoiseChannel
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.core

DATA = Path(__file__).resolve().parents[1] / "data"
VERSION_1 = sorted((DATA / "version1").glob("*.json"))
#: Written by LeafStudio before the living blade (format 3), with edited paper parameters.
VERSION_3 = sorted((DATA / "version3").glob("*.json"))

LIVING = MotionParams(
    max_angle_x_rad=0.25,
    helix_coupling=-1.5,
    deform=DeformParams(
        bend_rad=0.5,
        fold_rad=0.0,
        flutter_cm=1.25,
        flutter_wavelength_cm=3.5,
        channel_bend=NoiseChannel(0.35, 2.5, 0.75, 99, "exact"),
        enabled=True,
    ),
    wind=WindParams(
        azimuth_rad=-2.0,
        speed_m_s=11.5,
        gusts=True,
        gust_interval_s=5.5,
        gust_min_m_s=0.5,
        gust_max_m_s=9.0,
        gust_rise_s=0.75,
        gust_fall_s=2.25,
        gust_seed=2**63 - 1,
        response_s=1.5,
        lean_rad=0.8,
        fluctuation_power=0.625,
    ),
)


def test_the_old_files_are_there() -> None:
    assert VERSION_1 and VERSION_3
    assert all(json.loads(p.read_text())["version"] == 1 for p in VERSION_1)
    assert all(json.loads(p.read_text())["version"] == 3 for p in VERSION_3)


@pytest.mark.parametrize("path", [*VERSION_1, *VERSION_3], ids=lambda p: p.parent.name)
def test_version_1_to_3_files_load_rigid_in_the_reference_wind(path: Path) -> None:
    document = json.loads(path.read_text())
    model = load_leaf(path)
    assert model.motion.deform == DeformParams.rigid()
    assert model.motion.wind == WindParams()
    m = document["motion"]
    assert model.motion.max_angle_x_rad == m["max_angle_x_rad"]
    assert model.motion.channel_y.seed == m["y"]["seed"]
    # today's motion exactly: the paper's pose, a flat blade
    t = np.linspace(0.0, 30.0, 301)
    pose, weights = motion_pose(model.motion, t)
    np.testing.assert_array_equal(pose.transform, leaf_pose(model.motion, t).transform)
    assert not weights.stacked.any()


def test_a_version_3_file_with_the_new_keys_is_refused(tmp_path: Path) -> None:
    source = VERSION_3[0]
    for file in source.parent.iterdir():
        shutil.copy(file, tmp_path / file.name)
    doc = json.loads(source.read_text())
    doc["motion"]["wind"] = MotionParams().as_dict()["wind"]
    (tmp_path / source.name).write_text(json.dumps(doc))
    with pytest.raises(LeafModelError, match=r"motion\.wind: unknown key"):
        load_leaf(tmp_path / source.name)


def test_a_version_4_file_holds_the_blade_and_the_wind_exactly(tmp_path: Path) -> None:
    model = dataclasses.replace(load_leaf(VERSION_3[0]), motion=LIVING)
    save_leaf(model, tmp_path / "leaf.json")
    doc = json.loads((tmp_path / "leaf.json").read_text())
    assert doc["version"] == 4
    assert list(doc["motion"])[-2:] == ["deform", "wind"]
    assert doc["motion"]["wind"]["gust_seed"] == 2**63 - 1
    again = load_leaf(tmp_path / "leaf.json")
    assert again.motion == LIVING
    save_leaf(again, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == (tmp_path / "leaf.json").read_bytes()


@pytest.mark.parametrize("key", ["deform", "wind"])
def test_a_version_4_file_needs_both(tmp_path: Path, key: str) -> None:
    save_leaf(load_leaf(VERSION_3[0]), tmp_path / "leaf.json")
    doc = json.loads((tmp_path / "leaf.json").read_text())
    del doc["motion"][key]
    (tmp_path / "leaf.json").write_text(json.dumps(doc))
    with pytest.raises(LeafModelError, match=rf"^leaf\.json: motion\.{key}: missing$"):
        load_leaf(tmp_path / "leaf.json")


def test_the_sample_is_version_4_with_the_living_blade() -> None:
    path = samples_dir() / "cornus_sample_leaf.json"
    assert json.loads(path.read_text())["version"] == 4
    motion = load_leaf(path).motion
    assert motion.deform == DeformParams() and motion.deform.enabled
    assert motion.wind == WindParams()


def test_the_schema_knows_format_4(tmp_path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from leafstudio.io.leaf_json import schema

    model = dataclasses.replace(load_leaf(VERSION_3[0]), motion=LIVING)
    save_leaf(model, tmp_path / "leaf.json")
    doc = json.loads((tmp_path / "leaf.json").read_text())
    jsonschema.validate(doc, schema())
    old = json.loads(VERSION_3[0].read_text())
    jsonschema.validate(old, schema())
    old["motion"]["deform"] = doc["motion"]["deform"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(old, schema())  # a format-3 file has no deform
    del doc["motion"]["wind"]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema())  # a format-4 file has both


def test_motion_pose_is_wind_pose_and_deform_weights_together() -> None:
    t = np.linspace(0.0, 20.0, 401)
    pose, weights = motion_pose(LIVING, t)
    ref = wind_pose(LIVING, LIVING.wind, t)
    np.testing.assert_array_equal(pose.transform, ref.transform)
    np.testing.assert_array_equal(
        weights.stacked, deform_weights(LIVING.deform, t, wind=LIVING.wind).stacked
    )
    assert np.abs(weights.bend_rad).max() > 0.05  # the blade moves


def test_motion_pose_loops_everything_together() -> None:
    loop_s = 6.0
    t = np.linspace(0.0, loop_s, 181)
    pose, weights = motion_pose(LIVING, t, loop_s=loop_s)
    np.testing.assert_array_equal(pose.transform[-1], pose.transform[0])
    np.testing.assert_array_equal(weights.stacked[-1], weights.stacked[0])
    later, later_w = motion_pose(LIVING, t + 2 * loop_s, loop_s=loop_s)
    np.testing.assert_allclose(later.transform, pose.transform, atol=1e-9)
    np.testing.assert_allclose(later_w.stacked, weights.stacked, atol=1e-9)
    endless, _ = motion_pose(LIVING, t)
    assert not np.allclose(endless.transform[-1], endless.transform[0])


def test_the_default_motion_is_the_paper_pose_with_a_living_blade() -> None:
    t = np.linspace(0.0, 12.0, 97)
    motion = MotionParams()
    pose, weights = motion_pose(motion, t)
    np.testing.assert_allclose(pose.transform, leaf_pose(motion, t).transform, atol=1e-12)
    assert np.abs(weights.stacked).max() > 0.0


def test_wind_pose_is_still_importable_from_the_wind_module() -> None:
    from leafstudio.motion import wind as wind_module

    assert wind_module.wind_pose is wind_pose
    with pytest.raises(AttributeError):
        wind_module.no_such_name  # noqa: B018


def test_motion_params_refuse_a_wrong_deform_or_wind() -> None:
    with pytest.raises(ValueError, match=r"^deform: must be a DeformParams"):
        MotionParams(deform=WindParams())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^wind: must be a WindParams"):
        MotionParams(wind=math.pi)  # type: ignore[arg-type]
