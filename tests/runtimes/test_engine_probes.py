"""The engine runtime's probe grids (prtkit_probes.{h,wgsl,glsl,hlsl}, docs/runtime.md): relight (M L per probe),
leak-aware trilinear interpolation and irradiance at a point with a normal, as prtkit.kinds.probes.shade does.

A real probe grid (a ball and a wall in a 4 x 3 x 4 grid, so that probes move, some are invalid and the Chebyshev
test cuts the wall's far side) is relit and written in the engine layout (``save_probe_engine``: .engine.json
and .engine.bin); the tests read the arrays from the .bin by the header's byte ranges, as an engine does, and
compare against ``relight_probes`` / ``probe_weights`` / ``probe_irradiance``:

* C (C99 and C++17): ``prtRelightProbes``, ``prtProbeWeights`` (every leak mode), ``prtProbeInterpolate``,
  ``prtProbeIrradiance``, ``prtProbeShade``;
* WGSL, GLSL and HLSL: the kernels ``prtProbeRelightKernel`` and ``prtProbeShadeKernel`` on lavapipe.

Points whose octahedral depth texel is within 1e-3 texel of an edge for one of their probes are left out: there
float32 and float64 may pick different texels (the depth map is piecewise constant), which is not an error.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from engine_build import (
    C_FLAGS,
    CXX_FLAGS,
    ERR_NULL,
    ERR_ORDER,
    ERR_VALUE,
    HEADER,
    OK,
    SZ,
    TOL,
    U8P,
    U32,
    U32P,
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

from meshes import grid_plane, icosphere
from prtkit import sh
from prtkit.geometry import finish_mesh
from prtkit.kinds.probes import bake_probes, probe_irradiance, probe_weights, relight_probes, save_probe_engine
from prtkit.runtimes.engine import source
from prtkit.transfer.probes import oct_encode

LEAKS = {"none": 0, "validity": 1, "chebyshev": 2}
lib = lib_fixture(
    {
        "prtRelightProbes": [I, SZ, F, F, F],
        "prtProbeWeights": [F, F, U32P, F, U8P, F, U32, I, F, F, U32P, F],
        "prtProbeInterpolate": [I, U32P, F, F, F],
        "prtProbeIrradiance": [I, F, F, F, F],
        "prtProbeShade": [I, F, F, U32P, F, F, U8P, F, U32, I, F, F, F, F],
    }
)


class Grid:
    """The bake, its light and incident SH, and the engine layout's arrays as read from the .bin."""

    def __init__(self, tmp, order):
        ball = icosphere(2, 0.8)
        wall = grid_plane(6, 4.0, 0.0)  # y = 0, turned upright into the plane x = 0.9 below
        wall_pos = wall.positions[:, [1, 0, 2]] + [0.9, 0.0, 0.0]
        scene = finish_mesh(
            "scene",
            np.vstack([ball.positions, wall_pos]),
            np.vstack([ball.faces, wall.faces + len(ball.positions)]),
        )
        self.bake = bake_probes(scene, (4, 3, 4), bounds=((-2, -1.5, -2), (2, 1.5, 2)), order=order, rays=256)
        rng = np.random.default_rng(3)
        light = rng.normal(scale=0.3, size=(order * order, 3))
        light[0] += 2.0
        self.light = f32(light)
        self.incident = relight_probes(self.bake, self.light)
        header_path = tmp / "grid.engine.json"
        save_probe_engine(header_path, self.bake, self.incident)
        self.header = json.loads(header_path.read_text())
        blob = (tmp / self.header["buffer"]["uri"]).read_bytes()
        self.arrays = {}
        for name, v in self.header["arrays"].items():
            dtype = np.float32 if v["componentType"] == "float32" else np.uint8
            a = np.frombuffer(blob, dtype, count=int(np.prod(v["shape"])), offset=v["byteOffset"])
            self.arrays[name] = np.ascontiguousarray(a.reshape(v["shape"]))
        self.blob = blob
        g = self.header["grid"]
        self.lo, self.hi = f32(g["bounds"][0]), f32(g["bounds"][1])
        self.counts = np.array(g["counts"], np.uint32)
        self.size = self.header["depth"]["size"]
        self.factors = f32(self.header["sh"]["irradiance_factors"])
        self.points, self.normals = self._points(rng)

    def _points(self, rng):
        x = rng.uniform(self.lo, self.hi, size=(400, 3))
        x = x[np.linalg.norm(x, axis=1) > 0.85]  # outside the ball
        x = x[np.abs(x[:, 0] - 0.9) > 0.05]  # off the wall
        n = rng.normal(size=x.shape)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        x, n = f32(x).astype(np.float64), f32(n).astype(np.float64)
        rows, _ = probe_weights(self.bake, x, n, "none")
        d = x[:, None, :] - self.arrays["positions"][rows].astype(np.float64)
        t = (oct_encode(d.reshape(-1, 3) / np.linalg.norm(d.reshape(-1, 3), axis=1, keepdims=True)) + 1) * 0.5
        t = (t * self.size).reshape(len(x), 8, 2)
        far = np.abs(t - np.rint(t)).min(axis=(1, 2)) > 1e-3
        return x[far], n[far]


