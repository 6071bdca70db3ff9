"""The leaf model file can't hurt the user's files (issue 12).

Real files, real processes, real kills: a save deletes nothing it did not write, the default
model is one self-contained file replaced atomically (20 concurrent writer/reader runs, 50
random SIGKILLs mid-save), whatever loads saves again, and hostile inputs (a PNG bomb, a FIFO,
duplicate keys) are refused at once.
"""

from __future__ import annotations

import base64
import dataclasses
import hashlib
import json
import math
import multiprocessing
import os
import random
import re
import shutil
import signal
import struct
import threading
import time
import zlib
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image

from leafstudio.cli import main
from leafstudio.digitize.build import build_leaf
from leafstudio.io import VERSION, LeafModelError, load_leaf, save_leaf
from leafstudio.io._atomic import TEMP_SUFFIX, remove_stale_temps, temp_pattern
from leafstudio.io.leaf_json import MAX_EXTRAS_DEPTH, MAX_TEXTURE_SIDE_PX
from leafstudio.model import LeafModel
from leafstudio.motion import MotionParams
from leafstudio.paths import samples_dir
from leafstudio.testing import LeafSpec, ScanSpec, synthesize_scan

#: Version-1 model files kept as they were written (the sample leaf as first shipped, with
#: its texture beside it): format 1 must keep loading.
VERSION_1_DIR = Path(__file__).resolve().parents[1] / "data" / "version1"
V1_MODEL = VERSION_1_DIR / "cornus_sample_leaf.json"
FORK = multiprocessing.get_context("fork")


@pytest.fixture(scope="module")
def small_model() -> LeafModel:
    truth = synthesize_scan(
        LeafSpec(blade_length_cm=4, blade_width_cm=2.5, petiole_length_cm=1.5),
        ScanSpec(dpi=60, margin_cm=0.5),
        rng=5,
    )
    return build_leaf(truth.image_rgb, dpi=60)


def _variants(model: LeafModel, n: int = 2) -> list[LeafModel]:
    """`n` models differing in texture and motion (helix_coupling 0.1, 0.2, ...)."""
    out = []
    for i in range(n):
        texture = np.array(model.texture_rgba)
        texture[..., 0] = (texture[..., 0].astype(int) + 60 * i) % 256
        out.append(
            dataclasses.replace(
                model, texture_rgba=texture, motion=MotionParams(helix_coupling=0.1 * (i + 1))
            )
        )
    return out


def _which(model: LeafModel, variants: list[LeafModel]) -> int:
    """The index of the variant `model` is, texture and motion agreeing (never a mixture)."""
    for i, variant in enumerate(variants):
        if model.motion == variant.motion:
            np.testing.assert_array_equal(model.texture_rgba, variant.texture_rgba)
            return i
    raise AssertionError(f"not one of the variants: {model.motion}")


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def _with_extras(model: LeafModel, extras: Any) -> LeafModel:
    copy = dataclasses.replace(model)
    object.__setattr__(copy, "extras", extras)
    return copy


# --------------------------------------------------------------------------------------------
# 1. nothing is deleted that the model did not record as its own


def test_digitize_into_the_scans_folder_deletes_none_of_the_users_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shutil.copy(samples_dir() / "cornus_sample_scan.png", tmp_path / "oak.png")
    (tmp_path / "oak.202401151230.png").write_bytes(b"the user's own scan of 15 January")
    (tmp_path / "oak.0123456789ab.png").write_bytes(b"another model's version-1 texture")
    (tmp_path / "oak.texture-0123456789abcdef.png").write_bytes(b"looks like ours, is not")
    (tmp_path / ".oak.json.1234.tmp").write_bytes(b"a hidden file, not one of our temps")
    before = _snapshot(tmp_path)
    monkeypatch.chdir(tmp_path)
    for _ in range(2):  # the second run replaces oak.json: still nothing else goes
        assert main(["digitize", "oak.png", "-o", "."]) == 0
    after = _snapshot(tmp_path)
    assert {name: after[name] for name in before} == before
    assert set(after) - set(before) == {"oak.json"}  # one self-contained file
    assert load_leaf(tmp_path / "oak.json").texture_rgba.shape[2] == 4


