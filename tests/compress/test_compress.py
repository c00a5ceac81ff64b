"""PCA, VQ and CPCA against exact subspaces, sklearn, and the uncompressed relight."""

import numpy as np
import pytest

from meshes import icosphere
from prtkit.cli import main
from prtkit.compress import compress_transfer, cpca, pca
from prtkit.errors import InputError
from prtkit.kinds.registry import load_bake, save_bake
from prtkit.kinds.sh.model import Bake
from prtkit.relight import relight
from prtkit.resources import hdri_dir


def subspace_data(rng, n=500, d=12, m=3, noise=0.0):
    basis, _ = np.linalg.qr(rng.normal(size=(d, m)))
    mean = rng.normal(size=d)
    x = mean + rng.normal(size=(n, m)) * [5, 2, 1][:m] @ basis.T
    return x + noise * rng.normal(size=x.shape), basis, mean


@pytest.mark.parametrize("method", ["eig", "svd"])
def test_pca_recovers_known_subspace(rng, method):
    x, basis, _ = subspace_data(rng)
    r = pca(x, 3, method=method)
    # The principal subspace equals the generating one: projector difference ~ 0.
    assert np.allclose(r.components.T @ r.components, basis @ basis.T, atol=1e-10)
    assert np.allclose(r.reconstruct(r.weights(x)), x, atol=1e-10)
    assert np.isclose(r.explained_ratio.sum(), 1.0)
    assert np.all(np.diff(r.explained_variance) <= 1e-12)


def test_pca_eig_and_svd_agree_with_sklearn(rng):
    from sklearn.decomposition import PCA

    x, _, _ = subspace_data(rng, noise=0.1)
    a, b = pca(x, 4, method="eig"), pca(x, 4, method="svd")
    ref = PCA(4).fit(x)
    assert np.allclose(a.explained_variance, b.explained_variance)
    assert np.allclose(b.explained_variance * len(x) / (len(x) - 1), ref.explained_variance_)
    for u, v, w in zip(a.components, b.components, ref.components_):
        assert abs(abs(u @ w) - 1) < 1e-8 and abs(abs(v @ w) - 1) < 1e-8


def test_cpca_k1_equals_pca(rng):
    x, _, _ = subspace_data(rng, noise=0.2)
    labels, means, bases, w, _ = cpca(x, 1, 2)
    r = pca(x, 2)
    assert np.all(labels == 0)
    assert np.allclose(means[0], r.mean)
    assert np.allclose(np.abs(bases[0] @ r.components.T), np.eye(2), atol=1e-8)


def test_vq_matches_kmeans(rng):
    from sklearn.cluster import KMeans

    x, _, _ = subspace_data(rng, noise=0.2)
    labels, means, _, _, _ = cpca(x, 5, 0, seed=3)
    km = KMeans(5, n_init=1, random_state=3).fit(x)
    assert np.allclose(np.sort(means, axis=0), np.sort(km.cluster_centers_, axis=0), atol=1e-6)


def test_full_rank_reconstructs_exactly(rng):
    t = rng.normal(size=(200, 3, 4)).astype(np.float32)
    ct = compress_transfer(t, 3, 12)
    assert np.allclose(ct.decompress(), t, atol=1e-5)


def test_error_falls_with_k_and_m(rng):
    # Piecewise-low-rank data: 4 clusters, each on its own 2-D affine subspace.
    parts = [subspace_data(np.random.default_rng(i), n=150, d=9, m=2)[0] + 10 * i for i in range(4)]
    x = np.vstack(parts).reshape(-1, 1, 9)
    errs = {}
    for k, m in [(1, 1), (1, 2), (2, 2), (4, 1), (4, 2)]:
        ct = compress_transfer(x, k, m, seed=1)
        errs[(k, m)] = float(np.mean((ct.decompress() - x) ** 2))
    assert errs[(1, 2)] < errs[(1, 1)] and errs[(2, 2)] < errs[(1, 2)] and errs[(4, 2)] < errs[(4, 1)]
    assert errs[(4, 2)] < 1e-8 * errs[(1, 1)]  # the true structure is found exactly


def sample_bake(rng, c=3, order=3):
    m = icosphere(2)
    t = (rng.normal(size=(m.n_vertices, c, order * order)) * np.linspace(1, 0.1, order * order)).astype(np.float32)
    return Bake(m.positions, m.normals, m.faces, t, order, "shadowed", {"shadowed": t}, {})


@pytest.mark.parametrize("bits", [32, 16, 8])
def test_compressed_relight_equals_decompress_then_relight(rng, bits):
    b = sample_bake(rng)
    L = rng.normal(size=(9, 3))
    ct = compress_transfer(b.transfer, 8, 3, bits=bits)
    assert np.allclose(ct.relight(L), relight(ct.decompress(), L), atol=1e-5)


