"""Separable BRDF approximation for all-frequency glossy PRT (Liu, Sloan, Shum & Snyder 2004; Wang, Tran &
Luebke 2004; docs/wavelet.md, "Glossy wavelet bakes").

The BRDF times the cosine, in the local frame of a vertex (z the normal), is factored into K terms

    F(wo, wi) = f(wo, wi) max(cos theta_i, 0)  ~=  sum_k g_k(wo) h_k(wi),      k = 1..K

by the SVD of its sampled matrix.  Both sides are sampled on the **paraboloid map** of the upper hemisphere
(Heidrich & Seidel 1998): texel (t, s) of an M x M grid has u = 2(s + 1/2)/M - 1, v = 2(t + 1/2)/M - 1 and,
for u^2 + v^2 < 1, the direction (2u, 2v, 1 - u^2 - v^2) / (1 + u^2 + v^2), solid angle
4 / (1 + u^2 + v^2)^2 (2/M)^2; its inverse is (u, v) = (x, y) / (1 + z).  Chosen over a hemi-cube because
it is one chart: a bilinear lookup has no face seams or corners, the texel solid angles vary only 4:1
(centre to rim; 5.2:1 on a cube), and the map and its inverse are closed forms.  The samples are the
P ~= pi M^2 / 4 texels inside the disk; with W = diag(solid angles) the matrix

    A = W^(1/2) F W^(1/2) = U S V^T

is the operator F in L^2 of the hemisphere, so the rank-K truncation is the best K-term separable
approximation in that norm (Eckart-Young: ||A - A_K||_F^2 = sum_{k > K} s_k^2).  At the samples
h_k = V_k / sqrt(w) (unit L^2 norm) and g_k = s_k U_k / sqrt(w); everywhere else they are their
Nystrom extensions, g_k(wo) = sum_j F(wo, wj) w_j h_k(wj) and h_k(wi) = sum_i g_k(wi') w_i F(wi', wi) / s_k^2,
tabulated on the same M x M map (texels outside the disk at the rim direction) as float32 and read back by
bilinear interpolation.  Signs: each h_k has its largest |value| positive.

Lobes (``parse_separable_lobe``), all F = f cos:

* ``phong:E`` -- prtkit's glossy material (:class:`~prtkit.transfer.material.GlossyMaterial`), the lobe
  (E + 1)/(2 pi) max(R.wi, 0)^E about the reflected view direction R (Sloan 2002's convention: no further
  cosine), so the SH glossy path and this one shade the same material;
* ``blinn:E`` -- the glossy material's Blinn-Phong, its Phong lobe of exponent E/4 about R;
* ``halfway:E`` -- Blinn-Phong on the halfway vector, (E + 8)/(8 pi) max(n.h, 0)^E cos theta_i;
* ``ward:A`` -- isotropic Ward, exp(-tan^2 theta_h / A^2) / (4 pi A^2 sqrt(cos theta_i cos theta_o)) cos theta_i;
* ``merl:FILE`` -- a measured BRDF in the MERL format (:mod:`prtkit.transfer.merl`), its channel mean times
  cos theta_i.

The diffuse part of a material is not factored: a glossy wavelet bake keeps it as one exact row,
h_0 = cos theta_i / pi (:mod:`prtkit.transfer.wavelet_glossy`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from threadpoolctl import threadpool_limits

from ..errors import ParameterError
from .merl import MerlLobe
from .options import DEFAULT_BRDF_TERMS, DEFAULT_RESOLUTION, MAX_BRDF_TERMS, MAX_RESOLUTION

SEPARABLE_LOBES = ("phong", "blinn", "halfway", "ward")


@dataclass(frozen=True)
class Lobe:
    """An analytic BRDF lobe F = f cos in the local frame; ``kind`` one of :data:`SEPARABLE_LOBES`,
    ``param`` its exponent (phong, blinn, halfway) or roughness alpha (ward).

    Examples
    --------
    >>> import numpy as np
    >>> lobe = Lobe("phong", 50.0)
    >>> wo = np.array([[0.6, 0.0, 0.8]]); wi = np.array([[-0.6, 0.0, 0.8]])  # the mirror direction
    >>> round(float(lobe(wo, wi)[0, 0]), 6) == round(51 / (2 * np.pi), 6)
    True
    """

    kind: str
    param: float

    def __post_init__(self) -> None:
        if self.kind not in SEPARABLE_LOBES:
            raise ValueError(f"lobe: expected one of {', '.join(SEPARABLE_LOBES)}, got {self.kind!r}")
        p = float(self.param)
        ok = 0.0 < p <= 1.0 if self.kind == "ward" else 0.0 <= p <= 1e4
        if not ok:
            raise ValueError(f"lobe: parameter {p!r} out of range for {self.kind}")
        object.__setattr__(self, "param", p)

    def __call__(self, wo, wi) -> np.ndarray:
        """F(wo_a, wi_b) (A, B) float64 for local unit directions wo (A, 3), wi (B, 3); 0 where either z <= 0."""
        o = np.asarray(wo, dtype=np.float64)
        i = np.asarray(wi, dtype=np.float64)
        co, ci = o[:, 2:3], i[None, :, 2]
        up = (co > 0) & (ci > 0)
        if self.kind in ("phong", "blinn"):
            e = self.param if self.kind == "phong" else self.param / 4.0
            r = o * np.array([-1.0, -1.0, 1.0])  # the reflection of wo about the normal
            out = (e + 1.0) / (2.0 * math.pi) * np.maximum(r @ i.T, 0.0) ** e
        else:
            h = o[:, None, :] + i[None, :, :]
            h /= np.maximum(np.linalg.norm(h, axis=2, keepdims=True), 1e-300)
            nh = np.clip(h[..., 2], 0.0, 1.0)
            if self.kind == "halfway":
                e = self.param
                out = (e + 8.0) / (8.0 * math.pi) * nh**e * np.maximum(ci, 0.0)
            else:
                a2 = self.param**2
                tan2 = np.divide(1.0 - nh * nh, nh * nh, out=np.full_like(nh, np.inf), where=nh > 0)
                den = 4.0 * math.pi * a2 * np.sqrt(np.maximum(co * ci, 1e-300))
                out = np.exp(-tan2 / a2) / den * np.maximum(ci, 0.0)
        return np.where(up, out, 0.0)

    def to_meta(self) -> dict:
        """The lobe's block in a bake's metadata (``exponent``, or ``alpha`` for ward); :meth:`from_meta` reads it.

        Examples
        --------
        >>> Lobe("ward", 0.2).to_meta(), Lobe.from_meta(Lobe("blinn", 8.0).to_meta())
        ({'lobe': 'ward', 'alpha': 0.2}, Lobe(kind='blinn', param=8.0))
        """
        key = "alpha" if self.kind == "ward" else "exponent"
        return {"lobe": self.kind, key: self.param}

    @classmethod
    def from_meta(cls, meta) -> Lobe:
        """The lobe of a :meth:`to_meta` block; ValueError for any other block.

        Examples
        --------
        >>> Lobe.from_meta({"lobe": "lambert"})
        Traceback (most recent call last):
        ValueError: lobe: expected a separable lobe block, got {'lobe': 'lambert'}
        """
        if not isinstance(meta, dict) or meta.get("lobe") not in SEPARABLE_LOBES:
            raise ValueError(f"lobe: expected a separable lobe block, got {meta!r}")
        key = "alpha" if meta["lobe"] == "ward" else "exponent"
        return cls(str(meta["lobe"]), float(meta[key]))


def parse_separable_lobe(text: str) -> Lobe | MerlLobe:
    """``phong:E``, ``blinn:E``, ``halfway:E`` or ``ward:ALPHA`` -> :class:`Lobe`, ``merl:FILE`` -> the measured
    BRDF of a MERL ``.binary`` file (:class:`~prtkit.transfer.merl.MerlLobe`, read now: a bad file is an
    InputError naming it); else ParameterError (``lobe``).

    Examples
    --------
    >>> parse_separable_lobe("phong:50"), parse_separable_lobe(" ward : 0.2 ").param
    (Lobe(kind='phong', param=50.0), 0.2)
    """
    head, _, tail = (text or "").partition(":")
    if head.strip().lower() == "merl":
        if not tail:
            raise ParameterError("lobe", "merl: expected merl:FILE, a MERL .binary BRDF")
        return MerlLobe.read(tail)
    m = re.fullmatch(r"\s*([A-Za-z]+)\s*:\s*([^\s]+)\s*", text or "")
    try:
        return Lobe(m.group(1).lower(), float(m.group(2)))  # type: ignore[union-attr]
    except (AttributeError, ValueError):
        raise ParameterError(
            "lobe", f"expected phong:E, blinn:E, halfway:E (E in 0..10000) or ward:ALPHA (0 < ALPHA <= 1), got {text!r}"
        ) from None


def paraboloid_grid(resolution: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The M x M paraboloid map: directions (M, M, 3) of every texel (outside the disk: just inside the rim),
    midpoint solid angles (M, M) (0 outside; just inside the rim) and the inside mask (M, M).

    Examples
    --------
    >>> d, w, inside = paraboloid_grid(32)
    >>> int(inside.sum()), round(float(w.sum() / (2 * np.pi)), 3)
    (812, 1.005)
    """
    m = _check_resolution(resolution)
    c = (np.arange(m) + 0.5) / m * 2.0 - 1.0
    u, v = np.meshgrid(c, c, indexing="xy")
    r2 = u * u + v * v
    inside = r2 < 1.0
    rim = 1.0 - 0.5 / m  # outside the disk: the direction just inside the rim (z > 0, so lobes are defined)
    scale = np.where(inside, 1.0, rim / np.sqrt(np.maximum(r2, 1e-300)))
    u, v = u * scale, v * scale
    r2 = u * u + v * v
    d = np.stack([2 * u, 2 * v, 1 - r2], -1) / (1 + r2)[..., None]
    w = np.where(inside, 4.0 / (1 + r2) ** 2 * (2.0 / m) ** 2, 0.0)
    return d, w, inside


