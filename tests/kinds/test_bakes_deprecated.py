"""prtkit.bakes, the 0.x home of the bake API, forwards to prtkit.kinds / prtkit.scale with a DeprecationWarning."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import prtkit.bakes as old


def test_an_old_name_warns_and_is_the_new_object():
    from prtkit.kinds.registry import load_bake
    from prtkit.scale.stream import bake_streamed

    with pytest.warns(DeprecationWarning, match=r"prtkit\.bakes\.load_bake moved to prtkit\.kinds\.registry"):
        assert old.load_bake is load_bake
    with pytest.warns(DeprecationWarning, match="prtkit.scale.stream"):
        assert old.bake_streamed is bake_streamed


@pytest.mark.parametrize("name", sorted(old.MOVED))
def test_every_old_name_resolves(name):
    with pytest.warns(DeprecationWarning):
        obj = getattr(old, name)
    assert getattr(importlib.import_module(old.MOVED[name]), name) is obj


def test_an_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        old.nothing_here  # noqa: B018


def test_every_old_module_path_imports_its_new_module():
    # A fresh interpreter: the alias acts at import time, which this process may have done already.
    code = (
        "import warnings, importlib, prtkit.bakes as b\n"
        "for old, new in b.MODULES.items():\n"
        "    with warnings.catch_warnings(record=True) as w:\n"
        "        warnings.simplefilter('always')\n"
        "        m = importlib.import_module('prtkit.bakes.' + old)\n"
        "    assert m.__name__ == new, (old, m.__name__)\n"
        "    assert any(issubclass(x.category, DeprecationWarning) and new in str(x.message) for x in w), (old, w)\n"
        "print(len(b.MODULES))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert int(r.stdout) == len(old.MODULES) >= 20


def test_importing_the_package_itself_is_quiet():
    r = subprocess.run(
        [sys.executable, "-W", "error::DeprecationWarning", "-c", "import prtkit.bakes"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 0, r.stderr
