"""A lamp's own light in a dynamic scene (prtkit.kinds.dynamic.self_light): the shaded lamp of test_srf_scene
(its bulb first, LE = 6, 5, 3) over a floor: the bulb's vertices glow with exactly its emission, the floor gets
nothing from it here (the source fields light it), and the outer walls of the shade, facing away from the bulb,
get nothing either (their normals point out, the bulb is behind them)."""

from __future__ import annotations

import numpy as np
from test_srf_scene import LE, lamp, lamp_scene

from prtkit.kinds.dynamic.scene import prepare_scene
from prtkit.kinds.dynamic.self_light import scene_self_light
from prtkit.transfer import BakeOptions


def test_the_bulb_glows_with_its_emission_and_nothing_else_is_lit_by_itself(tmp_path):
    ps = prepare_scene(lamp_scene(tmp_path / "lamp.glb"), BakeOptions(mode="unshadowed", order=1), cache=False)
    light = scene_self_light(ps, rays=64)
    floor = ps.objects[0].mesh.n_vertices
    lamp_mesh = ps.objects[1].mesh
    assert light.shape == (ps.n_vertices, 3) and not light[:floor].any()
    v, f, bulb = lamp()
    bulb_vertices = np.unique(f[:bulb])
    # the scene's mesh keeps the lamp's vertices (its bulb's 8 corners first)
    assert np.allclose(lamp_mesh.positions[bulb_vertices], v[bulb_vertices])
    glow = light[floor:][bulb_vertices]
    assert np.allclose(glow, LE, rtol=1e-9), glow[:2]
    shade = np.setdiff1d(np.arange(len(v)), bulb_vertices)
    assert not light[floor:][shade].any()  # the shade's outward normals face away from the bulb