def sample_matrix(lobe: Lobe | MerlLobe, resolution: int = DEFAULT_RESOLUTION) -> np.ndarray:
    """A = W^(1/2) F W^(1/2) (P, P) at the P paraboloid samples (wo rows, wi columns; module docstring).

    Phong of exponent 0 is F = cos theta_i / (2 pi), a function of wi alone: A has rank 1.

    >>> a = sample_matrix(Lobe("phong", 0.0), 8)
    >>> a.shape[0] == a.shape[1], int(np.linalg.matrix_rank(a, tol=1e-9))
    (True, 1)
    """
    d, w, inside = paraboloid_grid(resolution)
    s, sw = d[inside], np.sqrt(w[inside])
    return sw[:, None] * lobe(s, s) * sw[None, :]


@dataclass(frozen=True)
class SeparableBRDF:
    """F(wo, wi) ~= sum_k g_k(wo) h_k(wi) (module docstring): view tables g (K, M, M) and light tables h
    (K, M, M) float32 on the paraboloid map, ``sigma`` every singular value of A (descending, float64)."""

    view_table: np.ndarray
    light_table: np.ndarray
    sigma: np.ndarray

    def __post_init__(self) -> None:
        g, h, s = self.view_table, self.light_table, self.sigma
        if g.ndim != 3 or g.shape != h.shape or g.shape[1] != g.shape[2] or not 1 <= g.shape[0] <= MAX_BRDF_TERMS:
            raise ValueError(f"brdf tables: expected two (K, M, M) arrays, got {g.shape} and {h.shape}")
        if s.ndim != 1 or s.shape[0] < g.shape[0] or np.any(np.diff(s) > 0) or np.any(s < 0):
            raise ValueError("brdf sigma: expected at least K non-negative singular values, descending")
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(h)) and np.all(np.isfinite(s))):
            raise ValueError("brdf tables: NaN or Inf")

    @property
    def terms(self) -> int:
        """K, the number of kept terms (g_k, h_k pairs).

        Examples
        --------
        >>> SeparableBRDF(np.ones((2, 4, 4)), np.ones((2, 4, 4)), np.array([2.0, 1.0, 0.5])).terms
        2
        """
        return int(self.view_table.shape[0])

    @property
    def resolution(self) -> int:
        """M, the side of the paraboloid tables in texels.

        Examples
        --------
        >>> SeparableBRDF(np.ones((2, 8, 8)), np.ones((2, 8, 8)), np.array([2.0, 1.0])).resolution
        8
        """
        return int(self.view_table.shape[1])

    def frobenius_error(self, k: int | None = None) -> float:
        """Relative Frobenius error of the rank-k truncation, sqrt(sum_{j > k} s_j^2 / sum_j s_j^2).

        >>> b = SeparableBRDF(np.ones((1, 4, 4)), np.ones((1, 4, 4)), np.array([4.0, 3.0]))
        >>> b.terms, b.resolution, b.frobenius_error(), b.frobenius_error(2)  # sqrt(3^2 / (4^2 + 3^2))
        (1, 4, 0.6, 0.0)
        """
        s2 = self.sigma**2
        k = self.terms if k is None else int(k)
        return float(math.sqrt(max(0.0, s2[k:].sum()) / max(s2.sum(), 1e-300)))

    @cached_property
    def _texels(self) -> tuple[np.ndarray, np.ndarray]:
        """Both tables as (M^2, K) float64, the layout :func:`lookup` gathers from (built once)."""
        k, m = self.terms, self.resolution
        g = np.ascontiguousarray(self.view_table.reshape(k, m * m).T, dtype=np.float64)
        return g, np.ascontiguousarray(self.light_table.reshape(k, m * m).T, dtype=np.float64)

    @property
    def light_texels(self) -> np.ndarray:
        """The light table h as (M^2, K) float64, row y M + x: what :meth:`light` interpolates (built once).

        >>> SeparableBRDF(np.ones((2, 4, 4)), np.full((2, 4, 4), 2.0), np.array([1.0, 0.5])).light_texels.shape
        (16, 2)
        """
        return self._texels[1]

    def view(self, wo) -> np.ndarray:
        """g_k(wo) (A, K) float64 at local directions (A, 3); below the horizon the rim's value.

        >>> b = SeparableBRDF(np.full((1, 4, 4), 3.0), np.ones((1, 4, 4)), np.array([1.0]))
        >>> b.view([[0.0, 0.0, 1.0], [0.0, 0.6, -0.8]]).tolist()  # constant, below the horizon too
        [[3.0], [3.0]]
        """
        return lookup(self.view_table, wo, self._texels[0])

    def light(self, wi) -> np.ndarray:
        """h_k(wi) (A, K) float64 at local directions (A, 3); 0 for z <= 0.

        >>> b = SeparableBRDF(np.ones((1, 4, 4)), np.full((1, 4, 4), 2.0), np.array([1.0]))
        >>> b.light([[0.0, 0.0, 1.0], [0.0, 0.6, -0.8]]).tolist()
        [[2.0], [0.0]]
        """
        d = np.asarray(wi, dtype=np.float64)
        return np.where(d[:, 2:3] > 0, lookup(self.light_table, d, self._texels[1]), 0.0)

    def evaluate(self, wo, wi, k: int | None = None) -> np.ndarray:
        """The rank-k approximation sum_{j<k} g_j(wo_a) h_j(wi_b) (A, B) (default k = K).

        >>> b = SeparableBRDF(np.full((1, 4, 4), 3.0), np.full((1, 4, 4), 2.0), np.array([1.0]))
        >>> b.evaluate([[0.0, 0.0, 1.0]], [[0.6, 0.0, 0.8], [0.0, 0.0, -1.0]]).tolist()  # g h, 0 below the horizon
        [[6.0, 0.0]]
        """
        k = self.terms if k is None else int(k)
        return self.view(wo)[:, :k] @ self.light(wi)[:, :k].T


