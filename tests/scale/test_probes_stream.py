"""Probe bakes at scale (issue 26): streamed, interrupted and resumed, on Dask, and traced by Warp; the
bytes of the in-memory bake (or, for Warp, its transfer ray by ray but for float32 edge cases)."""

from __future__ import annotations

import numpy as np
import pytest

from hostile import run_prtkit
from meshes import grid_plane, icosphere
from prtkit.kinds.probes import bake_probes
from prtkit.kinds.registry import save_bake
from prtkit.scale.checkpoint import checkpoint_dir
from prtkit.scale.probes_stream import bake_probes_streamed
from prtkit.scale.stream import LocalRunner


class StopAfter(LocalRunner):
    """Raises KeyboardInterrupt (a Ctrl-C) after ``n`` blocks."""

    def __init__(self, n: int):
        super().__init__(2)
        self.n = n

    def run(self, job, kind, todo, prev=None):
        for k, item in enumerate(super().run(job, kind, todo, prev)):
            if k == self.n:
                raise KeyboardInterrupt
            yield item


@pytest.fixture(scope="module")
def scene():
    return grid_plane(n=10, size=4.0), icosphere(2, radius=0.6, center=(0.3, 0.7, 0.0))


KW = dict(bounds=((-1.5, 0.1, -1.5), (1.5, 1.6, 1.5)), order=3, rays=128, seed=4)
INTER = dict(KW, mode="interreflected", bounces=2, surface_rays=24)


@pytest.mark.parametrize("kw", [KW, INTER], ids=["shadowed", "interreflected"])
def test_interrupted_then_resumed_equals_in_memory(tmp_path, scene, kw):
    plane, ball = scene
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_probes(plane, (4, 3, 4), blockers=[ball], **kw))
    out = tmp_path / "out.npz"
    with pytest.raises(KeyboardInterrupt):
        bake_probes_streamed(plane, out, (4, 3, 4), blockers=[ball], runner=StopAfter(3), block_rays=512, **kw)
    assert checkpoint_dir(out).is_dir() and not out.exists()
    bake = bake_probes_streamed(plane, out, (4, 3, 4), blockers=[ball], resume=True, block_rays=512, **kw)
    assert bake.stats["resumed_blocks"] >= 3 + (kw is INTER)  # the surfaces' pass too
    assert bake.stats["blocks"] == 12 and bake.moved.sum() >= 1  # probes inside the ball, moved at the end
    assert out.read_bytes() == ref.read_bytes()
    assert not checkpoint_dir(out).exists()


def test_resume_of_another_bake_is_refused(tmp_path, scene):
    plane, ball = scene
    out = tmp_path / "out.npz"
    with pytest.raises(KeyboardInterrupt):
        bake_probes_streamed(plane, out, (2, 2, 2), runner=StopAfter(1), block_rays=256, **KW)
    with pytest.raises(ValueError, match="resume"):
        bake_probes_streamed(plane, out, (2, 2, 2), resume=True, block_rays=256, **{**KW, "rays": 200})


def test_a_streamed_glb_carries_the_scene_as_the_in_memory_one(tmp_path, scene):
    # The .glb holds the scene's mesh for the viewer: streamed or not, the same bytes.
    plane, ball = scene
    ref, out = tmp_path / "ref.glb", tmp_path / "out.glb"
    save_bake(ref, bake_probes(plane, (2, 2, 2), blockers=[ball], **KW), scene=plane)
    bake_probes_streamed(plane, out, (2, 2, 2), blockers=[ball], block_rays=256, scene=plane, **KW)
    assert out.read_bytes() == ref.read_bytes()


def test_resume_with_another_tracer_is_refused(tmp_path, scene):
    # Embree and Warp differ at float32 edge cases: a checkpoint of one is not resumed with the other.
    plane, _ = scene
    out = tmp_path / "out.npz"
    with pytest.raises(KeyboardInterrupt):
        bake_probes_streamed(plane, out, (2, 2, 2), runner=StopAfter(1), block_rays=256, **KW)
    with pytest.raises(ValueError, match="resume"):
        bake_probes_streamed(plane, out, (2, 2, 2), resume=True, block_rays=256, **{**KW, "device": "warp-cpu"})


def test_dask_cluster_gives_the_same_bytes(tmp_path, scene):
    pytest.importorskip("distributed")
    from prtkit.scale.distributed import DaskRunner

    plane, ball = scene
    ref = tmp_path / "ref.npz"
    save_bake(ref, bake_probes(plane, (3, 3, 3), blockers=[ball], **INTER))
    out = tmp_path / "out.npz"
    runner = DaskRunner("local:2", task_rays=1000)
    try:
        bake = bake_probes_streamed(plane, out, (3, 3, 3), blockers=[ball], runner=runner, block_rays=300, **INTER)
    finally:
        runner.close()
    assert bake.stats["blocks"] >= 9
    assert out.read_bytes() == ref.read_bytes()


def test_warp_cpu_agrees_with_embree(scene):
    pytest.importorskip("warp")
    plane, ball = scene
    ref = bake_probes(plane, (3, 2, 3), blockers=[ball], **INTER)
    got = bake_probes(plane, (3, 2, 3), blockers=[ball], device="warp-cpu", **INTER)
    assert got.meta["tracer"] == "warp-cpu" and np.array_equal(got.valid, ref.valid)
    assert np.array_equal(got.moved, ref.moved)
    # The same pattern through both tracers: equal up to float32 rounding of the barycentrics (2e-8 here) and
    # the rare ray through a shared edge.
    rms = np.sqrt(np.mean((got.transfer - ref.transfer) ** 2)) / np.sqrt(np.mean(ref.transfer**2))
    assert rms < 1e-4, rms
    other = bake_probes(plane, (3, 2, 3), blockers=[ball], **{**INTER, "seed": 5})
    assert np.sqrt(np.mean((other.transfer - ref.transfer) ** 2)) / np.sqrt(np.mean(ref.transfer**2)) > 10 * rms


def test_cli_stream_and_resume_flags(tmp_path):
    plane = tmp_path / "plane.obj"
    m = grid_plane(n=4, size=2.0)
    plane.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in m.positions)
                     + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in m.faces))  # fmt: skip
    common = ["bake", plane, "--probes", "2,2,2", "--bounds", "-1,0.1,-1,1,1,1", "--order", "2", "--rays", "64",
              "--mode", "interreflected", "--bounces", "1", "-q"]  # fmt: skip
    a = run_prtkit([*common, "-o", tmp_path / "a.npz"])
    b = run_prtkit([*common, "--stream", "-o", tmp_path / "b.npz"])
    c = run_prtkit([*common, "--resume", "-o", tmp_path / "c.npz"])  # no checkpoint: a fresh bake
    assert (a.returncode, b.returncode, c.returncode) == (0, 0, 0), (a.stderr, b.stderr, c.stderr)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes() == (tmp_path / "c.npz").read_bytes()
    bad = run_prtkit([*common, "--scheduler", "local:0", "-o", tmp_path / "d.npz"])
    assert bad.returncode != 0 and "local:N needs N workers" in bad.stderr and "Traceback" not in bad.stderr
