"""CPCA of glossy wavelet bakes, one compression per row set (Liu et al. 2004, section 5).

* The relight from the compressed form equals decompress-then-relight, computed here in numpy (dense
  reconstruction m_c + sum_j w_j e_cj of every row, dotted with the light's dense coefficients).
* Its error against the uncompressed relight falls as clusters and principal vectors are added.
* Files: the compressed .npz round-trips, the CLI compresses, relights and refuses bad input in one line.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.io.npz import NpzReader, deterministic_npz
from prtkit.kinds.registry import kind_of, load_any, save_bake
from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh, relight_wavelet_glossy_bake
from prtkit.kinds.wavelet_glossy.compress import compress_wavelet_glossy_bake
from prtkit.lights.wavelet import cube_light, environment_cube
from prtkit.relight.glossy import view_directions
from prtkit.relight.wavelet_glossy import shade_wavelet_glossy
from prtkit.transfer import BakeOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
from wavelet_vs_sh import scene, sky_sun  # noqa: E402

N = 4
EYE = np.array([0.0, 2.5, 5.0])


@pytest.fixture(scope="module")
def setup():
    mesh = scene(7, 10)
    bake = bake_wavelet_glossy_mesh(
        mesh, BakeOptions(mode="shadowed", quiet=True), lobe="phong:30", diffuse=0.3, specular=0.7,
        brdf_terms=4, brdf_resolution=16, cube_size=N, bits=16,
    )  # fmt: skip
    light = cube_light(environment_cube(sky_sun(64), N)).terms(60)
    return bake, light


def _rel(a, b):
    return float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)))


@pytest.mark.parametrize("bits", [32, 16])
def test_compressed_relight_is_decompress_then_relight(setup, bits):
    bake, light = setup
    small = compress_wavelet_glossy_bake(bake, 6, 3, bits=bits)
    assert small.transfer.nnz == 0 and len(small.compressed) == bake.rows_per_vertex
    dense_light = light.dense()  # (3, 6 N^2), zero outside the kept terms
    y = np.stack([ct.decompress()[:, 0].astype(np.float64) @ dense_light.T for ct in small.compressed], axis=1)
    view = view_directions(bake.positions, EYE)
    want = shade_wavelet_glossy(y, bake.brdf, bake.normals, view, bake.diffuse, bake.specular)
    got = relight_wavelet_glossy_bake(small, light, EYE)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-5 * float(np.abs(want).max()))


def test_error_falls_with_clusters_and_vectors(setup):
    bake, light = setup
    ref = relight_wavelet_glossy_bake(bake, light, EYE).astype(np.float64)
    steps = [(1, 0), (1, 2), (4, 4), (16, 8), (16, 16)]
    err = [_rel(relight_wavelet_glossy_bake(compress_wavelet_glossy_bake(bake, c, m, bits=32), light, EYE), ref)
           for c, m in steps]  # fmt: skip
    print(f"\nrelative RMS error vs uncompressed, (clusters, vectors) {steps}: {np.round(err, 4).tolist()}")
    for a, b in zip(err, err[1:]):
        assert b <= a * 1.05 + 1e-4, err
    assert err[-1] < 0.2 * err[0] and err[-1] < 0.05, err


def test_file_round_trip_and_tampering(setup, tmp_path):
    bake, light = setup
    small = compress_wavelet_glossy_bake(bake, 4, 2, bits=16)
    p = tmp_path / "c.npz"
    save_bake(p, small)
    assert kind_of(p).name == "wavelet_glossy"
    back = load_any(p)
    assert back.compressed is not None and back.compressed[0].bits == 16
    np.testing.assert_allclose(
        relight_wavelet_glossy_bake(back, light, EYE), relight_wavelet_glossy_bake(small, light, EYE), rtol=1e-5,
        atol=1e-6,
    )  # fmt: skip
    with NpzReader(p) as z:
        arrays = {k: z.read(k) for k in z.names}
    for name, bad in (
        ("k0_cpca_means", arrays["k0_cpca_means"][:, :-1]),
        ("k1_cpca_labels", arrays["k1_cpca_labels"][:-1]),
        ("cpca_sets", np.array(2)),
    ):
        q = tmp_path / f"bad_{name}.npz"
        q.write_bytes(deterministic_npz({**arrays, name: bad}))
        with pytest.raises(InputError, match="cpca"):
            load_any(q)
    q = tmp_path / "missing.npz"
    q.write_bytes(deterministic_npz({k: v for k, v in arrays.items() if k != "k2_cpca_bases"}))
    with pytest.raises(InputError, match="k2_cpca_bases"):
        load_any(q)


def test_cli_compress_relight_and_refusals(setup, tmp_path, capsys):
    bake, _ = setup
    src, small, rad = tmp_path / "g.npz", tmp_path / "s.npz", tmp_path / "r.npz"
    save_bake(src, bake)
    assert main(["compress", str(src), "--clusters", "4", "--pca", "4", "-o", str(small)]) == 0
    assert "row radiance RMS error" in capsys.readouterr().err
    assert main(["relight", str(small), "--light", "venice_sunset", "--view", "0,2.5,5", "-o", str(rad), "-q"]) == 0
    with np.load(rad) as f:
        assert f["radiance"].shape == (bake.n_vertices, 3) and np.all(np.isfinite(f["radiance"]))
    assert main(["info", str(small), "--json"]) == 0
    assert '"compression": "cpca"' in capsys.readouterr().out
    refusals = [
        (["compress", src, "--clusters", 10**6, "-o", tmp_path / "x.npz"], "--clusters"),
        (["compress", src, "--pca", 10**5, "-o", tmp_path / "x.npz"], "--pca"),
        (["compress", small, "-o", tmp_path / "x.npz"], "already compressed"),
        (["compress", src, "-o", tmp_path / "x.glb"], ".npz"),
        (
            [
                "relight",
                small,
                "--light",
                "venice_sunset",
                "--view",
                "0,2,5",
                "--weighting",
                "transport",
                "-o",
                tmp_path / "x.npz",
            ],
            "--weighting",
        ),  # fmt: skip
    ]
    capsys.readouterr()
    for args, word in refusals:
        assert main([str(a) for a in args]) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0], err
        assert not (tmp_path / "x.npz").exists() and not (tmp_path / "x.glb").exists()
