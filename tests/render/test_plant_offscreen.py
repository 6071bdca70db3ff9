"""Headless plant stills and clips (issue 17): leaves where the camera looks, motion, loops.

* a still of the sample plant shows green leaves in the middle of the frame, over a ground
  that is neither the background nor the leaves, and nothing green at the frame's edges;
* two times give two images, the same inputs the same bytes; a leaf model shared by
  references that name one object is one group;
* a looped clip's frame 0 is the still at t = T (every leaf periodic in T), and the GIF
  written has T x fps frames that move;
* bad inputs raise ValueError before any context is made, naming the argument.

All through the session's ``gl_ctx`` (tests/render/conftest.py), current only inside the
test.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import moderngl
import numpy as np
import numpy.typing as npt
import pytest
from PIL import Image

from leafstudio.io import load_plant, load_plant_leaves
from leafstudio.model import LeafModel
from leafstudio.motion import CoherentWind, loop_frame_times
from leafstudio.paths import samples_dir
from leafstudio.plant import Plant
from leafstudio.render.plant_offscreen import (
    PlantOffscreen,
    plant_leaves,
    render_plant_clip,
    render_plant_still,
)

SAMPLE_PLANT = samples_dir() / "cornus_sample_plant.json"
SIZE = (160, 90)


@pytest.fixture(scope="module")
def plant() -> Plant:
    return load_plant(SAMPLE_PLANT)


@pytest.fixture(scope="module")
def models(plant: Plant) -> dict[str, LeafModel]:
    return load_plant_leaves(plant, SAMPLE_PLANT)


def _greenish(image: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """Pixels a leaf colours: clearly greener than red and blue."""
    rgb = image[..., :3].astype(np.int32)
    return (rgb[..., 1] > rgb[..., 0] + 12) & (rgb[..., 1] > rgb[..., 2] + 12)


def test_a_still_shows_the_leaves_in_the_middle(
    gl_ctx: moderngl.Context, plant: Plant, models: dict[str, LeafModel]
) -> None:
    image = render_plant_still(plant, models, 1.0, SIZE, ctx=gl_ctx)
    assert image.shape == (SIZE[1], SIZE[0], 4) and image.dtype == np.uint8
    green = _greenish(image)
    w = SIZE[0]
    middle = green[:, w // 3 : 2 * w // 3]
    assert middle.sum() > 150  # 24 leaves, about a fifth of the middle third
    assert green[:, : w // 8].sum() == 0 and green[:, -w // 8 :].sum() == 0
    # The ground and sky are not the leaves' colour, and the picture is not one flat colour.
    assert green.mean() < 0.3 and image[..., :3].std() > 10.0


def test_two_times_differ_and_the_same_inputs_give_the_same_bytes(
    gl_ctx: moderngl.Context, plant: Plant, models: dict[str, LeafModel]
) -> None:
    first = render_plant_still(plant, models, 1.0, SIZE, ctx=gl_ctx)
    again = render_plant_still(plant, models, 1.0, SIZE, ctx=gl_ctx)
    later = render_plant_still(plant, models, 2.5, SIZE, ctx=gl_ctx)
    assert first.tobytes() == again.tobytes()
    moved = np.any(first != later, axis=2)
    assert moved.sum() > 100  # the wind moves the leaves (and their shadow)
    assert not moved[:, : SIZE[0] // 8].any()  # nothing moves where there is no leaf


def test_references_to_one_model_make_one_group(plant: Plant, models: dict[str, LeafModel]) -> None:
    reference = next(iter(models))
    leaves = tuple(
        dataclasses.replace(leaf, model="./" + reference if i % 2 else reference)
        for i, leaf in enumerate(plant.leaves)
    )
    twin = dataclasses.replace(plant, leaves=leaves)
    shared = {reference: models[reference], "./" + reference: models[reference]}
    groups, indices = plant_leaves(twin, shared)
    assert len(groups) == 1 and indices[0].tolist() == list(range(len(plant.leaves)))
    copied = {
        reference: models[reference],
        "./" + reference: dataclasses.replace(models[reference]),
    }
    groups, indices = plant_leaves(twin, copied)
    assert [len(g) for g in groups] == [12, 12]
    assert indices[0].tolist() == list(range(0, 24, 2))
    np.testing.assert_array_equal(groups[1].frames, plant.frames()[1::2])


def test_a_looped_clip_starts_on_the_still_at_its_length(
    gl_ctx: moderngl.Context, plant: Plant, models: dict[str, LeafModel], tmp_path: Path
) -> None:
    loop_s, fps = 1.0, 6.0
    # No lead: some leaves would be refused without a loop (the wind has not reached them).
    calm = dataclasses.replace(plant, coherent=CoherentWind(lead_s=0.0))
    with PlantOffscreen(gl_ctx, calm, models, SIZE) as off:
        frames = [off.render_at(float(t), loop_s) for t in loop_frame_times(loop_s, fps)]
    end = render_plant_still(calm, models, loop_s, SIZE, ctx=gl_ctx, loop_s=loop_s)
    assert end.tobytes() == frames[0].tobytes()
    assert any(np.any(f != frames[0]) for f in frames[1:])  # and in between it moves
    path = tmp_path / "loop.gif"
    done: list[tuple[int, int]] = []
    n = render_plant_clip(
        calm,
        models,
        seconds=5.0,
        fps=fps,
        size=SIZE,
        path=path,
        loop_s=loop_s,
        progress=lambda i, total: done.append((i, total)),
        ctx=gl_ctx,
    )
    assert n == 6 and done[-1] == (6, 6) and len(done) == 6
    with Image.open(path) as gif:
        assert gif.n_frames == 6 and gif.size == SIZE
        decoded = []
        for i in range(gif.n_frames):
            gif.seek(i)
            decoded.append(np.asarray(gif.convert("RGB")))
    assert any(np.any(d != decoded[0]) for d in decoded[1:])
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left beside it


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"t_s": -1.0}, "t_s"),
        ({"t_s": 1.0, "size": (0, 90)}, "size"),
        ({"t_s": 1.0, "loop_s": 0.01}, "loop_s"),
    ],
)
def test_a_bad_still_names_the_argument(
    plant: Plant, models: dict[str, LeafModel], kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(ValueError, match=message):
        render_plant_still(plant, models, **kwargs)  # type: ignore[arg-type]


def test_a_bad_clip_writes_nothing(
    plant: Plant, models: dict[str, LeafModel], tmp_path: Path
) -> None:
    out = tmp_path / "x.gif"
    with pytest.raises(ValueError, match="whole number"):
        render_plant_clip(plant, models, seconds=1, fps=30, size=SIZE, path=out, loop_s=1.01)
    with pytest.raises(ValueError, match="clips are"):
        render_plant_clip(plant, models, seconds=1, fps=30, size=SIZE, path=tmp_path / "x.png")
    with pytest.raises(ValueError, match="no leaf model"):
        render_plant_clip(plant, {}, seconds=1, fps=30, size=SIZE, path=out)
    assert not any(tmp_path.iterdir())
