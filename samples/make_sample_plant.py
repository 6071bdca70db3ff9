"""Make ``samples/cornus_sample_plant.json``, LeafStudio's bundled sample plant (issue 17).

A young shoot carrying 24 copies of the sample leaf (``cornus_sample_leaf.json``, beside the
plant): a 30 cm stem, 3.5 mm thick, bending gently to one side (3 cm off the vertical at its
top), with the leaves in a golden-angle spiral from 4 to 29 cm, their petioles 55 degrees
from the stem, at 0.45 times the scanned leaf's size with 15 % size and 0.12 rad angle jitter
(seed 17), in a light breeze (2 m/s, gusts) that crosses the plant at 3 m/s.

The plant is deterministic: it is made by :meth:`leafstudio.plant.Plant.generate` and
:func:`leafstudio.io.save_plant` from the fixed numbers below, so running the script again
writes the same bytes. Regenerate it from the repository root with::

    python samples/make_sample_plant.py [OUT.json]

(``OUT.json`` defaults to ``samples/cornus_sample_plant.json``; another folder needs its own
``cornus_sample_leaf.json`` for the plant to load its leaves.)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
if str(REPO_ROOT) not in sys.path:  # runnable from a checkout without installing
    sys.path.insert(0, str(REPO_ROOT))

from leafstudio.geometry.phyllotaxis import GOLDEN_ANGLE_RAD, Phyllotaxis, Stem  # noqa: E402
from leafstudio.io import save_plant  # noqa: E402
from leafstudio.motion import MotionParams, WindParams  # noqa: E402
from leafstudio.motion.coherent import CoherentWind  # noqa: E402
from leafstudio.plant import Plant  # noqa: E402

OUTPUT = Path(__file__).resolve().parent / "cornus_sample_plant.json"
LEAF_FILE = "cornus_sample_leaf.json"
SEED = 17
STEM_HEIGHT_CM = 30.0
STEM_BEND_CM = 3.0
STEM_POINTS = 16


def stem_points_cm() -> list[list[float]]:
    """The stem's axis: ``(bend s**2, 0, height s)`` for s in [0, 1], rounded to 0.1 mm."""
    points = []
    for j in range(STEM_POINTS):
        s = j / (STEM_POINTS - 1)
        points.append([round(STEM_BEND_CM * s * s, 3), 0.0, round(STEM_HEIGHT_CM * s, 3)])
    return points


def sample_plant() -> Plant:
    """The sample plant (the module docstring describes it)."""
    stem = Stem(points_cm=stem_points_cm(), radius_cm=0.35)
    phyllotaxis = Phyllotaxis(
        pattern="spiral",
        divergence_rad=GOLDEN_ANGLE_RAD,
        node_count=24,
        first_node_cm=4.0,
        last_node_cm=29.0,
        petiole_angle_rad=math.radians(55.0),
        scale=0.45,
        size_jitter=0.15,
        angle_jitter_rad=0.12,
        seed=SEED,
    )
    motion = MotionParams().with_changes(wind=WindParams(speed_m_s=2.0, gusts=True))
    coherent = CoherentWind(front_speed_m_s=3.0, own_share=0.35, lead_s=10.0)
    return Plant.generate(
        stem, phyllotaxis, [LEAF_FILE], motion=motion, coherent=coherent, name="cornus shoot"
    )


def main(argv: list[str]) -> None:
    """Write the sample plant to ``argv[0]`` (default :data:`OUTPUT`)."""
    target = Path(argv[0]) if argv else OUTPUT
    plant = sample_plant()
    save_plant(plant, target)
    print(f"wrote {target.name}: {len(plant.leaves)} leaves of {LEAF_FILE}")


if __name__ == "__main__":
    main(sys.argv[1:])
