"""Wavelet source radiance fields (``--basis wavelet``): the shaded lamp of test_srf_scene over a floor, moving and
turning, with and without a blocker plate between, against brute-force ray casting of each frame's geometry
written there (trimesh's ray caster, 3000 rays per floor vertex over the cone that holds the bulb); beside it the
SH source and occlusion fields, which blur the plate's shadow; the cube size's convergence; the cache."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from test_srf_scene import brute_force_floor, lamp_scene, rms

import children
from prtkit.kinds.dynamic.fields import prepare_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.sources import prepare_sources, shade_frame_sources
from prtkit.kinds.dynamic.wavelet_fields import prepare_wavelet_fields
from prtkit.kinds.dynamic.wavelet_sources import (
    animate_wavelet_sources,
    prepare_wavelet_sources,
    shade_frame_wavelet_sources,
    wavelet_sources_cache_path,
)
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions
from prtkit.transfer.wavelet_field import WaveletFieldOptions

GRID = dict(shells=10, n_theta=13, n_phi=24)


def wavelet_scene(path, blocker: bool, n: int = 16, order: int = 1):
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=order), spheres=4, cache=False)
    opt = WaveletFieldOptions(n, min(256, 6 * n * n), **GRID)
    return ps, prepare_wavelet_fields(ps, opt, mode="unshadowed", cache=False), opt


def test_a_shaded_lamp_moving_and_turning_lights_the_floor_as_ray_casting_says(tmp_path):
    ps, ws, opt = wavelet_scene(lamp_scene(tmp_path / "lamp.glb"), blocker=False)
    sources = prepare_wavelet_sources(ps, opt, cache=False)
    assert sources[0] is None and sources[1] is not None and sources[1].size == 16
    n = ps.objects[0].mesh.n_vertices
    rng = np.random.default_rng(5)
    frames = animate_wavelet_sources(ps, ws, sources, [0.0, 1.0])
    for k, t in enumerate((0.0, 1.0)):
        got = shade_frame_wavelet_sources(ps, ws, sources, t)[:n]
        assert np.array_equal(got, frames[k, :n])
        exact, _ = brute_force_floor(ps, t, 3000, rng, order=1)
        peak = exact[:, 0].max()
        total = got[:, 0].sum() / exact[:, 0].sum()
        print(f"t={t:.0f}: floor rms / peak {rms(got, exact) / peak:.4f}, light on the floor x {total:.4f}")
        assert rms(got, exact) / peak < 0.04  # measured 0.031 and 0.020 (N 16: the bulb spans 1-2 texels)
        assert abs(total - 1) < 0.04  # measured 1.011, 0.987
        # the lamp's own colour, channel by channel (LE = 6, 5, 3)
        lit = exact[:, 0] > 0.2 * peak
        assert np.allclose(got[lit].sum(0) / got[lit, 0].sum(), [1.0, 5 / 6, 0.5], rtol=1e-5)
    # the lamp turns 35 degrees and moves: the light pool moves with it, far beyond the tolerance
    assert rms(frames[0, :n], frames[1, :n]) / frames[0, :n, 0].max() > 0.2


def test_a_plate_between_lamp_and_floor_casts_a_sharper_shadow_than_the_sh_fields(tmp_path):
    path = lamp_scene(tmp_path / "blocked.glb", blocker=True)
    ps, ws, opt = wavelet_scene(path, blocker=True)
    sources = prepare_wavelet_sources(ps, opt, cache=False)
    assert ws.fields[2] is not None and sources[2] is None  # the plate blocks and does not emit
    n = ps.objects[0].mesh.n_vertices
    exact = brute_force_floor(ps, 0.0, 3000, np.random.default_rng(9), blocker=True, order=1)[0]
    open_sky = brute_force_floor(ps, 0.0, 3000, np.random.default_rng(9), blocker=False, order=1)[0]
    got = shade_frame_wavelet_sources(ps, ws, sources, 0.0)[:n]
    ws.fields[2] = None  # the plate casts nothing: the light it takes
    unblocked = shade_frame_wavelet_sources(ps, ws, sources, 0.0)[:n]
    peak = open_sky[:, 0].max()
    lost_ref, lost = float((open_sky - exact)[:, 0].sum()), float((unblocked - got)[:, 0].sum())
    # SH at order 6, the same grid and rays per sample as the SH source tests
    ps6 = prepare_scene(path, BakeOptions(mode="unshadowed", order=6), spheres=4, cache=False)
    sh_opt = FieldOptions(order=6, rays=256, **GRID)
    sh = shade_frame_sources(
        ps6, prepare_fields(ps6, sh_opt, cache=False), prepare_sources(ps6, sh_opt, cache=False), 0
    )
    e_w, e_sh = rms(got, exact) / peak, rms(sh[:n], exact) / peak
    print(
        f"blocked floor rms / peak: wavelet N 16 {e_w:.4f}, SH order 6 {e_sh:.4f};"
        f" light the plate takes x {lost / lost_ref:.3f}"
    )
    assert lost_ref > 0.1 * float(open_sky[:, 0].sum())  # the plate takes a real part of the light
    assert e_w < 0.045  # measured 0.036-0.038
    assert abs(lost / lost_ref - 1) < 0.15  # measured 0.947
    assert e_sh > 1.4 * e_w  # measured 0.058-0.061 against 0.036-0.038


def test_the_error_falls_as_the_cube_refines(tmp_path):
    path = lamp_scene(tmp_path / "lamp.glb")
    errors = []
    for size in (4, 16):
        ps, ws, opt = wavelet_scene(path, blocker=False, n=size)
        got = shade_frame_wavelet_sources(ps, ws, prepare_wavelet_sources(ps, opt, cache=False), 0.0)
        n = ps.objects[0].mesh.n_vertices
        exact = brute_force_floor(ps, 0.0, 3000, np.random.default_rng(5), order=1)[0]
        errors.append(rms(got[:n], exact) / exact[:, 0].max())
    print("rms / peak at N 4, 16:", errors)
    assert errors[1] < 0.5 * errors[0]  # measured 0.103 -> 0.031


def test_the_fields_are_cached_beside_the_scene_and_a_damaged_cache_is_baked_again(tmp_path, capsys):
    path = lamp_scene(tmp_path / "lamp.glb")
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
    opt = WaveletFieldOptions(4, 32, shells=3, n_theta=3, n_phi=4)
    first = prepare_wavelet_sources(ps, opt)
    assert ps.stats["sources"] == "miss" and wavelet_sources_cache_path(path).is_file()
    again = prepare_wavelet_sources(ps, opt)
    assert ps.stats["sources"] == "hit"
    for a, b in zip(first[1].channels, again[1].channels):
        assert np.array_equal(a.indices, b.indices) and np.array_equal(a.values, b.values)
    other = WaveletFieldOptions(4, 16, shells=3, n_theta=3, n_phi=4)
    prepare_wavelet_sources(ps, other)
    assert ps.stats["sources"] == "miss"
    prepare_wavelet_sources(ps, opt)  # the other option set's fields kept beside this one's
    assert ps.stats["sources"] == "hit"
    # prtkit info (the real command) against the file's own arrays read with numpy
    cp = wavelet_sources_cache_path(path)
    proc = children.start([sys.executable, "-m", "prtkit", "info", cp, "--json"], stdout=subprocess.PIPE, text=True)
    out, _ = proc.communicate(timeout=300)
    d = json.loads(out)
    assert proc.returncode == 0 and d["kind"] == "source-field cache" and d["basis"] == "wavelet"
    z = np.load(cp)
    keys = [str(z[f"key_{j}"]) for j in range(6)]
    assert sorted(k[-2:] for k in keys) == [":b", ":b", ":g", ":g", ":r", ":r"] and len({k[:-2] for k in keys}) == 2
    assert d["sources"] == 2 and d["cube_size"] == [4] and d["terms"] == [16, 32]
    grids = sorted(list(z[f"indices_{j}"].shape) for j in range(6))[::3]
    assert sorted(d["grids"]) == grids == [[3, 3, 4, 16], [3, 3, 4, 32]]
    assert d["bytes"] == sum(z[f"indices_{j}"].nbytes + z[f"values_{j}"].nbytes for j in range(6))
    wavelet_sources_cache_path(path).write_bytes(b"PK\x03\x04 not a cache")
    prepare_wavelet_sources(ps, opt)
    assert ps.stats["sources"] == "miss"
    assert "baking the wavelet source fields again" in capsys.readouterr().err


def test_a_scene_without_emitters_has_no_sources_and_adds_nothing(tmp_path):
    from meshes import grid_plane
    from prtkit.io.gltf_scene import NodeSpec, scene_glb

    plane = grid_plane(4, 2.0)
    path = tmp_path / "plain.glb"
    path.write_bytes(scene_glb([NodeSpec("floor", plane.positions, plane.faces)]))
    ps, ws, opt = wavelet_scene(path, blocker=False, n=4)
    sources = prepare_wavelet_sources(ps, opt)
    assert sources == [None] and ps.stats["sources"] == "none"
    assert not animate_wavelet_sources(ps, ws, sources, [0.0]).any()
    with pytest.raises(ValueError, match="one per object"):
        shade_frame_wavelet_sources(ps, ws, [], 0.0)


def test_animate_with_wavelet_fields_lights_the_floor_by_the_lamp_from_the_cli(tmp_path):
    """``prtkit animate --shadows fields --basis wavelet`` under a black map: the lamp's light on the floor against
    ray casting, the bulb's glow; ``--no-local-lights`` leaves both out; ``-o X.glb`` writes the lamp for the page
    (tests/viewer/test_viewer_wavelet_lamps.py) without a warning."""
    from prtkit.io.images import write_image
    from prtkit.wavelet.cube import FACE_NAMES

    path = lamp_scene(tmp_path / "lamp.glb")
    sky = tmp_path / "black"
    sky.mkdir()
    for name in FACE_NAMES:
        write_image(sky / f"{name}.exr", np.zeros((8, 8, 3), np.float32))
    common = ["animate", path, "--shadows", "fields", "--basis", "wavelet", "--cube-size", "8", "--light", sky]
    common += ["--mode", "unshadowed", "--frames", "1", "--fps", "1", "-q"]

    def prtkit(*args):
        proc = children.start([sys.executable, "-m", "prtkit", *map(str, args)], stderr=subprocess.PIPE, text=True)
        _, err = proc.communicate(timeout=600)
        return proc.returncode, err

    for name, extra in (("lit", []), ("dark", ["--no-local-lights"])):
        rc, err = prtkit(*common, *extra, "-o", tmp_path / f"{name}.npz")
        assert rc == 0, err
    assert (tmp_path / "lamp.wsources.npz").is_file()
    ps = prepare_scene(path, BakeOptions(mode="unshadowed", order=1), spheres=1, cache=False)
    n = ps.objects[0].mesh.n_vertices
    exact = brute_force_floor(ps, 0.0, 3000, np.random.default_rng(4), order=1)[0]
    got = np.load(tmp_path / "lit.npz")["radiance"][0]
    print("CLI floor rms / peak", rms(got[:n], exact) / exact[:, 0].max())
    assert rms(got[:n], exact) / exact[:, 0].max() < 0.06  # measured 0.045 at N 8 (the accuracy: tests above)
    assert np.allclose(got[n : n + 8], [6.0, 5.0, 3.0], rtol=1e-6)  # the bulb glows
    assert not np.load(tmp_path / "dark.npz")["radiance"].any()
    rc, err = prtkit(*common, "-o", tmp_path / "page.glb")
    assert rc == 0 and "warning" not in err, err