@pytest.fixture(scope="module", params=[3, 4], ids=["order3", "order4"])
def grid(request, tmp_path_factory):
    return Grid(tmp_path_factory.mktemp("probes"), request.param)


def test_the_grid_exercises_every_leak_rule(grid):
    b = grid.bake
    assert b.moved.any() and not b.valid.all()  # probes in the ball moved, in the wall invalid
    assert len(grid.points) > 200
    _, w_val = probe_weights(b, grid.points, grid.normals, "validity")
    _, w_cheb = probe_weights(b, grid.points, grid.normals, "chebyshev")
    assert np.abs(w_val - w_cheb).max() > 0.1  # the Chebyshev test matters here


def test_c_relight_matches_prtkit(lib, grid):
    b = grid.bake
    n2 = b.order**2
    out = np.zeros((b.n_probes, n2, 3), np.float32)
    assert lib.prtRelightProbes(b.order, b.n_probes, fp(f32(b.transfer)), fp(grid.light), fp(out)) == OK
    assert rel(out, grid.incident) < TOL
    np.testing.assert_array_equal(grid.arrays["sh"], grid.incident)  # what the layout holds


def c_weights(lib, grid, x, n, leak):
    a = grid.arrays
    rows, w = np.zeros(8, np.uint32), np.zeros(8, np.float32)
    rc = lib.prtProbeWeights(
        fp(grid.lo),
        fp(grid.hi),
        grid.counts.ctypes.data_as(U32P),
        fp(a["positions"]),
        a["valid"].ctypes.data_as(U8P),
        fp(a["depth"]),
        grid.size,
        LEAKS[leak],
        fp(f32(x)),
        None if n is None else fp(f32(n)),
        rows.ctypes.data_as(U32P),
        fp(w),
    )
    assert rc == OK
    return rows, w


@pytest.mark.parametrize("leak", list(LEAKS))
def test_c_weights_match_prtkit(lib, grid, leak):
    want_rows, want_w = probe_weights(grid.bake, grid.points, grid.normals, leak)
    for i in range(0, len(grid.points), 7):
        rows, w = c_weights(lib, grid, grid.points[i], grid.normals[i], leak)
        np.testing.assert_array_equal(rows, want_rows[i])
        np.testing.assert_allclose(w, want_w[i], rtol=0, atol=1e-6)
    # Without a normal: no wrap term.
    want_rows, want_w = probe_weights(grid.bake, grid.points[:5], None, leak)
    for i in range(5):
        rows, w = c_weights(lib, grid, grid.points[i], None, leak)
        np.testing.assert_allclose(w, want_w[i], rtol=0, atol=1e-6)


