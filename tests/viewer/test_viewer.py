"""The web viewer (docs/viewer.md): prtkit view's server, its CLI, the JS SH rotation, and the page in a real browser.

* Server and CLI tests need neither a browser nor the built viewer (they
  serve a stand-in dist folder).
* test_js_sh_rotation_glossy_factors_and_cpca_match_python runs ``node --test viewer/tests/``
  against vectors freshly written by tools/make_sh_vectors.py, tools/make_cpca_vectors.py and
  write_glossy_vectors.
* test_viewer_in_browser bakes a small bunny, starts ``prtkit view`` (and a
  few in-process servers), drives headless Chromium (SwiftShader) with
  viewer/tests/e2e.mjs and compares its screenshots with ``prtkit render``
  of the same camera and light, for a diffuse, a glossy and two CPCA-compressed bakes (8 and 32 bits,
  drawn from the compressed form with prt_cpca.vert).  Skipped only when /usr/bin/chromium or
  the built viewer (src/prtkit/data/viewer) is missing (``make test`` builds it first).
"""

from __future__ import annotations

import functools
import http.client
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

import children
from prtkit.cli import main as cli_main
from prtkit.cli import viewer_server as vs
from prtkit.resources import data_dir, hdri_dir
from small_bakes import OCTAHEDRON_FACES, OCTAHEDRON_VERTICES, small_bake

ROOT = Path(__file__).resolve().parents[2]
VIEWER = ROOT / "viewer"
DIST = data_dir("viewer")  # where make builds the viewer: package data found by prtkit.resources
CHROMIUM = Path("/usr/bin/chromium")
HDRI = hdri_dir() / "venice_sunset_512.exr"
BUNNY = ROOT / "assets" / "meshes" / "bunny.ply"
PRTKIT = [sys.executable, "-m", "prtkit"]
NODE = shutil.which("node")

#: Screenshot vs prtkit render, over the object's pixels (8-bit display values).
MEAN_TOL = 3.0
P99_TOL = 20.0
#: The glossy bake of the browser test, its camera yaws/pitches and exposure.
GLOSSY_LOBE = "phong:8"
GLOSSY_CAMERAS = [(-30, 10), (30, 10)]
GLOSSY_SUN = "0.5,0.5,1"
GLOSSY_EXPOSURE = {"sun": -2.0, "env": -1.5}  # no clamped highlights
#: Highlight position (brightest spot of the blurred image), viewer vs prtkit render, in pixels.
HIGHLIGHT_TOL_PX = 4.0
#: The CPCA-compressed bakes of the browser test: name -> (bits, file suffix; .npz is converted by the server).
COMPRESSED = {"cpca8": (8, ".npz"), "cpca32": (32, ".glb")}
CPCA_CLUSTERS, CPCA_PCA = 16, 4


# ------------------------------------------------------------------ helpers


def small_glossy_bake(path: Path, order: int = 3, channels: int = 1, material=None) -> Path:
    """A tiny octahedron glossy bake (random transfer matrices), written with save_glb or save_npz;
    ``material`` overrides fields of the stored glossy material (to make unusable ones)."""
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.sh.model import Bake
    from prtkit.transfer import GlossyMaterial

    v, f = OCTAHEDRON_VERTICES, OCTAHEDRON_FACES
    n2 = order * order
    t = np.random.default_rng(1).uniform(-0.2, 0.2, (6, channels, n2, n2)).astype(np.float32)
    meta = {
        "source": "octahedron",
        "frame": "global",
        "material": GlossyMaterial("blinn", 24, 0.25, (0.5, 0.4, 0.3)).to_meta(),
    }
    save_bake(path, Bake(v, v.copy(), f, t, order, "shadowed", {"shadowed": t}, meta))
    if material:  # prtkit refuses to write a bad material: patch the written .glb's extras
        import pygltflib

        gltf = pygltflib.GLTF2().load(str(path))
        gltf.meshes[0].extras["prtkit"]["meta"]["material"].update(material)
        path.write_bytes(b"".join(gltf.save_to_bytes()))
    return path


def small_compressed_bake(path: Path, bits: int = 8, patch=None, glossy: bool = False):
    """A tiny octahedron bake (diffuse, or glossy matrices) CPCA-compressed (K 2, M 3), written with save_bake
    (.npz or .glb); ``patch`` updates the written .glb's extras.prtkit.compression (to make unusable ones).
    Returns the CompressedTransfer."""
    from prtkit.compress import compress_transfer
    from prtkit.kinds.registry import load_bake, save_bake
    from prtkit.kinds.sh.model import Bake

    dense_path = path.with_name(path.stem + "_dense.glb")
    dense = load_bake(small_glossy_bake(dense_path) if glossy else small_bake(dense_path, order=3, channels=3))
    ct = compress_transfer(dense.transfer, 2, 3, bits=bits)
    save_bake(
        path,
        Bake(
            dense.positions,
            dense.normals,
            dense.faces,
            ct.decompress(),
            dense.order,
            dense.mode,
            {dense.mode: ct.decompress()},
            dense.meta,
            dense.convention,
            ct,
        ),
    )
    if patch:
        import pygltflib

        gltf = pygltflib.GLTF2().load(str(path))
        gltf.meshes[0].extras["prtkit"]["compression"].update(patch)
        path.write_bytes(b"".join(gltf.save_to_bytes()))
    return ct


