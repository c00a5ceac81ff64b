"""Checkpoints never disclose or destroy a file prtkit did not make (issue 31, "File disclosure and destruction").

Every reproduction leaves a canary file outside the checkpoint ``OUT.partial/`` and checks that its bytes and
mtime are unchanged, that it was not created when absent, and that nothing of it reached an output: symbolic
links and hard links inside the checkpoint (or the checkpoint itself a link) are refused on resume, a fresh bake
never deletes a subfolder or a file it did not make, and a second bake into a live checkpoint is refused in one
line before it removes anything (docs/scale.md, "The checkpoint"; docs/limits.md, "Checkpoints").
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from meshes import grid_plane
from prtkit.errors import InputError, PrtkitError
from prtkit.scale.checkpoint import checkpoint_dir
from prtkit.scale.stream import LocalRunner, bake_streamed
from prtkit.transfer import BakeOptions

BUNNY = Path(__file__).resolve().parents[2] / "assets" / "meshes" / "bunny.ply"
OPT = BakeOptions(mode="shadowed", order=2, rays=8, seed=3)
ARGS = dict(block_rays=200)
OLD = 1_000_000_000 * 10**9  # an mtime (2001) that any write would change


class StopAfter(LocalRunner):
    """A runner that raises KeyboardInterrupt (a Ctrl-C) after ``n`` blocks of the direct pass."""

    def __init__(self, n: int):
        super().__init__(1)
        self.n = n

    def run(self, job, kind, todo, prev=None):
        for k, item in enumerate(super().run(job, kind, todo, prev)):
            if k == self.n:
                raise KeyboardInterrupt
            yield item


class Canary:
    """A file outside the checkpoint: its bytes and mtime must never change."""

    def __init__(self, path: Path, data: bytes):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
        os.utime(path, ns=(OLD, OLD))
        self.path, self.data = path, data

    def assert_untouched(self) -> None:
        st = os.stat(self.path, follow_symlinks=False)
        assert self.path.read_bytes() == self.data, f"{self.path} was written"
        assert st.st_mtime_ns == OLD, f"{self.path} was modified"


@pytest.fixture(scope="module")
def plane():
    return grid_plane(n=14, size=4.0)


def _leave_checkpoint(plane, out: Path) -> Path:
    """A checkpoint of a bake interrupted after 2 blocks (like a Ctrl-C); returns its folder."""
    with pytest.raises(KeyboardInterrupt):
        bake_streamed(plane, out, OPT, runner=StopAfter(2), **ARGS)
    folder = checkpoint_dir(out)
    assert not out.exists() and (folder / "shadowed.f32").is_file()
    return folder


def _marker(size: int) -> bytes:
    """Bytes no bake can produce (float32 12345.0 repeated), so that a disclosure would show."""
    return (np.full(size // 4, 12345.0, "<f4").tobytes() + b"\x07" * (size % 4))[:size]


@pytest.mark.parametrize("name", ["shadowed.f32", "direct.done", "lock", "manifest.json"])
def test_resume_refuses_a_symlink_inside_the_checkpoint(tmp_path, plane, name):
    out = tmp_path / "ck" / "out.npz"
    out.parent.mkdir()
    folder = _leave_checkpoint(plane, out)
    entry = folder / name
    size = entry.stat().st_size
    data = entry.read_bytes() if name == "manifest.json" else (_marker(size) if size else b"secret")
    if name == "direct.done":
        data = b"\x00" * size  # no block done: a bake through the link would trace all and flag them there
    canary = Canary(tmp_path / "outside" / "victim.bin", data)
    entry.unlink()
    entry.symlink_to(canary.path)
    with pytest.raises(InputError, match=re.escape(f"out.npz.partial/{name}: is a symbolic link")):
        bake_streamed(plane, out, OPT, resume=True, **ARGS)
    canary.assert_untouched()
    assert not out.exists()
    assert entry.is_symlink() and os.readlink(entry) == str(canary.path)  # refused: nothing touched


def test_resume_refuses_a_dangling_symlink_and_creates_nothing_outside(tmp_path, plane):
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    target = tmp_path / "outside" / "new.f32"
    target.parent.mkdir()
    (folder / "shadowed.f32").unlink()
    (folder / "shadowed.f32").symlink_to(target)
    with pytest.raises(InputError, match=r"shadowed\.f32: is a symbolic link"):
        bake_streamed(plane, out, OPT, resume=True, **ARGS)
    assert not target.exists() and os.listdir(target.parent) == []
    assert not out.exists()


def test_resume_refuses_a_hard_link_to_a_file_outside(tmp_path, plane):
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    entry = folder / "shadowed.f32"
    canary = Canary(tmp_path / "outside" / "victim.f32", _marker(entry.stat().st_size))
    entry.unlink()
    os.link(canary.path, entry)
    with pytest.raises(InputError, match=r"shadowed\.f32: has 2 hard links"):
        bake_streamed(plane, out, OPT, resume=True, **ARGS)
    canary.assert_untouched()
    assert not out.exists()


@pytest.mark.parametrize("resume", [True, False])
def test_a_checkpoint_folder_that_is_a_symlink_is_refused(tmp_path, plane, resume):
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    elsewhere = tmp_path / "outside" / "ck"
    elsewhere.parent.mkdir()
    folder.rename(elsewhere)
    folder.symlink_to(elsewhere, target_is_directory=True)
    canaries = []
    for p in sorted(elsewhere.iterdir()):
        data = p.read_bytes()
        p.unlink()
        canaries.append(Canary(p, data))
    with pytest.raises(InputError, match=r"out\.npz\.partial: is a symbolic link"):
        bake_streamed(plane, out, OPT, resume=resume, **ARGS)
    for c in canaries:
        c.assert_untouched()
    assert sorted(p.name for p in elsewhere.iterdir()) == sorted(c.path.name for c in canaries)
    assert folder.is_symlink() and not out.exists()


@pytest.mark.parametrize("honest", [False, True])
def test_a_fresh_bake_never_deletes_a_subfolder(tmp_path, plane, honest):
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out) if honest else checkpoint_dir(out)
    (folder / "sub.f32").mkdir(parents=True)
    photo = Canary(folder / "sub.f32" / "user_photo.jpg", b"\xff\xd8\xff\xe0 a photo")
    before = sorted(os.listdir(folder))
    with pytest.raises(PrtkitError, match=r"out\.npz\.partial: exists and is not a prtkit checkpoint \(holds sub\.f32"):
        bake_streamed(plane, out, OPT, **ARGS)
    photo.assert_untouched()
    assert sorted(os.listdir(folder)) == before  # touch nothing: not even a lock file
    assert not out.exists()


def test_a_fresh_bake_refuses_a_folder_named_like_a_checkpoint_file(tmp_path, plane):
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    (folder / "shadowed.f32").unlink()
    (folder / "shadowed.f32").mkdir()
    photo = Canary(folder / "shadowed.f32" / "user_photo.jpg", b"a photo")
    with pytest.raises(InputError, match=r"shadowed\.f32: is not a regular file"):
        bake_streamed(plane, out, OPT, **ARGS)
    photo.assert_untouched()


def test_a_fresh_bake_refuses_a_symlink_and_leaves_it(tmp_path, plane):
    """Without resume too: a link in the checkpoint is not a file prtkit made, so nothing is deleted."""
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    canary = Canary(tmp_path / "outside" / "victim.f32", _marker((folder / "shadowed.f32").stat().st_size))
    (folder / "shadowed.f32").unlink()
    (folder / "shadowed.f32").symlink_to(canary.path)
    with pytest.raises(InputError, match=r"shadowed\.f32: is a symbolic link"):
        bake_streamed(plane, out, OPT, **ARGS)
    canary.assert_untouched()
    assert (folder / "shadowed.f32").is_symlink() and (folder / "manifest.json").is_file()


def test_a_file_prtkit_did_not_make_is_refused_on_resume(tmp_path, plane):
    """A file with a checkpoint name that the manifest does not list (a shadowed bake has no bounce pass)."""
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    stray = Canary(folder / "bounce1.f32", b"someone else's bytes")
    with pytest.raises(InputError, match=r"bounce1\.f32: was not made by this checkpoint"):
        bake_streamed(plane, out, OPT, resume=True, **ARGS)
    stray.assert_untouched()


def test_a_file_added_during_the_bake_is_left_alone(tmp_path, plane):
    """The bake deletes only its own files by name when it is done; a file dropped in meanwhile stays."""
    out = tmp_path / "out.npz"
    ref = tmp_path / "ref.npz"
    bake_streamed(plane, ref, OPT, **ARGS)
    notes: list[Canary] = []

    class Drop(LocalRunner):
        def run(self, job, kind, todo, prev=None):
            for k, item in enumerate(super().run(job, kind, todo, prev)):
                if k == 1:
                    notes.append(Canary(checkpoint_dir(out) / "notes.txt", b"mine"))
                yield item

    bake_streamed(plane, out, OPT, runner=Drop(1), **ARGS)
    assert out.read_bytes() == ref.read_bytes()
    notes[0].assert_untouched()
    assert os.listdir(checkpoint_dir(out)) == ["notes.txt"]


def test_resume_of_an_honest_checkpoint_still_gives_the_same_bytes(tmp_path, plane):
    ref = tmp_path / "ref.npz"
    bake_streamed(plane, ref, OPT, **ARGS)
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    assert int((folder / "lock").read_text()) == os.getpid()  # the pid of the bake that held it
    r = bake_streamed(plane, out, OPT, resume=True, **ARGS)
    assert r.resumed_blocks == 2
    assert out.read_bytes() == ref.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["out.npz", "ref.npz"]


def test_a_second_bake_is_refused_while_the_first_runs(tmp_path, plane):
    """Two bakes into one output: the second is refused before it removes anything; the first completes."""
    ref = tmp_path / "ref.npz"
    bake_streamed(plane, ref, OPT, **ARGS)
    out = tmp_path / "out.npz"
    paused, go = threading.Event(), threading.Event()

    class Pause(LocalRunner):
        def run(self, job, kind, todo, prev=None):
            for k, item in enumerate(super().run(job, kind, todo, prev)):
                if k == 2:
                    paused.set()
                    go.wait(60)
                yield item

    errors: list[BaseException] = []

    def first():
        try:
            bake_streamed(plane, out, OPT, runner=Pause(1), **ARGS)
        except BaseException as exc:  # noqa: BLE001 - reported by the main thread
            errors.append(exc)

    t = threading.Thread(target=first)
    t.start()
    try:
        assert paused.wait(60)
        before = {p.name: p.read_bytes() for p in checkpoint_dir(out).iterdir()}
        for resume in (False, True):
            with pytest.raises(
                PrtkitError, match=rf"out\.npz\.partial is in use by another prtkit \(pid {os.getpid()}\)"
            ):
                bake_streamed(plane, out, OPT, resume=resume, **ARGS)
        assert {p.name: p.read_bytes() for p in checkpoint_dir(out).iterdir()} == before
    finally:
        go.set()
        t.join(60)
    assert not errors, errors
    assert out.read_bytes() == ref.read_bytes()
    assert not checkpoint_dir(out).exists()


def _bake_cmd(out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "prtkit", "bake", str(BUNNY), "-o", str(out), "--rays", "128", "--order", "3",
            "--seed", "7", "--threads", "1", "--stream", "--quiet", *extra]  # fmt: skip


def test_cli_second_bake_is_refused_in_one_line_while_the_first_runs(tmp_path):
    ref = tmp_path / "ref.npz"
    subprocess.run(_bake_cmd(ref), check=True)
    out = tmp_path / "out.npz"
    flags = checkpoint_dir(out) / "direct.done"
    first = subprocess.Popen(_bake_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and first.poll() is None:
            if flags.is_file():
                done = np.frombuffer(flags.read_bytes(), np.uint8)
                if done.size and 2 <= done.sum() < done.size - 2:
                    first.send_signal(signal.SIGSTOP)  # the first bake is live, holding its lock
                    break
            time.sleep(0.005)
        assert first.poll() is None, "the first bake ended before it could be paused"
        before = {p.name: p.read_bytes() for p in checkpoint_dir(out).iterdir()}
        args = ["bake", BUNNY, "-o", out, "--rays", "128", "--order", "3", "--seed", "7", "--threads", "1"]
        second = run_prtkit([*args, "--stream"])
        line = assert_refused(second, tmp_path, [], f"out.npz.partial is in use by another prtkit (pid {first.pid})")
        assert "--" not in line  # below the CLI, no flag is named
        assert {p.name: p.read_bytes() for p in checkpoint_dir(out).iterdir()} == before
    finally:
        first.send_signal(signal.SIGCONT)
    stdout, stderr = first.communicate(timeout=120)
    assert first.returncode == 0, stderr
    assert out.read_bytes() == ref.read_bytes()
    assert sorted(os.listdir(tmp_path)) == ["out.npz", "ref.npz"]


def test_cli_resume_through_a_symlink_is_one_line(tmp_path):
    """The CLI side of the refusal: one ``prtkit: error:`` line naming OUT.partial/<name>, exit != 0."""
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(3).export(obj)
    out = tmp_path / "out.npz"
    args = ["bake", obj, "-o", out, "--rays", "8", "--order", "2", "--threads", "1"]
    from prtkit.scale.checkpoint import Checkpoint

    Checkpoint.open(out, {"seed": 1}, resume=False).close()  # an interrupted checkpoint of another bake
    folder = checkpoint_dir(out)
    canary = Canary(tmp_path / "outside" / "manifest.json", (folder / "manifest.json").read_bytes())
    (folder / "manifest.json").unlink()
    (folder / "manifest.json").symlink_to(canary.path)
    r = run_prtkit([*args, "--resume"])
    assert_refused(r, tmp_path, [out], "out.npz.partial/manifest.json: is a symbolic link")
    canary.assert_untouched()


def test_a_deeply_nested_manifest_is_refused_in_one_line(tmp_path, plane):
    """A manifest that would exhaust the JSON parser's recursion is a damaged checkpoint, not a traceback."""
    out = tmp_path / "out.npz"
    folder = _leave_checkpoint(plane, out)
    (folder / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(InputError, match=r"manifest\.json: checkpoint manifest is unreadable"):
        bake_streamed(plane, out, OPT, resume=True, **ARGS)
    assert not out.exists() and (folder / "shadowed.f32").is_file()
