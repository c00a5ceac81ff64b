"""Every command x every bake kind: each cell is accepted (exit 0, an output) or refused in one line naming the kind.

The nine files are small bakes written by the CLI itself, once per session (an icosphere of 162 vertices,
16 rays, order 3): an SH diffuse .glb, an SH glossy .glb (transfer matrices), a CPCA-compressed .npz, a
wavelet .npz, a texture .glb, an LDPRT .glb and a dynamic scene .glb (``prtkit animate -o X.glb``)
a probe grid .npz (``prtkit bake --probes``) and a glossy wavelet .npz (``--basis wavelet --material glossy``).

The contract (docs/architecture.md, "Bake kinds"): a command a kind can do exits 0 with a non-empty
output (``info --json``: JSON whose "file" is the input; ``view``: it serves the bake, then stops cleanly
on SIGTERM); a command it cannot do exits 2 with exactly one ``prtkit: error:`` line on stderr that names
the input file and what it is (the kind's label; for the SH variants "glossy bake" or "compressed"), with
no traceback and nothing written.  The registry (``prtkit.kinds.kind_of``) names each file's kind and
refuses lights in one line.
"""

from __future__ import annotations

import json
import os
import selectors
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from meshes import grid_plane, icosphere
from prtkit.errors import InputError
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.resources import VIEWER_DIST_ENV, hdri_dir

ORDER = 3
TIMEOUT = 120  # seconds for one prtkit run (they take about one)
HDRI = hdri_dir() / "studio_small_03_512.exr"
FAST = ["--order", ORDER, "--rays", 16, "--seed", 0, "--threads", 1, "--quiet"]
ANIMATE = ["--order", ORDER, "--spheres", 1, "--rays", 16, "--mode", "unshadowed", "--frames", 2, "--fps", 2]

#: file key -> (file name, the registry's kind, what a refusal of it names)
FILES = {
    "sh": ("sh.glb", "sh", "SH bake"),
    "glossy": ("glossy.glb", "sh", "glossy bake"),
    "cpca": ("cpca.npz", "sh", "compressed"),
    "wavelet": ("wavelet.npz", "wavelet", "wavelet bake"),
    "texture": ("texture.glb", "texture", "texture bake"),
    "ldprt": ("ldprt.glb", "ldprt", "LDPRT bake"),
    "dynamic": ("dynamic.glb", "dynamic", "dynamic scene"),
    "probes": ("probes.npz", "probes", "probe grid"),
    "wavelet_glossy": ("wglossy.npz", "wavelet_glossy", "glossy wavelet bake"),
}

#: command -> the files it accepts; it refuses the others.
ACCEPTS = {
    "info": set(FILES),
    "relight": set(FILES) - {"dynamic"},
    "render": set(FILES) - {"dynamic", "probes"},
    "view": set(FILES),
    "compress": {"sh", "glossy", "wavelet_glossy"},  # a CPCA bake: "is already compressed; compress the original bake"
    "ldprt": {"sh", "cpca"},  # a glossy bake: "a glossy bake (transfer matrices) cannot be fitted ..."
}
CELLS = [pytest.param(c, k, id=f"{c}-{k}") for c in ACCEPTS for k in FILES]


def prtkit(*args, env: dict | None = None) -> subprocess.CompletedProcess:
    """``python -m prtkit ARGS`` in a child (killed after TIMEOUT), stdout and stderr as text."""
    return subprocess.run(
        [sys.executable, "-m", "prtkit", *[str(a) for a in args]],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        env={**os.environ, **(env or {})},
    )


def said(r: subprocess.CompletedProcess) -> str:
    """Exit status and the first and last lines of stderr, for an assertion message."""
    lines = r.stderr.splitlines() or [""]
    return f"exit {r.returncode}; stderr first line {lines[0]!r}, last line {lines[-1]!r}"


def _scene_glb(path: Path) -> None:
    """A floor and a ball moving over it (two keys): the input of ``prtkit animate``."""
    plane, ball = grid_plane(6, 4.0), icosphere(1, 0.5)
    specs = [
        NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
        NodeSpec("ball", ball.positions, ball.faces, color=(1, 0.6, 0.3), translation=(-1, 1, 0),
                 times=np.array([0.0, 1.0]), translations=[[-1, 1, 0], [0.3, 1, 0.4]]),
    ]  # fmt: skip
    path.write_bytes(scene_glb(specs))


