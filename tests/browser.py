"""What the viewer's browser tests share (tests/viewer/test_viewer_ldprt.py, _wavelet.py, _dynamic.py).

A page script is Node + playwright-core driving headless Chromium (SwiftShader) against
``prtkit.cli.viewer_server``: :func:`run_page` wraps a test's steps (JavaScript with ``cfg``, ``page``
and ``res`` in scope) in the shared launch, error capture and ``page.json`` output, runs it from
viewer/ (where node_modules is) and returns ``res`` after checking the page reported no error.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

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

_HEAD = """
import { readFileSync, writeFileSync, mkdtempSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";
const cfg = JSON.parse(readFileSync(process.argv[2], "utf8"));
const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), "prtkit-page-")), {
  executablePath: cfg.chromium, headless: true, viewport: { width: 640, height: 480 }, deviceScaleFactor: 1,
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--force-color-profile=srgb"],
});
const res = { problems: [] };
const ready = (page) => page.waitForFunction(() => window.prtkitReady || window.prtkitError, null, { timeout: 60000 });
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

    ``steps`` is JavaScript run inside the page's try block; ``cfg`` (plus ``chromium`` and ``out``)
    is handed to it as JSON; ``ready(page)`` waits for ``window.prtkitReady`` or ``prtkitError``.
    Fails the test on a non-zero exit, ``res.error`` or any page error / console error in ``res.problems``.
    """
    assert (VIEWER / "node_modules" / "playwright-core").is_dir(), "viewer/node_modules is missing: cd viewer && npm ci"
    script = VIEWER / "tests" / f".{name}_page_tmp.mjs"
    (out / "cfg.json").write_text(json.dumps({"chromium": str(CHROMIUM), "out": str(out), **cfg}))
    try:
        script.write_text(_HEAD + steps + _TAIL)
        r = subprocess.run(
            [NODE or "node", str(script), str(out / "cfg.json")],
            capture_output=True,
            text=True,
            cwd=VIEWER,
            timeout=timeout,
        )
    finally:
        script.unlink(missing_ok=True)
    assert r.returncode == 0, f"{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    res = json.loads((out / "page.json").read_text())
    assert not res.get("error") and not res["problems"], res
    return res


def read_png(path) -> np.ndarray:
    """An RGB screenshot as floats (8-bit display values), alpha dropped."""
    import imageio.v3 as iio

    return np.asarray(iio.imread(path))[..., :3].astype(float)
