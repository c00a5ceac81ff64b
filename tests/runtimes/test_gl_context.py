"""The offscreen renderer's choice of OpenGL context per platform (prtkit.runtimes.gl.gl.context_backend).

The selection is checked with a monkeypatched platform and a stand-in for moderngl's
create_standalone_context that records its arguments, so it runs on any machine; the last test
makes a real context with the platform's choice where one can be made (Linux here: EGL, Mesa llvmpipe).
"""

from __future__ import annotations

import sys
import types

import pytest

from prtkit.errors import PrtkitError
from prtkit.runtimes.gl import gl


@pytest.mark.parametrize(
    ("platform", "env", "want"),
    [
        ("linux", None, "egl"),
        ("darwin", None, None),
        ("win32", None, None),
        ("cygwin", None, None),
        ("linux", "default", None),
        ("darwin", "egl", "egl"),
        ("win32", " EGL ", "egl"),
        ("linux", "auto", "egl"),
        ("darwin", "", None),
    ],
)
def test_backend_per_platform_and_override(platform, env, want):
    environ = {} if env is None else {gl.GL_BACKEND_ENV: env}
    assert gl.context_backend(platform, environ) == want


def test_unknown_override_is_refused():
    with pytest.raises(PrtkitError, match="PRTKIT_GL_BACKEND.*glx.*auto, egl, default"):
        gl.context_backend("linux", {gl.GL_BACKEND_ENV: "glx"})


class _FakeModernGL(types.ModuleType):
    def __init__(self, fail: bool = False):
        super().__init__("moderngl")
        self.calls: list[dict] = []
        self.fail = fail

    def create_standalone_context(self, **kwargs):
        self.calls.append(kwargs)
        if self.fail:
            raise RuntimeError("no display\nmore detail")
        return "context"


@pytest.mark.parametrize(("platform", "kwargs"), [("linux", {"backend": "egl"}), ("darwin", {}), ("win32", {})])
def test_create_context_passes_the_platform_choice(monkeypatch, platform, kwargs):
    fake = _FakeModernGL()
    monkeypatch.setitem(sys.modules, "moderngl", fake)
    monkeypatch.setattr(sys, "platform", platform)
    monkeypatch.delenv(gl.GL_BACKEND_ENV, raising=False)
    assert gl.create_context() == "context"
    assert fake.calls == [{"require": 330, **kwargs}]


@pytest.mark.parametrize(("platform", "hint"), [("linux", "libegl1"), ("darwin", "PRTKIT_GL_BACKEND=egl")])
def test_failure_is_one_line_with_a_hint(monkeypatch, platform, hint):
    monkeypatch.setitem(sys.modules, "moderngl", _FakeModernGL(fail=True))
    monkeypatch.setattr(sys, "platform", platform)
    monkeypatch.delenv(gl.GL_BACKEND_ENV, raising=False)
    with pytest.raises(PrtkitError) as err:
        gl.create_context()
    assert hint in str(err.value) and "\n" not in str(err.value) and "no display" in str(err.value)


def test_real_context_on_this_platform():
    try:
        ctx = gl.create_context()
    except PrtkitError as exc:
        pytest.skip(f"no OpenGL context here: {exc}")
    try:
        assert ctx.version_code >= 330
    finally:
        ctx.release()