def test_resaving_a_version_1_model_keeps_the_texture_its_copies_use(tmp_path: Path) -> None:
    v1 = json.loads(V1_MODEL.read_text())
    assert v1["version"] == 1
    texture_name = v1["texture"]["path"]
    shutil.copy(V1_MODEL.with_name(texture_name), tmp_path / texture_name)
    v1["source"]["path"] = None
    for name in ("oak.json", "backup.json"):  # a copy of the model sharing its texture
        (tmp_path / name).write_text(json.dumps(v1))
    before = _snapshot(tmp_path)
    model = load_leaf(tmp_path / "oak.json")
    save_leaf(model, tmp_path / "oak.json")
    save_leaf(model, tmp_path / "oak.json", texture="external")
    save_leaf(model, tmp_path / "cornus_sample_leaf.json", texture="external")  # same stem
    after = _snapshot(tmp_path)
    assert {name: after[name] for name in before if name != "oak.json"} == {
        name: data for name, data in before.items() if name != "oak.json"
    }
    np.testing.assert_array_equal(
        load_leaf(tmp_path / "backup.json").texture_rgba, model.texture_rgba
    )
    assert load_leaf(tmp_path / "oak.json").motion == model.motion


def test_an_external_texture_never_overwrites_a_file(
    small_model: LeafModel, tmp_path: Path
) -> None:
    target = tmp_path / "leaf.json"
    save_leaf(small_model, target, texture="external")
    name = json.loads(target.read_text())["texture"]["path"]
    digest = json.loads(target.read_text())["texture"]["sha256"]
    assert name == f"leaf.texture-{digest[:16]}.png"
    assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest() == digest
    stamp = (tmp_path / name).stat().st_mtime_ns
    save_leaf(small_model, target, texture="external")  # the same bytes: reused, not rewritten
    assert (tmp_path / name).stat().st_mtime_ns == stamp
    # someone else's file under the short name: left alone, the long name is used
    other = tmp_path / "other"
    other.mkdir()
    (other / name).write_bytes(b"not this texture")
    save_leaf(small_model, other / "leaf.json", texture="external")
    assert (other / name).read_bytes() == b"not this texture"
    assert json.loads((other / "leaf.json").read_text())["texture"]["path"] == (
        f"leaf.texture-{digest}.png"
    )
    np.testing.assert_array_equal(
        load_leaf(other / "leaf.json").texture_rgba, small_model.texture_rgba
    )
    # both names taken by other files: refused, nothing written or changed
    third = tmp_path / "third"
    third.mkdir()
    for taken in (name, f"leaf.texture-{digest}.png"):
        (third / taken).write_bytes(b"taken")
    with pytest.raises(LeafModelError, match="not overwritten"):
        save_leaf(small_model, third / "leaf.json", texture="external")
    assert sorted(p.name for p in third.iterdir()) == sorted([name, f"leaf.texture-{digest}.png"])


# --------------------------------------------------------------------------------------------
# 2. version 2 by default self-contained; version 1 still loads


def test_the_default_model_is_one_self_contained_version_2_file(
    small_model: LeafModel, tmp_path: Path
) -> None:
    target = tmp_path / "leaf.json"
    save_leaf(small_model, target)
    assert [p.name for p in tmp_path.iterdir()] == ["leaf.json"]
    doc = json.loads(target.read_text())
    assert doc["version"] == VERSION == 4
    assert doc["texture"]["data_uri"].startswith("data:image/png;base64,")
    png = base64.b64decode(doc["texture"]["data_uri"].split(",", 1)[1])
    assert hashlib.sha256(png).hexdigest() == doc["texture"]["sha256"]
    moved = tmp_path / "elsewhere"
    moved.mkdir()
    shutil.move(target, moved / "moved.json")  # one file is the whole model
    np.testing.assert_array_equal(
        load_leaf(moved / "moved.json").texture_rgba, small_model.texture_rgba
    )


def test_version_1_models_load_both_forms(small_model: LeafModel, tmp_path: Path) -> None:
    model = load_leaf(V1_MODEL)  # the two-file form the package first shipped
    assert json.loads(V1_MODEL.read_text())["version"] == 1
    assert model.texture_rgba.shape[2] == 4
    save_leaf(small_model, tmp_path / "v2.json")
    doc = json.loads((tmp_path / "v2.json").read_text())
    doc["version"] = 1
    del doc["motion"]["deform"], doc["motion"]["wind"]  # format 4's, unknown to version 1
    texture = doc["texture"]
    del texture["sha256"]
    texture["png_base64"] = texture.pop("data_uri").split(",", 1)[1]
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    np.testing.assert_array_equal(
        load_leaf(tmp_path / "v1.json").texture_rgba, small_model.texture_rgba
    )
    doc["texture"]["data_uri"] = "data:image/png;base64," + texture.pop("png_base64")
    (tmp_path / "v1.json").write_text(json.dumps(doc))
    with pytest.raises(LeafModelError, match=r"texture\.data_uri: unknown key"):
        load_leaf(tmp_path / "v1.json")  # each version has its own keys


