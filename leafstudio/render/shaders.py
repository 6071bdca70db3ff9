"""GLSL sources kept as files beside the code, loaded by name with ``#define``s injected.

The shaders live in ``leafstudio/render/shaders/`` (``scene.vert``, ``leaf.frag``, ...), the
way vispy and moderngl-window keep theirs, instead of as long string literals in Python
modules. :func:`shader_source` reads one and inserts ``#define`` lines right after its
``#version`` line, so one file can serve several programs (the blade and the petiole, the
colour pass and the shadow pass).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from functools import cache
from importlib import resources

__all__ = ["SHADER_PACKAGE", "shader_source"]

#: The package whose ``shaders`` folder holds the GLSL files.
SHADER_PACKAGE = "leafstudio.render"

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_FILE = re.compile(r"^[A-Za-z0-9_]+\.(vert|frag|glsl)$")

DefineValue = str | int | float | bool | None


@cache
def _read(name: str) -> str:
    if not _FILE.match(name):
        raise ValueError(f"shader name: expected e.g. 'scene.vert', got {name!r}")
    folder = resources.files(SHADER_PACKAGE).joinpath("shaders")
    path = folder.joinpath(name)
    if not path.is_file():
        raise FileNotFoundError(f"no shader {name!r} in {SHADER_PACKAGE}/shaders")
    return path.read_text(encoding="utf-8")


def _define_line(key: str, value: DefineValue) -> str:
    if not _NAME.match(key):
        raise ValueError(f"#define name: must be a C identifier, got {key!r}")
    if value is None or value is True:
        return f"#define {key}"
    if value is False:
        return ""
    if isinstance(value, float):
        return f"#define {key} {value!r}"
    text = str(value)
    if "\n" in text:
        raise ValueError(f"#define {key}: value must be one line")
    return f"#define {key} {text}"


def shader_source(name: str, defines: Mapping[str, DefineValue] | None = None) -> str:
    """The GLSL source of ``shaders/<name>`` with `defines` inserted after ``#version``.

    Parameters
    ----------
    name : str
        File name inside ``leafstudio/render/shaders``, e.g. ``"scene.vert"``.
    defines : mapping, optional
        ``{"PETIOLE": None}`` gives ``#define PETIOLE``; ``{"TAPS": 16}`` gives
        ``#define TAPS 16``; a value of ``False`` leaves the name undefined.

    Returns
    -------
    str
        The source, ready for ``ctx.program``. A ``#line`` directive after the injected
        lines keeps the GLSL compiler's line numbers those of the file.

    Raises
    ------
    FileNotFoundError
        If there is no such shader.
    ValueError
        For a malformed name, a file without a ``#version`` line, or a bad define.

    Examples
    --------
    >>> src = shader_source("leaf.frag", {"PETIOLE": None})
    >>> src.splitlines()[1]
    '#define PETIOLE'
    """
    text = _read(name)
    lines = text.splitlines()
    index = next((i for i, line in enumerate(lines) if line.strip().startswith("#version")), -1)
    if index < 0:
        raise ValueError(f"shader {name!r} has no #version line")
    injected = [_define_line(k, v) for k, v in (defines or {}).items()]
    injected = [line for line in injected if line]
    # GLSL numbers lines from 1; the line after #version is index + 2 in the file.
    marker = [f"#line {index + 2}"] if injected else []
    return "\n".join([*lines[: index + 1], *injected, *marker, *lines[index + 1 :]]) + "\n"
