"""The headless GL test infrastructure really rasterises, and MSAA really anti-aliases."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import moderngl
import numpy as np
import numpy.typing as npt
import pytest

MakeFbo = Callable[..., moderngl.Framebuffer]  # the make_fbo fixture in conftest.py

SIZE = 256
# Exactly representable in 8 bits (k / 255), so the read-back can be compared exactly.
CLEAR_RGBA = (51, 102, 153, 255)
TRIANGLE_RGBA = (255, 204, 51, 255)

# Triangle corners in window pixels (x right, y up: glReadPixels row 0 is the bottom
# row). Generic, non-integer coordinates so no edge runs along a row or column of
# pixel centres and the test does not depend on the rasteriser's tie-breaking rule.
TRIANGLE_PX = np.array([[37.3, 29.6], [221.7, 71.2], [104.9, 228.4]])

VERTEX_SHADER = """
#version 330
in vec2 in_pos;
void main() {
    gl_Position = vec4(in_pos, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330
uniform vec4 color;
out vec4 frag_color;
void main() {
    frag_color = color;
}
"""


def _triangle_area_px(corners: npt.NDArray[np.float64]) -> float:
    (x0, y0), (x1, y1), (x2, y2) = corners
    return 0.5 * abs((x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0))


def _distance_to_edges_px(corners: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Distance from every pixel centre to the nearest triangle edge (as a line segment)."""
    ys, xs = np.mgrid[0:SIZE, 0:SIZE] + 0.5
    points = np.stack([xs, ys], axis=-1)
    distances = []
    for a, b in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        ab = b - a
        t = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
        closest = a + t[..., None] * ab
        distances.append(np.linalg.norm(points - closest, axis=-1))
    return np.min(distances, axis=0)


def _inside_mask(corners: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """Pixel centres inside the triangle (same-sign edge functions)."""
    ys, xs = np.mgrid[0:SIZE, 0:SIZE] + 0.5
    signs = []
    for (ax, ay), (bx, by) in zip(corners, np.roll(corners, -1, axis=0), strict=True):
        signs.append((bx - ax) * (ys - ay) - (by - ay) * (xs - ax))
    s = np.stack(signs)
    return np.all(s > 0, axis=0) | np.all(s < 0, axis=0)


@pytest.fixture
def draw_triangle(gl_ctx: moderngl.Context) -> Iterator[moderngl.VertexArray]:
    program = gl_ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
    program["color"].value = tuple(c / 255 for c in TRIANGLE_RGBA)
    ndc = (TRIANGLE_PX / SIZE * 2.0 - 1.0).astype("f4")
    vbo = gl_ctx.buffer(ndc.tobytes())
    vao = gl_ctx.vertex_array(program, [(vbo, "2f", "in_pos")])
    yield vao
    vao.release()
    vbo.release()
    program.release()


def _render(fbo: moderngl.Framebuffer, vao: moderngl.VertexArray) -> None:
    fbo.use()
    red, green, blue, alpha = (c / 255 for c in CLEAR_RGBA)
    fbo.clear(red, green, blue, alpha, depth=1.0)
    vao.render(moderngl.TRIANGLES)


def _read_rgba(fbo: moderngl.Framebuffer) -> npt.NDArray[np.uint8]:
    data = fbo.read(components=4, dtype="f1")
    return np.frombuffer(data, dtype=np.uint8).reshape(SIZE, SIZE, 4)


def _render_single_sample(make_fbo: MakeFbo, vao: moderngl.VertexArray) -> npt.NDArray[np.uint8]:
    fbo = make_fbo(SIZE, SIZE)
    _render(fbo, vao)
    return _read_rgba(fbo)


def test_triangle_covers_its_analytic_area(
    make_fbo: MakeFbo, draw_triangle: moderngl.VertexArray
) -> None:
    rgba = _render_single_sample(make_fbo, draw_triangle)

    is_triangle = np.all(rgba == TRIANGLE_RGBA, axis=-1)
    is_clear = np.all(rgba == CLEAR_RGBA, axis=-1)
    # Without MSAA every pixel is exactly one of the two colours: nothing is blended.
    assert np.all(is_triangle | is_clear), "pixels that are neither clear nor triangle colour"

    area = _triangle_area_px(TRIANGLE_PX)
    covered = int(is_triangle.sum())
    assert covered == pytest.approx(area, rel=0.01), f"{covered} px covered, area {area:.1f} px"

    # ... and the covered pixels are the right ones: away from the edges (where
    # sub-pixel snapping may flip a pixel) the render matches the analytic triangle
    # pixel for pixel, so everything outside it is the clear colour.
    away_from_edges = _distance_to_edges_px(TRIANGLE_PX) > 1.0
    inside = _inside_mask(TRIANGLE_PX)
    assert np.array_equal(is_triangle[away_from_edges], inside[away_from_edges])
    assert np.all(is_clear[~inside & away_from_edges])


def test_msaa_resolve_antialiases_the_edges(
    gl_ctx: moderngl.Context, make_fbo: MakeFbo, draw_triangle: moderngl.VertexArray
) -> None:
    aliased = _render_single_sample(make_fbo, draw_triangle)

    msaa = make_fbo(SIZE, SIZE, samples=4)
    _render(msaa, draw_triangle)
    resolved = make_fbo(SIZE, SIZE)
    gl_ctx.copy_framebuffer(dst=resolved, src=msaa)
    rgba = _read_rgba(resolved)

    # Fraction of each pixel the triangle covers, from the red channel (51 -> 255).
    coverage = (rgba[..., 0].astype(float) - CLEAR_RGBA[0]) / (TRIANGLE_RGBA[0] - CLEAR_RGBA[0])
    partial = (coverage > 0.0) & (coverage < 1.0)
    aliased_partial = ~(
        np.all(aliased == TRIANGLE_RGBA, axis=-1) | np.all(aliased == CLEAR_RGBA, axis=-1)
    )
    assert not aliased_partial.any(), "the single-sample render should have hard edges"

    # The three edges are ~595 px long; each crosses at least one pixel per step along
    # its major axis, nearly all of them only partly covered.
    perimeter = np.linalg.norm(TRIANGLE_PX - np.roll(TRIANGLE_PX, -1, axis=0), axis=1).sum()
    assert partial.sum() > 0.5 * perimeter, f"only {partial.sum()} anti-aliased edge pixels"
    # Intermediate values occur only along the edges, never inside or far outside.
    near_edge = _distance_to_edges_px(TRIANGLE_PX) <= 1.5
    assert np.all(near_edge[partial])
    # Intermediate values are a blend of the two colours in every channel.
    expected = np.array(CLEAR_RGBA[:3]) + coverage[..., None] * (
        np.array(TRIANGLE_RGBA[:3]) - np.array(CLEAR_RGBA[:3])
    )
    assert np.abs(rgba[..., :3] - expected).max() <= 2.0
    # Averaging samples preserves the covered area.
    assert coverage.sum() == pytest.approx(_triangle_area_px(TRIANGLE_PX), rel=0.01)