class Files:
    """The session's files, each written by the CLI on first use (a broken writer fails only its own cells)."""

    def __init__(self, folder: Path):
        self.d = folder
        self.built: dict[str, Path] = {}
        self.failed: dict[str, str] = {}

    def __getitem__(self, key: str) -> Path:
        if key in self.failed:
            pytest.fail(self.failed[key])
        if key not in self.built:
            out, args = self._recipe(key)
            r = prtkit(*args, "-o", out)
            if r.returncode != 0 or not out.is_file():
                self.failed[key] = f"writing the {key} file failed: {said(r)}"
                pytest.fail(self.failed[key])
            self.built[key] = out
        return self.built[key]

    def _recipe(self, key: str) -> tuple[Path, list]:
        d = self.d
        if key == "light":
            return d / "light.json", ["light", HDRI, "--order", ORDER, "-q"]
        if key == "wavelet_light":
            return d / "wavelet_light.npz", ["light", HDRI, "--basis", "wavelet", "--cube-size", 8, "-q"]
        out = d / FILES[key][0]
        mesh = d / "ico.ply"
        if not mesh.exists():
            trimesh.creation.icosphere(subdivisions=2).export(mesh)
        recipes = {
            "sh": lambda: ["bake", mesh, "--mode", "shadowed", *FAST],
            "glossy": lambda: ["bake", mesh, "--material", "glossy", "--lobe", "phong:8", "--mode", "shadowed", *FAST],
            "cpca": lambda: ["compress", self["sh"], "--clusters", 4, "--pca", 2, "--quiet"],
            "wavelet": lambda: ["bake", mesh, "--basis", "wavelet", "--cube-size", 8, "--mode", "shadowed", "--quiet"],
            "texture": lambda: ["bake", mesh, "--texture", 32, *FAST],
            "ldprt": lambda: ["ldprt", self["sh"], "--lobes", 1, "--quiet"],
            "probes": lambda: ["bake", mesh, "--probes", "2,2,2", *FAST],
            "wavelet_glossy": lambda: [
                "bake",
                mesh,
                "--basis",
                "wavelet",
                "--cube-size",
                8,
                "--material",
                "glossy",
                "--lobe",
                "phong:8",
                "--brdf-terms",
                2,
                "--mode",
                "shadowed",
                "--quiet",
            ],
            "dynamic": lambda: ["animate", d / "scene.glb", "--light", self["light"], *ANIMATE, "--no-local-lights"],
        }
        if key == "dynamic" and not (d / "scene.glb").exists():
            _scene_glb(d / "scene.glb")
        return out, recipes[key]()

    def light_for(self, key: str) -> Path:
        """The light a command gets for file ``key``: the HDRI itself for the wavelet bake, else the SH JSON."""
        return HDRI if key in ("wavelet", "wavelet_glossy") else self["light"]


@pytest.fixture(scope="session")
def files(tmp_path_factory) -> Files:
    return Files(tmp_path_factory.mktemp("kinds"))


@pytest.fixture(scope="session")
def viewer_env(tmp_path_factory) -> dict:
    """A stand-in for the built viewer (the checks and the server need index.html, not the real page)."""
    d = tmp_path_factory.mktemp("dist")
    (d / "assets").mkdir()
    (d / "index.html").write_text("<!doctype html><title>stand-in</title>")
    (d / "assets" / "app.js").write_text("console.log('hi')")
    return {VIEWER_DIST_ENV: str(d)}


@pytest.fixture(scope="session")
def no_gl() -> str | None:
    """Why there is no offscreen OpenGL here (EGL), or None when there is."""
    from prtkit.runtimes.gl import OffscreenRenderer  # a broken import fails the render cells, never skips them

    try:
        with OffscreenRenderer(16, 16, samples=1):
            pass
    except Exception as exc:  # no EGL / no GL driver on this machine
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return None