@pytest.mark.parametrize("leak", list(LEAKS))
def test_c_irradiance_matches_prtkit(lib, grid, leak):
    b, a = grid.bake, grid.arrays
    want = probe_irradiance(b, grid.incident, grid.points, grid.normals, leak=leak)
    got = np.zeros_like(want, dtype=np.float32)
    for i, (x, n) in enumerate(zip(grid.points, grid.normals, strict=True)):
        rc = lib.prtProbeShade(
            b.order,
            fp(grid.lo),
            fp(grid.hi),
            grid.counts.ctypes.data_as(U32P),
            fp(a["sh"]),
            fp(a["positions"]),
            a["valid"].ctypes.data_as(U8P),
            fp(a["depth"]),
            grid.size,
            LEAKS[leak],
            fp(grid.factors),
            fp(f32(x)),
            fp(f32(n)),
            fp(got[i]),
        )
        assert rc == OK
    assert rel(got, want) < TOL
    # The pieces one at a time, for one point: interpolate, then irradiance.
    rows, w = c_weights(lib, grid, grid.points[0], grid.normals[0], leak)
    lx = np.zeros((b.order**2, 3), np.float32)
    assert lib.prtProbeInterpolate(b.order, rows.ctypes.data_as(U32P), fp(w), fp(a["sh"]), fp(lx)) == OK
    e = np.zeros(3, np.float32)
    assert lib.prtProbeIrradiance(b.order, fp(lx), fp(f32(grid.normals[0])), fp(grid.factors), fp(e)) == OK
    assert rel(e, want[0]) < TOL


def test_the_factors_are_the_clamped_cosine(grid):
    np.testing.assert_allclose(grid.factors, sh.clamped_cosine(grid.bake.order), rtol=1e-7)


def test_c_refuses_bad_input(lib, grid):
    out = np.full(3, 7.0, np.float32)
    rows, w = np.zeros(8, np.uint32), np.full(8, 7.0, np.float32)
    x = f32([0, 0, 0])
    c = grid.counts.ctypes.data_as(U32P)
    args = (fp(grid.lo), fp(grid.hi), c, None, None, None, 0)
    assert lib.prtProbeWeights(*args, 1, fp(x), None, rows.ctypes.data_as(U32P), fp(w)) == ERR_NULL  # no validity
    assert lib.prtProbeWeights(*args, 7, fp(x), None, rows.ctypes.data_as(U32P), fp(w)) == ERR_VALUE
    assert lib.prtProbeWeights(*args, 0, fp(f32([np.nan, 0, 0])), None, rows.ctypes.data_as(U32P), fp(w)) == ERR_VALUE
    assert lib.prtProbeIrradiance(11, fp(x), fp(x), fp(x), fp(out)) == ERR_ORDER
    assert lib.prtProbeIrradiance(3, fp(f32(np.ones(27))), fp(x), fp(grid.factors), fp(out)) == ERR_VALUE  # n = 0
    assert np.all(out == 7.0) and np.all(w == 7.0)


@pytest.mark.parametrize("lang", ["c99", "c++17"])
def test_the_worked_c_example_of_the_docs_compiles(lang, tmp_path):
    """The second ```c block of docs/runtime.md (wavelet and probe grid), -Werror."""
    text = (Path(__file__).resolve().parents[2] / "docs" / "runtime.md").read_text()
    block = text.split("```c\n")[2].split("```", 1)[0]
    assert "prtProbeShade" in block and "prtWaveletTopK" in block
    src = tmp_path / ("example.c" if lang == "c99" else "example.cpp")
    src.write_text(block)
    cmd = [compiler("cc"), *C_FLAGS] if lang == "c99" else [compiler("c++"), *CXX_FLAGS]
    r = subprocess.run(
        [*cmd, "-c", f"-I{HEADER.parent}", str(src), "-o", str(tmp_path / "x.o")], capture_output=True, text=True
    )
    assert r.returncode == 0 and not r.stderr, r.stderr


