"""Hemispherical rasterisation (issue 28 part 2): per-frame cost against re-baking with Embree at equal error.

The bending tube of ``prtkit.kinds.ldprt.skin_files`` (301 x 100 = 30100 vertices; quick: 61 x 32) posed
at its full 100 degree bend.  Reference: an Embree shadowed bake of the pose with 4096 rays per vertex
(quick: 2048), no distance limit.  The rasteriser (32 x 32 grid, 128 x 128 LUT) takes the fine triangles
within R = 0.15 and, beyond it, those of a coarse copy of the tube (31 x 16 vertices; quick: 21 x 12) posed
by the same joints: the paper's near/far split.  Error: RMS of the transfer minus the reference, relative
to the reference's RMS.
Embree bakes of 16 .. 1024 rays give error(rays) and seconds(rays); the cheapest one with at most the
rasteriser's error is the per-frame cost it replaces, reported as a ratio of seconds measured in this run.

The animation part plays the skinned tube (121 x 48 = 5808 vertices; quick: 41 x 24) as an LDPRT .glb through
``prtkit.kinds.ldprt.animate_raster.animate_ldprt`` (what ``prtkit animate LDPRT.glb`` runs): seconds per
frame of CPU skinning plus rasterised self-shadow (R = 0.15, no far proxy), of the lobes on the CPU, and of
re-baking each posed frame with Embree at 256 rays, side by side over the same frames.
"""

from __future__ import annotations

import time

import numpy as np

ORDER = 3
RADIUS = 0.15


def _pose(rings: int, around: int):
    from prtkit.geometry import finish_mesh
    from prtkit.kinds.ldprt.skin_files import bending_tube, skinned_pose
    from prtkit.transfer.hemi_raster import local_frames

    pos, faces, skin = bending_tube(rings=rings, around=around)
    rest = finish_mesh("tube", pos, faces)
    from scipy.spatial.transform import Rotation

    peak = len(skin.times) // 2  # sin^2 of the bend is 1 half way
    world, rest_world = [], []
    for k in range(len(skin.parents)):
        local, local_rest = np.eye(4), np.eye(4)
        local[:3, :3] = Rotation.from_quat(skin.key_rotations[peak, k]).as_matrix()
        local[:3, 3] = local_rest[:3, 3] = skin.translations[k]
        up = skin.parents[k]
        world.append(local if up < 0 else world[up] @ local)
        rest_world.append(local_rest if up < 0 else rest_world[up] @ local_rest)
    mats = np.stack([w @ np.linalg.inv(r) for w, r in zip(world, rest_world)])
    tangents = local_frames(rest.normals)[:, :, 0]
    p, n, _ = skinned_pose(skin.joints, skin.weights, mats, rest.positions, rest.normals, tangents)
    return p, n, faces.astype(np.int64)


def _embree(p, n, faces, rays: int, seed: int = 0):
    from prtkit.geometry import Mesh
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.transfer import BakeOptions

    opt = BakeOptions(mode="shadowed", order=ORDER, rays=rays, seed=seed, quiet=True)
    t = time.perf_counter()
    out = bake_mesh(Mesh(p, faces, n), opt).transfer.astype(np.float64)
    return out, time.perf_counter() - t


