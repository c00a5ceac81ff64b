"""Adaptive tessellation (issue 17): refine where the transfer varies, bake the new vertices.

References are independent of the baker: the shadowed transfer of a point on a
plane under a sphere in closed form (the unshadowed hemisphere minus the
sphere's cap, both integrated by Gauss-Legendre quadrature), T-junctions found
by brute force, midpoints and normals recomputed here.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from hostile import assert_refused, run_prtkit
from meshes import grid_plane, icosphere
from prtkit import sh
from prtkit.geometry import face_normals, mesh_edges, refine_edges, refined_mesh, subdivide_uniform
from prtkit.kinds.registry import load_bake
from prtkit.kinds.sh.adaptive import MAX_SUBDIV, bake_adaptive
from prtkit.kinds.sh.build import bake_mesh
from prtkit.transfer import BakeOptions

ORDER = 3
CENTER = np.array([0.0, 0.6, 0.0])
RADIUS = 0.3


def _sphere_over_plane_transfer(points: np.ndarray) -> np.ndarray:
    """(P, ORDER**2) shadowed transfer (albedo 1) of points on the y = 0 plane (normal +Y) under the sphere.

    T_k = 1/pi [integral over the hemisphere of cos Y_k - integral over the sphere's cap of cos Y_k]; the
    sphere stays above every point's horizon here, so the cap lies wholly in the hemisphere.
    """
    gx, gw = np.polynomial.legendre.leggauss(24)
    nphi = 48
    phi = (np.arange(nphi) + 0.5) * 2 * np.pi / nphi

    def cap(axis, cos_lo):
        mu, w_mu = cos_lo + (1 - cos_lo) * 0.5 * (gx + 1), (1 - cos_lo) * 0.5 * gw
        m, p = np.meshgrid(mu, phi, indexing="ij")
        w = np.outer(w_mu, np.full(nphi, 2 * np.pi / nphi)).ravel()
        t1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 0.0, 1.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(axis, t1)
        s = np.sqrt(1 - m * m)[..., None]
        d = (m[..., None] * axis + s * (np.cos(p)[..., None] * t1 + np.sin(p)[..., None] * t2)).reshape(-1, 3)
        return (w * d[:, 1]) @ sh.eval_basis(d, ORDER) / np.pi

    hemi = cap(np.array([0.0, 1.0, 0.0]), 0.0)
    out = []
    for x in points:
        v = CENTER - x
        dist = np.linalg.norm(v)
        out.append(hemi - cap(v / dist, np.sqrt(1 - (RADIUS / dist) ** 2)))
    return np.array(out)


def _interpolate(bake, points: np.ndarray) -> np.ndarray:
    """Barycentric interpolation of the bake's transfer (channel 0) at points of the y = 0 plane."""
    p, f = bake.positions[:, [0, 2]], bake.faces
    a, b, c = p[f[:, 0]], p[f[:, 1]], p[f[:, 2]]
    v0, v1 = b - a, c - a
    den = v0[:, 0] * v1[:, 1] - v1[:, 0] * v0[:, 1]
    t = bake.transfer[:, 0].astype(float)
    out = []
    for q in points[:, [0, 2]]:
        w = q - a
        l1 = (w[:, 0] * v1[:, 1] - v1[:, 0] * w[:, 1]) / den
        l2 = (v0[:, 0] * w[:, 1] - w[:, 0] * v0[:, 1]) / den
        k = np.flatnonzero((l1 >= -1e-9) & (l2 >= -1e-9) & (l1 + l2 <= 1 + 1e-9))[0]
        out.append((1 - l1[k] - l2[k]) * t[f[k, 0]] + l1[k] * t[f[k, 1]] + l2[k] * t[f[k, 2]])
    return np.array(out)


def _t_junctions(positions: np.ndarray, faces: np.ndarray) -> int:
    """Brute force: vertices lying strictly inside some edge (a T-junction), over all edge/vertex pairs."""
    e = np.unique(np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1), axis=0)
    a, b = positions[e[:, 0]], positions[e[:, 1]]
    ab = b - a
    ll = np.einsum("ij,ij->i", ab, ab)
    count = 0
    for i, x in enumerate(positions):
        t = np.einsum("ij,ij->i", x - a, ab) / ll
        d = np.linalg.norm(a + t[:, None] * ab - x, axis=1)
        inside = (t > 1e-6) & (t < 1 - 1e-6) & (d < 1e-9 * np.sqrt(ll)) & (e[:, 0] != i) & (e[:, 1] != i)
        count += int(inside.sum())
    return count


