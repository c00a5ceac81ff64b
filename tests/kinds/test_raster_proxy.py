"""The far proxy of rasterised self-shadow (Kautz, Lehtinen & Aila 2004's near/far split): a coarse copy of
the mesh by vertex clustering, posed with it, shadows beyond the radius.

References, independent of the code under test: an Embree shadowed bake (prtkit's static ray tracer, 4096
rays) of the posed mesh itself, every triangle; the point-triangle distance against the closed forms of the
three edges and the face projection; the clustering's contract checked on its output (budget, vertices of
the mesh, each triangle's corners in three different bins of the grid it claims).
"""

from __future__ import annotations

import numpy as np
import pytest

from hostile import assert_refused, run_prtkit
from prtkit.cli import main
from prtkit.errors import ParameterError
from prtkit.geometry import Mesh, finish_mesh, load_mesh
from prtkit.geometry.cluster import cluster_faces, cluster_vertices, collapse_faces
from prtkit.kinds.ldprt.animate_raster import animate_ldprt, skin_frames
from prtkit.kinds.ldprt.glb import save_ldprt_glb
from prtkit.kinds.ldprt.model import fit_ldprt
from prtkit.kinds.ldprt.raster_shadow import proxy_faces_of, proxy_radius, raster_radiance
from prtkit.kinds.ldprt.skin import load_animated_ldprt
from prtkit.kinds.ldprt.skin_files import bending_tube
from prtkit.kinds.sh.build import bake_mesh
from prtkit.lights.analytic import directional
from prtkit.lights.io import save_light
from prtkit.transfer import BakeOptions
from prtkit.transfer.hemi_distance import point_triangle_d2
from prtkit.transfer.hemi_raster import raster_transfer

LIGHT = [0.8, -0.3, 0.5]


def _rms(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


@pytest.fixture(scope="module")
def tube(tmp_path_factory):
    """The demo tube (61 x 32 = 1952 vertices) skinned to its full 100 degree bend, and an Embree bake of it."""
    t = tmp_path_factory.mktemp("proxy")
    pos, faces, skin = bending_tube(rings=60, around=32)
    ld = fit_ldprt(bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=3, rays=64)), 1,
                   iterations=1)  # fmt: skip
    save_ldprt_glb(t / "tube.glb", ld, skin)
    anim = load_animated_ldprt(t / "tube.glb")
    p, n, _ = skin_frames(anim, [1.0])
    f = anim.bake.faces.astype(np.int64)
    ref = bake_mesh(Mesh(p[0], f, n[0]), BakeOptions(mode="shadowed", order=3, rays=4096)).transfer
    import trimesh

    trimesh.Trimesh(p[0], f, vertex_normals=n[0], process=False).export(t / "pose.ply")
    save_light(t / "l.json", directional(LIGHT, 1.0, order=3))
    return t, anim, p[0], n[0], f, ref.astype(np.float64)


def test_point_triangle_distance_against_edges_and_face():
    rng = np.random.default_rng(3)
    for _ in range(500):
        p, tri = rng.normal(size=3) * 2, rng.normal(size=(3, 3))
        cands = []
        for a, b in ((0, 1), (1, 2), (2, 0)):
            ab = tri[b] - tri[a]
            s = np.clip(np.dot(p - tri[a], ab) / np.dot(ab, ab), 0, 1)
            cands.append(np.sum((tri[a] + s * ab - p) ** 2))
        m = np.column_stack([tri[1] - tri[0], tri[2] - tri[0]])
        uv = np.linalg.lstsq(m, p - tri[0], rcond=None)[0]
        if uv.min() >= 0 and uv.sum() <= 1:
            cands.append(np.sum((tri[0] + m @ uv - p) ** 2))
        assert abs(point_triangle_d2(*p, *tri[0], *tri[1], *tri[2]) - min(cands)) < 1e-12


def test_point_triangle_distance_of_slivers_kept_by_finish_mesh():
    # two corners at one point, or three in a line: the distance to the segment, no division by zero
    rng = np.random.default_rng(4)
    for _ in range(200):
        p, a, b = rng.normal(size=(3, 3))
        for tri in ((a, a, b), (a, b, a), (b, a, a), (a, 0.5 * (a + b), b), (a, a, a)):
            ab = b - a
            s_ = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-300), 0, 1) if tri[0] is not tri[2] else 0.0
            ref = min(np.sum((a + t * ab - p) ** 2) for t in np.linspace(0, 1, 2001))
            if all(c is a for c in tri):
                ref = float(np.sum((a - p) ** 2))
            got = point_triangle_d2(*p, *tri[0], *tri[1], *tri[2])
            assert np.isfinite(got) and abs(got - ref) < 1e-5 * (1 + ref), (tri, got, ref, s_)
    # and the compiled kernel rasterises a proxy with a sliver without an error
    from prtkit.transfer.hemi_raster import raster_masks

    pos = np.array([[0.0, 0, 0], [1, 0, 0], [0, 0, 1]])
    ppos = np.vstack([pos, [[0.0, 2, 0], [0.0, 2, 0], [1.0, 2, 1]]])
    masks, _ = raster_masks(pos, np.tile([0.0, 1, 0], (3, 1)), [[0, 2, 1]], radius=0.5, proxy_mesh=(ppos, [[3, 4, 5]]))
    assert not np.any(masks)  # a zero-area proxy triangle blocks nothing