def factor_brdf(
    lobe: Lobe | MerlLobe, terms: int = DEFAULT_BRDF_TERMS, resolution: int = DEFAULT_RESOLUTION
) -> SeparableBRDF:
    """The K-term separable approximation of ``lobe`` on the M x M paraboloid map (module docstring).

    Examples
    --------
    The error falls with K and is the SVD's tail (Eckart-Young).

    >>> b = factor_brdf(Lobe("phong", 8.0), terms=4, resolution=16)
    >>> b.view_table.shape, [round(b.frobenius_error(k), 3) for k in (1, 2, 4)]
    ((4, 16, 16), [0.897, 0.817, 0.667])

    An analytic lobe's factors are kept for the process (its SVD runs once); each call gets its own copy.
    """
    k, m = _check_terms(terms), _check_resolution(resolution)  # checked before the look-up: 16.0 is not 16
    key = (lobe, k, m) if isinstance(lobe, Lobe) else None
    b = _FACTORED.get(key) if key is not None else None
    if b is None:
        b = _factor(lobe, k, m)
        if key is not None and len(_FACTORED) < 64:
            _FACTORED[key] = b
    return SeparableBRDF(b.view_table.copy(), b.light_table.copy(), b.sigma.copy())


_FACTORED: dict = {}  # (lobe, K, M) -> an analytic lobe's factors (a few tens of kB each), by factor_brdf


