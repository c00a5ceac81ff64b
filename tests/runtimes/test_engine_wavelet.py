"""The engine runtime's wavelet kind (prtkit_wavelet.{h,wgsl,glsl,hlsl}, docs/runtime.md): the Haar-wavelet sparse
product of Ng, Ramamoorthi & Hanrahan 2003 with a top-K light, per vertex.

Real wavelet bakes of an icosphere under a blocker (cube size 4; 8, 16 and 32 bits; RGB and grey) against prtkit:

* C (C99 and C++17): ``prtWaveletTopK`` picks the terms prtkit's ``WaveletLight.terms`` picks (the same rank,
  ties to the lower index); ``prtWaveletRows`` turns prtkit's stored form (by coefficient) into the engine form
  (by row); ``prtRelightWavelet`` / ``prtWaveletVertex`` equal ``relight_wavelet_bake`` and numpy's product of
  the dequantised transfer with the K terms;
* WGSL, GLSL and HLSL: ``prtWaveletKernel`` on lavapipe over the rows made here by scipy (not by the C code).
"""

from __future__ import annotations

import ctypes
import subprocess

import numpy as np
import pytest
from engine_build import (
    C_FLAGS,
    CXX_FLAGS,
    ERR_CHANNELS,
    ERR_NULL,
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
    cpu_device,
    dispatch,
    f32,
    fp,
    lib_fixture,
    need_vulkan,
    output,
    read,
    rel,
    spirv,
    storage,
)

from meshes import icosphere
from prtkit.kinds.wavelet import bake_wavelet_mesh, relight_wavelet_bake
from prtkit.lights import cube_light
from prtkit.lights.wavelet import WaveletLight
from prtkit.runtimes.engine import KINDS, source
from prtkit.transfer import BakeOptions
from prtkit.wavelet import selection_weights

I64P, I32P = ctypes.POINTER(ctypes.c_int64), ctypes.POINTER(ctypes.c_int32)
lib = lib_fixture(
    {
        "prtWaveletTopK": [SZ, SZ, F, F, U32P, F],
        "prtWaveletRows": [SZ, SZ, I64P, I32P, VP, I, U32P, U32P, F],
        "prtWaveletVertex": [I, SZ, U32P, U32P, F, F, SZ, U32P, F, F],
        "prtRelightWavelet": [I, SZ, U32P, U32P, F, F, SZ, U32P, F, F],
    }
)
SIZE, TERMS = 4, 40


def u32p(a: np.ndarray):
    assert a.dtype == np.uint32 and a.flags.c_contiguous
    return a.ctypes.data_as(U32P)


@pytest.fixture(scope="module", params=[(3, 8), (1, 16), (3, 32)], ids=["rgb-8bit", "grey-16bit", "rgb-float"])
def bake(request):
    channels, bits = request.param
    mesh = icosphere(2, 1.0)
    opt = BakeOptions(mode="shadowed", channels=channels, seed=0)
    return bake_wavelet_mesh(mesh, opt, cube_size=SIZE, rays=96, bits=bits, blockers=[icosphere(1, 0.4, (0, 1.4, 0))])


@pytest.fixture(scope="module")
def light():
    """A wavelet light whose coefficients are float32 numbers (what the engine holds), and the ranking weights."""
    cube = np.random.default_rng(11).uniform(0.0, 2.0, size=(6, SIZE, SIZE, 3))
    cube[2, :2, :2] += 6.0  # a bright patch on the +Y face
    coeffs = f32(cube_light(cube).coeffs).astype(np.float64)
    weights = f32(selection_weights(SIZE, "area"))
    return WaveletLight(SIZE, coeffs), weights


def top_k_python(light):
    wl, weights = light
    # "transport" with the float32 area weights: prtkit's own ranking of exactly the numbers the engine has.
    return wl.terms(TERMS, "transport", transport=weights.astype(np.float64))


