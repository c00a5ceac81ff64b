"""The probe-grid kind (prtkit.kinds.probes, docs/probes.md): its file, its shading and its commands.

* the .npz round-trips, is deterministic, is named by the registry, and a broken one is refused in one line;
* shading in an open sky under a constant unit radiance gives the closed form E = pi (any normal, any window);
  with a general light it equals the unoccluded irradiance of prtkit.lights (A_l L_lm y_lm(n));
* trilinear interpolation of a linear field is exact; invalid probes get no weight; the Chebyshev test
  gives a probe behind a thin wall none either;
* ``prtkit bake --probes``, ``prtkit info``, ``prtkit relight`` to .npz and .json, and the one-line refusals;
* the engine layout (.engine.json + .engine.bin) reads back as the probe light, and the three.js form's
  ``SphericalHarmonics3.getIrradianceAt`` (three.js's formula, written out here) is ``probe_irradiance``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from meshes import icosphere
from prtkit import sh
from prtkit.errors import InputError
from prtkit.geometry import finish_mesh
from prtkit.io.npz import NpzReader, deterministic_npz
from prtkit.kinds import describe, kind_of, load_any
from prtkit.kinds.probes import (
    bake_probes,
    grid_points,
    interpolate,
    load_probes,
    probe_irradiance,
    probe_weights,
    relight_probes,
    save_probes_npz,
)
from prtkit.lights import irradiance


def _open_sky(counts=(3, 2, 2), order=3):
    """A grid in an open sky (the scene: a speck of ground far below)."""
    speck = icosphere(0, 0.01, (0, -100, 0))
    return bake_probes(speck, counts, bounds=((-1, 0, -1), (2, 1, 1)), order=order, rays=256)


def _sphere_light(order, rng):
    return rng.normal(size=(order * order, 3)) * 0.3 + np.r_[3.0, np.zeros(order * order - 1)][:, None]


def test_the_file_round_trips_and_is_deterministic(tmp_path):
    scene = icosphere(2, 1.0)
    bake = bake_probes(scene, "auto", bounds=((-2, -2, -2), (2, 2, 2)), spacing=1.0, order=3, rays=256)
    assert bake.counts == (4, 4, 4) and bake.moved.sum() == 8  # the 8 around the centre sit in the ball
    a, b = tmp_path / "a.npz", tmp_path / "b.npz"
    save_probes_npz(a, bake)
    save_probes_npz(b, bake_probes(scene, (4, 4, 4), bounds=((-2, -2, -2), (2, 2, 2)), order=3, rays=256))
    assert a.read_bytes() == b.read_bytes()
    assert kind_of(a).name == "probes"
    back = load_any(a)
    assert back.counts == bake.counts and np.array_equal(back.transfer, bake.transfer)
    assert np.array_equal(back.valid, bake.valid) and np.array_equal(back.moved, bake.moved)
    assert np.allclose(back.requested, grid_points(bake))
    info = describe(a)
    assert info["kind"] == "PRT probe grid" and info["probes"] == 64 and info["moved_probes"] == 8
    # A member missing, or of the wrong shape: one line naming the file.
    with NpzReader(a) as z:
        arrays = {n: z.read(n) for n in z.names}
    for broken in (
        {k: v for k, v in arrays.items() if k != "probe_depth"},
        {**arrays, "probe_valid": np.ones(3, bool)},
    ):
        c = tmp_path / "c.npz"
        c.write_bytes(deterministic_npz(broken))
        with pytest.raises(InputError) as e:
            load_probes(c)
        assert "\n" not in str(e.value) and str(c) in str(e.value)


@pytest.mark.parametrize("leak", ["chebyshev", "validity", "none"])
def test_open_sky_constant_light_gives_pi(leak, rng):
    bake = _open_sky()
    light = np.zeros((9, 3))
    light[0] = 2 * math.sqrt(math.pi)  # unit radiance from everywhere: L_00 = integral y_00 = 2 sqrt(pi)
    incident = relight_probes(bake, light)
    x = rng.uniform((-1, 0, -1), (2, 1, 1), size=(50, 3))
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for window in ("none", "hanning", "lanczos"):
        e = probe_irradiance(bake, incident, x, n, window=window, leak=leak)
        assert np.abs(e - math.pi).max() < 1e-5


def test_open_sky_irradiance_is_that_of_the_light(rng):
    bake = _open_sky(order=4)
    light = _sphere_light(4, rng)
    x = rng.uniform((-1, 0, -1), (2, 1, 1), size=(20, 3))
    n = rng.normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = probe_irradiance(bake, relight_probes(bake, light), x, n)
    want = sh.reconstruct(irradiance(light), n)  # prtkit.lights: E = sum A_l L_lm y_lm(n)
    assert np.abs(e - want).max() < 1e-4 * np.abs(want).max()


def test_trilinear_interpolation_of_a_linear_field_is_exact(rng):
    bake = _open_sky(counts=(3, 4, 2))
    a, b = np.array([0.7, -1.3, 2.1]), 0.4
    values = grid_points(bake) @ a + b
    lo, hi = grid_points(bake).min(0), grid_points(bake).max(0)
    x = rng.uniform(lo, hi, size=(200, 3))  # inside the probes' box
    for leak in ("none", "validity"):
        assert np.abs(interpolate(bake, values, x, leak=leak) - (x @ a + b)).max() < 1e-12
    # Outside the box the field is held at the box's faces.
    out = interpolate(bake, values, np.array([[10.0, 0.5, 0.0]]), leak="none")
    assert abs(out[0] - (np.array([hi[0], 0.5, 0.0]) @ a + b)) < 1e-12
    # An invalid probe gets no weight, the others share it.
    bake.valid[5] = False
    rows, w = probe_weights(bake, grid_points(bake)[5:6] + 0.01, leak="validity")
    assert w[rows == 5].sum() == 0 and abs(w.sum() - 1) < 1e-12


def test_the_chebyshev_test_keeps_light_from_leaking_through_a_wall():
    import trimesh

    slab = trimesh.creation.box(extents=(0.04, 4.0, 4.0))  # a thin wall at x = 0, two-sided (a closed solid)
    wall = finish_mesh("wall", np.asarray(slab.vertices), np.asarray(slab.faces))
    bake = bake_probes(wall, (2, 1, 1), bounds=((-1, 0, -0.5), (1, 1, 0.5)), order=2, rays=512)
    assert bake.valid.all()
    x = np.array([[-0.1, 0.5, 0.0]])  # just in front of the wall, on the first probe's side
    _, plain = probe_weights(bake, x, leak="none")
    rows, w = probe_weights(bake, x, np.array([[-1.0, 0, 0]]), leak="chebyshev")
    assert plain[0, :].reshape(-1)[np.argmax(rows[0] == 1)] > 0.3  # trilinear alone gives it 40 %
    assert w[0, rows[0] == 1].sum() < 1e-3 and abs(w.sum() - 1) < 1e-12


def _prtkit(*args):
    return subprocess.run(
        [sys.executable, "-m", "prtkit", *[str(a) for a in args]],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ},
    )


def test_the_commands(tmp_path, rng):
    import trimesh

    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=1).export(mesh)
    out = tmp_path / "probes.npz"
    r = _prtkit(
        "bake", mesh, "--probes", "3,2,2", "--bounds", "-2,-2,-2,2,2,2", "--order", 3, "--rays", 128, "-q", "-o", out
    )
    assert r.returncode == 0 and out.is_file(), r.stderr
    info = json.loads(_prtkit("info", out, "--json").stdout)
    assert info["file"] == str(out) and info["grid"] == [3, 2, 2] and info["rays"] == 128
    light = tmp_path / "light.json"
    from prtkit.lights import save_light

    save_light(light, _sphere_light(3, rng))
    for suffix in (".npz", ".json"):
        res = tmp_path / f"probe_light{suffix}"
        r = _prtkit("relight", out, "--light", light, "--rotate", "30", "-q", "-o", res)
        assert r.returncode == 0 and res.is_file(), r.stderr
    doc = json.loads((tmp_path / "probe_light.json").read_text())
    assert doc["format"] == "prtkit-probe-light" and len(doc["probes"]) == 12 and len(doc["probes"][0]["sh"]) == 9
    with NpzReader(tmp_path / "probe_light.npz") as z:
        assert z.read("incident").shape == (12, 9, 3)
    for args, names in (
        (("render", out, "--light", light, "-o", tmp_path / "x.png"), "probe grid"),
        (("relight", out, "--light", light, "--view", "0,0,3", "-o", tmp_path / "x.npz"), "--view"),
        (("relight", out, "--light", light, "--deform", mesh, "-o", tmp_path / "x.npz"), "--deform"),
        (("bake", mesh, "--probes", "2,2,2", "--texture", 32, "-o", tmp_path / "x.npz"), "--texture"),
        (("bake", mesh, "--probes", "2,2,2", "--mode", "unshadowed", "-o", tmp_path / "x.npz"), "--mode"),
        (("bake", mesh, "--spacing", 1, "-o", tmp_path / "x.npz"), "--spacing"),
    ):
        r = _prtkit(*args)
        lines = r.stderr.splitlines()
        assert r.returncode == 2 and len(lines) == 1 and names in lines[0], r.stderr
    assert not (tmp_path / "x.npz").exists() and not (tmp_path / "x.png").exists()


def _three_irradiance_at(sh27, n):
    """three.js r187 ``SphericalHarmonics3.fromArray(a).getIrradianceAt(n)``, line by line from its source
    (src/math/SphericalHarmonics3.js): coefficient k's (r, g, b) at a[3k .. 3k + 2]."""
    c = np.asarray(sh27, dtype=np.float64).reshape(9, 3)
    x, y, z = n[:, 0:1], n[:, 1:2], n[:, 2:3]
    t = c[0] * 0.886227  # pi * 0.282095
    t = t + c[1] * (2.0 * 0.511664 * y)  # (2 pi / 3) * 0.488603
    t = t + c[2] * (2.0 * 0.511664 * z)
    t = t + c[3] * (2.0 * 0.511664 * x)
    t = t + c[4] * (2.0 * 0.429043 * x * y)  # (pi / 4) * 1.092548
    t = t + c[5] * (2.0 * 0.429043 * y * z)
    t = t + c[6] * (0.743125 * z * z - 0.247708)  # (pi / 4) * 0.315392 * 3
    t = t + c[7] * (2.0 * 0.429043 * x * z)
    t = t + c[8] * (0.429043 * (x * x - y * y))  # (pi / 4) * 0.546274
    return t


