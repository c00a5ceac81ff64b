"""Dask-distributed bakes (issue 19): a LocalCluster of 2 workers gives the bytes of a local bake, builds the
scene once per worker whatever the number of tasks, resumes a checkpoint, and the CLI's --scheduler."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere
from prtkit.errors import PrtkitError
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.scale.checkpoint import checkpoint_dir
from prtkit.scale.distributed import DaskRunner, parse_scheduler
from prtkit.scale.stream import bake_streamed
from prtkit.transfer import BakeOptions


@pytest.fixture(scope="module")
def runner():
    r = DaskRunner("local:2", task_rays=2000)  # small tasks: many per worker
    yield r
    r.close()


@pytest.fixture(scope="module")
def scene():
    return grid_plane(n=14, size=4.0), icosphere(2, radius=0.8, center=(0.0, 1.0, 0.0))


def _builds(runner) -> dict:
    from prtkit.scale import distributed

    return runner.client.run(lambda: distributed.BUILDS)


def test_two_workers_equal_a_local_bake(tmp_path, scene, runner):
    plane, ball = scene
    opt = BakeOptions(mode="interreflected", order=3, rays=12, bounces=2, channels=3, seed=6)
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_mesh(plane, opt, blockers=[ball], store_all=True))
    out = tmp_path / "out.npz"
    before = _builds(runner)
    r = bake_streamed(plane, out, opt, blockers=[ball], store_all=True, runner=runner, block_rays=500)
    assert out.read_bytes() == ref.read_bytes()
    assert r.blocks >= 8  # many tasks per worker (500 rays a block, 2000 a task) ...
    after = _builds(runner)
    assert len(after) == 2
    # ... and each worker built the bake's scene exactly once, for all its tasks and all three passes.
    assert all(after[w] - before.get(w, 0) == 1 for w in after), (before, after)


def test_distributed_resume_of_a_local_checkpoint(tmp_path, scene, runner):
    from test_bake_resume import StopAfter

    plane, ball = scene
    opt = BakeOptions(mode="shadowed", order=3, rays=16, seed=3)
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_mesh(plane, opt, blockers=[ball]))
    out = tmp_path / "out.npz"
    with pytest.raises(KeyboardInterrupt):
        bake_streamed(plane, out, opt, blockers=[ball], runner=StopAfter("direct", 4), block_rays=400)
    assert checkpoint_dir(out).is_dir()
    r = bake_streamed(plane, out, opt, blockers=[ball], runner=runner, resume=True, block_rays=400)
    assert r.resumed_blocks >= 4
    assert out.read_bytes() == ref.read_bytes()


def test_parse_scheduler():
    assert parse_scheduler("local:2") == ("local", 2)
    assert parse_scheduler("tcp://10.0.0.1:8786") == ("address", "tcp://10.0.0.1:8786")
    for bad in ("local:0", "local:-1", "local:two", "", "tcp://a b"):
        with pytest.raises(PrtkitError):
            parse_scheduler(bad)


def test_cli_scheduler_local_two(tmp_path):
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(3).export(obj)
    common = ["bake", str(obj), "--rays", "16", "--order", "3", "--mode", "interreflected", "--quiet"]
    subprocess.run([sys.executable, "-m", "prtkit", *common, "-o", str(tmp_path / "a.npz")], check=True)
    r = subprocess.run(
        [sys.executable, "-m", "prtkit", *common, "-o", str(tmp_path / "b.npz"), "--scheduler", "local:2"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


def test_cli_unreachable_scheduler_is_one_line(tmp_path):
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(obj)
    out = tmp_path / "out.npz"
    r = run_prtkit(["bake", obj, "-o", out, "--rays", "4", "--scheduler", "tcp://127.0.0.1:9"], timeout=120)
    assert_refused(r, tmp_path, [out], "cannot connect")