# --------------------------------------------------------------------------------------------
# 3. concurrent writers and readers; kills in the middle of saves


def _writer(model: LeafModel, path: Path, mode: str, saves: int) -> None:
    for _ in range(saves):
        save_leaf(model, path, texture=mode)  # type: ignore[arg-type]


def _reader(path: Path, stop: Any, out: Connection, variants: list[LeafModel]) -> None:
    loads, failures = 0, []
    while True:
        last = stop.is_set()
        try:
            _which(load_leaf(path), variants)
            loads += 1
        except Exception as error:  # every failure is reported, none may happen
            failures.append(f"{type(error).__name__}: {str(error)[:200]}")
        if last:
            break
    out.send((loads, failures))
    out.close()


@pytest.mark.slow
def test_two_writers_and_a_reader_never_see_a_broken_model(
    small_model: LeafModel, tmp_path: Path
) -> None:
    variants = _variants(small_model)
    total_loads = 0
    for run in range(20):
        mode = "embedded" if run % 2 == 0 else "external"
        folder = tmp_path / f"run{run}"
        folder.mkdir()
        path = folder / "leaf.json"
        save_leaf(variants[0], path, texture=mode)  # type: ignore[arg-type]
        stop = FORK.Event()
        receive, send = FORK.Pipe(duplex=False)
        reader = FORK.Process(target=_reader, args=(path, stop, send, variants))
        writers = [
            FORK.Process(target=_writer, args=(variants[i], path, mode, 10)) for i in range(2)
        ]
        reader.start()
        for writer in writers:
            writer.start()
        for writer in writers:
            writer.join(120)
            assert writer.exitcode == 0, f"run {run}: a writer failed"
        stop.set()
        assert receive.poll(120), f"run {run}: the reader did not finish"
        loads, failures = receive.recv()
        reader.join(30)
        assert failures == [], f"run {run} ({mode}): {len(failures)} failed loads: {failures[:3]}"
        assert loads > 0
        total_loads += loads
        _which(load_leaf(path), variants)  # the final file is complete and loadable
        leftovers = [p.name for p in folder.iterdir() if p.name.endswith(TEMP_SUFFIX)]
        assert leftovers == []
        if mode == "embedded":
            assert [p.name for p in folder.iterdir()] == ["leaf.json"]
    assert total_loads >= 20


def _keep_saving(variants: list[LeafModel], path: Path, mode: str, start: int) -> None:
    i = start
    while True:
        save_leaf(variants[i % 2], path, texture=mode)  # type: ignore[arg-type]
        i += 1


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["embedded", "external"])
def test_random_kills_mid_save_leave_the_old_or_the_new_model(
    small_model: LeafModel, tmp_path: Path, mode: str
) -> None:
    variants = _variants(small_model)
    path = tmp_path / "leaf.json"
    save_leaf(variants[0], path, texture=mode)  # type: ignore[arg-type]
    rng = random.Random(1200 + len(mode))
    seen: set[int] = set()
    with_temp = 0
    for kill in range(50):
        child = FORK.Process(target=_keep_saving, args=(variants, path, mode, kill))
        child.start()
        time.sleep(rng.uniform(0.0, 0.12))
        os.kill(child.pid, signal.SIGKILL)  # type: ignore[arg-type]
        child.join()
        assert child.exitcode == -signal.SIGKILL
        seen.add(_which(load_leaf(path), variants))  # old or new, complete
        temps = [p for p in tmp_path.iterdir() if temp_pattern(path.name).fullmatch(p.name)]
        with_temp += bool(temps)
        for temp in temps:  # leftovers are ours, hidden, and never the model's own name
            assert temp.name.startswith(".leaf.json.")
    assert seen == {0, 1}  # the kills landed in both phases of the alternation
    # the next save removes every leftover of the killed ones, and nothing else
    save_leaf(variants[0], path, texture=mode)  # type: ignore[arg-type]
    names = sorted(p.name for p in tmp_path.iterdir())
    if mode == "embedded":
        assert names == ["leaf.json"]
    else:
        textures = {
            json.loads(path.read_text())["texture"]["path"],
        }
        assert (
            set(names) - {"leaf.json"}
            <= {f"leaf.texture-{hashlib.sha256(_png(v)).hexdigest()[:16]}.png" for v in variants}
            | textures
        )
        for name in names:
            if name != "leaf.json":  # every texture written is complete
                assert hashlib.sha256((tmp_path / name).read_bytes()).hexdigest()[:16] in name
    print(f"{mode}: 50 kills, {with_temp} left a temporary file, all cleaned by the next save")


