"""The plant document: a stem, the leaf instances on it, and the wind they share (issue 17).

A :class:`Plant` is what ``leafstudio-plant`` files hold (``docs/plant.md``;
:mod:`leafstudio.io.plant_json` reads and writes them). It does not hold leaf geometry: each
:class:`LeafInstance` names a leaf model file by a path *relative to the plant file's folder*
and says where on the stem that leaf hangs, how it is turned and scaled, and which seed its own
noise uses. Many instances may share one leaf model.

Conventions (those of :mod:`leafstudio.geometry.phyllotaxis`): the plant frame is in
centimetres; an instance's rotation (:meth:`Plant.frames`) maps the leaf frame of
``docs/leaf-model.md`` (origin at the petiole's base, Z along the petiole) into the plant frame,
first turned by ``roll_rad`` about the leaf's own Z, then placed by the azimuth and elevation
exactly as :func:`~leafstudio.geometry.phyllotaxis.arrange` places it.

Pure numpy: no Qt, GL or OpenCV (checked by import-linter).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from leafstudio._checks import check_finite, check_positive
from leafstudio.geometry.phyllotaxis import Phyllotaxis, Stem, arrange
from leafstudio.motion import MotionParams
from leafstudio.motion.coherent import CoherentWind

__all__ = [
    "MAX_LEAVES",
    "MAX_NAME_CHARS",
    "MAX_REFERENCE_CHARS",
    "MAX_SCALE",
    "SEED_LIMIT",
    "LeafInstance",
    "Plant",
    "attachment_frames",
    "attachment_segments",
    "instance_seed",
]

#: Most leaf instances one plant may hold (a plant file stays a few MB).
MAX_LEAVES = 100_000
#: Longest plant name, in characters.
MAX_NAME_CHARS = 200
#: Longest leaf model reference, in characters.
MAX_REFERENCE_CHARS = 1024
#: Largest scale of one instance (relative to its leaf model).
MAX_SCALE = 100.0
#: Seeds are in ``[0, SEED_LIMIT)`` (what a noise channel takes).
SEED_LIMIT = 2**63
#: How many (point, segment) pairs :func:`attachment_segments` handles at once (memory bound).
_PAIRS_PER_CHUNK = 1 << 18
#: The first spawn key of :func:`instance_seed` (keeps its streams apart from arrange's).
_SEED_DOMAIN = 17


def instance_seed(plant_seed: int, index: int) -> int:
    """The noise seed of the `index`-th generated leaf of a phyllotaxis seeded `plant_seed`.

    ``SeedSequence(plant_seed, spawn_key=(17, index))``'s first 64-bit word, halved to fit
    ``[0, 2**63)``: the same on every machine, distinct leaves get unrelated seeds, and a leaf's
    seed does not depend on how many leaves the plant has.
    """
    state = np.random.SeedSequence(plant_seed, spawn_key=(_SEED_DOMAIN, index))
    return int(state.generate_state(1, dtype=np.uint64)[0]) >> 1


def _angle(value: float, name: str, limit: float | None) -> float:
    """`value` as a finite float, within ``[-limit, limit]`` when a limit is given."""
    result = check_finite(value, name)
    if limit is not None and abs(result) > limit:
        raise ValueError(f"{name}: must be in [-{limit:g}, {limit:g}], got {result!r}")
    return result


def _attach(value: ArrayLike) -> NDArray[np.float64]:
    """`value` as a read-only finite float64 array of shape (3,)."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"attach_cm: must be 3 finite numbers, got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"attach_cm: must be 3 finite numbers, got {value!r}")
    arr.flags.writeable = False
    return arr


def _check_reference(value: Any) -> str:
    """`value` as a leaf model reference: a one-line posix path (see :class:`LeafInstance`)."""
    if not isinstance(value, str):
        raise ValueError(f"model: must be a string, got {value!r}")
    if not value or len(value) > MAX_REFERENCE_CHARS:
        raise ValueError(f"model: must be 1 to {MAX_REFERENCE_CHARS} characters, got {len(value)}")
    if any(ord(c) < 32 or c == "\x7f" for c in value):
        raise ValueError(f"model: must hold no control characters, got {value!r}")
    if "\\" in value:
        raise ValueError(f"model: must use / as its separator (posix form), got {value!r}")
    return value


