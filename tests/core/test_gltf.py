"""glTF export: Khronos validator, the baked motion against leaf_pose, mesh, texture, arguments.

The validator test runs the Khronos glTF-Validator (npm package ``gltf-validator``) with node.
It is installed once into ``$LEAFSTUDIO_NODE_DIR`` (default ``~/.cache/leafstudio-node``);
the test skips only when node or npm is missing.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
import pytest
from numpy.typing import ArrayLike, NDArray
from PIL import Image

from leafstudio.digitize.build import build_leaf
from leafstudio.geometry.drawn import (
    MIN_PETIOLE_SLICES,
    MIN_PETIOLE_STACKS,
    blade_as_drawn,
    petiole_as_drawn,
)
from leafstudio.geometry.mesh import petiole_tube
from leafstudio.io.gltf import (
    LEAF_TO_GLTF_ROTATION,
    MAX_KEYFRAMES,
    export_gltf,
    keyframe_times_s,
    rotation_quaternions_xyzw,
)
from leafstudio.model import LeafModel, Petiole
from leafstudio.motion import DeformParams, MotionParams, WindParams, leaf_pose
from leafstudio.paths import samples_dir

# Only pre-releases of gltf-validator 2 exist, so "gltf-validator@2" matches nothing: pin.
GLTF_VALIDATOR_VERSION = "2.0.0-dev.3.10"

SECONDS, FPS = 10.0, 30.0  # export_gltf's defaults
N_KEYS = 301  # floor(10 s * 30 fps) + 1

VALIDATE_JS = """\
const fs = require('fs');
const validator = require(process.argv[2]);
const bytes = new Uint8Array(fs.readFileSync(process.argv[3]));
validator.validateBytes(bytes, {maxIssues: 0})
  .then((report) => process.stdout.write(JSON.stringify(report)))
  .catch((error) => { console.error(String(error)); process.exit(2); });
"""

F64 = NDArray[np.float64]


# ---------------------------------------------------------------------------------------------
# fixtures and helpers


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return build_leaf(samples_dir() / "cornus_sample_scan.png")


@pytest.fixture(scope="module")
def bare_model(model: LeafModel) -> LeafModel:
    return dataclasses.replace(model, petiole=Petiole.absent())


@pytest.fixture(scope="module")
def exported(model: LeafModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gltf") / "leaf.glb"
    export_gltf(model, path)  # the defaults: 10 s at 30 fps
    return path


@pytest.fixture(scope="module")
def exported_bare(bare_model: LeafModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gltf") / "bare.glb"
    export_gltf(bare_model, path, seconds=2.0, fps=24.0)
    return path


@pytest.fixture(scope="module")
def exported_living(model: LeafModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The living leaf: bending blade (morph targets), skinned petiole, gusty wind, a loop."""
    path = tmp_path_factory.mktemp("gltf") / "living.glb"
    wind = WindParams(speed_m_s=6.0, gusts=True, gust_interval_s=1.5)
    export_gltf(model, path, fps=24.0, deform=DeformParams(), wind=wind, loop_s=2.5)
    return path


def _node_dir() -> Path:
    configured = os.environ.get("LEAFSTUDIO_NODE_DIR")
    return Path(configured) if configured else Path.home() / ".cache" / "leafstudio-node"


def _installed_version(package: Path) -> str | None:
    try:
        return str(json.loads((package / "package.json").read_text())["version"])
    except (OSError, ValueError, KeyError):
        return None


