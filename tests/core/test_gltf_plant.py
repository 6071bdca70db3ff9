"""Plant glTF export (issue 17): validator, node tree, baked coherent wind, sample plant, CLI.

The Khronos glTF-Validator runs through ``test_gltf.py``'s ``validate_glb`` fixture (node and
npm; skipped where they are missing, as there).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import shutil
import struct
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pygltflib
import pytest
from numpy.typing import NDArray

from leafstudio.cli import main
from leafstudio.io import load_leaf, load_plant, save_plant
from leafstudio.io.gltf import METRES_PER_CM
from leafstudio.io.gltf_plant import (
    PLANT_TO_GLTF_QUATERNION_XYZW,
    PLANT_TO_GLTF_ROTATION,
    export_plant_gltf,
    is_plant_file,
    stem_tube,
)
from leafstudio.model import LeafModel, Petiole
from leafstudio.motion.coherent import CoherentWind, plant_poses
from leafstudio.paths import samples_dir
from leafstudio.plant import Plant


def _load_module(name: str, path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_GLTF_TESTS = _load_module(
    "_leafstudio_test_gltf_helpers", Path(__file__).with_name("test_gltf.py")
)
validate_glb = _GLTF_TESTS.validate_glb  # the session fixture that runs the Khronos validator
_accessor = _GLTF_TESTS._accessor
_quaternion_matrix = _GLTF_TESTS._quaternion_matrix

SEED_PLANT = samples_dir() / "cornus_sample_plant.json"
LEAF_FILE = "cornus_sample_leaf.json"
SECONDS, FPS = 2.0, 15.0
N_KEYS = 31


@pytest.fixture(scope="module")
def plant() -> Plant:
    return load_plant(SEED_PLANT)


@pytest.fixture(scope="module")
def leaf_model() -> LeafModel:
    return load_leaf(samples_dir() / LEAF_FILE)


@pytest.fixture(scope="module")
def exported(plant: Plant, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plant") / "plant.glb"
    export_plant_gltf(plant, SEED_PLANT, path, seconds=SECONDS, fps=FPS)
    return path


@pytest.fixture(scope="module")
def gltf(exported: Path) -> pygltflib.GLTF2:
    return pygltflib.GLTF2().load_binary(exported)


def _two_model_plant(plant: Plant) -> Plant:
    leaves = tuple(
        dataclasses.replace(leaf, model="a.json" if i % 3 else "b.json")
        for i, leaf in enumerate(plant.leaves)
    )
    return dataclasses.replace(plant, leaves=leaves)


# ---------------------------------------------------------------------------------------------
# the file


def test_khronos_validator_reports_no_errors_or_warnings(exported: Path, validate_glb: Any) -> None:
    report = validate_glb(exported)
    issues = report["issues"]
    assert issues["numErrors"] == 0, issues["messages"]
    assert issues["numWarnings"] == 0, issues["messages"]
    info = report["info"]
    assert info["animationCount"] == 1
    assert info["materialCount"] == 3  # lamina, petiole and stem
    assert info["hasTextures"] and not info["hasMorphTargets"] and not info["hasSkins"]


def test_one_node_per_instance_plus_stem_each_on_its_models_mesh(
    plant: Plant, gltf: pygltflib.GLTF2
) -> None:
    assert len(gltf.nodes) == len(plant.leaves) + 1 == 25
    assert sorted(gltf.scenes[gltf.scene].nodes) == list(range(len(gltf.nodes)))
    assert all(not node.children for node in gltf.nodes)
    stem = [n for n in gltf.nodes if n.name == "stem"]
    assert len(stem) == 1 and gltf.meshes[stem[0].mesh].name == "stem"
    leaves = [n for n in gltf.nodes if n.name.startswith("leaf_")]
    assert [n.name for n in leaves] == [f"leaf_{i}" for i in range(len(plant.leaves))]
    assert {gltf.meshes[n.mesh].name for n in leaves} == {LEAF_FILE}
    for node, leaf in zip(leaves, plant.leaves, strict=True):
        np.testing.assert_allclose(node.scale, [leaf.scale] * 3, rtol=1e-6)
    mesh = gltf.meshes[leaves[0].mesh]
    assert len(mesh.primitives) == 2  # lamina (textured) and petiole
    lamina = gltf.materials[mesh.primitives[0].material]
    assert lamina.pbrMetallicRoughness.baseColorTexture.index == 0


def test_two_models_get_two_meshes_textures_and_materials(
    plant: Plant, leaf_model: LeafModel, tmp_path: Path, validate_glb: Any
) -> None:
    two = _two_model_plant(plant)
    bare = dataclasses.replace(leaf_model, petiole=Petiole.absent())
    path = tmp_path / "two.glb"
    export_plant_gltf(
        two,
        tmp_path / "p.json",
        path,
        seconds=1.0,
        fps=10.0,
        models={"a.json": leaf_model, "b.json": bare},
    )
    report = validate_glb(path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
    gltf = pygltflib.GLTF2().load_binary(path)
    assert len(gltf.meshes) == 3 and len(gltf.textures) == 2 and len(gltf.samplers) == 1
    by_name = {mesh.name: i for i, mesh in enumerate(gltf.meshes)}
    assert len(gltf.meshes[by_name["a.json"]].primitives) == 2
    assert len(gltf.meshes[by_name["b.json"]].primitives) == 1
    textures = set()
    for i, leaf in enumerate(two.leaves):
        node = gltf.nodes[[n.name for n in gltf.nodes].index(f"leaf_{i}")]
        assert node.mesh == by_name[leaf.model]
        material = gltf.materials[gltf.meshes[node.mesh].primitives[0].material]
        textures.add((leaf.model, material.pbrMetallicRoughness.baseColorTexture.index))
    assert len(textures) == 2 and len({t for _, t in textures}) == 2


def _channel_keys(gltf: pygltflib.GLTF2, node: int, path: str) -> NDArray[Any]:
    animation = gltf.animations[0]
    (channel,) = [c for c in animation.channels if c.target.node == node and c.target.path == path]
    sampler = animation.samplers[channel.sampler]
    times = _accessor(gltf, sampler.input)[:, 0]
    np.testing.assert_allclose(times, np.arange(N_KEYS) / FPS, rtol=0, atol=1e-6)
    assert sampler.interpolation == "LINEAR"
    return np.asarray(_accessor(gltf, sampler.output), dtype=np.float64)


def test_baked_leaf_points_follow_plant_poses(plant: Plant, gltf: pygltflib.GLTF2) -> None:
    times = np.arange(N_KEYS) / FPS
    attach = np.stack([leaf.attach_cm for leaf in plant.leaves])
    seeds = np.array([leaf.seed for leaf in plant.leaves])
    frames = plant.frames()
    pose = plant_poses(plant.motion, attach, seeds, times, plant.coherent, frames=frames)
    names = [n.name for n in gltf.nodes]
    first = gltf.nodes[names.index("leaf_0")]
    positions_m = _accessor(gltf, gltf.meshes[first.mesh].primitives[0].attributes.POSITION)
    points_m = np.asarray(positions_m[:: max(1, len(positions_m) // 7)], dtype=np.float64)
    moved = 0.0
    for i in (0, 5, 11, 23):
        node = names.index(f"leaf_{i}")
        rotation = _quaternion_matrix(_channel_keys(gltf, node, "rotation"))  # (T, 3, 3)
        translation = _channel_keys(gltf, node, "translation")  # (T, 3)
        scale = gltf.nodes[node].scale[0]
        baked = scale * np.einsum("tij,pj->tpi", rotation, points_m) + translation[:, None, :]
        leaf = plant.leaves[i]
        p_cm = np.concatenate([points_m / METRES_PER_CM, np.ones((len(points_m), 1))], axis=1)
        posed_cm = np.einsum("tij,pj->tpi", pose.transform[:, i], p_cm)[..., :3]
        plant_cm = leaf.attach_cm + leaf.scale * np.einsum("ij,tpj->tpi", frames[i], posed_cm)
        expected_m = np.einsum("ij,tpj->tpi", PLANT_TO_GLTF_ROTATION, plant_cm) * METRES_PER_CM
        np.testing.assert_allclose(baked, expected_m, rtol=0, atol=1e-4)
        moved = max(moved, float(np.abs(expected_m - expected_m[:1]).max()))
    assert moved > 1e-3  # the wind moves the leaves by millimetres at least


def test_plant_frame_maps_up_to_gltf_y() -> None:
    assert np.allclose(PLANT_TO_GLTF_ROTATION @ [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
    assert np.isclose(np.linalg.det(PLANT_TO_GLTF_ROTATION), 1.0)
    np.testing.assert_allclose(
        _quaternion_matrix(PLANT_TO_GLTF_QUATERNION_XYZW), PLANT_TO_GLTF_ROTATION, atol=1e-12
    )


def test_stem_mesh_is_a_tube_of_the_stems_radius(plant: Plant, gltf: pygltflib.GLTF2) -> None:
    vertices_cm, normals, triangles = stem_tube(plant.stem)
    points = plant.stem.points_cm
    assert vertices_cm.shape == (len(points) * 12, 3) and triangles.max() < len(vertices_cm)
    rings = vertices_cm.reshape(len(points), 12, 3)
    radius = np.linalg.norm(rings - points[:, None, :], axis=2)
    np.testing.assert_allclose(radius, plant.stem.radius_cm, rtol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, rtol=1e-12)
    stem_node = next(n for n in gltf.nodes if n.name == "stem")
    positions = _accessor(gltf, gltf.meshes[stem_node.mesh].primitives[0].attributes.POSITION)
    expected = vertices_cm @ PLANT_TO_GLTF_ROTATION.T * METRES_PER_CM
    np.testing.assert_allclose(positions, expected, rtol=0, atol=1e-6)
    assert positions[:, 1].max() == pytest.approx(0.30, abs=0.01)  # 30 cm tall, up is +Y


def test_bad_arguments_raise_value_error_naming_them(plant: Plant, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="plant"):
        export_plant_gltf("plant", SEED_PLANT, tmp_path / "x.glb")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="glb"):
        export_plant_gltf(plant, SEED_PLANT, tmp_path / "x.gltf")
    with pytest.raises(ValueError, match="fps"):
        export_plant_gltf(plant, SEED_PLANT, tmp_path / "x.glb", fps=0.0)
    with pytest.raises(ValueError, match="leaf keyframes"):
        export_plant_gltf(plant, SEED_PLANT, tmp_path / "x.glb", seconds=3000.0, fps=30.0)
    with pytest.raises(ValueError, match="models: no leaf model for reference"):
        export_plant_gltf(plant, SEED_PLANT, tmp_path / "x.glb", models={})
    assert not (tmp_path / "x.glb").exists()


# ---------------------------------------------------------------------------------------------
# the sample plant


def test_sample_plant_script_is_deterministic_and_matches_the_shipped_file(
    tmp_path: Path,
) -> None:
    script = _load_module("_leafstudio_make_sample_plant", samples_dir() / "make_sample_plant.py")
    first, second = tmp_path / "first.json", tmp_path / "second.json"
    script.main([str(first)])
    script.main([str(second)])
    assert first.read_bytes() == second.read_bytes() == SEED_PLANT.read_bytes()
    plant = load_plant(SEED_PLANT)
    assert 20 <= len(plant.leaves) <= 30
    assert {leaf.model for leaf in plant.leaves} == {LEAF_FILE}
    assert plant.generator is not None and plant.generator.pattern == "spiral"
    assert 29.0 <= plant.stem.length_cm <= 31.0
    scales = np.array([leaf.scale for leaf in plant.leaves])
    assert scales.std() > 0.0  # jittered
    assert json.loads(SEED_PLANT.read_text())["format"] == "leafstudio-plant"


# ---------------------------------------------------------------------------------------------
# the command line


def test_cli_exports_the_sample_plant(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "plant.glb"
    code = main(["export", str(SEED_PLANT), "-o", str(out), "--seconds", "1", "--fps", "10"])
    assert code == 0, capsys.readouterr().err
    data = out.read_bytes()
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    gltf = pygltflib.GLTF2().load_binary(out)
    assert len(gltf.nodes) == 25


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


def test_cli_reports_a_missing_leaf_file_naming_both_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plant_file = tmp_path / "shoot.json"
    shutil.copyfile(SEED_PLANT, plant_file)  # without its leaf file
    code, err = _run(["export", str(plant_file), "-o", str(tmp_path / "x.glb")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "shoot.json" in err and LEAF_FILE in err and "no such file" in err
    assert not (tmp_path / "x.glb").exists()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ('{"format": "leafstudio-plant", "version": 1, ', "not valid JSON"),
        ('{"format": "leafstudio-plant", "version": 99}', "version"),
        ('{"format": "leafstudio-plant", "version": 1, "name": "x"}', "stem"),
    ],
)
def test_cli_reports_a_broken_plant_file_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, expected: str
) -> None:
    plant_file = tmp_path / "broken.json"
    plant_file.write_text(text)
    assert is_plant_file(plant_file)
    code, err = _run(["export", str(plant_file), "-o", str(tmp_path / "x.glb")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "broken.json" in err and expected in err


def _node_keys(gltf: pygltflib.GLTF2, node: int) -> tuple[NDArray[Any], ...]:
    """A node's key times, rotation (quaternion) keys and translation keys."""
    animation = gltf.animations[0]
    keys: dict[str, NDArray[Any]] = {}
    times = np.empty(0)
    for channel in animation.channels:
        if channel.target.node == node:
            sampler = animation.samplers[channel.sampler]
            times = _accessor(gltf, sampler.input)[:, 0]
            keys[channel.target.path] = np.asarray(_accessor(gltf, sampler.output))
    return times, keys["rotation"], keys["translation"]