@dataclass(frozen=True, eq=False)
class LeafInstance:
    """One leaf on the plant: which leaf model, where, how turned, how big, which noise.

    Parameters
    ----------
    model : str
        The leaf model file (``docs/leaf-model.md``), as a path relative to the plant file's
        folder in posix form (``/`` separators), e.g. ``"leaves/oak.json"``: 1 to
        :data:`MAX_REFERENCE_CHARS` characters, no control characters, no backslash. That it
        is relative and stays inside the folder is checked where the folder is known
        (:func:`leafstudio.io.plant_json.save_plant` and ``load_plant``).
    attach_cm : array_like, shape (3,)
        Where the leaf's petiole base (its leaf-frame origin) sits, in the plant frame, cm.
    azimuth_rad, elevation_rad : float
        The leaf's direction as :func:`~leafstudio.geometry.phyllotaxis.arrange` gives it:
        the azimuth is any finite angle, the elevation in [-pi, pi].
    roll_rad : float
        A turn of the leaf about its own axis (the leaf frame's Z, along the petiole),
        applied before the azimuth and elevation; in [-pi, pi], default 0.
    scale : float
        The leaf's size relative to its model, in (0, :data:`MAX_SCALE`]; default 1.
    seed : int
        The seed of this leaf's own noise, in ``[0, 2**63)``; default 0.

    Raises
    ------
    ValueError
        Naming the field, for a value of the wrong type or out of range.

    Notes
    -----
    Compared by value: two instances are equal when every field is.
    """

    model: str
    attach_cm: NDArray[np.float64]
    azimuth_rad: float
    elevation_rad: float
    roll_rad: float = 0.0
    scale: float = 1.0
    seed: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "model", _check_reference(self.model))
        object.__setattr__(self, "attach_cm", _attach(self.attach_cm))
        object.__setattr__(self, "azimuth_rad", _angle(self.azimuth_rad, "azimuth_rad", None))
        elevation = _angle(self.elevation_rad, "elevation_rad", math.pi)
        object.__setattr__(self, "elevation_rad", elevation)
        object.__setattr__(self, "roll_rad", _angle(self.roll_rad, "roll_rad", math.pi))
        scale = check_positive(self.scale, "scale")
        if scale > MAX_SCALE:
            raise ValueError(f"scale: must be <= {MAX_SCALE:g}, got {scale!r}")
        object.__setattr__(self, "scale", scale)
        seed = self.seed
        if isinstance(seed, bool) or not isinstance(seed, numbers.Integral):
            raise ValueError(f"seed: must be an integer, got {seed!r}")
        if not 0 <= int(seed) < SEED_LIMIT:
            raise ValueError(f"seed: must be in [0, 2**63), got {int(seed)}")
        object.__setattr__(self, "seed", int(seed))

    def _key(self) -> tuple[Any, ...]:
        return (
            self.model,
            tuple(self.attach_cm.tolist()),
            self.azimuth_rad,
            self.elevation_rad,
            self.roll_rad,
            self.scale,
            self.seed,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LeafInstance):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


