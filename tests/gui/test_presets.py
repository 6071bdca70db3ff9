"""User wind presets in QSettings: stored through the motion codec, older ones still load."""

from __future__ import annotations

import json

import pytest
from PySide6.QtCore import QSettings

from leafstudio.gui.presets import (
    BUILTIN_PRESETS,
    delete_user_preset,
    params_from_dict,
    params_to_dict,
    save_user_preset,
    user_presets,
)
from leafstudio.motion import MotionDictError, MotionParams

pytestmark = pytest.mark.gui

#: The default breeze exactly as LeafStudio 0.1 stored it: json.dumps(MotionParams().as_dict()).
OLD_PRESET = (
    '{"max_angle_x_rad": 0.13962634015954636, "max_angle_y_rad": 0.20943951023931956, '
    '"max_roll_rad": 0.10471975511965978, "max_shift_x_cm": 0.2, "max_shift_y_cm": 0.3, '
    '"helix_coupling": 0.5, "channel_x": {"hurst": 0.75, "period_s": 5.0, "phase_s": 0.0, '
    '"seed": 1, "method": "rmd"}, "channel_y": {"hurst": 0.8, "period_s": 6.0, "phase_s": '
    '1.3, "seed": 2, "method": "rmd"}, "channel_roll": {"hurst": 0.7, "period_s": 4.0, '
    '"phase_s": 2.1, "seed": 3, "method": "rmd"}}'
)


def test_a_preset_saved_by_an_older_version_loads() -> None:
    settings = QSettings()
    settings.setValue("presets/old breeze", OLD_PRESET)
    settings.sync()
    assert user_presets() == {"old breeze": MotionParams()}


def test_a_saved_preset_is_stored_as_before_and_loads_back() -> None:
    storm = BUILTIN_PRESETS["storm"]
    save_user_preset("storm copy", storm)
    stored = str(QSettings().value("presets/storm copy"))
    assert stored == json.dumps(storm.as_dict())  # the form every version has written
    old = json.loads(OLD_PRESET)  # the paper's part as before; the blade and the wind follow
    assert json.dumps({k: v for k, v in MotionParams().as_dict().items() if k in old}) == OLD_PRESET
    assert user_presets() == {"storm copy": storm}
    delete_user_preset("storm copy")
    assert user_presets() == {}


def test_an_unreadable_preset_is_skipped() -> None:
    settings = QSettings()
    broken = json.loads(OLD_PRESET)
    broken["channel_y"]["hurst"] = 1.5
    settings.setValue("presets/rough", json.dumps(broken))
    settings.setValue("presets/garbled", "{not json")
    settings.setValue("presets/good", OLD_PRESET)
    settings.sync()
    assert user_presets() == {"good": MotionParams()}
    with pytest.raises(MotionDictError, match=r"^preset\.channel_y\.hurst: must be in \(0, 1\)"):
        params_from_dict(broken)
    assert params_from_dict(params_to_dict(BUILTIN_PRESETS["calm"])) == BUILTIN_PRESETS["calm"]
