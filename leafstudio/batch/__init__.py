"""``leafstudio digitize``: batches of scans to leaf models and a CSV, fast, resumable, lossless.

:func:`run_digitize` is the command (:mod:`leafstudio.batch.runner`); one scan's work is
:mod:`leafstudio.batch.scan`, the files written as it goes :mod:`leafstudio.batch.journal`,
the expansion of folders and globs and the model names :mod:`leafstudio.batch.inputs`, the
progress on stderr :mod:`leafstudio.batch.progress`. See ``docs/batch.md``.
"""

from __future__ import annotations

from leafstudio.batch.inputs import expand_inputs, model_stems
from leafstudio.batch.runner import run_digitize
from leafstudio.batch.scan import (
    CSV_COLUMNS,
    check_options,
    csv_row,
    load_corrections,
    write_model,
)

__all__ = [
    "CSV_COLUMNS",
    "check_options",
    "csv_row",
    "expand_inputs",
    "load_corrections",
    "model_stems",
    "run_digitize",
    "write_model",
]