def test_clustering_contract(tube):
    _, anim, *_ = tube
    b = anim.bake
    for budget in (16, 100, 1000):
        coarse = cluster_faces(b.positions, b.faces, budget, b.normals)
        assert 0 < len(coarse) <= budget and coarse.dtype == np.int64
        assert len(np.unique(np.sort(coarse, axis=1), axis=0)) == len(coarse)  # no triangle twice
        assert np.all((coarse[:, 0] != coarse[:, 1]) & (coarse[:, 1] != coarse[:, 2]) & (coarse[:, 0] != coarse[:, 2]))
        np.testing.assert_array_equal(cluster_faces(b.positions, b.faces, budget, b.normals), coarse)  # the same
    kept = cluster_vertices(b.positions, 8, b.normals)
    assert np.all(kept[kept] == kept)  # each bin keeps one of its own vertices, which keeps itself
    cells = np.minimum(((b.positions - b.positions.min(0)) / (np.ptp(b.positions, 0).max() / 8)).astype(int), 7)
    np.testing.assert_array_equal(cells[kept], cells)  # ... in the vertex's own grid cell
    np.testing.assert_array_equal(cluster_faces(b.positions, b.faces, len(b.faces)), b.faces)  # within budget
    assert len(collapse_faces([[0, 1, 2], [2, 0, 1], [0, 0, 1]], np.arange(3))) == 1
    with pytest.raises(ParameterError, match="max_faces"):
        cluster_faces(b.positions, b.faces, 0)


def test_a_proxy_triangle_over_the_vertex_does_not_count():
    # A coarse roof 0.3 above a vertex, its corners beyond the radius 1: it stands over the fine surface, not
    # beyond it, so it must not block (it is within FAR_FRACTION x R); 3 above, it must (the far geometry).
    p, n = np.zeros((1, 3)), np.array([[0.0, 1, 0]])
    open_sky = raster_transfer(p, n, np.zeros((0, 3), int), 2)[0]
    for height, blocks in ((0.3, False), (3.0, True)):
        roof = np.array([[-9.0, height, -9], [9, height, -9], [0, height, 18]])
        got = raster_transfer(p, n, np.zeros((0, 3), int), 2, radius=1.0, proxy_mesh=(roof, np.array([[0, 1, 2]])))
        assert np.array_equal(got[0], open_sky) != blocks


def test_bent_tube_proxy_against_embree(tube):
    """With a small radius the far geometry casts no shadow; the proxy brings the error back to the full
    rasterisation's (every triangle for every vertex)."""
    _, anim, p, n, f, ref = tube
    scale = np.sqrt(np.mean(ref**2))
    radius = 0.1
    none = raster_transfer(p, n, f, 3, radius=radius)
    coarse = proxy_faces_of(anim.bake, "mesh", 1000)
    proxied = raster_transfer(p, n, f, 3, radius=radius, proxy_mesh=(p, coarse))
    full = raster_transfer(p, n, f, 3)
    e_none, e_proxy, e_full = (_rms(t, ref) / scale for t in (none, proxied, full))
    print(f"relative rms vs Embree, R = {radius}: no proxy {e_none:.4f}, proxy ({len(coarse)} triangles) "
          f"{e_proxy:.4f}, full {e_full:.4f}")  # fmt: skip
    # measured: no proxy 0.0552, proxy (992 triangles) 0.0053, full 0.0056
    assert e_proxy < 1.5 * e_full + 0.002
    assert e_none > 5 * e_proxy
    few = raster_transfer(p, n, f, 3, radius=radius, proxy_mesh=(p, proxy_faces_of(anim.bake, "mesh", 128)))
    e_few = _rms(few, ref) / scale
    print(f"proxy of at most 128 triangles: {e_few:.4f}")  # measured: 0.0156
    assert e_proxy < e_few < e_none  # a coarser proxy: between the two


