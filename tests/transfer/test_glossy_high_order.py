"""Glossy transfer up to order 10 (issue 27): matrices, relight, memory refusals and files at orders 7..10.

References are written here, independent of prtkit's SH code and of its own quadrature
(``prtkit.transfer.hemisphere_matrix``): real SH from scipy's complex ``sph_harm_y`` in prtkit's convention
(docs/conventions.md: +Y polar axis, azimuth atan2(x, z), no Condon-Shortley phase), and Gauss-Legendre x
uniform-azimuth product quadrature over the hemisphere about each normal (exact for the polynomial
integrand y_i y_j; the hemisphere is the domain, so the clipped lobe is integrated without a kink).
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import sys
import tracemalloc
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from scipy.special import sph_harm_y

from hostile import assert_refused, run_prtkit
from meshes import icosphere
from prtkit import sh
from prtkit.errors import ParameterError
from prtkit.kinds.registry import load_any_bake
from prtkit.kinds.sh import bake_mesh, material_of, relight_glossy_bake
from prtkit.relight import relight_glossy
from prtkit.runtimes.engine import path as engine_path
from prtkit.runtimes.engine import source
from prtkit.transfer import BakeOptions, GlossyMaterial, bake_glossy
from prtkit.transfer import glossy as glossy_mod


def _real_sh(d: np.ndarray, order: int) -> np.ndarray:
    """(N, 3) unit directions -> (N, order**2) real orthonormal SH, index l(l+1)+m, prtkit's convention."""
    d = np.asarray(d, dtype=float)
    theta = np.arccos(np.clip(d[:, 1], -1.0, 1.0))  # polar angle from +Y
    phi = np.arctan2(d[:, 0], d[:, 2])  # math frame (x_m, y_m, z_m) = (z, x, y)
    out = np.empty((len(d), order * order))
    for l in range(order):
        out[:, l * (l + 1)] = sph_harm_y(l, 0, theta, phi).real
        for m in range(1, l + 1):
            y = sph_harm_y(l, m, theta, phi) * (-1) ** m  # undo scipy's Condon-Shortley phase
            out[:, l * (l + 1) + m] = math.sqrt(2) * y.real
            out[:, l * (l + 1) - m] = math.sqrt(2) * y.imag
    return out


