"""prtkit.h, phase 2 (docs/runtime.md): zonal harmonics, LDPRT and engine SH bases, run through ctypes.

Compiled as C99 and C++17 with -Werror, against prtkit's Python: ``prtkit.sh`` (rotate_zonal, convolve),
the frames of ``prtkit.geometry``, ``relight_ldprt_bake`` / ``relight_ldprt`` on real ``fit_ldprt`` bakes
(rest pose, a rotated pose, a skinned pose of the bending tube), and the engine conversions of
``prtkit.runtimes.engines`` and the files of ``prtkit light --format``.  "Relative" error is
max |C - Python| / max |Python| over the whole array; every check is < 1e-5.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from engine_build import (
    ERR_CHANNELS,
    ERR_NULL,
    ERR_ORDER,
    ERR_SIZE,
    ERR_VALUE,
    OK,
    SZ,
    TOL,
    U32P,
    F,
    I,
    f32,
    fp,
    lib_fixture,
    rel,
)

from prtkit import sh
from prtkit.geometry import finish_mesh, frames_from_tangents
from prtkit.kinds.ldprt import fit_ldprt, pose_frames, relight_ldprt_bake
from prtkit.kinds.ldprt.skin_files import bending_tube, skinned_pose
from prtkit.kinds.sh import bake_mesh
from prtkit.relight.ldprt import relight_ldprt
from prtkit.runtimes.engines import filament_coefficients, three_coefficients, to_engine_order, unity_coefficients
from prtkit.transfer import BakeOptions

ENGINES = {"three": 0, "filament": 1, "filament-radiance": 2, "unity": 3}

SIGNATURES = {
    "prtRotateZH": [I, F, F, F, SZ],
    "prtConvolveSH": [I, I, F, F, F],
    "prtConvolveZH": [I, I, F, F, F],
    "prtLdprtFrame": [F, F, F],
    "prtSkinVertex": [SZ, F, U32P, F, F, F, F, F, F, F],
    "prtLdprt": [I, I, I, F, F, F, F, F],
    "prtRelightLdprt": [I, I, I, SZ, F, F, F, F, F],
    "prtToEngineSH": [I, I, F, F],
    "prtFromEngineSH": [I, F, I, F],
}

lib = lib_fixture(SIGNATURES)


def unit_dirs(rng, n=40):
    d = rng.normal(size=(n, 3))
    return np.vstack([d / np.linalg.norm(d, axis=1, keepdims=True), np.eye(3), -np.eye(3)])


# -- zonal harmonics against prtkit.sh


@pytest.mark.parametrize("order", range(1, 9))
def test_zonal_rotation_and_convolution_match_prtkit_sh(lib, order, rng):
    n2 = order * order
    z = f32(rng.normal(size=order))
    for axis in unit_dirs(rng, 20):
        out = np.zeros(n2, np.float32)
        assert lib.prtRotateZH(order, fp(z), fp(f32(2.5 * axis)), fp(out), n2) == OK  # need not be unit
        assert rel(out, sh.rotate_zonal(z.astype(np.float64), axis)) < TOL
    for channels in (1, 3):
        c = f32(rng.normal(size=(n2, channels)))
        a = f32(rng.normal(size=order))
        out = np.zeros_like(c)
        assert lib.prtConvolveSH(order, channels, fp(a), fp(c), fp(out)) == OK
        assert rel(out, sh.convolve(c.astype(np.float64), a)) < TOL
        assert lib.prtConvolveZH(order, channels, fp(z), fp(c), fp(out)) == OK
        assert rel(out, sh.convolve(c.astype(np.float64), sh.factors_from_zonal(z))) < TOL
    # Irradiance of a light is the convolution with the clamped cosine: prtkit.sh's own factors.
    L = f32(rng.normal(size=(n2, 3)))
    out = np.zeros_like(L)
    assert lib.prtConvolveSH(order, 3, fp(f32(sh.clamped_cosine(order))), fp(L), fp(out)) == OK
    assert rel(out, sh.convolve(L.astype(np.float64), sh.clamped_cosine(order))) < TOL


def test_zonal_bad_input(lib):
    out = np.full(64, 7.0, np.float32)
    z = f32(np.ones(8))
    assert lib.prtRotateZH(11, fp(z), fp(f32([0, 1, 0])), fp(out), 64) == ERR_ORDER  # runtime: orders 1..10
    assert lib.prtRotateZH(3, fp(z), fp(f32([0, 0, 0])), fp(out), 64) == ERR_VALUE
    assert lib.prtRotateZH(3, fp(z), fp(f32([0, 1, 0])), fp(out), 8) == ERR_SIZE
    assert lib.prtRotateZH(3, None, fp(f32([0, 1, 0])), fp(out), 64) == ERR_NULL
    assert lib.prtConvolveSH(0, 3, fp(z), fp(out), fp(out)) == ERR_ORDER
    assert lib.prtConvolveSH(3, 0, fp(z), fp(out), fp(out)) == ERR_CHANNELS
    assert lib.prtConvolveZH(3, 3, None, fp(out), fp(out)) == ERR_NULL
    assert np.all(out == 7.0)


# -- LDPRT on real fit_ldprt bakes


@pytest.fixture(scope="module")
def tube():
    pos, faces, skin = bending_tube(rings=8, around=10)
    return finish_mesh("tube", pos, faces), skin


@pytest.fixture(scope="module", params=[(4, 3, 2), (3, 1, 3)], ids=lambda p: f"order{p[0]}-ch{p[1]}-lobes{p[2]}")
def ldprt(request, tube):
    order, channels, lobes = request.param
    opts = BakeOptions(mode="shadowed", order=order, rays=64, channels=channels, max_distance=0.3)
    return fit_ldprt(bake_mesh(tube[0], opts), lobes, iterations=10)


def light_for(order: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    L = rng.normal(scale=0.3, size=(order * order, 3))
    L[0] += 1.5
    return L.astype(np.float32)


def c_frames(lib, normals, tangents) -> np.ndarray:
    out = np.zeros((len(normals), 9), np.float32)
    n, t = f32(normals), f32(tangents)
    for v in range(len(n)):
        assert lib.prtLdprtFrame(fp(n[v]), fp(t[v]), fp(out[v])) == OK
    return out


def c_relight(lib, b, frames, light) -> np.ndarray:
    out = np.zeros((b.n_vertices, 3), np.float32)
    axes, coeffs = f32(b.axes), f32(b.coeffs)
    rc = lib.prtRelightLdprt(b.order, b.channels, b.lobes, b.n_vertices, fp(f32(frames)), fp(axes), fp(coeffs),
                             fp(light), fp(out))  # fmt: skip
    assert rc == OK
    one = np.zeros(3, np.float32)
    rc = lib.prtLdprt(b.order, b.channels, b.lobes, fp(f32(frames)[3]), fp(axes[3]), fp(coeffs[3]), fp(light), fp(one))
    assert rc == OK
    np.testing.assert_array_equal(one, out[3])
    return out


def test_ldprt_frames_match_prtkit(lib, ldprt):
    """prtLdprtFrame from a normal and the neighbour edge = pose_frames (prtkit.geometry.edge_frames)."""
    p, nb = ldprt.positions, ldprt.neighbours
    t = np.where((nb >= 0)[:, None], p[np.maximum(nb, 0)] - p, 0.0)
    got = c_frames(lib, ldprt.normals, t)
    assert rel(got, pose_frames(ldprt).reshape(-1, 9)) < TOL
    # A tangent along the normal, or none, takes the fallback axis as prtkit does.
    n = np.array([[0.2, 0.9, -0.1], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]])
    bad = np.vstack([3 * n[0], np.zeros(3), n[2]])
    assert rel(c_frames(lib, n, bad), frames_from_tangents(n, bad).reshape(-1, 9)) < TOL


def test_ldprt_relight_matches_python(lib, ldprt):
    L = light_for(ldprt.order)
    want = relight_ldprt_bake(ldprt, L)
    assert rel(c_relight(lib, ldprt, pose_frames(ldprt).reshape(-1, 9), L), want) < TOL


def test_ldprt_relight_of_a_rotated_pose(lib, ldprt):
    """The whole mesh turned by R: frames from the turned normals and edges, lobes turned with them."""
    R = sh.euler_yxz(40, -25, 15)
    p, n = ldprt.positions @ R.T, ldprt.normals @ R.T
    L = light_for(ldprt.order)
    want = relight_ldprt_bake(ldprt, L, positions=p, normals=n)
    nb = ldprt.neighbours
    frames = c_frames(lib, n, np.where((nb >= 0)[:, None], p[np.maximum(nb, 0)] - p, 0.0))
    got = c_relight(lib, ldprt, frames, L)
    assert rel(got, want) < TOL
    assert rel(got, relight_ldprt_bake(ldprt, L)) > 1e-2  # the pose matters


def test_ldprt_relight_of_a_skinned_pose(lib, ldprt, tube):
    """Linear blend skinning in C (prtSkinVertex) of the rest frames' normal and tangent, then the frame and
    the lobes, against prtkit's skinned_pose + frames_from_tangents + relight_ldprt (as prt_ldprt.vert)."""
    skin = tube[1]
    mats = skin.key_world(len(skin.times) // 2) @ np.linalg.inv(skin.rest_world())  # mid-bend, (J, 4, 4)
    fr = pose_frames(ldprt)
    L = light_for(ldprt.order)
    p, n, tg = skinned_pose(skin.joints, skin.weights, mats, ldprt.positions, fr[:, :, 1], fr[:, :, 0])
    want = relight_ldprt(frames_from_tangents(n, tg), ldprt.axes, ldprt.coeffs, L)
    m, w, j = f32(mats.reshape(-1, 16)), f32(skin.weights), np.ascontiguousarray(skin.joints, np.uint32)
    pos, nrm, tan = f32(ldprt.positions), f32(fr[:, :, 1]), f32(fr[:, :, 0])
    sp, sn, st = (np.zeros((ldprt.n_vertices, 3), np.float32) for _ in range(3))
    for v in range(ldprt.n_vertices):
        rc = lib.prtSkinVertex(len(mats), fp(m), j[v].ctypes.data_as(U32P), fp(w[v]), fp(pos[v]), fp(nrm[v]),
                               fp(tan[v]), fp(sp[v]), fp(sn[v]), fp(st[v]))  # fmt: skip
        assert rc == OK
    assert rel(sp, p) < TOL and rel(sn, n) < TOL and rel(st, tg) < TOL
    got = c_relight(lib, ldprt, c_frames(lib, sn, st), L)
    assert rel(got, want) < TOL
    assert rel(got, relight_ldprt_bake(ldprt, L)) > 1e-2


def test_ldprt_bad_input(lib):
    fr, a, z = f32(np.eye(3)), f32([[0, 1, 0]] * 2), f32(np.ones((3, 2, 3)))
    L, out = f32(np.ones((9, 3))), np.full((2, 3), 7.0, np.float32)
    assert lib.prtLdprt(11, 3, 2, fp(fr), fp(a), fp(z), fp(L), fp(out)) == ERR_ORDER
    assert lib.prtLdprt(3, 2, 2, fp(fr), fp(a), fp(z), fp(L), fp(out)) == ERR_CHANNELS
    assert lib.prtLdprt(3, 3, 5, fp(fr), fp(a), fp(z), fp(L), fp(out)) == ERR_SIZE
    assert lib.prtLdprt(3, 3, 2, fp(fr), None, fp(z), fp(L), fp(out)) == ERR_NULL
    frames = f32([np.eye(3).ravel(), np.zeros(9)])  # the second vertex's frame turns its axes to zero
    assert lib.prtRelightLdprt(3, 3, 1, 2, fp(frames), fp(a), fp(z), fp(L), fp(out)) == ERR_VALUE
    assert lib.prtLdprtFrame(fp(f32([0, 0, 0])), fp(f32([1, 0, 0])), fp(out)) == ERR_VALUE
    idx = np.array([0, 1, 0, 0], np.uint32)
    m = f32(np.eye(4).reshape(1, 16))
    v3 = f32([0, 1, 0])
    rc = lib.prtSkinVertex(1, fp(m), idx.ctypes.data_as(U32P), fp(f32([1, 0, 0, 0])), None, fp(v3), fp(v3), None,
                           fp(out[0]), fp(out[1]))  # fmt: skip
    assert rc == ERR_VALUE  # joint 1 of 1
    assert np.all(out == 7.0)


# -- engine SH bases against prtkit.runtimes.engines and prtkit light --format


def python_engine(fmt: str, light) -> np.ndarray:
    """The engine's 27 floats in the runtime's layout: (9, 3) for three and Filament, Unity's (3, 9)."""
    if fmt == "three":
        return three_coefficients(light)
    if fmt == "unity":
        return unity_coefficients(light)
    return filament_coefficients(light, "irradiance" if fmt == "filament" else "radiance")


@pytest.mark.parametrize("fmt", list(ENGINES))
@pytest.mark.parametrize("order", [1, 2, 3, 5])
def test_engine_sh_matches_the_python_conversions(lib, fmt, order, rng):
    L = f32(rng.normal(size=(order * order, 3)))
    out = np.zeros(27, np.float32)
    assert lib.prtToEngineSH(ENGINES[fmt], order, fp(L), fp(out)) == OK
    want = python_engine(fmt, L.astype(np.float64))
    assert rel(out, want.ravel()) < TOL
    back = np.zeros((order * order, 3), np.float32)
    assert lib.prtFromEngineSH(ENGINES[fmt], fp(out), order, fp(back)) == OK
    expect = np.zeros_like(back)
    n = min(order, 3) ** 2
    expect[:n] = to_engine_order(L)[:n]  # bands past 2 do not survive an engine's order 3
    assert rel(back, expect) < TOL


def _files(tmp_path):
    from prtkit.cli import main

    args = ["light", "--sun", "0.3,0.8,-0.5", "--intensity", "2", "--sky", "0.2,0.3,0.5:0.05,0.04,0.03", "--order", "3"]
    assert main([*args, "-o", str(tmp_path / "ref.json"), "--quiet"]) == 0
    for fmt in ENGINES:
        suffix = ".json" if fmt in ("three", "unity") else ".txt"
        assert main([*args, "--format", fmt, "-o", str(tmp_path / f"{fmt}{suffix}"), "--quiet"]) == 0
    return tmp_path


def read_engine_file(d, fmt: str) -> np.ndarray:
    """The 27 floats of a ``prtkit light --format FMT`` file, as the engine's loader reads them."""
    if fmt == "three":
        return np.array(json.loads((d / "three.json").read_text())["object"]["sh"], np.float32)
    if fmt == "unity":
        return np.array(json.loads((d / "unity.json").read_text())["sh"], np.float32)
    num = r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)"
    rows = [re.match(rf"\({num},{num},{num}\)", line).groups() for line in (d / f"{fmt}.txt").read_text().splitlines()]
    return np.array(rows, np.float32).ravel()


