"""Adaptive tessellation (issue 17) against uniform subdivision: vertices, error, time.

A 4 x 4 plane of 8 triangles under a sphere (radius 0.3, centre 0.6 above the
plane, an icosphere of 2562 vertices as a blocker), shadowed, order 3, 1024
(then 4096) rays per vertex, 2 threads.  Error: the RMS, over a 60 x 60 grid of points on
the plane, of the linearly interpolated transfer minus the analytic transfer
(hemisphere minus the sphere's cap, Gauss-Legendre quadrature), relative to
the RMS norm of the analytic transfer.  Uniform: 0..5 levels of edge
splitting; adaptive: thresholds 0.3 .. 0.02 with up to 8 levels.  For each
uniform level, the cheapest adaptive bake with at most its error is
reported as a ratio of vertices and of seconds (both measured in this run).
"""

from __future__ import annotations

import time

import numpy as np

from prtkit import sh
from prtkit.geometry import finish_mesh, subdivide_uniform
from prtkit.kinds.sh.adaptive import bake_adaptive
from prtkit.kinds.sh.build import bake_mesh
from prtkit.transfer import BakeOptions

ORDER = 3
CENTER = np.array([0.0, 0.6, 0.0])
RADIUS = 0.3


def _scene():
    import trimesh

    t = np.linspace(-2.0, 2.0, 3)
    x, z = np.meshgrid(t, t, indexing="ij")
    v = np.stack([x.ravel(), np.zeros(9), z.ravel()], 1)
    idx = np.arange(9).reshape(3, 3)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    plane = finish_mesh("plane", v, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]))
    s = trimesh.creation.icosphere(subdivisions=4, radius=RADIUS)
    ball = finish_mesh("ball", np.asarray(s.vertices) + CENTER, np.asarray(s.faces))
    return plane, ball


def _reference(points: np.ndarray) -> np.ndarray:
    """(P, ORDER**2): 1/pi [integral_hemisphere cos Y_k - integral_cap cos Y_k] (the cap stays above the horizon)."""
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


def run() -> dict:
    plane, ball = _scene()
    g = np.linspace(-1.98, 1.98, 60)
    x, z = np.meshgrid(g, g, indexing="ij")
    points = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    ref = _reference(points)
    norm = float(np.sqrt(np.mean(np.sum(ref**2, axis=1))))

    def error(bake) -> float:
        return float(np.sqrt(np.mean(np.sum((_interpolate(bake, points) - ref) ** 2, axis=1))) / norm)

    return {f"rays_{rays}": _compare(plane, ball, error, rays) for rays in (1024, 4096)}


def _compare(plane, ball, error, rays: int) -> dict:
    opt = BakeOptions(order=ORDER, rays=rays, threads=2)
    print(f"plane under a sphere, shadowed, order {ORDER}, {opt.rays} rays/vertex, 2 threads; error vs analytic:")
    uniform, adaptive = [], []
    for level in range(6):
        mesh = subdivide_uniform(plane, level)
        t0 = time.perf_counter()
        b = bake_mesh(mesh, opt, blockers=[ball])
        dt = time.perf_counter() - t0
        uniform.append({"levels": level, "vertices": b.n_vertices, "error": error(b), "seconds": dt})
        print(f"  uniform  {level} levels:   {b.n_vertices:6d} vertices  error {uniform[-1]['error']:.4f}  {dt:6.2f} s")
    for threshold in (0.3, 0.2, 0.15, 0.1, 0.07, 0.05, 0.03, 0.02):
        t0 = time.perf_counter()
        b = bake_adaptive(plane, opt, threshold=threshold, max_subdiv=8, blockers=[ball])
        dt = time.perf_counter() - t0
        levels = len(b.meta["adaptive"]["levels"]) - 1
        row = {"threshold": threshold, "levels": levels, "vertices": b.n_vertices, "error": error(b), "seconds": dt}
        adaptive.append(row)
        print(
            f"  adaptive T={threshold:<5g} ({levels} levels): {b.n_vertices:6d} vertices  error {row['error']:.4f}  "
            f"{dt:6.2f} s"
        )
    matches = []
    for u in uniform[1:]:
        ok = [a for a in adaptive if a["error"] <= u["error"]]
        if not ok:
            print(f"  uniform {u['levels']} levels (error {u['error']:.4f}): no adaptive bake as accurate")
            continue
        a = min(ok, key=lambda r: r["vertices"])
        m = {
            "uniform_levels": u["levels"],
            "threshold": a["threshold"],
            "vertex_ratio": a["vertices"] / u["vertices"],
            "time_ratio": a["seconds"] / u["seconds"],
        }
        matches.append(m)
        print(
            f"  error <= uniform {u['levels']} levels ({u['error']:.4f}): adaptive T={a['threshold']:g} with "
            f"{m['vertex_ratio']:.2f} x the vertices, {m['time_ratio']:.2f} x the time"
        )
    return {"uniform": uniform, "adaptive": adaptive, "matches": matches}


if __name__ == "__main__":
    run()
