"""Leaves on a stem: the stem polyline, the phyllotaxis patterns, the leaves' frames."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from leafstudio.geometry import LeafPlacements, Phyllotaxis, Stem, arrange
from leafstudio.geometry.phyllotaxis import GOLDEN_ANGLE_RAD, leaf_frames

UPRIGHT = Stem(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 40.0]]), radius_cm=0.4)
#: A bent, twisting stem: every test of frames and attachment runs on it too.
BENT = Stem(
    np.array(
        [[0.0, 0.0, 0.0], [1.0, 0.5, 10.0], [4.0, -1.0, 18.0], [9.0, 2.0, 24.0], [15.0, 6.0, 26.0]]
    ),
    radius_cm=0.7,
)
STEMS = [UPRIGHT, BENT]


def angle_diff(a: np.ndarray, b: float | np.ndarray) -> np.ndarray:
    """The signed difference a - b wrapped into (-pi, pi]."""
    return np.angle(np.exp(1j * (np.asarray(a) - b)))


def axis_distance(stem: Stem, points: np.ndarray) -> np.ndarray:
    """Each point's distance from the stem's polyline (nearest point on any segment)."""
    p0, p1 = stem.points_cm[:-1], stem.points_cm[1:]
    seg = p1 - p0
    rel = points[:, None, :] - p0[None]
    f = np.clip(np.einsum("msk,sk->ms", rel, seg) / np.einsum("sk,sk->s", seg, seg), 0.0, 1.0)
    nearest = p0[None] + f[..., None] * seg[None]
    return np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)


def test_the_stem_measures_and_walks_its_polyline() -> None:
    steps = np.linalg.norm(np.diff(BENT.points_cm, axis=0), axis=1)
    assert BENT.length_cm == pytest.approx(steps.sum(), rel=1e-14)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    np.testing.assert_allclose(BENT.point_at(arc), BENT.points_cm, atol=1e-12)
    s = np.linspace(0.0, BENT.length_cm, 257)
    points = BENT.point_at(s)
    assert points.shape == (257, 3)
    np.testing.assert_allclose(axis_distance(BENT, points), 0.0, atol=1e-12)
    # Arc length is length: consecutive points are as far apart as their arc lengths.
    chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
    assert np.all(chords <= np.diff(s) + 1e-12) and chords.sum() > 0.99 * BENT.length_cm
    tangents = BENT.tangent_at(s)
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-14)
    t, n, b = BENT.frame_at(s)
    for u, v in ((t, n), (t, b), (n, b)):
        np.testing.assert_allclose(np.einsum("ik,ik->i", u, v), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.cross(t, n), b, atol=1e-12)


def test_an_upright_stems_frame_starts_at_plus_x() -> None:
    t, n, b = UPRIGHT.frame_at([0.0, 20.0])
    np.testing.assert_allclose(t, [[0, 0, 1]] * 2, atol=1e-15)
    np.testing.assert_allclose(n, [[1, 0, 0]] * 2, atol=1e-15)
    np.testing.assert_allclose(b, [[0, 1, 0]] * 2, atol=1e-15)


def test_the_frame_does_not_twist_round_a_planar_bend() -> None:
    """In a plane bend the transported normal stays in the plane's normal direction."""
    stem = Stem(
        np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 5.0], [0.0, 3.0, 9.0], [0.0, 8.0, 10.0]]), 0.2
    )
    _, n, _ = stem.frame_at(np.linspace(0.0, stem.length_cm, 40))
    np.testing.assert_allclose(n, np.tile([1.0, 0.0, 0.0], (40, 1)), atol=1e-12)


def test_spiral_leaves_turn_by_the_divergence() -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis(node_count=30, first_node_cm=1.0, last_node_cm=39.0))
    assert len(leaves) == 30
    assert math.degrees(GOLDEN_ANGLE_RAD) == pytest.approx(137.50776, abs=1e-5)
    np.testing.assert_allclose(
        angle_diff(np.diff(leaves.azimuth_rad), GOLDEN_ANGLE_RAD), 0.0, atol=1e-12
    )
    np.testing.assert_array_equal(leaves.node, np.arange(30))
    custom = arrange(UPRIGHT, Phyllotaxis(divergence_rad=math.radians(99.0), node_count=12))
    np.testing.assert_allclose(
        angle_diff(np.diff(custom.azimuth_rad), math.radians(99.0)), 0.0, atol=1e-12
    )
    # On the upright stem azimuth is the attachment's compass angle, from +X towards +Y.
    compass = np.arctan2(leaves.attach_cm[:, 1], leaves.attach_cm[:, 0])
    np.testing.assert_allclose(angle_diff(compass, leaves.azimuth_rad), 0.0, atol=1e-12)