def _faces_per_edge(faces: np.ndarray) -> np.ndarray:
    e = np.sort(np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(e, axis=0, return_counts=True)[1]


@pytest.fixture(scope="module")
def scene():
    return grid_plane(2, 4.0), icosphere(4, RADIUS, CENTER)


def test_adaptive_reaches_uniform_error_with_half_the_vertices(scene):
    """A small sphere's shadow needs vertices only below it: the error of 3 uniform levels with <= half the vertices."""
    plane, ball = scene
    g = np.linspace(-1.97, 1.97, 40)
    x, z = np.meshgrid(g, g, indexing="ij")
    points = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    ref = _sphere_over_plane_transfer(points)
    norm = np.sqrt(np.mean(np.sum(ref**2, axis=1)))

    def error(bake):
        return float(np.sqrt(np.mean(np.sum((_interpolate(bake, points) - ref) ** 2, axis=1))) / norm)

    opt = BakeOptions(order=ORDER, rays=512, seed=0)
    uniform = bake_mesh(subdivide_uniform(plane, 3), opt, blockers=[ball])
    adaptive = bake_adaptive(plane, opt, threshold=0.13, max_subdiv=6, blockers=[ball])
    e_u, e_a = error(uniform), error(adaptive)
    assert uniform.n_vertices == 17 * 17
    assert adaptive.n_vertices <= uniform.n_vertices / 2, (adaptive.n_vertices, uniform.n_vertices)
    assert e_a <= e_u, (e_a, e_u)
    assert e_u < 0.02  # the uniform bake itself is close: the comparison is of two good bakes
    # The refinement went where the shadow is: far corners keep the input's coarse triangles.
    far = np.all(np.abs(adaptive.positions[:, [0, 2]]) > 1.2, axis=1)
    assert far.sum() <= 8
    levels = adaptive.meta["adaptive"]["levels"]
    assert [lv["level"] for lv in levels] == list(range(len(levels)))
    assert levels[-1]["max_variation"] <= 0.13 or len(levels) == 7


def test_refinement_is_conforming_and_keeps_the_surface():
    """Random edge marks on a plane and a sphere, 4 levels: no T-junction, <= 2 faces per edge, same area, winding."""
    rng = np.random.default_rng(7)
    for mesh in (grid_plane(3, 2.0), icosphere(1, 1.0)):
        area0 = face_normals(mesh.positions, mesh.faces)[1].sum()
        m = mesh
        for level in range(4):
            edges, _ = mesh_edges(m.faces)
            r = refine_edges(m, rng.random(len(edges)) < 0.15)
            # Every new vertex is its parent edge's midpoint, with the renormalised mean normal.
            np.testing.assert_array_equal(r.positions[: m.n_vertices], m.positions)
            mid = 0.5 * (m.positions[r.parents[:, 0]] + m.positions[r.parents[:, 1]])
            np.testing.assert_allclose(r.positions[m.n_vertices :], mid, rtol=0, atol=1e-15)
            n = m.normals[r.parents[:, 0]] + m.normals[r.parents[:, 1]]
            np.testing.assert_allclose(r.normals[m.n_vertices :], n / np.linalg.norm(n, axis=1)[:, None], atol=1e-12)
            m = refined_mesh(m, r, level + 1)
            assert _t_junctions(m.positions, m.faces) == 0
            assert _faces_per_edge(m.faces).max() <= 2
            fn, area = face_normals(m.positions, m.faces)
            np.testing.assert_allclose(area.sum(), area0, rtol=1e-12)  # flat pieces: same surface
            assert area.min() > 0
            if mesh.name == "plane":
                assert np.all(fn[:, 1] > 0.999)  # winding kept (facing +Y)
        assert m.n_vertices > mesh.n_vertices
    # A sanity check that the T-junction finder finds one: split one triangle of two alone.
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1], [0.5, 0, 0.5]], float)
    assert _t_junctions(pos, np.array([[0, 4, 1], [4, 2, 1], [1, 2, 3]])) == 1


