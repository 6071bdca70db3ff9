"""``leafstudio digitize``: many scans to leaf model files and one CSV of measurements.

A scan that fails (not an image, truncated, empty, no leaf) gets a one-line message naming it
on stderr; the rest of the batch is still processed, and the exit code is 2 at the end.
"""

from __future__ import annotations

import csv
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.io import load_leaf, save_leaf
from leafstudio.model import CorrectionsMismatchError, LeafModel

__all__ = [
    "CSV_COLUMNS",
    "check_options",
    "csv_row",
    "run_digitize",
    "write_model",
]

CSV_COLUMNS = (
    "file",
    "leaf",
    "area_cm2",
    "filled_area_cm2",
    "blade_length_cm",
    "blade_width_cm",
    "petiole_length_cm",
    "perimeter_cm",
    "area_px",
    "filled_area_px",
    "blade_length_px",
    "blade_width_px",
    "petiole_length_px",
    "perimeter_px",
    "px_per_cm",
    "scale_source",
    "warnings",
)


def csv_row(file: str, leaf: int, model: LeafModel) -> dict[str, str]:
    """One CSV row of a leaf's measurements; cm columns are empty when the scale is unknown.

    The ``_px`` columns give the same measurements in the scan's pixels (areas in px²)
    whether or not the scale is known, so a batch of unscaled scans is still a table of
    figures.

    ``warnings`` holds the leaf's warnings (:attr:`LeafModel.warnings`), ``"; "`` between
    them, empty when the digitiser is sure of it.
    """
    m = model.measurements
    known = m.unit == "cm"

    def cm(value: float) -> str:
        return f"{value:.4f}" if known else ""

    k = model.scale.px_per_cm if known and model.scale.px_per_cm is not None else 1.0

    def px(value: float, power: int = 1) -> str:
        return f"{value * k**power:.2f}"

    petiole = m.petiole_length if model.petiole.present else 0.0

    return {
        "file": file,
        "leaf": str(leaf),
        "area_cm2": cm(m.tissue_area),
        "filled_area_cm2": cm(m.filled_area),
        "blade_length_cm": cm(m.blade_length),
        "blade_width_cm": cm(m.blade_width),
        "petiole_length_cm": cm(m.petiole_length) if model.petiole.present else cm(0.0),
        "perimeter_cm": cm(m.perimeter),
        "area_px": px(m.tissue_area, 2),
        "filled_area_px": px(m.filled_area, 2),
        "blade_length_px": px(m.blade_length),
        "blade_width_px": px(m.blade_width),
        "petiole_length_px": px(petiole),
        "perimeter_px": px(m.perimeter),
        "px_per_cm": "" if model.scale.px_per_cm is None else f"{model.scale.px_per_cm:.4f}",
        "scale_source": model.scale.source,
        "warnings": "; ".join(w.message for w in model.warnings),
    }


def write_model(model: LeafModel, stem: Path) -> Path:
    """Save ``STEM.json`` (and its texture beside it) in the leaf model format; return its path."""
    path = stem.with_name(stem.name + ".json")
    save_leaf(model, path)
    return path


def _built(
    scan: str,
    all_leaves: bool,
    dpi: float | None,
    px_per_cm: float | None,
    tolerance_mm: float | None,
    full_resolution: bool,
    reference_square_cm: float | None = None,
    corrected: LeafModel | None = None,
) -> list[LeafModel]:
    """The models of one scan: every leaf's, or the largest leaf's (`corrected`'s leaf)."""
    if corrected is not None:
        assert corrected.corrections is not None
        return [
            build_leaf(
                scan,
                dpi=dpi,
                px_per_cm=px_per_cm,
                tolerance_mm=tolerance_mm,
                full_resolution=full_resolution,
                reference_square_cm=reference_square_cm,
                pick=_inside(corrected),
                corrections=corrected.corrections,
            )
        ]
    if all_leaves:
        return build_leaves(
            scan,
            dpi=dpi,
            px_per_cm=px_per_cm,
            tolerance_mm=tolerance_mm,
            full_resolution=full_resolution,
            reference_square_cm=reference_square_cm,
        )
    return [
        build_leaf(
            scan,
            dpi=dpi,
            px_per_cm=px_per_cm,
            tolerance_mm=tolerance_mm,
            full_resolution=full_resolution,
            reference_square_cm=reference_square_cm,
        )
    ]


def _inside(model: LeafModel) -> tuple[float, float]:
    """A point of `model`'s blade in scan pixels (the middle of its midrib), to pick it by."""
    middle = model.landmarks.midrib_px.mean(axis=0)
    return (float(middle[0]), float(middle[1]))


def load_corrections(path: str) -> LeafModel:
    """The model file at `path`, which must hold corrections (ValueError naming it otherwise)."""
    model = load_leaf(path)
    if model.corrections is None or model.corrections.empty:
        raise ValueError(f"{path}: holds no corrections (correct the leaf in the app first)")
    return model