def request(port: int, path: str, method: str = "GET", host: str | None = None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest(method, path, skip_host=True, skip_accept_encoding=True)
    c.putheader("Host", host or f"127.0.0.1:{port}")
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, dict(r.getheaders()), body


# ------------------------------------------------------------------ server


def test_server_serves_exactly_its_files(tmp_path, fake_dist):
    from prtkit.lights import load_environment, project_environment

    bake = small_bake(tmp_path / "model.glb")
    with vs.ViewerServer(bake, HDRI, port=0, dist=fake_dist) as srv:
        srv.start()
        p = srv.port
        assert srv.page_url() == f"http://127.0.0.1:{p}/?model=data/model.glb&env=user"
        st, h, body = request(p, "/")
        assert st == 200 and b"stand-in" in body and h["Content-Type"].startswith("text/html")
        st, h, body = request(p, "/assets/app.js")
        assert st == 200 and h["Content-Type"].startswith("text/javascript")
        st, h, body = request(p, "/data/model.glb")
        assert st == 200 and body == bake.read_bytes() and h["Content-Type"] == "model/gltf-binary"
        assert request(p, "/data/env.exr")[2] == HDRI.read_bytes()
        assert request(p, "/hdri/lebombo_512.exr")[0] == 200
        assert request(p, "/data/light.json")[0] == 404  # no light JSON was given
        idx = json.loads(request(p, "/env/index.json")[2])
        names = [e["name"] for e in idx["environments"]]
        assert names[0] == "user" and {"lebombo_512", "studio_small_03_512", "venice_sunset_512"} <= set(names)
        # The SH light is prtkit.lights.project_environment's, bit for bit (floats round-trip through JSON).
        st, _, body = request(p, "/env/user/sh.json?order=3")
        doc = json.loads(body)
        env = load_environment(HDRI)
        assert st == 200 and doc["order"] == 3 and doc["convention"].startswith("prtkit-sh-v1")
        np.testing.assert_array_equal(np.array(doc["coefficients"]), project_environment(env, 3))
        st, _, body = request(p, "/env/lebombo_512/pixels.f32")
        w, hgt, ch = np.frombuffer(body[4:16], "<u4")
        assert st == 200 and body[:4] == b"PRTE" and (w, hgt, ch) == (512, 256, 3)
        lebombo = load_environment(hdri_dir() / "lebombo_512.exr")
        np.testing.assert_array_equal(np.frombuffer(body[16:], "<f4").reshape(256, 512, 3), lebombo.pixels)
        assert request(p, "/env/user/sh.json?order=99")[0] == 400
        assert request(p, "/env/user/sh.json?order=x")[0] == 400
        assert request(p, "/env/nope/sh.json?order=3")[0] == 404
        assert request(p, "/env/user/other")[0] == 404
        assert request(p, "/nothing.html")[0] == 404
        assert request(p, "/data/model.glb", method="HEAD")[0] == 200
        assert request(p, "/data/model.glb", method="POST")[0] == 405
        # DNS rebinding guard: only this server's loopback Host is answered.
        assert request(p, "/", host="evil.example:80")[0] == 403
        assert request(p, "/", host=f"localhost:{p}")[0] == 200


TRAVERSALS = [
    "/../secret.txt",
    "/../../etc/passwd",
    "/assets/../../secret.txt",
    "/%2e%2e/secret.txt",
    "/%2E%2E/%2E%2E/etc/passwd",
    "/.%2e/secret.txt",
    "/%2e./secret.txt",
    "/assets/..%2f..%2fsecret.txt",
    "/assets/%2e%2e%2f%2e%2e%2fsecret.txt",
    "/%252e%252e/secret.txt",
    "/%25252e%25252e%25252fsecret.txt",
    "/hdri/..%2f..%2f..%2fpyproject.toml",
    "/hdri/../../pyproject.toml",
    "/data/..%2fsecret.txt",
    "/data/../secret.txt",
    "/env/..%2f..%2fsecret.txt/sh.json",
    "/..\\secret.txt",
    "/assets/%5c..%5csecret.txt",
    "/index.html%00.png",
    "//etc/passwd",
    "/%2fetc%2fpasswd",
    "/assets/%2fetc%2fpasswd",
    "secret.txt",
]


@pytest.mark.parametrize("path", TRAVERSALS)
def test_server_refuses_paths_outside_what_it_serves(tmp_path, fake_dist, path):
    bake = small_bake(tmp_path / "model.glb")
    with vs.ViewerServer(bake, None, port=0, dist=fake_dist) as srv:
        srv.start()
        st, _, body = request(srv.port, path)
    assert st in (400, 403, 404), (path, st)
    assert b"not for the browser" not in body and b"root:" not in body and b"[project]" not in body


def test_server_symlink_out_of_dist_is_not_followed(tmp_path, fake_dist):
    (fake_dist / "assets" / "leak.txt").symlink_to(tmp_path / "secret.txt")
    with vs.ViewerServer(small_bake(tmp_path / "m.glb"), None, port=0, dist=fake_dist) as srv:
        srv.start()
        assert request(srv.port, "/assets/leak.txt")[0] == 404


def test_server_light_json_and_npz(tmp_path, fake_dist):
    from prtkit.kinds.registry import load_bake
    from prtkit.kinds.sh.npz import save_npz

    light = tmp_path / "l.json"
    assert cli_main(["light", "--constant", "1,1,1", "--order", "3", "-o", str(light)]) == 0
    glb = small_bake(tmp_path / "m.glb")
    npz = tmp_path / "m.npz"
    save_npz(npz, load_bake(glb))
    with vs.ViewerServer(npz, light, port=0, dist=fake_dist) as srv:
        srv.start()
        assert srv.page_url().endswith("?model=data/model.glb&light=data/light.json")
        assert request(srv.port, "/data/light.json")[2] == light.read_bytes()
        st, _, body = request(srv.port, "/data/model.glb")
        assert st == 200 and body[:4] == b"glTF"  # the .npz converted in memory
        assert request(srv.port, "/data/env.exr")[0] == 404


def test_server_converts_a_glossy_npz(tmp_path, fake_dist):
    """A glossy .npz is served as the .glb the page reads: the material in extras, matrices as VEC4s."""
    import pygltflib

    from prtkit.kinds.registry import load_bake

    npz = small_glossy_bake(tmp_path / "g.npz", order=3, channels=3)
    with vs.ViewerServer(npz, None, port=0, dist=fake_dist) as srv:
        srv.start()
        st, _, body = request(srv.port, "/data/model.glb")
    assert st == 200 and body[:4] == b"glTF"
    (tmp_path / "served.glb").write_bytes(body)
    extras = pygltflib.GLTF2().load(str(tmp_path / "served.glb")).meshes[0].extras["prtkit"]
    assert extras["meta"]["material"]["lobe"] == "blinn" and extras["meta"]["material"]["exponent"] == 24
    assert len(extras["sets"]["shadowed"]) == -(-3 * 81 // 4)  # 3 channels x 9 x 9, 4 per VEC4
    back, orig = load_bake(tmp_path / "served.glb"), load_bake(npz)
    np.testing.assert_array_equal(back.transfer, orig.transfer)
    np.testing.assert_array_equal(back.normals, orig.normals)


def test_server_serves_a_compressed_npz_compressed(tmp_path, fake_dist):
    """A CPCA .npz is served as the compressed .glb (cluster + stored weights, cluster tables), not as
    decompressed vectors: the page draws it from the compressed form."""
    import pygltflib

    from prtkit.kinds.registry import load_bake

    ct = small_compressed_bake(tmp_path / "c.npz", bits=8)
    with vs.ViewerServer(tmp_path / "c.npz", None, port=0, dist=fake_dist) as srv:
        srv.start()
        st, _, body = request(srv.port, "/data/model.glb")
    assert st == 200 and body[:4] == b"glTF"
    (tmp_path / "served.glb").write_bytes(body)
    gltf = pygltflib.GLTF2().load(str(tmp_path / "served.glb"))
    extras = gltf.meshes[0].extras["prtkit"]
    attrs = {k for k, v in vars(gltf.meshes[0].primitives[0].attributes).items() if v is not None}
    comp = extras["compression"]
    assert comp["clusters"] == ct.n_clusters and comp["pca"] == 3 and comp["bits"] == 8, comp
    assert {"_prtcluster", "_prtw0"} <= attrs and not any(a.startswith("_prt0") for a in attrs), attrs
    assert gltf.accessors[gltf.meshes[0].primitives[0].attributes._prtw0].componentType == 5126  # FLOAT: q itself
    back = load_bake(tmp_path / "served.glb").compressed
    np.testing.assert_array_equal(back.labels, ct.labels)
    np.testing.assert_array_equal(back.weights, ct.weights)
    np.testing.assert_array_equal(back.means, ct.means)
    np.testing.assert_array_equal(back.bases, ct.bases)
    np.testing.assert_array_equal(back.weight_scale, ct.weight_scale)


def test_find_dist_error_says_how_to_build(tmp_path, monkeypatch):
    monkeypatch.setenv(vs.DIST_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(vs.PrtkitError, match=r"run make demo or cd viewer && npm ci && npm run build"):
        vs.find_dist()


# ------------------------------------------------------------------ CLI


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.glb"], "missing.glb: no such file"),
        (["{bake}", "--port", "http"], "--port: expected an integer in 0..65535"),
        (["{bake}", "--port", "70000"], "--port: expected an integer in 0..65535"),
        (["{bake}", "--light", "nope.exr"], "nope.exr"),
        (["{bake}", "--light", "{light2}"], "light has order 2 but the bake has order 3"),
        (["{mesh}"], "the viewer shows .glb (or .npz) bakes"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, fake_dist, monkeypatch, capsys, args, message):
    monkeypatch.setenv(vs.DIST_ENV, str(fake_dist))
    monkeypatch.chdir(tmp_path)
    bake = small_bake(tmp_path / "b.glb")
    light2 = tmp_path / "l2.json"
    assert cli_main(["light", "--constant", "1,1,1", "--order", "2", "-o", str(light2), "-q"]) == 0
    (tmp_path / "m.ply").write_text("ply\n")
    capsys.readouterr()
    args = [a.format(bake=bake, light2=light2, mesh=tmp_path / "m.ply") for a in args]
    assert cli_main(["view", *args, "--no-open"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prtkit: error: ") and message in err[0], err


def test_cli_not_built(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv(vs.DIST_ENV, str(tmp_path / "dist"))
    assert cli_main(["view", str(small_bake(tmp_path / "b.glb")), "--no-open"]) == 2
    err = capsys.readouterr().err
    assert "the web viewer is not built" in err and "run make demo or cd viewer && npm ci && npm run build" in err


def test_cli_port_in_use(tmp_path, fake_dist, monkeypatch, capsys):
    monkeypatch.setenv(vs.DIST_ENV, str(fake_dist))
    bake = small_bake(tmp_path / "b.glb")
    with vs.ViewerServer(bake, None, port=0, dist=fake_dist) as busy:
        assert cli_main(["view", str(bake), "--port", str(busy.port), "--no-open"]) == 2
    assert "cannot listen on 127.0.0.1" in capsys.readouterr().err


def start_view(args, env=None) -> tuple[subprocess.Popen, str]:
    """Run prtkit view in a subprocess (killed when the test ends); returns (process, the URL it printed)."""
    proc = children.start(
        PRTKIT + ["view", *args, "--port", "0", "--no-open"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **(env or {})},
    )
    line = proc.stdout.readline().strip()
    if not line.startswith("http://127.0.0.1:"):
        proc.kill()
        raise AssertionError(f"prtkit view printed {line!r}; stderr: {proc.stderr.read()}")
    return proc, line


def stop_view(proc: subprocess.Popen) -> tuple[int, str]:
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, err


def test_cli_serves_then_stops_cleanly_on_ctrl_c(tmp_path, fake_dist):
    bake = small_bake(tmp_path / "b.glb")
    proc, url = start_view([str(bake), "--light", str(HDRI)], {vs.DIST_ENV: str(fake_dist)})
    try:
        assert url.endswith("/?model=data/model.glb&env=user")
        port = int(url.split(":")[2].split("/")[0])
        assert request(port, "/")[0] == 200
        assert request(port, "/data/model.glb")[2] == bake.read_bytes()
    finally:
        rc, err = stop_view(proc)
    assert rc == 0, err
    assert "press Ctrl-C to stop" in err and err.strip().endswith("prtkit view: stopped") and "Traceback" not in err


def test_cli_warns_but_serves_a_non_prt_gltf(tmp_path, fake_dist):
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"definitely not glTF")
    proc, _ = start_view([str(bad)], {vs.DIST_ENV: str(fake_dist)})
    rc, err = stop_view(proc)
    assert rc == 0 and "prtkit: warning: " in err and "the page will show this error" in err


# ------------------------------------------------------------------ JS SH rotation


GLOSSY_VECTORS = VIEWER / "tests" / "glossy_vectors.json"


def write_glossy_vectors(path: Path) -> None:
    """Vectors for viewer/tests/glossy.test.mjs: GlossyMaterial's lobe and diffuse factors (phong and blinn,
    exponents 0 to 1e6, orders 1..8) and material blocks from_meta refuses.  The committed copy is

        .venv/bin/python -c "import sys; sys.path.insert(0, 'tests'); import test_viewer as t; \
            t.write_glossy_vectors(t.GLOSSY_VECTORS)"
    """
    from prtkit.transfer import GlossyMaterial

    # sh.phong rebuilds its 2048-node rule per non-integer exponent (~1 s, 48 times): once here, the same bits.
    nodes = functools.cache(np.polynomial.legendre.leggauss)
    cases = []
    with mock.patch.object(np.polynomial.legendre, "leggauss", lambda n: tuple(a.copy() for a in nodes(n))):
        for lobe in ("phong", "blinn"):
            for e in (0, 0.5, 1, 2.5, 4, 8, 16, 33.3, 64, 65, 100, 256.5, 1000, 4000, 1e6):
                for order in (1, 3, 4, 5, 6, 8):
                    meta = {
                        "type": "glossy",
                        "lobe": lobe,
                        "exponent": e,
                        "diffuse": 0.25 if order % 2 else [0.1, 0.2, 0.3],
                        "specular": [0.5, 0.4, 0.3],
                    }
                    m = GlossyMaterial.from_meta(meta)
                    cases.append(
                        {
                            "meta": meta,
                            "order": order,
                            "phong_exponent": m.phong_exponent,
                            "lobe_factors": m.lobe_factors(order).tolist(),
                            "diffuse_factors": m.diffuse_factors(order).tolist(),
                            "diffuse": list(m.diffuse),
                            "specular": list(m.specular),
                        }
                    )
    good = {"type": "glossy", "lobe": "phong", "exponent": 8, "diffuse": 0.5, "specular": 0.5}
    refused = [
        {**good, "type": "diffuse"},
        {**good, "lobe": "ward"},
        {**good, "exponent": -1},
        {**good, "exponent": 2e6},
        {**good, "diffuse": [1.5, 0, 0]},
        {**good, "specular": [0.1, 0.2]},
        {k: v for k, v in good.items() if k != "specular"},
        "glossy",
        None,
    ]
    for meta in refused:
        with pytest.raises(ValueError):
            GlossyMaterial.from_meta(meta)
    path.write_text(json.dumps({"cases": cases, "refused": refused}, indent=None) + "\n")


@pytest.mark.skipif(NODE is None, reason="node is not installed (the viewer needs Node 20)")
def test_js_sh_rotation_glossy_factors_and_cpca_match_python(tmp_path):
    vectors, glossy, cpca = tmp_path / "vectors.json", tmp_path / "glossy.json", tmp_path / "cpca.json"
    for tool, out in (("make_sh_vectors.py", vectors), ("make_cpca_vectors.py", cpca)):
        subprocess.run([sys.executable, str(ROOT / "tools" / tool), "-o", str(out)], check=True, capture_output=True)
    write_glossy_vectors(glossy)
    r = subprocess.run(
        [NODE, "--test", "viewer/tests/"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env={
            **os.environ,
            "PRTKIT_SH_VECTORS": str(vectors),
            "PRTKIT_GLOSSY_VECTORS": str(glossy),
            "PRTKIT_CPCA_VECTORS": str(cpca),
        },
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "# fail 0" in r.stdout and "# pass 10" in r.stdout, r.stdout[-2000:]


# ------------------------------------------------------------------ in the browser


def _flags(options: dict) -> list[str]:
    """``{"rays": "16"}`` -> ``["--rays", "16"]``."""
    return [w for k, v in options.items() for w in (f"--{k}", v)]


def _object_depth(bake_path, camera_arg: str, size: int):
    """(window depth (size, size), camera) of a diffuse bake's mesh, from prtkit's offscreen renderer
    without MSAA; depth < 1 marks the object's pixels."""
    from prtkit.cli._args import parse_camera
    from prtkit.kinds.registry import load_bake
    from prtkit.runtimes import gl as render

    bake = load_bake(bake_path)
    yaw, pitch, dist = parse_camera(camera_arg)
    cam = render.orbit_camera(bake.positions, size, size, yaw, pitch, dist)
    light = np.zeros((bake.order**2, 3))
    with render.OffscreenRenderer(size, size, samples=1) as r:
        _, depth = r.render(r.mesh(bake.positions, bake.faces, bake.transfer), light, cam, depth=True)
    return depth, cam


def _object_mask(bake_path, camera_arg: str, size: int) -> np.ndarray:
    """Pixels covered by the mesh (window depth < 1)."""
    return _object_depth(bake_path, camera_arg, size)[0] < 1.0


def _surface_point(pixel, depth: np.ndarray, cam) -> np.ndarray:
    """The world point seen at image pixel (x, y) (row 0 at the top), unprojected through cam's matrices."""
    x, y = int(pixel[0]), int(pixel[1])
    ndc = np.array([2 * (x + 0.5) / cam.width - 1, 1 - 2 * (y + 0.5) / cam.height, 2 * depth[y, x] - 1, 1])
    w = np.linalg.inv(cam.view_projection) @ ndc
    return w[:3] / w[3]


def _diff_stats(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> dict:
    d = np.abs(a.astype(np.int16) - b.astype(np.int16))
    obj = d[mask]
    out = {
        "mean": float(obj.mean()),
        "p99": float(np.percentile(obj, 99)),
        "max": int(obj.max()),
        "pixels": int(mask.sum()),
    }
    if (~mask).any():
        bg = d[~mask]
        out.update(bg_mean=float(bg.mean()), bg_p99=float(np.percentile(bg, 99)))
    return out


def _highlight(img: np.ndarray, mask: np.ndarray, sigma: float = 8.0) -> np.ndarray:
    """Image position (x, y) of the highlight: the brightest object pixel of the image blurred over the
    object (Gaussian, ``sigma`` px).  The single brightest pixel jumps between near ties on the bunny's
    bumpy surface; the blurred maximum finds the bright region and moves smoothly with the camera."""
    from scipy.ndimage import gaussian_filter

    lum = img.astype(float).mean(2) * mask
    blurred = gaussian_filter(lum, sigma) / np.maximum(gaussian_filter(mask.astype(float), sigma), 1e-3)
    y, x = np.unravel_index(np.argmax(np.where(mask, blurred, -1.0)), mask.shape)
    return np.array([float(x), float(y)])


def _read_png(path) -> np.ndarray:
    import imageio.v3 as iio

    return np.asarray(iio.imread(path))[..., :3]


@pytest.mark.skipif(
    not CHROMIUM.exists() or not (DIST / "index.html").is_file(),
    reason="needs /usr/bin/chromium and the built viewer (cd viewer && npm ci && npm run build)",
)
def test_viewer_in_browser(tmp_path):
    assert NODE is not None, "node is needed for the browser test"
    assert (VIEWER / "node_modules" / "playwright-core").is_dir(), "viewer/node_modules is missing: cd viewer && npm ci"
    from prtkit.kinds.registry import load_bake
    from prtkit.runtimes import gl as render

    t_start = time.monotonic()
    size = 256
    bake = tmp_path / "bunny.glb"
    # Every prtkit command runs by its entry point in this process (the same parse and code as python -m prtkit,
    # without a process start-up and its imports, 1-3 s each, 19 times).
    diffuse = {"mode": "interreflected", "order": "4", "rays": "16", "channels": "3"}
    assert cli_main(["bake", str(BUNNY), "-o", str(bake), *_flags(diffuse), "--store-all", "-q"]) == 0
    # CPCA-compressed copies of the diffuse bake (its interreflected mode), drawn from the compressed form.
    compressed = {name: tmp_path / f"{name}{suffix}" for name, (_, suffix) in COMPRESSED.items()}
    for name, (bits, _) in COMPRESSED.items():
        cpca = {"clusters": str(CPCA_CLUSTERS), "pca": str(CPCA_PCA), "bits": str(bits)}
        assert cli_main(["compress", str(bake), "-o", str(compressed[name]), *_flags(cpca), "--quiet"]) == 0
    # A glossy bake (transfer matrices, docs/glossy.md) as .npz, which the server converts to .glb in memory.
    glossy = tmp_path / "glossy.npz"
    lobe = {"material": "glossy", "mode": "shadowed", "order": "4", "rays": "16", "lobe": GLOSSY_LOBE}
    lobe.update(diffuse="0.3", specular="0.6")
    assert cli_main(["bake", str(BUNNY), "-o", str(glossy), *_flags(lobe), "--quiet"]) == 0
    sun, glossy_sun = tmp_path / "sun.json", tmp_path / "glossy_sun.json"
    for path, direction in ((sun, "1,0,0"), (glossy_sun, GLOSSY_SUN)):
        assert cli_main(["light", "--sun", direction, "--intensity", "0.8", "--order", "4", "-o", str(path), "-q"]) == 0
    broken = {
        "garbage": tmp_path / "garbage.glb",
        "truncated": tmp_path / "truncated.glb",
        "not_prt": tmp_path / "plain.glb",
        "bad_lobe": tmp_path / "bad_lobe.glb",
        "bad_cpca": tmp_path / "bad_cpca.glb",
        "cpca_glossy": tmp_path / "cpca_glossy.glb",
    }
    small_glossy_bake(broken["bad_lobe"], material={"lobe": "ward"})
    small_compressed_bake(broken["bad_cpca"], patch={"means": 999})  # a cluster table that is not there
    small_compressed_bake(broken["cpca_glossy"], glossy=True)  # compressed matrices: not drawn compressed
    broken["garbage"].write_bytes(b"this is not a glTF file\n" * 20)
    broken["truncated"].write_bytes(bake.read_bytes()[:5000])
    import trimesh

    broken["not_prt"].write_bytes(trimesh.creation.box().export(file_type="glb"))

    # Exposures below 0 keep most of the bunny under the tone map's clamp, where differences would hide.
    cases = {
        "env_default": {"camera": "30,15", "exposure": -1},
        "env_rotated": {"camera": "30,15", "rot": [60, 20, 0], "exposure": -0.5, "set": "shadowed"},
        "bundled": {"env": "lebombo_512", "set": "interreflected", "exposure": -1},
        "sun": {"camera": "0,0", "bg": "0,0,0", "set": "unshadowed"},
        "glossy": {
            "cameras": GLOSSY_CAMERAS,
            "bg": "0,0,0",
            "sun_exposure": GLOSSY_EXPOSURE["sun"],
            "env": "venice_sunset_512",
            "env_exposure": GLOSSY_EXPOSURE["env"],
        },
        "compressed": {"camera": "30,15", "exposure": -1, "rot": [60, 20, 0]},
    }
    out = tmp_path / "shots"
    out.mkdir()
    # References from prtkit render.
    refs = {
        "env_default": ["--light", str(HDRI), "--camera=30,15", "--exposure=-1"],
        "env_rotated": [
            "--light",
            str(HDRI),
            "--camera=30,15",
            "--rotate-light=60,20,0",
            "--exposure=-0.5",
            "--set",
            "shadowed",
        ],
        "bundled": ["--light", str(hdri_dir() / "lebombo_512.exr"), "--camera=30,15", "--exposure=-1"],
        "sun_0": ["--light", str(sun), "--camera=0,0", "--background", "0,0,0", "--set", "unshadowed"],
        "sun_180": [
            "--light",
            str(sun),
            "--camera=0,0",
            "--background",
            "0,0,0",
            "--set",
            "unshadowed",
            "--rotate-light=180,0,0",
        ],
    }
    for ab, (yaw, pitch) in zip("ab", GLOSSY_CAMERAS):
        for light_name, light in (("sun", glossy_sun), ("env", HDRI)):
            refs[f"glossy_{light_name}_{ab}"] = [
                str(glossy),
                "--light",
                str(light),
                f"--camera={yaw},{pitch}",
                "--background",
                "0,0,0",
                f"--exposure={GLOSSY_EXPOSURE[light_name]}",
            ]
    for name, path in compressed.items():
        refs[f"{name}_default"] = [str(path), "--light", str(HDRI), "--camera=30,15", "--exposure=-1"]
        refs[f"{name}_rotated"] = refs[f"{name}_default"] + ["--rotate-light=60,20,0"]
    for k, a in refs.items():
        on = [] if k.startswith(("glossy", "cpca")) else [str(bake)]
        assert cli_main(["render", *on, *a, "--size", f"{size}x{size}", "-q", "-o", str(out / f"ref_{k}.png")]) == 0, k

    main_proc, main_url = start_view([str(bake), "--light", str(HDRI)])
    servers = [vs.ViewerServer(bake, sun, port=0).start(), vs.ViewerServer(glossy, glossy_sun, port=0).start()]
    cpca_servers = {name: vs.ViewerServer(p, HDRI, port=0).start() for name, p in compressed.items()}
    servers += list(cpca_servers.values())
    broken_servers = {k: vs.ViewerServer(p, HDRI, port=0).start() for k, p in broken.items()}
    servers += list(broken_servers.values())
    try:
        config = {
            "chromium": str(CHROMIUM),
            "out": str(out),
            "size": f"{size}x{size}",
            "env": main_url.split("/?")[0],
            "sun": servers[0].origin,
            "glossy": servers[1].origin,
            "compressed": {k: s.origin for k, s in cpca_servers.items()},
            "broken": {k: s.origin for k, s in broken_servers.items()},
            "cases": cases,
        }
        (tmp_path / "e2e.json").write_text(json.dumps(config))
        r = subprocess.run(
            [NODE, str(VIEWER / "tests" / "e2e.mjs"), str(tmp_path / "e2e.json")],
            cwd=VIEWER,
            capture_output=True,
            text=True,
            timeout=150,
        )
    finally:
        for s in servers:
            s.close()
        rc, err = stop_view(main_proc)
    assert r.returncode == 0, f"e2e.mjs failed:\n{r.stdout[-3000:]}\n{r.stderr[-4000:]}"
    assert rc == 0, err
    results = json.loads((out / "results.json").read_text())

    # (1) Screenshots against prtkit render, over the object's pixels.
    # (The glossy bake has the same mesh, so the diffuse bake gives its masks too.)
    glossy_cams = [f"{y},{p}" for y, p in GLOSSY_CAMERAS]
    depths = {c: _object_depth(bake, c, size) for c in ["30,15", "0,0", *glossy_cams]}
    masks = {c: d < 1.0 for c, (d, _) in depths.items()}
    report = {}
    for name, cam in [
        ("env_default", "30,15"),
        ("env_rotated", "30,15"),
        ("bundled", "30,15"),
        ("sun_0", "0,0"),
        ("sun_180", "0,0"),
        *[(f"glossy_{lt}_{ab}", c) for ab, c in zip("ab", glossy_cams) for lt in ("sun", "env")],
        *[(f"{n}_{v}", "30,15") for n in COMPRESSED for v in ("default", "rotated")],
    ]:
        shot, ref = _read_png(out / f"{name}.png"), _read_png(out / f"ref_{name}.png")
        assert shot.shape == ref.shape == (size, size, 3), (name, shot.shape, ref.shape)
        report[name] = _diff_stats(shot, ref, masks[cam])
    summary = "; ".join(
        f"{k}: mean {v['mean']:.2f}, p99 {v['p99']:.0f}, max {v['max']}"
        + (f", background mean {v['bg_mean']:.2f}" if "bg_mean" in v else "")
        for k, v in report.items()
    )
    print(f"\nviewer vs prtkit render (8-bit, object pixels): {summary}")
    for name, st in report.items():
        assert st["mean"] < MEAN_TOL and st["p99"] < P99_TOL, f"{name}: {st} (all: {summary}); shots in {out}"
        if "bg_mean" in st and name.startswith(("env", "bundled", "cpca")):
            assert st["bg_mean"] < MEAN_TOL and st["bg_p99"] < P99_TOL, f"{name} background: {st}"
    # The URL parameters give the same frame as the page API.
    d = np.abs(_read_png(out / "env_rotated_url.png").astype(int) - _read_png(out / "env_rotated.png").astype(int))
    assert d.max() <= 1, f"URL-parameter view differs from the API view by up to {d.max()}"

    # (2) Sun from +X, seen from +Z: the right half (+X) is lit; turned by yaw 180 the left half is.
    mask = masks["0,0"]
    cols = np.nonzero(mask.any(0))[0]
    mid = (cols.min() + cols.max()) // 2
    left, right = mask.copy(), mask.copy()
    left[:, mid:] = False
    right[:, :mid] = False

    def brightness(img, m):
        return float(img.astype(float).mean(2)[m].mean())

    s0, s180 = _read_png(out / "sun_0.png"), _read_png(out / "sun_180.png")
    b = {k: (brightness(img, left), brightness(img, right)) for k, img in (("sun_0", s0), ("sun_180", s180))}
    print(f"sun brightness (left half, right half): {b}")
    # (The bunny is no sphere: its head and chest on the left catch some +X light through the order-4 SH
    # blur, so the halves differ by ~1.5x rather than light/dark; the swap is what is tested.)
    r0, r180 = b["sun_0"][1] / b["sun_0"][0], b["sun_180"][1] / b["sun_180"][0]
    assert r0 > 1.25, f"sun from +X should light the right half more: (left, right) = {b}"
    assert r180 < 0.8, f"turned by yaw 180 the left half should be the brighter: (left, right) = {b}"
    assert r0 / r180 > 2, f"the lit side should swap: (left, right) = {b}"

    # (2b) Glossy: the highlight moves over the surface as the camera orbits, the same way in both renderers.
    st = results["state_glossy"]
    assert st["material"]["lobe"] == GLOSSY_LOBE.split(":")[0] and st["order"] == 4, st
    assert "glossy " + GLOSSY_LOBE in results["info_glossy"], results["info_glossy"]
    hl = {
        f"{p}{ab}": _highlight(_read_png(out / f"{p}glossy_sun_{ab}.png"), masks[c])
        for p in ("", "ref_")
        for ab, c in zip("ab", glossy_cams)
    }
    # Where on the mesh the highlight is: a fixed surface point would also move on screen as the camera
    # orbits, so the test is that the highlight's *surface point* moves (from the chest toward the haunch).
    surf = {k: _surface_point(v, *depths[glossy_cams["ab".index(k[-1])]]) for k, v in hl.items()}
    radius = float(render.bounding_sphere(load_bake(bake).positions)[1])
    print(
        "glossy highlight (x, y): "
        + ", ".join(f"{k} {v.astype(int).tolist()}" for k, v in hl.items())
        + f"; moved over the surface by {np.linalg.norm(surf['b'] - surf['a']) / radius:.2f} (viewer), "
        f"{np.linalg.norm(surf['ref_b'] - surf['ref_a']) / radius:.2f} (prtkit render) bounding radii"
    )
    for ab in "ab":
        assert np.linalg.norm(hl[ab] - hl["ref_" + ab]) < HIGHLIGHT_TOL_PX, f"highlight at {ab}: {hl}"
    assert np.linalg.norm((hl["b"] - hl["a"]) - (hl["ref_b"] - hl["ref_a"])) < HIGHLIGHT_TOL_PX, hl
    for p in ("", "ref_"):
        moved = np.linalg.norm(surf[p + "b"] - surf[p + "a"]) / radius
        assert moved > 0.3, f"the highlight should move over the surface with the camera ({p or 'viewer'}): {surf}"

    # (2c) The compressed bakes were drawn from their compressed form (prt_cpca.vert), K, M and bits shown.
    for name, (bits, _) in COMPRESSED.items():
        st = results[f"state_{name}"]
        assert st["compression"] == {
            "method": "cpca",
            "clusters": CPCA_CLUSTERS,
            "pca": CPCA_PCA,
            "bits": bits,
            "set": "interreflected",
        }, st
        assert st["set"] == "interreflected" and st["sets"] == ["interreflected"], st
        info = results[f"info_{name}"]
        assert f"compressed: CPCA K {CPCA_CLUSTERS}, M {CPCA_PCA}, {bits}-bit" in info, info

    # (3) Unusable files give a readable message.
    errors = results["errors"]
    assert "is not a readable glTF file" in errors["garbage"], errors
    assert "is not a readable glTF file" in errors["truncated"], errors
    assert "holds no PRT data" in errors["not_prt"] and "prtkit bake" in errors["not_prt"], errors
    assert "unusable prtkit metadata" in errors["bad_lobe"] and '"ward"' in errors["bad_lobe"], errors
    assert "unusable prtkit metadata" in errors["bad_cpca"] and "accessor means" in errors["bad_cpca"], errors
    assert "compressed glossy bake" in errors["cpca_glossy"], errors
    assert "fps" in results["fps_text"], results["fps_text"]
    # Not asserted (a loaded machine would make it flaky); about 15-25 s on 2 cores.
    print(f"browser test: {time.monotonic() - t_start:.1f} s (e2e.mjs {results['timings']['total_ms'] / 1000:.1f} s)")
