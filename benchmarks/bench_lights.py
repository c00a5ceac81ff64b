"""Environment projection speed: a 2048 x 1024 equirect map at order 5.

Times, side by side in one run, the separable projection used by
``prtkit.lights.project_environment`` and the direct per-pixel quadrature
(every pixel's basis evaluated, exact solid-angle weights) that it
replaces, and checks they agree.  Also a 6 x 512^2 cube map at order 5.
"""

from __future__ import annotations

import time

import numpy as np

from prtkit import sh
from prtkit.lights import equirect_directions, equirect_row_solid_angles, project_cube, project_equirect


def _best(fn, repeat=3):
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def _direct(img, order, chunk=1 << 16):
    h, w = img.shape[:2]
    dirs = equirect_directions(h, w).reshape(-1, 3)
    wts = np.repeat(equirect_row_solid_angles(h, w), w)
    vals = img.reshape(-1, 3).astype(np.float64)
    out = np.zeros((order * order, 3))
    for i in range(0, dirs.shape[0], chunk):
        out += sh.eval_basis(dirs[i : i + chunk], order).T @ (wts[i : i + chunk, None] * vals[i : i + chunk])
    return out


def run() -> dict:
    rng = np.random.default_rng(0)
    order = 5
    img = rng.random((1024, 2048, 3), dtype=np.float32) * 4.0
    t_sep, c_sep = _best(lambda: project_equirect(img, order))
    t_dir, c_dir = _best(lambda: _direct(img, order), repeat=1)
    faces = rng.random((6, 512, 512, 3), dtype=np.float32)
    t_cube, _ = _best(lambda: project_cube(faces, order), repeat=1)
    res = {
        "equirect_2048x1024_order5_s": t_sep,
        "equirect_direct_quadrature_s": t_dir,
        "speedup_separable_vs_direct": t_dir / t_sep,
        "max_abs_difference": float(np.abs(c_sep - c_dir).max()),
        "cube_6x512x512_order5_s": t_cube,
    }
    print(
        f"project 2048x1024 equirect, order 5: {t_sep * 1e3:.1f} ms separable vs "
        f"{t_dir * 1e3:.0f} ms direct ({res['speedup_separable_vs_direct']:.0f}x, "
        f"max diff {res['max_abs_difference']:.1e}); 6x512^2 cube: {t_cube * 1e3:.0f} ms"
    )
    return res


if __name__ == "__main__":
    run()