@pytest.fixture(scope="session")
def validate_glb(tmp_path_factory: pytest.TempPathFactory) -> Callable[[Path], dict[str, Any]]:
    """Run the Khronos glTF-Validator on a file and return its JSON report."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        reason = "node and npm are needed to run the Khronos glTF-Validator (gltf-validator)"
        if os.environ.get("LEAFSTUDIO_REQUIRE_NODE") == "1":  # CI installs them
            pytest.fail(f"{reason}; LEAFSTUDIO_REQUIRE_NODE=1")
        pytest.skip(reason)
    prefix = _node_dir()
    package = prefix / "node_modules" / "gltf-validator"
    if _installed_version(package) != GLTF_VALIDATOR_VERSION:
        prefix.mkdir(parents=True, exist_ok=True)
        command = [
            npm,
            "install",
            "--prefix",
            str(prefix),
            "--no-audit",
            "--no-fund",
            "--save-exact",
            f"gltf-validator@{GLTF_VALIDATOR_VERSION}",
        ]
        done = subprocess.run(command, capture_output=True, text=True, timeout=600, check=False)
        if done.returncode != 0 or _installed_version(package) != GLTF_VALIDATOR_VERSION:
            pytest.fail(
                f"could not install gltf-validator@{GLTF_VALIDATOR_VERSION} into {prefix} "
                f"(set LEAFSTUDIO_NODE_DIR to use another folder):\n{done.stdout}\n{done.stderr}"
            )
    script = tmp_path_factory.mktemp("validator") / "validate.js"
    script.write_text(VALIDATE_JS)

    def validate(path: Path) -> dict[str, Any]:
        done = subprocess.run(
            [node, str(script), str(package), str(path)],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
        assert done.returncode == 0, f"gltf-validator failed on {path}:\n{done.stderr}"
        report: dict[str, Any] = json.loads(done.stdout)
        return report

    return validate


_DTYPES = {
    pygltflib.FLOAT: "<f4",
    pygltflib.UNSIGNED_INT: "<u4",
    pygltflib.UNSIGNED_SHORT: "<u2",
    pygltflib.UNSIGNED_BYTE: "u1",
}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}


def _load(path: Path) -> pygltflib.GLTF2:
    return pygltflib.GLTF2().load_binary(path)


def _accessor(gltf: pygltflib.GLTF2, index: int) -> NDArray[Any]:
    """Decode an accessor (tightly packed, as export_gltf writes them) to (count, width)."""
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    dtype = np.dtype(_DTYPES[accessor.componentType])
    width = _WIDTHS[accessor.type]
    assert view.byteStride in (None, dtype.itemsize * width)
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    assert start + accessor.count * width * dtype.itemsize <= (view.byteOffset or 0) + (
        view.byteLength
    )
    data = np.frombuffer(gltf.binary_blob(), dtype, count=accessor.count * width, offset=start)
    return data.reshape(accessor.count, width)


def _view_bytes(gltf: pygltflib.GLTF2, index: int) -> bytes:
    view = gltf.bufferViews[index]
    start = view.byteOffset or 0
    return bytes(gltf.binary_blob()[start : start + view.byteLength])


def _node(gltf: pygltflib.GLTF2, name: str) -> tuple[int, pygltflib.Node]:
    matches = [(i, n) for i, n in enumerate(gltf.nodes) if n.name == name]
    assert len(matches) == 1, f"expected one node named {name!r}, got {len(matches)}"
    return matches[0]


def _quaternion_matrix(q: ArrayLike) -> F64:
    """(..., 4) unit quaternions (x, y, z, w) -> (..., 3, 3) rotation matrices (independent of
    the exporter's scipy-based conversion)."""
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def _trs(rotation: ArrayLike | None, translation: ArrayLike | None) -> F64:
    """A glTF node's local matrix from its rotation and translation (no scale used here)."""
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = _quaternion_matrix(rotation)
    if translation is not None:
        m[:3, 3] = translation
    return m


# ---------------------------------------------------------------------------------------------
# (1) the Khronos validator


@pytest.mark.parametrize("which", ["exported", "exported_bare", "exported_living"])
def test_khronos_validator_reports_no_errors_or_warnings(
    which: str, request: pytest.FixtureRequest, validate_glb: Callable[[Path], dict[str, Any]]
) -> None:
    path: Path = request.getfixturevalue(which)
    report = validate_glb(path)
    issues = report["issues"]
    messages = "\n".join(
        f"  [{m['severity']}] {m['code']} at {m.get('pointer', '?')}: {m['message']}"
        for m in issues["messages"]
    )
    summary = (
        f"{path.name}: {issues['numErrors']} errors, {issues['numWarnings']} warnings, "
        f"{issues['numInfos']} infos, {issues['numHints']} hints\n{messages}"
    )
    assert report["validatorVersion"] == GLTF_VALIDATOR_VERSION
    assert issues["numErrors"] == 0, summary
    assert issues["numWarnings"] == 0, summary
    assert report["mimeType"] == "model/gltf-binary"
    assert report["info"]["animationCount"] == 1
    assert report["info"]["hasTextures"] is True


# ---------------------------------------------------------------------------------------------
# (2) the baked motion equals leaf_pose at every keyframe


def test_keyframe_times_are_i_over_fps(exported: Path) -> None:
    gltf = _load(exported)
    (animation,) = gltf.animations
    inputs = {sampler.input for sampler in animation.samplers}
    assert len(inputs) == 1
    (times_index,) = inputs
    times = _accessor(gltf, times_index)[:, 0]
    assert times.shape == (N_KEYS,)
    np.testing.assert_allclose(times, np.arange(N_KEYS) / FPS, rtol=0, atol=1e-6)
    assert times[-1] == np.float32(SECONDS)
    accessor = gltf.accessors[times_index]
    assert accessor.min == [float(times[0])] and accessor.max == [float(times[-1])]
    assert np.all(np.diff(times) > 0)


def test_rotation_and_translation_match_leaf_pose_at_every_keyframe(
    model: LeafModel, exported: Path
) -> None:
    gltf = _load(exported)
    (animation,) = gltf.animations
    leaf_index, leaf_node = _node(gltf, "leaf")
    assert sorted(c.target.path for c in animation.channels) == ["rotation", "translation"]
    samplers = {c.target.path: animation.samplers[c.sampler] for c in animation.channels}
    assert all(c.target.node == leaf_index for c in animation.channels)
    assert all(s.interpolation == "LINEAR" for s in samplers.values())

    times_s = np.arange(N_KEYS) / FPS
    pose = leaf_pose(model.motion, times_s).transform
    q = _accessor(gltf, samplers["rotation"].output).astype(np.float64)
    shift_m = _accessor(gltf, samplers["translation"].output).astype(np.float64)
    assert q.shape == (N_KEYS, 4) and shift_m.shape == (N_KEYS, 3)

    # Unit, sign-continuous quaternions (slerp takes the short way between keys).
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) >= 0.0)

    # The leaf node's own keys are M(t) in the leaf frame, translation in metres.
    np.testing.assert_allclose(_quaternion_matrix(q), pose[:, :3, :3], rtol=0, atol=1e-5)
    np.testing.assert_allclose(shift_m * 100.0, pose[:, :3, 3], rtol=0, atol=1e-5)

    # After the documented mapping: world = leaf_frame's rotation C . M(t), lengths in metres.
    _, root = _node(gltf, "leaf_frame")
    assert gltf.scenes[gltf.scene].nodes == [gltf.nodes.index(root)]
    assert root.children == [leaf_index]
    assert root.scale is None and root.translation in (None, [0.0, 0.0, 0.0])
    world_root = _trs(root.rotation, root.translation)
    c = np.eye(4)
    c[:3, :3] = LEAF_TO_GLTF_ROTATION
    np.testing.assert_allclose(world_root, c, rtol=0, atol=1e-7)
    world = np.einsum(
        "ij,kjl->kil", world_root, np.stack([_trs(a, b) for a, b in zip(q, shift_m, strict=True)])
    )
    expected_rotation = LEAF_TO_GLTF_ROTATION @ pose[:, :3, :3]
    expected_shift_cm = np.einsum("ij,kj->ki", LEAF_TO_GLTF_ROTATION, pose[:, :3, 3])
    np.testing.assert_allclose(world[:, :3, :3], expected_rotation, rtol=0, atol=1e-5)
    np.testing.assert_allclose(world[:, :3, 3] * 100.0, expected_shift_cm, rtol=0, atol=1e-5)

    # The node's static pose (what a viewer shows with the animation stopped) is key 0.
    np.testing.assert_allclose(leaf_node.rotation, q[0], atol=1e-7)
    np.testing.assert_allclose(leaf_node.translation, shift_m[0], atol=1e-9)