def test_engine_sh_reads_and_writes_the_light_files(lib, tmp_path):
    from prtkit.lights import load_light

    d = _files(tmp_path)
    L = f32(load_light(d / "ref.json"))
    for fmt, code in ENGINES.items():
        data = read_engine_file(d, fmt)
        out = np.zeros(27, np.float32)
        assert lib.prtToEngineSH(code, 3, fp(L), fp(out)) == OK
        assert rel(out, data) < TOL, fmt  # what the C writes is the file
        back = np.zeros((9, 3), np.float32)
        assert lib.prtFromEngineSH(code, fp(f32(data)), 3, fp(back)) == OK
        assert rel(back, L) < TOL, fmt  # and the file read back is the prtkit light


def test_engine_sh_bad_input(lib):
    L, out = f32(np.ones((9, 3))), np.full(27, 7.0, np.float32)
    assert lib.prtToEngineSH(4, 3, fp(L), fp(out)) == ERR_VALUE
    assert lib.prtToEngineSH(-1, 3, fp(L), fp(out)) == ERR_VALUE
    assert lib.prtToEngineSH(0, 11, fp(L), fp(out)) == ERR_ORDER
    assert lib.prtFromEngineSH(0, None, 3, fp(out)) == ERR_NULL
    assert np.all(out == 7.0)
