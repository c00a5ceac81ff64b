"""The engine runtime's CPCA-compressed glossy bakes (prtkit_glossy_cpca.{h,wgsl,glsl,hlsl}, docs/runtime.md):
per cluster M_q0 L and M_qj L once a frame, per vertex Lin = M_q0 L + sum_j w_j M_qj L and the glossy shading
(Sloan, Hall, Hart & Snyder 2003, section 4), as ``prtkit.compress.matrix``.

Real glossy bakes of an icosphere (order 4, Phong 12, RGB and grey transfer) compressed by ``compress_bake``
(32, 16 and 8 bits) against prtkit's ``relight_glossy_bake`` of the compressed bake (which relights from the
CPCA form) and against numpy's ``cluster_incident``:

* C (C99 and C++17): ``prtClusterIncident`` and ``prtGlossyCPCA``;
* WGSL, GLSL and HLSL: ``prtGlossyCpcaKernel`` on lavapipe, given the cluster products from numpy.
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np
import pytest
from engine_build import (
    ERR_NULL,
    ERR_VALUE,
    OK,
    SZ,
    TOL,
    VP,
    F,
    I,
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
from prtkit.compress.matrix import cluster_incident
from prtkit.kinds.sh import bake_mesh, compress_bake, material_of, relight_glossy_bake
from prtkit.runtimes.engine import source
from prtkit.transfer import BakeOptions, GlossyMaterial

ORDER = 4
EYE = np.array([0.5, 1.2, 3.0])
lib = lib_fixture(
    {
        "prtGlossyFactors": [I, ctypes.c_float, F, F],
        "prtClusterIncident": [I, I, SZ, SZ, F, F, F, F, F, F, F, F],
        "prtGlossyCPCA": [I, SZ, SZ, ctypes.c_uint32, VP, I, F, F, F, F, F, F, F, F, F],
    }
)


@functools.cache
def glossy_bake(channels: int):
    mat = GlossyMaterial(lobe="phong", exponent=12.0, diffuse=(0.4, 0.3, 0.2), specular=(0.5, 0.5, 0.6))
    opt = BakeOptions(mode="shadowed", order=ORDER, rays=64, channels=channels)
    return bake_mesh(icosphere(2), opt, material=mat)


@functools.cache
def compressed(channels: int, bits: int):
    return compress_bake(glossy_bake(channels), clusters=5, pca=3, bits=bits)


# Made once per combination (cached), whichever order pytest runs the parameters in.
CASES = [(c, b) for c in (3, 1) for b in (32, 16, 8)]
IDS = [f"{'rgb' if c == 3 else 'grey'}-{b}bit" for c, b in CASES]


@pytest.fixture(params=CASES, ids=IDS)
def glossy(request):
    return glossy_bake(request.param[0])


@pytest.fixture
def comp(request, glossy):
    return compressed(glossy.channels, request.node.callspec.params["glossy"][1])


def light_for(seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    L = rng.normal(scale=0.3, size=(ORDER * ORDER, 3))
    L[0] += 1.5
    return f32(L)


def c_cluster_incident(lib, ct, channels, L):
    k, p, n2 = ct.n_clusters, ct.n_components, ORDER * ORDER
    means = f32(ct.means).reshape(k, channels, n2, n2)
    bases = f32(ct.bases).reshape(-1) if p else f32(np.zeros(1))  # (K, P, C, n2, n2)
    scales = [None if s is None else f32(s) for s in (ct.mean_scale, ct.basis_scale, ct.weight_scale)]
    cm, cb = np.zeros((k, 3, n2), np.float32), np.zeros((k, max(p, 1), 3, n2), np.float32)
    rc = lib.prtClusterIncident(
        ORDER,
        channels,
        k,
        p,
        fp(means),
        fp(scales[0]),
        fp(bases),
        fp(scales[1]),
        fp(scales[2]),
        fp(L),
        fp(cm),
        fp(cb),
    )
    assert rc == OK
    return cm, cb


def test_c_matches_prtkit(lib, glossy, comp):
    ct, c = comp.compressed, glossy.channels
    L = light_for()
    want = relight_glossy_bake(comp, L, EYE)
    mean, basis = cluster_incident(ct, L)
    cm, cb = c_cluster_incident(lib, ct, c, L)
    assert rel(cm, mean) < TOL and rel(cb[:, : ct.n_components], basis) < TOL
    mat = material_of(glossy)
    dif, lob = np.zeros(ORDER, np.float32), np.zeros(ORDER, np.float32)
    assert lib.prtGlossyFactors(ORDER, mat.phong_exponent, fp(dif), fp(lob)) == OK
    w = np.ascontiguousarray(ct.weights)
    bits = {np.dtype(np.float32): 32, np.dtype(np.int16): 16, np.dtype(np.int8): 8}[w.dtype]
    d, s = f32(mat.diffuse), f32(mat.specular)
    out = np.zeros((comp.n_vertices, 3), np.float32)
    for v in range(comp.n_vertices):
        view, n = f32(EYE - comp.positions[v]), f32(comp.normals[v])
        rc = lib.prtGlossyCPCA(
            ORDER,
            ct.n_clusters,
            ct.n_components,
            int(ct.labels[v]),
            w[v].ctypes.data_as(VP),
            bits,
            fp(cm),
            fp(cb),
            fp(n),
            fp(view),
            fp(dif),
            fp(lob),
            fp(d),
            fp(s),
            fp(out[v]),
        )
        assert rc == OK
    assert rel(out, want) < TOL


def test_c_refuses_bad_input(lib):
    out = np.full(3, 7.0, np.float32)
    one = f32(np.ones(64))
    w = f32([1.0])
    args = (w.ctypes.data_as(VP), 32, fp(one), fp(one), fp(f32([0, 1, 0])), fp(f32([0, 0, 1])), fp(one), fp(one))
    assert lib.prtGlossyCPCA(2, 2, 1, 2, *args, fp(one), fp(one), fp(out)) == ERR_VALUE  # label 2 of 2 clusters
    assert lib.prtGlossyCPCA(2, 2, 1, 0, w.ctypes.data_as(VP), 12, *args[2:], fp(one), fp(one), fp(out)) == ERR_VALUE
    assert lib.prtGlossyCPCA(2, 2, 1, 0, *args, None, fp(one), fp(out)) == ERR_NULL
    assert np.all(out == 7.0)


# -- shaders on lavapipe


@pytest.fixture(scope="module")
def device():
    return cpu_device()


def run(device, code, entry, glossy, comp, L):
    import wgpu

    ct = comp.compressed
    mean, basis = cluster_incident(ct, L)
    mat = material_of(glossy)
    params = np.zeros(12, np.float32)
    params[0:3], params[3] = EYE, mat.phong_exponent
    params[4:7], params[8:11] = mat.diffuse, mat.specular
    uni = device.create_buffer_with_data(data=params.tobytes(), usage=wgpu.BufferUsage.UNIFORM)
    arrays = {
        2: ct.labels.astype(np.uint32),
        3: f32(ct.weights).reshape(-1),
        4: mean.reshape(-1),
        5: basis.reshape(-1) if basis.size else np.zeros(1, np.float32),
        7: f32(comp.normals).reshape(-1),
        8: f32(comp.positions).reshape(-1),
    }
    out = output(device, 3 * comp.n_vertices)
    bufs = {b: storage(device, a) for b, a in arrays.items()} | {12: uni, 6: out}
    dispatch(device, code, entry, bufs, -(-comp.n_vertices // 64))
    return read(device, out).reshape(-1, 3)


def test_shaders_match_prtkit(tmp_path, device, glossy, comp):
    ct = comp.compressed
    L = light_for()
    want = relight_glossy_bake(comp, L, EYE)
    m = ct.n_components
    wgsl = source("prtkit_glossy_cpca.wgsl", ORDER, glossy.channels, m)
    assert rel(run(device, wgsl, "prtGlossyCpcaKernel", glossy, comp, L), want) < TOL
    need_vulkan(device)
    g = spirv(
        tmp_path,
        source("prtkit_glossy_cpca.glsl", ORDER, glossy.channels, m),
        "comp",
        defines=["PRT_COMPUTE", "PRT_GLOSSY_CPCA_KERNEL"],
    )
    h = spirv(
        tmp_path,
        source("prtkit_glossy_cpca.hlsl", ORDER, glossy.channels, m),
        "comp",
        hlsl_entry="prtGlossyCpcaKernel",
        defines=["PRT_COMPUTE"],
    )
    for code, entry in ((g, "main"), (h, "prtGlossyCpcaKernel")):
        assert rel(run(device, code, entry, glossy, comp, L), want) < TOL, entry
