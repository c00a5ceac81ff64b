"""Shadow fields benchmark (issue 28): per-frame cost and error of moving blockers over a floor.

Side by side in one run, for k = 4, 16, 64 instances of one box (1 x 0.5 x 1, its occlusion field baked once
and shared by every instance, as Zhou et al. 2005 stress) turned at random above a floor of about 30k
receivers (quick: 4k):

* **fields**: the shadow-field visibility (:func:`prtkit.relight.shadow_field.field_visibility`: look-up,
  rotation of each instance's SH, product of the blockers), then the floor's shadowed shading;
* **spheres**: each instance's 4-sphere set (:func:`prtkit.geometry.spheres.fit_spheres`) by SH
  exponentiation (OL, Ren et al. 2006), then the same shading;
* **re-bake**: the floor baked again with Embree with every instance as a blocker (what a frame costs without
  either method), at the rays of the reference.

The error of each method is the rms of the floor's radiance under constant light against that Embree bake
(its own Monte Carlo noise, about 0.5 / sqrt(rays) at the penumbrae, sits under both).  The field's own
bake time (once per mesh) and its bytes are reported beside.  ``run(quick=True)`` is a smoke check.

Then the **wavelet fields** (``--basis wavelet``, cube size 16, 200 light terms) under a sun (a 6 degree disc of
radiance 60 in a sky of 0.2), k = 1 and 4 plates (1.2 x 0.06 x 1.2) over a floor of 4k receivers (quick: 1k):
the per-frame look-up, resampling, product and triple product (:func:`prtkit.relight.wavelet_field.wavelet_visibility`
and ``shade_visible``) against re-baking the floor with the wavelet baker (Embree) and every plate as a blocker,
and against the unfused look-up it replaced (interpolate the Haar coefficients, inverse-transform all 6 N^2
texels, resample the support cone: ``field_cubes`` + ``resample_cubes``), and the rms of each against that
re-bake at 4 x its rays.  Measured (4096 receivers, loaded 2-core machine, one run): one plate 0.38 s a frame
(unfused 1.57 s) against 2.54 s to re-bake, 6.7x; four plates 1.10 s (unfused 3.76 s) against 1.83 s, 1.7x
(the unfused look-up 0.5x the re-bake with four plates); floor rms 0.0184 and 0.0428 either way.
"""

from __future__ import annotations

import time

import numpy as np

from .timing import best

ORDER = 4


def _floor(n: int, half: float):
    from prtkit.geometry import finish_mesh

    t = np.linspace(-half, half, n)
    x, z = np.meshgrid(t, t, indexing="ij")
    pos = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], 1)
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return finish_mesh("floor", pos, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]))


