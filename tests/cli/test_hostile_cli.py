"""Hostile use of the command line (issue 13): outputs, signals, option values.

Each defect has a test that fails without its fix:

* an output that is one of the command's inputs (same path, a hard link, a
  symlink, a file of a cube-face folder) is refused before any work and the
  input's bytes are unchanged;
* an output that exists and is not a regular file (FIFO, socket, character
  device) is refused and left as it was;
* SIGTERM exits 143 with one line ``prtkit: terminated``, SIGINT 130 with
  ``prtkit: interrupted``, at any moment (the imports included), and leave
  no output and no temporary file;
* a write that fails (a full disk) names the file the user asked for, and
  ``light`` leaves no JSON behind when its preview cannot be written;
* out-of-range option values are refused before any file is read.

References are independent of the code under test: file bytes before and
after, ``os.stat`` kinds, the exit statuses of POSIX shells (128 + signal),
the kernel's ``SigCgt`` mask in /proc for "handlers installed".
"""

from __future__ import annotations

import math
import os
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh

import children
from hostile import Result, assert_refused, run_prtkit, temp_leftovers
from prtkit import lights as L
from prtkit.cli import main
from prtkit.errors import OutputError
from prtkit.io.atomic import check_outputs, check_writable
from prtkit.io.images import write_image
from prtkit.lights.io import save_light

HDRI = Path(__file__).resolve().parents[2] / "src/prtkit/data/hdri/lebombo_512.exr"
BUNNY = Path(__file__).resolve().parents[2] / "assets/meshes/bunny.ply"