def test_c_top_k_is_prtkits(lib, light):
    wl, weights = light
    want = top_k_python(light)
    assert np.array_equal(want.indices, wl.terms(TERMS, "area").indices)  # the same terms as the float64 area rule
    idx, val = np.zeros(TERMS, np.uint32), np.zeros((TERMS, 3), np.float32)
    assert lib.prtWaveletTopK(wl.coeffs.shape[1], TERMS, fp(f32(wl.coeffs.T)), fp(weights), u32p(idx), fp(val)) == OK
    np.testing.assert_array_equal(idx, want.indices)
    np.testing.assert_array_equal(val, f32(want.values))
    # Ties go to the lower index, as numpy's stable sort: four equal terms, keep two.
    c, w = f32(np.zeros((24, 3))), f32(np.ones(24))
    c[[3, 9, 14, 20]] = 1.0
    assert lib.prtWaveletTopK(24, 2, fp(c), fp(w), u32p(idx), fp(val)) == OK
    assert idx[:2].tolist() == [3, 9]


def engine_rows(lib, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows = t.n_vertices * t.channels
    rowptr, cols, q = np.zeros(rows + 1, np.uint32), np.zeros(t.nnz, np.uint32), np.zeros(t.nnz, np.float32)
    indptr, r = np.ascontiguousarray(t.indptr, np.int64), np.ascontiguousarray(t.rows, np.int32)
    values = np.ascontiguousarray(t.values)
    rc = lib.prtWaveletRows(
        rows,
        t.n_coefficients,
        indptr.ctypes.data_as(I64P),
        r.ctypes.data_as(I32P),
        values.ctypes.data_as(VP),
        t.bits,
        u32p(rowptr),
        u32p(cols),
        fp(q),
    )
    assert rc == OK
    return rowptr, cols, q


def scipy_rows(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from scipy import sparse as sp

    csc = sp.csc_matrix(
        (t.values.astype(np.float64), t.rows, t.indptr), shape=(t.n_vertices * t.channels, t.n_coefficients)
    )
    csr = csc.tocsr()
    csr.sort_indices()
    return csr.indptr.astype(np.uint32), csr.indices.astype(np.uint32), f32(csr.data)


def numpy_product(bake, sl) -> np.ndarray:
    dense = bake.transfer.to_dense()[:, :, sl.indices]  # (V, C, K), dequantised
    dense = dense[:, [0, 0, 0] if bake.channels == 1 else [0, 1, 2]]
    return np.einsum("vck,kc->vc", dense, sl.values)


def test_c_product_matches_prtkit(lib, bake, light):
    t = bake.transfer
    sl = top_k_python(light)
    want = relight_wavelet_bake(bake, sl)
    assert rel(want, numpy_product(bake, sl)) < 1e-6
    rowptr, cols, q = engine_rows(lib, t)
    ref = scipy_rows(t)
    for got, exp in zip((rowptr, cols, q), ref, strict=True):
        np.testing.assert_array_equal(got, exp)
    idx, val = np.ascontiguousarray(sl.indices, np.uint32), f32(sl.values)
    step = f32(t.step)
    out = np.zeros((t.n_vertices, 3), np.float32)
    args = (u32p(rowptr), u32p(cols), fp(q), fp(step), TERMS, u32p(idx), fp(val))
    assert lib.prtRelightWavelet(t.channels, t.n_vertices, *args, fp(out)) == OK
    assert rel(out, want) < TOL
    one = np.zeros(3, np.float32)
    assert lib.prtWaveletVertex(t.channels, 13, *args, fp(one)) == OK
    np.testing.assert_array_equal(one, out[13])


def test_c_refuses_bad_input(lib, bake):
    t = bake.transfer
    out = np.full((t.n_vertices, 3), 7.0, np.float32)
    idx, val = np.array([5, 3], np.uint32), f32(np.ones((2, 3)))
    rowptr = np.zeros(t.n_vertices * t.channels + 1, np.uint32)
    empty = np.zeros(1, np.uint32)
    args = (u32p(rowptr), u32p(empty), fp(f32([0])), fp(f32(np.ones(len(rowptr)))))
    assert lib.prtRelightWavelet(t.channels, t.n_vertices, *args, 2, u32p(idx), fp(val), fp(out)) == ERR_VALUE
    assert lib.prtRelightWavelet(2, t.n_vertices, *args, 2, u32p(idx), fp(val), fp(out)) == ERR_CHANNELS
    assert lib.prtRelightWavelet(t.channels, t.n_vertices, *args, 2, None, fp(val), fp(out)) == ERR_NULL
    c = f32(np.ones((24, 3)))
    assert lib.prtWaveletTopK(24, 25, fp(c), fp(f32(np.ones(24))), u32p(idx), fp(val)) == ERR_SIZE
    assert lib.prtWaveletTopK(24, 0, fp(c), fp(f32(np.ones(24))), u32p(idx), fp(val)) == ERR_SIZE
    c[4, 1] = np.nan
    assert lib.prtWaveletTopK(24, 2, fp(c), fp(f32(np.ones(24))), u32p(idx), fp(val)) == ERR_VALUE
    indptr = np.zeros(25, np.int64)
    indptr[1:] = 1  # one entry, in column 0, for row 99 of 6 rows
    r = np.array([99], np.int32)
    q8 = np.array([3], np.int8)
    rc = lib.prtWaveletRows(
        6,
        24,
        indptr.ctypes.data_as(I64P),
        r.ctypes.data_as(I32P),
        q8.ctypes.data_as(VP),
        8,
        u32p(rowptr),
        u32p(empty),
        fp(f32([0])),
    )
    assert rc == ERR_VALUE
    assert np.all(out == 7.0) and np.all(rowptr == 0) and np.all(idx == [5, 3])


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("lang", ["c99", "c++17"])
def test_each_kind_header_compiles_alone(kind, lang, tmp_path):
    """A kind header included on its own (it brings prtkit.h), in the default static inline form, -Werror."""
    src = tmp_path / ("use.c" if lang == "c99" else "use.cpp")
    src.write_text(
        f'#include "prtkit_{kind}.h"\nint main(void) {{ return prtEvalSH(0, 0, 0, 0) == PRTKIT_ERR_ORDER ? 0 : 1; }}\n'
    )
    cmd = [compiler("cc"), *C_FLAGS] if lang == "c99" else [compiler("c++"), *CXX_FLAGS]
    r = subprocess.run(
        [*cmd, f"-I{HEADER.parent}", str(src), "-o", str(tmp_path / "use"), "-lm"], capture_output=True, text=True
    )
    assert r.returncode == 0 and not r.stderr, r.stderr
    assert subprocess.run([str(tmp_path / "use")]).returncode == 0


# -- shaders on lavapipe


@pytest.fixture(scope="module")
def device():
    return cpu_device()


def run(device, code, entry, bake, light) -> np.ndarray:
    rowptr, cols, q = scipy_rows(bake.transfer)
    sl = top_k_python(light)
    buffers = {
        17: rowptr,
        18: cols if len(cols) else np.zeros(1, np.uint32),
        19: q if len(q) else np.zeros(1, np.float32),
        20: f32(bake.transfer.step),
        21: np.ascontiguousarray(sl.indices, np.uint32),
        22: f32(sl.values).reshape(-1),
    }
    out = output(device, 3 * bake.n_vertices)
    dispatch(
        device, code, entry, {b: storage(device, a) for b, a in buffers.items()} | {6: out}, -(-bake.n_vertices // 64)
    )
    return read(device, out).reshape(-1, 3)


def test_wgsl_kernel_matches_prtkit(device, bake, light):
    want = relight_wavelet_bake(bake, top_k_python(light))
    got = run(device, source("prtkit_wavelet.wgsl", 1, bake.channels), "prtWaveletKernel", bake, light)
    assert rel(got, want) < TOL


def test_glsl_and_hlsl_kernels_match_prtkit(tmp_path, device, bake, light):
    need_vulkan(device)
    want = relight_wavelet_bake(bake, top_k_python(light))
    g = spirv(
        tmp_path, source("prtkit_wavelet.glsl", 1, bake.channels), "comp", defines=["PRT_COMPUTE", "PRT_WAVELET_KERNEL"]
    )
    h = spirv(
        tmp_path,
        source("prtkit_wavelet.hlsl", 1, bake.channels),
        "comp",
        hlsl_entry="prtWaveletKernel",
        defines=["PRT_COMPUTE"],
    )
    for code, entry in ((g, "main"), (h, "prtWaveletKernel")):
        assert rel(run(device, code, entry, bake, light), want) < TOL, entry
