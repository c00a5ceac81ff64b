"""The API reference (make docs) builds from the docstrings, and the package says it is typed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_api_reference_builds_with_every_package(tmp_path):
    out = tmp_path / "api"
    subprocess.run(
        [sys.executable, "-m", "pdoc", "--docformat", "numpy", "--output-directory", str(out), "prtkit"],
        check=True,
        capture_output=True,
        timeout=300,
    )
    for pkg in ("sh", "lights", "transfer", "relight", "compress", "kinds", "scale", "runtimes", "wavelet"):
        page = out / "prtkit" / f"{pkg}.html"
        assert page.is_file(), f"no API page for prtkit.{pkg}"
    bakes = (out / "prtkit" / "bakes.html").read_text(encoding="utf-8")
    assert "bake_mesh" in bakes and "relight_bake" in bakes


def test_package_is_marked_typed():
    import prtkit

    assert (Path(prtkit.__file__).parent / "py.typed").is_file()
