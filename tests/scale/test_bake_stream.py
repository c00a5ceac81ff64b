"""Streamed bakes (issue 19, bounded memory): block kernels against brute-force rays, the same bytes as
an in-memory bake whatever the block split, the streamed .npz writer, the automatic choice, refusals."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere, ray_triangle_hits
from prtkit import sh
from prtkit.geometry import ray_epsilon
from prtkit.geometry.mesh import combine
from prtkit.io.npz import deterministic_npz
from prtkit.kinds.registry import save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.scale import stream
from prtkit.scale.stream import bake_streamed, should_stream, transfer_bytes, write_npz
from prtkit.transfer import BakeOptions
from prtkit.transfer.blockwise import DiffuseBlocks
from prtkit.transfer.sampling import hemisphere_pattern, vertex_frames


@pytest.fixture(scope="module")
def scene():
    """A plane under a sphere: the plane's vertices near the middle are shadowed."""
    return grid_plane(n=12, size=4.0), icosphere(2, radius=0.8, center=(0.0, 1.0, 0.0))


def test_shadowed_block_matches_brute_force_rays(scene):
    """Rows lo..hi of a block equal rho/R sum V Y_k over the same rays, traced by Moller-Trumbore here."""
    plane, ball = scene
    opt = BakeOptions(mode="shadowed", order=3, rays=24, seed=11)
    job = DiffuseBlocks(plane, opt, [ball])
    lo, hi = 40, 95  # a block that starts mid-mesh: its spins must be rows 40..94 of the whole stream
    got = job.shadowed(lo, hi)[:, 0, :]
    positions, faces, _ = combine([plane, ball])
    alpha, beta, gamma = vertex_frames(plane.normals, opt.seed)  # the whole mesh's stream
    frames = sh.euler_yxy_matrix(alpha, beta, gamma)[lo:hi]
    pattern = hemisphere_pattern(opt.rays, opt.seed)
    dirs = np.einsum("vij,rj->vri", frames, pattern)  # (V, R, 3) global directions
    eps = ray_epsilon(float(np.linalg.norm(positions.max(0) - positions.min(0))))
    origins = np.repeat(plane.positions[lo:hi] + eps * plane.normals[lo:hi], opt.rays, axis=0)
    blocked = ray_triangle_hits(origins, dirs.reshape(-1, 3), positions[faces]).reshape(hi - lo, opt.rays)
    y = sh.eval_basis(dirs.reshape(-1, 3), opt.order).reshape(hi - lo, opt.rays, -1)
    want = np.einsum("vr,vrk->vk", ~blocked, y) / opt.rays
    assert blocked.any() and not blocked.all()  # the test sees both shadow and sky
    np.testing.assert_allclose(got, want, atol=2e-5)


def test_unshadowed_block_is_the_closed_form(scene):
    plane, _ = scene
    job = DiffuseBlocks(plane, BakeOptions(mode="unshadowed", order=3))
    # A plane facing +Y: T_l0 = A_l Y_l0(+Y) / pi with A_0 = pi, A_1 = 2 pi / 3, A_2 = pi / 4 (Ramamoorthi
    # & Hanrahan 2001) and Y_00 = 1 / (2 sqrt(pi)), Y_10(+Y) = sqrt(3 / (4 pi)), Y_20(+Y) = 2 sqrt(5 / (16 pi)).
    got = job.unshadowed(3, 9)[:, 0, :]
    want = np.zeros(9)
    want[0] = 1 / (2 * math.sqrt(math.pi))
    want[2] = (2 / 3) * math.sqrt(3 / (4 * math.pi))
    want[6] = (1 / 4) * 2 * math.sqrt(5 / (16 * math.pi))
    np.testing.assert_allclose(got, np.tile(want, (6, 1)), atol=1e-6)


CASES = [
    (BakeOptions(mode="shadowed", order=4, rays=16, channels=3, seed=3), False, ".npz"),
    (BakeOptions(mode="interreflected", order=3, rays=12, bounces=2, seed=4), True, ".npz"),
    (BakeOptions(mode="interreflected", order=2, rays=8, bounces=1, seed=5), False, ".glb"),
    (BakeOptions(mode="unshadowed", order=3), True, ".npz"),
]


@pytest.mark.parametrize("opt, store_all, suffix", CASES)
def test_streamed_file_equals_in_memory_bake(tmp_path, scene, opt, store_all, suffix):
    plane, ball = scene
    ref = tmp_path / f"ref{suffix}"
    save_bake(ref, bake_mesh(plane, opt, blockers=[ball], store_all=store_all, source="plane.obj"))
    for block_rays in (1 << 17, 333):  # one block, or many ragged ones: the same bytes
        out = tmp_path / f"s{block_rays}{suffix}"
        r = bake_streamed(plane, out, opt, blockers=[ball], store_all=store_all, source="plane.obj",
                          block_rays=block_rays)  # fmt: skip
        assert out.read_bytes() == ref.read_bytes(), (opt.mode, block_rays)
        assert r.blocks >= 1 and r.resumed_blocks == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([ref.name, f"s131072{suffix}", f"s333{suffix}"])


