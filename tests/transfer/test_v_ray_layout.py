"""The bakers' cheaper ray paths (issue 30) give the bits of the plain formulas they stand for.

References, written out here: the ray directions as one float32 frame row against one pattern row at a time
(planar ray buffers for a scene that reads strided rays); Embree's own answers for those rays; n.d < 0 summed
per ray in float64 for the front test; math.fsum of the rounded basis for ``ray_sums(on_grid=True)``; Hanika's
offset and the centroid step of ``texel_origins`` as the einsum and mean formulas they were first written in.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from meshes import grid_plane, icosphere
from prtkit.geometry import Mesh, combine
from prtkit.geometry.raycast import RayScene
from prtkit.geometry.texels import rasterize_texels
from prtkit.transfer.exact_sums import exact_terms, ray_sums
from prtkit.transfer.texels import texel_origins
from prtkit.transfer.tracing import Tracer


class _StridedScene:
    """A RayScene that says it takes strided rays (what RayScene itself says where embreex reads them)."""

    strided_rays = True

    def __init__(self, scene: RayScene):
        self.inner, self.seen = scene, []
        self.face_normal = scene.face_normal

    def occluded(self, o, d, tfar=None):
        self.seen.append((o.strides, d.strides))
        return self.inner.occluded(o, d, tfar)

    def intersect(self, o, d, tfar=None):
        self.seen.append((o.strides, d.strides))
        return self.inner.intersect(o, d, tfar)


def _scene():
    parts = [icosphere(1, 0.5, (0.0, 0.6, 0.0)), grid_plane(5, 3.0)]
    p, f, _ = combine(parts)
    return p, f, np.vstack([m.normals for m in parts])


def _formula(frames, pattern, origins, lo, hi):
    f, p = frames.astype(np.float32), pattern.astype(np.float32)
    d = np.empty((hi - lo, len(p), 3), np.float32)
    for i in range(3):
        for k in range(len(p)):  # one frame row against one pattern row, the adds left to right
            d[:, k, i] = (f[lo:hi, i, 0] * p[k, 0] + f[lo:hi, i, 1] * p[k, 1]) + f[lo:hi, i, 2] * p[k, 2]
    return np.repeat(origins.astype(np.float32)[lo:hi], len(p), axis=0), d.reshape(-1, 3)


def test_planar_block_rays_are_the_formula_and_embrees_answers():
    pos, faces, nrm = _scene()
    rng = np.random.default_rng(4)
    frames, pattern = rng.normal(size=(len(pos), 3, 3)), rng.normal(size=(23, 3))
    pattern /= np.linalg.norm(pattern, axis=1, keepdims=True)
    plain_scene = RayScene(pos, faces)
    strided = _StridedScene(plain_scene)
    planar = Tracer(strided, pos, nrm, frames, pattern, 1e-3, None)
    plain = Tracer(plain_scene, pos, nrm, frames, pattern, 1e-3, None)
    origins = pos + 1e-3 * nrm
    for lo, hi in ((0, len(pos)), (3, 11), (7, 8), (0, 5)):  # the buffers shrink and grow again
        want_o, want_d = _formula(frames, pattern, origins, lo, hi)
        o, d = planar._block_rays(lo, hi)
        assert not d.flags.c_contiguous and d.shape == want_d.shape  # views of planar buffers
        assert np.array_equal(o, want_o) and d.tobytes() == np.ascontiguousarray(want_d).tobytes()
        occ = plain_scene.occluded(want_o, want_d)
        assert np.array_equal(planar.visibility(lo, hi), ~occ.reshape(hi - lo, -1))
        prim = plain_scene.intersect(want_o, want_d)[0]
        vis, idx, p, u, v, dirs = planar.front_hit_rays(lo, hi)
        hit = np.flatnonzero(prim >= 0)
        fn = plain_scene.face_normal[prim[hit]]
        dot = [math.fsum(fn[j] * want_d[i].astype(float)) for j, i in enumerate(hit)]  # n.d per ray
        front = hit[np.array(dot) < 0]
        assert np.array_equal(idx, front) and np.array_equal(p, prim[front])
        assert dirs.tobytes() == want_d[front].tobytes()
        for a, b in zip(plain.front_hit_rays(lo, hi), (vis, idx, p, u, v, dirs)):
            assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    assert all(s[0][0] == 4 for s in strided.seen)  # the scene got the planar views, not copies


def test_front_facing_rows_is_the_per_ray_dot():
    pos, faces, nrm = _scene()
    scene = RayScene(pos, faces)
    t = Tracer(scene, pos, nrm, np.tile(np.eye(3), (len(pos), 1, 1)), np.eye(3), 1e-3, None)
    rng = np.random.default_rng(1)
    d = rng.normal(size=(500, 3)).astype(np.float32)
    rows = rng.choice(500, 200, replace=False)
    prim = rng.integers(0, len(faces), 200)
    fn = scene.face_normal
    want = [
        (fn[f, 0] * float(d[r, 0]) + fn[f, 1] * float(d[r, 1])) + fn[f, 2] * float(d[r, 2]) < 0
        for f, r in zip(prim, rows)
    ]
    assert t.front_facing(prim, d, rows=rows).tolist() == want
    assert t.front_facing(prim, d[rows]).tolist() == want


@pytest.mark.parametrize("rays, width", [(16, 16), (37, 3), (1000, 9)])
def test_ray_sums_on_grid_is_the_fsum_of_the_rounded_basis(rays, width):
    rng = np.random.default_rng(rays + width)
    vis = rng.random((40, rays)) < 0.6
    basis = rng.standard_normal((rays, width)) * 10.0 ** rng.integers(-3, 3, width)
    q = exact_terms(basis, rays)
    got = ray_sums(vis, q, on_grid=True)
    want = np.array([[math.fsum(q[vis[v], k]) for k in range(width)] for v in range(len(vis))])
    assert got.tobytes() == want.tobytes() == ray_sums(vis, basis).tobytes()


def _einsum_origins(mesh, texels, eps):
    """texel_origins as first written: einsum for the sums, mean for the centroid, masks for the step."""
    f = mesh.faces[texels.face]
    v, n, p = mesh.positions[f], mesh.normals[f], texels.positions
    dots = np.minimum(0.0, np.einsum("nkj,nkj->nk", p[:, None, :] - v, n))
    p = p - np.einsum("nk,nk,nkj->nj", texels.bary, dots, n)
    to_centre = v.mean(1) - texels.positions
    length = np.linalg.norm(to_centre, axis=1)
    ok = length > 0
    p[ok] += eps * to_centre[ok] / length[ok, None]
    return p


def test_texel_origins_is_the_einsum_formula():
    ball = icosphere(2, 1.0)
    rng = np.random.default_rng(3)
    nrm = ball.normals + 0.3 * rng.normal(size=ball.normals.shape)  # shading normals off the faces': lifts
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    uv = rng.uniform(0, 1, (ball.n_vertices, 2))
    mesh = Mesh(ball.positions, ball.faces, nrm, uvs=uv)
    tx = rasterize_texels(mesh.positions, mesh.normals, mesh.faces, uv, (64, 64))
    assert texel_origins(mesh, tx, 1e-3).tobytes() == _einsum_origins(mesh, tx, 1e-3).tobytes()
    # A texel at its triangle's centroid (no step towards it), zeros and signed zeros in the positions.
    centroid = mesh.positions[mesh.faces[tx.face[:4]]].mean(1)
    pts = tx.positions.copy()
    pts[:4] = centroid
    pts[4:8] = -0.0
    odd = dataclasses.replace(tx, positions=pts)
    assert texel_origins(mesh, odd, 1e-3).tobytes() == _einsum_origins(mesh, odd, 1e-3).tobytes()