def test_alternate_leaves_take_turns() -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis(pattern="alternate", node_count=9))
    np.testing.assert_allclose(angle_diff(np.diff(leaves.azimuth_rad), math.pi), 0.0, atol=1e-12)


def test_opposite_leaves_are_decussate_pairs() -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis(pattern="opposite", node_count=8))
    assert len(leaves) == 16
    np.testing.assert_array_equal(leaves.node, np.repeat(np.arange(8), 2))
    pairs = leaves.azimuth_rad.reshape(8, 2)
    np.testing.assert_allclose(np.abs(angle_diff(pairs[:, 1], pairs[:, 0])), math.pi, atol=1e-12)
    np.testing.assert_allclose(
        np.abs(angle_diff(pairs[1:, 0], pairs[:-1, 0])), math.pi / 2, atol=1e-12
    )
    heights = leaves.attach_cm[:, 2].reshape(8, 2)
    np.testing.assert_allclose(heights[:, 1], heights[:, 0], atol=1e-12)  # a pair shares its node
    assert np.all(np.diff(heights[:, 0]) > 0)


@pytest.mark.parametrize("k", [2, 3, 5])
def test_whorled_leaves_share_a_node_equally_spaced(k: int) -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis(pattern="whorled", whorl_count=k, node_count=6))
    assert len(leaves) == 6 * k
    whorls = leaves.azimuth_rad.reshape(6, k)
    ordered = np.sort(whorls, axis=1)
    gaps = np.diff(np.concatenate([ordered, ordered[:, :1] + 2 * math.pi], axis=1), axis=1)
    np.testing.assert_allclose(gaps, 2 * math.pi / k, atol=1e-12)
    np.testing.assert_allclose(angle_diff(whorls[1:, 0], whorls[:-1, 0]), math.pi / k, atol=1e-12)


@pytest.mark.parametrize("stem", STEMS)
@pytest.mark.parametrize("pattern", ["spiral", "alternate", "opposite", "whorled"])
def test_leaves_sit_on_the_stem_with_proper_frames(stem: Stem, pattern: Any) -> None:
    p = Phyllotaxis(
        pattern=pattern,
        node_count=11,
        first_node_cm=0.5,
        last_node_cm=stem.length_cm,
        angle_jitter_rad=0.3,
        size_jitter=0.4,
        seed=4,
    )
    leaves = arrange(stem, p)
    np.testing.assert_allclose(axis_distance(stem, leaves.attach_cm), stem.radius_cm, atol=1e-9)
    f = leaves.frames
    np.testing.assert_allclose(
        np.einsum("mki,mkj->mij", f, f), np.broadcast_to(np.eye(3), f.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-12)
    # The petiole (leaf Z) makes the petiole angle with the stem's tangent at its node.
    s = np.linspace(p.first_node_cm, p.last_node_cm, p.node_count)[leaves.node]
    tangent = stem.tangent_at(s)
    cos_angle = np.einsum("mk,mk->m", f[:, :, 2], tangent)
    np.testing.assert_allclose(cos_angle, np.cos(leaves.elevation_rad), atol=1e-12)
    # The petiole leans outwards, and the scanned face (leaf Y) looks up the stem and inwards.
    axis_point = stem.point_at(s)
    outward = leaves.attach_cm - axis_point
    assert np.all(np.einsum("mk,mk->m", f[:, :, 2], outward) > 0)
    assert np.all(np.einsum("mk,mk->m", f[:, :, 1], tangent) > 0)
    assert np.all(np.einsum("mk,mk->m", f[:, :, 1], outward) < 0)


def test_leaf_frames_rebuilds_arranges_frames_bitwise() -> None:
    p = Phyllotaxis(node_count=9, last_node_cm=BENT.length_cm, angle_jitter_rad=0.4, seed=2)
    leaves = arrange(BENT, p)
    s = np.linspace(p.first_node_cm, p.last_node_cm, p.node_count)[leaves.node]
    frames = leaf_frames(BENT, s, leaves.azimuth_rad, leaves.elevation_rad)
    np.testing.assert_array_equal(frames, leaves.frames)
    with pytest.raises(ValueError, match=r"^azimuth_rad:"):
        leaf_frames(BENT, s, leaves.azimuth_rad[:-1], leaves.elevation_rad)


def test_a_horizontal_petiole_faces_straight_up() -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis(petiole_angle_rad=math.pi / 2, node_count=5))
    np.testing.assert_allclose(leaves.frames[:, :, 1], np.tile([0.0, 0.0, 1.0], (5, 1)), atol=1e-15)
    np.testing.assert_allclose(leaves.frames[:, 2, 2], 0.0, atol=1e-15)


