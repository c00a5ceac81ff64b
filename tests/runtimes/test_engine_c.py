"""prtkit.h, the engine runtime's C header (docs/runtime.md), compiled as C99 and C++17 and run through ctypes.

Against prtkit's own Python on real bakes of an icosphere (dense order 3 and 5, CPCA 32/16/8-bit, glossy)
and against prtkit.sh for SH evaluation and rotation at orders 1..10.  "Relative" error is
max |C - Python| / max |Python| over the whole array.
"""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np
import pytest
from engine_build import (
    C_FLAGS,
    CXX_FLAGS,
    ERR_CHANNELS,
    ERR_NULL,
    ERR_ORDER,
    ERR_SIZE,
    ERR_VALUE,
    HEADER,
    OK,
    SZ,
    TOL,
    U32P,
    VP,
    F,
    I,
    compiler,
    f32,
    fp,
    lib_fixture,
    rel,
)

from meshes import icosphere
from prtkit import sh
from prtkit.kinds.sh import bake_mesh, compress_bake, material_of, relight_bake, relight_glossy_bake
from prtkit.transfer import BakeOptions, GlossyMaterial

SIGNATURES = {
    "prtEvalSH": [I, F, F, SZ],
    "prtCheckRotation": [F],
    "prtRotationMatrixSH": [I, F, F, SZ],
    "prtRotateSH": [I, I, F, F, F],
    "prtDiffuseDense": [I, I, F, F, F],
    "prtRelightDense": [I, I, SZ, F, F, F],
    "prtClusterLight": [I, I, SZ, SZ, F, F, F, F, F, F, F, F],
    "prtDiffuseCPCA": [SZ, SZ, ctypes.c_uint32, VP, I, F, F, F],
    "prtRelightCPCA": [SZ, SZ, SZ, U32P, VP, I, F, F, F],
    "prtGlossyFactors": [I, ctypes.c_float, F, F],
    "prtGlossy": [I, I, F, F, F, F, F, F, F, F, F],
    "prtRelightGlossy": [I, I, SZ, F, F, F, F, F, F, F, F, F, F],
}

#: The header's functions exported from one translation unit (PRTKIT_API defined empty), C99 and C++17.
lib = lib_fixture(SIGNATURES)


