"""Field photographs of leaves on a board: the board is the bed, the leaf search stays on it."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import cv2
import numpy as np
import pytest

from leafstudio.digitize.read import read_scan
from leafstudio.digitize.segment import LeafRegion, segment_leaves

SOIL = (95, 62, 40)
BOARD = (228, 224, 210)
DULL_LEAF = (140, 146, 125)  # 4 Lab units of chroma and 28 of lightness off the board
PEN = (50, 70, 190)

#: The board's corners (x, y) in each photograph, read by eye off crops of its corners
#: (the corners are rounded: these points lie just outside the board).
BOARDS = {
    "ALPHIN": [(700, 150), (3290, 195), (3355, 2860), (650, 2810)],
    "FERN-SP5": [(620, 120), (3340, 150), (3390, 2920), (600, 2880)],
}
COCO = "roboflowleafarea___annotations.coco.json"


def board_scene(seed: int = 1) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """Brown soil, a tilted white board, two dull leaves and a pen frame on it."""
    shape = (300, 400)
    board = np.zeros(shape, np.uint8)
    cv2.fillPoly(board, [np.array([[60, 25], [350, 35], [345, 280], [50, 270]], np.int32)], 1)
    rr, cc = np.mgrid[: shape[0], : shape[1]]
    leaves = [
        ((rr - 150) / 70) ** 2 + ((cc - 170) / 40) ** 2 < 1,
        ((rr - 140) / 50) ** 2 + ((cc - 270) / 30) ** 2 < 1,
    ]
    frame = np.zeros(shape, np.uint8)
    cv2.rectangle(frame, (80, 50), (320, 255), 1, 2)
    image = np.empty((*shape, 3), np.float64)
    image[:] = SOIL
    image[board > 0] = BOARD
    image[leaves[0] | leaves[1]] = DULL_LEAF
    image[frame > 0] = PEN
    image += np.random.default_rng(seed).normal(0, 3.0, image.shape)
    return np.clip(image, 0, 255).astype(np.uint8), leaves, board > 0


def test_dull_leaves_on_a_board_are_found_and_nothing_off_it() -> None:
    image, leaves, board = board_scene()
    regions = segment_leaves(image)
    assert len(regions) == 2  # not the board's edge, the soil or the frame
    for region in regions:
        assert np.count_nonzero(region.mask & ~board) == 0
    for leaf in leaves:
        best = max(
            np.count_nonzero(r.mask & leaf) / np.count_nonzero(r.mask | leaf) for r in regions
        )
        assert best > 0.95


def box_iou(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """IoU of two ``(r0, c0, r1, c1)`` boxes."""
    rows = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    cols = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = rows * cols
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union


def coco_boxes(scans_dir: Path, name: str, shape: tuple[int, int]) -> list[tuple[float, ...]]:
    """The annotated leaves' boxes as ``(r0, c0, r1, c1)`` in the photograph's pixels.

    The COCO image of the photograph is the one whose file name starts with its name; its
    boxes are scaled by the photograph's size over the COCO image's.
    """
    coco = json.loads((scans_dir / COCO).read_text())
    (image,) = [i for i in coco["images"] if i["file_name"].startswith(f"4-GI-P5-C-{name}_")]
    sy, sx = shape[0] / image["height"], shape[1] / image["width"]
    return [
        (y * sy, x * sx, (y + h) * sy, (x + w) * sx)
        for x, y, w, h in (a["bbox"] for a in coco["annotations"] if a["image_id"] == image["id"])
    ]


@cache
def photo_regions(scans_dir: Path, name: str) -> tuple[tuple[int, int], list[LeafRegion]]:
    rgb = read_scan(scans_dir / f"roboflowleafarea__4-GI-P5-C-{name}.jpg").rgb
    return (rgb.shape[0], rgb.shape[1]), segment_leaves(rgb)


def matched(boxes: list[tuple[float, ...]], found: list[tuple[float, ...]]) -> int:
    """How many of ``boxes`` have a box in ``found`` of IoU >= 0.8, each used once."""
    free = list(found)
    count = 0
    for box in boxes:
        scores = [box_iou(box, f) for f in free]
        if scores and max(scores) >= 0.8:
            free.pop(int(np.argmax(scores)))
            count += 1
    return count


@pytest.mark.slow
def test_every_annotated_leaf_of_both_photographs_is_found(scans_dir: Path) -> None:
    total, hits = 0, 0
    for name in BOARDS:
        shape, regions = photo_regions(scans_dir, name)
        boxes = coco_boxes(scans_dir, name, shape)
        total += len(boxes)
        hits += matched(boxes, [tuple(map(float, r.bbox)) for r in regions])
    assert total == 18
    assert hits == total, f"{hits} of {total} annotated leaves matched at box IoU >= 0.8"


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BOARDS))
def test_nothing_off_the_board_is_reported(scans_dir: Path, name: str) -> None:
    shape, regions = photo_regions(scans_dir, name)
    board = np.zeros(shape, np.uint8)
    cv2.fillPoly(board, [np.array(BOARDS[name], np.int32)], 1)
    assert regions
    for region in regions:
        outside = np.count_nonzero(region.crop_mask & (board[region.slices] == 0))
        assert outside == 0, f"{region}: {outside} px off the board"
    # Only leaves: one region per annotated leaf, the frame and the label left out.
    assert len(regions) == len(coco_boxes(scans_dir, name, shape))


@pytest.mark.slow
@pytest.mark.parametrize("name", list(BOARDS))
def test_build_leaves_models_every_annotated_leaf(scans_dir: Path, name: str) -> None:
    from leafstudio.digitize.build import build_leaves

    path = scans_dir / f"roboflowleafarea__4-GI-P5-C-{name}.jpg"
    models = build_leaves(path)
    shape = models[0].source.size_px
    boxes = coco_boxes(scans_dir, name, shape)
    found = []
    for model in models:
        rows, cols = model.landmarks.contour_px[:, 0], model.landmarks.contour_px[:, 1]
        found.append((rows.min(), cols.min(), rows.max() + 1, cols.max() + 1))
    assert matched(boxes, found) == len(boxes)
    assert len(models) == len(boxes)
