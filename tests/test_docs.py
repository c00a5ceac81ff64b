"""The API reference (make docs) builds from the docstrings, and the package says it is typed."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_api_reference_builds_with_every_package(tmp_path):
    out = tmp_path / "api"
    subprocess.run(
        [sys.executable, str(ROOT / "tools" / "api_docs.py"), "--out", str(out)],  # what make docs runs
        check=True,
        capture_output=True,
        timeout=300,
    )
    for pkg in ("sh", "lights", "transfer", "relight", "compress", "kinds", "scale", "runtimes", "wavelet"):
        page = out / "prtkit" / f"{pkg}.html"
        assert page.is_file(), f"no API page for prtkit.{pkg}"
    bakes = (out / "prtkit" / "bakes.html").read_text(encoding="utf-8")
    assert "bake_mesh" in bakes and "relight_bake" in bakes
    assert (out / "docs" / "tutorial.html").is_file()


def test_package_is_marked_typed():
    import prtkit

    assert (Path(prtkit.__file__).parent / "py.typed").is_file()


def _api_docs():
    spec = importlib.util.spec_from_file_location("api_docs", ROOT / "tools" / "api_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_landing_page_links_the_tutorial_and_the_format_docs(tmp_path):
    """The landing page (prtkit.html, where index.html redirects) links docs/tutorial.md and every
    docs/format*.md as the pages tools/api_docs.py renders beside the API, and those pages and their links
    to each other exist.  The whole build (make docs) takes over 30 s, so the landing page is rendered
    alone, with the same template and options."""
    api = _api_docs()
    hrefs = set(re.findall(r'href="(docs/[^"#]+)"', api.landing_page()))
    wanted = {"docs/tutorial.html"} | {f"docs/{p.stem}.html" for p in (ROOT / "docs").glob("format*.md")}
    assert len(wanted) >= 3 and wanted <= hrefs, f"the landing page links {sorted(hrefs)}"
    api.render_guides(tmp_path)
    for href in hrefs:
        assert (tmp_path / href).is_file(), href
    tutorial = (tmp_path / "docs" / "tutorial.html").read_text(encoding="utf-8")
    assert "<h1" in tutorial and "<pre" in tutorial  # rendered as HTML, code blocks included
    assert not [h for h in re.findall(r'href="([^"#:]*)', tutorial) if h.endswith(".md")], "a link left to a .md"
    for target in set(re.findall(r'href="([\w.-]+\.html)', tutorial)):
        assert (tmp_path / "docs" / target).is_file(), f"tutorial.html links {target}, which was not rendered"