def _hemisphere_nodes(n: np.ndarray, n_theta: int, n_phi: int) -> tuple[np.ndarray, np.ndarray]:
    """Directions (K, 3) and weights (K,) of a product rule over the hemisphere about unit ``n``."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    t = np.cross(n, a)
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    x, w = np.polynomial.legendre.leggauss(n_theta)
    c, wc = 0.5 * (x + 1.0), 0.5 * w
    p = (np.arange(n_phi) + 0.5) * 2 * math.pi / n_phi
    cc, pp = np.meshgrid(c, p, indexing="ij")
    s = np.sqrt(1 - cc * cc)
    d = (s * np.cos(pp))[..., None] * t + (s * np.sin(pp))[..., None] * b + cc[..., None] * n
    return d.reshape(-1, 3), np.repeat(wc, n_phi) * 2 * math.pi / n_phi


def _hemisphere_reference(normals: np.ndarray, order: int) -> np.ndarray:
    """(V, n2, n2): the integral of y_i y_j over the hemisphere about each normal (exact: degree 2n - 2)."""
    out = []
    for n in normals / np.linalg.norm(normals, axis=1, keepdims=True):
        d, w = _hemisphere_nodes(n, order + 2, 2 * order + 2)
        y = _real_sh(d, order)
        out.append((y * w[:, None]).T @ y)
    return np.array(out)


def test_the_reference_basis_is_orthonormal_and_prtkits_convention():
    d, w = _hemisphere_nodes(np.array([0.0, 1.0, 0.0]), 12, 24)
    d, w = np.vstack([d, d * [1, -1, 1]]), np.r_[w, w]  # the whole sphere
    y = _real_sh(d, 10)
    np.testing.assert_allclose((y * w[:, None]).T @ y, np.eye(100), atol=1e-12)
    rng = np.random.default_rng(1)
    u = rng.normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    np.testing.assert_allclose(sh.eval_basis(u, 10), _real_sh(u, 10), atol=1e-9)


@pytest.mark.parametrize("order, rays, tol", [(7, 1024, 0.008), (10, 2048, 0.012)])
def test_sphere_matrices_at_high_order_against_quadrature(order, rays, tol):
    m = icosphere(2)
    mat = GlossyMaterial()
    un = bake_glossy(m, mat, BakeOptions(mode="unshadowed", order=order)).transfer
    np.testing.assert_array_equal(un, np.broadcast_to(np.eye(order * order, dtype=np.float32), un.shape))
    sd = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=order, rays=rays, threads=1)).transfer
    assert sd.shape == (m.n_vertices, 1, order**2, order**2) and sd.dtype == np.float32
    ref = _hemisphere_reference(m.normals, order)
    err = np.abs(sd[:, 0] - ref)
    print(f"\norder {order}, {rays} rays: max |M - quadrature| {err.max():.4f}, mean {err.mean():.2e}")
    assert err.max() < tol
    np.testing.assert_allclose(sd[:, 0], np.swapaxes(sd[:, 0], 1, 2), atol=1e-6)
    # Convex: interreflection adds nothing at order 10 either (the chunked bounce gathers no hit).
    if order == 10:
        ir = bake_glossy(m, mat, BakeOptions(mode="interreflected", order=order, rays=64, bounces=1))
        np.testing.assert_array_equal(ir.transfer, ir.sets["shadowed"])


def _lobe_reference(normals, positions, eye, light_coeffs, exponent):
    """Direct quadrature of the glossy term: int_{n.w > 0} L(w) (e + 1)/(2 pi) max(R.w, 0)^e dw, per vertex."""
    order = math.isqrt(len(light_coeffs))
    out = []
    for n, p in zip(normals / np.linalg.norm(normals, axis=1, keepdims=True), positions):
        v = (eye - p) / np.linalg.norm(eye - p)
        r = 2 * (n @ v) * n - v
        d, w = _hemisphere_nodes(n, 48, 192)  # exact to 1e-14 against 96 x 384 nodes
        lobe = (exponent + 1) / (2 * math.pi) * np.maximum(d @ r, 0.0) ** exponent
        out.append(np.sum(w * (_real_sh(d, order) @ light_coeffs) * lobe))
    return np.array(out)


def test_phong_relight_error_falls_from_order_6_to_10():
    m = icosphere(2)
    e = 64.0
    mat = GlossyMaterial(lobe="phong", exponent=e, diffuse=(0.0, 0.0, 0.0), specular=(1.0, 1.0, 1.0))
    rng = np.random.default_rng(7)
    coeffs = 0.4 * rng.normal(size=16)  # a band-limited light (order 4): every order holds it exactly
    coeffs[0] = math.sqrt(4 * math.pi)
    eye = np.array([0.6, 1.2, 4.0])
    ref = _lobe_reference(m.normals, m.positions, eye, coeffs, e)
    front = np.einsum("ij,ij->i", m.normals, eye - m.positions) > 0  # the vertices the eye sees
    assert front.sum() > 40
    errs = {}
    for order in (6, 8, 10):
        L = np.zeros((order * order, 3))
        L[:16] = coeffs[:, None]
        M = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=order, rays=2048, threads=1)).transfer
        B = relight_glossy(M, L, m.normals, m.positions, eye, mat)[:, 0]
        errs[order] = float(np.sqrt(np.mean((B - ref)[front] ** 2) / np.mean(ref[front] ** 2)))
    print(f"\nPhong {e:g}, shadowed sphere, relative RMS error against direct quadrature: {errs}")
    assert errs[10] < 0.6 * errs[6] and errs[8] < errs[6]
    assert errs[10] < 0.1


def test_estimate_bounds_the_measured_peak():
    # tracemalloc sees numpy's allocations: the estimate must cover the bake's real peak, and not by miles.
    # Inside a sphere (a closed room) every ray is a front hit: the bounce's worst case.
    m = icosphere(1, inward=True)
    blocker = icosphere(1, radius=0.3)
    for opt in (
        BakeOptions(mode="shadowed", order=10, rays=256, channels=3, threads=1),
        BakeOptions(mode="interreflected", order=10, rays=128, channels=3, bounces=2, threads=1),
    ):
        tracemalloc.start()
        bake_glossy(m, GlossyMaterial(), opt, blockers=[blocker])
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        traced = m.n_vertices + (blocker.n_vertices if opt.mode == "interreflected" else 0)
        est = glossy_mod.glossy_bake_bytes(m.n_vertices, traced, opt, 1)
        print(f"\n{opt.mode}: peak {peak / 1e6:.1f} MB, estimate {est / 1e6:.1f} MB")
        assert peak <= est <= 4 * peak


def test_memory_refusal_names_order_before_tracing():
    m = icosphere(2)
    opt = BakeOptions(mode="interreflected", order=10, rays=64, channels=3)
    boom = mock.patch.object(glossy_mod, "make_ray_scene", side_effect=AssertionError("traced before the check"))
    with mock.patch.dict(os.environ, {"PRTKIT_MAX_BAKE_BYTES": str(20 << 20)}), boom:
        with pytest.raises(ParameterError) as exc:
            bake_glossy(m, GlossyMaterial(), opt)
    text = str(exc.value)
    assert exc.value.parameter == "order" and "\n" not in text
    assert "order 10 (100 x 100 = 10,000 floats, 40 KB a vertex a channel)" in text and "PRTKIT_MAX_BAKE_BYTES" in text
    with mock.patch.dict(os.environ, {"PRTKIT_MAX_BAKE_BYTES": str(1 << 30)}), boom:
        with pytest.raises(ParameterError) as exc:
            bake_glossy(m, GlossyMaterial(), BakeOptions(mode="shadowed", order=10, rays=1 << 20))
    assert exc.value.parameter == "rays"
    with pytest.raises(ParameterError, match="order: must be 1..10"):
        bake_glossy(m, GlossyMaterial(), BakeOptions(order=11))


def test_cli_refuses_in_one_line_and_writes_nothing(tmp_path):
    mesh = tmp_path / "sphere.obj"
    _write_obj(mesh, icosphere(2))
    out = tmp_path / "out.npz"
    args = ["bake", mesh, "-o", out, "--material", "glossy", "--order", "10", "--channels", "3", "--rays", "64"]
    args += ["--mode", "interreflected", "--quiet"]
    r = run_prtkit(args, tmp_path, env={"PRTKIT_MAX_BAKE_BYTES": str(20 << 20)})
    line = assert_refused(r, tmp_path, [out], "--order")
    assert "40 KB a vertex a channel" in line, line
    r = run_prtkit(["bake", mesh, "-o", out, "--material", "glossy", "--order", "11", "--quiet"], tmp_path)
    assert_refused(r, tmp_path, [out], "--order")


def _write_obj(path, mesh):
    lines = [f"v {x} {y} {z}" for x, y, z in mesh.positions]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("order", [8, 10])
def test_npz_and_glb_round_trip_at_high_order(tmp_path, order):
    mesh = tmp_path / "sphere.obj"
    _write_obj(mesh, icosphere(1))
    common = ["--material", "glossy", "--mode", "shadowed", "--order", str(order), "--rays", "1024", "--seed", "3"]
    outs = {}
    for ext in ("npz", "glb"):
        out = tmp_path / f"b.{ext}"
        r = run_prtkit(["bake", mesh, "-o", out, *common, "--threads", "1", "--quiet"], tmp_path)
        assert r.returncode == 0, r.stderr
        outs[ext] = load_any_bake(out)
    a, b = outs["npz"], outs["glb"]
    assert a.order == b.order == order and a.transfer.shape == (42, 1, order**2, order**2)
    np.testing.assert_array_equal(a.transfer, b.transfer)  # small: the .glb stays float32
    assert a.meta["material"]["type"] == b.meta["material"]["type"] == "glossy"
    ref = _hemisphere_reference(a.normals, order)
    assert np.abs(a.transfer[:, 0] - ref).max() < 0.01
    # 16-bit .glb at order 10: every value within half a step of the float bake.
    if order == 10:
        q = tmp_path / "q.glb"
        r = run_prtkit(["bake", mesh, "-o", q, *common, "--glb-bits", "16", "--threads", "1", "--quiet"], tmp_path)
        assert r.returncode == 0, r.stderr
        flat = a.transfer.reshape(len(a.transfer), -1)
        half = (flat.max(0) - flat.min(0)) / 2 / 32767 / 2
        got = load_any_bake(q).transfer.reshape(len(flat), -1)
        assert np.all(np.abs(got - flat) <= half + 1e-6)


# -- the engine runtime at order 10: prtkit.h, and the WGSL, GLSL and HLSL glossy kernels on a CPU adapter

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "runtimes"))
from engine_build import SZ, F, I, build_lib, cpu_device, f32, fp, rel, spirv  # noqa: E402


@pytest.fixture(scope="module")
def bake10():
    mat = GlossyMaterial(lobe="phong", exponent=30.0, diffuse=(0.4, 0.3, 0.2), specular=(0.5, 0.5, 0.6))
    return bake_mesh(icosphere(1), BakeOptions(mode="shadowed", order=10, rays=256, channels=3), material=mat)


def _light10():
    L = np.random.default_rng(5).normal(size=(100, 3)) * 0.3
    L[0] += 3.0
    return f32(L)


EYE = np.array([0.4, 1.1, 3.0])


def test_engine_c_glossy_at_order_10(tmp_path, bake10):
    signatures = {"prtGlossyFactors": [I, ctypes.c_float, F, F], "prtRelightGlossy": [I, I, SZ] + [F] * 10}
    lib = build_lib("c99", tmp_path, signatures)
    mat, L = material_of(bake10), _light10()
    dif, lob = np.zeros(10, np.float32), np.zeros(10, np.float32)
    assert lib.prtGlossyFactors(10, mat.phong_exponent, fp(dif), fp(lob)) == 0
    np.testing.assert_allclose(dif * math.pi, sh.clamped_cosine(10), rtol=1e-6, atol=1e-7)  # A_8 / pi = -1/128
    out = np.zeros((bake10.n_vertices, 3), np.float32)
    args = [f32(bake10.transfer), L, f32(bake10.normals), f32(bake10.positions), f32(EYE), dif, lob]
    args += [f32(mat.diffuse), f32(mat.specular), out]
    assert lib.prtRelightGlossy(10, 3, bake10.n_vertices, *[fp(a) for a in args]) == 0
    assert rel(out, relight_glossy_bake(bake10, L, EYE)) < 1e-5


def _diffuse_over_pi(l: int) -> float:
    """A_l / pi of the clamped cosine (Ramamoorthi & Hanrahan 2001, eq. 8) in closed form."""
    if l == 1:
        return 2.0 / 3.0
    if l % 2:
        return 0.0
    return 2.0 * (-1) ** (l // 2 - 1) / ((l + 2) * (l - 1)) * math.factorial(l) / (2**l * math.factorial(l // 2) ** 2)


def test_engine_shaders_at_order_10_compile_and_carry_the_factors(tmp_path):
    # Run on lavapipe the order-10 kernels take minutes to JIT (their loops unroll fully; about a minute at
    # order 8): here they are validated (SPIR-V by spirv-val, WGSL by naga through wgpu), and the one table
    # that depends on the order, A_l / pi, is read from each file and checked against the closed form.
    want = [_diffuse_over_pi(l) for l in range(10)]
    for name, pattern in (
        ("prtkit.glsl", r"const float table\[10\] = float\[10\]\(([^)]*)\)"),
        ("prtkit.hlsl", r"prtDiffuseFactor\[10\] = \{([^}]*)\}"),
        ("prtkit.wgsl", r"diffuseFactor = array<f32, 10>\(([^)]*)\)"),
    ):
        found = re.search(pattern, engine_path(name).read_text())
        assert found, name
        got = [eval(x, {"__builtins__": {}}) for x in found.group(1).split(",")]  # literals like -1.0 / 128.0
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-15, err_msg=name)
    for channels in (1, 3):
        g = source("prtkit.glsl", 10, channels)
        spirv(tmp_path, g, "comp", defines=["PRT_GLOSSY_KERNEL"])
        h = source("prtkit.hlsl", 10, channels)
        spirv(tmp_path, h, "comp", hlsl_entry="prtGlossyKernel", defines=["PRT_COMPUTE"])
        cpu_device().create_shader_module(code=source("prtkit.wgsl", 10, channels))
    with pytest.raises(ValueError, match="order: must be an integer 1..10"):
        source("prtkit.glsl", 11, 3)


# -- the web viewer reads an order-10 glossy .glb (its cap was order 8)

VIEWER_READ = """
import { readFileSync } from "node:fs";
import { readBake, setValues } from "../src/kinds/sh/bake_glb.js";
const out = {};
for (const f of process.argv.slice(2)) {
  const b = readFileSync(f);
  const bake = await readBake(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), f);
  out[f] = { order: bake.order, glossy: Boolean(bake.glossy), values: Array.from(setValues(bake, bake.meta.mode)) };
}
console.log(JSON.stringify(out));
"""


def test_viewer_reads_an_order_10_glossy_glb(tmp_path, bake10):
    import json
    import shutil
    import subprocess

    from prtkit.kinds.sh.glb import save_glb

    viewer = Path(__file__).resolve().parents[2] / "viewer"
    node = shutil.which("node")
    if node is None or not (viewer / "node_modules" / "three").is_dir():
        pytest.skip("node or viewer/node_modules/three is missing (cd viewer && npm ci)")
    files = [tmp_path / "f32.glb", tmp_path / "q16.glb"]
    save_glb(files[0], bake10, transfer_bits=32)
    save_glb(files[1], bake10, transfer_bits=16)
    script = viewer / "tests" / f".read_order10_{tmp_path.name}.mjs"
    try:
        script.write_text(VIEWER_READ)
        res = subprocess.run(
            [node, str(script), *map(str, files)], capture_output=True, text=True, cwd=viewer, timeout=120
        )
    finally:
        script.unlink(missing_ok=True)
    assert res.returncode == 0, res.stderr[-3000:]
    got = json.loads(res.stdout)
    want = bake10.transfer.reshape(len(bake10.transfer), -1).astype(np.float64)
    for f, half in zip(files, (0.0, (want.max(0) - want.min(0)) / 2 / 32767 / 2), strict=True):
        r = got[str(f)]
        assert r["order"] == 10 and r["glossy"]
        v = np.asarray(r["values"]).reshape(want.shape)
        assert np.all(np.abs(v - want) <= half * (1 + 1e-4) + 4e-7 * np.abs(want).max(0)), f


def test_gl_renders_an_order_10_bake_as_the_cpu_relight():
    """prtkit render's GPU path (prt_glossy.vert at PRT_ORDER 10: 25 texels a matrix row) against relight_glossy."""
    from prtkit.relight import view_directions
    from prtkit.runtimes import gl as render
    from prtkit.runtimes.gl import GlossyPrtMesh

    size, m = 256, icosphere(3)
    mat = GlossyMaterial("phong", 40, (0.3, 0.4, 0.5), (0.6, 0.5, 0.4))
    L = np.random.default_rng(5).uniform(0, 0.5, (100, 3))
    L[0] = 2.0
    T = bake_glossy(m, mat, BakeOptions(mode="shadowed", order=10, rays=128)).transfer
    with render.OffscreenRenderer(size, size, samples=1) as r:
        cam = render.orbit_camera(m.positions, size, size, yaw=25.0, pitch=20.0)
        mesh = GlossyPrtMesh(r, m.positions, m.normals, m.faces, T, mat)
        img = r.render(mesh, L, cam, linear=True, background=(0, 0, 0))
        mesh.release()
    ref = relight_glossy(T, L, m.normals, m.positions, cam.eye, mat)
    xy, _, _ = cam.project(m.positions)
    i, j = np.floor(xy[:, 1]).astype(int), np.floor(xy[:, 0]).astype(int)
    facing = np.einsum("ij,ij->i", view_directions(m.positions, cam.eye), m.normals) > 0.4
    err = np.abs(img[i[facing], j[facing]] - ref[facing])  # the pixel centre is within 0.71 px of the vertex
    assert np.median(err) < 0.003 * ref.max() + 1e-4 and err.max() < 0.05 * ref.max(), (np.median(err), err.max())


