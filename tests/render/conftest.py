"""Headless OpenGL fixtures for ``tests/render``, in the manner of moderngl's own suite.

* ``gl_ctx``: one EGL standalone context (OpenGL >= 3.3 core) for the whole session.
  Software Mesa (llvmpipe) is fine. Where EGL is unavailable the render tests are
  skipped, unless ``LEAFSTUDIO_REQUIRE_GL=1`` (set by ``.ci/run``) turns that into a
  failure, so CI cannot pass by silently skipping every render test.
* GL hygiene, applied to every test in this folder: the context is made current
  for the test only (Qt's GLX contexts share this thread in a full run), any GL
  error a test leaves behind fails *that* test, and the context's global state is
  reset afterwards so tests cannot leak blending, culling, etc. into each other.
* ``make_fbo(width, height, samples=0)``: an RGBA8 + depth framebuffer, released
  after the test.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Generator, Iterator

import moderngl
import pytest

GL_REQUIRE = 330
REQUIRE_GL_ENV = "LEAFSTUDIO_REQUIRE_GL"

MakeFbo = Callable[..., moderngl.Framebuffer]


def _gl_required() -> bool:
    return os.environ.get(REQUIRE_GL_ENV, "") not in ("", "0")


@pytest.fixture(scope="session")
def gl_ctx() -> Iterator[moderngl.Context]:
    """One standalone EGL context shared by every render test."""
    try:
        ctx = moderngl.create_standalone_context(require=GL_REQUIRE, backend="egl")
    except Exception as exc:
        reason = (
            f"no EGL OpenGL {GL_REQUIRE // 100}.{GL_REQUIRE % 100 // 10} context "
            f"({type(exc).__name__}: {exc}); install libegl1 + libegl-mesa0 + libgl1-mesa-dri"
        )
        if _gl_required():
            pytest.fail(f"{reason} [{REQUIRE_GL_ENV} is set, so this is an error]")
        pytest.skip(reason)
    # This process also runs the Qt tests, whose GLX contexts live on the same thread,
    # and libglvnd refuses to make a GLX context current while an EGL one is. So the
    # EGL context is current only inside `with ctx:` (glcontext releases it on exit):
    # during each render test (see _gl_hygiene) and here. For the same reason gc_mode
    # stays None: with "auto", __del__ could delete GL names while Qt's context is
    # current ("context_gc" trips over already-released objects in moderngl 5.13).
    # Tests release what they create; fixtures do it for them.
    try:
        with ctx:
            # A standalone context has no default framebuffer, and moderngl re-binds
            # the last-used framebuffer after creating a new one: if that one has been
            # released, GL raises GL_INVALID_OPERATION. So between tests a 1x1
            # framebuffer owned by the session stays bound instead.
            parking = ctx.simple_framebuffer((1, 1))
            parking.use()
            ctx.extra = {"parking_fbo": parking}
        yield ctx
    finally:
        with ctx:
            ctx.extra["parking_fbo"].release()
        ctx.release()


def _reset_state(ctx: moderngl.Context) -> None:
    """Put every piece of global state a test may touch back to GL's defaults."""
    ctx.enable_only(moderngl.NOTHING)  # DEPTH_TEST, CULL_FACE, BLEND, point size, discard
    ctx.blend_func = moderngl.DEFAULT_BLENDING
    ctx.blend_equation = moderngl.FUNC_ADD
    ctx.depth_func = "<"
    ctx.front_face = "ccw"
    ctx.cull_face = "back"
    ctx.wireframe = False
    ctx.multisample = True
    ctx.point_size = 1.0
    ctx.line_width = 1.0
    ctx.polygon_offset = 0.0, 0.0
    ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION
    ctx.scissor = None
    ctx.clear_samplers()
    ctx.extra["parking_fbo"].use()


@pytest.fixture(autouse=True)
def _gl_hygiene(gl_ctx: moderngl.Context) -> Generator[None, None, None]:
    """Make the context current for the test; check for GL errors; reset state afterwards.

    The check of the test body runs in :func:`pytest_runtest_call` below, so that a
    GL error is reported as a failure of the test that caused it. This fixture is
    set up first and torn down last, so its own check also covers the teardown of
    the other fixtures (e.g. ``make_fbo`` releasing its framebuffers).
    """
    with gl_ctx:  # current for the test and its fixtures only; see gl_ctx
        stale = gl_ctx.error
        if stale != "GL_NO_ERROR":
            pytest.fail(f"a GL error was pending before the test started: {stale}")
        yield
        _reset_state(gl_ctx)
        error = gl_ctx.error
    if error != "GL_NO_ERROR":
        pytest.fail(f"GL error while tearing the test down or resetting state: {error}")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Generator[None, object, object]:
    ctx = getattr(item, "funcargs", {}).get("gl_ctx")
    if not isinstance(ctx, moderngl.Context):
        return (yield)
    try:
        result = yield
    except BaseException:
        ctx.clear_errors()  # the test's own failure is the report; don't add a second one
        raise
    error = ctx.error
    assert error == "GL_NO_ERROR", f"the test left a GL error behind: {error}"
    return result


@pytest.fixture
def make_fbo(gl_ctx: moderngl.Context) -> Iterator[MakeFbo]:
    """Factory of RGBA8 + 24-bit depth framebuffers, all released after the test.

    ``make_fbo(width, height, samples=0)``: with ``samples == 0`` the colour
    attachment is a texture (readable with ``fbo.read`` and samplable); with
    ``samples > 0`` both attachments are multisampled renderbuffers, to be resolved
    into a single-sample framebuffer with ``ctx.copy_framebuffer`` before reading.
    The returned framebuffer is bound and cleared to transparent black.
    """
    owned: list[moderngl.Framebuffer | moderngl.Texture | moderngl.Renderbuffer] = []

    def make(width: int, height: int, samples: int = 0) -> moderngl.Framebuffer:
        if samples > gl_ctx.max_samples:
            pytest.skip(f"{samples}x MSAA requested, the GL offers {gl_ctx.max_samples}x")
        color: moderngl.Texture | moderngl.Renderbuffer
        if samples == 0:
            color = gl_ctx.texture((width, height), 4, dtype="f1")
        else:
            color = gl_ctx.renderbuffer((width, height), 4, samples=samples, dtype="f1")
        depth = gl_ctx.depth_renderbuffer((width, height), samples=samples)
        fbo = gl_ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
        owned.extend([fbo, color, depth])
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        return fbo

    yield make
    for obj in reversed(owned):
        obj.release()
