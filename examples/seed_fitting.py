"""Reproduce the basis-fitting figures of the seed talk (初級PRT, chapter 2) with prtkit.fitting.

    python examples/seed_fitting.py --out out/fitting

Writes five PNGs (and prints their paths):

  line_fit.png            the straight-line least-squares fit (slide 一次関数の最小二乗法)
  polynomial_fit.png      a degree-5 polynomial fit and its coefficients: "高次の係数の値は小さい"
  cos_power_fit.png       the fit g_k ≈ Σ_{t=1}^n c_t cos^t(k) (slide フィッティング例)
  legendre_projection.png orthogonal projection (no inverse) = least squares on Gauss nodes (直交変換)
  compression.png         truncation / quantisation error vs coefficients kept / bits (圧縮の手順)

The data is deterministic and synthetic: a noisy smooth curve over k = 1..N,
like the seed's example series.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from prtkit import fitting  # noqa: E402

N = 64
SEED = 2


def smooth_curve(t):
    """The noiseless signal, for continuous t in [1, N]."""
    return 0.6 + 0.5 * np.sin(t / 9.0) + 0.3 * np.exp(-(((t - 42.0) / 7.0) ** 2)) + 0.004 * t


def noisy(t, rng):
    return smooth_curve(t) + 0.04 * rng.normal(size=np.shape(t))


def save(fig, out: Path, name: str) -> Path:
    """Write the figure atomically: temp file in the same directory, then os.replace."""
    path = out / name
    tmp = out / f".{name}.{os.getpid()}.tmp.png"
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()
    print(path)
    return path


def fig_line(out, k, g):
    a, b = fitting.fit_line_seed(g)
    res = fitting.fit(k, g, fitting.polynomial_basis(1, descending=True))
    assert np.allclose(res.coeffs, [a, b]), "closed-form sums disagree with the general normal equations"
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(k, g, "o", ms=4, color="0.35", label="data $g_k$")
    ax.plot(k, a * k + b, "-", lw=2, color="C3", label=f"$ak+b$, a={a:.4f}, b={b:.4f}")
    ax.set(xlabel="k", ylabel="g", title=f"Straight-line least squares (closed-form sums), RMS {res.residual_rms:.3f}")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return save(fig, out, "line_fit.png")


def fig_polynomial(out, k, g):
    degree = 5
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", fitting.IllConditionedWarning)
        fitting.fit(k, g, fitting.polynomial_basis(degree), method="normal")
    if caught:
        print(f"  note: normal equations on raw k, degree {degree}: {caught[0].message}")
    res = fitting.fit(k, g, fitting.polynomial_basis(degree), method="qr")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    ax.plot(k, g, "o", ms=4, color="0.35", label="data $g_k$")
    for d, col in ((1, "C0"), (3, "C2"), (degree, "C3")):
        r = res if d == degree else fitting.fit(k, g, fitting.polynomial_basis(d), method="qr")
        ax.plot(
            k,
            fitting.evaluate(fitting.polynomial_basis(d), r.coeffs, k),
            color=col,
            lw=2,
            label=f"degree {d} (RMS {r.residual_rms:.3f})",
        )
    ax.set(xlabel="k", ylabel="g", title="Polynomial least squares (QR)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    t = np.arange(degree + 1)
    bx.bar(t - 0.2, np.abs(res.coeffs), width=0.4, color="C3", label="$|c_t|$")
    bx.bar(t + 0.2, np.abs(res.coeffs) * float(N) ** t, width=0.4, color="C7", label="$|c_t|\\,N^t$ (term size at k=N)")
    bx.set_yscale("log")
    bx.set(
        xlabel="power t of $k^t$",
        ylabel="magnitude (log)",
        xticks=t,
        title="High-order coefficients are small\n(because $k^t$ is large)",
    )
    bx.legend(fontsize=8, loc="lower left")
    bx.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save(fig, out, "polynomial_fit.png")


def fig_cos(out, k, g):
    n = 8
    basis = fitting.cos_power_basis(n)
    res = fitting.fit(k, g, basis, method="qr")  # the seed's g_k ≈ Σ c_t cos^t(k), k in radians
    theta = np.pi * (k - 1) / (N - 1)  # the same basis on an angle θ_k in [0, π]
    res_t = fitting.fit(theta, g, basis, method="qr")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    ax.plot(k, g, "o", ms=4, color="0.35", label="data $g_k$")
    ax.plot(
        k,
        fitting.evaluate(basis, res.coeffs, k),
        "x",
        color="C1",
        ms=5,
        label=f"$\\sum c_t\\cos^t(k)$, k in radians (RMS {res.residual_rms:.3f})",
    )
    kk = np.linspace(1, N, 400)
    ax.plot(
        kk,
        fitting.evaluate(basis, res_t.coeffs, np.pi * (kk - 1) / (N - 1)),
        "-",
        color="C4",
        lw=2,
        label=f"$\\sum c_t\\cos^t(\\theta_k)$, $\\theta_k=\\pi(k-1)/(N-1)$ (RMS {res_t.residual_rms:.3f})",
    )
    ax.set(xlabel="k", ylabel="g", title=f"Generalised least squares, basis $\\cos^t$, t = 1..{n}")
    ax.set_ylim(-0.6, 1.35)  # room for the legend below the data
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(alpha=0.3)
    t = np.arange(1, n + 1)
    bx.bar(t - 0.2, res.coeffs, width=0.4, color="C1", label="$\\cos^t(k)$")
    bx.bar(t + 0.2, res_t.coeffs, width=0.4, color="C4", label="$\\cos^t(\\theta_k)$")
    bx.axhline(0, color="k", lw=0.8)
    bx.set(xlabel="t", ylabel="$c_t$", xticks=t, title="Coefficients $c_t$ (no constant term in this basis)")
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    print(f"  cos^t(k) fit: cond(A) = {res.cond:.3g}, c = {np.array2string(res.coeffs, precision=3)}")
    return save(fig, out, "cos_power_fit.png")


def to_k(x):
    """Map the Legendre interval [-1, 1] onto the data range [1, N]."""
    return (N + 1) / 2 + (N - 1) / 2 * x


def fig_legendre(out, rng):
    n, m = 12, 24
    fam = fitting.get_family("legendre")
    x, w = fam.nodes(m)
    g = noisy(to_k(x), rng)
    c_proj = fitting.project(fam, x, g, n, w)  # c_i = Σ w f_i g / Σ w f_i²: no matrix inverse
    c_lsq = fitting.fit(x, g, fam.basis(n), method="normal", weights=w).coeffs
    diff = float(np.abs(c_proj - c_lsq).max())
    print(f"  Legendre on {m} Gauss nodes: max |projection - least squares| = {diff:.2e}")
    xu = np.linspace(-1, 1, N)
    gu = noisy(to_k(xu), rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", fitting.NotOrthogonalWarning)
        c_uniform = fitting.project(fam, xu, gu, n)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [1.2, 1]})
    xx = np.linspace(-1, 1, 400)
    ax.plot(to_k(x), g, "o", ms=5, color="0.35", label=f"data at {m} Gauss–Legendre nodes")
    ax.plot(
        to_k(xx), fitting.reconstruct(fam, c_proj, xx), "-", color="C0", lw=2, label=f"projection, {n} Legendre terms"
    )
    ax.plot(
        to_k(xx),
        fitting.reconstruct(fam, c_uniform, xx),
        "--",
        color="C3",
        lw=1.2,
        label="projection on uniform samples (not orthogonal: wrong)",
    )
    ax.set(xlabel="k", ylabel="g", title="Orthogonal projection (no inverse)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    i = np.arange(n)
    bx.bar(i - 0.27, c_proj, width=0.27, color="C0", label="projection $\\Sigma w f_i g / \\Sigma w f_i^2$")
    bx.bar(i, c_lsq, width=0.27, color="C2", label="least squares (normal equations)")
    bx.bar(i + 0.27, c_uniform, width=0.27, color="C3", alpha=0.6, label="projection, uniform samples")
    bx.axhline(0, color="k", lw=0.8)
    bx.set(xlabel="i (Legendre $P_i$)", ylabel="$c_i$", xticks=i, title=f"Same coefficients: max diff {diff:.1e}")
    bx.legend(fontsize=7)
    bx.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save(fig, out, "legendre_projection.png")


def fig_compression(out, rng):
    n = 32
    fam = fitting.get_family("legendre")
    x, w = fam.nodes(n)
    g = noisy(to_k(x), rng)
    # Orthonormal, n nodes for n functions: the data is represented exactly (zero error before compression).
    c = fitting.project(fam, x, g, n, w, orthonormal=True)
    Fm = fam.eval(n, x, orthonormal=True)
    ks = np.arange(0, n + 1)
    first = [fitting.truncate_first(c, k, design=Fm, weights=w).recon_rms_error for k in ks]
    largest = [fitting.truncate_largest(c, k, design=Fm, weights=w).recon_rms_error for k in ks]
    bits = np.arange(2, 15)
    uni = [fitting.quantize(c, b, design=Fm, weights=w) for b in bits]
    # MP3/JPEG-like: b bits for the largest coefficient, one bit less per halving of |c_i|
    # (midtread, so a coefficient left with 1 bit is dropped to exactly 0).
    rel = np.log2(np.abs(c) / np.abs(c).max() + 1e-300)
    var = [fitting.quantize(c, np.clip(np.round(b + rel), 1, None).astype(int), design=Fm, weights=w) for b in bits]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax.semilogy(ks, np.maximum(first, 1e-17), "o-", ms=3, label="keep first K (low orders)")
    ax.semilogy(ks, np.maximum(largest, 1e-17), "s-", ms=3, label="keep K largest")
    ax.set(
        xlabel="coefficients kept K",
        ylabel="reconstruction RMS error over [-1, 1]",
        title=f"Truncation of {n} orthonormal Legendre coefficients",
        ylim=(1e-4, 1),
    )
    ax.legend()
    ax.grid(alpha=0.3, which="both")
    avg = lambda qs: [q.stored_bits / n for q in qs]  # noqa: E731
    bx.semilogy(avg(uni), [q.recon_rms_error for q in uni], "o-", ms=3, label="same bits for every $c_i$")
    bx.semilogy(avg(var), [q.recon_rms_error for q in var], "s-", ms=3, label="fewer bits for small $|c_i|$")
    # Parseval: with every coefficient off by at most Δ/2, RMS <= sqrt(n / Σw) Δ/2.
    bx.semilogy(
        avg(uni),
        [np.sqrt(n / w.sum()) * q.step[0] / 2 for q in uni],
        "k--",
        lw=0.8,
        label="bound: all errors = Δ/2 (uniform)",
    )
    bx.set(
        xlabel="stored bits per coefficient (incl. one 64-bit scale)",
        ylabel="reconstruction RMS error",
        title="Uniform (midtread) quantisation of the coefficients",
    )
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return save(fig, out, "compression.png")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/fitting", help="output directory (default: out/fitting)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(SEED)
    k = np.arange(1, N + 1, dtype=float)
    g = noisy(k, rng)
    fig_line(out, k, g)
    fig_polynomial(out, k, g)
    fig_cos(out, k, g)
    fig_legendre(out, rng)
    fig_compression(out, rng)
    return 0


if __name__ == "__main__":
    sys.exit(main())