def _png(model: LeafModel) -> bytes:
    from leafstudio.io.leaf_json import encode_png

    return encode_png(model.texture_rgba)


def test_only_our_dead_writers_temp_files_are_removed(tmp_path: Path) -> None:
    path = tmp_path / "leaf.json"
    from leafstudio.io._atomic import _host_tag

    here = _host_tag()  # the tag this machine's saves put in their temporary files' names
    dead = FORK.Process(target=time.sleep, args=(0,))
    dead.start()
    dead.join()
    names = {
        "dead": f".leaf.json.{here}-{dead.pid}.0123456789abcdef{TEMP_SUFFIX}",
        "alive": f".leaf.json.{here}-{os.getpid()}.0123456789abcdef{TEMP_SUFFIX}",
        "other_host": f".leaf.json.ffffffff-{dead.pid}.0123456789abcdef{TEMP_SUFFIX}",
        "other_file": f".notes.json.{here}-{dead.pid}.0123456789abcdef{TEMP_SUFFIX}",
        "old_style": ".leaf.json.k2j3h4.tmp",
        "user": "leaf.json.lstmp",
    }
    for name in names.values():
        (tmp_path / name).write_bytes(b"x")
    removed = remove_stale_temps(path)
    assert [p.name for p in removed] == [names["dead"]]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        n for k, n in names.items() if k != "dead"
    )
    hour_ago = time.time() - 3600  # a writer on another host that stopped an hour ago
    os.utime(tmp_path / names["other_host"], (hour_ago, hour_ago))
    assert [p.name for p in remove_stale_temps(path)] == [names["other_host"]]
    # a file a writer still holds locked is never removed, however old it looks
    import fcntl

    held = tmp_path / names["dead"]
    with open(held, "wb") as handle:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX)
        os.utime(held, (hour_ago, hour_ago))
        assert remove_stale_temps(path) == [] and held.exists()
    assert remove_stale_temps(path) == [held]


def test_a_save_removes_what_killed_saves_left_of_other_textures(
    small_model: LeafModel, tmp_path: Path
) -> None:
    # A save killed while writing leaf.texture-A.png leaves that file's temporary; the next
    # save, with texture B, never writes name A again, so it must look under every texture
    # name of the model (found by the random-kill test in CI: 1 leftover in 50 kills).
    from leafstudio.io._atomic import _host_tag

    path = tmp_path / "leaf.json"
    here = _host_tag()
    dead = FORK.Process(target=time.sleep, args=(0,))
    dead.start()
    dead.join()
    texture = "leaf.texture-0123456789abcdef.png"
    names = {
        "dead": f".{texture}.{here}-{dead.pid}.0123456789abcdef{TEMP_SUFFIX}",
        "alive": f".{texture}.{here}-{os.getpid()}.fedcba9876543210{TEMP_SUFFIX}",
        "other_model": f".notes.texture-0123456789abcdef.png.{here}-{dead.pid}.0123456789abcdef"
        f"{TEMP_SUFFIX}",
        "user": f".{texture}.backup",
    }
    for name in names.values():
        (tmp_path / name).write_bytes(b"x")
    for mode in ("external", "embedded"):
        save_leaf(small_model, path, texture=mode)  # type: ignore[arg-type]
        left = {p.name for p in tmp_path.iterdir()}
        assert names["dead"] not in left
        assert {names["alive"], names["other_model"], names["user"]} <= left


# --------------------------------------------------------------------------------------------
# 4. what loads can be saved


def test_extras_that_cannot_be_saved_are_refused_at_load(
    small_model: LeafModel, tmp_path: Path
) -> None:
    save_leaf(small_model, tmp_path / "leaf.json")
    doc = json.loads((tmp_path / "leaf.json").read_text())
    deep: Any = 1
    for _ in range(MAX_EXTRAS_DEPTH + 1):
        deep = [deep]
    cases = [
        ({"a": {"b": [1, math.nan]}}, "extras.a.b[1]: must be finite"),
        ({"big": 1e400}, "extras.big: must be finite"),
        ({"deep": deep}, f"nested more than {MAX_EXTRAS_DEPTH} deep"),
    ]
    for extras, message in cases:
        doc["extras"] = extras
        (tmp_path / "bad.json").write_text(
            json.dumps(doc, allow_nan=True).replace("Infinity", "1e400")
        )
        with pytest.raises(LeafModelError) as caught:
            load_leaf(tmp_path / "bad.json")
        assert str(caught.value).startswith("bad.json: ") and message in str(caught.value)


