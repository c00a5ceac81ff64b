"""Checkpoints and --resume (issue 19): a bake killed mid-way (SIGKILL, SIGTERM, an exception in any pass)
resumes to the bytes of an uninterrupted bake; a checkpoint of a different bake is refused in one line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import children
from hostile import run_prtkit
from meshes import grid_plane, icosphere
from prtkit.errors import PrtkitError
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.scale.checkpoint import checkpoint_dir
from prtkit.scale.stream import LocalRunner, bake_streamed
from prtkit.transfer import BakeOptions

BUNNY = Path(__file__).resolve().parents[2] / "assets" / "meshes" / "bunny.ply"


class StopAfter(LocalRunner):
    """A runner that raises KeyboardInterrupt (a Ctrl-C) after ``n`` blocks of pass ``kind`` number ``nth``."""

    def __init__(self, kind: str, n: int, nth: int = 1):
        super().__init__(2)
        self.kind, self.n, self.nth, self.seen = kind, n, nth, 0

    def run(self, job, kind, todo, prev=None):
        if kind == self.kind:
            self.seen += 1
        for k, item in enumerate(super().run(job, kind, todo, prev)):
            if kind == self.kind and self.seen == self.nth and k == self.n:
                raise KeyboardInterrupt
            yield item


@pytest.fixture(scope="module")
def scene():
    return grid_plane(n=14, size=4.0), icosphere(2, radius=0.8, center=(0.0, 1.0, 0.0))


@pytest.mark.parametrize(
    "kind, nth, opt",
    [
        ("direct", 1, BakeOptions(mode="shadowed", order=3, rays=16, channels=3, seed=9)),
        ("bounce", 2, BakeOptions(mode="interreflected", order=3, rays=12, bounces=2, seed=2)),
    ],
)
def test_interrupted_then_resumed_equals_uninterrupted(tmp_path, scene, kind, nth, opt):
    plane, ball = scene
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_mesh(plane, opt, blockers=[ball], store_all=True))
    out = tmp_path / "out.npz"
    args = dict(blockers=[ball], store_all=True, block_rays=300)
    with pytest.raises(KeyboardInterrupt):
        bake_streamed(plane, out, opt, runner=StopAfter(kind, 3, nth), **args)
    assert not out.exists() and checkpoint_dir(out).is_dir()
    r = bake_streamed(plane, out, opt, resume=True, **args)
    assert r.passes == (1 + opt.bounces if opt.mode == "interreflected" else 1)
    # Stopped in the 3rd block of pass nth: the passes before it and up to 2 blocks of it were done.
    assert r.blocks * (r.passes - 1 if kind == "bounce" else 0) < r.resumed_blocks < r.blocks * r.passes
    assert out.read_bytes() == ref.read_bytes()
    assert not checkpoint_dir(out).exists()


def test_resume_refuses_a_different_bake(tmp_path, scene):
    plane, ball = scene
    out = tmp_path / "out.npz"
    opt = BakeOptions(mode="shadowed", order=2, rays=8, seed=1)
    with pytest.raises(KeyboardInterrupt):
        bake_streamed(plane, out, opt, runner=StopAfter("direct", 2), block_rays=200)
    other = BakeOptions(mode="shadowed", order=2, rays=8, seed=2)
    with pytest.raises(PrtkitError, match=r"different bake \(seed: 1 there, 2 now\)"):
        bake_streamed(plane, out, other, resume=True, block_rays=200)
    moved = grid_plane(n=14, size=4.5)
    with pytest.raises(PrtkitError, match=r"different bake \(mesh_sha256"):
        bake_streamed(moved, out, opt, resume=True, block_rays=200)
    assert checkpoint_dir(out).is_dir() and not out.exists()  # the refusals keep it
    # Without --resume the old checkpoint is replaced by a fresh bake.
    bake_streamed(plane, out, other, block_rays=200)
    assert out.is_file() and not checkpoint_dir(out).exists()


def test_a_foreign_folder_is_never_deleted(tmp_path, scene):
    plane, _ = scene
    out = tmp_path / "out.npz"
    folder = checkpoint_dir(out)
    folder.mkdir()
    (folder / "thesis.tex").write_text("years of work")
    with pytest.raises(PrtkitError, match="not a prtkit checkpoint"):
        bake_streamed(plane, out, BakeOptions(order=2, rays=4))
    assert (folder / "thesis.tex").read_text() == "years of work"


def _bake_cmd(out: Path, *extra) -> list[str]:
    return [sys.executable, "-m", "prtkit", "bake", str(BUNNY), "-o", str(out), "--rays", "128", "--order", "3",
            "--seed", "7", "--threads", "1", "--stream", "--quiet", *extra]  # fmt: skip


def _kill_mid_way(out: Path, sig: int) -> subprocess.CompletedProcess:
    """Start a streamed bake of the bunny, send ``sig`` once some but not all blocks are flagged done."""
    flags = checkpoint_dir(out) / "direct.done"
    proc = children.start(_bake_cmd(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # killed at end
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if flags.is_file():
            done = np.frombuffer(flags.read_bytes(), np.uint8)
            if done.size and 2 <= done.sum() < done.size - 2:
                proc.send_signal(sig)
                break
        time.sleep(0.005)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_cli_bake_resumes_to_the_same_bytes(tmp_path, sig):
    ref = tmp_path / "ref.npz"
    subprocess.run(_bake_cmd(ref), check=True)
    out = tmp_path / "out.npz"
    killed = _kill_mid_way(out, sig)
    assert killed.returncode == (-9 if sig == signal.SIGKILL else 143), killed.stderr
    if sig == signal.SIGTERM:
        assert "Traceback" not in killed.stderr
        assert "continue with --resume" in killed.stderr
    assert not out.exists()
    done = np.frombuffer((checkpoint_dir(out) / "direct.done").read_bytes(), np.uint8)
    assert 0 < done.sum() < done.size
    r = subprocess.run(_bake_cmd(out, "--resume"), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes() == ref.read_bytes()
    assert not checkpoint_dir(out).exists()
    assert sorted(os.listdir(tmp_path)) == ["out.npz", "ref.npz"]


def test_cli_resume_of_a_different_bake_is_one_line(tmp_path):
    out = tmp_path / "out.npz"
    killed = _kill_mid_way(out, signal.SIGKILL)
    assert killed.returncode == -9
    r = run_prtkit(
        ["bake", BUNNY, "-o", out, "--rays", "128", "--order", "3", "--seed", "8", "--threads", "1", "--resume"]
    )
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode != 0 and len(lines) == 1, r.stderr
    assert lines[0].startswith("prtkit: error: ") and "different bake" in lines[0] and "seed" in lines[0]
    assert not out.exists() and checkpoint_dir(out).is_dir()


def test_a_checkpoint_in_use_is_refused(tmp_path):
    from prtkit.scale.checkpoint import Checkpoint

    out = tmp_path / "out.npz"
    held = Checkpoint.open(out, {"seed": 1}, resume=False)
    try:
        with pytest.raises(PrtkitError, match="another bake is writing this checkpoint"):
            Checkpoint.open(out, {"seed": 1}, resume=True)
    finally:
        held.close()
    Checkpoint.open(out, {"seed": 1}, resume=True).remove()  # free again once the first one closed
    assert not checkpoint_dir(out).exists()
