import signal

import numpy as np
import pytest

import children


@pytest.fixture(autouse=True)
def _children_end_with_their_test():
    """Every child a test started through ``children.start`` is killed (its whole process group) when the
    test ends, pass or fail: a failed signal test leaves no bake burning a core."""
    mark = children.started()
    yield
    children.kill_since(mark)


@pytest.fixture
def terminal_signals():
    """SIGINT and SIGTERM in this process as an interactive Python has them, for tests that signal the
    in-process CLI: a run started in the background (``make test &``, ``nohup``) inherits SIGINT ignored,
    which prtkit's main() rightly keeps ignored.  The previous handlers come back after the test."""
    old = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    if old[signal.SIGINT] is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if old[signal.SIGTERM] is signal.SIG_IGN:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    for sig, handler in old.items():
        signal.signal(sig, handler)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


@pytest.fixture
def fake_dist(tmp_path):
    """A stand-in for the built viewer (index.html, assets/app.js) for the server tests, and a secret beside it."""
    d = tmp_path / "dist"
    (d / "assets").mkdir(parents=True)
    (d / "index.html").write_text("<!doctype html><title>stand-in</title>")
    (d / "assets" / "app.js").write_text("console.log('hi')")
    (tmp_path / "secret.txt").write_text("not for the browser")
    return d


def random_dirs(rng, n):
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)
