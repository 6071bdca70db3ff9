"""The one plain-data form of MotionParams (leafstudio.motion.codec): round trips and errors."""

from __future__ import annotations

import copy
import json
import math
import pickle
from typing import Any

import pytest

from leafstudio.motion import MotionDictError, MotionParams, motion_from_dict, motion_to_dict
from leafstudio.motion.codec import AMPLITUDE_FIELDS, CHANNEL_SETTINGS, CHANNELS
from leafstudio.noise import NoiseChannel
from leafstudio.paths import samples_dir

pytestmark = pytest.mark.core

EDITED = MotionParams(
    max_angle_x_rad=0.3,
    max_angle_y_rad=1.25,
    max_roll_rad=0.0,
    max_shift_x_cm=99.5,
    max_shift_y_cm=0.125,
    helix_coupling=-4.75,
    channel_x=NoiseChannel(0.05, 0.1, 3600.0, 0, "exact"),
    channel_y=NoiseChannel(0.95, 3600.0, 0.0, 2**63 - 1, "spectral"),
    channel_roll=NoiseChannel(0.33, 7.5, 0.25, 123456789, "rmd"),
)

#: A preset exactly as LeafStudio 0.1 stored it: json.dumps(MotionParams().as_dict()).
OLD_PRESET = (
    '{"max_angle_x_rad": 0.13962634015954636, "max_angle_y_rad": 0.20943951023931956, '
    '"max_roll_rad": 0.10471975511965978, "max_shift_x_cm": 0.2, "max_shift_y_cm": 0.3, '
    '"helix_coupling": 0.5, "channel_x": {"hurst": 0.75, "period_s": 5.0, "phase_s": 0.0, '
    '"seed": 1, "method": "rmd"}, "channel_y": {"hurst": 0.8, "period_s": 6.0, "phase_s": '
    '1.3, "seed": 2, "method": "rmd"}, "channel_roll": {"hurst": 0.7, "period_s": 4.0, '
    '"phase_s": 2.1, "seed": 3, "method": "rmd"}}'
)


@pytest.mark.parametrize("params", [MotionParams(), EDITED], ids=["default", "edited"])
@pytest.mark.parametrize("keys", ["short", "field"])
def test_a_round_trip_gives_the_same_parameters(params: MotionParams, keys: Any) -> None:
    data = motion_to_dict(params, channel_keys=keys)
    assert motion_from_dict(data, channel_keys=keys) == params
    # through JSON text as well, and the text is stable
    text = json.dumps(data)
    again = motion_from_dict(json.loads(text), channel_keys=keys)
    assert again == params
    assert json.dumps(motion_to_dict(again, channel_keys=keys)) == text


def test_the_form_has_a_fixed_key_order() -> None:
    short = motion_to_dict(EDITED)
    assert list(short) == [*AMPLITUDE_FIELDS, "x", "y", "roll", "deform", "wind"]
    assert all(list(short[key]) == list(CHANNEL_SETTINGS) for key, _ in CHANNELS)
    field = motion_to_dict(EDITED, channel_keys="field")
    assert list(field) == [
        *AMPLITUDE_FIELDS,
        "channel_x",
        "channel_y",
        "channel_roll",
        "deform",
        "wind",
    ]
    assert field == EDITED.as_dict()
    assert (
        field["channel_y"]
        == short["y"]
        == {
            "hurst": 0.95,
            "period_s": 3600.0,
            "phase_s": 0.0,
            "seed": 2**63 - 1,
            "method": "spectral",
        }
    )


def test_the_sample_models_motion_section_reads_and_writes_back_equal() -> None:
    document = json.loads((samples_dir() / "cornus_sample_leaf.json").read_text("utf-8"))
    section = document["motion"]
    assert motion_to_dict(motion_from_dict(section)) == section


def test_a_preset_saved_by_an_older_version_loads() -> None:
    old = json.loads(OLD_PRESET)
    assert motion_from_dict(old, "preset", channel_keys="field", living="optional") == (
        MotionParams()
    )
    # the paper's part is written as before; the blade and the wind follow it
    new = motion_to_dict(MotionParams(), channel_keys="field")
    assert json.dumps({key: new[key] for key in old}) == OLD_PRESET
    assert list(new)[len(old) :] == ["deform", "wind"]
    with pytest.raises(MotionDictError, match=r"^preset\.deform: missing$"):
        motion_from_dict(old, "preset", channel_keys="field")


def _edited(path: str, value: Any, *, delete: bool = False) -> dict[str, Any]:
    data = copy.deepcopy(motion_to_dict(MotionParams()))
    *head, last = path.split(".")
    target = data
    for key in head:
        target = target[key]
    if delete:
        del target[last]
    else:
        target[last] = value
    return data