def cli(args, capsys) -> Result:
    """Run prtkit in-process; argparse's exits count as exit statuses."""
    try:
        rc = main([str(a) for a in args])
    except SystemExit as exc:
        rc = int(exc.code or 0)
    out, err = capsys.readouterr()
    return Result(rc, out, err)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A small mesh (OBJ and GLB), its bake (.npz and .glb), a light JSON and an environment map."""
    d = tmp_path_factory.mktemp("inputs")
    trimesh.creation.icosphere(1).export(d / "s.obj")
    trimesh.creation.icosphere(1).export(d / "s.glb")
    for name in ("b.npz", "b.glb"):
        assert main(["bake", str(d / "s.obj"), "-o", str(d / name), "--rays", "4", "--order", "2", "--quiet"]) == 0
    light = np.zeros((4, 3))
    light[0] = 2 * math.sqrt(math.pi)
    save_light(d / "l.json", light)
    (d / "e.exr").write_bytes(HDRI.read_bytes())
    write_image(d / "e.png", np.full((8, 16, 3), 0.5))
    return d


@pytest.fixture
def work(files, tmp_path):
    """Fresh copies of the inputs in an empty folder (so leftovers can be counted)."""
    for p in files.iterdir():
        (tmp_path / p.name).write_bytes(p.read_bytes())
    return tmp_path


def snapshot(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(Path(folder).iterdir()) if p.is_file()}


# ----------------------------------------------------------------- 1. output is an input


SAME_FILE = {
    "bake mesh": ["bake", "s.glb", "-o", "s.glb", "--rays", "4", "--order", "2"],
    "bake blocker": ["bake", "s.obj", "--blocker", "s.glb", "-o", "s.glb", "--rays", "4"],
    "bake hard link": ["bake", "s.glb", "-o", "hard.glb", "--rays", "4"],
    "bake symlink": ["bake", "s.glb", "-o", "soft.glb", "--rays", "4"],
    "compress": ["compress", "b.npz", "-o", "b.npz", "--clusters", "2", "--pca", "1"],
    "relight bake": ["relight", "b.npz", "--light", "l.json", "-o", "b.npz"],
    "relight glb": ["relight", "b.glb", "--light", "l.json", "-o", "b.glb"],
    "render light map": ["render", "b.npz", "--light", "e.exr", "-o", "e.exr"],
    "render compare": ["render", "--compare", "b.npz", "b.glb", "--light", "l.json", "-o", "b.glb"],
    "render face": ["render", "b.npz", "--light", "faces/{face}.exr", "-o", "faces/px.exr"],
    "light preview": ["light", "e.png", "--preview", "e.png"],
    "light json": ["light", "e.exr", "-o", "e.exr"],
    "light face folder": ["light", "faces", "-o", "faces/nz.exr"],
    "light twice": ["light", "e.exr", "-o", "p.png", "--preview", "p.png"],
}


@pytest.mark.parametrize("case", SAME_FILE)
def test_output_equal_to_an_input_is_refused_and_the_input_kept(work, capsys, monkeypatch, case):
    os.link(work / "s.glb", work / "hard.glb")
    os.symlink("s.glb", work / "soft.glb")
    (work / "faces").mkdir()
    for n in L.FACE_NAMES:
        write_image(work / "faces" / f"{n}.exr", np.ones((4, 4, 3), np.float32))
    before = snapshot(work), snapshot(work / "faces")
    monkeypatch.chdir(work)
    line = assert_refused(cli(SAME_FILE[case], capsys), work)
    assert (snapshot(work), snapshot(work / "faces")) == before  # every input byte for byte
    assert any(w in line for w in ("is the input", "named twice as an output", "same file as the output")), line


def test_check_outputs_unit(tmp_path):
    a = tmp_path / "a.bin"
    a.write_bytes(b"x")
    check_outputs([tmp_path / "new.bin", None], [a, None])  # a new file, a missing input: fine
    check_outputs([a], [tmp_path / "other.bin"])  # overwriting a plain file that is no input: fine
    with pytest.raises(OutputError, match="is the input"):
        check_outputs([tmp_path / "." / "a.bin"], [a])
    (tmp_path / "sub").mkdir()
    with pytest.raises(OutputError, match="same file as the output"):
        check_outputs([tmp_path / "x.png", tmp_path / "sub" / ".." / "x.png"], [])


# ------------------------------------------------------------------ 2. special files


def _special(tmp_path, kind) -> Path:
    p = tmp_path / f"out.{kind}.json"
    if kind == "fifo":
        os.mkfifo(p)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(p))
        s.close()
    else:  # a symlink to the null device: stat follows it to a character device
        os.symlink("/dev/null", p)
    return p


@pytest.mark.parametrize("kind", ["fifo", "socket", "devnull"])
def test_output_that_is_a_special_file_is_refused_and_kept(tmp_path, capsys, kind):
    p = _special(tmp_path, kind)
    mode = os.stat(p).st_mode
    r = cli(["light", "--constant", "1", "-o", p], capsys)
    assert_refused(
        r, message="it exists and is a " + {"fifo": "FIFO", "socket": "socket"}.get(kind, "character device")
    )
    assert os.stat(p).st_mode == mode and not stat.S_ISREG(os.stat(p).st_mode)
    assert os.path.exists("/dev/null") and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_check_writable_refuses_dev_null_without_touching_it():
    with pytest.raises(OutputError, match="character device"):
        check_writable("/dev/null")  # a check only: nothing is written


# ---------------------------------------------------------------------- 3. signals


def _wait_for_prtkit_handlers(proc, timeout=60.0) -> None:
    """Until the child's SIGTERM handler is installed (bit 15 of SigCgt in /proc): main() has begun."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "prtkit ended before it could be signalled"
        try:
            fields = dict(
                line.split(":", 1) for line in Path(f"/proc/{proc.pid}/status").read_text().splitlines() if ":" in line
            )
            if int(fields["SigCgt"], 16) & (1 << (signal.SIGTERM - 1)):
                return
        except (OSError, KeyError, ValueError):
            pass
        time.sleep(0.005)
    raise AssertionError("prtkit never installed its SIGTERM handler")


def _signalled(tmp_path, sig, delay) -> tuple[int, str]:
    out = tmp_path / "big.npz"
    # SIGINT and SIGTERM at their defaults in the child wherever pytest was started; killed when the test ends.
    proc = children.start(
        [*children.PRTKIT, "bake", BUNNY, "-o", out, "--rays", "100000", "--quiet"], stderr=subprocess.PIPE, text=True
    )
    _wait_for_prtkit_handlers(proc)
    time.sleep(delay)  # not a wait for a state: a moment after main() began, any of which must end the same way
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert not out.exists() and temp_leftovers(tmp_path) == [] and list(tmp_path.iterdir()) == []
    return proc.returncode, err


