"""An installed wheel works outside the checkout: the viewer, the HDRIs and a mesh ship as package data.

The wheel is built from this tree and installed (without its dependencies) into
a fresh virtual environment; the dependencies come from the test's own
environment through a ``.pth`` line, so nothing is downloaded.  Then, from an
empty folder: ``prtkit`` imports from the venv's site-packages (not from
src/), ``prtkit view --no-open`` serves the built page, ``prtkit compress``
measures its error under the bundled HDRIs, and the README's quick start (its
```sh block, parsed from README.md, so an edit that breaks it fails here) runs
line by line as a shell runs it, ``prtkit`` being the venv's.
"""

from __future__ import annotations

import os
import re
import signal
import site
import subprocess
import sys
import urllib.request
import venv
from pathlib import Path

import pytest

import children

ROOT = Path(__file__).resolve().parents[1]
VIEWER = ROOT / "src" / "prtkit" / "data" / "viewer" / "index.html"

pytestmark = pytest.mark.skipif(not VIEWER.is_file(), reason="the viewer is not built (make test builds it first)")


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    wheels = tmp / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", str(ROOT), "-w", str(wheels)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = wheels.glob("prtkit-*.whl")
    env_dir = tmp / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], capture_output=True, text=True
    ).stdout.strip()
    # The dependencies of this environment, after the venv's own site-packages (so prtkit comes from the wheel).
    (Path(purelib) / "deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", purelib, str(wheel)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    work = tmp / "elsewhere"
    work.mkdir()
    return env_dir, work


def _run(env_dir, work, *args, **kw):
    return subprocess.run(
        [env_dir / "bin" / "python", *args], cwd=work, capture_output=True, text=True, timeout=300, **kw
    )


def test_wheel_holds_the_viewer_the_hdris_and_the_mesh(installed):
    env_dir, work = installed
    r = _run(
        env_dir,
        work,
        "-c",
        "import prtkit, prtkit.resources as r; print(prtkit.__file__); print(r.viewer_dist()); "
        "print(','.join(r.bundled_hdris())); print(r.bundled_meshes()['bunny_5k'])",
    )
    assert r.returncode == 0, r.stderr
    where, dist, hdris, mesh = r.stdout.split("\n")[:4]
    assert "site-packages" in where and str(ROOT / "src") not in where
    assert (Path(dist) / "index.html").is_file() and "site-packages" in dist
    assert set(hdris.split(",")) >= {"venice_sunset_512", "lebombo_512"}
    assert "site-packages" in mesh and Path(mesh).is_file()


def test_installed_view_serves_the_page_and_compress_uses_the_bundled_lights(installed, tmp_path):
    env_dir, work = installed
    bake = work / "ball.npz"
    assert (
        _run(
            env_dir,
            work,
            "-m",
            "prtkit",
            "bake",
            "bunny",  # the bundled mesh, by name
            "-o",
            bake,
            "--mode",
            "unshadowed",
            "--order",
            "2",
            "--quiet",
        ).returncode
        == 0
    )
    env = {k: v for k, v in os.environ.items() if k != "PRTKIT_VIEWER_DIST"}
    proc = children.start(  # SIGINT at its default wherever pytest was started; killed when the test ends
        [env_dir / "bin" / "python", "-m", "prtkit", "view", bake, "--port", "0", "--no-open"],
        cwd=work,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        url = proc.stdout.readline().strip()
        assert url.startswith("http://127.0.0.1:"), proc.stderr.read() if proc.poll() is not None else url
        base = url.split("/?")[0]
        page = urllib.request.urlopen(base + "/", timeout=30).read()
        assert page == VIEWER.read_bytes()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
    assert proc.returncode == 0
    r = _run(env_dir, work, "-m", "prtkit", "compress", bake, "-o", work / "small.npz", "--clusters", "4", "--pca", "2")
    assert r.returncode == 0, r.stderr
    assert "test lights (bundled HDRIs" in r.stderr


def quick_start_commands() -> list[str]:
    """The commands of README.md's quick start: the lines of the first ```sh block of its "## Quick start"
    section, without blank lines and comments."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "\n## Quick start\n" in text, "README.md has no '## Quick start' section"
    section = text.split("\n## Quick start\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"^```sh\n(.*?)^```", section, re.S | re.M)
    assert blocks, "README.md's quick start has no ```sh block"
    lines = [ln.strip() for ln in blocks[0].splitlines()]
    return [ln for ln in lines if ln and not ln.startswith("#")]


def test_the_readme_quick_start_runs_with_the_installed_wheel(installed, tmp_path):
    """Every command of the quick start, in order, from an empty folder outside the checkout: exit 0, and
    each output it names (-o) written."""
    env_dir, _ = installed
    commands = quick_start_commands()
    assert len(commands) >= 3 and all(c.startswith("prtkit ") for c in commands), commands
    shim = env_dir / "bin" / "prtkit"  # the console script of an installed wheel: this venv's prtkit
    if not shim.exists():
        shim.write_text(f'#!/bin/sh\nexec "{env_dir / "bin" / "python"}" -m prtkit "$@"\n')
        shim.chmod(0o755)
    here = tmp_path / "quick start"
    here.mkdir()
    drop = ("PRTKIT_VIEWER_DIST", "PYTHONPATH", "VIRTUAL_ENV")
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env["PATH"] = f"{env_dir / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    for command in commands:
        r = subprocess.run(["bash", "-c", command], cwd=here, env=env, capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"README quick start: `{command}` exited {r.returncode}: {r.stderr[-3000:]}"
        for out in re.findall(r"(?:^|\s)-o\s+(\S+)", command):
            assert (here / out).is_file() and (here / out).stat().st_size > 0, f"`{command}` wrote no {out}"
    assert not any(str(ROOT) in p.read_text(errors="replace") for p in here.glob("*.json"))
