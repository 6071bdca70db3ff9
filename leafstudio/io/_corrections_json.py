"""The ``corrections`` object of a leaf model file (format version 3; docs/leaf-model.md).

::

    "corrections": {
      "scan_size_px": [rows, cols],
      "landmarks_px": {"tip": [row, col], "junction": [row, col], "base": [row, col]},
      "strokes": [{"kind": "leaf" | "not_leaf", "polygon_px": [[row, col], ...]}, ...],
      "exclusions_px": [[[row, col], ...], ...],
      "outline_px": [[row, col], ...] | null
    }

Every key but ``scan_size_px`` may be left out; all points are scan pixels.
"""

from __future__ import annotations

from typing import Any

from leafstudio.io._reader import Reader, section
from leafstudio.model.corrections import (
    LANDMARK_NAMES,
    MAX_CORRECTION_ITEMS,
    MAX_POLYGON_POINTS,
    STROKE_KINDS,
    Corrections,
    Stroke,
)

__all__ = ["corrections_from_json", "corrections_to_json"]


def corrections_to_json(corrections: Corrections) -> dict[str, Any]:
    """The plain-data form of `corrections`, as the file holds it."""
    return {
        "scan_size_px": list(corrections.scan_size_px),
        "landmarks_px": {k: list(v) for k, v in corrections.landmarks_px.items()},
        "strokes": [
            {"kind": s.kind, "polygon_px": s.polygon_px.tolist()} for s in corrections.strokes
        ],
        "exclusions_px": [p.tolist() for p in corrections.exclusions_px],
        "outline_px": None if corrections.outline_px is None else corrections.outline_px.tolist(),
    }


def _polygon(reader: Reader, value: Any, where: str) -> Any:
    if isinstance(value, list) and len(value) > MAX_POLYGON_POINTS:
        raise reader.error(where, f"holds at most {MAX_POLYGON_POINTS} points, got {len(value)}")
    return reader.array(value, where, 2, min_rows=3)


def _items(reader: Reader, value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise reader.error(where, "must be a list")
    if len(value) > MAX_CORRECTION_ITEMS:
        raise reader.error(where, f"holds at most {MAX_CORRECTION_ITEMS} items, got {len(value)}")
    return value


def corrections_from_json(reader: Reader, value: Any) -> Corrections:
    """The :class:`Corrections` of a file's ``corrections`` object, every field checked."""
    where = "corrections"
    top = reader.obj(
        value, where, ("scan_size_px",), ("landmarks_px", "strokes", "exclusions_px", "outline_px")
    )
    size = top["scan_size_px"]
    if not isinstance(size, list) or len(size) != 2:
        raise reader.error(f"{where}.scan_size_px", "must be a list [rows, cols]")
    rows = reader.integer(size[0], f"{where}.scan_size_px[0]", minimum=1)
    cols = reader.integer(size[1], f"{where}.scan_size_px[1]", minimum=1)
    marks = reader.obj(top.get("landmarks_px", {}), f"{where}.landmarks_px", (), LANDMARK_NAMES)
    landmarks = {k: reader.point(v, f"{where}.landmarks_px.{k}") for k, v in marks.items()}
    strokes = []
    for i, item in enumerate(_items(reader, top.get("strokes", []), f"{where}.strokes")):
        at = f"{where}.strokes[{i}]"
        stroke = reader.obj(item, at, ("kind", "polygon_px"))
        kind = reader.text(stroke["kind"], f"{at}.kind")
        if kind not in STROKE_KINDS:
            raise reader.error(f"{at}.kind", f"must be one of {list(STROKE_KINDS)}, got {kind!r}")
        polygon = _polygon(reader, stroke["polygon_px"], f"{at}.polygon_px")
        with section(reader, at):
            strokes.append(Stroke(kind, polygon))  # type: ignore[arg-type]
    exclusions = tuple(
        _polygon(reader, item, f"{where}.exclusions_px[{i}]")
        for i, item in enumerate(
            _items(reader, top.get("exclusions_px", []), f"{where}.exclusions_px")
        )
    )
    outline = top.get("outline_px")
    outline_px = None if outline is None else _polygon(reader, outline, f"{where}.outline_px")
    with section(reader, where):
        return Corrections(
            (rows, cols),
            landmarks_px=landmarks,
            strokes=tuple(strokes),
            exclusions_px=exclusions,
            outline_px=outline_px,
        )