@pytest.mark.parametrize("sig,code,word", [(signal.SIGTERM, 143, "terminated"), (signal.SIGINT, 130, "interrupted")])
@pytest.mark.parametrize("delay", [0.0, 0.3, 2.0])  # while importing, loading, baking
def test_signal_at_any_moment_is_one_line_and_leaves_nothing(tmp_path, sig, code, word, delay):
    rc, err = _signalled(tmp_path, sig, delay)
    assert rc == code, err
    assert err.strip().splitlines() == [f"prtkit: {word}"], err


@pytest.mark.usefixtures("terminal_signals")  # SIGINT not ignored here, even in a run started in the background
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_that_breaks_an_import_still_exits_by_the_signal(monkeypatch, capsys, sig, code):
    import prtkit.cli

    def build_parser():  # an extension module interrupted half way raises ImportError, not the signal
        try:
            os.kill(os.getpid(), sig)
            time.sleep(5)
        except KeyboardInterrupt:
            raise ImportError("numpy.core._multiarray_umath failed to import") from None
        raise AssertionError("no signal arrived")

    monkeypatch.setattr(prtkit.cli, "build_parser", build_parser)
    old = signal.getsignal(signal.SIGTERM)
    r = cli(["bake", "x.ply", "-o", "y.npz"], capsys)
    assert r.returncode == code and r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert signal.getsignal(signal.SIGTERM) == old  # main() puts the caller's handlers back


@pytest.mark.usefixtures("terminal_signals")
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_inside_a_callback_is_not_printed_as_ignored(monkeypatch, capsys, sig, code):
    # A signal that lands in a weakref callback or a __del__ (importlib's module-lock callbacks, as
    # seen in CI) cannot propagate: Python reports it as "Exception ignored in ..." with a traceback.
    import gc

    import prtkit.cli

    class Finalised:
        def __del__(self):
            os.kill(os.getpid(), sig)  # the handler raises here, inside the finaliser
            time.sleep(0.5)

    def build_parser():
        Finalised()
        gc.collect()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10:  # the re-raise must still stop the command
            time.sleep(0.01)
        raise AssertionError("the command was not stopped")

    monkeypatch.setattr(prtkit.cli, "build_parser", build_parser)
    monkeypatch.setattr(sys, "unraisablehook", sys.__unraisablehook__)  # Python's own printer, not pytest's
    hook = sys.unraisablehook
    r = cli(["bake", "x.ply", "-o", "y.npz"], capsys)
    assert r.returncode == code and r.stderr.strip().splitlines() == [f"prtkit: {prtkit.cli._EXIT[sig][1]}"]
    assert sys.unraisablehook is hook  # put back


def test_other_unraisable_exceptions_are_still_reported(monkeypatch, capsys):
    import prtkit.cli

    class Broken:
        def __del__(self):
            raise RuntimeError("a real bug in a finaliser")

    def build_parser():
        Broken()
        raise SystemExit(0)

    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_value))
    monkeypatch.setattr(prtkit.cli, "build_parser", build_parser)
    with pytest.raises(SystemExit):
        prtkit.cli.main(["bake", "x.ply", "-o", "y.npz"])
    assert [str(e) for e in seen] == ["a real bug in a finaliser"]  # passed on to the hook in place


@pytest.mark.usefixtures("terminal_signals")
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_swallowed_by_a_library_still_stops_the_command(monkeypatch, capsys, sig, code):
    import prtkit.cli

    def build_parser():  # like trimesh's optional imports: "except BaseException", then carry on
        try:
            os.kill(os.getpid(), sig)
            time.sleep(5)
        except BaseException:
            pass
        t0 = time.monotonic()
        while time.monotonic() - t0 < 10:  # the long work that follows
            time.sleep(0.01)
        raise AssertionError("the command was not stopped")

    monkeypatch.setattr(prtkit.cli, "build_parser", build_parser)
    t0 = time.monotonic()
    r = cli(["bake", "x.ply", "-o", "y.npz"], capsys)
    assert r.returncode == code and len(r.stderr.splitlines()) == 1 and time.monotonic() - t0 < 3