def test_mapping_stands_the_leaf_up_facing_the_default_camera() -> None:
    c = LEAF_TO_GLTF_ROTATION
    np.testing.assert_array_equal(c @ [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])  # petiole -> up (+Y)
    np.testing.assert_array_equal(c @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0])  # front -> camera (+Z)
    np.testing.assert_array_equal(c @ [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0])  # viewer's left
    assert np.isclose(np.linalg.det(c), 1.0)


def test_rotation_quaternions_are_sign_continuous_through_full_turns() -> None:
    angles = np.linspace(0.0, 4.0 * math.pi, 97)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    matrices = np.stack([np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k) for a in angles])
    q = rotation_quaternions_xyzw(matrices)
    assert q[0, 3] >= 0.0
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.0)
    np.testing.assert_allclose(_quaternion_matrix(q), matrices, atol=1e-12)
    # Continuity makes the quaternion walk the whole double cover: at 2 pi it is -identity.
    np.testing.assert_allclose(q[48], [0.0, 0.0, 0.0, -1.0], atol=1e-12)


# ---------------------------------------------------------------------------------------------
# (3) mesh, texture and materials


def test_lamina_mesh_uv_and_normals_equal_the_model(model: LeafModel, exported: Path) -> None:
    gltf = _load(exported)
    _, lamina = _node(gltf, "lamina")
    (primitive,) = gltf.meshes[lamina.mesh].primitives
    assert primitive.mode == pygltflib.TRIANGLES
    mesh = model.mesh
    positions_m = _accessor(gltf, primitive.attributes.POSITION)
    normals = _accessor(gltf, primitive.attributes.NORMAL)
    uv = _accessor(gltf, primitive.attributes.TEXCOORD_0)
    triangles = _accessor(gltf, primitive.indices).reshape(-1, 3)
    # The blade as drawn: the model's mesh first, then its edge skirt (geometry.drawn).
    drawn_cm, drawn_normals, drawn_uv, drawn_triangles = blade_as_drawn(model)
    assert positions_m.shape == drawn_cm.shape
    assert triangles.shape == drawn_triangles.shape
    assert len(drawn_cm) > len(mesh.vertices_cm) and len(drawn_triangles) > len(mesh.triangles)
    np.testing.assert_array_equal(triangles, drawn_triangles)
    np.testing.assert_array_equal(triangles[: len(mesh.triangles)], mesh.triangles)
    np.testing.assert_allclose(positions_m * 100.0, drawn_cm, rtol=0, atol=1e-5)
    np.testing.assert_allclose(uv, drawn_uv, rtol=0, atol=1e-7)
    np.testing.assert_allclose(normals, drawn_normals, rtol=0, atol=1e-7)
    v_count = len(mesh.vertices_cm)
    np.testing.assert_allclose(positions_m[:v_count] * 100.0, mesh.vertices_cm, rtol=0, atol=1e-5)
    np.testing.assert_allclose(uv[:v_count], mesh.uv, rtol=0, atol=1e-7)
    accessor = gltf.accessors[primitive.attributes.POSITION]
    np.testing.assert_array_equal(accessor.min, positions_m.min(axis=0))
    np.testing.assert_array_equal(accessor.max, positions_m.max(axis=0))
    # The sample is flat, so every normal is the front's +Y, and the winding agrees with it.
    assert np.all(drawn_cm[:, 1] == 0.0)
    np.testing.assert_allclose(normals, np.tile([0.0, 1.0, 0.0], (len(normals), 1)), atol=1e-7)
    v = positions_m.astype(np.float64)[triangles]
    assert np.all(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])[:, 1] > 0.0)