def test_jitter_follows_the_seed() -> None:
    plant = Phyllotaxis(
        node_count=40, last_node_cm=30.0, angle_jitter_rad=0.2, size_jitter=0.3, seed=11
    )
    first, again = arrange(UPRIGHT, plant), arrange(UPRIGHT, plant)
    assert first == again
    other = arrange(UPRIGHT, replace(plant, seed=12))
    assert not np.allclose(first.azimuth_rad, other.azimuth_rad)
    assert not np.allclose(first.scale, other.scale)
    plain = arrange(UPRIGHT, Phyllotaxis(node_count=40, last_node_cm=30.0))
    jitter = angle_diff(first.azimuth_rad, plain.azimuth_rad)
    assert 0 < np.abs(jitter).max() <= 0.2 and np.abs(jitter).std() > 0.05
    assert np.all(np.abs(first.elevation_rad - plant.petiole_angle_rad) <= 0.2)
    assert np.all((first.scale >= 0.7) & (first.scale <= 1.3)) and first.scale.std() > 0.05
    np.testing.assert_array_equal(plain.scale, 1.0)
    np.testing.assert_array_equal(plain.elevation_rad, plant.petiole_angle_rad)


def test_placements_are_read_only() -> None:
    leaves = arrange(UPRIGHT, Phyllotaxis())
    with pytest.raises(ValueError, match="read-only"):
        leaves.attach_cm[0, 0] = 1.0
    with pytest.raises(ValueError, match=r"^frames:"):
        LeafPlacements(
            leaves.attach_cm,
            leaves.azimuth_rad,
            leaves.elevation_rad,
            leaves.scale,
            leaves.node,
            leaves.frames[:-1],
        )
    assert hash(UPRIGHT) == hash(Stem(UPRIGHT.points_cm.copy(), 0.4)) and UPRIGHT != BENT


@pytest.mark.parametrize(
    ("points", "radius", "field"),
    [
        (np.zeros((1, 3)), 0.3, "points_cm"),
        (np.zeros((3, 2)), 0.3, "points_cm"),
        (np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.inf]]), 0.3, "points_cm"),
        (np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]), 0.3, "points_cm"),
        (np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), 0.0, "radius_cm"),
        (np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), math.nan, "radius_cm"),
    ],
)
def test_a_bad_stem_names_the_field(points: np.ndarray, radius: float, field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        Stem(points, radius)


def test_arc_lengths_off_the_stem_are_refused() -> None:
    with pytest.raises(ValueError, match=r"^s_cm:"):
        UPRIGHT.point_at([-0.1])
    with pytest.raises(ValueError, match=r"^s_cm:"):
        UPRIGHT.tangent_at(40.5)
    with pytest.raises(ValueError, match=r"^last_node_cm:"):
        arrange(UPRIGHT, Phyllotaxis(last_node_cm=41.0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"pattern": "helical"}, "pattern"),
        ({"divergence_rad": math.nan}, "divergence_rad"),
        ({"node_count": 0}, "node_count"),
        ({"node_count": 2.5}, "node_count"),
        ({"first_node_cm": -1.0}, "first_node_cm"),
        ({"first_node_cm": 5.0, "last_node_cm": 4.0}, "last_node_cm"),
        ({"petiole_angle_rad": 4.0}, "petiole_angle_rad"),
        ({"scale": 0.0}, "scale"),
        ({"size_jitter": 0.95}, "size_jitter"),
        ({"angle_jitter_rad": -0.1}, "angle_jitter_rad"),
        ({"seed": -1}, "seed"),
        ({"seed": True}, "seed"),
        ({"whorl_count": 1}, "whorl_count"),
    ],
)
def test_bad_phyllotaxis_names_the_field(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(ValueError, match=f"^{field}:"):
        Phyllotaxis(**kwargs)