def test_sigterm_during_a_write_removes_the_temporary_file(work, capsys, monkeypatch):
    real = Path.write_bytes

    def write_then_die(self, data):
        real(self, data[: len(data) // 2])  # half the file is on disk when the signal comes
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
        raise AssertionError("no signal arrived")

    monkeypatch.setattr(Path, "write_bytes", write_then_die)
    before = snapshot(work)
    r = cli(["relight", work / "b.npz", "--light", work / "l.json", "-o", work / "r.npz"], capsys)
    assert r.returncode == 143 and r.stderr.strip() == "prtkit: terminated"
    assert snapshot(work) == before and temp_leftovers(work) == []


# ------------------------------------------------------------- 4. and 5. failed writes


def _no_space(*args, **kwargs):
    raise OSError(28, "No space left on device")


def test_failed_write_names_the_target_not_the_temporary_file(work, capsys, monkeypatch):
    monkeypatch.setattr(Path, "write_bytes", _no_space)
    r = cli(["relight", work / "b.npz", "--light", work / "l.json", "-o", work / "r.npz"], capsys)
    assert_refused(r, work, [work / "r.npz"], message=f"{work / 'r.npz'}: no space left on device")


def test_light_leaves_no_json_when_the_preview_fails(work, capsys, monkeypatch):
    import PIL.Image

    monkeypatch.setattr(PIL.Image.Image, "save", _no_space)
    out, prev = work / "new.json", work / "p.png"
    r = cli(["light", work / "e.exr", "-o", out, "--preview", prev, "--preview-height", "16"], capsys)
    assert_refused(r, work, [out, prev], message=f"{prev}: no space left on device")


@pytest.fixture
def full_disk(tmp_path):
    """A 64 KiB tmpfs (needs root and mount; skipped elsewhere): a real ENOSPC from the kernel."""
    d = tmp_path / "full"
    d.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(d)]).returncode:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=True)


def test_a_real_full_disk(work, full_disk):
    """EXR (OpenEXR: a RuntimeError), GIF (PIL), light JSON + preview: one line naming the file, nothing left.

    (.hdr is left out: OpenCV's RGBE writer leaks its file descriptor on a failed write, which
    keeps the tmpfs busy in this process; the CLI, which exits, reports it like the others.)
    """
    from prtkit.io.animation import write_animation

    pixels = np.random.default_rng(1).random((256, 512, 3)).astype(np.float32)
    frames = np.random.default_rng(2).integers(0, 256, (8, 128, 128, 3), dtype=np.uint8)  # incompressible
    for name, write in (
        ("x.exr", lambda p: write_image(p, pixels)),
        ("x.gif", lambda p: write_animation(p, frames)),
    ):
        with pytest.raises(OutputError) as exc:
            write(full_disk / name)
        assert str(exc.value) == f"{full_disk / name}: no space left on device"
    big = ["--order", "16", "--preview-height", "128", "-q"]  # a JSON that fits, a preview that does not
    r = run_prtkit(["light", work / "e.exr", "-o", full_disk / "l.json", "--preview", full_disk / "p.png", *big])
    line = assert_refused(r, full_disk, [full_disk / "l.json", full_disk / "p.png"], "no space left on device")
    assert f"{full_disk}/l.json:" in line or f"{full_disk}/p.png:" in line, line
    assert list(full_disk.iterdir()) == []


# ------------------------------------------------------------------ 6. option values


def _no_work(*args, **kwargs):
    raise AssertionError("work started before the options were checked")


