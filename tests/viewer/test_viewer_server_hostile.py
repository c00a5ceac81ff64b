"""Hostile requests to the ``prtkit view`` server (issue 13, "Values"; docs/viewer.md "The server").

Raw sockets against an in-process :class:`prtkit.cli.viewer_server.ViewerServer` on a stand-in
viewer folder: no response (status line, headers or body) shows an absolute server path
whatever is sent (long segments, URLs over 8 KB, NUL and control characters, odd methods and
versions, HTTP/0.9 lines, absurd Range and Content-Length headers, a body on GET, a broken
environment map, a bake deleted while served), and a half-sent request (slowloris) is closed
after ``request_timeout`` seconds while other clients are served.
"""

from __future__ import annotations

import select
import socket
import time
from pathlib import Path

import pytest

import prtkit
from prtkit.cli import viewer_server as vs
from prtkit.resources import hdri_dir
from small_bakes import small_bake


@pytest.fixture
def fake_dist(fake_dist):
    """conftest's stand-in dist, with a symlink loop in it: resolving it must not be a 500."""
    (fake_dist / "loop").symlink_to(fake_dist / "loop")
    return fake_dist


def raw(port: int, data: bytes, timeout: float = 5.0) -> bytes:
    """Send ``data`` on a fresh connection and read until the server closes it (a hang fails the test)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        try:
            s.sendall(data)
        except (BrokenPipeError, ConnectionResetError):
            pass
        out = b""
        try:
            while chunk := s.recv(65536):
                out += chunk
        except ConnectionResetError:
            pass
    return out


def status_of(response: bytes) -> int | None:
    return int(response.split(b" ", 2)[1]) if response.startswith(b"HTTP/") else None


def closed(s: socket.socket) -> bool:
    """True if the server has closed ``s`` (readable and at EOF or reset) right now."""
    if not select.select([s], [], [], 0)[0]:
        return False
    try:
        return s.recv(65536) == b""
    except ConnectionResetError:
        return True


def battery(port: int) -> list[tuple[str, bytes, int | None]]:
    """(name, request bytes, expected status; None: any, or none at all)."""
    host = f"Host: 127.0.0.1:{port}\r\n".encode()

    def get(target: bytes, extra: bytes = b"", version: bytes = b"HTTP/1.1") -> bytes:
        return b"GET " + target + b" " + version + b"\r\n" + host + extra + b"\r\n"

    return [
        ("segment of 256", get(b"/" + b"a" * 256), 404),
        ("segment of 300 under assets", get(b"/assets/" + b"a" * 300), 404),
        ("long middle segment", get(b"/a/" + b"b" * 1000 + b"/c.js"), 404),
        ("long hdri name", get(b"/hdri/" + b"a" * 300 + b".exr"), 404),
        ("long env name", get(b"/env/" + b"a" * 300 + b"/sh.json?order=3"), 404),
        ("long data name", get(b"/data/" + b"a" * 300), 404),
        ("many segments", get(b"/" + b"a/" * 3000), 404),
        ("percent-encoded long segment", get(b"/" + b"%61" * 300), 404),
        ("symlink loop", get(b"/loop"), 404),
        ("loop below", get(b"/loop/x"), 404),
        ("file as a folder", get(b"/index.html/x"), 404),
        ("url over 8 KB (query)", get(b"/?" + b"q" * 9000), 414),
        ("url over 8 KB (path)", get(b"/" + b"a" * 9000), 414),
        ("url over 64 KB", get(b"/" + b"a" * 70000), 414),
        ("NUL encoded", get(b"/index.html%00"), 403),
        ("NUL raw", get(b"/index\x00.html"), None),
        ("control characters", get(b"/%01%02%1b[31m%7f"), 404),
        ("raw control characters", get(b"/\x01\x02\x1b[31m"), None),
        ("invalid utf-8", get(b"/%ff%fe%ed%a0%80"), 404),
        ("raw 8-bit bytes", get(b"/\xff\xfe"), 404),
        ("NUL in a header", get(b"/", b"X-Odd: a\x00b\x01\r\n"), 200),
        ("odd method", b"FOO / HTTP/1.1\r\n" + host + b"\r\n", 501),
        ("lower-case get", b"get / HTTP/1.1\r\n" + host + b"\r\n", 501),
        ("PROPFIND", b"PROPFIND / HTTP/1.1\r\n" + host + b"\r\n", 501),
        ("CONNECT", b"CONNECT 127.0.0.1:22 HTTP/1.1\r\n" + host + b"\r\n", 501),
        ("POST with a body", b"POST / HTTP/1.1\r\n" + host + b"Content-Length: 5\r\n\r\nhello", 405),
        ("DELETE", b"DELETE /index.html HTTP/1.1\r\n" + host + b"\r\n", 405),
        ("TRACE", b"TRACE / HTTP/1.1\r\n" + host + b"\r\n", 501),
        ("method only", b"GET\r\n\r\n", 400),
        ("empty line", b"\r\n", None),
        ("garbage", b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03" + bytes(range(256)), 400),
        ("HTTP/0.9 line", b"GET /\r\n\r\n", 403),  # read as HTTP/1.0 (headers too): no Host
        ("HTTP/0.9 with a host", b"GET /index.html\r\n" + host + b"\r\n", 200),
        ("HTTP/0.9 POST", b"POST /\r\n", 400),
        ("version 9.9", get(b"/", version=b"HTTP/9.9"), 505),
        ("bad version", get(b"/", version=b"HTTP/1.1.1"), 400),
        ("not a version", get(b"/", version=b"FOO"), 400),
        ("four words", b"GET / HTTP/1.1 x\r\n" + host + b"\r\n", 400),
        ("absolute-form target", get(f"http://127.0.0.1:{port}/".encode()), 403),
        ("asterisk target", get(b"*"), 403),
        ("no Host", b"GET / HTTP/1.1\r\n\r\n", 403),
        ("huge Host", b"GET / HTTP/1.1\r\nHost: " + b"h" * 60000 + b"\r\n\r\n", 403),
        ("header line over 64 KB", get(b"/", b"X-Big: " + b"x" * 70000 + b"\r\n"), 431),
        ("too many headers", get(b"/", b"X-A: b\r\n" * 150), 431),
        ("absurd Range", get(b"/", b"Range: bytes=99999999999999999999999-0\r\n"), 200),
        ("negative Range", get(b"/data/model.glb", b"Range: bytes=-1--5,x\r\n"), 200),
        ("absurd Content-Length", get(b"/", b"Content-Length: 99999999999999999999999999\r\n"), 200),
        ("negative Content-Length", get(b"/", b"Content-Length: -1\r\n"), 200),
        ("body on GET", get(b"/", b"Content-Length: 11\r\n") + b"hello world", 200),
        ("chunked body on GET", get(b"/", b"Transfer-Encoding: chunked\r\n") + b"5\r\nhello\r\n0\r\n\r\n", 200),
        ("Expect 100-continue", get(b"/", b"Expect: 100-continue\r\nContent-Length: 3\r\n") + b"abc", 200),
        ("bare LF lines", b"GET / HTTP/1.1\n" + host.replace(b"\r\n", b"\n") + b"\n", 200),
        ("fragment and query", get(b"/index.html?x=%00#/../../etc/passwd"), 200),
        ("sh order huge", get(b"/env/nope/sh.json?order=" + b"9" * 5000), 404),
    ]


def server_paths(tmp_path: Path, fake_dist: Path) -> list[bytes]:
    """Absolute folders that must never reach a client."""
    paths = {tmp_path, fake_dist, tmp_path.resolve(), Path(prtkit.__file__).resolve().parent, hdri_dir().resolve()}
    return [str(p).encode() for p in paths]


def test_hostile_requests_never_show_a_server_path(tmp_path, fake_dist, monkeypatch):
    monkeypatch.setattr(vs.ViewerServer, "request_timeout", 2.0)  # an incomplete request must not hang raw()
    bake = small_bake(tmp_path / "model.glb")
    leaks = server_paths(tmp_path, fake_dist)
    with vs.ViewerServer(bake, None, port=0, dist=fake_dist) as srv:
        srv.start()
        for name, data, expected in battery(srv.port):
            resp = raw(srv.port, data)
            for p in leaks:
                assert p not in resp, (name, p, resp[:300])
            assert b"Traceback" not in resp and b"Errno" not in resp, (name, resp[:300])
            if expected is not None:
                assert status_of(resp) == expected, (name, resp[:300])
        # Still serving, byte for byte.
        assert raw(srv.port, f"GET / HTTP/1.0\r\nHost: 127.0.0.1:{srv.port}\r\n\r\n".encode()).endswith(
            b"<!doctype html><title>stand-in</title>"
        )


def test_failures_behind_a_route_show_base_names_only(tmp_path, fake_dist, capsys):
    """A broken environment map (500) and a bake deleted while served (404): no folder in the
    response, the full message on the terminal."""
    sub = tmp_path / "deep" / "folder"
    sub.mkdir(parents=True)
    broken = sub / "broken.exr"
    broken.write_bytes(b"v/\x031 this is not an EXR " * 20)
    bake = small_bake(sub / "model.glb")
    leaks = server_paths(tmp_path, fake_dist)
    with vs.ViewerServer(bake, broken, port=0, dist=fake_dist) as srv:
        srv.start()
        host = f"Host: 127.0.0.1:{srv.port}\r\n".encode()
        for target in (b"/env/user/pixels.f32", b"/env/user/sh.json?order=3"):
            resp = raw(srv.port, b"GET " + target + b" HTTP/1.1\r\n" + host + b"\r\n")
            assert status_of(resp) == 500, resp[:300]
            assert b"broken.exr" in resp and not any(p in resp for p in leaks), resp
        assert status_of(raw(srv.port, b"GET /data/env.exr HTTP/1.1\r\n" + host + b"\r\n")) == 200  # as is
        bake.unlink()
        resp = raw(srv.port, b"GET /data/model.glb HTTP/1.1\r\n" + host + b"\r\n")
        assert status_of(resp) == 404 and not any(p in resp for p in leaks), resp
    err = capsys.readouterr().err
    assert str(broken) in err and str(bake) in err and "Traceback" not in err
    assert all(line.startswith("prtkit view: ") for line in err.splitlines()), err


def test_half_sent_requests_are_closed_while_others_are_served(tmp_path, fake_dist, monkeypatch):
    monkeypatch.setattr(vs.ViewerServer, "request_timeout", 2.0)
    with vs.ViewerServer(small_bake(tmp_path / "m.glb"), None, port=0, dist=fake_dist) as srv:
        srv.start()
        t0 = time.monotonic()
        idle = socket.create_connection(("127.0.0.1", srv.port), timeout=5)  # connects, sends nothing
        half = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
        half.sendall(b"GET /index.html HT")  # part of the request line
        heads = socket.create_connection(("127.0.0.1", srv.port), timeout=5)
        heads.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\nX-A: b\r\n".encode())  # no blank line
        # Meanwhile another client is served at once.
        resp = raw(srv.port, f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\n\r\n".encode())
        assert status_of(resp) == 200 and time.monotonic() - t0 < 1.5
        assert not any(closed(s) for s in (idle, half, heads))  # not before their time
        for s in (idle, half, heads):
            assert s.recv(65536) == b""  # closed by the server (a hang raises TimeoutError after 5 s)
            s.close()
        assert 1.9 < time.monotonic() - t0 < 4.0


def test_a_trickled_request_is_closed_at_its_deadline(tmp_path, fake_dist, monkeypatch):
    """Slowloris: a byte every 50 ms never lets one read wait long, yet the connection is
    closed ``request_timeout`` after it opened, not kept while the bytes keep coming."""
    monkeypatch.setattr(vs.ViewerServer, "request_timeout", 0.5)
    with vs.ViewerServer(small_bake(tmp_path / "m.glb"), None, port=0, dist=fake_dist) as srv:
        srv.start()
        head = f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\n".encode() + b"X-Slow: aaaaaaaa\r\n" * 100
        with socket.create_connection(("127.0.0.1", srv.port), timeout=5) as s:
            t0 = time.monotonic()
            gone = None
            for i in range(len(head)):
                try:
                    s.send(head[i : i + 1])
                except (BrokenPipeError, ConnectionResetError):
                    gone = time.monotonic() - t0
                    break
                if closed(s):
                    gone = time.monotonic() - t0
                    break
                time.sleep(0.05)
                assert time.monotonic() - t0 < 4.0, "still open while trickling"
        assert gone is not None and 0.4 < gone < 2.0, gone
        # A slow but timely client is still served.
        with socket.create_connection(("127.0.0.1", srv.port), timeout=5) as s:
            req = f"GET /assets/app.js HTTP/1.1\r\nHost: 127.0.0.1:{srv.port}\r\n\r\n".encode()
            for part in (req[:10], req[10:30], req[30:]):
                s.sendall(part)
                time.sleep(0.1)
            resp = b""
            while chunk := s.recv(65536):
                resp += chunk
        assert status_of(resp) == 200 and resp.endswith(b"console.log('hi')")


def test_defaults():
    assert vs.ViewerServer.request_timeout == 10.0 and vs.ViewerServer.max_request_line == 8192
