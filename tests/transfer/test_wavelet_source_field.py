"""Wavelet source radiance fields (prtkit.transfer.wavelet_source_field, prtkit.relight.wavelet_source_field): a
ball lamp against its closed-form irradiance, an emissiveTexture lamp (the half-lit panel of test_emissive_texture,
per-corner emission) against a numeric integration over its lit half written here, the same bytes at any thread
count, and bad emission."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from test_emissive_texture import LIT_SRGB, STRENGTH, _srgb, write_lamp

from prtkit import wavelet
from prtkit.errors import ParameterError
from prtkit.io.gltf_emissive import mesh_emission
from prtkit.io.gltf_scene import read_mesh_local, read_scene
from prtkit.relight.wavelet_source_field import shade_wavelet_source
from prtkit.transfer.wavelet_field import WaveletFieldOptions
from prtkit.transfer.wavelet_source_field import bake_wavelet_source_field

N = 16


def upward_transfer(count: int) -> np.ndarray:
    """Haar rows (count, 6 N^2) of an unshadowed upward receiver of albedo 1: max(cos, 0) dw / pi per texel."""
    d = wavelet.cube_directions(N).reshape(-1, 3)
    cosine = np.maximum(d[:, 1], 0.0) * wavelet.texel_solid_angles(N).ravel() / np.pi
    return np.tile(wavelet.cube_to_wavelet(cosine.reshape(1, 6, N, N)), (count, 1))


def test_a_ball_lamp_overhead_gives_its_closed_form_irradiance():
    ball = trimesh.creation.icosphere(3, radius=0.5)
    le = np.array([2.0, 1.0, 0.5])
    opt = WaveletFieldOptions(N, 6 * N * N, sub=4, shells=8, inner=1.2, outer=8.0, n_theta=9, n_phi=16)
    src = bake_wavelet_source_field(ball.vertices, ball.faces, np.tile(le, (len(ball.faces), 1)), opt)
    heights = np.array([0.8, 1.0, 1.5, 2.5])
    got = [
        shade_wavelet_source(upward_transfer(1), [[0.0, 0, 0]], [[0.0, 1, 0]], src, (np.eye(3), [0.0, h, 0], 1.0))[0]
        for h in heights
    ]
    ref = le[None, :] * ((0.5 / heights) ** 2)[:, None]  # E / pi = Le sin^2(alpha) straight below a sphere
    print("ball lamp / closed form:", (np.array(got)[:, 0] / ref[:, 0]).round(4).tolist())
    assert np.allclose(got, ref, rtol=0.065)  # measured 1.2, 5.0, 2.9, 3.8 % (2 x 2 resampling reads, 5.6° texels)
    # seen from the side (the receiver's normal +Y, the ball at the horizon's level) it gets half the cap
    side = shade_wavelet_source(upward_transfer(1), [[0.0, 0, 0]], [[0.0, 1, 0]], src, (np.eye(3), [1.5, 0, 0], 1.0))
    assert 0.0 < side[0, 0] < 0.6 * (0.5 / 1.5) ** 2 * le[0]


@pytest.fixture(scope="module")
def textured(tmp_path_factory):
    path = tmp_path_factory.mktemp("wtex") / "lamp.glb"
    write_lamp(path)
    scene = read_scene(path)
    (_, mi), *_ = scene.mesh_nodes
    pos, faces, _, _ = read_mesh_local(scene, mi)
    emission, two = mesh_emission(scene, mi)
    assert emission.shape == (len(faces), 3, 3)  # per corner
    return pos, faces, emission, two


def half_panel_reference(points: np.ndarray, radiance: np.ndarray, cells: int = 240) -> np.ndarray:
    """E / pi (P, 3) at points below the y = 0 panel with upward normals from its lit half x in [-0.5, 0]."""
    h = 0.5 / cells
    xs = -0.5 + h * (np.arange(cells) + 0.5)
    zs = -0.5 + h * (np.arange(2 * cells) + 0.5)
    x, z = np.meshgrid(xs, zs, indexing="ij")
    area = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    out = np.zeros((len(points), 3))
    for i, p in enumerate(points):
        d = area - p
        r2 = (d * d).sum(1)
        cos = d[:, 1] / np.sqrt(r2)  # both cosines: the panel faces down, the receiver up
        out[i] = (cos * cos / r2 * h * h).sum() / np.pi * radiance
    return out


def test_a_textured_lamp_lights_the_floor_as_the_integral_over_its_lit_half_says(textured):
    pos, faces, emission, two = textured
    opt = WaveletFieldOptions(N, 512, sub=4, shells=10, inner=0.8, outer=6.0, n_theta=13, n_phi=24)
    src = bake_wavelet_source_field(pos, faces, emission, opt, two)
    points = np.array([[-0.3, -0.6, 0.0], [-0.1, -0.6, 0.2], [0.0, -0.6, 0.0], [0.3, -0.6, -0.1], [0.6, -0.9, 0.3]])
    up = np.tile([0.0, 1.0, 0.0], (len(points), 1))
    got = shade_wavelet_source(upward_transfer(len(points)), points, up, src, (np.eye(3), np.zeros(3), 1.0))
    lit = np.array([_srgb(c / 255) for c in LIT_SRGB]) * STRENGTH
    ref = half_panel_reference(points, lit)
    err = np.abs(got - ref)[:, 0] / ref[:, 0].max()
    print("textured lamp: prtkit", got[:, 0].round(4).tolist(), "integral", ref[:, 0].round(4).tolist())
    # measured within 4 % of the peak (the vertices blur the texture's edge over one quad; 5.6 degree texels)
    assert err.max() < 0.06
    assert got[0, 0] > 2 * got[3, 0] and ref[0, 0] > 2 * ref[3, 0]  # under the lit half, not the dark one
    assert np.allclose(got[:, 1] / got[:, 0], lit[1] / lit[0], rtol=1e-6) and not got[:, 2].any()


def test_the_same_bytes_at_any_thread_count(textured):
    pos, faces, emission, two = textured
    opt = WaveletFieldOptions(8, 64, shells=3, n_theta=5, n_phi=8)
    a = bake_wavelet_source_field(pos, faces, emission, opt, two, threads=1)
    b = bake_wavelet_source_field(pos, faces, emission, opt, two, threads=2)
    flat = np.ones((len(faces), 3))
    c = bake_wavelet_source_field(pos, faces, flat, opt, threads=1)
    d = bake_wavelet_source_field(pos, faces, flat, opt, threads=2)
    for x, y in ((a, b), (c, d)):
        for p, q in zip(x.channels, y.channels):
            assert p.indices.tobytes() == q.indices.tobytes() and p.values.tobytes() == q.values.tobytes()


@pytest.mark.parametrize(
    "emission, match",
    [(-np.ones((2, 3)), "emission: expected finite radiances >= 0"), (np.zeros((2, 3)), "no face emits"),
     (np.ones((3, 3)), "of shape \\(2, 3\\)")],
)  # fmt: skip
def test_bad_emission_names_the_parameter(emission, match):
    quad = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    with pytest.raises(ParameterError, match=match):
        bake_wavelet_source_field(quad, [[0, 1, 2], [0, 2, 3]], emission, WaveletFieldOptions(4, 8))