def attachment_segments(stem: Stem, attach_cm: ArrayLike) -> NDArray[np.int64]:
    """The stem segment each attachment point (M, 3) sits on: shape (M,), int64.

    A leaf :func:`~leafstudio.geometry.phyllotaxis.arrange` places at arc length s sits
    `radius_cm` from the axis point at s, perpendicular to that segment. So for each point
    and segment k the orthogonal projection onto the segment's line is taken (it must fall on
    the segment, to rounding), and the segment whose distance is nearest the radius wins;
    a tie goes to the later segment, as ``arrange`` takes the next segment at a vertex. A
    point that projects onto no segment takes the nearest end's segment. Cost: M x K work
    for K segments, in chunks of about :data:`_PAIRS_PER_CHUNK` pairs.
    """
    a = np.asarray(attach_cm, dtype=np.float64).reshape(-1, 3)
    points = stem.points_cm
    steps = np.diff(points, axis=0)
    lengths = np.sqrt(np.einsum("ij,ij->i", steps, steps))
    tangents = steps / lengths[:, None]
    slack = 1e-9 * max(1.0, float(np.abs(points).max()), stem.radius_cm)
    rows = max(1, _PAIRS_PER_CHUNK // lengths.size)
    segment = np.empty(a.shape[0], dtype=np.int64)
    for first in range(0, a.shape[0], rows):
        chunk = a[first : first + rows]
        offset = chunk[:, None, :] - points[None, :-1, :]  # (m, K, 3)
        along = np.einsum("mkj,kj->mk", offset, tangents)
        across = offset - along[..., None] * tangents[None]
        miss = np.abs(np.sqrt(np.einsum("mkj,mkj->mk", across, across)) - stem.radius_cm)
        on = (along >= -slack) & (along <= lengths[None] + slack)
        miss = np.where(on, miss, np.inf)
        best = miss.min(axis=1, keepdims=True)
        tied = miss <= best + slack
        segment[first : first + rows] = lengths.size - 1 - np.argmax(tied[:, ::-1], axis=1)
        off = ~np.isfinite(best[:, 0])
        if np.any(off):
            before = np.linalg.norm(chunk[off] - points[0], axis=1)
            after = np.linalg.norm(chunk[off] - points[-1], axis=1)
            segment[first : first + rows][off] = np.where(before <= after, 0, lengths.size - 1)
    return segment


def attachment_frames(
    stem: Stem, attach_cm: ArrayLike, azimuth_rad: ArrayLike, elevation_rad: ArrayLike
) -> NDArray[np.float64]:
    """The leaf frames ``arrange`` gives leaves at `attach_cm` with these angles: (M, 3, 3).

    The stem's frame (T, N, B) of each point's segment (:func:`attachment_segments`) and the
    formulas of :mod:`leafstudio.geometry.phyllotaxis`: ``r = cos(az) N + sin(az) B``,
    ``X = T x r``, ``Y = sin(e) T - cos(e) r``, ``Z = cos(e) T + sin(e) r`` (columns).
    """
    segment = attachment_segments(stem, attach_cm)
    steps = np.diff(stem.points_cm, axis=0)
    arc = np.concatenate([[0.0], np.cumsum(np.sqrt(np.einsum("ij,ij->i", steps, steps)))])
    middle = 0.5 * (arc[segment] + arc[segment + 1])  # inside the segment: its frame
    tangent, normal, binormal = stem.frame_at(middle)
    azimuth = np.asarray(azimuth_rad, dtype=np.float64).reshape(-1)
    elevation = np.asarray(elevation_rad, dtype=np.float64).reshape(-1)
    # the arithmetic of phyllotaxis.arrange, in its order (it has no function for it to call)
    radial = np.cos(azimuth)[:, None] * normal + np.sin(azimuth)[:, None] * binormal
    ce, se = np.cos(elevation)[:, None], np.sin(elevation)[:, None]
    frames = np.empty((azimuth.size, 3, 3))
    frames[:, :, 0] = np.cross(tangent, radial)
    frames[:, :, 1] = se * tangent - ce * radial
    frames[:, :, 2] = ce * tangent + se * radial
    return frames


def _check_name(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError(f"name: must be a string, got {value!r}")
    if not 1 <= len(value) <= MAX_NAME_CHARS:
        raise ValueError(f"name: must be 1 to {MAX_NAME_CHARS} characters, got {len(value)}")
    if any(ord(c) < 32 or c == "\x7f" for c in value):
        raise ValueError(f"name: must be one line without control characters, got {value!r}")
    return value


def _check_leaves(value: Any) -> tuple[LeafInstance, ...]:
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise ValueError(f"leaves: must be a sequence of LeafInstance, got {value!r}")
    if len(value) > MAX_LEAVES:
        raise ValueError(f"leaves: holds at most {MAX_LEAVES} instances, got {len(value)}")
    for i, leaf in enumerate(value):
        if not isinstance(leaf, LeafInstance):
            raise ValueError(f"leaves[{i}]: must be a LeafInstance, got {leaf!r}")
    return tuple(value)


@dataclass(frozen=True, eq=False)
class Plant:
    """A stem, its leaves and the wind they share: the plant document.

    Parameters
    ----------
    stem : Stem
        The stem's centreline and radius (:class:`~leafstudio.geometry.phyllotaxis.Stem`).
    leaves : sequence of LeafInstance
        The leaves, in order (stored as a tuple; may be empty, at most :data:`MAX_LEAVES`).
    generator : Phyllotaxis or None
        How the leaves were generated (:meth:`generate`), kept so they can be generated
        again; None when they were placed by hand.
    motion : MotionParams
        The shared motion of eq. (9)-(13) with the blade's deformation and the wind (each
        leaf's own noise uses its instance's seed).
    coherent : CoherentWind
        How the wind travels over the plant (:class:`~leafstudio.motion.coherent.CoherentWind`).
    name : str
        The plant's name: one line, 1 to :data:`MAX_NAME_CHARS` characters.

    Raises
    ------
    ValueError
        Naming the field, for a value of the wrong type or out of range.

    Notes
    -----
    Compared by value: the stems' points and radii, the leaves, generator, motion, coherent
    wind and name must all be equal.
    """

    stem: Stem
    leaves: tuple[LeafInstance, ...] = ()
    generator: Phyllotaxis | None = None
    motion: MotionParams = field(default_factory=MotionParams)
    coherent: CoherentWind = field(default_factory=CoherentWind)
    name: str = "plant"

    def __post_init__(self) -> None:
        if not isinstance(self.stem, Stem):
            raise ValueError(f"stem: must be a Stem, got {self.stem!r}")
        object.__setattr__(self, "leaves", _check_leaves(self.leaves))
        if self.generator is not None and not isinstance(self.generator, Phyllotaxis):
            raise ValueError(f"generator: must be a Phyllotaxis or None, got {self.generator!r}")
        if self.generator is not None and self.generator.last_node_cm > self.stem.length_cm:
            raise ValueError(
                f"generator: last_node_cm ({self.generator.last_node_cm:g}) lies beyond the "
                f"stem's length ({self.stem.length_cm:g} cm)"
            )
        if not isinstance(self.motion, MotionParams):
            raise ValueError(f"motion: must be a MotionParams, got {self.motion!r}")
        if not isinstance(self.coherent, CoherentWind):
            raise ValueError(f"coherent: must be a CoherentWind, got {self.coherent!r}")
        object.__setattr__(self, "name", _check_name(self.name))

    @classmethod
    def generate(
        cls,
        stem: Stem,
        phyllotaxis: Phyllotaxis,
        model_refs: Sequence[str],
        motion: MotionParams | None = None,
        coherent: CoherentWind | None = None,
        name: str = "plant",
    ) -> Plant:
        """A plant whose leaves :func:`~leafstudio.geometry.phyllotaxis.arrange` places.

        Parameters
        ----------
        stem : Stem
            The stem.
        phyllotaxis : Phyllotaxis
            The arrangement; kept as the plant's :attr:`generator`.
        model_refs : sequence of str
            Leaf model references (as :attr:`LeafInstance.model`), at least one. **Round
            robin:** the i-th placement in ``arrange``'s order gets ``model_refs[i % K]``,
            K = ``len(model_refs)``, so K models alternate along the stem.
        motion : MotionParams, optional
            The shared motion (default ``MotionParams()``).
        coherent : CoherentWind, optional
            The coherent wind (default ``CoherentWind()``).
        name : str
            The plant's name.

        Returns
        -------
        Plant
            One :class:`LeafInstance` per placement: its attachment point, azimuth, elevation
            and scale, roll 0, and seed :func:`instance_seed` ``(phyllotaxis.seed, i)``.

        Raises
        ------
        ValueError
            When `model_refs` is empty or holds a bad reference (naming it), when the
            phyllotaxis places more than :data:`MAX_LEAVES` leaves, or what ``arrange``,
            :class:`LeafInstance` (a jittered scale over :data:`MAX_SCALE`) and
            :class:`Plant` raise.
        """
        if isinstance(model_refs, str) or not isinstance(model_refs, Sequence):
            raise ValueError(f"model_refs: must be a sequence of strings, got {model_refs!r}")
        if not model_refs:
            raise ValueError("model_refs: needs at least one leaf model reference")
        refs = []
        for i, ref in enumerate(model_refs):
            try:
                refs.append(_check_reference(ref))
            except ValueError as error:
                raise ValueError(f"model_refs[{i}]: {error}") from None
        if not isinstance(phyllotaxis, Phyllotaxis):
            raise ValueError(f"phyllotaxis: must be a Phyllotaxis, got {phyllotaxis!r}")
        count = phyllotaxis.node_count * phyllotaxis.leaves_per_node
        if count > MAX_LEAVES:
            raise ValueError(
                f"phyllotaxis: places {count} leaves, more than a plant holds ({MAX_LEAVES})"
            )
        placements = arrange(stem, phyllotaxis)
        leaves = tuple(
            LeafInstance(
                model=refs[i % len(refs)],
                attach_cm=placements.attach_cm[i],
                azimuth_rad=float(placements.azimuth_rad[i]),
                elevation_rad=float(placements.elevation_rad[i]),
                scale=float(placements.scale[i]),
                seed=instance_seed(int(phyllotaxis.seed), i),
            )
            for i in range(len(placements.attach_cm))
        )
        return cls(
            stem=stem,
            leaves=leaves,
            generator=phyllotaxis,
            motion=MotionParams() if motion is None else motion,
            coherent=CoherentWind() if coherent is None else coherent,
            name=name,
        )

    def frames(self) -> NDArray[np.float64]:
        """The rotation of each leaf instance, shape (M, 3, 3) (M = ``len(leaves)``).

        Column j of ``frames()[i]`` is the leaf frame's axis j (X, Y, Z of
        ``docs/leaf-model.md``) in the plant frame, ``F = A @ Rz(roll_rad)``: the roll about
        the leaf's own Z first, then ``A``, the frame :func:`~leafstudio.geometry.phyllotaxis.
        arrange` builds from the azimuth and elevation in the stem's frame (T, N, B) where the
        leaf attaches (:func:`attachment_frames`). For a generated plant (roll 0) these are
        the placements' ``frames``.
        """
        if not self.leaves:
            return np.zeros((0, 3, 3))
        attach = np.stack([leaf.attach_cm for leaf in self.leaves])
        azimuth = np.array([leaf.azimuth_rad for leaf in self.leaves])
        elevation = np.array([leaf.elevation_rad for leaf in self.leaves])
        roll = np.array([leaf.roll_rad for leaf in self.leaves])
        placed = attachment_frames(self.stem, attach, azimuth, elevation)
        c, s = np.cos(roll), np.sin(roll)
        spin = np.zeros((roll.size, 3, 3))
        spin[:, 0, 0], spin[:, 0, 1] = c, -s
        spin[:, 1, 0], spin[:, 1, 1] = s, c
        spin[:, 2, 2] = 1.0
        result: NDArray[np.float64] = placed @ spin
        return result

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Plant):
            return NotImplemented
        return (
            np.array_equal(self.stem.points_cm, other.stem.points_cm)
            and self.stem.radius_cm == other.stem.radius_cm
            and self.leaves == other.leaves
            and self.generator == other.generator
            and self.motion == other.motion
            and self.coherent == other.coherent
            and self.name == other.name
        )

    def __hash__(self) -> int:
        return hash((self.name, self.leaves))
