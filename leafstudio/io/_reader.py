"""Typed, checked access to a parsed leaf model document.

:class:`Reader` checks one field at a time (an object's keys, a number's range, an array's
shape) and raises :class:`~leafstudio.io._errors.LeafModelError` naming the file and the JSON
path of the field: ``leaf.json: mesh.uv[3]: must lie in [0, 1], got [0.5, 1.2]``.
:func:`section` does the same for the ValueError of a model constructor.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from leafstudio._checks import brief_integer as digits
from leafstudio._checks import json_path as join
from leafstudio._checks import value_kind as kind
from leafstudio.io._errors import LeafModelError

__all__ = ["Reader", "digits", "join", "kind", "section"]

#: Integers in arrays must fit a signed 64-bit integer (what the arrays hold).
_INT64 = 2**63


class Reader:
    """Typed access to the parsed document with errors that name the file and JSON path.

    Each method returns the checked value or raises :class:`LeafModelError`
    ``"<file name>: <where>: <reason>"``.
    """

    def __init__(self, file: Path) -> None:
        self.file = file

    def error(self, where: str, message: str) -> LeafModelError:
        """The error for the field at JSON path `where` (to raise)."""
        return LeafModelError(f"{self.file.name}: {where}: {message}")

    def obj(
        self, value: Any, where: str, required: tuple[str, ...], optional: tuple[str, ...] = ()
    ) -> dict[str, Any]:
        """An object holding every `required` key and no key outside `required` + `optional`."""
        if not isinstance(value, dict):
            raise self.error(where, f"must be an object, got {kind(value)}")
        for key in required:
            if key not in value:
                raise self.error(join(where, key), "missing")
        allowed = set(required) | set(optional)
        for key in value:
            if key not in allowed:
                raise self.error(join(where, key), "unknown key (see docs/leaf-model.md)")
        return value

    def number(
        self,
        value: Any,
        where: str,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        exclusive_minimum: bool = False,
        nullable: bool = False,
    ) -> float | None:
        """A finite number within the limits, as a float (None only when `nullable`)."""
        if value is None and nullable:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(where, f"must be a number, got {kind(value)}")
        try:
            result = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise self.error(where, f"must be finite, got {digits(int(value))}") from None
        if not math.isfinite(result):
            raise self.error(where, f"must be finite, got {value!r}")
        if minimum is not None and (result < minimum or (exclusive_minimum and result == minimum)):
            relation = ">" if exclusive_minimum else ">="
            raise self.error(where, f"must be {relation} {minimum:g}, got {value!r}")
        if maximum is not None and result > maximum:
            raise self.error(where, f"must be <= {maximum:g}, got {value!r}")
        return result

    def real(self, value: Any, where: str, **limits: Any) -> float:
        """:meth:`number`, never None."""
        result = self.number(value, where, **limits)
        assert result is not None
        return result

    def integer(self, value: Any, where: str, *, minimum: int, maximum: int | None = None) -> int:
        """An integer (not a boolean) in ``[minimum, maximum]``."""
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(where, f"must be an integer, got {kind(value)}")
        if value < minimum or (maximum is not None and value > maximum):
            upper = "" if maximum is None else f" and <= {maximum}"
            raise self.error(where, f"must be >= {minimum}{upper}, got {value}")
        return value

    def text(self, value: Any, where: str, *, nullable: bool = False) -> str | None:
        """A string (None only when `nullable`)."""
        if value is None and nullable:
            return None
        if not isinstance(value, str):
            raise self.error(where, f"must be a string, got {kind(value)}")
        return value

    def boolean(self, value: Any, where: str) -> bool:
        """A JSON boolean (true or false)."""
        if not isinstance(value, bool):
            raise self.error(where, f"must be true or false, got {kind(value)}")
        return value

    def array(
        self, value: Any, where: str, width: int, *, min_rows: int = 0, integer: bool = False
    ) -> NDArray[Any]:
        """A list of `width`-long rows of finite numbers, as an (N, width) array.

        Integers must fit a signed 64-bit integer; with `integer`, every item must be one and
        the array is int64, otherwise float64.
        """
        if not isinstance(value, list):
            raise self.error(where, f"must be a list of [{width} numbers], got {kind(value)}")
        if len(value) < min_rows:
            raise self.error(where, f"needs at least {min_rows} rows, got {len(value)}")
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != width:
                raise self.error(f"{where}[{i}]", f"must be a list of {width} numbers")
            for j, item in enumerate(row):
                problem = _item_problem(item, integer)
                if problem is not None:
                    raise self.error(f"{where}[{i}][{j}]", problem)
        dtype = np.int64 if integer else np.float64
        return np.array(value, dtype=dtype).reshape(len(value), width)

    def point(self, value: Any, where: str) -> tuple[float, float]:
        """A list of 2 finite numbers, as a tuple of floats."""
        if not isinstance(value, list) or len(value) != 2:
            raise self.error(where, f"must be a list of 2 numbers, got {kind(value)}")
        return (self.real(value[0], f"{where}[0]"), self.real(value[1], f"{where}[1]"))


def _item_problem(item: Any, integer: bool) -> str | None:
    """Why `item` cannot be an item of a :meth:`Reader.array`, or None."""
    if isinstance(item, bool) or not isinstance(item, int | float):
        return f"must be a number, got {kind(item)}"
    if integer and not isinstance(item, int):
        return f"must be an integer, got {item!r}"
    if isinstance(item, int) and not -_INT64 <= item < _INT64:
        return f"is out of range, got {digits(item)}"
    if isinstance(item, float) and not math.isfinite(item):
        return f"must be finite, got {item!r}"
    return None


@contextlib.contextmanager
def section(reader: Reader, where: str) -> Iterator[None]:
    """Turn a model constructor's ValueError into a LeafModelError at `where`."""
    try:
        yield
    except LeafModelError:
        raise
    except ValueError as error:
        raise reader.error(where, str(error)) from error
