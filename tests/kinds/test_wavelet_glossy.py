"""Glossy wavelet bakes (separable BRDF x Haar wavelets, Liu et al. 2004) against an independent reference.

Scene (as examples/wavelet_vs_sh.py): a sphere over a plane in one mesh, a sky with a 2.5 degree sun, on a
16 x 16 x 6 cube; material D = 0.3, S = 0.7 and prtkit's Phong lobe of exponent 50 (GlossyMaterial's,
(E + 1)/(2 pi) max(R.w, 0)^E about the reflected view direction).  The reference is written here: per vertex,
a direct sum over 2 x 2 sub-texels of every cube texel of light x visibility (its own rays through the Embree
scene) x (D/pi cos + S lobe) x solid angle.  Numbers measured on this scene (relative RMS, highlight = the
vertices whose reflected view direction is within 15 degrees of the sun) are in docs/wavelet.md.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from prtkit import sh, wavelet
from prtkit.cli import main
from prtkit.errors import InputError
from prtkit.geometry.raycast import RayScene, ray_epsilon
from prtkit.io.npz import NpzReader, deterministic_npz
from prtkit.kinds.registry import kind_of, load_any, save_bake
from prtkit.kinds.wavelet_glossy import bake_wavelet_glossy_mesh, relight_wavelet_glossy_bake
from prtkit.lights.wavelet import cube_light, environment_cube
from prtkit.relight import relight_glossy
from prtkit.transfer import BakeOptions, GlossyMaterial, bake_glossy

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
from wavelet_vs_sh import SUN_DIR, scene, sky_sun  # noqa: E402

N, E, D, S = 16, 50.0, 0.3, 0.7
EYE = np.array([0.0, 2.5, 5.0])
KS = (1, 2, 4, 8, 16, 32)


def reference(mesh, cube):
    """Per-vertex exit radiance toward EYE by direct summation over sub-texels (no prtkit product code)."""
    dirs, omega = wavelet.supersample(N, 2)
    d, w = dirs.reshape(-1, 3), omega.reshape(-1)
    lp = np.repeat(cube.reshape(-1, 3), 4, axis=0)
    rs = RayScene(mesh.positions, mesh.faces)
    eps = ray_epsilon(float(np.linalg.norm(np.ptp(mesh.positions, axis=0))))
    out = np.zeros((mesh.n_vertices, 3))
    for v in range(mesh.n_vertices):
        n, p = mesh.normals[v], mesh.positions[v]
        view = (EYE - p) / np.linalg.norm(EYE - p)
        r = 2 * np.dot(n, view) * n - view
        c = d @ n
        up = c > 0
        o = np.repeat((p + eps * n)[None], int(up.sum()), 0).astype(np.float32)
        vis = ~rs.occluded(o, d[up].astype(np.float32))
        f = D / math.pi * c[up] + S * (E + 1) / (2 * math.pi) * np.maximum(d[up] @ r, 0.0) ** E
        out[v] = (f * vis * w[up]) @ lp[up]
    return out


@pytest.fixture(scope="module")
def setup():
    mesh = scene(13, 20)
    cube = environment_cube(sky_sun(256), N)
    ref = reference(mesh, cube)
    view = (EYE - mesh.positions) / np.linalg.norm(EYE - mesh.positions, axis=1, keepdims=True)
    r = 2 * np.einsum("ij,ij->i", mesh.normals, view)[:, None] * mesh.normals - view
    hl = r @ SUN_DIR > math.cos(math.radians(15.0))
    bake = bake_wavelet_glossy_mesh(
        mesh, BakeOptions(mode="shadowed", quiet=True), lobe=f"phong:{E:g}", diffuse=D, specular=S,
        brdf_terms=max(KS), cube_size=N, bits=16,
    )  # fmt: skip
    return mesh, cube, ref, hl, bake


def errors(b, ref, hl):
    rel = lambda m: float(np.sqrt(np.sum((b[m] - ref[m]) ** 2) / np.sum(ref[m] ** 2)))  # noqa: E731
    return rel(hl), rel(np.ones(len(ref), bool))


def test_against_the_reference_and_sh_glossy(setup):
    mesh, cube, ref, hl, bake = setup
    assert hl.sum() >= 6
    light = cube_light(cube)
    sep = {k: errors(relight_wavelet_glossy_bake(bake, light.all_terms(), EYE, brdf_terms=k), ref, hl) for k in KS}
    top = {k: errors(relight_wavelet_glossy_bake(bake, light.terms(200), EYE, brdf_terms=k), ref, hl) for k in KS}
    # The SH glossy bake of order 6 with the same light (projected from the same cube).
    dirs, omega = wavelet.supersample(N, 2)
    d = dirs.reshape(-1, 3)
    lsh = sh.eval_basis(d, 6).T @ (np.repeat(cube.reshape(-1, 3), 4, axis=0) * omega.reshape(-1, 1))
    mat = GlossyMaterial("phong", E, (D,) * 3, (S,) * 3)
    m6 = bake_glossy(mesh, mat, BakeOptions(mode="shadowed", order=6, rays=1024, quiet=True)).transfer
    sh6 = errors(relight_glossy(m6, lsh, mesh.normals, mesh.positions, EYE, mat), ref, hl)
    print(f"\nseparable (highlight, overall), all light terms: {sep}\n200 terms: {top}\nSH order 6: {sh6}")
    for a, b in zip(KS, KS[1:]):  # the error falls with K, near the highlight and overall
        assert sep[b][0] < sep[a][0] + 0.01 and sep[b][1] < sep[a][1] + 0.01, (a, b, sep)
    assert sep[32][0] < 0.5 * sep[1][0] and sep[32][1] < 0.6 * sep[1][1]
    # Stated tolerances (measured 0.57 / 0.63 at K = 8, 0.22 / 0.39 at K = 32).
    assert sep[8][0] < 0.65 and sep[8][1] < 0.7
    assert sep[32][0] < 0.3 and sep[32][1] < 0.45
    # SH order 6 measures 0.44 / 0.53: the separable relight beats it near the highlight from K = 16 to 32 on;
    # a Phong 50 lobe is not separable into 8 terms (docs/wavelet.md).
    assert sep[32][0] < sh6[0] - 0.1 and sep[32][1] < sh6[1]
    assert sep[8][0] > sh6[0]
    for k in KS:  # a 200-term light is as good as all 1536 terms here
        assert abs(top[k][0] - sep[k][0]) < 0.02 and abs(top[k][1] - sep[k][1]) < 0.02


def test_bit_identical_across_threads_and_blocks():
    mesh = scene(5, 8)
    kw = dict(lobe="phong:50", diffuse=D, specular=S, brdf_terms=4, brdf_resolution=16, cube_size=8)
    a = bake_wavelet_glossy_mesh(mesh, BakeOptions(mode="shadowed", threads=1, quiet=True), block_vertices=7, **kw)
    b = bake_wavelet_glossy_mesh(mesh, BakeOptions(mode="shadowed", threads=2, quiet=True), block_vertices=64, **kw)
    c = bake_wavelet_glossy_mesh(mesh, BakeOptions(mode="shadowed", threads=2, quiet=True), **kw)
    for x in (b, c):
        for name in ("indptr", "rows", "values", "step"):
            assert np.array_equal(getattr(a.transfer, name), getattr(x.transfer, name)), name
    light = cube_light(environment_cube(sky_sun(64), 8)).terms(100)
    r1 = relight_wavelet_glossy_bake(a, light, EYE, backend="numba", threads=1)
    r2 = relight_wavelet_glossy_bake(c, light, EYE, backend="numba", threads=2)
    assert np.array_equal(r1, r2)


def test_file_round_trip_registry_and_refusals(tmp_path):
    mesh = scene(5, 8)
    bake = bake_wavelet_glossy_mesh(
        mesh, BakeOptions(mode="unshadowed", quiet=True), lobe="ward:0.3", brdf_terms=3, brdf_resolution=16,
        cube_size=4, bits=8,
    )  # fmt: skip
    p = tmp_path / "g.npz"
    save_bake(p, bake)
    assert kind_of(p).name == "wavelet_glossy"
    back = load_any(p)
    light = cube_light(environment_cube(sky_sun(64), 4))
    # Equal to float32 rounding (the file stores positions, hence the view directions, as float32).
    b0, b1 = relight_wavelet_glossy_bake(bake, light, EYE), relight_wavelet_glossy_bake(back, light, EYE)
    assert np.allclose(b0, b1, rtol=1e-5, atol=1e-7)
    assert np.array_equal(back.transfer.values, bake.transfer.values)
    assert back.meta["material"]["lobe"] == "ward" and back.rows_per_vertex == 4
    with NpzReader(p) as z:
        arrays = {k: z.read(k) for k in ("format", "version", "basis", "positions", "normals", "faces", "mode",
                                        "meta", "cube_size", "bits", "brdf_terms", "diffuse_row", "diffuse",
                                        "specular", "brdf_view", "brdf_light", "brdf_sigma", "wavelet_indptr",
                                        "wavelet_rows", "wavelet_values", "wavelet_step")}  # fmt: skip
    for name, bad in (("brdf_view", arrays["brdf_view"][:, :-1]), ("wavelet_step", arrays["wavelet_step"][:-1])):
        q = tmp_path / f"bad_{name}.npz"
        q.write_bytes(deterministic_npz({**arrays, name: bad}))
        with pytest.raises(InputError, match=name):
            load_any(q)


def test_cli_bake_and_relight(tmp_path, capsys):
    import trimesh

    trimesh.creation.icosphere(2).export(tmp_path / "ico.obj")
    out, rad = tmp_path / "g.npz", tmp_path / "r.npz"
    base = ["bake", tmp_path / "ico.obj", "--basis", "wavelet", "--cube-size", 8, "--material", "glossy"]
    assert main([str(a) for a in [*base, "--lobe", "phong:50", "--brdf-terms", 4, "--mode", "shadowed", "--quiet",
                                  "-o", out]]) == 0  # fmt: skip
    assert main(["relight", str(out), "--light", "venice_sunset", "--view", "0,2,5", "--terms", "100", "-o",
                 str(rad), "--quiet"]) == 0  # fmt: skip
    with np.load(rad) as f:
        assert f["radiance"].shape == (162, 3) and np.all(np.isfinite(f["radiance"]))
    capsys.readouterr()
    refusals = [
        (["relight", out, "--light", "venice_sunset", "-o", tmp_path / "x.npz"], "--view"),
        ([*base[:-2], "--brdf-terms", 3, "-o", tmp_path / "y.npz"], "--brdf-terms"),
        ([*base, "-o", tmp_path / "y.ply"], ".npz or .glb"),
        ([*base, "--channels", 3, "-o", tmp_path / "y.npz"], "--channels 3"),
    ]
    for args, word in refusals:
        assert main([str(a) for a in args]) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and word in err[0], err