def _poses(k: int, half: float, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """k (rotation, translation) on a jittered grid over the floor, each box 0.6..1.2 above it."""
    from scipy.spatial.transform import Rotation

    side = int(np.ceil(np.sqrt(k)))
    cell = 2 * half / side
    out = []
    for i in range(k):
        gx, gz = divmod(i, side)
        t = np.array([-half + (gx + 0.5) * cell, rng.uniform(0.6, 1.2), -half + (gz + 0.5) * cell])
        t[[0, 2]] += rng.uniform(-0.15, 0.15, 2) * cell
        out.append((Rotation.random(random_state=rng).as_matrix(), t))
    return out


def run(quick: bool = False) -> dict:
    import trimesh

    from prtkit.geometry import finish_mesh
    from prtkit.geometry.spheres import fit_spheres
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.relight.dynamic import shade_shadowed
    from prtkit.relight.shadow_field import field_visibility
    from prtkit.sh import sphere_visibility
    from prtkit.transfer import BakeOptions
    from prtkit.transfer.shadow_field import FieldOptions, bake_occlusion_field

    rng = np.random.default_rng(0)
    n = 64 if quick else 173  # 173^2 = 29929 receivers
    half = 4.0 if quick else 8.0
    rays = 256 if quick else 1024
    ks = (4, 16) if quick else (4, 16, 64)
    box = trimesh.creation.box((1.0, 0.5, 1.0))
    box_mesh = finish_mesh("box", np.asarray(box.vertices), np.asarray(box.faces))
    t0 = time.perf_counter()
    field = bake_occlusion_field(box_mesh.positions, box_mesh.faces, FieldOptions(order=ORDER))
    field_s = time.perf_counter() - t0
    spheres = fit_spheres(box_mesh, 4, seed=0)
    floor = _floor(n, half)
    own = bake_mesh(floor, BakeOptions(mode="shadowed", order=ORDER, rays=256)).transfer
    light = np.zeros((ORDER * ORDER, 3))
    light[0] = np.sqrt(4 * np.pi)  # constant radiance 1
    print(
        f"box field: {field.nbytes / 1e6:.2f} MB, baked in {field_s:.1f} s once; floor of {len(floor.positions)} "
        f"receivers, order {ORDER}; reference and re-bake: Embree at {rays} rays"
    )
    print("   k  fields ms  spheres ms  re-bake ms  re-bake/fields  rms fields  rms spheres")
    out: dict = {"receivers": int(len(floor.positions)), "field_bytes": field.nbytes, "field_bake_s": field_s}
    for k in ks:
        poses = _poses(k, half, rng)
        blockers = [(field, r, t, 1.0) for r, t in poses]
        centers = np.vstack([spheres.centers @ r.T + t for r, t in poses])
        radii = np.tile(spheres.radii, k)
        placed = [finish_mesh("b", box_mesh.positions @ r.T + t, box_mesh.faces) for r, t in poses]
        opts = BakeOptions(mode="shadowed", order=ORDER, rays=rays)

        def by_fields():
            return shade_shadowed(own, field_visibility(floor.positions, blockers, ORDER), light)

        def by_spheres():
            return shade_shadowed(own, sphere_visibility(floor.positions, centers, radii, ORDER, "ol"), light)

        def rebake():
            return bake_mesh(floor, opts, blockers=placed).transfer[:, 0] @ light

        t_f, t_s = best(by_fields, 2), best(by_spheres, 2)
        t0 = time.perf_counter()
        ref = rebake()
        t_r = time.perf_counter() - t0
        e_f = float(np.sqrt(np.mean((by_fields()[:, 0] - ref[:, 0]) ** 2)))
        e_s = float(np.sqrt(np.mean((by_spheres()[:, 0] - ref[:, 0]) ** 2)))
        out[k] = {
            "fields_ms": 1e3 * t_f,
            "spheres_ms": 1e3 * t_s,
            "rebake_ms": 1e3 * t_r,
            "rebake/fields": t_r / t_f,
            "rms_fields": e_f,
            "rms_spheres": e_s,
        }
        print(f"{k:4d} {1e3 * t_f:10.0f} {1e3 * t_s:11.0f} {1e3 * t_r:11.0f} {t_r / t_f:15.1f} {e_f:11.4f} {e_s:12.4f}")
    out["wavelet"] = run_wavelet(quick)
    return out


def run_wavelet(quick: bool = False) -> dict:
    """The wavelet fields' rows (module docstring): per-frame ms against re-baking, and their rms."""
    import math

    import trimesh

    from prtkit import wavelet
    from prtkit.geometry import finish_mesh
    from prtkit.lights import Environment
    from prtkit.lights.wavelet import project_wavelet
    from prtkit.relight.wavelet import relight_wavelet
    from prtkit.relight.wavelet_field import (
        field_cubes,
        resample_cubes,
        shade_visible,
        support_cone,
        wavelet_visibility,
    )
    from prtkit.transfer import BakeOptions
    from prtkit.transfer.wavelet import bake_wavelet
    from prtkit.transfer.wavelet_field import WaveletFieldOptions, bake_wavelet_field

    size, terms = 16, 200
    rng = np.random.default_rng(1)
    d = wavelet.cube_directions(64)
    sun = np.array([0.35, 1.0, 0.2]) / np.linalg.norm([0.35, 1.0, 0.2])
    pix = np.full((6, 64, 64, 3), 0.2)
    pix[(d @ sun) > math.cos(math.radians(6.0))] = 60.0
    light = project_wavelet(Environment.from_array(pix), size).terms(terms, "area")
    dense = light.dense()
    plate = trimesh.creation.box((1.2, 0.06, 1.2))
    mesh = finish_mesh("plate", np.asarray(plate.vertices), np.asarray(plate.faces))
    t0 = time.perf_counter()
    field = bake_wavelet_field(mesh.positions, mesh.faces, WaveletFieldOptions(size, 128))
    field_s = time.perf_counter() - t0
    floor = _floor(32 if quick else 64, 3.0)
    own = bake_wavelet(floor, size, BakeOptions(mode="shadowed"), bits=16, albedo=1.0).transfer
    rows = own.to_dense()[:, 0]
    print(
        f"wavelet plate field: {field.nbytes / 1e6:.2f} MB, baked in {field_s:.1f} s once; floor of "
        f"{len(floor.positions)} receivers, cube {size}, {terms} light terms, a sun"
    )
    print("   k  fields ms  unfused ms  re-bake ms  re-bake/fields  rms fields  rms re-bake")
    out: dict = {"receivers": int(len(floor.positions)), "field_bytes": field.nbytes, "field_bake_s": field_s}
    for k in (1,) if quick else (1, 4):
        poses = _poses(k, 3.0, rng)
        poses = [(r, t * np.array([1.0, 0.7, 1.0])) for r, t in poses]
        blockers = [(field, r, t, 1.0) for r, t in poses]
        placed = [finish_mesh("b", mesh.positions @ r.T + t, mesh.faces) for r, t in poses]

        def by_fields():
            vis = wavelet_visibility(floor.positions, blockers, size, normals=floor.normals)
            return shade_visible(dense, vis, rows, size)

        def by_unfused():  # the look-up before the fused kernel: all 6 N^2 texels inverse-transformed per point
            vis = np.ones((len(floor.positions), 6 * size * size))
            for r, t in poses:
                local = (floor.positions - t) @ r
                ((w0, c0, s0), (w1, c1, s1)), frames = field_cubes(field, local)
                m = np.einsum("ij,njk->nik", r, frames)
                cone = support_cone(field, local, r @ field.center + t, floor.positions, s0, s1)
                o = w0[:, None] * resample_cubes(c0, m, size, shrink=s0, cone=cone)
                vis *= 1.0 - (o + w1[:, None] * resample_cubes(c1, m, size, shrink=s1, cone=cone))
            return shade_visible(dense, vis, rows, size)

        def rebake(rays=None):
            t = bake_wavelet(floor, size, BakeOptions(mode="shadowed"), rays=rays, bits=16, blockers=placed).transfer
            return relight_wavelet(t, light)

        t_f, t_u = best(by_fields, 2), best(by_unfused, 1)
        t0 = time.perf_counter()
        again = rebake()
        t_r = time.perf_counter() - t0
        ref = rebake(48 * size * size)[:, 0]
        e_f = float(np.sqrt(np.mean((by_fields()[:, 0] - ref) ** 2)))
        e_r = float(np.sqrt(np.mean((again[:, 0] - ref) ** 2)))
        out[k] = {"fields_ms": 1e3 * t_f, "unfused_ms": 1e3 * t_u, "rebake_ms": 1e3 * t_r}
        out[k].update({"rebake/fields": t_r / t_f, "rms_fields": e_f})
        print(f"{k:4d} {1e3 * t_f:10.0f} {1e3 * t_u:11.0f} {1e3 * t_r:11.0f} {t_r / t_f:15.1f} {e_f:11.4f} {e_r:12.4f}")
    return out


if __name__ == "__main__":
    run()