def test_cpca_of_order_10_matrices_relights_without_decompressing(bake10):
    """CPCA of C n^4 = 30,000 floats a vertex: with as many components as the 41 other vertices the compression
    is lossless, so its relight (never decompressed) equals the dense bake's; with 4 it is within its own error."""
    from prtkit.compress import pca
    from prtkit.kinds.sh import compress_bake

    # A cluster has fewer vertices than dimensions; a PCA that pads its components to a d x d identity needs
    # 6.7 GiB here (d = 30,000).  Probed on d = 1,000 (8 MB when padded to d) before anything big is made.
    tracemalloc.start()
    pca(np.random.default_rng(0).normal(size=(2, 1000)), 3)
    _, probe = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert probe <= 2 << 20, f"prtkit.compress.pca padded its components to a d x d identity ({probe} bytes)"
    L = _light10()
    want = relight_glossy_bake(bake10, L, EYE)
    full = compress_bake(bake10, clusters=1, pca=bake10.n_vertices - 1)
    assert rel(relight_glossy_bake(full, L, EYE), want) < 1e-4
    small = relight_glossy_bake(compress_bake(bake10, clusters=2, pca=4), L, EYE)
    assert 1e-4 < rel(small, want) < 0.5


def test_chunked_bounces_at_order_8_match_the_diffuse_baker():
    """S = 0: the diffuse half of a glossy interreflected bake, D/pi sum A_l (M L)_k y_k(n), against the diffuse
    baker's interreflected T . L (another code path and pattern), with the bounce's hits cut into chunks of 100
    so that every vertex's 1024 rays straddle chunks."""
    from meshes import grid_plane
    from prtkit.geometry import finish_mesh
    from prtkit.transfer import bake_diffuse

    plane = grid_plane(n=4, size=2.0)
    t = np.array([[-0.4, 0.5, -0.4], [0.4, 0.5, -0.4], [0.4, 0.5, 0.4], [-0.4, 0.5, 0.4]])
    o = len(plane.positions)
    faces = np.vstack([plane.faces, [[o, o + 1, o + 2], [o, o + 2, o + 3]]])  # a square facing the plane
    normals = np.vstack([plane.normals, np.tile([0.0, -1.0, 0.0], (4, 1))])
    mesh = finish_mesh("plane+blocker", np.vstack([plane.positions, t]), faces, normals=normals)
    D, order = 0.8, 8
    mat = GlossyMaterial("phong", 8, D, 0.0)
    opt = BakeOptions(mode="interreflected", order=order, rays=1024, bounces=2)
    with mock.patch.object(glossy_mod, "BOUNCE_BLOCK_BYTES", 100 * 4 * order**4):
        assert glossy_mod._bounce_hits(order, 1) == 100
        g = bake_glossy(mesh, mat, opt)
    whole = bake_glossy(mesh, mat, opt)  # one chunk a block: the same sums, grouped otherwise
    np.testing.assert_allclose(g.transfer, whole.transfer, rtol=1e-5, atol=1e-6)
    d = bake_diffuse(mesh, BakeOptions(mode="interreflected", order=4, rays=4096, bounces=2), albedo=[D])
    L = np.zeros((order * order, 3))
    L[:16] = np.random.default_rng(3).uniform(-0.3, 0.3, (16, 3))
    L[0] = 3.0
    got = relight_glossy(g.transfer, L, mesh.normals, mesh.positions, [0.3, 2, 1], mat)
    ref = d.transfer[:, 0] @ L[:16]
    assert (ref - d.sets["shadowed"][:, 0] @ L[:16]).max() > 0.1  # there is interreflected light to compare
    np.testing.assert_allclose(got, ref, atol=0.015 * ref.max())