def test_extras_the_program_sets_are_checked_before_anything_is_written(
    small_model: LeafModel, tmp_path: Path
) -> None:
    path = tmp_path / "leaf.json"
    save_leaf(small_model, path)
    before = path.read_bytes()
    for extras, message in [
        ({"x": math.inf}, "extras.x: must be finite"),
        ({"s": {1, 2}}, "extras.s: not a JSON value (set)"),
        ({1: "a"}, "keys must be strings"),
    ]:
        with pytest.raises(LeafModelError, match=re.escape(message)):
            save_leaf(_with_extras(small_model, extras), path)
        assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["leaf.json"]


json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**400), 10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=6),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=10,
)


@pytest.mark.slow
@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(extras=json_values, depth=st.integers(0, MAX_EXTRAS_DEPTH + 3))
def test_every_model_that_loads_saves_again_byte_identically(
    small_model: LeafModel, tmp_path_factory: pytest.TempPathFactory, extras: Any, depth: int
) -> None:
    folder = tmp_path_factory.mktemp("extras")
    save_leaf(small_model, folder / "leaf.json")
    doc = json.loads((folder / "leaf.json").read_text())
    value: Any = extras
    for _ in range(depth):
        value = {"k": value}
    doc["extras"] = {"v": value}
    (folder / "in.json").write_text(json.dumps(doc, allow_nan=True))
    try:
        loaded = load_leaf(folder / "in.json")
    except LeafModelError as error:
        assert str(error).startswith("in.json: extras")
        return
    save_leaf(loaded, folder / "out.json")  # what loads can be saved ...
    again = load_leaf(folder / "out.json")
    data = (folder / "out.json").read_bytes()
    save_leaf(again, folder / "out.json")  # ... and round-trips byte for byte
    assert (folder / "out.json").read_bytes() == data
    assert json.loads(data)["extras"] == json.loads((folder / "in.json").read_text())["extras"]