@pytest.mark.parametrize("bits", [16, 8])
def test_quantised_round_trip_within_stated_error(tmp_path, rng, bits):
    b = sample_bake(rng)
    ct32 = compress_transfer(b.transfer, 8, 3, bits=32)
    ctq = compress_transfer(b.transfer, 8, 3, bits=bits)
    qmax = 2 ** (bits - 1) - 1
    # Each stored value is off by at most half a step of its scale.
    assert np.all(np.abs(ctq.vertex_weights() - ct32.weights) <= 0.5 * ctq.weight_scale[ctq.labels] + 1e-6)
    assert np.all(np.abs(ctq.cluster_bases() - ct32.bases) <= 0.5 * ctq.basis_scale[:, None, None] + 1e-6)
    assert ctq.nbytes() < ct32.nbytes()
    b.compressed = ctq
    b.transfer = ctq.decompress()
    b.sets = {b.mode: b.transfer}
    save_bake(tmp_path / "q.npz", b)
    r = load_bake(tmp_path / "q.npz")
    assert r.compressed.bits == bits
    assert np.array_equal(r.compressed.weights, ctq.weights)
    assert np.allclose(r.transfer, ct32.decompress(), atol=4 * np.abs(b.transfer).max() / qmax)


def test_corrupt_compressed_files_rejected(tmp_path, rng):
    b = sample_bake(rng)
    ct = compress_transfer(b.transfer, 4, 2, bits=16)
    b.compressed, b.transfer = ct, ct.decompress()
    b.sets = {b.mode: b.transfer}
    save_bake(tmp_path / "ok.npz", b)
    d = dict(np.load(tmp_path / "ok.npz"))
    bad = dict(d, cpca_labels=d["cpca_labels"].copy())
    bad["cpca_labels"][3] = 7  # only 4 clusters
    np.savez(tmp_path / "labels.npz", **bad)
    bad = dict(d, cpca_weights=d["cpca_weights"][:, :1])
    np.savez(tmp_path / "vectors.npz", **bad)
    bad = {k: v for k, v in d.items() if k != "cpca_weight_scale"}
    np.savez(tmp_path / "scale.npz", **bad)
    for name, match in [
        ("labels.npz", "cluster index out of range"),
        ("vectors.npz", "weights"),
        ("scale.npz", "weight_scale"),
    ]:
        with pytest.raises(InputError, match=match):
            load_bake(tmp_path / name)


