"""The plant document (issue 17): generated leaves, their frames, and the checks of each field."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest

from leafstudio.geometry.phyllotaxis import PATTERNS, Phyllotaxis, Stem, arrange
from leafstudio.motion import MotionParams
from leafstudio.plant import LeafInstance, Plant
from leafstudio.plant.document import instance_seed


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


def test_generate_places_arrange_leaves_round_robin(stem: Stem, plant: Plant) -> None:
    assert plant.generator is not None
    placements = arrange(stem, plant.generator)
    assert len(plant.leaves) == len(placements) == 15
    for i, leaf in enumerate(plant.leaves):
        assert leaf.model == ("oak.json", "leaves/ash.json")[i % 2]
        np.testing.assert_array_equal(leaf.attach_cm, placements.attach_cm[i])
        assert leaf.azimuth_rad == placements.azimuth_rad[i]
        assert leaf.elevation_rad == placements.elevation_rad[i]
        assert leaf.scale == placements.scale[i]
        assert leaf.roll_rad == 0.0
        assert leaf.seed == instance_seed(9, i)
    seeds = [leaf.seed for leaf in plant.leaves]
    assert len(set(seeds)) == len(seeds)
    assert all(0 <= seed < 2**63 for seed in seeds)
    other = Plant.generate(stem, dataclasses.replace(plant.generator, seed=10), ["oak.json"])
    assert not {leaf.seed for leaf in other.leaves} & set(seeds)


@pytest.mark.parametrize("pattern", PATTERNS)
def test_frames_are_the_placements_frames(stem: Stem, pattern: str) -> None:
    for jitter in (0.0, 0.4):
        ph = Phyllotaxis(
            pattern=pattern,  # type: ignore[arg-type]
            node_count=7,  # every node on a vertex of the stem (0, 5, ..., 30 cm)
            first_node_cm=0.0,
            last_node_cm=stem.length_cm,
            angle_jitter_rad=jitter,
            seed=3,
        )
        frames = Plant.generate(stem, ph, ["a.json"]).frames()
        np.testing.assert_allclose(frames, arrange(stem, ph).frames, rtol=0, atol=1e-12)
        ph = dataclasses.replace(ph, node_count=11, first_node_cm=1.3, last_node_cm=28.9)
        frames = Plant.generate(stem, ph, ["a.json"]).frames()
        np.testing.assert_allclose(frames, arrange(stem, ph).frames, rtol=0, atol=1e-12)


def test_roll_turns_the_leaf_about_its_own_axis(plant: Plant) -> None:
    rolled = dataclasses.replace(
        plant,
        leaves=tuple(dataclasses.replace(leaf, roll_rad=0.7) for leaf in plant.leaves),
    )
    before, after = plant.frames(), rolled.frames()
    np.testing.assert_allclose(after[:, :, 2], before[:, :, 2], atol=1e-12)  # Z is kept
    cosines = np.einsum("mi,mi->m", before[:, :, 0], after[:, :, 0])
    np.testing.assert_allclose(cosines, math.cos(0.7), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(after), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        np.swapaxes(after, 1, 2) @ after, np.broadcast_to(np.eye(3), after.shape), atol=1e-12
    )
    assert Plant(stem=plant.stem).frames().shape == (0, 3, 3)


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"model": ""}, "model"),
        ({"model": 3}, "model"),
        ({"model": "a\\b.json"}, "model"),
        ({"model": "a\nb.json"}, "model"),
        ({"attach_cm": [1.0, 2.0]}, "attach_cm"),
        ({"attach_cm": [1.0, math.nan, 2.0]}, "attach_cm"),
        ({"azimuth_rad": math.inf}, "azimuth_rad"),
        ({"elevation_rad": 4.0}, "elevation_rad"),
        ({"roll_rad": -3.5}, "roll_rad"),
        ({"scale": 0.0}, "scale"),
        ({"scale": 1000.0}, "scale"),
        ({"seed": -1}, "seed"),
        ({"seed": 2**63}, "seed"),
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
    ],
)
def test_a_bad_leaf_instance_names_its_field(changes: dict[str, Any], field: str) -> None:
    values: dict[str, Any] = {
        "model": "oak.json",
        "attach_cm": [0.0, 0.0, 1.0],
        "azimuth_rad": 0.5,
        "elevation_rad": 1.0,
        **changes,
    }
    with pytest.raises(ValueError, match=f"^{field}: "):
        LeafInstance(**values)


def test_a_bad_plant_names_its_field(stem: Stem, plant: Plant) -> None:
    leaf = plant.leaves[0]
    bad: list[tuple[dict[str, Any], str]] = [
        ({"stem": "stem"}, "stem"),
        ({"leaves": [leaf, "leaf"]}, r"leaves\[1\]"),
        ({"leaves": "oak.json"}, "leaves"),
        ({"generator": "spiral"}, "generator"),
        ({"generator": Phyllotaxis(last_node_cm=31.0)}, "generator"),  # beyond the stem
        ({"motion": {}}, "motion"),
        ({"coherent": 1.0}, "coherent"),
        ({"name": ""}, "name"),
        ({"name": "two\nlines"}, "name"),
        ({"name": 7}, "name"),
    ]
    for changes, field in bad:
        with pytest.raises(ValueError, match=f"^{field}: "):
            dataclasses.replace(plant, **changes)
    with pytest.raises(ValueError, match=r"^model_refs: needs at least one"):
        Plant.generate(stem, Phyllotaxis(), [])
    with pytest.raises(ValueError, match=r"^phyllotaxis: places 3200000 leaves, more than"):
        Plant.generate(
            stem, Phyllotaxis(pattern="whorled", node_count=50_000, whorl_count=64), ["a"]
        )
    with pytest.raises(ValueError, match=r"^model_refs\[1\]: model: "):
        Plant.generate(stem, Phyllotaxis(), ["a.json", ""])
    listed = dataclasses.replace(plant, leaves=[leaf])  # type: ignore[arg-type]
    assert listed.leaves == (leaf,)  # a list is kept as a tuple
