"""The leaf model file: round trips, a corpus of broken files, mutations, and kills mid-save."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
import random
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from leafstudio.digitize.build import build_leaf
from leafstudio.io import LeafModelError, load_leaf, save_leaf
from leafstudio.model import LeafModel, LeafWarning
from leafstudio.motion import MotionParams
from leafstudio.noise import NoiseChannel
from leafstudio.paths import samples_dir
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan


@pytest.fixture(scope="module")
def small_model() -> LeafModel:
    truth = synthesize_scan(
        LeafSpec(blade_length_cm=4, blade_width_cm=2.5, petiole_length_cm=1.5),
        ScanSpec(dpi=60, margin_cm=0.5),
        rng=5,
    )
    return build_leaf(truth.image_rgb, dpi=60)


@pytest.fixture(scope="module")
def sample_model() -> LeafModel:
    return build_leaf(samples_dir() / "cornus_sample_scan.png")


def _assert_same(a: LeafModel, b: LeafModel) -> None:
    np.testing.assert_array_equal(a.mesh.vertices_cm, b.mesh.vertices_cm)
    np.testing.assert_array_equal(a.mesh.uv, b.mesh.uv)
    np.testing.assert_array_equal(a.mesh.triangles, b.mesh.triangles)
    np.testing.assert_array_equal(a.texture_rgba, b.texture_rgba)
    np.testing.assert_array_equal(a.petiole.centreline_cm, b.petiole.centreline_cm)
    np.testing.assert_array_equal(a.outline_cm, b.outline_cm)
    assert a.measurements == b.measurements
    assert a.scale == b.scale and a.frame == b.frame and a.motion == b.motion
    assert a.texture_origin_px == b.texture_origin_px
    assert a.source.sha256 == b.source.sha256 and a.source.size_px == b.source.size_px


def test_save_load_save_is_byte_identical(sample_model: LeafModel, tmp_path: Path) -> None:
    first = tmp_path / "leaf.json"
    save_leaf(sample_model, first)
    loaded = load_leaf(first)
    _assert_same(sample_model, loaded)
    before = first.read_bytes()
    save_leaf(loaded, first)
    assert first.read_bytes() == before
    # the source scan is referenced relative to the model's folder and found again
    assert (
        Path(loaded.source.path).resolve() == (samples_dir() / "cornus_sample_scan.png").resolve()
    )
    # one self-contained file: no texture beside it
    assert [p.name for p in tmp_path.iterdir()] == ["leaf.json"]


def test_embedded_texture_round_trips(small_model: LeafModel, tmp_path: Path) -> None:
    path = tmp_path / "embedded.json"
    save_leaf(small_model, path, embed_texture=True)
    assert not list(tmp_path.glob("*.png"))
    loaded = load_leaf(path)
    _assert_same(small_model, loaded)
    data = path.read_bytes()
    save_leaf(loaded, path, embed_texture=True)
    assert path.read_bytes() == data


def test_real_scan_round_trips(scans_dir: Path, tmp_path: Path) -> None:
    model = build_leaf(scans_dir / "leafarea__A123-01.jpeg")
    save_leaf(model, tmp_path / "a123.json")
    _assert_same(model, load_leaf(tmp_path / "a123.json"))


def test_motion_edits_survive(small_model: LeafModel, tmp_path: Path) -> None:
    import dataclasses

    motion = MotionParams(
        helix_coupling=-1.25,
        channel_roll=NoiseChannel(0.33, 7.5, 0.25, 123456789, "spectral"),
    )
    edited = dataclasses.replace(small_model, motion=motion)
    save_leaf(edited, tmp_path / "m.json")
    assert load_leaf(tmp_path / "m.json").motion == motion


def test_a_new_external_texture_is_a_new_file(small_model: LeafModel, tmp_path: Path) -> None:
    import dataclasses

    save_leaf(small_model, tmp_path / "leaf.json", texture="external")
    old = {p.name: p.read_bytes() for p in tmp_path.glob("leaf.*.png")}
    brighter = np.array(small_model.texture_rgba)
    brighter[..., :3] //= 2
    save_leaf(
        dataclasses.replace(small_model, texture_rgba=brighter),
        tmp_path / "leaf.json",
        texture="external",
    )
    new = {p.name for p in tmp_path.glob("leaf.*.png")}
    assert len(new) == 2 and set(old) < new  # written beside, never over, the old one
    assert all((tmp_path / name).read_bytes() == data for name, data in old.items())
    np.testing.assert_array_equal(load_leaf(tmp_path / "leaf.json").texture_rgba, brighter)


def test_extras_are_kept(small_model: LeafModel, tmp_path: Path) -> None:
    path = tmp_path / "x.json"
    save_leaf(small_model, path)
    doc = json.loads(path.read_text())
    doc["extras"] = {"blender": {"collection": "Leaves"}, "n": [1, 2]}
    path.write_text(json.dumps(doc))
    loaded = load_leaf(path)
    save_leaf(loaded, tmp_path / "y.json")
    assert json.loads((tmp_path / "y.json").read_text())["extras"] == doc["extras"]


def test_warnings_round_trip_and_unknown_codes_are_kept(
    small_model: LeafModel, tmp_path: Path
) -> None:
    doubts = (
        LeafWarning.of("touches_border", "12 px of its edge on it"),
        LeafWarning("from_a_newer_version", "a doubt this version does not know"),
    )
    path = tmp_path / "w.json"
    save_leaf(dataclasses.replace(small_model, warnings=doubts), path)
    loaded = load_leaf(path)
    assert loaded.warnings == doubts
    save_leaf(loaded, tmp_path / "again.json")
    assert (tmp_path / "again.json").read_bytes() == path.read_bytes()
    # A file written before warnings existed loads with none.
    doc = json.loads(path.read_text())
    del doc["warnings"]
    path.write_text(json.dumps(doc))
    assert load_leaf(path).warnings == ()


def test_the_shipped_schema_accepts_a_saved_file(small_model: LeafModel, tmp_path: Path) -> None:
    jsonschema = pytest.importorskip("jsonschema")
    from leafstudio.io.leaf_json import schema

    save_leaf(small_model, tmp_path / "s.json", texture="external")
    jsonschema.validate(json.loads((tmp_path / "s.json").read_text()), schema())
    save_leaf(small_model, tmp_path / "e.json")
    jsonschema.validate(json.loads((tmp_path / "e.json").read_text()), schema())


# --------------------------------------------------------------------------------------------
# the corpus of broken files


def _set(doc: dict[str, Any], path: str, value: Any) -> None:
    keys = path.split(".")
    target = doc
    for key in keys[:-1]:
        target = target[int(key)] if isinstance(target, list) else target[key]
    last = keys[-1]
    if isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value


def _delete(doc: dict[str, Any], path: str) -> None:
    *head, last = path.split(".")
    target = doc
    for key in head:
        target = target[key]
    del target[last]


EDITS: list[tuple[str, Any, str]] = [
    # (json path to set, value, expected message fragment)
    ("format", "leafstudio.tree", "format: not a LeafStudio leaf model"),
    ("version", 5, "version: written by a newer LeafStudio (version 5)"),
    ("version", "1", "version: must be an integer"),
    ("version", 0, "version: must be >= 1"),
    ("colour", "green", "colour: unknown key"),
    ("motion.x.hurts", 0.5, "motion.x.hurts: unknown key"),
    ("motion.x.hurst", 1.5, "motion.x.hurst: must be in (0, 1), got 1.5"),
    ("motion.y.hurst", math.nan, "motion.y.hurst: must be finite"),
    ("motion.roll.method", "perlin", "motion.roll.method: must be one of rmd, exact, spectral"),
    ("motion.x.period_s", 0, "motion.x.period_s: must be > 0"),
    ("motion.x.phase_s", -1, "motion.x.phase_s: must be >= 0"),
    ("motion.x.seed", 1.5, "motion.x.seed: must be an integer"),
    ("motion.max_angle_x_rad", -0.1, "motion.max_angle_x_rad: must be >= 0"),
    ("motion.max_angle_y_rad", 3.0, "motion.max_angle_y_rad: must be <= 1.5708"),
    ("motion.helix_coupling", "a", "motion.helix_coupling: must be a number"),
    ("motion.max_shift_y_cm", math.inf, "motion.max_shift_y_cm: must be finite"),
    ("mesh.triangles.0", [0, 1, 10**6], "mesh.triangles[0]: index out of range"),
    ("mesh.triangles.1", [-1, 0, 1], "mesh.triangles[1]: index out of range"),
    ("mesh.triangles.2", [0, 1.5, 2], "mesh.triangles[2][1]: must be an integer"),
    ("mesh.uv.3", [0.5, 1.2], "mesh.uv[3]: must lie in [0, 1]"),
    ("mesh.vertices_cm.5", [1.0, 2.0], "mesh.vertices_cm[5]: must be a list of 3 numbers"),
    ("mesh.vertices_cm.0", [0.0, math.nan, 1.0], "mesh.vertices_cm[0][1]: must be finite"),
    ("mesh.vertices_cm", "many", "mesh.vertices_cm: must be a list"),
    ("texture.path", "/etc/passwd", "texture.path: must be relative to the model's folder"),
    ("texture.path", "../../etc/passwd", "texture.path: must stay inside the model's folder"),
    ("texture.path", "gone.png", "texture.path: texture file 'gone.png' not found"),
    ("texture.size_px", [3, 4], "texture.path: the image is"),
    ("texture.data_uri", "AAAA", 'texture: needs exactly one of "path" and "data_uri"'),
    ("texture.png_base64", "AAAA", "texture.png_base64: unknown key"),
    ("texture.sha256", "0" * 64, "texture.path: the PNG's bytes do not match texture.sha256"),
    ("scale.px_per_cm", -3, "scale.px_per_cm: must be > 0"),
    ("scale.source", "ruler", 'scale: source: must be one of "user", "grid", "dpi-tag", "none"'),
    ("petiole.slices", 2, "petiole.slices: must be >= 3"),
    ("petiole.length_cm", 99.0, "petiole: length_cm (99) differs from the centreline"),
    ("measurements.unit", "in", 'measurements.unit: must be "cm" or "px"'),
    ("measurements.unit", "px", "measurements must be in cm exactly when the scale is known"),
    ("source.sha256", "xyz", "source: sha256: must be 64 lower-case hex digits"),
    ("extras", [1, 2], "extras: must be an object"),
    ("frame.axis_px", [0.0, 0.0], "frame.axis_px: axis_px: must be a non-zero direction"),
    ("landmarks.junction_px", "here", "landmarks.junction_px: must be a list of 2 numbers"),
    ("petiole.present", "yes", "petiole.present: must be true or false"),
    # numbers at their limits (issue 12): one clear line each, never an OverflowError
    ("mesh.triangles.0", [0, 1, 2**70], "mesh.triangles[0][2]: is out of range"),
    ("motion.max_angle_x_rad", int("9" * 400), "motion.max_angle_x_rad: must be finite"),
    ("motion.x.period_s", 1e-310, "motion.x: period_s: must be in [0.1, 3600]"),
    ("motion.x.phase_s", 1e17, "motion.x: phase_s: must be in [0, 3600]"),
    # format 4: the blade's deformation and the wind, strict like the rest
    ("motion.deform.bend_rad", 2.0, "motion.deform.bend_rad: must be in [0, 0.785398], got 2.0"),
    ("motion.deform.enabled", 1, "motion.deform.enabled: must be a boolean, got 1"),
    ("motion.deform.flutter.hurst", 1.5, "motion.deform.flutter.hurst: must be in (0, 1)"),
    ("motion.deform.fold_rad", True, "motion.deform.fold_rad: must be a number, got a boolean"),
    ("motion.deform.spin_rad", 0.1, "motion.deform.spin_rad: unknown key"),
    ("motion.deform", [], "motion.deform: must be an object"),
    ("motion.wind.speed_m_s", -1.0, "motion.wind.speed_m_s: must be in [0, 60], got -1.0"),
    ("motion.wind.gust_rise_s", math.nan, "motion.wind.gust_rise_s: must be finite"),
    ("motion.wind.gusts", "yes", "motion.wind.gusts: must be a boolean"),
    ("motion.wind.gust_seed", -3, "motion.wind.gust_seed: must be in [0, 2**63)"),
    ("motion.wind.gust_min_m_s", 9.0, "motion.wind.gust_min_m_s: must be <= gust_max_m_s"),
    ("motion.wind.speed_m_s", int("9" * 400), "motion.wind.speed_m_s: must be finite"),
    # the digitiser's warnings
    ("warnings", "none", "warnings: must be a list"),
    ("warnings", [{"code": "merged"}], "warnings[0].message: missing"),
    ("warnings", [{"code": "merged", "message": "m", "x": 1}], "warnings[0].x: unknown key"),
    ("warnings", [{"code": 7, "message": "m"}], "warnings[0].code: must be a string"),
    ("warnings", [{"code": "merged", "message": ""}], "warnings[0]: message: must be a non-empty"),
    ("warnings", [{"code": "merged", "message": "a\nb"}], "warnings[0]: message: must be one line"),
    ("warnings", [{"code": "c" * 65, "message": "m"}], "warnings[0]: code: must be one line"),
    ("warnings", [{"code": "m", "message": "m"}] * 65, "warnings: holds at most 64 warnings"),
]


@pytest.fixture(scope="module")
def saved(small_model: LeafModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("valid")
    save_leaf(small_model, folder / "leaf.json", texture="external")  # the path edits need one
    return folder


def _variant(saved: Path, tmp_path: Path, doc: dict[str, Any] | str | bytes) -> Path:
    for texture in saved.glob("*.png"):
        (tmp_path / texture.name).write_bytes(texture.read_bytes())
    path = tmp_path / "leaf.json"
    if isinstance(doc, bytes):
        path.write_bytes(doc)
    elif isinstance(doc, str):
        path.write_text(doc)
    else:
        path.write_text(json.dumps(doc, allow_nan=True))
    return path


@pytest.mark.parametrize(
    ("where", "value", "message"), EDITS, ids=[e[0] + "=" + repr(e[1])[:20] for e in EDITS]
)
def test_each_broken_file_gives_its_own_error(
    saved: Path, tmp_path: Path, where: str, value: Any, message: str
) -> None:
    doc = json.loads((saved / "leaf.json").read_text())
    _set(doc, where, value)
    path = _variant(saved, tmp_path, doc)
    with pytest.raises(LeafModelError) as caught:
        load_leaf(path)
    text = str(caught.value)
    assert text.startswith("leaf.json: ")
    assert message in text, text


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (b"", "leaf.json: empty file"),
        (b'{"format": "leafstudio.leaf", "version": 1, "source": {', "not valid JSON (line 1"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "not a text file"),
        (b"[1, 2, 3]", "leaf.json: : must be an object"),
        (b"[" * 100000 + b"]" * 100000, "not valid JSON"),
        (b"null", "must be an object, got null"),
    ],
    ids=["empty", "truncated", "binary", "array", "deep", "null"],
)
def test_not_json_or_not_an_object(
    saved: Path, tmp_path: Path, content: bytes, message: str
) -> None:
    path = _variant(saved, tmp_path, content)
    with pytest.raises(LeafModelError, match=None) as caught:
        load_leaf(path)
    assert message in str(caught.value)


def test_missing_sections_and_files(saved: Path, tmp_path: Path) -> None:
    doc = json.loads((saved / "leaf.json").read_text())
    _delete(doc, "mesh")
    with pytest.raises(LeafModelError, match=r"^leaf\.json: mesh: missing$"):
        load_leaf(_variant(saved, tmp_path, doc))
    with pytest.raises(LeafModelError, match="no such file"):
        load_leaf(tmp_path / "nothing-here.json")


def test_texture_that_is_not_a_png(saved: Path, tmp_path: Path) -> None:
    doc = json.loads((saved / "leaf.json").read_text())
    path = _variant(saved, tmp_path, doc)
    (tmp_path / doc["texture"]["path"]).write_text("not an image at all")
    with pytest.raises(LeafModelError, match=r"texture\.path: unreadable texture image"):
        load_leaf(path)


def test_bad_base64(saved: Path, tmp_path: Path) -> None:
    doc = json.loads((saved / "leaf.json").read_text())
    del doc["texture"]["path"]
    doc["texture"]["data_uri"] = "data:image/png;base64,@@not base64@@"
    with pytest.raises(LeafModelError, match=r"texture\.data_uri: not valid base64"):
        load_leaf(_variant(saved, tmp_path, doc))


def test_the_corpus_is_big_enough() -> None:
    assert len(EDITS) + 6 + 4 >= 30


def test_saving_into_a_missing_folder_keeps_nothing_half_written(
    small_model: LeafModel, tmp_path: Path
) -> None:
    with pytest.raises(LeafModelError, match="does not exist"):
        save_leaf(small_model, tmp_path / "no" / "such" / "leaf.json")


# --------------------------------------------------------------------------------------------
# mutations: a valid file changed anywhere is either a model or a LeafModelError


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [prefix]
    if isinstance(doc, dict):
        for key, value in doc.items():
            out += _paths(value, (*prefix, key))
    elif isinstance(doc, list):
        for i, value in enumerate(doc[:3]):  # a few rows of each array are enough
            out += _paths(value, (*prefix, i))
    return out


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)


@settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@pytest.mark.slow
@given(data=st.data())
def test_mutated_files_never_raise_anything_else(
    saved: Path, tmp_path: Path, data: st.DataObject
) -> None:
    original = json.loads((saved / "leaf.json").read_text())
    doc = copy.deepcopy(original)
    paths = _paths(doc)
    where = data.draw(st.sampled_from(paths[1:]))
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
    path = _variant(saved, tmp_path, doc)
    try:
        model = load_leaf(path)
    except LeafModelError as error:
        assert str(error).startswith("leaf.json: ")
    else:
        assert isinstance(model, LeafModel)


# --------------------------------------------------------------------------------------------
# SIGKILL during saves: the file on disk always loads


@pytest.mark.slow
def test_killing_a_saving_process_never_breaks_the_file(
    small_model: LeafModel, tmp_path: Path
) -> None:
    import dataclasses
    import multiprocessing

    path = tmp_path / "leaf.json"
    variants = []
    for i in range(2):
        texture = np.array(small_model.texture_rgba)
        texture[..., 0] = (texture[..., 0].astype(int) + 60 * i) % 256
        variants.append(
            dataclasses.replace(
                small_model,
                texture_rgba=texture,
                motion=MotionParams(helix_coupling=0.1 * (i + 1)),
            )
        )
    save_leaf(variants[0], path)

    def keep_saving(i: int) -> None:  # runs in the forked child
        while True:
            save_leaf(variants[i % 2], path)
            i += 1

    context = multiprocessing.get_context("fork")
    rng = random.Random(20071)
    seen = set()
    for kill in range(50):
        child = context.Process(target=keep_saving, args=(kill,))
        child.start()
        time.sleep(rng.uniform(0.0, 0.15))
        os.kill(child.pid, signal.SIGKILL)  # type: ignore[arg-type]
        child.join()
        model = load_leaf(path)  # must always load: the old or the new file, never half of one
        seen.add(model.motion.helix_coupling)
        expected = variants[0] if model.motion.helix_coupling == 0.1 else variants[1]
        np.testing.assert_array_equal(model.texture_rgba, expected.texture_rgba)
    assert seen == {0.1, 0.2}  # the kills landed in both phases of the alternation
    # leftovers of interrupted saves are hidden temporary files, never the model's own name
    for leftover in tmp_path.iterdir():
        assert (
            leftover.name == "leaf.json"
            or leftover.name.startswith(".")
            or (leftover.name.startswith("leaf.") and leftover.suffix == ".png")
        )


def test_the_bundled_sample_model_loads_and_matches_its_scan() -> None:
    model = load_leaf(samples_dir() / "cornus_sample_leaf.json")
    assert model.scale.source == "grid" and model.petiole.present
    assert Path(model.source.path).resolve() == (samples_dir() / "cornus_sample_scan.png").resolve()
    from leafstudio.digitize.read import read_scan

    assert model.source.sha256 == read_scan(samples_dir() / "cornus_sample_scan.png").sha256
    assert 9.0 < model.measurements.blade_length < 11.0


def test_a_number_of_thousands_of_digits_is_one_clear_line(saved: Path, tmp_path: Path) -> None:
    text = (saved / "leaf.json").read_text(encoding="utf-8")
    key = '"helix_coupling": '
    start = text.index(key) + len(key)
    end = min(i for i in (text.find(",", start), text.find("}", start)) if i >= 0)
    for digits in (400, 5000):  # Python's int() refuses more than 4,300 digits
        broken = tmp_path / f"digits{digits}.json"
        broken.write_text(text[:start] + "9" * digits + text[end:], encoding="utf-8")
        for texture in saved.glob("*.png"):
            (tmp_path / texture.name).write_bytes(texture.read_bytes())
        with pytest.raises(LeafModelError, match=rf"^{broken.name}: ") as raised:
            load_leaf(broken)
        message = str(raised.value)
        if digits == 400:  # parsed: the field is named
            assert (
                "motion.helix_coupling: must be finite, got a number of about 401 digits" in message
            )
        else:  # beyond Python's int() limit: the parser refuses the file
            assert "not valid JSON (a number of thousands of digits" in message
        assert "sys.set_int_max_str_digits" not in message and "\n" not in message


def test_loading_allocates_about_the_file_not_the_cap(tmp_path: Path) -> None:
    # read(256 MiB + 1) would allocate the whole cap for every model before shrinking it.
    import tracemalloc

    from leafstudio.io._regular_file import read_bounded

    path = tmp_path / "m.json"
    path.write_bytes(b"x" * 200_000)
    tracemalloc.start()
    try:
        data = read_bounded(path, 256 * 1024 * 1024)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert data == b"x" * 200_000 and peak < 2_000_000
    assert read_bounded(path, 199_999) is None and read_bounded(path, 200_000) == data