def command_args(command: str, src: Path, key: str, files: Files, out: Path) -> list:
    light = ["--light", files.light_for(key)]
    if command == "info":
        return ["info", src, "--json"]
    if command == "relight":
        return [
            "relight",
            src,
            *light,
            *(["--view", "0,0,3"] if key in ("glossy", "wavelet_glossy") else []),
            "-q",
            "-o",
            out,
        ]
    if command == "render":
        return ["render", src, *light, "--size", "64x64", "--samples", 1, "-q", "-o", out]
    if command == "compress":
        return ["compress", src, "--clusters", 2, "--pca", 2, "--quiet", "-o", out]
    if command == "ldprt":
        return ["ldprt", src, "--lobes", 1, "--quiet", "-o", out]
    raise AssertionError(command)


def output_name(command: str, key: str) -> str:
    if command == "relight":
        # a texture bake relights to a lightmap, a probe grid to the incident SH per probe
        return {"texture": "out.png", "probes": "out.npz"}.get(key, "out.ply")
    return {"render": "out.png", "compress": "out.npz", "ldprt": "out.npz"}.get(command, "none")


def run_view(src: Path, light: Path, env: dict) -> tuple[subprocess.CompletedProcess, bytes | None]:
    """``prtkit view`` on a free port: the served model's bytes once it prints its URL (then SIGTERM), or None
    when it exits first.  The child never outlives this call."""
    cmd = [sys.executable, "-m", "prtkit", "view", str(src), "--light", str(light), "--port", "0", "--no-open"]
    proc = children.start(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **env})
    body = None
    try:
        with selectors.DefaultSelector() as sel:
            sel.register(proc.stdout, selectors.EVENT_READ)
            line = proc.stdout.readline() if sel.select(timeout=TIMEOUT) else ""
        if line.startswith("http://127.0.0.1:"):
            port = int(line.split(":")[2].split("/")[0])
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/data/model.glb", timeout=60) as resp:
                body = resp.read()
            proc.send_signal(signal.SIGTERM)  # the server's normal end: exit 0
        out, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return subprocess.CompletedProcess(cmd, proc.returncode, line + out, err), body


def assert_accepted(r: subprocess.CompletedProcess, command: str, src: Path, out: Path, body) -> None:
    assert r.returncode == 0, f"{command} refused {src.name}: {said(r)}"
    assert "Traceback" not in r.stderr, r.stderr
    if command == "info":
        assert json.loads(r.stdout)["file"] == str(src), r.stdout
    elif command == "view":
        assert body, "prtkit view served an empty model"
    else:
        assert out.is_file() and out.stat().st_size > 0, f"{out.name} missing or empty; {said(r)}"


def assert_refused(r: subprocess.CompletedProcess, src: Path, names: str, folder: Path) -> None:
    lines = r.stderr.splitlines()
    assert r.returncode == 2, f"expected a refusal (exit 2): {said(r)}"
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1 and lines[0].startswith("prtkit: error: "), f"not one error line: {r.stderr!r}"
    assert str(src) in lines[0], f"the input {src} is not named: {lines[0]!r}"
    assert names in lines[0], f"{names!r} not named: {lines[0]!r}"
    assert not list(folder.iterdir()), f"left behind: {sorted(p.name for p in folder.iterdir())}"


@pytest.mark.parametrize(("command", "key"), CELLS)
def test_command_on_kind(command, key, files, viewer_env, no_gl, tmp_path):
    accepted = key in ACCEPTS[command]
    if command == "render" and accepted and no_gl:
        pytest.skip(f"no offscreen GL: {no_gl}")
    src = files[key]
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out, body = out_dir / output_name(command, key), None
    if command == "view":
        r, body = run_view(src, files.light_for(key), viewer_env)
    else:
        r = prtkit(*command_args(command, src, key, files, out))
    if accepted:
        assert_accepted(r, command, src, out, body)
    else:
        assert_refused(r, src, FILES[key][2], out_dir)


def test_registry_names_each_files_kind_and_refuses_lights(files):
    from prtkit.kinds import kind_of

    assert {key: kind_of(files[key]).name for key in FILES} == {key: kind for key, (_, kind, _) in FILES.items()}
    for light in (files["wavelet_light"], files["light"]):
        with pytest.raises(InputError) as e:
            kind_of(light)
        message = str(e.value)
        assert "\n" not in message and message.startswith(f"{light}: "), message
    with pytest.raises(InputError, match="wavelet light"):
        kind_of(files["wavelet_light"])