def test_texture_is_the_models_png_and_the_material_cuts_by_alpha(
    model: LeafModel, exported: Path
) -> None:
    gltf = _load(exported)
    _, lamina = _node(gltf, "lamina")
    (primitive,) = gltf.meshes[lamina.mesh].primitives
    material = gltf.materials[primitive.material]
    assert material.alphaMode == "MASK" and material.alphaCutoff == 0.5
    assert material.doubleSided is True
    pbr = material.pbrMetallicRoughness
    assert pbr.metallicFactor == 0.0 and pbr.roughnessFactor == pytest.approx(0.8)
    assert pbr.baseColorTexture.texCoord in (None, 0)
    texture = gltf.textures[pbr.baseColorTexture.index]
    image = gltf.images[texture.source]
    assert image.mimeType == "image/png" and image.uri is None
    png = _view_bytes(gltf, image.bufferView)
    assert png.startswith(b"\x89PNG\r\n\x1a\n")
    with Image.open(io.BytesIO(png)) as decoded:
        assert decoded.mode == "RGBA"
        np.testing.assert_array_equal(np.asarray(decoded), model.texture_rgba)


def test_petiole_mesh_is_the_tube_and_moves_with_the_leaf(model: LeafModel, exported: Path) -> None:
    gltf = _load(exported)
    _, leaf = _node(gltf, "leaf")
    petiole_index, petiole = _node(gltf, "petiole")
    lamina_index, _ = _node(gltf, "lamina")
    assert sorted(leaf.children) == sorted([lamina_index, petiole_index])
    assert petiole.rotation is None and petiole.translation is None and petiole.scale is None
    (primitive,) = gltf.meshes[petiole.mesh].primitives
    p = model.petiole
    # The petiole as drawn: the tube at the renderer's tessellation, then cap and taper.
    vertices_cm, normals, triangles, _ = petiole_as_drawn(p)
    slices, stacks = max(p.slices, MIN_PETIOLE_SLICES), max(p.stacks, MIN_PETIOLE_STACKS)
    tube_cm, _, tube_triangles = petiole_tube(
        p.centreline_cm, p.base_radius_cm, p.top_radius_cm, slices, stacks
    )
    positions_m = _accessor(gltf, primitive.attributes.POSITION)
    assert positions_m.shape == vertices_cm.shape
    assert len(positions_m) > (stacks + 1) * slices  # the cap and the taper come on top
    np.testing.assert_allclose(positions_m * 100.0, vertices_cm, rtol=0, atol=1e-5)
    np.testing.assert_allclose(positions_m[: len(tube_cm)] * 100.0, tube_cm, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(triangles[: len(tube_triangles)], tube_triangles)
    np.testing.assert_allclose(_accessor(gltf, primitive.attributes.NORMAL), normals, atol=1e-6)
    np.testing.assert_array_equal(_accessor(gltf, primitive.indices).reshape(-1, 3), triangles)
    assert primitive.attributes.TEXCOORD_0 is None
    material = gltf.materials[primitive.material]
    assert material.pbrMetallicRoughness.baseColorTexture is None
    assert material.pbrMetallicRoughness.metallicFactor == 0.0
    assert material.alphaMode in (None, "OPAQUE")


def test_still_leaf_stands_up_in_gltf(model: LeafModel, tmp_path: Path) -> None:
    still = dataclasses.replace(
        model,
        motion=MotionParams(
            max_angle_x_rad=0.0,
            max_angle_y_rad=0.0,
            max_roll_rad=0.0,
            max_shift_x_cm=0.0,
            max_shift_y_cm=0.0,
            helix_coupling=0.0,
        ),
    )
    path = tmp_path / "still.glb"
    export_gltf(still, path, seconds=1.0, fps=2.0)
    gltf = _load(path)
    _, root = _node(gltf, "leaf_frame")
    _, leaf = _node(gltf, "leaf")
    _, lamina = _node(gltf, "lamina")
    (primitive,) = gltf.meshes[lamina.mesh].primitives
    world = _trs(root.rotation, root.translation) @ _trs(leaf.rotation, leaf.translation)
    local = _accessor(gltf, primitive.attributes.POSITION).astype(np.float64)
    points = local @ world[:3, :3].T + world[:3, 3]
    normals = _accessor(gltf, primitive.attributes.NORMAL) @ world[:3, :3].T
    # Tip up: world height (glTF +Y) is the distance along the petiole axis, in metres.
    drawn_cm = blade_as_drawn(model)[0]
    np.testing.assert_allclose(points[:, 1], drawn_cm[:, 2] / 100.0, atol=1e-7)
    assert points[:, 1].max() > 0.05  # a ~10 cm blade reaches well above the petiole base
    np.testing.assert_allclose(normals, np.tile([0.0, 0.0, 1.0], (len(normals), 1)), atol=1e-6)


# ---------------------------------------------------------------------------------------------
# (4) arguments and writing


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"seconds": 0.0}, "seconds"),
        ({"seconds": -1.0}, "seconds"),
        ({"seconds": math.nan}, "seconds"),
        ({"seconds": math.inf}, "seconds"),
        ({"seconds": "10"}, "seconds"),
        ({"seconds": True}, "seconds"),
        ({"fps": 0.0}, "fps"),
        ({"fps": -30.0}, "fps"),
        ({"fps": math.nan}, "fps"),
        ({"fps": math.inf}, "fps"),
        ({"fps": None}, "fps"),
        ({"seconds": 1e4, "fps": 1e3}, "seconds, fps"),  # 10 million keyframes
        ({"seconds": float(MAX_KEYFRAMES), "fps": 1.0}, "seconds, fps"),  # one too many
        ({"seconds": 0.01, "fps": 30.0}, "seconds, fps"),  # a single keyframe
    ],
)
def test_bad_arguments_raise_value_error_naming_them(
    model: LeafModel, tmp_path: Path, kwargs: dict[str, Any], name: str
) -> None:
    with pytest.raises(ValueError, match=rf"^{name}:"):
        export_gltf(model, tmp_path / "leaf.glb", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_keyframe_limit_is_inclusive() -> None:
    assert keyframe_times_s(float(MAX_KEYFRAMES - 1), 1.0).shape == (MAX_KEYFRAMES,)
    np.testing.assert_allclose(keyframe_times_s(0.3, 10.0), [0.0, 0.1, 0.2, 0.3])


def test_bad_model_and_path_raise_value_error(model: LeafModel, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^model:"):
        export_gltf("leaf.json", tmp_path / "leaf.glb")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^path:"):
        export_gltf(model, tmp_path / "leaf.gltf")
    assert list(tmp_path.iterdir()) == []


def test_write_is_atomic_and_replaces_an_old_file(model: LeafModel, tmp_path: Path) -> None:
    path = tmp_path / "leaf.glb"
    path.write_bytes(b"old")
    export_gltf(model, str(path), seconds=1.0, fps=10.0)
    assert path.read_bytes()[:4] == b"glTF"
    assert [p.name for p in tmp_path.iterdir()] == ["leaf.glb"]  # no temporary file left
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's owner-only 0o600
    with pytest.raises(FileNotFoundError):
        export_gltf(model, tmp_path / "missing" / "leaf.glb", seconds=1.0, fps=10.0)


# ---------------------------------------------------------------------------------------------
# (5) no petiole, no petiole mesh


def test_model_without_petiole_exports_only_the_lamina(
    bare_model: LeafModel, exported_bare: Path
) -> None:
    gltf = _load(exported_bare)
    assert [m.name for m in gltf.meshes] == ["lamina"]
    assert [m.name for m in gltf.materials] == ["lamina"]
    assert sorted(n.name for n in gltf.nodes) == ["lamina", "leaf", "leaf_frame"]
    _, leaf = _node(gltf, "leaf")
    lamina_index, _ = _node(gltf, "lamina")
    assert leaf.children == [lamina_index]
    (animation,) = gltf.animations
    times = _accessor(gltf, animation.samplers[0].input)[:, 0]
    np.testing.assert_allclose(times, np.arange(49) / 24.0, atol=1e-6)
    (primitive,) = gltf.meshes[0].primitives
    drawn_cm = blade_as_drawn(bare_model)[0]
    assert gltf.accessors[primitive.attributes.POSITION].count == len(drawn_cm)
