"""glTF of the living leaf: morph targets, skinned petiole, wind, seamless loop.

The file is read back with pygltflib and evaluated as a viewer does (node transforms,
morph weights, then the skin) at every keyframe, and compared with the core's deformed,
posed mesh (``geometry.deform`` fields, ``wind_pose``, ``deform_weights``): <= 1e-4 m.
A looped export's pose and weights at t = T are those at t = 0, and the step across the
seam is within the 99th percentile of the clip's own steps.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pygltflib
import pytest
from numpy.typing import NDArray

from leafstudio.geometry.deform import (
    FIELD_NAMES,
    blade_mode_fields,
    deform_points,
    petiole_mode_fields,
    pose_petiole_points,
)
from leafstudio.geometry.drawn import blade_as_drawn, petiole_as_drawn
from leafstudio.io import load_leaf
from leafstudio.io.gltf import LEAF_TO_GLTF_ROTATION, METRES_PER_CM, export_gltf
from leafstudio.model import LeafModel
from leafstudio.motion import DeformParams, WindParams, deform_weights, wind_pose
from leafstudio.paths import samples_dir

F64 = NDArray[np.float64]
LOOP_S, FPS = 3.0, 20.0
WIND = WindParams(speed_m_s=5.0, gusts=True, gust_interval_s=1.0, azimuth_rad=0.7)
_DTYPES = {pygltflib.FLOAT: "<f4", pygltflib.UNSIGNED_BYTE: "u1"}
_WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


@pytest.fixture(scope="module")
def model() -> LeafModel:
    return load_leaf(samples_dir() / "cornus_sample_leaf.json")


@pytest.fixture(scope="module")
def living(model: LeafModel, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gltf") / "living.glb"
    export_gltf(model, path, fps=FPS, deform=DeformParams(), wind=WIND, loop_s=LOOP_S)
    return path


def _accessor(gltf: pygltflib.GLTF2, index: int) -> NDArray[Any]:
    accessor = gltf.accessors[index]
    view = gltf.bufferViews[accessor.bufferView]
    width = _WIDTHS[accessor.type]
    start = (view.byteOffset or 0) + (accessor.byteOffset or 0)
    data = np.frombuffer(
        gltf.binary_blob(),
        _DTYPES[accessor.componentType],
        count=accessor.count * width,
        offset=start,
    )
    return data.reshape(accessor.count, width).astype(np.float64)


def _node(gltf: pygltflib.GLTF2, name: str) -> int:
    found = [i for i, n in enumerate(gltf.nodes) if n.name == name]
    assert len(found) == 1
    return found[0]


def _quaternion_matrix(q: F64) -> F64:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _trs(rotation: Any, translation: Any) -> F64:
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = _quaternion_matrix(np.asarray(rotation, dtype=np.float64))
    if translation is not None:
        m[:3, 3] = translation
    return m


class _Playback:
    """The file evaluated at its keyframes, as a viewer would."""

    def __init__(self, path: Path) -> None:
        gltf = pygltflib.GLTF2().load_binary(path)
        self.gltf = gltf
        animation = gltf.animations[0]
        by_path = {
            (c.target.node, c.target.path): animation.samplers[c.sampler]
            for c in animation.channels
        }
        self.leaf = _node(gltf, "leaf")
        self.lamina = _node(gltf, "lamina")
        self.petiole = _node(gltf, "petiole")
        rotation = by_path[(self.leaf, "rotation")]
        self.times = _accessor(gltf, rotation.input)[:, 0]
        self.rotations = _accessor(gltf, rotation.output)
        self.shifts = _accessor(gltf, by_path[(self.leaf, "translation")].output)
        n = len(self.times)
        self.weights = {
            node: _accessor(gltf, by_path[(node, "weights")].output).reshape(n, len(FIELD_NAMES))
            for node in (self.lamina, self.petiole)
        }
        root = gltf.nodes[_node(gltf, "leaf_frame")]
        self.root = _trs(root.rotation, root.translation)

    def _morphed(self, node: int, key: int) -> F64:
        primitive = self.gltf.meshes[self.gltf.nodes[node].mesh].primitives[0]
        p = _accessor(self.gltf, primitive.attributes.POSITION)
        for k, target in enumerate(primitive.targets):
            p = p + self.weights[node][key, k] * _accessor(self.gltf, target["POSITION"])
        return p

    def leaf_global(self, key: int) -> F64:
        return self.root @ _trs(self.rotations[key], self.shifts[key])

    def blade(self, key: int) -> F64:
        p = self._morphed(self.lamina, key)
        m = self.leaf_global(key)
        return p @ m[:3, :3].T + m[:3, 3]

    def petiole_points(self, key: int) -> F64:
        p = self._morphed(self.petiole, key)
        node = self.gltf.nodes[self.petiole]
        skin = self.gltf.skins[node.skin]
        primitive = self.gltf.meshes[node.mesh].primitives[0]
        joints = _accessor(self.gltf, primitive.attributes.JOINTS_0).astype(int)
        weights = _accessor(self.gltf, primitive.attributes.WEIGHTS_0)
        ibm = _accessor(self.gltf, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        globals_ = []
        for j, joint in enumerate(skin.joints):
            g = self.leaf_global(key) if joint == self.leaf else self.root
            assert joint in (self.leaf, self.gltf.nodes[_node(self.gltf, "leaf_frame")].children[1])
            globals_.append(g @ ibm[j])
        out = np.zeros_like(p)
        homogeneous = np.hstack([p, np.ones((len(p), 1))])
        for c in range(4):
            mats = np.stack([globals_[j] for j in joints[:, c]])
            out += weights[:, c : c + 1] * np.einsum("vij,vj->vi", mats, homogeneous)[:, :3]
        return out


def _core(model: LeafModel, times: F64) -> tuple[F64, F64]:
    """The core's blade and petiole at `times`, in glTF metres: (n, Vb, 3), (n, Vp, 3)."""
    deform = DeformParams()
    transforms = wind_pose(model.motion, WIND, times, loop_s=LOOP_S).transform
    weights = deform_weights(deform, times, wind=WIND, loop_s=LOOP_S).stacked
    frame, blade_fields = blade_mode_fields(model, deform)
    pet_fields = petiole_mode_fields(model, frame, deform)
    blade_rest = blade_as_drawn(model)[0]
    pet_rest, _, _, arc = petiole_as_drawn(model.petiole)
    blades, petioles = [], []
    for m, w in zip(transforms, weights, strict=True):
        b = deform_points(blade_rest, blade_fields.positions, w)
        b = b @ m[:3, :3].T + m[:3, 3]
        p = pose_petiole_points(deform_points(pet_rest, pet_fields.positions, w), arc, m)
        blades.append(b * METRES_PER_CM @ LEAF_TO_GLTF_ROTATION.T)
        petioles.append(p * METRES_PER_CM @ LEAF_TO_GLTF_ROTATION.T)
    return np.stack(blades), np.stack(petioles)