def clear_factor_cache() -> None:
    """Forget the analytic lobes' factors :func:`factor_brdf` keeps (the next call runs the SVD again)."""
    _FACTORED.clear()


def _factor(lobe: Lobe | MerlLobe, k: int, resolution: int) -> SeparableBRDF:
    d, w, inside = paraboloid_grid(resolution)
    s_dir, s_w = d[inside], w[inside]
    sw = np.sqrt(s_w)
    if k > s_dir.shape[0]:
        raise ParameterError("brdf_terms", f"at most {s_dir.shape[0]} at resolution {resolution}, got {k}")
    f = lobe(s_dir, s_dir)
    with threadpool_limits(1):  # one LAPACK thread: the factors do not depend on the machine's core count
        u, sigma, vt = np.linalg.svd(sw[:, None] * f * sw[None, :])
    v = vt[:k].T  # (P, K)
    flip = np.where(v[np.argmax(np.abs(v), axis=0), np.arange(k)] < 0, -1.0, 1.0)
    h_s = v * flip / sw[:, None]  # h_k at the samples, unit L^2 norm
    g_s = u[:, :k] * flip * sigma[:k] / sw[:, None]
    flat = d.reshape(-1, 3)
    # Nystrom extension to every texel of the map (equal to the SVD's factors at the samples).
    g_t = lobe(flat, s_dir) @ (s_w[:, None] * h_s)
    s2 = np.where(sigma[:k] > 0, sigma[:k] ** 2, 1.0)
    h_t = lobe(s_dir, flat).T @ (s_w[:, None] * g_s) / s2
    m = d.shape[0]
    g_t = settled(g_t.T.reshape(k, m, m)).astype(np.float32)
    h_t = settled(h_t.T.reshape(k, m, m)).astype(np.float32)
    return SeparableBRDF(g_t, h_t, settled(sigma))


