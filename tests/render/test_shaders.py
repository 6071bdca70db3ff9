"""GLSL files are loaded by name, with #defines injected after #version, and compile."""

from __future__ import annotations

import moderngl
import pytest

from leafstudio.render.shaders import shader_source


def test_defines_go_after_the_version_line_and_keep_line_numbers() -> None:
    src = shader_source("leaf.frag", {"PETIOLE": None, "TAPS": 16, "OFF": False})
    lines = src.splitlines()
    assert lines[0].startswith("#version 330")
    assert lines[1:4] == ["#define PETIOLE", "#define TAPS 16", "#line 2"]
    assert "#define OFF" not in src
    assert shader_source("leaf.frag") == shader_source("leaf.frag", {})


@pytest.mark.parametrize("bad", ["../x.frag", "leaf", "nope.frag"])
def test_bad_names_are_refused(bad: str) -> None:
    with pytest.raises((ValueError, FileNotFoundError)):
        shader_source(bad)
    with pytest.raises(ValueError):
        shader_source("leaf.frag", {"not an identifier": 1})


@pytest.mark.parametrize(
    ("vertex", "fragment", "defines"),
    [
        ("scene.vert", "leaf.frag", {}),
        ("scene.vert", "leaf.frag", {"PETIOLE": None}),
        ("scene.vert", "shadow.frag", {"SHADOW": None, "ALPHA_TEST": None}),
        ("scene.vert", "shadow.frag", {"SHADOW": None, "PETIOLE": None}),
        ("ground.vert", "ground.frag", {}),
        ("ground.vert", "ground.frag", {"SHADOW_RECEIVER": None}),
        ("flat.vert", "flat.frag", {}),
    ],
)
def test_every_program_compiles(
    gl_ctx: moderngl.Context, vertex: str, fragment: str, defines: dict[str, None]
) -> None:
    program = gl_ctx.program(
        vertex_shader=shader_source(vertex, defines),
        fragment_shader=shader_source(fragment, defines),
    )
    program.release()
