"""A material chosen at relight time on a shadowed wavelet bake: triple products (Ng, Ramamoorthi & Hanrahan 2004).

Scene (as tests/kinds/test_wavelet_glossy.py): the sphere over a plane of examples/wavelet_vs_sh.py, a sky with a
2.5 degree sun, on an 8 x 8 x 6 cube; material D = 0.3, S = 0.7, prtkit's Phong lobe (E + 1)/(2 pi)
max(R.w, 0)^E about the reflected view direction.  The reference is written here: per vertex, a direct sum
over 2 x 2 sub-texels of every cube texel of light x visibility (its own rays through the Embree scene) x
(D/pi cos + S lobe) x solid angle.  One bake serves two lobes: the material changes without a re-bake.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from hostile import Result, assert_refused
from prtkit import wavelet
from prtkit.cli import main
from prtkit.errors import ParameterError
from prtkit.geometry.raycast import RayScene, ray_epsilon
from prtkit.io.images import write_image
from prtkit.kinds.registry import load_any, save_bake
from prtkit.kinds.sh.build import bake_mesh
from prtkit.kinds.wavelet.build import bake_wavelet_mesh
from prtkit.kinds.wavelet.kind import relight as relight_kind
from prtkit.kinds.wavelet.triple import relight_triple_bake, triple_material
from prtkit.lights.envmap import load_environment
from prtkit.lights.wavelet import cube_light, environment_cube, project_wavelet
from prtkit.transfer import BakeOptions

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))
from wavelet_vs_sh import scene, sky_sun  # noqa: E402

N, D, S = 8, 0.3, 0.7
EYE = np.array([0.0, 2.5, 5.0])
TERMS = (4, 16, 64, 288)  # 288 = 6 N^2: every term


def reference(mesh, cube, e):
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
        f = D / math.pi * c[up] + S * (e + 1) / (2 * math.pi) * np.maximum(d[up] @ r, 0.0) ** e
        out[v] = (f * vis * w[up]) @ lp[up]
    return out


def rel(b, ref):
    return float(np.sqrt(np.sum((b - ref) ** 2) / np.sum(ref**2)))


@pytest.fixture(scope="module")
def setup():
    mesh = scene(9, 12)
    cube = environment_cube(sky_sun(128), N)
    bake = bake_wavelet_mesh(mesh, BakeOptions(mode="shadowed", quiet=True), cube_size=N, bits=16)
    return mesh, cube, bake


@pytest.mark.parametrize("exponent", [8.0, 30.0])
def test_against_the_reference_and_the_error_falls_with_terms(setup, exponent):
    mesh, cube, bake = setup
    ref = reference(mesh, cube, exponent)
    light = cube_light(cube)
    mat = triple_material("glossy", f"phong:{exponent:g}", specular=[S], diffuse=[D])
    err = {}
    for t in TERMS:
        lt = light.all_terms() if t == 6 * N * N else light.terms(t)
        err[t] = rel(relight_triple_bake(bake, lt, mat, EYE, t), ref)
    print(f"\nphong:{exponent:g} relative RMS by terms: {err}")
    for a, b in zip(TERMS, TERMS[1:]):
        assert err[b] < err[a] + 1e-3, err
    assert err[4] > 2 * err[288]
    # Stated tolerance: per-texel visibility (the bake's) against the reference's per-sub-texel rays.
    assert err[288] < 0.03, err


def test_all_terms_is_the_texel_sum_of_the_bakes_own_factors(setup):
    """With every term the product equals the pixel-domain sum of L x V x rho built here from the bake."""
    mesh, cube, bake = setup
    m = 6 * N * N
    from prtkit.relight.wavelet_triple import brdf_cubes, visibility_cubes

    mat = triple_material("glossy", "phong:20", specular=[1.0], diffuse=[0.0])
    got = relight_triple_bake(bake, cube_light(cube).all_terms(), mat, EYE)
    rows = bake.transfer.to_dense()[:, 0]
    vis = visibility_cubes(rows, mesh.normals, N)
    view = (EYE - mesh.positions) / np.linalg.norm(EYE - mesh.positions, axis=1, keepdims=True)
    rho = brdf_cubes(mat.lobe, mesh.normals, view, N)
    want = (vis * rho) @ cube.reshape(m, 3)
    assert np.allclose(got, want, rtol=1e-5, atol=1e-6)


def run(args, capsys):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return Result(rc, out, err)


def test_cli_route_matches_the_api(setup, tmp_path, capsys):
    mesh, cube, bake = setup
    save_bake(tmp_path / "w.npz", bake)
    write_image(tmp_path / "sky.hdr", sky_sun(64).pixels.astype(np.float32))
    args = ["relight", tmp_path / "w.npz", "--light", tmp_path / "sky.hdr", "--material", "glossy"]
    args += ["--lobe", "phong:20", "--specular", "0.7", "--diffuse", "0.3", "--view", "0,2.5,5", "--terms", "64"]
    r = run([*args, "-o", tmp_path / "out.npz"], capsys)
    assert r.returncode == 0, r.stderr
    with np.load(tmp_path / "out.npz") as f:
        got = f["radiance"]
    light = project_wavelet(load_environment(tmp_path / "sky.hdr"), N).terms(64, "area")
    mat = triple_material("glossy", "phong:20", specular=[0.7], diffuse=[0.3])
    back = load_any(tmp_path / "w.npz")  # the file's float32 positions and normals
    want = relight_triple_bake(back, light, mat, EYE, 64)
    assert np.array_equal(got, want)
    assert np.allclose(want, relight_triple_bake(bake, light, mat, EYE, 64), rtol=1e-4, atol=1e-6)
    api = relight_kind(back, tmp_path / "sky.hdr", eye=EYE, terms=64, material=mat)
    assert np.array_equal(api, want)
    r = run([*args[:-2], "-o", tmp_path / "out.ply"], capsys)  # all light terms from the map's default 200
    assert r.returncode == 0, r.stderr


def test_bad_input_is_refused_in_one_line(setup, tmp_path, capsys):
    mesh, cube, bake = setup
    write_image(tmp_path / "sky.hdr", sky_sun(32).pixels.astype(np.float32))
    save_bake(tmp_path / "w.npz", bake)
    small = scene(4, 6)
    save_bake(tmp_path / "sh.npz", bake_mesh(small, BakeOptions(mode="unshadowed", order=2, quiet=True)))
    save_bake(
        tmp_path / "ir.npz",
        bake_wavelet_mesh(small, BakeOptions(mode="interreflected", bounces=1, quiet=True), cube_size=4, bits=16),
    )
    save_bake(
        tmp_path / "col.npz",
        bake_wavelet_mesh(
            small, BakeOptions(mode="shadowed", channels=3, quiet=True), cube_size=4, albedo=[0.5, 0.2, 0.1]
        ),
    )
    base = ["--light", tmp_path / "sky.hdr", "-o", tmp_path / "o.npz"]
    glossy = ["--material", "glossy", "--view", "0,2.5,5"]
    cases = [
        (["relight", tmp_path / "sh.npz", *base, *glossy], "--material applies to shadowed wavelet bakes only"),
        (["relight", tmp_path / "w.npz", *base, "--material", "glossy"], "--view: a glossy material needs"),
        (["relight", tmp_path / "ir.npz", *base, *glossy], "--material: needs a shadowed"),
        (["relight", tmp_path / "col.npz", *base, *glossy], "--material: needs a wavelet bake of albedo 1"),
        (["relight", tmp_path / "w.npz", *base, "--lobe", "phong:20"], "--lobe: applies with --material glossy"),
        (["relight", tmp_path / "w.npz", *base, *glossy, "--lobe", "cook:3"], "--lobe: expected phong:E"),
        (["relight", tmp_path / "w.npz", *base, *glossy, "--set", "shadowed"], "--set: applies to SH bakes"),
    ]
    for args, message in cases:
        assert_refused(run(args, capsys), tmp_path, [tmp_path / "o.npz"], message)
    with pytest.raises(ParameterError, match="material"):
        triple_material("mirror")
