"""``prtkit view`` with no bake (docs/viewer.md, "Running it"): the server opens the page's empty state.

The page itself (``model=`` empty: it waits for a dropped or picked bake) is viewer/src/core/bake_files.ts,
tested in the browser by test_viewer_drop.py; here the server and the CLI, against conftest's stand-in dist.
"""

from __future__ import annotations

import http.client
import json
import os
import signal
import subprocess
import sys

import pytest

import children
from prtkit.cli import main as cli_main
from prtkit.cli import viewer_server as vs
from prtkit.resources import hdri_dir

HDRI = hdri_dir() / "venice_sunset_512.exr"
PRTKIT = [sys.executable, "-m", "prtkit"]


def request(port: int, path: str, method: str = "GET"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.request(method, path)
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, dict(r.getheaders()), body


def test_server_without_a_bake_serves_the_empty_page(fake_dist):
    with vs.ViewerServer(None, None, port=0, dist=fake_dist) as srv:
        srv.start()
        p = srv.port
        assert srv.page_url() == f"http://127.0.0.1:{p}/?model="
        st, _, body = request(p, "/")
        assert st == 200 and b"stand-in" in body
        assert request(p, "/data/model.glb")[0] == 404
        assert request(p, "/data/model.glb", method="HEAD")[0] == 404
        names = [e["name"] for e in json.loads(request(p, "/env/index.json")[2])["environments"]]
        assert "venice_sunset_512" in names  # the bundled HDRIs are still there to pick


def test_server_without_a_bake_keeps_the_light(tmp_path, fake_dist):
    light = tmp_path / "l.json"
    assert cli_main(["light", "--constant", "1,1,1", "--order", "3", "-o", str(light), "-q"]) == 0
    with vs.ViewerServer(None, light, port=0, dist=fake_dist) as srv:
        srv.start()
        assert srv.page_url().endswith("/?model=&light=data/light.json")
        assert request(srv.port, "/data/light.json")[2] == light.read_bytes()
    with vs.ViewerServer(None, HDRI, port=0, dist=fake_dist) as srv:
        srv.start()
        assert srv.page_url().endswith("/?model=&env=user")
        assert request(srv.port, "/data/env.exr")[2] == HDRI.read_bytes()
        assert request(srv.port, "/data/model.glb")[0] == 404


def start_view(args, fake_dist) -> tuple[subprocess.Popen, str]:
    proc = children.start(
        PRTKIT + ["view", *args, "--port", "0", "--no-open"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, vs.DIST_ENV: str(fake_dist)},
    )
    line = proc.stdout.readline().strip()  # the URL, printed once the server listens
    if not line.startswith("http://127.0.0.1:"):
        proc.kill()
        raise AssertionError(f"prtkit view printed {line!r}; stderr: {proc.stderr.read()}")
    return proc, line


def stop(proc: subprocess.Popen, sig: int) -> tuple[int, str]:
    proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=children.DEADLINE_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return proc.returncode, err


@pytest.mark.parametrize("light", (None, HDRI))
def test_cli_without_a_bake_serves_until_sigterm(fake_dist, light):
    proc, url = start_view([] if light is None else ["--light", str(light)], fake_dist)
    try:
        assert url.endswith("/?model=" if light is None else "/?model=&env=user"), url
        port = int(url.split(":")[2].split("/")[0])
        assert request(port, "/")[0] == 200
        assert request(port, "/data/model.glb")[0] == 404
        if light is not None:
            assert request(port, "/data/env.exr")[2] == HDRI.read_bytes()
    finally:
        rc, err = stop(proc, signal.SIGTERM)
    assert rc == 0, err
    assert "no bake" in err and err.strip().endswith("prtkit view: stopped") and "Traceback" not in err


@pytest.mark.parametrize(
    "args, message",
    [
        (["--light", "nope.exr"], "nope.exr"),
        (["--light", "{bad}"], "bad.json"),
        (["--scene", "m.ply"], "--scene"),
    ],
)
def test_cli_without_a_bake_still_checks_the_light(tmp_path, fake_dist, monkeypatch, capsys, args, message):
    monkeypatch.setenv(vs.DIST_ENV, str(fake_dist))
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.json").write_text("{not json")
    args = [a.format(bad=tmp_path / "bad.json") for a in args]
    assert cli_main(["view", *args, "--no-open"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("prtkit: error: ") and message in err[0], err
