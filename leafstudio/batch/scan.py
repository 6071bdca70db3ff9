"""One scan of a batch: its leaves built, their models written, their CSV rows made.

:func:`digitize_scan` is what a local batch worker runs (in the batch's own process for
``--jobs 1``, in a worker process otherwise): it takes a picklable :class:`ScanJob` and
returns a picklable :class:`ScanResult`; a scan that fails (not an image, truncated, empty,
no leaf) gives a result holding one line naming it, never an exception.
:func:`digitize_scan_bytes` is the same for a worker that may be on another machine (a Dask
cluster, :mod:`leafstudio.batch.cluster`): it gets the scan's bytes and gives back its model
files' bytes, which the batch's own process writes.

The digitizer is imported on first use, not with this module: the batch's own process,
which only writes what its workers built, never loads it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from leafstudio.model import LeafModel

__all__ = [
    "CSV_COLUMNS",
    "BatchInterruptedError",
    "ScanJob",
    "ScanResult",
    "Settings",
    "check_options",
    "csv_row",
    "digitize_scan",
    "digitize_scan_alone",
    "digitize_scan_bytes",
    "file_sha256",
    "init_worker",
    "load_corrections",
    "peak_rss_mib",
    "read_scan_bytes",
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
#: Largest scan file sent to a cluster worker (bigger ones fail, named, without being sent).
MAX_SENT_SCAN_BYTES = 1 << 30


class BatchInterruptedError(OSError):
    """The workers were lost mid-batch: what is done is recorded, the rest needs --resume."""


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
    #: ``(name, bytes)`` of each model file when the worker wrote none (a cluster worker):
    #: the batch's own process writes them in the models folder, before the rows.
    files: list[tuple[str, bytes]] = field(default_factory=list)
    #: The peak resident memory of the process that built the scan, so far (MiB; 0: unknown).
    peak_rss_mib: float = 0.0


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
    from leafstudio.io import save_leaf

    path = stem.with_name(stem.name + ".json")
    save_leaf(model, path)
    return path


def load_corrections(path: str) -> LeafModel:
    """The model file at `path`, which must hold corrections (ValueError naming it otherwise)."""
    from leafstudio.io import load_leaf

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
    from leafstudio.io._regular_file import NotRegularError, open_regular

    digest = hashlib.sha256()
    try:
        with open_regular(Path(path)) as handle:
            while chunk := handle.read(_HASH_CHUNK_BYTES):
                digest.update(chunk)
    except NotRegularError as error:
        raise ValueError(f"{path}: not a regular file") from error
    return digest.hexdigest()


def read_scan_bytes(path: str) -> bytes:
    """The bytes of the scan at `path`, to send to a worker.

    Raises OSError, or ValueError when it is not a regular file or holds more than
    :data:`MAX_SENT_SCAN_BYTES`.
    """
    from leafstudio.io._regular_file import NotRegularError, read_bounded

    try:
        data = read_bounded(Path(path), MAX_SENT_SCAN_BYTES)
    except NotRegularError as error:
        raise ValueError(f"{path}: not a regular file") from error
    if data is None:
        raise ValueError(f"{path}: larger than {MAX_SENT_SCAN_BYTES} bytes, not sent to a worker")
    return data


def peak_rss_mib() -> float:
    """The peak resident memory of this process so far, MiB (0.0 where it can't be known)."""
    try:
        import resource
    except ImportError:  # Windows
        return 0.0
    peak = float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes there, KiB here


def init_worker() -> None:
    """Set up a batch worker process: each build on one thread, OpenCV's included.

    The workers share the cores, one each (:func:`~leafstudio.digitize.threads.use_one_thread`).
    """
    from leafstudio.digitize.threads import use_one_thread

    use_one_thread()


def digitize_scan_alone(job: ScanJob) -> ScanResult:
    """:func:`digitize_scan` in this process, on one thread as a worker's is.

    For a batch of one job (or one scan), built in the batch's own process: it gets the
    core a worker would get (:func:`~leafstudio.digitize.threads.one_thread`, the budget
    being restored after), so that ``--jobs 1`` and ``--jobs N`` build alike.
    """
    from leafstudio.digitize.threads import one_thread

    with one_thread():
        return digitize_scan(job)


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
    from leafstudio.digitize.build import build_leaf, build_leaves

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
    from leafstudio.model import CorrectionsMismatchError

    message = str(error)
    if isinstance(error, CorrectionsMismatchError):
        message = f"{corrections_path}: {message}"
    if Path(scan).name not in message:
        message = f"{scan}: {message}"
    return message.splitlines()[0] if message else scan


def _model_stem(job: ScanJob, n: int, count: int) -> str:
    """The file name, less ``.json``, of leaf `n` of `count` of `job`'s scan."""
    return job.stem if count == 1 else f"{job.stem}-leaf{n}"


def _add_row(result: ScanResult, job: ScanJob, n: int, model: LeafModel, name: str) -> None:
    result.models.append(name)
    result.rows.append(csv_row(job.scan, n, model, name))
    result.warnings.extend(f"leaf {n}: warning: {w.message}" for w in model.warnings)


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
            path = write_model(model, out / _model_stem(job, n, len(models)))
            _add_row(result, job, n, model, path.name)
    except (ValueError, OSError, MemoryError) as error:
        corrections = job.settings.corrections_path
        result = ScanResult(job.scan, error=_failure(error, job.scan, corrections))
    result.peak_rss_mib = peak_rss_mib()
    return result


def digitize_scan_bytes(job: ScanJob, data: bytes, source_path: str) -> ScanResult:
    """Build a scan from its bytes `data`; return its rows and its model files' bytes.

    For a worker that may not see the batch's files: the scan is written to a temporary
    folder under its own file name and built there, and each model is encoded as
    :func:`digitize_scan` would have saved it in ``job.out_dir``, with `source_path` (the
    scan's absolute path where the batch runs) as its scan: the bytes in ``files`` are those
    :func:`digitize_scan` writes. Nothing is written outside the temporary folder, which is
    removed. A scan that fails gives a result whose ``error`` names ``job.scan``.
    """
    from leafstudio.digitize.threads import one_thread
    from leafstudio.io.leaf_json import leaf_bytes

    result = ScanResult(job.scan, sha256=hashlib.sha256(data).hexdigest())
    with one_thread(), tempfile.TemporaryDirectory(prefix="leafstudio-scan-") as folder:
        local = os.path.join(folder, Path(job.scan).name or "scan")
        try:
            with open(local, "wb") as handle:
                handle.write(data)
            models = _built(local, job.settings)
            for n, built in enumerate(models, start=1):
                source = dataclasses.replace(built.source, path=source_path)
                model = dataclasses.replace(built, source=source)
                name = _model_stem(job, n, len(models)) + ".json"
                result.files.append((name, leaf_bytes(model, Path(job.out_dir) / name)))
                _add_row(result, job, n, model, name)
        except (ValueError, OSError, MemoryError) as error:
            corrections = job.settings.corrections_path
            message = _failure(error, job.scan, corrections).replace(local, job.scan)
            result = ScanResult(job.scan, error=message)
    result.peak_rss_mib = peak_rss_mib()
    return result