def test_a_looped_export_ends_on_its_first_key_for_every_leaf(
    plant: Plant, gltf: pygltflib.GLTF2, tmp_path: Path, validate_glb: Any
) -> None:
    path = tmp_path / "loop.glb"
    export_plant_gltf(plant, SEED_PLANT, path, fps=FPS, loop_s=SECONDS)
    report = validate_glb(path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
    looped = pygltflib.GLTF2().load_binary(path)
    names = [n.name for n in looped.nodes]
    seam_steps, steps = [], []
    for i in range(len(plant.leaves)):
        times, q, shift = _node_keys(looped, names.index(f"leaf_{i}"))
        np.testing.assert_allclose(times, np.arange(N_KEYS) / FPS, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(q[-1], q[0])
        np.testing.assert_array_equal(shift[-1], shift[0])
        step = np.linalg.norm(np.diff(shift, axis=0), axis=1)
        seam_steps.append(step[-1])
        steps.append(step[:-1])
    # The seam is no jump: its last step is within the clip's own steps.
    assert max(seam_steps) <= np.percentile(np.concatenate(steps), 99.5)
    # An endless export does not close: its last key is not its first (the loop made it so).
    _, _, shift_open = _node_keys(gltf, [n.name for n in gltf.nodes].index("leaf_0"))
    assert np.abs(shift_open[-1] - shift_open[0]).max() > 1e-5


def test_a_looped_export_needs_whole_frames(plant: Plant, tmp_path: Path) -> None:
    path = tmp_path / "x.glb"
    with pytest.raises(ValueError, match="whole number"):
        export_plant_gltf(plant, SEED_PLANT, path, fps=30.0, loop_s=1.01)
    assert not path.exists()


def test_cli_exports_a_looped_plant(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "x.glb"
    code, err = _run(
        ["export", str(SEED_PLANT), "-o", str(out), "--loop", "--seconds", "1", "--fps", "10"],
        capsys,
    )
    assert code == 0, err
    gltf = pygltflib.GLTF2().load_binary(out)
    times, q, shift = _node_keys(gltf, [n.name for n in gltf.nodes].index("leaf_7"))
    np.testing.assert_allclose(times, np.arange(11) / 10.0, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(q[-1], q[0])
    np.testing.assert_array_equal(shift[-1], shift[0])


def test_cli_refuses_a_plant_loop_of_part_frames(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.glb"
    argv = ["export", str(SEED_PLANT), "-o", str(out), "--loop", "--seconds", "1.01"]
    code, err = _run(argv, capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"leafstudio export: {SEED_PLANT.name}: ") and "whole number" in err
    assert not out.exists()


def test_leaf_files_are_not_taken_for_plants(tmp_path: Path) -> None:
    assert not is_plant_file(samples_dir() / LEAF_FILE)
    assert not is_plant_file(tmp_path / "missing.json")
    assert not is_plant_file(tmp_path)
    (tmp_path / "other.json").write_text('{"format": "leafstudio-leaf-model"}')
    assert not is_plant_file(tmp_path / "other.json")


def test_cli_names_the_plant_when_its_wind_cannot_reach_a_leaf(
    plant: Plant, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    shutil.copyfile(samples_dir() / LEAF_FILE, tmp_path / LEAF_FILE)
    # No lead: the leaves downwind (the stem bends along the wind, +X) meet the wind after t=0.
    calm = dataclasses.replace(plant, coherent=CoherentWind(lead_s=0.0))
    save_plant(calm, tmp_path / "calm.json")
    code, err = _run(["export", str(tmp_path / "calm.json"), "-o", str(tmp_path / "x.glb")], capsys)
    assert code == 2 and err.count("\n") == 1
    assert err.startswith("leafstudio export: calm.json: ")
    assert not (tmp_path / "x.glb").exists()


def test_a_plant_without_leaves_is_its_stem(
    plant: Plant, tmp_path: Path, validate_glb: Any
) -> None:
    path = tmp_path / "bare.glb"
    export_plant_gltf(dataclasses.replace(plant, leaves=()), SEED_PLANT, path, models={})
    report = validate_glb(path)
    assert report["issues"]["numErrors"] == 0 and report["issues"]["numWarnings"] == 0
    gltf = pygltflib.GLTF2().load_binary(path)
    assert [n.name for n in gltf.nodes] == ["stem"] and not gltf.animations


def test_cli_reports_a_missing_output_folder_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "nowhere" / "x.glb"
    code, err = _run(["export", str(SEED_PLANT), "-o", str(out)], capsys)
    assert code == 2 and err == f"leafstudio export: {out}: folder {out.parent} does not exist\n"
