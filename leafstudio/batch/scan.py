"""One scan of a batch: its leaves built, their models written, their CSV rows made.

:func:`digitize_scan` is what a batch worker runs (in the batch's own process for
``--jobs 1``, in a worker process otherwise): it takes a picklable :class:`ScanJob` and
returns a picklable :class:`ScanResult`; a scan that fails (not an image, truncated, empty,
no leaf) gives a result holding one line naming it, never an exception.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

from leafstudio.digitize.build import build_leaf, build_leaves
from leafstudio.io import load_leaf, save_leaf
from leafstudio.io._regular_file import NotRegularError, open_regular
from leafstudio.model import CorrectionsMismatchError, LeafModel

__all__ = [
    "CSV_COLUMNS",
    "ScanJob",
    "ScanResult",
    "Settings",
    "check_options",
    "csv_row",
    "digitize_scan",
    "file_sha256",
    "init_worker",
    "load_corrections",
    "write_model",
]

CSV_COLUMNS = (
    "file",
    "leaf",
    "model",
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

#: Bytes read at a time when hashing a scan.
_HASH_CHUNK_BYTES = 1 << 20


@dataclass(frozen=True)
class Settings:
    """The options of a batch that change its results (all of them go into the resume key)."""

    dpi: float | None = None
    px_per_cm: float | None = None
    reference_square_cm: float | None = None
    all_leaves: bool = False
    tolerance_mm: float | None = None
    full_resolution: bool = False
    corrections_path: str | None = None
    #: sha256 (hex) of the corrections file's bytes, None without corrections.
    corrections_sha256: str | None = None


@dataclass(frozen=True)
class ScanJob:
    """What a worker needs for one scan: the file, its models' base name, the folder."""

    scan: str
    stem: str
    out_dir: str
    settings: Settings


@dataclass
class ScanResult:
    """What became of one scan: its rows and models, or the one line saying why it failed."""

    scan: str
    sha256: str = ""
    models: list[str] = field(default_factory=list)
    rows: list[dict[str, str]] = field(default_factory=list)
    #: ``"leaf N: MESSAGE"`` for each warning of each leaf.
    warnings: list[str] = field(default_factory=list)
    error: str | None = None


def csv_row(file: str, leaf: int, model: LeafModel, model_file: str = "") -> dict[str, str]:
    """One CSV row of a leaf's measurements; cm columns are empty when the scale is unknown.

    ``model`` is `model_file`, the name of the leaf's model file in the models folder.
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
        "model": model_file,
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


def load_corrections(path: str) -> LeafModel:
    """The model file at `path`, which must hold corrections (ValueError naming it otherwise)."""
    model = load_leaf(path)
    if model.corrections is None or model.corrections.empty:
        raise ValueError(f"{path}: holds no corrections (correct the leaf in the app first)")
    return model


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


def file_sha256(path: str) -> str:
    """The sha256 (hex) of the regular file at `path` (OSError, or ValueError for a FIFO...)."""
    digest = hashlib.sha256()
    try:
        with open_regular(Path(path)) as handle:
            while chunk := handle.read(_HASH_CHUNK_BYTES):
                digest.update(chunk)
    except NotRegularError as error:
        raise ValueError(f"{path}: not a regular file") from error
    return digest.hexdigest()


def init_worker() -> None:
    """Set up a batch worker process: OpenCV on one thread (the workers share the cores)."""
    import cv2

    cv2.setNumThreads(1)


#: The corrections model of each path, loaded once per process.
_corrections_cache: dict[str, LeafModel] = {}


def _corrected(settings: Settings) -> LeafModel | None:
    path = settings.corrections_path
    if path is None:
        return None
    if path not in _corrections_cache:
        _corrections_cache[path] = load_corrections(path)
    return _corrections_cache[path]


def _inside(model: LeafModel) -> tuple[float, float]:
    """A point of `model`'s blade in scan pixels (the middle of its midrib), to pick it by."""
    middle = model.landmarks.midrib_px.mean(axis=0)
    return (float(middle[0]), float(middle[1]))


def _built(scan: str, settings: Settings) -> list[LeafModel]:
    """The models of one scan: every leaf's, or the largest leaf's (the corrected leaf)."""
    s = settings
    corrected = _corrected(s)
    if s.all_leaves and corrected is None:
        return build_leaves(
            scan,
            dpi=s.dpi,
            px_per_cm=s.px_per_cm,
            tolerance_mm=s.tolerance_mm,
            full_resolution=s.full_resolution,
            reference_square_cm=s.reference_square_cm,
        )
    return [
        build_leaf(
            scan,
            dpi=s.dpi,
            px_per_cm=s.px_per_cm,
            tolerance_mm=s.tolerance_mm,
            full_resolution=s.full_resolution,
            reference_square_cm=s.reference_square_cm,
            pick=None if corrected is None else _inside(corrected),
            corrections=None if corrected is None else corrected.corrections,
        )
    ]


def _failure(error: Exception, scan: str, corrections_path: str | None) -> str:
    """One line saying why `scan` failed, naming it (and the corrections file, if theirs)."""
    message = str(error)
    if isinstance(error, CorrectionsMismatchError):
        message = f"{corrections_path}: {message}"
    if Path(scan).name not in message:
        message = f"{scan}: {message}"
    return message.splitlines()[0] if message else scan


def digitize_scan(job: ScanJob) -> ScanResult:
    """Build `job`'s scan, write its models into ``job.out_dir``, return its rows.

    The models are ``STEM.json``, or ``STEM-leafN.json`` for each leaf when ``--all`` finds
    more than one; each is written atomically (:func:`~leafstudio.io.save_leaf`). A scan
    that fails gives a result whose ``error`` is one line naming it (and no rows); its
    models written before the failure, if any, stay.
    """
    result = ScanResult(job.scan)
    try:
        models = _built(job.scan, job.settings)
        result.sha256 = file_sha256(job.scan)
        out = Path(job.out_dir)
        for n, model in enumerate(models, start=1):
            name = job.stem if len(models) == 1 else f"{job.stem}-leaf{n}"
            path = write_model(model, out / name)
            result.models.append(path.name)
            result.rows.append(csv_row(job.scan, n, model, path.name))
            result.warnings.extend(f"leaf {n}: warning: {w.message}" for w in model.warnings)
    except (ValueError, OSError, MemoryError) as error:
        corrections = job.settings.corrections_path
        return ScanResult(job.scan, error=_failure(error, job.scan, corrections))
    return result
