"""Every package's public names still resolve now that the package ``__init__``s load them lazily (issue 30).

A lazy ``__init__`` (PEP 562: ``__getattr__`` imports a name's submodule on first use) states each name
twice: in its ``if TYPE_CHECKING:`` imports, which mypy and IDEs read, and in the table its
``__getattr__`` reads at run time.  These tests read the first independently (the ``__init__``'s source,
with :mod:`ast`) and check that the running package gives exactly those objects, so a name lost or
misrouted in the table fails here instead of at a user's ``from prtkit.x import y``.
"""

from __future__ import annotations

import ast
import importlib
import json
import pkgutil
import subprocess
import sys
import types
import warnings
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGES = sorted(
    ".".join(p.relative_to(SRC).parent.parts) for p in (SRC / "prtkit").rglob("__init__.py") if "data" not in p.parts
)
LAZY = [name for name in PACKAGES if "__getattr__" in (SRC / name.replace(".", "/") / "__init__.py").read_text()]
#: Packages whose __getattr__ is not the lazy loader: the deprecated names of prtkit 0.x.
NOT_LAZY = {"prtkit.bakes"}


def type_checking_imports(package: str) -> dict[str, tuple[str, str]]:
    """public name -> (submodule, its name there), from the ``if TYPE_CHECKING:`` block of the ``__init__``."""
    tree = ast.parse((SRC / package.replace(".", "/") / "__init__.py").read_text())
    out: dict[str, tuple[str, str]] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for imp in node.body:
                assert isinstance(imp, ast.ImportFrom) and imp.level == 1, ast.dump(imp)
                for alias in imp.names:
                    out[alias.asname or alias.name] = (f"{package}.{imp.module}", alias.name)
    return out


def test_the_packages_are_found():
    assert {"prtkit.sh", "prtkit.geometry", "prtkit.transfer", "prtkit.kinds", "prtkit.kinds.sh"} <= set(LAZY)
    assert len(PACKAGES) > 20


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves(package):
    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    if names is None:
        return  # no public list (prtkit itself, the deprecated prtkit.bakes, the GLSL folder)
    assert len(names) == len(set(names)), "a name listed twice"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        for name in names:
            assert getattr(module, name) is not None, name
            assert name in dir(module), name
    star: dict = {}
    exec(f"from {package} import *", star)  # `import *` goes through __all__
    assert set(names) <= set(star)


@pytest.mark.parametrize("package", [p for p in LAZY if p not in NOT_LAZY])
def test_a_lazy_package_gives_what_its_type_checking_imports_name(package):
    module = importlib.import_module(package)
    declared = type_checking_imports(package)
    assert sorted(declared) == sorted(module.__all__)  # mypy sees exactly the public names
    for name, (where, original) in declared.items():
        assert getattr(module, name) is getattr(importlib.import_module(where), original), name
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        module.no_such_name  # noqa: B018


@pytest.mark.parametrize("package", [p for p in LAZY if p not in NOT_LAZY])
def test_a_name_that_is_also_a_submodule_stays_the_function(package):
    # prtkit.sh.product, prtkit.compress.pca, ...: an eager __init__ left the function there; a lazy one
    # must keep it so even after the submodule of the same name is imported (the import system sets the
    # submodule on its package).
    module = importlib.import_module(package)
    submodules = {m.name for m in pkgutil.iter_modules(module.__path__)}
    for name, (where, original) in type_checking_imports(package).items():
        if name in submodules:
            importlib.import_module(f"{package}.{name}")
            value = getattr(module, name)
            assert not isinstance(value, types.ModuleType), name
            assert value is getattr(importlib.import_module(where), original), name


def test_importing_the_lazy_packages_imports_nothing_numerical():
    # Names are loaded on use: importing every lazy package (as the CLI's parsers do) costs no numpy.
    code = "import json, sys\n" + "".join(f"import {p}\n" for p in LAZY) + "print(json.dumps(sorted(sys.modules)))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    loaded = {m.split(".")[0] for m in json.loads(r.stdout.strip().splitlines()[-1])}
    assert not loaded & {"numpy", "scipy", "trimesh", "numba"}
