"""Wavelets against spherical harmonics: relit error against the number of coefficients (Ng 2003, fig. 6).

    python examples/wavelet_vs_sh.py [--out out/wavelet] [--quick]

A sphere floating over a plane (one mesh, so the sphere shadows the plane) is baked once, shadowed, as
dense pixel-domain transfer cubes (:func:`prtkit.transfer.wavelet.transfer_cubes`, N x N texels per
face, T_p = rho/pi * int_texel V max(n.w, 0) dw).  Two lights: a synthetic sky + small sun (an
equirect made here) and the bundled HDRI venice_sunset_512.exr, both resampled area-weighted to the
cube (:func:`prtkit.lights.wavelet.environment_cube`).

The reference is the untruncated pixel-basis product B = sum_p T_p L_p (the dense cube product).
Against it, the relative RMS error over vertices (all channels) of

* wavelets: the transfer Haar-transformed per face (float, no quantisation), the light cut to its K
  best terms by each weighting (none | area | transport), relit with :func:`prtkit.relight.wavelet.
  relight_wavelet`;
* SH: the same transfer and light projected to SH of order n (n^2 coefficients) from the same cube
  (T_lm = sum_p T_p Y_lm(w_p), L_lm = sum_p L_p Omega_p Y_lm(w_p)), relit as sum_lm T_lm L_lm.

Both sides see the same sampled transport, so the curves measure the basis truncation alone (as in
Ng 2003), not Monte Carlo noise.  Writes wavelet_vs_sh.png (error vs terms, log x), the shadow under
the sun side by side (reference | SH order 10 | wavelets at 200 terms) in wavelet_vs_sh_shadow.png,
and the numbers in wavelet_vs_sh.npz; prints the tables.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
WEIGHTINGS = ("none", "area", "transport")
SUN_DIR = np.array([0.5, 1.0, 0.3]) / np.linalg.norm([0.5, 1.0, 0.3])


def uv_sphere(centre, radius, rings, segments):
    """Positions and faces (outward winding) of a UV sphere."""
    th = np.linspace(0.0, np.pi, rings + 1)[1:-1]
    ph = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(th, ph, indexing="ij")
    pts = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3)
    pts = np.vstack([[0, 1, 0], pts, [0, -1, 0]])
    faces = []
    ring = lambda i, j: 1 + i * segments + j % segments  # noqa: E731
    for j in range(segments):
        faces.append([0, ring(0, j + 1), ring(0, j)])
        faces.append([len(pts) - 1, ring(rings - 2, j), ring(rings - 2, j + 1)])
    for i in range(rings - 2):
        for j in range(segments):
            a, b, c, d = ring(i, j), ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)
            faces += [[a, b, d], [a, d, c]]
    return np.asarray(centre) + radius * pts, np.asarray(faces)


def scene(grid: int, rings: int):
    """The sphere over a plane as one mesh (vertex normals from the faces)."""
    from prtkit.geometry import finish_mesh

    s = np.linspace(-2.0, 2.0, grid)
    x, z = np.meshgrid(s, s, indexing="xy")
    plane = np.stack([x, np.zeros_like(x), z], -1).reshape(-1, 3)
    pf = []
    for i in range(grid - 1):
        for j in range(grid - 1):
            a, b, c, d = i * grid + j, i * grid + j + 1, (i + 1) * grid + j, (i + 1) * grid + j + 1
            pf += [[a, c, b], [b, c, d]]  # +Y normals
    sp, sf = uv_sphere((0.0, 0.9, 0.0), 0.6, rings, 2 * rings)
    pos = np.vstack([plane, sp])
    faces = np.vstack([np.asarray(pf), sf + len(plane)])
    return finish_mesh("sphere_over_plane", pos, faces)


def sky_sun(height: int, sun_deg: float = 2.5):
    """A synthetic equirect: a blue sky gradient, a dark ground and a small bright sun disc at SUN_DIR."""
    from prtkit.lights.envmap import Environment, equirect_directions

    d = equirect_directions(height).reshape(height, 2 * height, 3)
    y = d[..., 1:2]
    sky = np.where(y > 0, np.array([0.25, 0.35, 0.6]) * (0.4 + 0.6 * y) + 0.05, 0.03)
    omega = 2 * np.pi * (1 - math.cos(math.radians(sun_deg)))
    sun = (d @ SUN_DIR > math.cos(math.radians(sun_deg)))[..., None] * (np.array([1.0, 0.9, 0.75]) * 3.0 / omega)
    return Environment.from_array(sky + sun, "sky+sun")


def rel_rms(b, ref) -> float:
    return float(np.sqrt(np.sum((b - ref) ** 2) / np.sum(ref**2)))


def errors(tpix, wt, cube, ks, orders, size):
    """Error tables of one light: {weighting: [err per K]}, [err per SH order], reference, radiances."""
    from prtkit import sh, wavelet
    from prtkit.lights.wavelet import cube_light
    from prtkit.relight.wavelet import relight_wavelet

    lp = cube.reshape(-1, 3)  # mean texel radiance, p = f N^2 + t N + s
    ref = tpix @ lp
    light = cube_light(cube)
    transport = wt.column_weights()
    wav, rad = {}, {}
    for w in WEIGHTINGS:
        wav[w] = []
        for k in ks:
            b = relight_wavelet(wt, light.terms(k, w, transport if w == "transport" else None))
            wav[w].append(rel_rms(b, ref))
            rad[(w, k)] = b
    y = sh.eval_basis(wavelet.cube_directions(size).reshape(-1, 3), max(orders))
    t_sh = tpix @ y
    l_sh = y.T @ (lp * wavelet.texel_solid_angles(size).reshape(-1, 1))
    shs = []
    for n in orders:
        b = t_sh[:, : n * n] @ l_sh[: n * n]
        shs.append(rel_rms(b, ref))
        rad[("sh", n)] = b
    return wav, shs, ref, rad


def render_shadow(mesh, images, path, px: int):
    """Images side by side of the plane's shadow, each drawn from per-vertex radiance with prtkit.runtimes.gl."""
    from prtkit.runtimes import gl as render

    p99 = float(np.percentile(images[0][1], 99))
    ev = -math.log2(max(p99, 1e-6)) - 0.3
    cam = render.Camera((0.0, 3.6, 4.2), (0.0, 0.3, 0.0), px, px, 40.0, 0.1, 20.0)
    with render.OffscreenRenderer(px, px) as r:
        gm = render.ColorMesh(r, mesh.positions, mesh.faces)
        pics = [(title, r.render(gm, rad, cam, exposure=ev, background=(0.1, 0.1, 0.1))) for title, rad in images]
    fig, axes = plt.subplots(1, len(pics), figsize=(4 * len(pics), 4.3))
    for ax, (title, im) in zip(axes, pics):
        ax.imshow(im)
        ax.set_title(title, fontsize=10)
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    from prtkit import wavelet
    from prtkit.lights import load_environment
    from prtkit.lights.wavelet import environment_cube
    from prtkit.resources import hdri_dir
    from prtkit.transfer import BakeOptions
    from prtkit.transfer.wavelet import transfer_cubes

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "wavelet")
    ap.add_argument("--quick", action="store_true", help="tiny sizes (tests)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        size, grid, rings, ks, orders, px, sky_h = 8, 13, 8, [10, 20, 50, 100], list(range(2, 9)), 160, 128
    else:
        size, grid, rings = 32, 41, 20
        ks, orders, px, sky_h = [10, 20, 50, 100, 200, 500, 1000], list(range(2, 16)), 320, 256
    t0 = time.perf_counter()
    mesh = scene(grid, rings)
    cubes = transfer_cubes(mesh, size, BakeOptions(mode="shadowed", channels=1, quiet=True))
    tpix = cubes[:, 0].reshape(len(mesh.positions), -1)  # (V, 6 N^2), solid angles included
    wt = wavelet.sparse_from_dense(wavelet.cube_to_wavelet(cubes[:, 0])[:, None], 32)  # float: truncation error only
    print(
        f"scene: {len(mesh.positions)} vertices, cube {size}x{size}x6 = {6 * size * size} terms, "
        f"{12 * size * size} rays/vertex, baked in {time.perf_counter() - t0:.1f} s"
    )
    lights = {"sky+sun": sky_sun(sky_h)}
    hdri = hdri_dir() / "venice_sunset_512.exr"
    if hdri.exists():
        lights["venice_sunset"] = load_environment(hdri)
    results, saved = {}, {"ks": np.array(ks), "orders": np.array(orders), "size": size, "tpix": tpix}
    for name, env in lights.items():
        cube = environment_cube(env, size)
        wav, shs, ref, rad = errors(tpix, wt, cube, ks, orders, size)
        results[name] = (wav, shs, ref, rad)
        print(f"\n{name}: relative RMS exit-radiance error against the untruncated pixel-basis product")
        print("  wavelet terms K " + "".join(f"{k:>8d}" for k in ks))
        for w in WEIGHTINGS:
            print(f"  {w:15s} " + "".join(f"{e:8.4f}" for e in wav[w]))
        print("  SH order (terms) " + "  ".join(f"{n}({n * n}) {e:.4f}" for n, e in zip(orders, shs)))
        key = name.replace("+", "_")
        saved.update({f"{key}_cube": cube, f"{key}_sh": np.array(shs), f"{key}_ref": ref})
        saved.update({f"{key}_{w}": np.array(wav[w]) for w in WEIGHTINGS})
        saved[f"{key}_wavelet_all"] = rad[("area", ks[-1])] if ks[-1] >= 6 * size * size else ref * np.nan
    np.savez(args.out / "wavelet_vs_sh.npz", **saved)

    fig, axes = plt.subplots(1, len(results), figsize=(6 * len(results), 4.5), squeeze=False)
    for ax, (name, (wav, shs, _, _)) in zip(axes[0], results.items()):
        for w, m in zip(WEIGHTINGS, "ovs"):
            ax.semilogx(ks, wav[w], m + "-", label=f"wavelet, weighting {w}")
        ax.semilogx([n * n for n in orders], shs, "k^--", label="spherical harmonics")
        for n, e in zip(orders, shs):
            if n in (2, 4, 10, 15):
                ax.annotate(f"order {n}", (n * n, e), textcoords="offset points", xytext=(4, 4), fontsize=7)
        ax.set_xlabel("terms (coefficients of the light)")
        ax.set_ylabel("relative RMS error of exit radiance")
        ax.set_title(f"{name}, shadowed, cube {size}^2 x 6")
        ax.set_ylim(bottom=0)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "wavelet_vs_sh.png", dpi=100)
    plt.close(fig)

    wav, shs, ref, rad = results["sky+sun"]
    n_sh = 10 if 10 in orders else orders[-1]
    k_w = 200 if 200 in ks else ks[-1]
    images = [
        ("reference (all pixel terms)", ref),
        (f"SH order {n_sh} ({n_sh * n_sh} terms), err {shs[orders.index(n_sh)]:.4f}", rad[("sh", n_sh)]),
        (f"wavelets, {k_w} terms (area), err {wav['area'][ks.index(k_w)]:.4f}", rad[("area", k_w)]),
    ]
    render_shadow(mesh, images, args.out / "wavelet_vs_sh_shadow.png", px)
    print(
        f"\nwrote {args.out / 'wavelet_vs_sh.png'}, {args.out / 'wavelet_vs_sh_shadow.png'} "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
