"""The seed's PCA demonstration ("PCAの性質" / "PCAの効果"): 2-D points, their covariance ellipse and
principal axes, and the bounding box in the data frame against the box in the principal frame.

    python examples/seed_pca.py [--out out/pca]

The seed's data spans (-50, -44.14)-(50, 96.38), area 14052; rotated into the principal frame it
spans (-87.52, -19.61)-(81.21, 19.54), area 6605.8, and the integer parts need 1 bit less in total.
The synthetic data here is drawn to look like the seed's (a tilted elongated cloud); the script
prints the same quantities for it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from prtkit.io.atomic import atomic_path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def int_bits(lo: float, hi: float) -> int:
    """Bits for the signed integer part of values in [lo, hi] (sign bit included), as the seed counts them."""
    m = max(abs(math.floor(lo)), abs(math.ceil(hi)), 1)
    return int(math.ceil(math.log2(m + 1))) + 1


def main(argv=None) -> int:
    from prtkit.compress import pca

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "pca")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    t = rng.uniform(-50, 50, 300)
    pts = np.stack([t, 0.7 * t + 26 + rng.normal(0, 9, t.size)], axis=1)

    r = pca(pts, 2, method="eig")  # the seed's route: covariance matrix and its eigenvectors
    lam, U = r.explained_variance, r.components  # rows: principal axes
    local = (pts - r.mean) @ U.T
    lo, hi = pts.min(0), pts.max(0)
    llo, lhi = local.min(0), local.max(0)
    area, larea = float(np.prod(hi - lo)), float(np.prod(lhi - llo))
    bits = [int_bits(lo[i], hi[i]) for i in range(2)]
    lbits = [int_bits(llo[i], lhi[i]) for i in range(2)]
    print(
        f"data box      ({lo[0]:.2f}, {lo[1]:.2f})-({hi[0]:.2f}, {hi[1]:.2f}), area {area:.1f}, "
        f"integer bits x {bits[0]}, y {bits[1]}"
    )
    print(
        f"principal box ({llo[0]:.2f}, {llo[1]:.2f})-({lhi[0]:.2f}, {lhi[1]:.2f}), area {larea:.1f}, "
        f"integer bits x {lbits[0]}, y {lbits[1]}"
    )
    print(
        f"eigenvalues (variances along the axes) {lam[0]:.1f}, {lam[1]:.1f}; "
        f"area ratio {larea / area:.2f}, bits saved {sum(bits) - sum(lbits)}"
    )

    fig, axes = plt.subplots(1, 2, figsize=(11, 5))
    ax = axes[0]
    ax.scatter(pts[:, 0], pts[:, 1], s=6, alpha=0.6, label="data")
    th = np.linspace(0, 2 * np.pi, 200)
    for k, style in ((1, "-"), (2, "--")):
        # Points x with (x-m)^T C^-1 (x-m) = k: the seed's rotated ellipse lambda-weighted axes.
        e = (np.sqrt(k * lam)[:, None] * np.stack([np.cos(th), np.sin(th)])).T @ U + r.mean
        ax.plot(e[:, 0], e[:, 1], "k" + style, lw=1, label=f"covariance ellipse ({k} sigma^2)")
    for i, c in enumerate(("C3", "C2")):
        v = U[i] * 2 * np.sqrt(lam[i])
        ax.annotate("", r.mean + v, r.mean, arrowprops=dict(arrowstyle="->", color=c, lw=2))
    ax.add_patch(plt.Rectangle(lo, *(hi - lo), fill=False, ec="C1", lw=1.5, label=f"axis-aligned box, area {area:.0f}"))
    corners = np.array([[llo[0], llo[1]], [lhi[0], llo[1]], [lhi[0], lhi[1]], [llo[0], lhi[1]], [llo[0], llo[1]]])
    cw = corners @ U + r.mean
    ax.plot(cw[:, 0], cw[:, 1], "C4", lw=1.5, label=f"principal-frame box, area {larea:.0f}")
    ax.set_aspect("equal")
    ax.set_title("data, covariance ellipse and principal axes")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=7, loc="upper left")
    ax = axes[1]
    ax.scatter(local[:, 0], local[:, 1], s=6, alpha=0.6, c="C0")
    ax.add_patch(plt.Rectangle(llo, *(lhi - llo), fill=False, ec="C4", lw=1.5))
    ax.set_aspect("equal")
    ax.set_title(f"rotated into the principal frame: {sum(bits)} -> {sum(lbits)} integer bits")
    ax.set_xlabel("first principal axis")
    ax.set_ylabel("second principal axis")
    fig.tight_layout()
    png = args.out / "seed_pca.png"
    with atomic_path(png) as tmp:
        fig.savefig(tmp, dpi=110)
    print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