def test_vertex_order_and_original_transfer(scene):
    """Originals first and unchanged (positions, normals, transfer of the plain bake); new ones are midpoints."""
    plane, ball = scene
    opt = BakeOptions(order=ORDER, rays=128, seed=5, channels=3)
    b = bake_adaptive(plane, opt, threshold=0.1, max_subdiv=3, blockers=[ball], albedo=(0.8, 0.5, 0.2))
    v0 = plane.n_vertices
    assert b.n_vertices > v0
    np.testing.assert_array_equal(b.positions[:v0], plane.positions)
    np.testing.assert_array_equal(b.normals[:v0], plane.normals)
    plain = bake_mesh(plane, opt, blockers=[ball], albedo=(0.8, 0.5, 0.2))
    np.testing.assert_array_equal(b.transfer[:v0], plain.transfer)
    assert b.transfer.shape == (b.n_vertices, 3, ORDER**2)
    # Each new vertex is the midpoint of an edge between two earlier vertices of the output mesh.
    e, _ = mesh_edges(b.faces)
    for k in range(v0, b.n_vertices):
        cand = np.flatnonzero(
            np.all(np.abs(0.5 * (b.positions[:k, None] + b.positions[None, :k]) - b.positions[k]) < 1e-12, axis=2)
        )
        assert len(cand), k
    assert _t_junctions(b.positions, b.faces) == 0
    # Occlusion only removes light: every DC term is at most the unoccluded albedo * Y_00, per channel.
    assert np.all(
        b.transfer[:, :, 0] <= np.array([0.8, 0.5, 0.2]) * sh.eval_basis(np.array([[0, 1, 0.0]]), 1)[0, 0] + 1e-6
    )


def test_interreflected_bounces_the_whole_refined_mesh(scene):
    """Interreflected: same refinement as shadowed (driven by the direct transfer), every vertex gets bounces."""
    plane, ball = scene
    sh_opt = BakeOptions(order=2, rays=64, seed=1)
    ir_opt = BakeOptions(mode="interreflected", order=2, rays=64, seed=1, bounces=1)
    shadowed = bake_adaptive(plane, sh_opt, threshold=0.1, max_subdiv=3, blockers=[ball])
    inter = bake_adaptive(plane, ir_opt, threshold=0.1, max_subdiv=3, blockers=[ball], store_all=True)
    np.testing.assert_array_equal(inter.positions, shadowed.positions)
    np.testing.assert_array_equal(inter.faces, shadowed.faces)
    assert inter.mode == "interreflected" and inter.meta["bounces"] == 1
    # Light reflected off the sphere adds to the DC term below it, at old and new vertices alike.
    gain = inter.transfer[:, 0, 0] - inter.sets["shadowed"][:, 0, 0]
    below = np.linalg.norm(inter.positions[:, [0, 2]], axis=1) < 0.8
    assert below[plane.n_vertices :].any() and np.all(gain[below] > 0)