def test_compress_cli(tmp_path, capsys):
    assert (
        main(
            [
                "bake",
                "assets/meshes/bunny.ply",
                "-o",
                str(tmp_path / "b.npz"),
                "--rays",
                "16",
                "--order",
                "3",
                "--quiet",
                "--channels",
                "3",
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        main(
            [
                "compress",
                str(tmp_path / "b.npz"),
                "-o",
                str(tmp_path / "s.npz"),
                "--clusters",
                "16",
                "--pca",
                "3",
                "--bits",
                "16",
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert "smaller" in err and "RMS" in err and "multiply-adds" in err
    assert main(["info", str(tmp_path / "s.npz")]) == 0
    assert "compression_ratio" in capsys.readouterr().out
    assert main(["compress", str(tmp_path / "b.npz"), "-o", str(tmp_path / "x.npz"), "--pca", "99"]) == 2
    assert "--pca" in capsys.readouterr().err and not (tmp_path / "x.npz").exists()


def test_bad_arguments(rng):
    with pytest.raises(ValueError, match="clusters"):
        cpca(rng.normal(size=(5, 3)), 6, 1)
    with pytest.raises(ValueError, match="pca"):
        cpca(rng.normal(size=(5, 3)), 1, 4)
    with pytest.raises(ValueError, match="bits"):
        compress_transfer(rng.normal(size=(5, 1, 4)), 1, 1, bits=12)
    with pytest.raises(ValueError, match="method"):
        pca(rng.normal(size=(5, 3)), 1, method="nipals")


def test_cluster_order_relight_is_a_permutation(rng):
    b = sample_bake(rng)
    L = rng.normal(size=(9, 3))
    ct = compress_transfer(b.transfer, 6, 2)
    assert np.allclose(ct.relight(L, cluster_order=True), ct.relight(L)[ct.cluster_permutation()])
    assert np.all(np.diff(ct.labels[ct.cluster_permutation()]) >= 0)


def test_compress_cli_glossy_matrices(tmp_path, capsys):
    assert (
        main(
            [
                "bake",
                "assets/meshes/bunny.ply",
                "--material",
                "glossy",
                "--order",
                "3",
                "--rays",
                "8",
                "--quiet",
                "-o",
                str(tmp_path / "g.npz"),
            ]
        )
        == 0
    )
    capsys.readouterr()
    assert (
        main(
            [
                "compress",
                str(tmp_path / "g.npz"),
                "-o",
                str(tmp_path / "gs.npz"),
                "--clusters",
                "4",
                "--pca",
                "2",
                "--iterations",
                "2",
            ]
        )
        == 0
    )
    assert "RMS" in capsys.readouterr().err
    small = load_bake(tmp_path / "gs.npz")
    assert small.compressed is not None and small.transfer.shape[2:] == (9, 9)


@pytest.mark.parametrize("bits", [32, 8])
def test_gl_render_from_compressed_form_equals_decompressed(rng, bits):
    # The vertex shader's M multiply-adds on the compressed data give the same image as the dense
    # shader on the decompressed transfer (linear output, no MSAA, so pixels compare exactly).
    from prtkit.runtimes.gl import CpcaPrtMesh, OffscreenRenderer, orbit_camera

    b = sample_bake(rng)
    ct = compress_transfer(b.transfer, 8, 3, bits=bits)
    L = rng.normal(size=(9, 3)) * 0.3
    L[0] += 2.0
    with OffscreenRenderer(96, 96, samples=0) as r:
        cam = orbit_camera(b.positions, 96, 96)
        got = r.render(CpcaPrtMesh(r, b.positions, b.faces, ct), L, cam, linear=True, background=(0, 0, 0))
        ref = r.render(r.mesh(b.positions, b.faces, ct.decompress()), L, cam, linear=True, background=(0, 0, 0))
    assert np.abs(ref).max() > 0.1
    assert np.max(np.abs(got - ref)) < 1e-4 * np.abs(ref).max() + 1e-5


def test_render_cli_uses_compressed_form(tmp_path, capsys, monkeypatch):
    import prtkit.runtimes.gl.cpca_gl as cg

    calls = []
    orig = cg.CpcaPrtMesh.__init__
    monkeypatch.setattr(cg.CpcaPrtMesh, "__init__", lambda self, *a, **k: (calls.append(1), orig(self, *a, **k))[1])
    assert (
        main(
            ["bake", "assets/meshes/bunny.ply", "-o", str(tmp_path / "b.npz"), "--rays", "8", "--order", "3", "--quiet"]
        )
        == 0
    )
    assert (
        main(
            [
                "compress",
                str(tmp_path / "b.npz"),
                "-o",
                str(tmp_path / "s.npz"),
                "--clusters",
                "8",
                "--pca",
                "2",
                "--quiet",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "render",
                str(tmp_path / "s.npz"),
                "--light",
                str(hdri_dir() / "lebombo_512.exr"),
                "--size",
                "64x64",
                "-o",
                str(tmp_path / "s.png"),
                "-q",
            ]
        )
        == 0
    )
    assert calls and (tmp_path / "s.png").stat().st_size > 0


@pytest.mark.parametrize("bits", [32, 16, 8])
def test_compressed_glb_round_trip(tmp_path, rng, bits):
    b = sample_bake(rng)
    ct = compress_transfer(b.transfer, 5, 3, bits=bits)
    b.compressed, b.transfer = ct, ct.decompress()
    b.sets = {b.mode: b.transfer}
    save_bake(tmp_path / "c.glb", b)
    r = load_bake(tmp_path / "c.glb")
    assert r.compressed is not None and r.compressed.bits == bits
    assert np.array_equal(r.compressed.weights, ct.weights) and r.compressed.weights.dtype == ct.weights.dtype
    assert np.array_equal(r.compressed.labels, ct.labels) and np.array_equal(r.compressed.bases, ct.bases)
    L = rng.normal(size=(9, 3))
    assert np.allclose(r.compressed.relight(L), ct.relight(L), atol=1e-6)
    # Stored in the file's own precision: 8-bit data makes a smaller file than 32-bit.
    if bits == 8:
        ct32 = compress_transfer(b.transfer, 5, 3, bits=32)
        b.compressed = ct32
        save_bake(tmp_path / "c32.glb", b)
        assert (tmp_path / "c.glb").stat().st_size < (tmp_path / "c32.glb").stat().st_size


@pytest.mark.parametrize("suffix", [".glb", ".npz"])
def test_vq_bake_without_pca_vectors_round_trips(tmp_path, rng, suffix):
    # --pca 0 (VQ): no weights at all; pygltflib drops the empty list of weight attributes on writing.
    from prtkit.kinds.sh.compressed import compress_bake

    small = compress_bake(sample_bake(rng), 4, 0, bits=32)
    save_bake(tmp_path / f"vq{suffix}", small)
    r = load_bake(tmp_path / f"vq{suffix}")
    assert r.compressed is not None and r.compressed.n_components == 0
    np.testing.assert_array_equal(r.compressed.labels, small.compressed.labels)
    # Each vertex's transfer is its cluster's mean: check against the means directly.
    means = small.compressed.cluster_means().reshape((4,) + small.transfer.shape[1:])
    np.testing.assert_allclose(r.transfer, means[small.compressed.labels], rtol=1e-6, atol=1e-7)