# -- shaders on lavapipe


@pytest.fixture(scope="module")
def device():
    return cpu_device()


def grid_uniform(grid, leak: str) -> np.ndarray:
    """The 96 bytes of PrtProbeGrid (lo, hi, counts + S, leak, factors of bands 0..7)."""
    u = np.zeros(24, np.float32)
    u[0:3], u[4:7] = grid.lo, grid.hi
    ints = u.view(np.uint32)
    ints[8:11], ints[11], ints[12] = grid.counts, grid.size, LEAKS[leak]
    u[16 : 16 + len(grid.factors)] = grid.factors
    return u


def probe_buffers(device, grid, leak):
    import wgpu

    a, head = grid.arrays, grid.header["arrays"]
    v = head["valid"]
    valid = np.frombuffer(grid.blob, np.uint32, count=-(-v["byteLength"] // 4), offset=v["byteOffset"])  # as it lies
    uni = device.create_buffer_with_data(data=grid_uniform(grid, leak).tobytes(), usage=wgpu.BufferUsage.UNIFORM)
    return {
        23: storage(device, a["sh"].reshape(-1)),
        24: storage(device, a["positions"].reshape(-1)),
        25: storage(device, a["depth"].reshape(-1)),
        26: storage(device, valid),
        27: uni,
    }


def shade_on_gpu(device, grid, code, entry, leak):
    b = probe_buffers(device, grid, leak)
    b[8] = storage(device, f32(grid.points).reshape(-1))
    b[7] = storage(device, f32(grid.normals).reshape(-1))
    out = output(device, 3 * len(grid.points))
    dispatch(device, code, entry, {**b, 6: out}, -(-len(grid.points) // 64))
    return read(device, out).reshape(-1, 3)


def relight_on_gpu(device, grid, code, entry):
    b = grid.bake
    out = output(device, 3 * b.n_probes * b.order**2)
    bufs = {0: storage(device, grid.light.reshape(-1)), 28: storage(device, f32(b.transfer).reshape(-1)), 6: out}
    dispatch(device, code, entry, bufs, -(-b.n_probes * b.order**2 // 64))
    return read(device, out).reshape(b.n_probes, b.order**2, 3)


def codes(tmp_path, grid, kernel: str):
    """The kernel in WGSL, GLSL and HLSL: [(code, entry)]; GLSL and HLSL only on a Vulkan adapter."""
    order = grid.bake.order
    out = [(source("prtkit_probes.wgsl", order), kernel)]
    macro = {"prtProbeShadeKernel": "PRT_PROBE_SHADE_KERNEL", "prtProbeRelightKernel": "PRT_PROBE_RELIGHT_KERNEL"}
    out.append(
        (spirv(tmp_path, source("prtkit_probes.glsl", order), "comp", defines=["PRT_COMPUTE", macro[kernel]]), "main")
    )
    h = spirv(tmp_path, source("prtkit_probes.hlsl", order), "comp", hlsl_entry=kernel, defines=["PRT_COMPUTE"])
    out.append((h, kernel))
    return out


@pytest.mark.parametrize("leak", list(LEAKS))
def test_shaders_shade_as_prtkit(tmp_path, device, grid, leak):
    need_vulkan(device)
    want = probe_irradiance(grid.bake, grid.incident, grid.points, grid.normals, leak=leak)
    for code, entry in codes(tmp_path, grid, "prtProbeShadeKernel"):
        assert rel(shade_on_gpu(device, grid, code, entry, leak), want) < TOL, (entry, leak)


def test_shaders_relight_as_prtkit(tmp_path, device, grid):
    need_vulkan(device)
    for code, entry in codes(tmp_path, grid, "prtProbeRelightKernel"):
        assert rel(relight_on_gpu(device, grid, code, entry), grid.incident) < TOL, entry