BAD_OPTIONS = {
    "seed huge": (["bake", "s.obj", "-o", "o.npz", "--seed", str(10**40)], "--seed"),
    "seed float": (["bake", "s.obj", "-o", "o.npz", "--seed", "1e40"], "--seed"),
    "seed negative": (["bake", "s.obj", "-o", "o.npz", "--seed", "-1"], "--seed"),
    "seed over 2**32": (["compress", "b.npz", "-o", "o.npz", "--seed", str(2**32)], "--seed"),
    "rays over limit": (["bake", "s.obj", "-o", "o.npz", "--rays", str(10**12)], "PRTKIT_MAX_RAYS"),
    "albedo over 1": (["bake", "s.obj", "-o", "o.npz", "--albedo", "0.5,1.5,0.5"], "--albedo"),
    "albedo negative": (["bake", "s.obj", "-o", "o.npz", "--albedo", "-0.1"], "--albedo"),
    "specular over 1": (["bake", "s.obj", "-o", "o.npz", "--material", "glossy", "--specular", "2"], "--specular"),
    "eta nan preset": (
        ["bake", "s.obj", "-o", "o.npz", "--mode", "subsurface", "--material-preset", "marble", "--eta", "nan"],
        "--eta",
    ),  # fmt: skip
    "eta below 1": (["bake", "s.obj", "-o", "o.npz", "--mode", "subsurface", "--eta", "0.9"], "--eta"),
    "length scale inf": (["bake", "s.obj", "-o", "o.npz", "--length-scale", "inf"], "--length-scale"),
    "threads huge": (["bake", "s.obj", "-o", "o.npz", "--threads", str(10**9)], "--threads"),
    "bounces huge": (["bake", "s.obj", "-o", "o.npz", "--bounces", str(10**9)], "--bounces"),
    "sky negative": (["light", "--sky", "-1", "-o", "o.json"], "--sky"),
    "ground negative": (["light", "--sky", "1:-0.5", "-o", "o.json"], "--sky (ground)"),
    "intensity negative": (["light", "--sun", "0,1,0", "--intensity", "-2", "-o", "o.json"], "--intensity"),
    "constant negative": (["light", "--constant", "1,-1,1", "-o", "o.json"], "--constant"),
    "light exposure nan": (["light", "e.exr", "-o", "o.json", "--exposure", "nan"], "--exposure"),
    "light exposure 2000": (["light", "e.exr", "-o", "o.json", "--exposure", "2000"], "--exposure"),
    "sun radius nan": (["light", "--sun", "0,1,0", "--sun-radius", "nan", "-o", "o.json"], "--sun-radius"),
    "preview height huge": (["light", "e.exr", "--preview", "p.png", "--preview-height", "4096"], "--preview-height"),
    "preview not png": (["light", "e.exr", "--preview", "p.exr"], ".png"),
    "relight exposure nan": (
        ["relight", "b.npz", "--light", "l.json", "-o", "o.ply", "--exposure", "nan"],
        "--exposure",
    ),  # fmt: skip
    "relight exposure inf": (
        ["relight", "b.npz", "--light", "l.json", "-o", "o.ply", "--exposure", "inf"],
        "--exposure",
    ),  # fmt: skip
    "relight exposure 2000": (
        ["relight", "b.npz", "--light", "l.json", "-o", "o.ply", "--exposure", "2000"],
        "--exposure",
    ),  # fmt: skip
    "render exposure nan": (["render", "b.npz", "--light", "l.json", "-o", "o.png", "--exposure", "nan"], "--exposure"),
    "render exposure inf": (["render", "b.npz", "--light", "l.json", "-o", "o.png", "--exposure", "inf"], "--exposure"),
    "order": (["bake", "s.obj", "-o", "o.npz", "--order", "11"], "--order"),
}


@pytest.mark.parametrize("case", BAD_OPTIONS)
def test_bad_option_values_are_refused_before_any_work(work, capsys, monkeypatch, case):
    import prtkit.geometry
    import prtkit.kinds
    from prtkit.lights import envmap

    for module, name in ((prtkit.geometry, "load_mesh"), (prtkit.kinds, "load_bake"), (envmap, "load_environment")):
        monkeypatch.setattr(module, name, _no_work)
    monkeypatch.chdir(work)
    args, option = BAD_OPTIONS[case]
    before = snapshot(work)
    line = assert_refused(cli(args, capsys), work, [work / "o.npz", work / "o.json", work / "o.ply", work / "o.png"])
    assert option in line, line
    assert cli(args, capsys).returncode == 2 and snapshot(work) == before