def test_write_npz_equals_deterministic_npz(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {
        "text": np.array("prtkit"),
        "n": np.array(7),
        "big": rng.standard_normal((5000, 3, 4)).astype(np.float32),
        "fortran": np.asfortranarray(rng.standard_normal((30, 7))),
        "ints": np.arange(1000, dtype=np.uint32).reshape(-1, 4),
    }
    path = tmp_path / "x.npz"
    write_npz(path, arrays, chunk=1000)  # many slices of every large member
    assert path.read_bytes() == deterministic_npz(arrays)
    with np.load(io.BytesIO(path.read_bytes())) as z:
        for k, v in arrays.items():
            np.testing.assert_array_equal(z[k], v)


def test_lazy_casts_write_the_same_bytes_without_a_whole_copy(tmp_path):
    import tracemalloc

    from prtkit.kinds.sh.npz import Cast

    rng = np.random.default_rng(1)
    pos = rng.standard_normal((200_000, 3))  # float64, as a Mesh holds them
    faces = rng.integers(0, 200_000, (150_000, 3))  # int64
    eager = {"positions": pos.astype(np.float32), "faces": faces.astype(np.uint32), "tiny": np.arange(3.0)}
    lazy = {"positions": Cast(pos, np.float32), "faces": Cast(faces, np.uint32), "tiny": Cast(np.arange(3.0), float)}
    path = tmp_path / "lazy.npz"
    tracemalloc.start()
    write_npz(path, lazy, chunk=1 << 16)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert path.read_bytes() == deterministic_npz(eager)
    assert peak < 0.25 * eager["positions"].nbytes  # slices only: no whole float32 copy (2.4 MB)


def test_should_stream_threshold(scene):
    plane, _ = scene
    opt = BakeOptions(order=4)
    assert transfer_bytes(1_000_000, opt) == 64_000_000
    assert (
        transfer_bytes(10, BakeOptions(mode="interreflected", order=2, channels=3), store_all=True)
        == 3 * 10 * 3 * 4 * 4
    )
    assert not should_stream(plane, opt)
    big = type(plane)(np.zeros((1 << 20, 3)), plane.faces, np.zeros((1 << 20, 3)))
    assert should_stream(big, opt)
    assert not should_stream(big, opt, material=object())
    assert not should_stream(big, BakeOptions(mode="subsurface"))


def test_cli_streams_by_itself_past_the_threshold(tmp_path, monkeypatch, capsys):
    from prtkit.cli import main

    obj = tmp_path / "ball.obj"
    import trimesh

    trimesh.creation.icosphere(2).export(obj)
    args = ["bake", str(obj), "--rays", "8", "--order", "2"]
    assert main([*args, "-o", str(tmp_path / "a.npz")]) == 0
    assert "streamed" not in capsys.readouterr().err
    monkeypatch.setattr(stream, "STREAM_BYTES", 1)
    assert main([*args, "-o", str(tmp_path / "b.npz")]) == 0
    assert "streamed" in capsys.readouterr().err
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--stream", "--material", "glossy"], "--stream: a glossy bake does not stream"),
        (["--resume", "--mode", "subsurface", "--material-preset", "skin1"], "--resume: mode subsurface"),
        (["--stream", "--basis", "wavelet"], "--stream applies to --basis sh only"),
        (["--scheduler", "local:0"], "local:N needs N workers"),
        (["--scheduler", "local:x"], "local:N needs N workers"),
    ],
)
def test_cli_refusals(tmp_path, extra, message):
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(obj)
    out = tmp_path / "out.npz"
    r = run_prtkit(["bake", obj, "-o", out, "--rays", "4", *extra])
    assert_refused(r, tmp_path, [out, tmp_path / "out.npz.partial"], message)


def test_cli_batch_refuses_stream(tmp_path):
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(1).export(obj)
    r = run_prtkit(["bake", obj, "--out-dir", tmp_path, "--stream"])
    assert_refused(r, tmp_path, [tmp_path / "ball.npz"], "--stream applies to one mesh")


def test_cli_stream_keeps_glb_bits(tmp_path):
    import trimesh

    obj = tmp_path / "ball.obj"
    trimesh.creation.icosphere(2).export(obj)
    args = ["bake", obj, "--rays", "8", "--order", "3", "--glb-bits", "16"]
    assert run_prtkit([*args, "-o", tmp_path / "a.glb"]).returncode == 0
    r = run_prtkit([*args, "-o", tmp_path / "b.glb", "--stream"])
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "a.glb").read_bytes() == (tmp_path / "b.glb").read_bytes()