# --------------------------------------------------------------------------------------------
# 5. bounded inputs: PNG bombs, FIFOs and devices, duplicate keys


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def _bomb_png(side: int) -> bytes:
    """A real 1-bit grey PNG of side x side black pixels: tiny on disk, huge decoded."""
    rows = zlib.compressobj(9)
    row = b"\x00" * (1 + (side + 7) // 8)
    data = b"".join(rows.compress(row) for _ in range(side)) + rows.flush()
    header = struct.pack(">IIBBBBB", side, side, 1, 0, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + _chunk(b"IHDR", header)
        + _chunk(b"IDAT", data)
        + _chunk(b"IEND", b"")
    )


@pytest.mark.parametrize("mode", ["embedded", "external"])
def test_a_png_bomb_is_refused_from_its_header(
    small_model: LeafModel, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, mode: str
) -> None:
    side = MAX_TEXTURE_SIDE_PX + 1000  # 1.2 GB as RGBA, 2.2 MB as a file
    bomb = _bomb_png(side)
    assert len(bomb) < 4_000_000
    save_leaf(small_model, tmp_path / "leaf.json", texture=mode)  # type: ignore[arg-type]
    doc = json.loads((tmp_path / "leaf.json").read_text())
    del doc["texture"]["sha256"]
    if mode == "embedded":
        doc["texture"]["data_uri"] = "data:image/png;base64," + base64.b64encode(bomb).decode()
    else:
        (tmp_path / doc["texture"]["path"]).write_bytes(bomb)
    (tmp_path / "leaf.json").write_text(json.dumps(doc))
    opened: list[object] = []
    pil_open = Image.open

    def open_image(*args: Any, **kwargs: Any) -> Image.Image:
        opened.append(args[0])
        return pil_open(*args, **kwargs)

    monkeypatch.setattr(Image, "open", open_image)
    with pytest.raises(LeafModelError, match=r"PNG header says .* not decoded"):
        load_leaf(tmp_path / "leaf.json")
    assert opened == []  # refused from the header: Pillow never saw the image
    # a header that disagrees with texture.size_px is refused before decoding too
    doc["texture"]["size_px"] = [10, 10]
    small = _bomb_png(4000)
    if mode == "embedded":
        doc["texture"]["data_uri"] = "data:image/png;base64," + base64.b64encode(small).decode()
    else:
        (tmp_path / doc["texture"]["path"]).write_bytes(small)
    (tmp_path / "leaf.json").write_text(json.dumps(doc))
    with pytest.raises(
        LeafModelError, match=re.escape("the image is 4000x4000, texture.size_px says 10x10")
    ):
        load_leaf(tmp_path / "leaf.json")
    assert opened == []


def test_a_texture_too_large_to_load_is_not_saved(small_model: LeafModel, tmp_path: Path) -> None:
    wide = np.zeros((1, MAX_TEXTURE_SIDE_PX + 1, 4), dtype=np.uint8)
    try:
        model = dataclasses.replace(small_model, texture_rgba=wide)
    except ValueError:
        pytest.skip("the model itself refuses such a texture")
    with pytest.raises(LeafModelError, match="more than a leaf model may hold"):
        save_leaf(model, tmp_path / "leaf.json")
    assert list(tmp_path.iterdir()) == []


def _finishes(call: Callable[[], object], seconds: float = 5.0) -> BaseException | None:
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
def test_fifos_and_devices_are_refused_at_once(small_model: LeafModel, tmp_path: Path) -> None:
    save_leaf(small_model, tmp_path / "leaf.json", texture="external")
    doc = json.loads((tmp_path / "leaf.json").read_text())
    os.mkfifo(tmp_path / "pipe.png")
    doc["texture"]["path"] = "pipe.png"
    (tmp_path / "fifo_texture.json").write_text(json.dumps(doc))
    error = _finishes(lambda: load_leaf(tmp_path / "fifo_texture.json"))
    assert isinstance(error, LeafModelError)
    assert "texture.path: 'pipe.png' is not a regular file" in str(error)
    os.mkfifo(tmp_path / "pipe.json")
    error = _finishes(lambda: load_leaf(tmp_path / "pipe.json"))
    assert isinstance(error, LeafModelError) and "pipe.json: not a regular file" in str(error)
    for device in ("/dev/zero", "/dev/null"):
        if os.path.exists(device):
            error = _finishes(lambda device=device: load_leaf(device))  # type: ignore[misc]
            assert isinstance(error, LeafModelError) and "not a regular file" in str(error)
    error = _finishes(lambda: load_leaf(tmp_path))
    assert isinstance(error, LeafModelError) and "not a regular file" in str(error)


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ('"format": "leafstudio.leaf", "version": 2, "version": 1', "version"),
        ('"format": "leafstudio.leaf", "extras": {"a": 1, "a": 2}', "a"),
    ],
)
def test_duplicate_keys_are_an_error(tmp_path: Path, text: str, key: str) -> None:
    (tmp_path / "dup.json").write_text("{" + text + "}")
    with pytest.raises(LeafModelError, match=f"^dup.json: duplicate key '{key}'"):
        load_leaf(tmp_path / "dup.json")


def test_a_duplicate_key_in_a_real_model_is_refused(small_model: LeafModel, tmp_path: Path) -> None:
    save_leaf(small_model, tmp_path / "leaf.json")
    text = (tmp_path / "leaf.json").read_text()
    text = text.replace('"motion": {', '"motion": {\n  "helix_coupling": 4.0,', 1)
    (tmp_path / "leaf.json").write_text(text)
    with pytest.raises(LeafModelError, match="duplicate key 'helix_coupling'"):
        load_leaf(tmp_path / "leaf.json")


def test_every_version_1_file_of_the_suite_loads_and_resaves_as_version_3(tmp_path: Path) -> None:
    files = sorted(VERSION_1_DIR.glob("*.json"))
    assert files  # the folder holds the suite's version-1 models
    for path in files:
        assert json.loads(path.read_text())["version"] == 1, path.name
        old = load_leaf(path)
        assert old.corrections is None
        save_leaf(old, tmp_path / path.name)
        assert json.loads((tmp_path / path.name).read_text())["version"] == VERSION == 4
        new = load_leaf(tmp_path / path.name)
        assert new.measurements == old.measurements and new.motion == old.motion
        np.testing.assert_array_equal(new.texture_rgba, old.texture_rgba)
        np.testing.assert_array_equal(new.mesh.vertices_cm, old.mesh.vertices_cm)
