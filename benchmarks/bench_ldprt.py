"""LDPRT (issue 15): fit time per vertex, relight of a deformed pose, bytes per vertex against SH.

* Fit: ``fit_ldprt`` on a shadowed bake of a bumpy plane, 1..4 lobes (time per vertex, fit error).
* Relight of a deformed pose on the CPU, side by side in one run: rotating the lobes (one SH
  evaluation per lobe, O(n^2)) against rotating each vertex's full SH transfer with the Ivanic
  matrices (O(n^3)) and dotting with the light.  Both start from the same local-frame data and
  the same pose frames; the frames' own cost is timed once and reported apart.
* Animation: per-frame cost of an animated (skinned) mesh: the GPU path (set the joint matrices, draw
  with prt_ldprt.vert, read the frame back; here Mesa llvmpipe unless a GPU drives EGL) against the
  CPU path (skin, frames, Ivanic rotation of every vertex's SH transfer, dot) and the CPU lobe path.
* Storage: float32 bytes per vertex, N lobes (3 axis floats shared by the channels + order
  coefficients per channel each) against the order**2 SH coefficients per channel.
"""

from __future__ import annotations

import time

import numpy as np

from .timing import best


def _bumpy(n: int):
    from prtkit.geometry import finish_mesh

    t = np.linspace(-2, 2, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")
    y = 0.2 * np.sin(4 * x) * np.cos(4 * z)
    v = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return finish_mesh("bumpy", v, np.vstack([np.stack([a, d, b], 1), np.stack([b, d, c], 1)]))


def run() -> dict:
    from prtkit.geometry import finish_mesh
    from prtkit.kinds.ldprt.model import fit_ldprt, local_transfer, pose_frames
    from prtkit.kinds.sh.build import bake_mesh
    from prtkit.lights.analytic import directional
    from prtkit.relight.ldprt import relight_ldprt, sh_rotation_relight
    from prtkit.transfer import BakeOptions

    out: dict = {"fit": {}, "relight": {}, "storage": {}}
    order = 4
    mesh = _bumpy(40)
    bake = bake_mesh(mesh, BakeOptions(mode="shadowed", order=order, rays=128, max_distance=0.5))
    fits = {}
    for n in (1, 2, 3, 4):
        t = time.perf_counter()
        ld = fit_ldprt(bake, n)
        dt = time.perf_counter() - t
        fits[n] = ld
        out["fit"][n] = {"us_per_vertex": 1e6 * dt / mesh.n_vertices, "relative_rms": ld.meta["fit"]["relative_rms"]}
        print(
            f"  fit {n} lobe(s), {mesh.n_vertices} vertices, order {order}: {1e3 * dt / mesh.n_vertices:.2f} ms/vertex, "
            f"relative RMS error {100 * ld.meta['fit']['relative_rms']:.2f}%"
        )
    # A deformed pose of a bigger mesh (the bent arc); the lobes are random stand-ins of the right shapes.
    big = _bumpy(200)
    p = big.positions
    th = p[:, 0] / 2.0
    bent = np.stack([(2.0 + p[:, 1]) * np.sin(th), (2.0 + p[:, 1]) * np.cos(th) - 2.0, p[:, 2]], 1)
    pose = finish_mesh("bent", bent, big.faces)
    ld_big = fit_ldprt(bake_mesh(big, BakeOptions(mode="unshadowed", order=order)), 2, iterations=0)
    frames_s = best(lambda: pose_frames(ld_big, pose.positions, pose.normals), 2)
    frames = pose_frames(ld_big, pose.positions, pose.normals)
    light = directional([0.0, 1.0, 0.0], 1.0, order=order)
    rng = np.random.default_rng(0)
    v = big.n_vertices
    local = local_transfer(rng.random((v, 1, order * order)).astype(np.float32), frames)
    t_sh = best(lambda: sh_rotation_relight(frames, local, light), 2)
    out["relight"] = {"vertices": v, "frames_ms": 1e3 * frames_s, "sh_rotation_ms": 1e3 * t_sh}
    print(f"  relight a deformed pose, {v} vertices, order {order}: frames {1e3 * frames_s:.1f} ms (both paths)")
    print(f"    per-vertex SH rotation (Ivanic) + dot: {1e3 * t_sh:.1f} ms")
    for n in (1, 2, 4):
        axes = rng.normal(size=(v, n, 3))
        axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
        coeffs = rng.random((v, 1, n, order)).astype(np.float32)
        t_ld = best(lambda: relight_ldprt(frames, axes, coeffs, light), 2)
        out["relight"][f"lobes_{n}_ms"] = 1e3 * t_ld
        print(f"    {n} lobe(s) rotated + dot: {1e3 * t_ld:.1f} ms (SH rotation takes {t_sh / t_ld:.1f}x as long)")
    out["animation"] = _animation(order)
    for o in (3, 4, 5, 6):
        for c in (1, 3):
            sh = 4 * o * o * c
            ld_bytes = {n: 4 * n * (3 + o * c) for n in (1, 2, 4)}  # axes are shared by the channels
            out["storage"][f"order{o}_channels{c}"] = {"sh_bytes": sh, **{f"lobes{n}": b for n, b in ld_bytes.items()}}
            row = ", ".join(f"{n} lobe(s) {b} B ({b / sh:.2f}x)" for n, b in ld_bytes.items())
            print(f"  bytes per vertex, order {o}, {c} channel(s): SH {sh} B; {row}")
    return out


def _animation(order: int) -> dict:
    from prtkit.geometry import finish_mesh
    from prtkit.geometry.tangents import edge_frames, edge_neighbours, frames_from_tangents
    from prtkit.kinds.ldprt.model import LdprtBake, local_transfer
    from prtkit.kinds.ldprt.skin_files import bending_tube, skinned_pose
    from prtkit.lights.analytic import directional
    from prtkit.relight.ldprt import relight_ldprt, sh_rotation_relight
    from prtkit.runtimes.gl import OffscreenRenderer, orbit_camera
    from prtkit.runtimes.gl.ldprt_gl import LdprtGpuMesh

    pos, faces, skin = bending_tube(rings=160, around=128)
    m = finish_mesh("tube", pos, faces)
    v, lobes = m.n_vertices, 2
    rng = np.random.default_rng(1)
    axes = rng.normal(size=(v, lobes, 3))
    axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
    coeffs = rng.random((v, 1, lobes, order)).astype(np.float32)
    nb = edge_neighbours(m.positions, m.normals, m.faces).astype(np.int32)
    ld = LdprtBake(m.positions, m.normals, m.faces, axes.astype(np.float32), coeffs, nb, order, "shadowed", {})
    rest = edge_frames(m.positions, m.normals, nb)
    local = local_transfer(rng.random((v, 1, order * order)), rest)
    light = directional([0.3, 1.0, 0.2], 1.0, order=order)
    world = np.stack([skin.key_world(k) for k in range(len(skin.times))])
    ibm = np.linalg.inv(skin.rest_world())
    mats = [w @ ibm for w in world]

    def cpu(path: str) -> None:
        for jm in mats:
            _, n, t = skinned_pose(skin.joints, skin.weights, jm, m.positions, rest[:, :, 1], rest[:, :, 0])
            f = frames_from_tangents(n, t)
            if path == "sh":
                sh_rotation_relight(f, local, light)
            else:
                relight_ldprt(f, ld.axes, ld.coeffs, light)

    t_sh = best(lambda: cpu("sh"), 1) / len(mats)
    t_lobes = best(lambda: cpu("lobes"), 1) / len(mats)
    res: dict = {"vertices": v, "lobes": lobes, "cpu_sh_rotation_ms": 1e3 * t_sh, "cpu_lobes_ms": 1e3 * t_lobes}
    try:
        with OffscreenRenderer(256, 256, samples=1) as r:
            gpu = LdprtGpuMesh(r, ld, skin.joints, skin.weights, len(skin.parents))
            cam = orbit_camera(m.positions, 256, 256)

            def frames() -> None:
                for jm in mats:
                    gpu.set_joints(jm)
                    r.render(gpu, light, cam)

            frames()  # compile and upload first
            t_gpu = best(frames, 2) / len(mats)
            res.update(gpu_ms=1e3 * t_gpu, gl_renderer=str(r.ctx.info.get("GL_RENDERER")))
    except Exception as exc:  # no OpenGL here: report the CPU side only
        res["gpu_error"] = str(exc)[:200]
    print(f"  animated tube, {v} vertices, {lobes} lobes, order {order}, per frame:")
    print(f"    CPU skin + frames + per-vertex SH rotation (Ivanic) + dot: {res['cpu_sh_rotation_ms']:.1f} ms")
    print(f"    CPU skin + frames + lobes rotated + dot: {res['cpu_lobes_ms']:.1f} ms")
    if "gpu_ms" in res:
        print(f"    GPU prt_ldprt.vert draw + read back (256x256, {res['gl_renderer']}): {res['gpu_ms']:.1f} ms")
    return res
