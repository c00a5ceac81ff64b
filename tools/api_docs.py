"""The API reference (``make docs``): pdoc over the docstrings, and the guides of docs/ beside it.

    python tools/api_docs.py --out out/api

pdoc renders the package (numpy docstrings) with the template of tools/pdoc/, whose landing page (the page
of ``prtkit``, where index.html redirects) links the tutorial and the file-format documents
(:data:`GUIDES`).  Every docs/*.md is rendered into OUT/docs/*.html, so that those links, and the guides'
links to each other, work offline; a link to a file outside docs/ (a picture in out/tutorial/, a tool)
points at the file itself.
"""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TEMPLATES = Path(__file__).resolve().parent / "pdoc"
#: The documents the landing page links: (title, file in docs/).
GUIDES = (
    ("Tutorial: bake, relight, render and view a mesh", "tutorial.md"),
    ("The bake file format (.npz, .glb)", "format-bake.md"),
    ("The light file format (.json)", "format-light.md"),
)
#: Where the guides go, relative to the output folder (and so to the landing page, prtkit.html).
GUIDES_DIR = "docs"
_EXTRAS = ["fenced-code-blocks", "tables", "header-ids", "cuddled-lists", "code-friendly"]
_LINK = re.compile(r'(href|src)="([^"#]*)(#[^"]*)?"')
_PAGE = """<!doctype html>
<html lang="en">
<head><meta charset="utf-8"><title>{title} - prtkit</title>
<style>body {{ max-width: 60rem; margin: 2rem auto; padding: 0 1rem; font-family: sans-serif; line-height: 1.5 }}
pre {{ background: #f5f5f5; padding: .5rem; overflow-x: auto }} table {{ border-collapse: collapse }}
td, th {{ border: 1px solid #ccc; padding: .2rem .5rem }} img {{ max-width: 100% }}</style></head>
<body><p><a href="../prtkit.html">prtkit API reference</a></p>
{body}
</body>
</html>
"""


def guide_links() -> list[tuple[str, str]]:
    """(title, href) of each of :data:`GUIDES`, relative to the landing page."""
    return [(title, f"{GUIDES_DIR}/{Path(name).stem}.html") for title, name in GUIDES]


def configure() -> None:
    """pdoc's rendering options for prtkit: numpy docstrings, the template of tools/pdoc/, the guide links."""
    import pdoc.render

    pdoc.render.configure(docformat="numpy", template_directory=TEMPLATES)
    pdoc.render.env.globals["prtkit_guides"] = guide_links()


def landing_page() -> str:
    """The HTML of the landing page alone (``prtkit.html``), without rendering the other modules."""
    import pdoc.doc
    import pdoc.render

    import prtkit

    configure()
    module = pdoc.doc.Module(prtkit)
    return pdoc.render.html_module(module, {"prtkit": module})


def _relink(html: str, out_docs: Path) -> str:
    """Links between docs/*.md go to their .html; other relative links to the file where it lies."""

    def fix(m: re.Match) -> str:
        attr, target, anchor = m.group(1), m.group(2), m.group(3) or ""
        if not target or ":" in target or target.startswith("/"):
            return m.group(0)
        real = (DOCS / target).resolve()
        if real.suffix == ".md" and real.parent == DOCS:
            new = real.stem + ".html"
        else:
            new = Path(os.path.relpath(real, out_docs.resolve())).as_posix()
        return f'{attr}="{new}{anchor}"'

    return _LINK.sub(fix, html)


def render_guides(out: Path) -> list[Path]:
    """Every docs/*.md as OUT/docs/<name>.html (markdown2, pdoc's Markdown renderer); the pages written."""
    import html

    import markdown2

    out_docs = Path(out) / GUIDES_DIR
    out_docs.mkdir(parents=True, exist_ok=True)
    written = []
    for md in sorted(DOCS.glob("*.md")):
        text = md.read_text(encoding="utf-8")
        heading = next((line.lstrip("# ").strip() for line in text.splitlines() if line.startswith("#")), md.stem)
        body = _relink(str(markdown2.markdown(text, extras=_EXTRAS)), out_docs)
        page = out_docs / f"{md.stem}.html"
        page.write_text(_PAGE.format(title=html.escape(heading), body=body), encoding="utf-8")
        written.append(page)
    return written


def build(out: Path) -> None:
    """The whole reference in ``out``: every module's page, index.html, search.js and the guides."""
    import pdoc

    configure()
    pdoc.pdoc("prtkit", output_directory=Path(out))
    render_guides(Path(out))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "api", help="output folder (default out/api)")
    args = parser.parse_args(argv)
    build(args.out)
    print(f"API reference: {args.out / 'index.html'}")


if __name__ == "__main__":
    main()