def run(quick: bool = False) -> dict:
    from prtkit.transfer.hemi_raster import raster_transfer

    rings, around = (60, 32) if quick else (300, 100)
    p, n, faces = _pose(rings, around)
    cp, _, cf = _pose(*((20, 12) if quick else (30, 16)))
    ref, _ = _embree(p, n, faces, 2048 if quick else 4096, seed=7)
    scale = float(np.sqrt(np.mean(ref**2)))

    def err(t):
        return float(np.sqrt(np.mean((t - ref) ** 2))) / scale

    raster_transfer(p[:64], n[:64], faces[:1] * 0, ORDER, radius=RADIUS)  # compile outside the timing
    t0 = time.perf_counter()
    got = raster_transfer(p, n, faces, ORDER, radius=RADIUS, proxy_mesh=(cp, cf)).astype(np.float64)
    t_raster = time.perf_counter() - t0
    e_raster = err(got)
    rows = []
    for rays in (16, 32, 64, 128, 256, 512, 1024):
        t, sec = _embree(p, n, faces, rays)
        rows.append({"rays": rays, "error": err(t), "seconds": sec})
    match = next((r for r in rows if r["error"] <= e_raster), rows[-1])
    report = {
        "vertices": len(p),
        "proxy_triangles": len(cf),
        "triangles": len(faces),
        "raster_seconds_per_frame": t_raster,
        "raster_error": e_raster,
        "embree": rows,
        "embree_rays_at_equal_error": match["rays"],
        "embree_over_raster_seconds": match["seconds"] / t_raster,
    }
    print(
        f"{len(p)} vertices: raster {t_raster:.2f} s/frame, error {e_raster:.4f}; Embree at "
        f"{match['rays']} rays: error {match['error']:.4f}, {match['seconds']:.2f} s "
        f"({report['embree_over_raster_seconds']:.2f}x the raster's time)"
    )
    for r in rows:
        print(f"  Embree {r['rays']:5d} rays: error {r['error']:.4f}, {r['seconds']:.2f} s")
    report["animation"] = animation(quick)
    return report


def animation(quick: bool = False, frames: int = 4) -> dict:
    """Seconds per frame of a skinned LDPRT animation: rasterised self-shadow, the lobes, an Embree re-bake."""
    import tempfile
    from pathlib import Path

    from prtkit.geometry import finish_mesh
    from prtkit.kinds.ldprt.animate_raster import animate_ldprt, skin_frames
    from prtkit.kinds.ldprt.model import fit_ldprt
    from prtkit.kinds.ldprt.skin import load_animated_ldprt
    from prtkit.kinds.ldprt.skin_files import bending_tube
    from prtkit.kinds.registry import save_bake
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.lights.analytic import directional
    from prtkit.transfer import BakeOptions

    rings, around = (40, 24) if quick else (120, 48)
    pos, faces, skin = bending_tube(rings=rings, around=around)
    sh = bake_mesh(finish_mesh("tube", pos, faces), BakeOptions(mode="shadowed", order=ORDER, rays=128, quiet=True))
    with tempfile.TemporaryDirectory() as d:
        save_bake(Path(d) / "tube.glb", fit_ldprt(sh, 2, iterations=4), skin=skin)
        anim = load_animated_ldprt(Path(d) / "tube.glb")
    light = directional([0.8, -0.3, 0.5], 1.0, order=ORDER)
    times = np.linspace(0.0, anim.duration / 2, frames)  # rest to the full bend
    animate_ldprt(anim, light, times[:1], radius=RADIUS)  # compile outside the timing
    t0 = time.perf_counter()
    animate_ldprt(anim, light, times, radius=RADIUS)
    t_raster = (time.perf_counter() - t0) / frames
    t0 = time.perf_counter()
    animate_ldprt(anim, light, times, self_shadow="lobes")
    t_lobes = (time.perf_counter() - t0) / frames
    p, n, _ = skin_frames(anim, times)
    t_embree = sum(_embree(p[f], n[f], anim.bake.faces.astype(np.int64), 256)[1] for f in range(frames)) / frames
    out = {
        "vertices": anim.bake.n_vertices,
        "frames": frames,
        "raster_seconds_per_frame": t_raster,
        "lobes_seconds_per_frame": t_lobes,
        "embree256_seconds_per_frame": t_embree,
        "raster_over_lobes": t_raster / t_lobes,
        "embree256_over_raster": t_embree / t_raster,
    }
    print(
        f"skinned animation, {out['vertices']} vertices: raster {t_raster:.3f} s/frame, lobes {t_lobes:.4f} s/frame "
        f"({out['raster_over_lobes']:.0f}x), Embree re-bake at 256 rays {t_embree:.3f} s/frame "
        f"({out['embree256_over_raster']:.2f}x the raster's)"
    )
    return out


if __name__ == "__main__":
    import sys

    run(quick="--quick" in sys.argv)