def test_ray_limit_is_configurable(work, capsys, monkeypatch):
    monkeypatch.setenv("PRTKIT_MAX_RAYS", "8")
    r = cli(["bake", work / "s.obj", "-o", work / "o.npz", "--rays", "16"], capsys)
    assert_refused(r, work, [work / "o.npz"], "--rays 16 is 16 rays per vertex, over the limit of 8")
    assert cli(["bake", work / "s.obj", "-o", work / "o.npz", "--rays", "8", "--quiet"], capsys).returncode == 0


def test_largest_seed_round_trips(work, capsys):
    r = cli(
        ["bake", work / "s.obj", "-o", work / "o.npz", "--rays", "4", "--order", "2", "--seed", str(2**32 - 1)], capsys
    )
    assert r.returncode == 0, r.stderr
    assert int(np.load(work / "o.npz")["seed"]) == 2**32 - 1


def test_eta_applies_to_a_preset(work, capsys):
    args = [
        "bake",
        work / "s.obj",
        "--rays",
        "4",
        "--order",
        "2",
        "--mode",
        "subsurface",
        "--material-preset",
        "marble",
    ]
    assert cli([*args, "-o", work / "a.npz", "--eta", "1.5", "--quiet"], capsys).returncode == 0
    assert cli([*args, "-o", work / "b.npz", "--quiet"], capsys).returncode == 0
    from prtkit.kinds.registry import load_bake

    assert load_bake(work / "a.npz").meta["subsurface"]["eta"] == 1.5
    assert load_bake(work / "b.npz").meta["subsurface"]["eta"] == 1.3


def test_library_light_functions_check_their_arguments():
    for bad in (lambda: L.directional([0, 1, 0], -1.0), lambda: L.hemisphere(1.0, -0.1), lambda: L.constant(-1)):
        with pytest.raises(ValueError, match=">= 0"):
            bad()
    with pytest.raises(ValueError, match="cone|radiance"):
        L.cone([0, 1, 0], 30, [1, -1, 1])
    c = L.constant(1.0, 2)
    for ev in (2000, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="exposure"):
            L.expose(c, ev)
    with pytest.raises(ValueError, match="overflows"):
        L.expose(c * 1e300, 999)
    np.testing.assert_array_equal(L.expose(c, 3), c * 8)
    from prtkit.lights.preview import preview_image

    with pytest.raises(ValueError, match="height"):
        preview_image(c, None, 10**6)


def test_a_reader_that_leaves_the_pipe_ends_quietly():
    # "prtkit info X | head": the reader is gone before prtkit writes; no traceback, no error line.
    p = children.start([*children.PRTKIT, "info", BUNNY], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert p.returncode == 141 and err == "", err


def test_an_unknown_flag_points_at_the_subcommands_help(capsys):
    import prtkit.cli

    with pytest.raises(SystemExit) as exc:
        prtkit.cli.main(["bake", "x.ply", "--bogus"])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err == "prtkit: error: unrecognized arguments: --bogus (see prtkit bake --help)", err
    with pytest.raises(SystemExit):
        prtkit.cli.main(["--bogus"])
    assert capsys.readouterr().err.strip().endswith("(see prtkit --help)")


def test_room_demo_tool_has_help_and_a_one_line_error(tmp_path):
    tool = [sys.executable, str(Path(__file__).resolve().parents[2] / "tools" / "room_demo.py")]
    r = subprocess.run([*tool, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage:" in r.stdout
    r = subprocess.run([*tool, str(tmp_path / "room.abc")], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and not (tmp_path / "room.abc").exists()
    r = subprocess.run([*tool, str(tmp_path / "room.obj")], capture_output=True, text=True)
    assert r.returncode == 0 and (tmp_path / "room.obj").is_file()
