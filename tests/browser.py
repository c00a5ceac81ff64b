"""What the viewer's browser tests share (tests/viewer/test_viewer_*.py, tests/kinds/dynamic/test_c_*.py).

A page script is Node + playwright-core driving headless Chromium (SwiftShader) against
``prtkit.cli.viewer_server``: :func:`run_page` wraps a test's steps (JavaScript with ``cfg``, ``page``
and ``res`` in scope) in the shared launch, error capture and ``page.json`` output, runs it from
viewer/ (where node_modules is) and returns ``res`` after checking the page reported no error.
:func:`view_page` serves a file and its light as ``prtkit view`` does (in this process) at the tests'
camera and runs steps on that page; :func:`served` gives the URLs of several such pages to one script;
:func:`frame_arrays` reads a dynamic page's frame back as arrays.

The steps find these helpers in scope, each waiting on the page's own events (never a time):
``ready(page)`` (``window.prtkitReady`` or ``prtkitError``), ``opened(page, url)`` (goto and ready;
false, with ``res.error`` set, when the page reported an error), and for dynamic scenes
(viewer/src/kinds/dynamic/dynamic_view.ts) ``shaded(page)`` (the last shaded frame), ``framesAt(page,
times)`` (the frame at each time), ``reshaded(page)`` (the state as it stands, shaded) and
``dragged(page, node, dx)`` (a mouse drag of a node's object or light marker ``dx`` pixels across,
then its shading).

Every child ends with the call: node in a process group of its own (tests/children.py, killed when the
test ends, pass or fail), Chromium, which playwright starts in a group of its own, killed with it on a
timeout, and the browser profile removed.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np
import pytest

import children
from prtkit.resources import data_dir

ROOT = Path(__file__).resolve().parent.parent
VIEWER = ROOT / "viewer"
DIST = data_dir("viewer")  # where `npm run build` writes the viewer
CHROMIUM = Path("/usr/bin/chromium")
NODE = shutil.which("node")

#: Skip a browser test where Chromium, node or the built viewer is missing.
needs_browser = pytest.mark.skipif(
    not CHROMIUM.exists() or not (DIST / "index.html").is_file() or NODE is None,
    reason="needs /usr/bin/chromium, node and the built viewer (cd viewer && npm ci && npm run build)",
)

#: The tests' page: docs/viewer.md's camera, no panel, drawn on demand, paused at t = 0.
PAGE_QUERY = {"camera": "30,25", "ui": 0, "loop": 0, "time": 0}

_HEAD = """
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { chromium } from "playwright-core";
const cfg = JSON.parse(readFileSync(process.argv[2], "utf8"));
const context = await chromium.launchPersistentContext(cfg.profile, {
  executablePath: cfg.chromium, headless: true, viewport: { width: 640, height: 480 }, deviceScaleFactor: 1,
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--force-color-profile=srgb"],
});
context.setDefaultTimeout(cfg.waitMs);  // a deadline on a loaded machine, inside the test's own
const res = { problems: [] };
const ready = (page) => page.waitForFunction(() => window.prtkitReady || window.prtkitError);
const opened = async (page, url) => {
  await page.goto(url);
  await ready(page);
  res.error = await page.evaluate(() => window.prtkitError);
  return !res.error;
};
const shaded = (page) => page.evaluate(() => window.prtkit.radiance());
const framesAt = async (page, times) => {
  const out = [];
  for (const t of times) {
    await page.evaluate((t) => window.prtkit.setTime(t), t);  // resolves once that pose is shaded and drawn
    out.push(await shaded(page));
  }
  return out;
};
const reshaded = async (page) => {  // setLightRotation waits for the shading of the state as it stands
  await page.evaluate(() => window.prtkit.setLightRotation(...window.prtkit.getLightRotation()));
  return shaded(page);
};
const dragged = async (page, node, dx) => {
  const [x, y] = await page.evaluate((n) => window.prtkit.screenOf(n), node);
  await page.mouse.move(x, y);
  await page.mouse.move(x + 1, y);
  await page.mouse.down();
  await page.mouse.move(x + dx, y, { steps: 5 });
  await page.mouse.up();  // the page applies the last move on pointerup (dynamic_drag.ts)
  return reshaded(page);
};
try {
  const page = await context.newPage();
  page.on("pageerror", (e) => res.problems.push(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error") res.problems.push(`console: ${m.text()}`); });
"""

_TAIL = """
} finally {
  await context.close();
}
writeFileSync(join(cfg.out, "page.json"), JSON.stringify(res));
"""


def run_page(steps: str, cfg: dict, out: Path, name: str, timeout: float) -> dict:
    """Run ``steps`` in a fresh headless Chromium and return its ``res`` object.

    ``steps`` is JavaScript run inside the page's try block; ``cfg`` (plus ``chromium``, ``out``, ``profile``
    and ``waitMs``, the page's wait deadline) is handed to it as JSON.  Fails the test on a non-zero exit, on
    ``timeout`` seconds passed (node and Chromium killed), ``res.error`` or any page error / console error in
    ``res.problems``.
    """
    assert (VIEWER / "node_modules" / "playwright-core").is_dir(), "viewer/node_modules is missing: cd viewer && npm ci"
    wait_ms = int(timeout * 900)  # the page's waits fail (with their message) before the test's deadline
    proc = script = profile = None
    try:
        # Created with O_EXCL (mkstemp): a name of its own for every run, whatever else shares viewer/tests
        # (another checkout's pytest, another pid namespace reusing this pid); in viewer/ for node_modules.
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix="_page_tmp.mjs", dir=VIEWER / "tests")
        script = Path(tmp)
        with os.fdopen(fd, "w") as f:
            f.write(_HEAD + steps + _TAIL)
        profile = tempfile.mkdtemp(prefix="prtkit-page-")
        (out / "cfg.json").write_text(
            json.dumps({"chromium": str(CHROMIUM), "out": str(out), "profile": profile, "waitMs": wait_ms, **cfg})
        )
        (out / "page.json").unlink(missing_ok=True)
        proc = children.start(
            [NODE or "node", script, out / "cfg.json"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            cwd=VIEWER,
        )
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            _kill_tree(proc)
            stdout, stderr = proc.communicate(timeout=30)
            pytest.fail(f"the page script ran past {timeout} s\n{stdout[-2000:]}\n{stderr[-3000:]}")
    finally:
        if proc is not None and proc.poll() is None:  # an error or an interrupt in this process
            _kill_tree(proc)
            children.kill(proc)
        if script is not None:
            script.unlink(missing_ok=True)
        if profile is not None:
            shutil.rmtree(profile, ignore_errors=True)
    assert proc.returncode == 0, f"{stdout[-2000:]}\n{stderr[-3000:]}"
    res = json.loads((out / "page.json").read_text())
    assert not res.get("error") and not res["problems"], res
    return res


def _kill_tree(proc: subprocess.Popen) -> None:
    """SIGKILL to each process group that a descendant of ``proc`` leads (Chromium's), then to ``proc``'s own."""
    for pid in [*_descendants(proc.pid), proc.pid]:
        try:
            if os.getpgid(pid) == pid:
                os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass  # gone already


def _descendants(pid: int) -> list[int]:
    """The processes below ``pid`` (Linux: /proc/*/stat's parent field)."""
    below: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parent = int(f.read().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                continue  # ended meanwhile
            below.setdefault(parent, []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        kids = below.get(todo.pop(), [])
        found += kids
        todo += kids
    return found


@contextmanager
def served(*files, size: str = "256x256") -> Iterator[list[str]]:
    """A viewer server (``prtkit view``'s, prtkit.cli.viewer_server, on a free port in this process) for each
    (model, light) of ``files``, closed at the end; yields their page URLs at ``size`` (:data:`PAGE_QUERY`)."""
    from prtkit.cli.viewer_server import ViewerServer

    with ExitStack() as stack:
        urls = []
        for model, light in files:
            srv = stack.enter_context(ViewerServer(model, light, port=0))
            urls.append(srv.start().page_url(size=size, **PAGE_QUERY))
        yield urls


def view_page(model, light, steps: str, out: Path, name: str, *, size="256x256", timeout=240.0, **cfg) -> dict:
    """:func:`run_page` of ``steps`` on the page of ``model`` lit by ``light`` (``cfg.url``; ``cfg`` the rest)."""
    with served((model, light), size=size) as (url,):
        return run_page(steps, {"url": url, **cfg}, out, name, timeout)


def frame_arrays(frame: dict) -> tuple[np.ndarray, np.ndarray]:
    """A dynamic page's frame (``window.prtkit.radiance()``) as float64 (radiance (V, 3), positions (V, 3)),
    the vertices of every object in node order.

    >>> rad, pos = frame_arrays({"radiance": [1, 2, 3, 4, 5, 6], "positions": [0] * 6, "time": 0})
    >>> rad.shape, pos.shape, rad.dtype.name
    ((2, 3), (2, 3), 'float64')
    """
    return (
        np.asarray(frame["radiance"], np.float64).reshape(-1, 3),
        np.asarray(frame["positions"], np.float64).reshape(-1, 3),
    )


def read_png(path) -> np.ndarray:
    """An RGB screenshot as floats (8-bit display values), alpha dropped."""
    import imageio.v3 as iio

    return np.asarray(iio.imread(path))[..., :3].astype(float)
