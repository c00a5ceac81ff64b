"""Error against size for PCA alone, VQ alone and CPCA (the comparison of Sloan et al. 2003, section 6).

    python examples/compression_report.py [--bake B.npz|B.glb] [--out out/compression]

Without --bake it bakes the bundled bunny (interreflected, order 4, 3 channels).  Error is exit
radiance under the bundled HDRIs at random rotations (prtkit.compress.evaluate), size is the stored
bytes (32-bit floats here, so the methods differ only in structure).  Writes report.png and report.md.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from prtkit.io.atomic import atomic_path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    from prtkit.compress import compress_transfer
    from prtkit.compress.evaluate import evaluation_lights, radiance_error
    from prtkit.geometry import load_mesh
    from prtkit.kinds.registry import load_bake
    from prtkit.transfer import BakeOptions, bake_diffuse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bake")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "compression")
    ap.add_argument("--quick", action="store_true", help="fewer configurations")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.bake:
        b = load_bake(args.bake)
        transfer, order = b.transfer, b.order
    else:
        m = load_mesh(ROOT / "assets" / "meshes" / "bunny.ply")
        transfer = bake_diffuse(
            m, BakeOptions(mode="interreflected", order=4, rays=128, bounces=1, channels=3), albedo=[0.85, 0.7, 0.55]
        ).transfer
        order = 4
    lights = evaluation_lights(order, rotations=3)
    raw = transfer.astype(np.float32).nbytes
    configs = {
        "PCA (K=1)": [(1, m) for m in (1, 2, 4, 8, 16)],
        "VQ (M=0)": [(k, 0) for k in (16, 64, 256, 1024)],
        "CPCA K=16": [(16, m) for m in (1, 2, 4, 8)],
        "CPCA K=64": [(64, m) for m in (1, 2, 4, 8)],
    }
    if args.quick:
        configs = {k: v[:3] for k, v in configs.items()}
    rows = []
    for name, cfgs in configs.items():
        for k, m in cfgs:
            ct = compress_transfer(transfer, k, m, bits=32, iterations=10)
            e = radiance_error(transfer, ct, lights)
            rows.append((name, k, m, ct.nbytes(), raw / ct.nbytes(), e["rms_rel"], e["worst_rel"]))
            print(
                f"{name:10s} K={k:5d} M={m:2d}  {ct.nbytes() / 1e3:8.1f} kB  ratio {raw / ct.nbytes():6.1f}  "
                f"RMS {100 * e['rms_rel']:6.2f}%  worst {100 * e['worst_rel']:6.1f}%",
                flush=True,
            )

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name in configs:
        pts = [(r[3], r[5]) for r in rows if r[0] == name]
        ax.plot([p[0] / 1e3 for p in pts], [100 * p[1] for p in pts], "o-", label=name)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("stored size (kB, 32-bit)")
    ax.set_ylabel("RMS exit-radiance error (% of mean)")
    ax.set_title(
        f"Transfer compression, {transfer.shape[0]} vertices x {transfer[0].size} values\n"
        f"(error under {len(lights)} rotated HDRI lights)"
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    png = args.out / "report.png"
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=120)

    lines = [
        "| method | K | M (MADs/vertex/colour) | size (kB) | ratio | RMS error | worst error |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {r[0]} | {r[1]} | {r[2]} | {r[3] / 1e3:.1f} | {r[4]:.1f} | {100 * r[5]:.2f}% | {100 * r[6]:.1f}% |"
        for r in rows
    ]
    lines += [
        "",
        "At equal rendering cost (same M), CPCA's error is far below PCA's; "
        "VQ costs no multiply-adds but needs many clusters (size) for the same error.",
    ]
    md = args.out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    print(f"wrote {png} and {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
