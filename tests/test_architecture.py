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


# --- the bake kinds (docs/architecture.md, "Bake kinds", rules 1-5) ------------------------------------------

KINDS_DIR = SRC / "prtkit" / "kinds"
SNIFFER = re.compile(
    r"isinstance\([^)]*Bake\b|\b(is|wants)_[a-z_]*(bake|glb|npz|ldprt|wavelet|texture|dynamic|light)[a-z_]*\("
)
FLAG = re.compile(r"(^|[^-\w])--[a-z]")


def kind_table() -> dict[str, dict]:
    """The kinds table of docs/architecture.md: name -> {"derived": parent or None, "capabilities": set}."""
    text = DOC.read_text(encoding="utf-8")
    rows = re.findall(r"^\|\s*`(\w+)`\s*\|\s*`kinds/\w+/`\s*\|([^|]*)\|[^|]*\|([^|]*)\|", text, re.M)
    assert rows, "docs/architecture.md has no kinds table"
    return {
        name: {
            "derived": (re.sub(r"[`\s]", "", derived) or None),
            "capabilities": {c.strip() for c in caps.split(",") if c.strip()},
        }
        for name, derived, caps in rows
    }


def kind_unit(module: str) -> str | None:
    """``prtkit.kinds.<kind>`` for a module inside a kind's folder (common included), else None."""
    parts = module.split(".")
    if len(parts) >= 3 and parts[:2] == ["prtkit", "kinds"] and (KINDS_DIR / parts[2]).is_dir():
        return ".".join(parts[:3])
    return None


def test_the_kinds_table_is_the_registry():
    from prtkit.kinds import KINDS

    table = kind_table()
    assert [k.name for k in KINDS if k.name != "sh"] + ["sh"] == [k.name for k in KINDS], "SH must sniff last"
    assert sorted(table) == sorted(k.name for k in KINDS)
    for k in KINDS:
        assert set(k.capabilities) == table[k.name]["capabilities"], k.name
        assert k.derived_from == table[k.name]["derived"], k.name
        assert (KINDS_DIR / k.name / "kind.py").is_file(), f"kind {k.name} has no kinds/{k.name}/kind.py"


def test_a_kind_imports_only_common_and_the_kind_it_derives_from():
    table = kind_table()
    bad = []
    for mod, path in modules().items():
        home = kind_unit(mod)
        if home is None:
            continue
        name = home.rsplit(".", 1)[1]
        allowed = {home, "prtkit.kinds.common"} | (
            {f"prtkit.kinds.{table[name]['derived']}"} if name in table else set()
        )
        for target, names, line in imports(mod, path):
            targets = [f"{target}.{n}" for n in names] if target == "prtkit.kinds" else [target]
            for t in targets:
                other = kind_unit(t)
                if t in ("prtkit.kinds.registry", "prtkit.kinds") or (other is not None and other not in allowed):
                    bad.append(f"{path.relative_to(ROOT)}:{line} {home} -> {t}")
    assert not bad, "a kind imports another kind (declare it derived in docs/architecture.md):\n" + "\n".join(bad)


def test_no_private_names_across_kinds():
    bad = []
    for mod, path in modules().items():
        home = kind_unit(mod)
        for target, names, line in imports(mod, path):
            other = kind_unit(target)
            if other is None or other == home:
                continue
            private = [n for n in names if n.startswith("_") and not n.endswith("__")]
            if private:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {private} from {target}")
    assert not bad, "\n".join(bad)


def test_only_the_registry_decides_a_files_kind():
    bad = []
    for mod, path in modules().items():
        if mod.startswith("prtkit.kinds"):
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if SNIFFER.search(line) and not re.match(r"\s*(async\s+)?def ", line) and "is_file" not in line:
                bad.append(f"{path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not bad, "kind dispatch outside prtkit.kinds (ask kinds.registry.kind_of):\n" + "\n".join(bad)


def test_errors_below_the_cli_name_parameters_not_flags():
    bad = []
    for mod, path in modules().items():
        if mod.startswith("prtkit.cli"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                for c in ast.walk(node.exc):
                    if isinstance(c, ast.Constant) and isinstance(c.value, str) and FLAG.search(c.value):
                        bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {c.value!r}")
    assert not bad, "errors below cli/ that name a flag (name the parameter):\n" + "\n".join(bad)


def module_cycles() -> list[list[str]]:
    """Import cycles between modules of one package (``from . import x`` counts as importing module x)."""
    mods = modules()
    edges: dict[str, set[str]] = {}
    for mod, path in mods.items():
        package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
        for target, names, _ in imports(mod, path):
            if unit(target) != unit(mod):
                continue
            cands = [f"{target}.{n}" for n in names if f"{target}.{n}" in mods] or [target]
            edges.setdefault(mod, set()).update(c for c in cands if c in mods and c not in (mod, package))
    cycles, done = [], set()

    def visit(m, stack):
        for n in sorted(edges.get(m, ())):
            if n in stack:
                cycles.append(stack[stack.index(n) :] + [n])
            elif n not in done:
                visit(n, stack + [n])
        done.add(m)

    for m in sorted(edges):
        if m not in done:
            visit(m, [m])
    return cycles


def test_no_import_cycle_between_modules_of_a_package():
    cycles = module_cycles()
    assert not cycles, "module import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_the_checks_catch_what_they_look_for(tmp_path):
    # The kind rules' patterns on known lines, so a loosened regex cannot pass silently.
    assert SNIFFER.search("if isinstance(b, WaveletBake):") and SNIFFER.search("if is_ldprt_file(p):")
    assert not SNIFFER.search("if kind.can('relight'):")
    assert FLAG.search("--weighting: expected one of") and not FLAG.search("weighting: expected one of")
    assert kind_unit("prtkit.kinds.sh.model") == "prtkit.kinds.sh" and kind_unit("prtkit.kinds.registry") is None
