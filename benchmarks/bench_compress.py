"""Relight cost, compressed (CPCA) against uncompressed, order 5, 3 channels (issue 7).

Side by side in one run, best of several repeats: the bunny (28k vertices, a real bake) and 1M
vertices (the bunny's transfer tiled).  Both forms are relit by the fused kernels of
prtkit.relight.kernels (issue 19); the dense product in numpy (the path before them) is timed
too.  Also writes the error-vs-size report of examples/compression_report.py (quick set of
configurations).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from prtkit.resources import hdri_dir

from .timing import best_interleaved

ROOT = Path(__file__).resolve().parent.parent


def run() -> dict:
    from prtkit.compress import compress_transfer
    from prtkit.geometry import load_mesh
    from prtkit.kinds.sh.relight import resolve_light
    from prtkit.relight import relight
    from prtkit.transfer import BakeOptions, bake_diffuse

    m = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
    t = bake_diffuse(
        m, BakeOptions(mode="interreflected", order=5, rays=128, bounces=1, channels=3), albedo=[0.85, 0.7, 0.55]
    ).transfer
    L = resolve_light(hdri_dir() / "venice_sunset_512.exr", 5).astype(np.float32)
    out = {}
    for name, tt in (("bunny", t), ("1M", np.tile(t, (int(np.ceil(1e6 / len(t))), 1, 1))[:1_000_000])):
        for K, M in ((64, 4), (256, 8)):
            ct = compress_transfer(tt if name == "bunny" else t, K, M, bits=16)
            if name != "bunny":  # the same clusters, labels and weights tiled to 1M vertices
                reps = int(np.ceil(len(tt) / len(t)))
                ct.labels = np.tile(ct.labels, reps)[: len(tt)]
                ct.weights = np.tile(ct.weights, (reps, 1))[: len(tt)]
            ct.relight(L)  # builds the cached cluster grouping once, as a renderer would at load time
            full, full_numpy, comp, comp_sorted = best_interleaved(
                [
                    lambda: relight(tt, L),
                    lambda: relight(tt, L, backend="numpy"),
                    lambda: ct.relight(L),
                    lambda: ct.relight(L, cluster_order=True),
                ]
            )
            out[f"{name} K={K} M={M}"] = {
                "uncompressed_s": full,
                "uncompressed_numpy_s": full_numpy,
                "speedup_vs_numpy_dense": full_numpy / comp,
                "compressed_s": comp,
                "compressed_cluster_order_s": comp_sorted,
                "speedup": full / comp,
                "speedup_cluster_order": full / comp_sorted,
                "bytes_ratio": tt.astype(np.float32).nbytes / ct.nbytes(),
            }
            n = len(tt)
            print(
                f"  {name:5s} K={K:3d} M={M}: uncompressed {1e9 * full / n:5.1f} ns/vertex "
                f"(numpy {1e9 * full_numpy / n:5.1f}); CPCA "
                f"{1e9 * comp / n:5.1f} ns/vertex in mesh order ({full / comp:4.2f}x), "
                f"{1e9 * comp_sorted / n:5.1f} in cluster order ({full / comp_sorted:4.2f}x); "
                f"data {tt.astype(np.float32).nbytes / ct.nbytes():5.1f}x smaller",
                flush=True,
            )
    import subprocess
    import sys

    subprocess.run(
        [
            sys.executable,
            str(ROOT / "examples" / "compression_report.py"),
            "--quick",
            "--out",
            str(ROOT / "out" / "bench" / "compression"),
        ],
        check=True,
        cwd=ROOT,
    )
    return out