def test_animation_and_relight_with_a_proxy(tube):
    """animate_ldprt poses the proxy with each frame (its vertices are the mesh's): the full-bend frame is near
    the Embree bake of that pose, and equals raster_radiance of the same pose."""
    _, anim, p, n, f, ref = tube
    L = directional(LIGHT, 1.0, order=3)
    want = np.einsum("vk,kc->vc", ref[:, 0], L)
    kw = dict(radius=0.1, raster_proxy="mesh", proxy_faces=1000)
    frames = animate_ldprt(anim, L, [0.0, 1.0], self_shadow="rasterize", **kw)
    bare = animate_ldprt(anim, L, [1.0], self_shadow="rasterize", radius=0.1)
    scale = np.sqrt(np.mean(want**2))
    e_proxy, e_bare = _rms(frames.radiance[1], want) / scale, _rms(bare.radiance[0], want) / scale
    print(f"full-bend frame vs Embree: proxy {e_proxy:.4f}, none {e_bare:.4f}")
    assert e_proxy < 0.015 and e_bare > 3 * e_proxy
    np.testing.assert_array_equal(frames.radiance[1], raster_radiance(anim.bake, L, p, n, **kw))
    # no radius at all: the proxy's own scale sets it, about one proxy triangle
    r = proxy_radius(anim.bake, None, proxy_faces_of(anim.bake, "mesh", 1000))
    assert 0.05 < r < 0.3
    with pytest.raises(ParameterError, match="raster_proxy: a far proxy applies to self_shadow='rasterize'"):
        animate_ldprt(anim, L, [0.0], self_shadow="lobes", raster_proxy="mesh")
    with pytest.raises(ParameterError, match="proxy_faces: expected an integer in 4..1000000"):
        animate_ldprt(anim, L, [0.0], raster_proxy="mesh", proxy_faces=3)


def test_cli_relight_and_animate_with_a_proxy(tube, capsys):
    t, anim, _, _, _, _ = tube
    mesh = load_mesh(t / "pose.ply", crease_angle=180)
    ref_t = bake_mesh(mesh, BakeOptions(mode="shadowed", order=3, rays=4096)).transfer.astype(np.float64)
    want = np.einsum("vk,kc->vc", ref_t[:, 0], directional(LIGHT, 1.0, order=3))
    base = ["relight", t / "tube.glb", "--light", t / "l.json", "--deform", t / "pose.ply", "--self-shadow",
            "rasterize", "--raster-radius", "0.1", "-o"]  # fmt: skip
    assert main([str(a) for a in [*base, t / "none.npz"]]) == 0
    assert main([str(a) for a in [*base, t / "mesh.npz", "--raster-proxy", "mesh", "--proxy-faces", "1000"]]) == 0
    assert "far proxy mesh" in capsys.readouterr().err
    e_none = _rms(np.load(t / "none.npz")["radiance"], want)
    e_mesh = _rms(np.load(t / "mesh.npz")["radiance"], want)
    assert e_mesh < 0.3 * e_none, (e_mesh, e_none)
    args = ["animate", t / "tube.glb", "--light", t / "l.json", "--self-shadow", "rasterize", "--raster-proxy",
            "mesh", "--frames", "2", "--fps", "1", "-o", t / "a.npz", "--quiet"]  # fmt: skip
    assert main([str(a) for a in args]) == 0
    got = np.load(t / "a.npz")
    r = proxy_radius(anim.bake, None, proxy_faces_of(anim.bake, "mesh", 1000))
    np.testing.assert_array_equal(
        got["radiance"],
        animate_ldprt(anim, directional(LIGHT, 1.0, order=3), [0.0, 1.0], radius=r, raster_proxy="mesh").radiance,
    )


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--raster-proxy", "mesh"], "--raster-proxy applies to --self-shadow rasterize"),
        (["--self-shadow", "rasterize", "--proxy-faces", "100"], "--proxy-faces applies to --raster-proxy mesh"),
        (["--self-shadow", "rasterize", "--raster-proxy", "mesh", "--proxy-faces", "2"], "--proxy-faces: must be"),
        (["--self-shadow", "rasterize", "--raster-proxy", "spheres"], "--raster-proxy"),
    ],
)
def test_refusals(tube, extra, message):
    t = tube[0]
    for cmd in (
        ["relight", t / "tube.glb", "--light", t / "l.json", "--deform", t / "pose.ply", "-o", t / "o.npz"],
        ["animate", t / "tube.glb", "--light", t / "l.json", "-o", t / "o.npz"],
    ):
        assert_refused(run_prtkit([*cmd, *extra]), t, [t / "o.npz"], message)


def test_other_bakes_refuse_the_proxy_flags(tmp_path):
    from prtkit.kinds.registry import save_bake

    pos, faces, _ = bending_tube(rings=4, around=6)
    save_bake(tmp_path / "b.npz", bake_mesh(finish_mesh("t", pos, faces), BakeOptions(mode="unshadowed", order=2)))
    save_light(tmp_path / "l.json", directional([0, 1.0, 0], 1.0, order=2))
    r = run_prtkit(["relight", tmp_path / "b.npz", "--light", tmp_path / "l.json", "--raster-proxy", "mesh", "-o",
                    tmp_path / "o.npz"])  # fmt: skip
    assert_refused(r, tmp_path, [tmp_path / "o.npz"], "--raster-proxy applies to LDPRT bakes only")
