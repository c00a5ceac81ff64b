"""The layout rule of docs/architecture.md, checked on the source (AST), not on a list kept here.

The layer table is read from docs/architecture.md itself, so the document and
the check cannot drift apart.  Every import in src/prtkit (top-level or inside
a function) must go to a strictly lower layer; every package must be in the
table; no private name crosses a package boundary; no file is over 450 lines;
no library file reaches into the source checkout.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
DOC = ROOT / "docs" / "architecture.md"
MAX_LINES = 450


def layer_table() -> dict[str, int]:
    rows = re.findall(r"^\|\s*(\d+)\s*\|\s*`(prtkit[\w.]*)`\s*\|", DOC.read_text(encoding="utf-8"), re.M)
    assert rows, "docs/architecture.md has no layer table"
    return {name: int(layer) for layer, name in rows}


def modules() -> dict[str, Path]:
    out = {}
    for p in sorted((SRC / "prtkit").rglob("*.py")):
        name = ".".join(p.relative_to(SRC).with_suffix("").parts)
        out[name.removesuffix(".__init__")] = p
    return out


def unit(module: str) -> str:
    """The package (prtkit.x) or top-level module a module belongs to."""
    return ".".join(module.split(".")[:2])


def imports(module: str, path: Path) -> list[tuple[str, list[str], int]]:
    """(absolute target module, imported names, line) of every import in ``path``."""
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            out.append((target, [a.name for a in node.names], node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, [], node.lineno) for a in node.names]
    return [(t, names, line) for t, names, line in out if t == "prtkit" or t.startswith("prtkit.")]


def test_layer_table_parses_and_names_real_packages():
    table = layer_table()
    mods = modules()
    assert table["prtkit.sh"] < table["prtkit.transfer"] < table["prtkit.relight"] < table["prtkit.compress"]
    assert table["prtkit.compress"] < table["prtkit.kinds"] < table["prtkit.scale"] < table["prtkit.runtimes"]
    assert table["prtkit.runtimes"] < table["prtkit.cli"]
    for name in table:
        assert name in mods, f"docs/architecture.md lists {name}, which does not exist"


def test_every_package_is_placed_in_a_layer():
    table = layer_table()
    missing = sorted({unit(m) for m in modules()} - set(table) - {"prtkit"})
    assert not missing, f"add these to the layer table of docs/architecture.md: {missing}"


def test_imports_only_go_down_the_chain():
    table = layer_table()
    units = {unit(m) for m in modules()}
    bad = []
    for mod, path in modules().items():
        src = unit(mod)
        for target, names, line in imports(mod, path):
            # ``from .. import sh`` names a package through its parent: judge each name
            # (``from .. import __version__`` takes an attribute of the root package).
            if target == "prtkit":
                targets = [f"prtkit.{n}" if f"prtkit.{n}" in units else "prtkit" for n in names]
            else:
                targets = [target]
            for t in targets:
                dst = unit(t)
                if dst == src or dst == "prtkit" and src != "prtkit":
                    continue
                if dst not in table or src not in table:
                    bad.append(f"{path.relative_to(ROOT)}:{line} {src} -> {dst} (not in the table)")
                elif table[dst] >= table[src]:
                    bad.append(
                        f"{path.relative_to(ROOT)}:{line} {src} (layer {table[src]}) -> {dst} (layer {table[dst]})"
                    )
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


def test_root_package_imports_nothing():
    assert imports("prtkit", SRC / "prtkit" / "__init__.py") == []


def test_no_private_names_across_packages():
    bad = []
    for mod, path in modules().items():
        for target, names, line in imports(mod, path):
            if unit(target) == unit(mod):
                continue
            private = [p for p in target.split(".") if p.startswith("_") and p != "__main__"]
            private += [n for n in names if n.startswith("_") and not n.endswith("__")]
            if private:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {private} from {target}")
    assert not bad, "\n".join(bad)


def test_files_stay_small():
    big = [
        f"{p.relative_to(ROOT)} ({n} lines)"
        for p in modules().values()
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    ]
    assert not big, f"split these (over {MAX_LINES} lines): {big}"


def test_library_never_names_checkout_paths():
    pattern = re.compile(r"parents\[[1-9]\]|\"assets\"|'assets'|viewer/dist|\.parent\.parent")
    bad = [str(p.relative_to(ROOT)) for p in modules().values() if pattern.search(p.read_text())]
    assert not bad, f"library code must find shipped files through prtkit.resources: {bad}"


@pytest.mark.parametrize(
    ("source", "expect"),
    [
        ("from ..runtimes import gl\n", ["prtkit.runtimes"]),
        ("from . import camera\n", ["prtkit.kinds"]),
        ("import prtkit.sh as sh\n", ["prtkit.sh"]),
    ],
)
def test_import_resolution_of_the_checker(tmp_path, source, expect):
    # The checker itself, on known snippets: relative imports resolve against the module's package.
    p = tmp_path / "m.py"
    p.write_text(source)
    got = [t for t, _, _ in imports("prtkit.kinds.m", p)]
    assert got == expect
