"""The leaf model file's JSON text: the deterministic dump, the bounded strict parse, ``extras``.

:func:`dumps` writes floats in their shortest round-tripping form, keys in the document's order
and one array row per line, so ``save -> load -> save`` gives the same bytes. :func:`parse`
reads at most :data:`MAX_FILE_BYTES` of a regular file and refuses duplicate keys.
:func:`extras_problem` says why a free-form ``extras`` value could not be written (and so must
not load either).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from itertools import chain
from pathlib import Path
from typing import Any

from leafstudio.io._errors import LeafModelError
from leafstudio.io._regular_file import NotRegularError, read_bounded

__all__ = ["MAX_EXTRAS_DEPTH", "MAX_FILE_BYTES", "dumps", "extras_problem", "parse"]

#: Files larger than this are refused before parsing (a leaf model is a few MB at most).
MAX_FILE_BYTES = 256 * 1024 * 1024
#: How deep ``extras`` may nest (objects and lists), so that what loads can be saved.
MAX_EXTRAS_DEPTH = 64


def dumps(document: dict[str, Any]) -> str:
    """Serialise a document in the file's fixed layout (one array row per line).

    Raises
    ------
    LeafModelError
        When the document holds a NaN or an infinity.
    """
    return _dump(document, 0) + "\n"


def _dump(value: Any, depth: int) -> str:
    pad = " " * (depth + 1)
    if type(value) is list and value:
        numbers = _numbers(value, pad + "[", "]\n" + " " * depth + "]")
        if numbers is not None:
            return numbers
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(k)}: {_dump(v, depth + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}"
    if isinstance(value, list):
        if not value:
            return "[]"
        if all(not isinstance(v, dict | list) for v in value):
            return "[" + ", ".join(_scalar(v) for v in value) + "]"
        return (
            "[\n" + ",\n".join(pad + _dump(v, depth + 1) for v in value) + "\n" + " " * depth + "]"
        )
    return _scalar(value)


def _numbers(value: list[Any], first: str, last: str) -> str | None:
    """:func:`_dump`'s text of a list of numbers or of rows of numbers, or None.

    The fast path for the file's arrays, giving exactly the general path's text: `value` holds
    only ``float`` values or only ``int`` ones (no ``bool``), or only ``list`` rows that
    together hold only such values. A row opens with `first` (the padding and ``[``) and the
    list closes with `last`. None for any other list, and for a non-finite float (whose error
    the general path raises).
    """
    kinds = set(map(type, value))
    if kinds == {float} or kinds == {int}:
        text = "[" + ", ".join(map(_REPR[kinds.pop()], value)) + "]"
    elif kinds == {list}:
        kinds = set(map(type, chain.from_iterable(value)))
        if kinds != {float} and kinds != {int}:
            return None
        lengths = set(map(len, value))
        if len(lengths) == 1:  # one formatting pass over the whole array
            row = ", ".join(["%r"] * lengths.pop())
            body = ("],\n" + first).join([row] * len(value)) % tuple(chain.from_iterable(value))
        else:
            scalar = _REPR[kinds.pop()]
            body = ("],\n" + first).join([", ".join(map(scalar, row)) for row in value])
        text = "[\n" + first + body + last
    else:
        return None
    return None if "n" in text else text  # "nan", "inf": left to _scalar's error


#: The text of a number of exactly this type (``float.__repr__`` is the shortest round trip).
_REPR: dict[type, Callable[[Any], str]] = {float: float.__repr__, int: int.__repr__}


def _scalar(value: Any) -> str:
    # the same text json.dumps gives, without its per-call overhead (files hold 1e5 numbers)
    if value is True:
        return "true"
    if value is False:
        return "false"
    if value is None:
        return "null"
    if isinstance(value, float):
        if not math.isfinite(value):
            raise LeafModelError(f"cannot write a non-finite number ({value!r})")
        return float.__repr__(value)
    if isinstance(value, int):
        return int.__repr__(value)
    return json.dumps(value, ensure_ascii=False)


def extras_problem(value: Any, where: str, depth: int) -> tuple[str, str] | None:
    """The JSON path and reason that `value` cannot be written as ``extras``, or None.

    `where` is the JSON path of `value` and `depth` how deep it is nested; the first problem
    found, depth first in the document's order, is the one returned.
    """
    if depth > MAX_EXTRAS_DEPTH:
        return where, f"nested more than {MAX_EXTRAS_DEPTH} deep"
    if isinstance(value, dict):
        return _members_problem(value, where, depth)
    if isinstance(value, list):
        for i, item in enumerate(value):
            problem = extras_problem(item, f"{where}[{i}]", depth + 1)
            if problem is not None:
                return problem
        return None
    return _scalar_problem(value, where)


def _members_problem(value: dict[Any, Any], where: str, depth: int) -> tuple[str, str] | None:
    """:func:`extras_problem` of an object: its keys must be strings, its values writable."""
    for key, item in value.items():
        if not isinstance(key, str):
            return where, f"keys must be strings, got {key!r}"
        problem = extras_problem(item, f"{where}.{key}", depth + 1)
        if problem is not None:
            return problem
    return None


def _scalar_problem(value: Any, where: str) -> tuple[str, str] | None:
    """:func:`extras_problem` of anything but an object or a list."""
    if isinstance(value, float):
        return None if math.isfinite(value) else (where, f"must be finite, got {value!r}")
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 13000:
        return where, "integer too large (more than 4000 digits)"
    if value is None or isinstance(value, bool | int | str):
        return None
    return where, f"not a JSON value ({type(value).__name__})"


class _DuplicateKeyError(Exception):
    """A JSON object names a key twice."""


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result: dict[str, Any] = {}
    for key, value in pairs:
        if key in result:
            raise _DuplicateKeyError(key)
        result[key] = value
    return result


def parse(file: Path, *, limit_bytes: int = MAX_FILE_BYTES, kind: str = "leaf model") -> Any:
    """The JSON value in `file`: a regular file of at most `limit_bytes` UTF-8 bytes.

    `kind` names what the file should hold (``"leaf model"``, ``"plant file"``) in the
    messages. A file of nothing but white space is an empty file.

    Raises
    ------
    LeafModelError
        Naming the file: missing, not a regular file, unreadable, too large, empty, not UTF-8,
        not valid JSON (with line and column), nested too deeply, a number of thousands of
        digits, or a key appearing twice in one object.
    """
    try:
        raw = read_bounded(file, limit_bytes)
    except FileNotFoundError:
        raise LeafModelError(f"{file.name}: no such file") from None
    except NotRegularError:
        raise LeafModelError(f"{file.name}: not a regular file") from None
    except OSError as error:
        raise LeafModelError(f"{file.name}: cannot read ({error.strerror or error})") from error
    if raw is None:
        raise LeafModelError(f"{file.name}: too large (over {limit_bytes} bytes) for a {kind}")
    if not raw.strip():
        raise LeafModelError(f"{file.name}: empty file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise LeafModelError(f"{file.name}: not a text file (not UTF-8)") from None
    try:
        return json.loads(text, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as error:
        raise LeafModelError(
            f"{file.name}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})"
        ) from None
    except _DuplicateKeyError as error:
        raise LeafModelError(
            f"{file.name}: duplicate key {str(error)[:60]!r} (each key may appear once per object)"
        ) from None
    except RecursionError:
        raise LeafModelError(f"{file.name}: not valid JSON (nested too deeply)") from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        reason = str(error)
        if "digits" in reason:
            reason = f"a number of thousands of digits; no value of a {kind} needs that many"
        raise LeafModelError(f"{file.name}: not valid JSON ({reason})") from None