#: Bits kept of the factors (relative to each array's largest power of two): LAPACK and BLAS round their
#: last bits by the CPU's kernels (AVX2 or AVX-512), about 1e-15 relative; a grid of 2^-20 makes a bake's
#: bytes the same on any CPU unless a value lies within that of a grid point's midpoint (~1e-9 per value).
SETTLE_BITS = 20


def settled(x: np.ndarray) -> np.ndarray:
    """``x`` (float64) rounded to a grid of 2**-SETTLE_BITS of its largest power of two: the same numbers
    whichever CPU's kernels computed its last bits.

    >>> settled(np.array([1.0 + 1e-15, 0.25])).tolist()
    [1.0, 0.25]
    """
    a = np.asarray(x, dtype=np.float64)
    top = float(np.max(np.abs(a))) if a.size else 0.0
    if top == 0.0 or not np.isfinite(top):
        return a
    step = 2.0 ** (math.ceil(math.log2(top)) - SETTLE_BITS)
    return np.round(a / step) * step


def lookup(table: np.ndarray, dirs, texels: np.ndarray | None = None) -> np.ndarray:
    """Bilinear lookup of a (K, M, M) paraboloid table at local directions (A, 3) -> (A, K) float64.

    Elementwise in a fixed order (no BLAS), so a direction's value depends on it alone.  ``texels``: the
    table as (M^2, K) float64 when the caller has it.

    A table that is constant per term is looked up as that constant anywhere:

    >>> table = np.stack([np.full((4, 4), 2.0), np.full((4, 4), -1.0)])
    >>> lookup(table, [[0.0, 0.0, 1.0], [0.6, 0.0, 0.8]]).tolist()
    [[2.0, -1.0], [2.0, -1.0]]
    """
    t = np.asarray(table)
    k, m = t.shape[0], t.shape[1]
    d = np.asarray(dirs, dtype=np.float64)
    z = np.maximum(d[:, 2], 0.0)
    u, v = d[:, 0] / (1.0 + z), d[:, 1] / (1.0 + z)
    r = np.sqrt(u * u + v * v)
    s = np.where(r > 1.0, 1.0 / np.maximum(r, 1e-300), 1.0)
    x = np.clip(((u * s) + 1.0) * (0.5 * m) - 0.5, 0.0, m - 1.0)
    y = np.clip(((v * s) + 1.0) * (0.5 * m) - 0.5, 0.0, m - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), m - 2) if m > 1 else np.zeros(x.shape, np.int64)
    y0 = np.minimum(np.floor(y).astype(np.int64), m - 2) if m > 1 else np.zeros(y.shape, np.int64)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x1, y1 = np.minimum(x0 + 1, m - 1), np.minimum(y0 + 1, m - 1)
    tt = t.reshape(k, m * m).T.astype(np.float64) if texels is None else texels  # (M^2, K)
    a, b = tt[y0 * m + x0], tt[y0 * m + x1]
    c, e = tt[y1 * m + x0], tt[y1 * m + x1]
    return (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (c * (1.0 - fx) + e * fx) * fy


def _check_terms(terms) -> int:
    if isinstance(terms, bool) or not isinstance(terms, (int, np.integer)) or not 1 <= terms <= MAX_BRDF_TERMS:
        raise ParameterError("brdf_terms", f"expected an integer in 1..{MAX_BRDF_TERMS}, got {terms!r}")
    return int(terms)


def _check_resolution(r) -> int:
    if isinstance(r, bool) or not isinstance(r, (int, np.integer)) or not 4 <= r <= MAX_RESOLUTION:
        raise ParameterError("brdf_resolution", f"expected an integer in 4..{MAX_RESOLUTION}, got {r!r}")
    return int(r)


__all__ = ["DEFAULT_BRDF_TERMS", "DEFAULT_RESOLUTION", "MAX_BRDF_TERMS", "MAX_RESOLUTION", "SEPARABLE_LOBES", "Lobe"]
__all__ += ["SeparableBRDF", "clear_factor_cache", "factor_brdf", "lookup", "paraboloid_grid"]
__all__ += ["parse_separable_lobe", "sample_matrix"]