def _failure(error: Exception, scan: str, corrections_path: str | None) -> str:
    """One line saying why `scan` failed, naming it (and the corrections file, if theirs)."""
    message = str(error)
    if isinstance(error, CorrectionsMismatchError):
        message = f"{corrections_path}: {message}"
    if Path(scan).name not in message:
        message = f"{scan}: {message}"
    return message.splitlines()[0]


def _corrected_model(corrections_path: str | None, all_leaves: bool) -> LeafModel | None:
    """The model whose corrections ``--corrections`` names, or None (ValueError if unusable)."""
    if corrections_path is None:
        return None
    if all_leaves:
        raise ValueError("--corrections: corrects one leaf; it can't go with --all")
    return load_corrections(corrections_path)


def check_options(
    dpi: float | None,
    px_per_cm: float | None,
    tolerance_mm: float | None,
    reference_square_cm: float | None = None,
) -> None:
    """Check the numeric options of a batch once, before any scan is read.

    Parameters
    ----------
    dpi, px_per_cm : float or None
        The scale the user gave: finite and > 0 (None: found from the scan).
    tolerance_mm : float or None
        Outline simplification tolerance: finite and >= 0 (None: the default).
    reference_square_cm : float or None
        The side of the reference square beside the leaves: finite and > 0 (None: none is
        looked for).

    Raises
    ------
    ValueError
        A one-line message naming the option (``--dpi``, ``--px-per-cm``, ``--tolerance-mm``,
        ``--reference-square-cm``).
    """
    for option, value in (
        ("--dpi", dpi),
        ("--px-per-cm", px_per_cm),
        ("--reference-square-cm", reference_square_cm),
    ):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{option}: must be a finite number > 0, got {value!r}")
    if tolerance_mm is not None and not (math.isfinite(tolerance_mm) and tolerance_mm >= 0.0):
        raise ValueError(f"--tolerance-mm: must be a finite number >= 0, got {tolerance_mm!r}")


def run_digitize(
    scans: Sequence[str],
    *,
    out_dir: str = ".",
    dpi: float | None = None,
    px_per_cm: float | None = None,
    all_leaves: bool = False,
    csv_path: str | None = None,
    tolerance_mm: float | None = None,
    full_resolution: bool = False,
    stderr: TextIO | None = None,
    reference_square_cm: float | None = None,
    corrections_path: str | None = None,
) -> int:
    """Digitize `scans`; return 0, or 2 when any of them failed.

    A bad option (:func:`check_options`) is reported once, as one line on `stderr`, before
    any scan is read or any folder made; the return code is then 2. ``reference_square_cm``
    is the side of a reference square beside the leaves, which then gives the scale
    (:func:`~leafstudio.digitize.build.build_leaf`). ``corrections_path`` names a model file
    whose hand corrections are applied to the same leaf of each scan (which must be the scan,
    or one of its size, the corrections were made on).
    """
    err = sys.stderr if stderr is None else stderr
    try:
        check_options(dpi, px_per_cm, tolerance_mm, reference_square_cm)
        corrected = _corrected_model(corrections_path, all_leaves)
    except (ValueError, OSError) as error:
        print(f"leafstudio digitize: {error}", file=err)
        return 2
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, str]] = []
    failed = 0
    show_progress = len(scans) > 1
    for i, scan in enumerate(scans, start=1):
        if show_progress:
            print(f"\r[{i}/{len(scans)}] {Path(scan).name[:60]:60s}", end="", file=err, flush=True)
        try:
            models = _built(
                scan,
                all_leaves,
                dpi,
                px_per_cm,
                tolerance_mm,
                full_resolution,
                reference_square_cm,
                corrected,
            )
            stem = Path(scan).stem
            for n, model in enumerate(models, start=1):
                name = stem if len(models) == 1 else f"{stem}-leaf{n}"
                write_model(model, out / name)
                rows.append(csv_row(str(scan), n, model))
                for warning in model.warnings:
                    if show_progress:
                        print(file=err)
                    print(
                        f"leafstudio digitize: {scan}: leaf {n}: warning: {warning.message}",
                        file=err,
                    )
        except (ValueError, OSError, MemoryError) as error:
            failed += 1
            if show_progress:
                print(file=err)
            print(f"leafstudio digitize: {_failure(error, scan, corrections_path)}", file=err)
    if show_progress:
        print(file=err)
    if csv_path is not None:
        _write_csv(rows, csv_path)
    return 2 if failed else 0


def _write_csv(rows: list[dict[str, str]], csv_path: str) -> None:
    if csv_path == "-":
        _csv_to(sys.stdout, rows)
        return
    with open(csv_path, "w", newline="", encoding="utf-8") as handle:
        _csv_to(handle, rows)


def _csv_to(handle: TextIO, rows: list[dict[str, str]]) -> None:
    writer = csv.DictWriter(handle, fieldnames=CSV_COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
