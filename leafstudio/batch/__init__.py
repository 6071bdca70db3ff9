"""``leafstudio digitize``: batches of scans to leaf models and a CSV, fast, resumable, lossless.

:func:`run_digitize` is the command (:mod:`leafstudio.batch.runner`); one scan's work is
:mod:`leafstudio.batch.scan`, the files written as it goes :mod:`leafstudio.batch.journal`,
the expansion of folders and globs and the model names :mod:`leafstudio.batch.inputs`, the
progress on stderr :mod:`leafstudio.batch.progress`. See ``docs/batch.md``. Each name is
imported from its module when first asked for.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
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

#: The module of each name (imported on first use: a batch worker, which imports
#: :mod:`leafstudio.batch.scan`, never loads the runner, its progress bar or the inputs).
_MODULE_OF = {
    "CSV_COLUMNS": "scan",
    "check_options": "scan",
    "csv_row": "scan",
    "expand_inputs": "inputs",
    "load_corrections": "scan",
    "model_stems": "inputs",
    "run_digitize": "runner",
    "write_model": "scan",
}


def __getattr__(name: str) -> Any:
    """The package's names, each from its module, imported when first asked for."""
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