@pytest.mark.parametrize("lang", ["c99", "c++17"])
def test_header_compiles_as_static_inline_without_warnings(lang, tmp_path):
    """The default form (static inline, nothing exported) in a program that uses it, with -Werror."""
    src = tmp_path / ("use.c" if lang == "c99" else "use.cpp")
    src.write_text(
        '#include "prtkit.h"\n#include <stdio.h>\n'
        "int main(void) { float y[PRTKIT_MAX_N2]; float d[3] = {0.0f, 1.0f, 0.0f};\n"
        '  int rc = prtEvalSH(3, d, y, PRTKIT_MAX_N2); printf("%d %.6f\\n", rc, (double)y[2]); return rc; }\n'
    )
    cmd = [compiler("cc"), *C_FLAGS] if lang == "c99" else [compiler("c++"), *CXX_FLAGS]
    exe = tmp_path / "use"
    r = subprocess.run([*cmd, f"-I{HEADER.parent}", str(src), "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0 and not r.stderr, r.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["0", f"{sh.eval_basis([0.0, 1.0, 0.0], 3)[2]:.6f}"]


# -- SH evaluation and rotation against prtkit.sh


@pytest.mark.parametrize("order", range(1, 11))
def test_eval_sh_matches_prtkit_sh(lib, order, rng):
    dirs = rng.normal(size=(200, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs = np.vstack([dirs, np.eye(3), -np.eye(3)])  # the poles and the axes too
    want = sh.eval_basis(dirs, order)
    got = np.zeros((len(dirs), 100), np.float32)
    for i, d in enumerate(f32(dirs)):
        assert lib.prtEvalSH(order, fp(d), fp(got[i]), 100) == OK
    assert rel(got[:, : order * order], want) < TOL
    # A direction need not be unit: it is normalised.
    d = f32(3.0 * dirs[0])
    y = np.zeros(order * order, np.float32)
    assert lib.prtEvalSH(order, fp(d), fp(y), y.size) == OK
    assert rel(y, want[0]) < TOL


@pytest.mark.parametrize("order", range(1, 11))
def test_rotation_matches_prtkit_sh(lib, order, rng):
    n2 = order * order
    for _ in range(5):
        q, _r = np.linalg.qr(rng.normal(size=(3, 3)))
        R = q * np.sign(np.linalg.det(q))  # a proper rotation
        want = sh.rotation_matrix(R, order)
        m = np.zeros((n2, n2), np.float32)
        Rf = f32(R)
        assert lib.prtRotationMatrixSH(order, fp(Rf), fp(m), m.size) == OK
        assert rel(m, want) < TOL
        for channels in (1, 3):
            light = f32(rng.normal(size=(n2, channels)))
            out = np.zeros_like(light)
            assert lib.prtRotateSH(order, channels, fp(Rf), fp(light), fp(out)) == OK
            assert rel(out, sh.rotate(light.astype(np.float64), R)) < TOL
            assert lib.prtRotateSH(order, channels, fp(Rf), fp(light), fp(light)) == OK  # in place
            np.testing.assert_array_equal(light, out)


def test_rotation_turns_a_light_as_prtkit_does(lib):
    """prtkit.sh.rotate's own example: band 1 along +Y, yaw 0 pitch 90, ends facing +Z."""
    R = f32(sh.euler_yxz(0, 90, 0))
    c = f32([[0.0], [0.0], [1.0], [0.0]])
    out = np.zeros_like(c)
    assert lib.prtRotateSH(2, 1, fp(R), fp(c), fp(out)) == OK
    np.testing.assert_allclose(out[:, 0], [0, 0, 0, 1], atol=1e-6)


# -- relighting real bakes against prtkit's Python relight


@pytest.fixture(scope="module")
def sphere():
    return icosphere(2)


def light_for(order: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    L = rng.normal(scale=0.3, size=(order * order, 3))
    L[0] += 1.5
    return L.astype(np.float32)


@pytest.fixture(scope="module", params=[(3, 3), (5, 3), (5, 1)], ids=lambda p: f"order{p[0]}-ch{p[1]}")
def dense(request, sphere):
    order, channels = request.param
    return bake_mesh(sphere, BakeOptions(mode="shadowed", order=order, rays=64, channels=channels))


def test_dense_relight_matches_python(lib, dense):
    L = light_for(dense.order)
    want = relight_bake(dense, L)
    t = f32(dense.transfer)
    out = np.zeros((dense.n_vertices, 3), np.float32)
    assert lib.prtRelightDense(dense.order, dense.channels, dense.n_vertices, fp(t), fp(L), fp(out)) == OK
    assert rel(out, want) < TOL
    one = np.zeros(3, np.float32)
    assert lib.prtDiffuseDense(dense.order, dense.channels, fp(f32(t[17])), fp(L), fp(one)) == OK
    assert rel(one, want[17]) < TOL


def test_dense_relight_of_a_rotated_light(lib, dense):
    """The per-frame path of an engine: rotate the light in C, then T.L in C, against Python doing both."""
    R = sh.euler_yxz(30, -20, 10)
    L = light_for(dense.order)
    want = relight_bake(dense, sh.rotate(L.astype(np.float64), R))
    Lr = np.zeros_like(L)
    assert lib.prtRotateSH(dense.order, 3, fp(f32(R)), fp(L), fp(Lr)) == OK
    out = np.zeros((dense.n_vertices, 3), np.float32)
    t = f32(dense.transfer)
    assert lib.prtRelightDense(dense.order, dense.channels, dense.n_vertices, fp(t), fp(Lr), fp(out)) == OK
    assert rel(out, want) < TOL


@pytest.fixture(scope="module")
def diffuse5(sphere):
    return bake_mesh(sphere, BakeOptions(mode="shadowed", order=5, rays=64, channels=3))


def cpca_relight_c(lib, ct, L, order, channels):
    """prtClusterLight then prtRelightCPCA on the compressed transfer as prtkit stores it."""
    k, p = ct.n_clusters, ct.n_components
    means, bases = f32(ct.means), f32(ct.bases.reshape(k, p, -1) if p else np.zeros((k, 1, 1)))
    scales = [None if s is None else f32(s) for s in (ct.mean_scale, ct.basis_scale, ct.weight_scale)]
    cm, cb = np.zeros((k, 3), np.float32), np.zeros((k, max(p, 1), 3), np.float32)
    rc = lib.prtClusterLight(
        order, channels, k, p, fp(means), fp(scales[0]), fp(bases), fp(scales[1]), fp(scales[2]), fp(L), fp(cm), fp(cb)
    )
    assert rc == OK
    labels = np.ascontiguousarray(ct.labels, np.uint32)
    w = np.ascontiguousarray(ct.weights)  # float32, int16 or int8, as stored
    bits = {np.dtype(np.float32): 32, np.dtype(np.int16): 16, np.dtype(np.int8): 8}[w.dtype]
    out = np.zeros((ct.n_vertices, 3), np.float32)
    rc = lib.prtRelightCPCA(
        ct.n_vertices, k, p, labels.ctypes.data_as(U32P), w.ctypes.data_as(VP), bits, fp(cm), fp(cb), fp(out)
    )
    assert rc == OK
    one = np.zeros(3, np.float32)
    assert lib.prtDiffuseCPCA(k, p, int(labels[5]), w[5].ctypes.data_as(VP), bits, fp(cm), fp(cb), fp(one)) == OK
    np.testing.assert_array_equal(one, out[5])
    return out


@pytest.mark.parametrize("bits", [32, 16, 8])
def test_cpca_relight_matches_python(lib, diffuse5, bits):
    comp = compress_bake(diffuse5, clusters=6, pca=4, bits=bits)
    L = light_for(5)
    want = relight_bake(comp, L)  # prtkit relights straight from the CPCA form
    got = cpca_relight_c(lib, comp.compressed, L, 5, 3)
    assert rel(got, want) < TOL


def test_cpca_vq_only(lib, diffuse5):
    """M = 0 (vector quantisation): the cluster mean alone."""
    comp = compress_bake(diffuse5, clusters=8, pca=0)
    L = light_for(5)
    assert rel(cpca_relight_c(lib, comp.compressed, L, 5, 3), relight_bake(comp, L)) < TOL


@pytest.fixture(scope="module", params=[(4, 3), (4, 1), (10, 1)], ids=["ch3", "ch1", "order10-ch1"])
def glossy(request, sphere):
    mat = GlossyMaterial(lobe="phong", exponent=12.0, diffuse=(0.4, 0.3, 0.2), specular=(0.5, 0.5, 0.6))
    order, channels = request.param  # order 10: the glossy baker's highest, the runtime's too
    return bake_mesh(sphere, BakeOptions(mode="shadowed", order=order, rays=64, channels=channels), material=mat)


@pytest.mark.parametrize("lobe", [("phong", 12.0), ("phong", 100.0), ("blinn", 40.0), ("phong", 0.0)])
def test_glossy_factors_match_the_material(lib, lobe):
    mat = GlossyMaterial(lobe=lobe[0], exponent=lobe[1])
    for order in (1, 4, 8, 10):
        dif, lob = np.zeros(order, np.float32), np.zeros(order, np.float32)
        assert lib.prtGlossyFactors(order, mat.phong_exponent, fp(dif), fp(lob)) == OK
        assert rel(dif, mat.diffuse_factors(order)) < TOL
        assert rel(lob, mat.lobe_factors(order)) < TOL


def test_glossy_relight_matches_python(lib, glossy):
    mat = material_of(glossy)
    order, c, v = glossy.order, glossy.channels, glossy.n_vertices
    L = light_for(order)
    eye = np.array([0.5, 1.2, 3.0])
    want = relight_glossy_bake(glossy, L, eye)
    dif, lob = np.zeros(order, np.float32), np.zeros(order, np.float32)
    assert lib.prtGlossyFactors(order, mat.phong_exponent, fp(dif), fp(lob)) == OK
    m, n, p = f32(glossy.transfer), f32(glossy.normals), f32(glossy.positions)
    d, s = f32(mat.diffuse), f32(mat.specular)
    out = np.zeros((v, 3), np.float32)
    rc = lib.prtRelightGlossy(
        order, c, v, fp(m), fp(L), fp(n), fp(p), fp(f32(eye)), fp(dif), fp(lob), fp(d), fp(s), fp(out)
    )
    assert rc == OK
    assert rel(out, want) < TOL
    view = f32(eye - glossy.positions[9])
    one = np.zeros(3, np.float32)
    assert (
        lib.prtGlossy(order, c, fp(f32(m[9])), fp(L), fp(f32(n[9])), fp(view), fp(dif), fp(lob), fp(d), fp(s), fp(one))
        == OK
    )
    assert rel(one, want[9]) < TOL


# -- bad input: an error code, and nothing written


def test_bad_orders_channels_and_pointers_are_refused(lib):
    y = np.full(121, 7.0, np.float32)
    d = f32([0, 0, 1])
    for order in (0, 11, -1):
        assert lib.prtEvalSH(order, fp(d), fp(y), 121) == ERR_ORDER
        assert lib.prtRotateSH(order, 3, fp(f32(np.eye(3))), fp(y), fp(y)) == ERR_ORDER
        assert lib.prtRotationMatrixSH(order, fp(f32(np.eye(3))), fp(y), 121) == ERR_ORDER
        assert lib.prtDiffuseDense(order, 3, fp(y), fp(y), fp(y)) == ERR_ORDER
        assert lib.prtRelightDense(order, 3, 1, fp(y), fp(y), fp(y)) == ERR_ORDER
        assert lib.prtGlossyFactors(order, 8.0, fp(y), fp(y)) == ERR_ORDER
        assert lib.prtClusterLight(order, 3, 1, 0, fp(y), None, None, None, None, fp(y), fp(y), None) == ERR_ORDER
        assert lib.prtRelightGlossy(order, 3, 1, *([fp(y)] * 10)) == ERR_ORDER
    assert lib.prtEvalSH(3, fp(d), fp(y), 8) == ERR_SIZE  # 9 values need 9 floats
    assert lib.prtRotationMatrixSH(3, fp(f32(np.eye(3))), fp(y), 80) == ERR_SIZE
    assert lib.prtEvalSH(3, fp(f32([0, 0, 0])), fp(y), 81) == ERR_VALUE
    assert lib.prtEvalSH(3, fp(f32([np.nan, 0, 1])), fp(y), 81) == ERR_VALUE
    assert lib.prtEvalSH(3, None, fp(y), 81) == ERR_NULL
    assert lib.prtDiffuseDense(3, 2, fp(y), fp(y), fp(y)) == ERR_CHANNELS
    assert lib.prtRotateSH(3, 2, fp(f32(np.eye(3))), fp(y), fp(y)) == ERR_CHANNELS
    assert lib.prtRotateSH(3, 3, fp(f32(2 * np.eye(3))), fp(y), fp(y)) == ERR_VALUE  # not a rotation
    assert lib.prtRotateSH(3, 3, fp(f32(np.diag([1, 1, -1]))), fp(y), fp(y)) == ERR_VALUE  # a reflection
    assert lib.prtGlossyFactors(3, -1.0, fp(y), fp(y)) == ERR_VALUE
    assert np.all(y == 7.0)  # nothing was written by a refused call


def test_bad_cpca_input_is_refused_and_writes_nothing(lib):
    cm, cb = f32(np.ones((2, 3))), f32(np.ones((2, 1, 3)))
    w = f32(np.ones((3, 1)))
    out = np.full((3, 3), 7.0, np.float32)
    labels = np.array([0, 1, 2], np.uint32)  # 2 is past the 2 clusters
    args = (labels.ctypes.data_as(U32P), w.ctypes.data_as(VP))
    assert lib.prtRelightCPCA(3, 2, 1, *args, 32, fp(cm), fp(cb), fp(out)) == ERR_VALUE
    assert lib.prtRelightCPCA(3, 3, 1, *args, 12, fp(cm), fp(cb), fp(out)) == ERR_VALUE  # bits
    assert lib.prtDiffuseCPCA(2, 1, 2, w.ctypes.data_as(VP), 32, fp(cm), fp(cb), fp(out)) == ERR_VALUE
    assert lib.prtRelightCPCA(3, 3, 1, None, args[1], 32, fp(cm), fp(cb), fp(out)) == ERR_NULL
    assert np.all(out == 7.0)


def test_glossy_refuses_an_eye_on_a_vertex(lib):
    n2 = 4
    m = f32(np.zeros((1, 1, n2, n2)))
    p, n = f32([[0, 0, 0]]), f32([[0, 1, 0]])
    f, out = f32([1, 1]), np.full(3, 7.0, np.float32)
    rgb = f32([1, 1, 1])
    rc = lib.prtRelightGlossy(
        2, 1, 1, fp(m), fp(f32(np.zeros((n2, 3)))), fp(n), fp(p), fp(p[0]), fp(f), fp(f), fp(rgb), fp(rgb), fp(out)
    )
    assert rc == ERR_VALUE and np.all(out == 7.0)


def doc_block(language: str) -> str:
    """The ```language block of docs/runtime.md (its worked example)."""
    text = (Path(__file__).resolve().parents[2] / "docs" / "runtime.md").read_text()
    return text.split(f"```{language}\n", 1)[1].split("```", 1)[0]


@pytest.mark.parametrize("lang", ["c99", "c++17"])
def test_the_worked_example_of_the_docs_compiles(lang, tmp_path):
    src = tmp_path / ("example.c" if lang == "c99" else "example.cpp")
    src.write_text(doc_block("c"))
    cmd = [compiler("cc"), *C_FLAGS] if lang == "c99" else [compiler("c++"), *CXX_FLAGS]
    r = subprocess.run(
        [*cmd, "-c", f"-I{HEADER.parent}", str(src), "-o", str(tmp_path / "x.o")], capture_output=True, text=True
    )
    assert r.returncode == 0 and not r.stderr, r.stderr