def test_gltf_vertices_equal_the_cores_deformed_posed_mesh(model: LeafModel, living: Path) -> None:
    play = _Playback(living)
    n = round(LOOP_S * FPS)
    np.testing.assert_allclose(play.times, np.arange(n + 1) / FPS, atol=1e-6)
    keys = np.arange(0, n + 1, 7)
    blades, petioles = _core(model, play.times[keys])
    for i, key in enumerate(keys):
        assert np.abs(play.blade(key) - blades[i]).max() <= 1e-4
        assert np.abs(play.petiole_points(key) - petioles[i]).max() <= 1e-4
    # The modes are really there: the blade's shape changes between keys beyond the pose.
    assert np.abs(play.weights[play.lamina]).max() > 0.05
    np.testing.assert_array_equal(play.weights[play.lamina], play.weights[play.petiole])


def test_the_petiole_base_stays_and_its_top_follows_the_blade(living: Path) -> None:
    play = _Playback(living)
    bases, tops = [], []
    primitive = play.gltf.meshes[play.gltf.nodes[play.petiole].mesh].primitives[0]
    w = _accessor(play.gltf, primitive.attributes.WEIGHTS_0)
    for key in range(0, len(play.times), 5):
        pts = play.petiole_points(key)
        bases.append(pts[w[:, 1] == 0.0])
        tops.append(pts[w[:, 1] == 1.0])
    assert np.ptp(np.stack(bases), axis=0).max() < 1e-6
    assert np.ptp(np.stack(tops), axis=0).max() > 1e-3


def test_a_looped_clip_closes_on_its_first_frame_without_a_visible_seam(living: Path) -> None:
    play = _Playback(living)
    last = len(play.times) - 1
    np.testing.assert_allclose(play.leaf_global(last), play.leaf_global(0), atol=1e-6)
    np.testing.assert_allclose(play.weights[play.lamina][last], play.weights[play.lamina][0])
    shapes = np.stack([np.vstack([play.blade(k), play.petiole_points(k)]) for k in range(last + 1)])
    steps = np.linalg.norm(np.diff(shapes, axis=0), axis=2).max(axis=1)  # per frame, metres
    seam = steps[-1]  # frame n - 1 to frame n (= frame 0)
    assert seam <= np.percentile(steps[:-1], 99)
    assert seam > 0.0  # the motion goes on through the seam


def test_rigid_export_is_unchanged_by_the_new_arguments(model: LeafModel, tmp_path: Path) -> None:
    plain, explicit = tmp_path / "a.glb", tmp_path / "b.glb"
    export_gltf(model, plain, seconds=1.0)
    export_gltf(model, explicit, seconds=1.0, deform=None, wind=None, loop_s=None)
    assert plain.read_bytes() == explicit.read_bytes()
    gltf = pygltflib.GLTF2().load_binary(plain)
    assert not any(p.targets for m in gltf.meshes for p in m.primitives)
    assert not gltf.skins


def test_loop_needs_a_whole_number_of_frames(model: LeafModel, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="whole number"):
        export_gltf(model, tmp_path / "x.glb", fps=30.0, loop_s=1.01, deform=DeformParams())
