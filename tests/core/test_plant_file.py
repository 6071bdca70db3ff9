"""The plant file (issue 17): round trip, the path rule, bad input, safe saves, the leaves.

``test_plant_document.py`` tests the document itself.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import re
import shutil
import subprocess
import sys
import textwrap
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from leafstudio.geometry.phyllotaxis import Phyllotaxis, Stem
from leafstudio.io import LeafModelError, load_leaf, plant_json
from leafstudio.io.leaf_json import schema as leaf_schema
from leafstudio.io.plant_json import (
    load_plant,
    load_plant_leaves,
    save_plant,
    schema,
)
from leafstudio.motion import MotionParams
from leafstudio.motion.coherent import CoherentWind
from leafstudio.paths import samples_dir
from leafstudio.plant import LeafInstance, Plant
from leafstudio.plant.document import MAX_LEAVES

SAMPLE_LEAF = samples_dir() / "cornus_sample_leaf.json"


def _bent_stem() -> Stem:
    """A stem of six equal 5 cm segments bending in two planes (30 cm long)."""
    directions = []
    for k in range(6):
        tilt, turn = 0.15 * k, 0.6 * k
        directions.append([math.sin(tilt) * math.cos(turn), math.sin(tilt) * math.sin(turn), 1])
    steps = np.array(directions)
    steps *= 5.0 / np.linalg.norm(steps, axis=1)[:, None]
    return Stem(np.vstack([[0.0, 0.0, 0.0], np.cumsum(steps, axis=0)]), radius_cm=0.4)


@pytest.fixture(scope="module")
def stem() -> Stem:
    return _bent_stem()


@pytest.fixture(scope="module")
def plant(stem: Stem) -> Plant:
    ph = Phyllotaxis(pattern="whorled", node_count=5, size_jitter=0.3, angle_jitter_rad=0.2, seed=9)
    motion = MotionParams(helix_coupling=0.3)
    return Plant.generate(stem, ph, ["oak.json", "leaves/ash.json"], motion=motion, name="P")


def _saved(plant: Plant, folder: Path) -> Path:
    path = folder / "plant.json"
    save_plant(plant, path)
    return path


# --------------------------------------------------------------------------------------------
# round trip


def test_save_load_gives_the_same_plant_and_bytes(plant: Plant, tmp_path: Path) -> None:
    path = _saved(plant, tmp_path)
    loaded = load_plant(path)
    assert loaded == plant
    assert loaded.generator == plant.generator and loaded.motion == plant.motion
    np.testing.assert_array_equal(loaded.frames(), plant.frames())
    first = path.read_bytes()
    save_plant(loaded, path)
    assert path.read_bytes() == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]  # no temp file left


def test_a_hand_placed_plant_round_trips(stem: Stem, tmp_path: Path) -> None:
    leaves = (
        LeafInstance(
            "a b/é.json", np.array([0.1, -0.2, 3.0]), 7.5, -0.4, roll_rad=-3.0, scale=0.25
        ),
        LeafInstance("c.json", np.array([1e-300, 5e15, -0.0]), -100.0, math.pi, seed=2**63 - 1),
    )
    coherent = CoherentWind()
    for plant in (
        Plant(stem=stem, leaves=leaves, coherent=coherent, name="hand ✓"),
        Plant(stem=stem),
    ):
        path = _saved(plant, tmp_path)
        loaded = load_plant(path)
        assert loaded == plant and loaded.generator is None
        assert load_plant(path).leaves == plant.leaves
        assert plant != dataclasses.replace(plant, name="other")


def test_the_shipped_schema_accepts_a_saved_file(plant: Plant, tmp_path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    document = json.loads(_saved(plant, tmp_path).read_text())
    jsonschema.validate(document, schema())
    jsonschema.validate({**document, "generator": None, "leaves": []}, schema())
    for edit in (
        {"version": 2},
        {"leaves": [{**document["leaves"][0], "model": "../oak.json"}]},
        {"leaves": [{**document["leaves"][0], "model": "/etc/oak.json"}]},
        {"leaves": [{**document["leaves"][0], "scale": 0}]},
        {"generator": {**document["generator"], "pattern": "random"}},
    ):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate({**document, **edit}, schema())
    # the motion is the leaf model file's motion: the two schemas cannot drift apart
    leaf = leaf_schema()
    for name in ("channel", "deform", "wind"):
        assert schema()["$defs"][name] == leaf["$defs"][name]
    assert (
        schema()["properties"]["motion"]["properties"] == leaf["properties"]["motion"]["properties"]
    )


def test_the_file_holds_every_field_of_the_generator_and_the_coherent_wind(
    plant: Plant, tmp_path: Path
) -> None:
    document = json.loads(_saved(plant, tmp_path).read_text())
    assert list(document["generator"]) == [f.name for f in dataclasses.fields(Phyllotaxis)]
    assert list(document["coherent"]) == [f.name for f in dataclasses.fields(CoherentWind)]
    properties = schema()["properties"]
    assert list(properties["coherent"]["properties"]) == list(document["coherent"])
    assert list(schema()["$defs"]["phyllotaxis"]["properties"]) == list(document["generator"])
    assert list(properties) == list(document)
    assert list(schema()["$defs"]["leaf"]["properties"]) == list(document["leaves"][0])


# --------------------------------------------------------------------------------------------
# the path rule


@pytest.mark.parametrize(
    ("reference", "message"),
    [
        ("/etc/oak.json", "must be relative to the plant's folder, got '/etc/oak.json'"),
        ("C:/leaves/oak.json", "must be relative to the plant's folder"),
        ("../oak.json", "must stay inside the plant's folder, got '../oak.json'"),
        ("leaves/../../oak.json", "must stay inside the plant's folder"),
    ],
)
def test_references_outside_the_folder_are_refused(
    plant: Plant, tmp_path: Path, reference: str, message: str
) -> None:
    path = _saved(plant, tmp_path)
    before = path.read_bytes()
    leaves = list(plant.leaves)
    leaves[3] = dataclasses.replace(leaves[3], model=reference)
    with pytest.raises(LeafModelError) as caught:
        save_plant(dataclasses.replace(plant, leaves=tuple(leaves)), path)
    assert str(caught.value).startswith(f"{path}: leaves[3].model: {message}")
    assert path.read_bytes() == before  # the refused save changed nothing
    document = json.loads(before)
    document["leaves"][3]["model"] = reference
    path.write_text(json.dumps(document))
    with pytest.raises(LeafModelError, match=f"^plant.json: leaves\\[3\\].model: {message}"):
        load_plant(path)


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symbolic links")
def test_a_link_leading_out_of_the_folder_is_refused(plant: Plant, tmp_path: Path) -> None:
    inside, outside = tmp_path / "plant", tmp_path / "elsewhere"
    inside.mkdir()
    outside.mkdir()
    (inside / "leaves").symlink_to(outside, target_is_directory=True)
    with pytest.raises(LeafModelError, match=r"leaves\[1\]\.model: .*a link leads out"):
        save_plant(plant, inside / "plant.json")
    assert not (inside / "plant.json").exists()
    (inside / "leaves").unlink()
    (inside / "leaves").mkdir()  # a real folder: the same plant saves
    document = json.loads(_saved(plant, inside).read_text())
    shutil.rmtree(inside / "leaves")
    (inside / "leaves").symlink_to(outside, target_is_directory=True)
    (inside / "plant.json").write_text(json.dumps(document))
    with pytest.raises(LeafModelError, match=r"^plant\.json: leaves\[1\]\.model: .*leads out"):
        load_plant(inside / "plant.json")


# --------------------------------------------------------------------------------------------
# bad input: each gives one clear error naming the file and the field


def _set(doc: dict[str, Any], path: str, value: Any) -> None:
    *head, last = path.split(".")
    target: Any = doc
    for key in head:
        target = target[int(key)] if isinstance(target, list) else target[key]
    if isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value


def _delete(doc: dict[str, Any], path: str) -> None:
    *head, last = path.split(".")
    target: Any = doc
    for key in head:
        target = target[int(key)] if isinstance(target, list) else target[key]
    del target[int(last) if isinstance(target, list) else last]


EDITS: list[tuple[str, Any, str]] = [
    ("format", "leafstudio.leaf", "format: not a LeafStudio plant file"),
    ("version", 2, "version: written by a newer LeafStudio (version 2)"),
    ("version", "1", "version: must be an integer, got the string '1'"),
    ("version", 0, "version: must be >= 1"),
    ("version", True, "version: must be an integer"),
    ("colour", "green", "colour: unknown key (see docs/plant.md)"),
    ("name", 7, "name: must be a string"),
    ("name", "", "name: must be 1 to 200 characters"),
    ("name", "a\tb", "name: must be one line"),
    ("stem", [], "stem: must be an object"),
    ("stem.radius_cm", 0, "stem.radius_cm: must be > 0"),
    ("stem.radius_cm", "thin", "stem.radius_cm: must be a number"),
    ("stem.points_cm", [[0, 0, 0]], "stem.points_cm: needs at least 2 rows"),
    ("stem.points_cm.1", [0, 0], "stem.points_cm[1]: must be a list of 3 numbers"),
    ("stem.points_cm.1", [0, 0, 0], "stem: points_cm: segment 0 has zero length"),
    ("stem.points_cm.2", [0, math.inf, 1], "stem.points_cm[2][1]: must be finite"),
    ("stem.length", 3, "stem.length: unknown key"),
    ("generator", "spiral", "generator: must be an object"),
    ("generator.pattern", "random", "generator.pattern: must be one of alternate"),
    ("generator.pattern", 3, "generator.pattern: must be a string"),
    ("generator.node_count", 0, "generator.node_count: must be >= 1"),
    ("generator.node_count", 2.5, "generator.node_count: must be an integer"),
    ("generator.size_jitter", 2.0, "generator.size_jitter: must be in [0, 0.9]"),
    ("generator.seed", -1, "generator.seed: must be >= 0"),
    ("generator.seed", 2**63, "generator.seed: must be >= 0 and < 2**63, got 9223372036854775808"),
    ("generator.last_node_cm", 500.0, "generator: last_node_cm (500) lies beyond the stem"),
    ("generator.spin", 1, "generator.spin: unknown key"),
    ("motion.x.hurst", 1.5, "motion.x.hurst: must be in (0, 1), got 1.5"),
    ("motion.wind.speed_m_s", -1.0, "motion.wind.speed_m_s: must be in [0, 60]"),
    ("motion", None, "motion: must be an object"),
    ("coherent", [], "coherent: must be an object"),
    ("coherent.own_share", "half", "coherent.own_share: must be a number"),
    ("coherent.front_speed_m_s", math.nan, "coherent.front_speed_m_s: must be finite"),
    ("coherent.gust", 1, "coherent.gust: unknown key"),
    ("leaves", {}, "leaves: must be a list"),
    ("leaves.0", "oak.json", "leaves[0]: must be an object"),
    ("leaves.0.model", 5, "leaves[0].model: must be a string"),
    ("leaves.0.model", "", "leaves[0].model: model: must be 1 to 1024 characters"),
    ("leaves.0.model", "a\\b.json", "leaves[0].model: model: must use / as its separator"),
    ("leaves.1.attach_cm", [0, 1], "leaves[1].attach_cm: must be a list of 3 numbers"),
    ("leaves.1.attach_cm", [0, 1, "2"], "leaves[1].attach_cm[2]: must be a number"),
    ("leaves.2.azimuth_rad", math.inf, "leaves[2].azimuth_rad: must be finite"),
    ("leaves.2.elevation_rad", 3.5, "leaves[2].elevation_rad: must be <= 3.14159"),
    ("leaves.2.roll_rad", -4, "leaves[2].roll_rad: must be >= -3.14159"),
    ("leaves.3.scale", -1, "leaves[3].scale: must be > 0, got -1"),
    ("leaves.3.scale", 101, "leaves[3].scale: must be <= 100"),
    ("leaves.3.seed", 1.0, "leaves[3].seed: must be an integer"),
    ("leaves.3.seed", 2**63, "leaves[3].seed: must be >= 0 and < 2**63"),
    ("leaves.3.seed", int("9" * 400), "leaves[3].seed: must be >= 0 and < 2**63, got a number of"),
    ("leaves.3.model", "a\x00b.json", "leaves[3].model: must be a file name without control"),
    ("leaves.3.model", "x" * 5000, "leaves[3].model: model: must be 1 to 1024 characters"),
    ("leaves.3.model", "/" + "x" * 5000, "leaves[3].model: must be relative to the plant's"),
    ("leaves.3.colour", "red", "leaves[3].colour: unknown key"),
]


@pytest.mark.parametrize(
    ("where", "value", "message"), EDITS, ids=[e[0] + "=" + repr(e[1])[:20] for e in EDITS]
)
def test_each_broken_file_gives_its_own_error(
    plant: Plant, tmp_path: Path, where: str, value: Any, message: str
) -> None:
    document = json.loads(_saved(plant, tmp_path).read_text())
    _set(document, where, value)
    (tmp_path / "plant.json").write_text(json.dumps(document, allow_nan=True))
    with pytest.raises(LeafModelError) as caught:
        load_plant(tmp_path / "plant.json")
    assert str(caught.value).startswith("plant.json: ")
    assert message in str(caught.value), str(caught.value)
    assert len(str(caught.value)) < 300  # one clear line, not the value echoed back


@pytest.mark.parametrize(
    "where",
    [
        *("name", "stem", "stem.radius_cm", "generator", "motion", "motion.deform"),
        *("coherent", "coherent.own_share", "leaves", "leaves.0.seed", "leaves.4.model"),
        "version",
    ],
)
def test_a_missing_field_is_named(plant: Plant, tmp_path: Path, where: str) -> None:
    document = json.loads(_saved(plant, tmp_path).read_text())
    _delete(document, where)
    (tmp_path / "plant.json").write_text(json.dumps(document))
    expected = where.replace(".0.", "[0].").replace(".4.", "[4].")
    pattern = f"^plant\\.json: {re.escape(expected)}: (missing|must be)"
    with pytest.raises(LeafModelError, match=pattern):
        load_plant(tmp_path / "plant.json")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "plant.json: empty file"),
        (b"  \n", "plant.json: empty file"),
        (b'{"format": "leafstudio-plant", "version": 1, "stem": {', "not valid JSON (line 1"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "plant.json: not a text file"),
        (b"[1, 2, 3]", "plant.json: : must be an object, got a list"),
        (b"null", "plant.json: : must be an object, got null"),
        (b"[" * 100000 + b"]" * 100000, "plant.json: not valid JSON"),
        (b'{"version": 1}', "plant.json: format: missing"),
        (b'{"format": "leafstudio-plant", "version": 1, "version": 1}', "duplicate key 'version'"),
        (b"1" * 5000, "plant.json: not valid JSON"),
    ],
    ids=[
        *("empty", "blank", "truncated", "binary", "array", "null", "deep", "no-format"),
        *("duplicate", "digits"),
    ],
)
def test_not_json_or_not_a_plant(tmp_path: Path, content: bytes, message: str) -> None:
    (tmp_path / "plant.json").write_bytes(content)
    with pytest.raises(LeafModelError) as caught:
        load_plant(tmp_path / "plant.json")
    assert message in str(caught.value), str(caught.value)
    assert len(str(caught.value)) < 400


def test_a_truncated_saved_file_is_refused(plant: Plant, tmp_path: Path) -> None:
    data = _saved(plant, tmp_path).read_bytes()
    for cut in (1, len(data) // 3, len(data) - 3):
        (tmp_path / "cut.json").write_bytes(data[:cut])
        with pytest.raises(LeafModelError, match=r"^cut\.json: not valid JSON \(line \d+"):
            load_plant(tmp_path / "cut.json")


def test_a_file_over_the_size_limit_is_refused_before_parsing(
    plant: Plant, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _saved(plant, tmp_path)
    size = path.stat().st_size
    monkeypatch.setattr(plant_json, "MAX_PLANT_FILE_BYTES", size - 1)
    with pytest.raises(LeafModelError, match=rf"^plant\.json: too large \(over {size - 1} bytes"):
        load_plant(path)
    monkeypatch.setattr(plant_json, "MAX_PLANT_FILE_BYTES", size)
    assert load_plant(path) == plant
    bigger = dataclasses.replace(plant, name="a longer name")  # what would not load again
    with pytest.raises(LeafModelError, match=f"plant.json: the plant takes {size + 12} bytes"):
        save_plant(bigger, path)
    assert load_plant(path) == plant  # the old file is kept


def test_too_many_leaves_or_stem_points_are_refused(plant: Plant, tmp_path: Path) -> None:
    document = json.loads(_saved(plant, tmp_path).read_text())
    big = {**document, "leaves": [document["leaves"][0]] * (MAX_LEAVES + 1)}
    (tmp_path / "big.json").write_text(json.dumps(big))
    with pytest.raises(LeafModelError, match=r"^big\.json: leaves: holds at most 100000 leaves"):
        load_plant(tmp_path / "big.json")
    points = [[0.0, 0.0, float(z)] for z in range(plant_json.MAX_STEM_POINTS + 1)]
    long = {**document, "stem": {"points_cm": points, "radius_cm": 0.3}}
    (tmp_path / "long.json").write_text(json.dumps(long))
    with pytest.raises(LeafModelError, match=r"^long\.json: stem\.points_cm: holds at most"):
        load_plant(tmp_path / "long.json")
    long_stem = Stem(np.array(points), radius_cm=0.3)
    with pytest.raises(LeafModelError, match=r"long\.json: stem\.points_cm: holds 10001 points"):
        save_plant(Plant(stem=long_stem), tmp_path / "long.json")
    assert json.loads((tmp_path / "long.json").read_text()) == long  # not replaced


def _finishes(call: Callable[[], object], seconds: float = 10.0) -> BaseException | None:
    """Run `call` in a thread; fail the test if it hangs; return what it raised."""
    result: list[BaseException | None] = []

    def run() -> None:
        try:
            call()
            result.append(None)
        except BaseException as error:  # handed back to the test
            result.append(error)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), "hung (a FIFO was opened and waited on)"
    return result[0]


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_or_a_folder_is_refused_at_once(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.json")
    error = _finishes(lambda: load_plant(tmp_path / "pipe.json"))
    assert isinstance(error, LeafModelError) and str(error) == "pipe.json: not a regular file"
    error = _finishes(lambda: load_plant(tmp_path))
    assert isinstance(error, LeafModelError) and "not a regular file" in str(error)
    error = _finishes(lambda: load_plant(tmp_path / "gone.json"))
    assert isinstance(error, LeafModelError) and str(error) == "gone.json: no such file"


def _containers(inner: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    return st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    )


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    _containers,
    max_leaves=8,
)


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for key, value in doc.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for i, value in enumerate(doc[:3]):
            out += _paths(value, (*prefix, i))
    return out


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_mutated_files_never_raise_anything_else(
    plant: Plant, tmp_path: Path, data: st.DataObject
) -> None:
    path = tmp_path / "plant.json"
    if not path.exists():
        save_plant(plant, path)
    original = json.loads(path.read_text())
    doc = copy.deepcopy(original)
    where = data.draw(st.sampled_from(_paths(doc)[1:]))
    action = data.draw(st.sampled_from(["replace", "delete", "add"]))
    *head, last = where
    target: Any = doc
    for key in head:
        target = target[key]
    if action == "replace":
        target[last] = data.draw(json_values)
    elif action == "delete":
        del target[last]
    elif isinstance(target, dict):
        target[data.draw(st.text(max_size=6))] = data.draw(json_values)
    else:
        target.insert(last, data.draw(json_values))
    mutated = tmp_path / "mutated.json"
    mutated.write_text(json.dumps(doc, allow_nan=True))
    try:
        loaded = load_plant(mutated)
    except LeafModelError as error:
        assert str(error).startswith("mutated.json: ")
    else:
        save_plant(loaded, tmp_path / "again.json")  # whatever loads saves again
        assert load_plant(tmp_path / "again.json") == loaded


# --------------------------------------------------------------------------------------------
# saves never damage what is on disk


def test_a_failing_save_leaves_the_old_file_whole(
    plant: Plant, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _saved(plant, tmp_path)
    before = path.read_bytes()

    def full_disk(*args: Any) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("leafstudio.io._atomic.os.replace", full_disk)
    with pytest.raises(LeafModelError, match=r"plant\.json: could not save \(No space left"):
        save_plant(dataclasses.replace(plant, name="renamed"), path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]  # no temp file left
    with pytest.raises(LeafModelError, match="does not exist"):
        save_plant(plant, tmp_path / "no" / "such" / "plant.json")
    with pytest.raises(LeafModelError, match="not a Plant"):
        save_plant("plant", tmp_path / "other.json")  # type: ignore[arg-type]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]


_CHILD = textwrap.dedent(
    """
    import resource, signal, sys, dataclasses
    from leafstudio.io.plant_json import load_plant, save_plant
    plant = load_plant(sys.argv[1])
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a failed write, not a killed process
    resource.setrlimit(resource.RLIMIT_FSIZE, (2000, 2000))
    try:
        save_plant(dataclasses.replace(plant, name="renamed"), sys.argv[1])
    except ValueError as error:
        print("refused:", error)
        sys.exit(3)
    """
)


@pytest.mark.skipif(sys.platform == "win32", reason="RLIMIT_FSIZE is POSIX")
def test_a_save_that_runs_out_of_room_leaves_the_old_file(plant: Plant, tmp_path: Path) -> None:
    path = _saved(plant, tmp_path)
    before = path.read_bytes()
    assert len(before) > 2000
    run = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 3, run.stdout + run.stderr
    assert "plant.json: could not save" in run.stdout
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plant.json"]


# --------------------------------------------------------------------------------------------
# the leaves


def test_the_leaves_load_from_the_plants_folder_each_once(
    stem: Stem, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "leaves").mkdir()
    shutil.copy(SAMPLE_LEAF, tmp_path / "leaves" / "cornus.json")
    refs = ["leaves/cornus.json", "./leaves/cornus.json", "leaves//cornus.json"]
    plant = Plant.generate(stem, Phyllotaxis(node_count=6), refs)
    path = _saved(plant, tmp_path)
    loads: list[Path] = []

    def counting(leaf_path: Path) -> Any:
        loads.append(Path(leaf_path))
        return load_leaf(leaf_path)

    monkeypatch.setattr(plant_json, "load_leaf", counting)
    models = load_plant_leaves(load_plant(path), path)
    assert list(models) == refs
    assert len(loads) == 1  # three spellings of one file: loaded once
    sample = load_leaf(SAMPLE_LEAF)
    for model in models.values():
        assert model is models[refs[0]]
        np.testing.assert_array_equal(model.mesh.vertices_cm, sample.mesh.vertices_cm)
        np.testing.assert_array_equal(model.texture_rgba, sample.texture_rgba)


def test_a_missing_or_broken_leaf_names_the_plant_the_leaf_and_its_file(
    stem: Stem, tmp_path: Path
) -> None:
    shutil.copy(SAMPLE_LEAF, tmp_path / "cornus.json")
    plant = Plant.generate(stem, Phyllotaxis(node_count=4), ["cornus.json", "gone/oak.json"])
    path = _saved(plant, tmp_path)
    with pytest.raises(LeafModelError) as caught:
        load_plant_leaves(load_plant(path), path)
    assert str(caught.value) == (
        "plant.json: leaves[1].model: leaf model 'gone/oak.json' did not load: "
        "oak.json: no such file"
    )
    (tmp_path / "gone").mkdir()
    (tmp_path / "gone" / "oak.json").write_text('{"format": "leafstudio.leaf", "vers')
    with pytest.raises(LeafModelError, match=r"^plant\.json: leaves\[1\]\.model: .*oak\.json: not"):
        load_plant_leaves(load_plant(path), path)
    outside = dataclasses.replace(
        plant, leaves=(dataclasses.replace(plant.leaves[0], model="../cornus.json"),)
    )
    with pytest.raises(LeafModelError, match=r"^plant\.json: leaves\[0\]\.model: must stay"):
        load_plant_leaves(outside, path)
