"""Wavelet shadow fields in a dynamic scene: a moving, turning thin plate over a floor under a sun (a small bright
disc and a dim sky), each frame's floor radiance against an Embree wavelet bake of that frame's geometry, with
the SH shadow fields beside it; the cache and what ``prtkit info`` reads of it."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from meshes import grid_plane
from prtkit import wavelet
from prtkit.errors import ParameterError
from prtkit.geometry import finish_mesh
from prtkit.io.gltf_scene import NodeSpec, scene_glb
from prtkit.kinds.dynamic.fields import animate_fields, prepare_fields
from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.wavelet_field_cache import wavelet_fields_cache_path
from prtkit.kinds.dynamic.wavelet_fields import (
    animate_wavelet_fields,
    default_options,
    prepare_wavelet_fields,
    shade_frame_wavelet,
)
from prtkit.kinds.registry import describe, kind_of
from prtkit.lights import Environment, project_environment
from prtkit.lights.wavelet import project_wavelet
from prtkit.relight.wavelet import relight_wavelet
from prtkit.transfer import BakeOptions
from prtkit.transfer.shadow_field import FieldOptions
from prtkit.transfer.wavelet import bake_wavelet
from prtkit.transfer.wavelet_field import WaveletFieldOptions

N = 16
TERMS = 200
SUN = np.array([0.35, 1.0, 0.2]) / np.linalg.norm([0.35, 1.0, 0.2])


def sun_and_sky(size=64, sun_deg=6.0, sun=60.0, sky=0.2):
    """A cube environment (6, S, S, 3): a disc of ``sun_deg`` degrees radius, radiance ``sun``, in a sky of ``sky``."""
    d = wavelet.cube_directions(size)
    pix = np.full((6, size, size, 3), sky)
    pix[(d @ SUN) > math.cos(math.radians(sun_deg))] = sun
    return Environment.from_array(pix)


def _quat(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    h = math.radians(degrees) / 2
    return [*(a * math.sin(h)), math.cos(h)]


def plate_scene(path, floor_cells=24):
    b = trimesh.creation.box(extents=(1.2, 0.06, 1.2))
    v, f = np.asarray(b.vertices), np.asarray(b.faces)
    plane = grid_plane(floor_cells, 3.0)
    times = np.array([0.0, 1.0])
    keys_t = [[0.2, 0.55, -0.1], [-0.3, 0.7, 0.2]]
    keys_r = [_quat((1, 0, 0.3), 25), _quat((0.2, 1, 0.5), 60)]
    path.write_bytes(
        scene_glb(
            [
                NodeSpec("floor", plane.positions, plane.faces, color=(1, 1, 1)),
                NodeSpec("plate", v, f, color=(1, 1, 1), times=times, translations=keys_t, rotations=keys_r),
            ]
        )
    )
    return plane, v, f, times


def test_plate_under_a_sun_against_an_embree_wavelet_bake_of_each_frame(tmp_path):
    plane, v, f, times = plate_scene(tmp_path / "plate.glb")
    env = sun_and_sky()
    ps = prepare_scene(tmp_path / "plate.glb", BakeOptions(mode="unshadowed", order=6), spheres=4, cache=False)
    ws = prepare_wavelet_fields(ps, default_options(N), cache=True)  # the defaults: 12 x 13 x 24, 128 terms
    assert ws.fields[0] is None and ws.fields[1] is not None  # the open floor casts nothing
    cube = wavelet.wavelet_to_cube(project_wavelet(env, N).coeffs, N).reshape(3, -1)
    times3 = np.array([0.0, 0.5, 1.0])
    frames = animate_wavelet_fields(ps, ws, cube, times3, terms=TERMS)
    # The SH shadow fields of the same scene at order 6 under the same environment, side by side.
    sh_fields = prepare_fields(ps, FieldOptions(order=6, shells=10, n_theta=13, n_phi=24, rays=128), cache=False)
    sh_frames = animate_fields(ps, sh_fields, project_environment(env, 6), times3)
    light = project_wavelet(env, N).terms(TERMS, "area")  # what prtkit relight of a wavelet bake uses
    n = plane.n_vertices
    for k, t in enumerate(times3):
        m = ps.scene.world_matrices(float(t))[1]
        posed = finish_mesh("plate", v @ m[:3, :3].T + m[:3, 3], f)
        ref_bake = bake_wavelet(plane, N, BakeOptions(mode="shadowed"), rays=48 * N * N, bits=16, blockers=[posed])
        ref = relight_wavelet(ref_bake.transfer, light)[:, 0]
        got, sh = frames.radiance[k, :n, 0], sh_frames.radiance[k, :n, 0]
        e_w, e_sh = float(np.sqrt(np.mean((got - ref) ** 2))), float(np.sqrt(np.mean((sh - ref) ** 2)))
        print(
            f"t={t}: floor {ref.min():.3f}..{ref.max():.3f} (Embree); rms wavelet fields {e_w:.4f} (max"
            f" {np.abs(got - ref).max():.3f}), SH fields order 6 {e_sh:.4f} (max {np.abs(sh - ref).max():.3f})"
        )
        # Measured (N 16, 200 light terms): wavelet 0.021 / 0.022 / 0.018, SH order 6: 0.061 / 0.063 / 0.063.
        assert ref.max() - ref.min() > 0.5  # a deep, sharp shadow
        assert e_w < 0.03
        assert e_sh > 0.05 and e_sh > 2.0 * e_w  # the sun's shadow the SH fields blur
        single, _ = shade_frame_wavelet(ps, ws, cube, float(t), TERMS)
        assert np.array_equal(single, frames.radiance[k])
    # The cache: a second prepare reads the field back (the same bytes), prtkit info describes it.
    again = prepare_wavelet_fields(ps, default_options(N), cache=True)
    assert again.stats["fields"] == "hit" and again.fields[1].values.tobytes() == ws.fields[1].values.tobytes()
    cp = wavelet_fields_cache_path(tmp_path / "plate.glb")
    assert kind_of(cp).name == "fields"
    d = describe(cp)
    stored = d["errors"][0]
    print(f"plate field: {d['field_bytes'][0]} bytes, stored look-up error {stored}")
    assert d["basis"] == "wavelet" and d["cube_size"] == [N] and d["terms"] == [128] and d["grids"] == [[12, 13, 24]]
    assert d["field_bytes"] == [12 * 13 * 24 * 128 * 8] and 0.05 < stored < 0.4


def test_wavelet_fields_refuse_local_lights_and_other_modes(tmp_path):
    plate_scene(tmp_path / "p.glb", floor_cells=2)
    ps = prepare_scene(tmp_path / "p.glb", BakeOptions(mode="unshadowed", order=1), spheres=4, cache=False)
    with pytest.raises(ParameterError, match="mode"):
        prepare_wavelet_fields(ps, WaveletFieldOptions(4, 16, shells=2, n_theta=3, n_phi=4), mode="interreflected")
    ws = prepare_wavelet_fields(ps, WaveletFieldOptions(4, 16, shells=2, n_theta=3, n_phi=4), cache=False)
    assert ws.fields[1] is not None and ws.transfers[0].shape == (9, 96)  # the plate casts, the 3 x 3 floor receives
    with pytest.raises(ParameterError, match="lights"):
        shade_frame_wavelet(ps, ws, np.ones((3, 96)), 0.0, 16, lights=[object()])
    with pytest.raises(ValueError, match="terms"):
        shade_frame_wavelet(ps, ws, np.ones((3, 96)), 0.0, 97)


def test_the_cache_keeps_every_option_sets_fields(tmp_path):
    """Two option sets share SCENE.wfields.npz: after both are baked, alternating them re-bakes neither."""
    plate_scene(tmp_path / "p.glb", floor_cells=2)
    ps = prepare_scene(tmp_path / "p.glb", BakeOptions(mode="unshadowed", order=1), spheres=4, cache=False)
    a = WaveletFieldOptions(4, 16, shells=2, n_theta=3, n_phi=4)
    b = WaveletFieldOptions(4, 8, shells=2, n_theta=3, n_phi=4)
    assert prepare_wavelet_fields(ps, a, cache=True).stats["fields"] == "miss"
    assert prepare_wavelet_fields(ps, b, cache=True).stats["fields"] == "miss"
    for o in (a, b, a):
        assert prepare_wavelet_fields(ps, o, cache=True).stats["fields"] == "hit", o