def test_min_edge_and_zero_levels(scene):
    """Edges shorter than E are never split (so no output edge is under E / 2); S = 0 is the plain bake."""
    plane, ball = scene
    opt = BakeOptions(order=2, rays=64, seed=2)
    free = bake_adaptive(plane, opt, threshold=0.05, max_subdiv=4, blockers=[ball])
    capped = bake_adaptive(plane, opt, threshold=0.05, max_subdiv=4, min_edge=1.2, blockers=[ball])
    for b in (free, capped):
        e, _ = mesh_edges(b.faces)
        lengths = np.linalg.norm(b.positions[e[:, 0]] - b.positions[e[:, 1]], axis=1)
        if b is capped:
            assert lengths.min() >= 0.6 - 1e-12
        else:
            assert lengths.min() < 0.6
    assert plane.n_vertices < capped.n_vertices < free.n_vertices
    none = bake_adaptive(plane, opt, threshold=0.05, max_subdiv=0, blockers=[ball])
    plain = bake_mesh(plane, opt, blockers=[ball])
    np.testing.assert_array_equal(none.faces, plane.faces)
    np.testing.assert_array_equal(none.transfer, plain.transfer)
    assert [lv["added"] for lv in none.meta["adaptive"]["levels"]] == [0]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(threshold=0.0), "threshold"),
        (dict(threshold=-1.0), "threshold"),
        (dict(threshold=float("nan")), "threshold"),
        (dict(max_subdiv=-1), "max_subdiv"),
        (dict(max_subdiv=MAX_SUBDIV + 1), "max_subdiv"),
        (dict(max_subdiv=1.5), "max_subdiv"),
        (dict(min_edge=0.0), "min_edge"),
        (dict(min_edge=float("inf")), "min_edge"),
    ],
)
def test_library_refuses_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        bake_adaptive(grid_plane(1, 1.0), BakeOptions(mode="unshadowed", order=2), **kwargs)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("adaptive")
    plane, ball = grid_plane(2, 4.0), icosphere(2, RADIUS, CENTER)
    for m, name in ((plane, "plane.obj"), (ball, "ball.obj")):
        trimesh.Trimesh(m.positions, m.faces, process=False).export(d / name)
    return d


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--adaptive", "--threshold", "0"], "--threshold"),
        (["--adaptive", "--max-subdiv", "-1"], "--max-subdiv"),
        (["--adaptive", "--max-subdiv", str(MAX_SUBDIV + 1)], "--max-subdiv"),
        (["--adaptive", "--min-edge", "0"], "--min-edge"),
        (["--threshold", "0.1"], "--adaptive"),
        (["--adaptive", "--material", "glossy"], "--adaptive"),
    ],
)
def test_cli_refuses_bad_input(files, flags, message):
    out = files / "bad.npz"
    r = run_prtkit(["bake", files / "plane.obj", *flags, "-o", out])
    assert_refused(r, files, [out], message)


def test_cli_adaptive_bake_is_deterministic(files):
    """Same --seed, same bytes; the levels are reported; the output holds the refined mesh."""
    args = ["bake", files / "plane.obj", "--blocker", files / "ball.obj", "--adaptive", "--threshold", "0.15"]
    args += ["--max-subdiv", "3", "--order", "2", "--rays", "64", "--seed", "9"]
    r1 = run_prtkit([*args, "-o", files / "a.npz"])
    assert r1.returncode == 0, r1.stderr
    r2 = run_prtkit([*args, "-o", files / "b.npz", "--quiet"])
    assert r2.returncode == 0 and not r2.stderr.strip(), r2.stderr
    assert (files / "a.npz").read_bytes() == (files / "b.npz").read_bytes()
    assert "level 0: 9 vertices, max edge variation" in r1.stderr
    b = load_bake(files / "a.npz")
    assert b.n_vertices > 9 and b.meta["adaptive"]["input_vertices"] == 9
    assert b.n_vertices == 9 + sum(lv["added"] for lv in b.meta["adaptive"]["levels"])
    r3 = run_prtkit([*args[:-1], "10", "-o", files / "c.glb", "--quiet"])
    assert r3.returncode == 0, r3.stderr
    assert load_bake(files / "c.glb").n_vertices > 9