BROKEN: list[tuple[str, Any, str]] = [
    ("x.hurts", 0.5, "x.hurts: unknown key (see docs/leaf-model.md)"),
    ("x.hurst", 1.5, "x.hurst: must be in (0, 1), got 1.5"),
    ("x.hurst", 0, "x.hurst: must be in (0, 1), got 0"),
    ("y.hurst", math.nan, "y.hurst: must be finite, got nan"),
    ("y.hurst", True, "y.hurst: must be a number, got a boolean"),
    ("roll.method", "perlin", "roll.method: must be one of rmd, exact, spectral, got the string"),
    ("roll.method", ["rmd"], "roll.method: must be one of rmd, exact, spectral, got a list"),
    ("x.period_s", 0, "x.period_s: must be > 0, got 0"),
    ("x.period_s", 1e-310, "x: period_s: must be in [0.1, 3600], got 1e-310"),
    ("x.phase_s", -1, "x.phase_s: must be >= 0, got -1"),
    ("x.phase_s", 1e17, "x: phase_s: must be in [0, 3600], got 1e+17"),
    ("x.seed", 1.5, "x.seed: must be an integer, got 1.5"),
    ("x.seed", -1, "x.seed: must be >= 0 and <= 9223372036854775807, got -1"),
    ("x.seed", 2**63, "x.seed: must be >= 0 and <= 9223372036854775807, got 9223372036854775808"),
    ("x.seed", 10**400, "x.seed: must be >= 0 and <= 9223372036854775807, got a number of about"),
    ("y", [], "y: must be an object, got a list"),
    ("max_angle_x_rad", -0.1, "max_angle_x_rad: must be >= 0, got -0.1"),
    ("max_angle_y_rad", 3.0, "max_angle_y_rad: must be <= 1.5708, got 3.0"),
    ("max_shift_x_cm", 101, "max_shift_x_cm: must be <= 100, got 101.0"),
    ("helix_coupling", "a", "helix_coupling: must be a number, got the string 'a'"),
    ("helix_coupling", 9.0, "helix_coupling: must be in [-5, 5], got 9.0"),
    ("max_shift_y_cm", math.inf, "max_shift_y_cm: must be finite, got inf"),
    ("max_angle_x_rad", int("9" * 400), "max_angle_x_rad: must be finite, got a number of about"),
]


@pytest.mark.parametrize(("path", "value", "message"), BROKEN, ids=[b[0] for b in BROKEN])
@pytest.mark.parametrize("where", ["motion", "preset", ""])
def test_each_bad_value_is_named_by_its_path(
    where: str, path: str, value: Any, message: str
) -> None:
    with pytest.raises(MotionDictError) as caught:
        motion_from_dict(_edited(path, value), where)
    expected = f"{where}.{message}" if where else message
    assert str(caught.value).startswith(expected), str(caught.value)
    assert isinstance(caught.value, ValueError)
    assert f"{caught.value.where}: {caught.value.reason}" == str(caught.value)


@pytest.mark.parametrize("path", ["helix_coupling", "roll", "x.method", "y.seed"])
def test_a_missing_key_is_named(path: str) -> None:
    with pytest.raises(MotionDictError, match=rf"^motion\.{path}: missing$"):
        motion_from_dict(_edited(path, None, delete=True))


@pytest.mark.parametrize("data", [None, [], "motion", 3.0])
def test_not_an_object(data: Any) -> None:
    with pytest.raises(MotionDictError, match=r"^motion: must be an object, got "):
        motion_from_dict(data)


def test_the_key_styles_do_not_mix() -> None:
    short = motion_to_dict(MotionParams())
    with pytest.raises(MotionDictError, match=r"^preset\.channel_x: missing$"):
        motion_from_dict(short, "preset", channel_keys="field")
    field = motion_to_dict(MotionParams(), channel_keys="field")
    with pytest.raises(MotionDictError, match=r"^motion\.x: missing$"):
        motion_from_dict(field)
    with pytest.raises(ValueError, match="channel_keys"):
        motion_to_dict(MotionParams(), channel_keys="long")  # type: ignore[arg-type]


def test_the_error_pickles_with_its_path() -> None:
    error = MotionDictError("motion.x.hurst", "must be in (0, 1), got 1.5")
    copy_ = pickle.loads(pickle.dumps(error))
    assert (copy_.where, copy_.reason, str(copy_)) == (error.where, error.reason, str(error))
    assert str(MotionDictError("", "must be an object")) == "must be an object"