def test_the_engine_and_three_exports(tmp_path, rng):
    import trimesh

    from prtkit.kinds.probes import load_probe_engine, probe_light

    mesh = tmp_path / "ico.ply"
    trimesh.creation.icosphere(subdivisions=1, radius=0.8).export(mesh)
    out = tmp_path / "probes.npz"
    r = _prtkit(
        "bake", mesh, "--probes", "3,2,3", "--bounds", "-2,-1,-2,2,1,2", "--order", 4, "--rays", 256, "-q", "-o", out
    )
    assert r.returncode == 0, r.stderr
    light = tmp_path / "light.json"
    from prtkit.lights import save_light

    save_light(light, _sphere_light(4, rng))
    for name in ("grid.engine.json", "grid.three.json"):
        r = _prtkit("relight", out, "--light", light, "--rotate", "20,10,0", "-q", "-o", tmp_path / name)
        assert r.returncode == 0 and (tmp_path / name).is_file(), r.stderr
    bake = load_probes(out)
    incident = relight_probes(bake, probe_light(light, 4, rotate=(20, 10, 0)))
    # The engine layout: the header names its buffer, and its arrays are the probe light's.
    assert (tmp_path / "grid.engine.bin").is_file()
    header, arrays = load_probe_engine(tmp_path / "grid.engine.json")
    assert header["grid"]["counts"] == [3, 2, 3] and header["sh"]["order"] == 4
    assert header["buffer"]["uri"] == "grid.engine.bin"
    assert np.array_equal(arrays["sh"], incident) and np.array_equal(arrays["positions"], bake.positions)
    assert np.array_equal(arrays["valid"].astype(bool), bake.valid) and np.array_equal(arrays["depth"], bake.depth)
    assert all(v["byteOffset"] % 4 == 0 for v in header["arrays"].values())
    # three.js: getIrradianceAt of each probe's SphericalHarmonics3 is prtkit's irradiance at the probe
    # (order 4: band 3 has A_3 = 0, so the order-3 export loses nothing).
    doc = json.loads((tmp_path / "grid.three.json").read_text())
    assert doc["format"] == "prtkit-probe-grid-three" and doc["dropped_bands"] == 1 and len(doc["probes"]) == 18
    n = rng.normal(size=(16, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    worst = 0.0
    for p, probe in enumerate(doc["probes"]):
        assert len(probe["sh"]) == 27 and probe["valid"] == bool(bake.valid[p])
        x = np.repeat(grid_points(bake)[p : p + 1], len(n), axis=0)
        want = probe_irradiance(bake, incident, x, n, leak="none")
        got = _three_irradiance_at(probe["sh"], n)
        worst = max(worst, float(np.abs(got - want).max() / np.abs(want).max()))
    print(f"three.js getIrradianceAt vs probe_irradiance: {worst:.2e} relative")
    assert worst <= 1e-4 and (~bake.valid | bake.moved).any()  # some probes sat in the ball
