"""Lossy compression of a coefficient vector: truncation and uniform quantisation.

Seed, chapter 2 "圧縮の手順": fit with as many coefficients as needed for a
(near) zero error, then compress by setting the unimportant coefficients to 0
(:func:`truncate_first`, :func:`truncate_largest`) or, as MP3 and JPEG do, by
giving the less important coefficients fewer quantisation bits
(:func:`quantize` with per-coefficient ``bits``).

Every function returns a :class:`CompressionResult` with the compressed
coefficients and the error, measured on the coefficients and, when the
basis evaluated at the samples (``design``, shape (N, n)) is given, on the
reconstructed function.  For an orthonormal basis on its nodes (weights
included) the two agree: Σ_k w_k r_k² = Σ_i (c_i − c'_i)² (Parseval), so
truncation error is the energy of the dropped coefficients.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeAlias

import numpy as np
import numpy.typing as npt

from ._checks import FloatArray, check_coeffs, check_design, check_finite, check_int, check_weights

#: Most bits per coefficient :func:`quantize` accepts (codes fit a uint32).
MAX_BITS = 32
#: The uniform quantisers :func:`quantize` offers.
MODES = ("midtread", "midrise")
#: Bits :attr:`CompressionResult.stored_bits` counts per kept float coefficient or scale.
FLOAT_BITS = 64


@dataclass(frozen=True)
class CompressionResult:
    """A compressed coefficient vector and its error.

    Attributes
    ----------
    coeffs : (n,) or (n, C) array
        Compressed coefficients (dropped ones are 0; quantised ones are the
        reconstruction levels), same shape as the input.
    coeff_rms_error, coeff_max_error : float
        RMS and max of |c − c'| over all n·C entries.
    recon_rms_error : float or None
        sqrt(Σ_k w_k |F(c − c')|_k² / (C Σ_k w_k)), RMS over samples (weighted) and
        channels, when ``design`` F was given.
    recon_sse : float or None
        Σ_k w_k |F(c − c')|_k² summed over channels (the function-space squared error).
    stored_bits : int
        Storage of the compressed vector: truncation counts FLOAT_BITS per kept
        value (plus an n-bit mask for :func:`truncate_largest`); quantisation
        counts Σ_i bits_i per channel plus FLOAT_BITS per stored scale.
    kept : (n,) bool array or None
        Which coefficients truncation kept.
    codes : integer array or None
        Quantisation codes (see :func:`quantize` for their range), same shape as coeffs.
    bits, step : (n,) arrays or None
        Bits and quantisation step Δ_i per coefficient.
    scale : (n,) array or None
        Quantisation range half-width s_i (codes cover [−s_i, s_i]).

    Examples
    --------
    >>> from prtkit.fitting import truncate_first
    >>> r = truncate_first([3.0, 4.0], 1)
    >>> r.coeffs.tolist(), r.kept.tolist(), r.coeff_max_error, r.stored_bits, r.recon_sse is None
    ([3.0, 0.0], [True, False], 4.0, 64, True)
    """

    coeffs: FloatArray
    coeff_rms_error: float
    coeff_max_error: float
    recon_rms_error: float | None
    recon_sse: float | None
    stored_bits: int
    kept: npt.NDArray[np.bool_] | None = None
    codes: npt.NDArray[np.int64] | None = None
    bits: npt.NDArray[np.int64] | None = None
    step: FloatArray | None = None
    scale: FloatArray | None = None


def _check_design_for(
    design: npt.ArrayLike | None, weights: npt.ArrayLike | None, n: int
) -> tuple[FloatArray, FloatArray | None] | tuple[None, None]:
    if design is None:
        if weights is not None:
            raise ValueError("weights: only meaningful together with design")
        return None, None
    F = check_design(design, "design")
    if F.shape[1] != n:
        raise ValueError(f"design: has {F.shape[1]} columns, expected {n} (one per coefficient)")
    return F, check_weights(weights, F.shape[0], "weights")


def _errors(
    c: FloatArray, c2: FloatArray, F: FloatArray | None, w: FloatArray | None
) -> tuple[float, float, float | None, float | None]:
    """(coeff RMS, coeff max, recon RMS, recon SSE); the last two are None without a design."""
    d = c - c2
    coeff_rms = float(np.sqrt(np.mean(d * d)))
    coeff_max = float(np.abs(d).max())
    if F is None:
        return coeff_rms, coeff_max, None, None
    r = F @ d
    r2 = (r * r).reshape(r.shape[0], -1).sum(axis=1)
    channels = 1 if c.ndim == 1 else c.shape[1]
    wsum = float(r.shape[0]) if w is None else float(w.sum())
    sse = float(r2.sum() if w is None else w @ r2)
    return coeff_rms, coeff_max, float(np.sqrt(sse / (channels * wsum))), sse


def _truncated(
    c: FloatArray, keep: npt.NDArray[np.bool_], F: FloatArray | None, w: FloatArray | None, extra_bits: int
) -> CompressionResult:
    c2 = np.where(keep[:, None], c, 0.0) if c.ndim == 2 else np.where(keep, c, 0.0)
    channels = 1 if c.ndim == 1 else c.shape[1]
    errs = _errors(c, c2, F, w)
    return CompressionResult(c2, *errs, stored_bits=int(keep.sum()) * channels * FLOAT_BITS + extra_bits, kept=keep)


def truncate_first(
    coeffs: npt.ArrayLike, k: int, *, design: npt.ArrayLike | None = None, weights: npt.ArrayLike | None = None
) -> CompressionResult:
    """Keep the first ``k`` coefficients (the low orders), zero the rest.

    The "fix the number of coefficients in advance" compression the seed
    compares to JPEG (SH keeping only the low bands).  ``coeffs`` is (n,) or
    (n, C); 0 <= k <= n.  ``design`` (N, n) and ``weights`` (N,) enable the
    function-space error.

    Examples
    --------
    On an orthonormal basis (here the identity design) the reconstruction error is
    the energy of the dropped coefficients (Parseval): 2^2 + 1^2 = 5.

    >>> import numpy as np
    >>> from prtkit.fitting import truncate_first
    >>> r = truncate_first([4.0, -3.0, 2.0, 1.0], 2, design=np.eye(4))
    >>> r.coeffs.tolist(), r.recon_sse
    ([4.0, -3.0, 0.0, 0.0], 5.0)
    """
    c = check_coeffs(coeffs, "coeffs")
    n = c.shape[0]
    k = check_int(k, "k", 0, n)
    F, w = _check_design_for(design, weights, n)
    keep = np.arange(n) < k
    return _truncated(c, keep, F, w, 0)


def truncate_largest(
    coeffs: npt.ArrayLike,
    k: int,
    *,
    design: npt.ArrayLike | None = None,
    weights: npt.ArrayLike | None = None,
    norms: npt.ArrayLike | None = None,
) -> CompressionResult:
    """Keep the ``k`` coefficients of largest magnitude, zero the rest (non-linear approximation).

    For (n, C) coefficients a row is kept or dropped as a whole, ranked by its
    norm over channels.  ``norms`` (n,) (e.g. an orthogonal family's h_i) ranks
    by the function-space energy h_i c_i² instead of c_i², which is the right
    order for an orthogonal but not orthonormal basis.  Ties keep the lower index.

    Examples
    --------
    The two largest magnitudes stay, wherever they are; the mask costs n bits.

    >>> from prtkit.fitting import truncate_largest
    >>> r = truncate_largest([0.1, -5.0, 0.2, 3.0], 2)
    >>> r.coeffs.tolist(), r.stored_bits  # 2 x 64 bits + a 4-bit mask
    ([0.0, -5.0, 0.0, 3.0], 132)
    """
    c = check_coeffs(coeffs, "coeffs")
    n = c.shape[0]
    k = check_int(k, "k", 0, n)
    F, w = _check_design_for(design, weights, n)
    energy = (c * c).reshape(n, -1).sum(axis=1)
    if norms is not None:
        h = check_finite(norms, "norms", (1,))
        if h.shape[0] != n:
            raise ValueError(f"norms: has length {h.shape[0]}, expected {n}")
        if np.any(h <= 0):
            raise ValueError("norms: must be > 0")
        energy = energy * h
    order = np.argsort(-energy, kind="stable")
    keep = np.zeros(n, dtype=bool)
    keep[order[:k]] = True
    return _truncated(c, keep, F, w, n)


def _check_bits(bits: npt.ArrayLike, n: int) -> npt.NDArray[np.int64]:
    try:
        b = np.asarray(bits)
    except (TypeError, ValueError):
        raise ValueError(f"bits: expected an integer or {n} integers, got {bits!r}") from None
    if b.ndim == 0:
        b = np.full(n, b, dtype=b.dtype)
    if b.ndim != 1 or b.shape[0] != n:
        raise ValueError(f"bits: expected an integer or {n} integers (one per coefficient), got shape {b.shape}")
    if b.dtype == bool or not np.issubdtype(b.dtype, np.integer):
        if np.issubdtype(b.dtype, np.floating) and np.all(np.isfinite(b)) and np.all(b == np.round(b)):
            b = b.astype(int)
        else:
            raise ValueError(f"bits: expected integers, got {np.asarray(bits)!r}")
    if np.any(b < 1) or np.any(b > MAX_BITS):
        bad = int(b[(b < 1) | (b > MAX_BITS)][0])
        raise ValueError(
            f"bits: each must be 1..{MAX_BITS}, got {bad} "
            f"(drop a coefficient with truncate_* or 1 midtread bit instead of 0 bits)"
        )
    return b.astype(np.int64)


def _check_scale(scale: npt.ArrayLike | None, c: FloatArray) -> FloatArray:
    n = c.shape[0]
    if scale is None:
        top = float(np.abs(c).max())
        # An all-zero vector quantises to ±Δ/2 under any range; pick 1 so the step is defined.
        return np.full(n, top if top > 0 else 1.0)
    s = check_finite(scale, "scale", (0, 1))
    if s.ndim == 0:
        s = np.full(n, float(s))
    if s.shape[0] != n:
        raise ValueError(f"scale: has length {s.shape[0]}, expected {n} (one per coefficient) or a scalar")
    if np.any(s <= 0):
        raise ValueError("scale: must be > 0")
    return s


def _check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"mode: unknown quantiser {mode!r}, expected one of {', '.join(MODES)}")
    return mode


def _steps(bits: npt.NDArray[np.int64], s: FloatArray, mode: str) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(step Δ_i, lowest code, highest code) per coefficient for range [−s_i, s_i]."""
    fb = bits.astype(np.float64)  # what 2.0**bits computes in anyway; exact for bits <= MAX_BITS
    levels = 2.0**fb
    if mode == "midrise":
        return 2 * s / levels, np.zeros_like(levels), levels - 1
    # midtread: 2^b − 1 levels q Δ, |q| <= 2^(b−1) − 1, whose cells exactly tile [−s, s].
    top = 2.0 ** (fb - 1) - 1
    return 2 * s / (levels - 1), -top, top


#: Broadcasts a per-coefficient (n,) array against coefficients (n,) or (n, C).
_Col: TypeAlias = Callable[[FloatArray], FloatArray]


def _levels(q: FloatArray | npt.NDArray[np.int64], s: FloatArray, step: FloatArray, mode: str, col: _Col) -> FloatArray:
    if mode == "midrise":
        return -col(s) + (q + 0.5) * col(step)
    return q * col(step)


def dequantize(codes: npt.ArrayLike, bits: npt.ArrayLike, scale: npt.ArrayLike, mode: str = "midtread") -> FloatArray:
    """Reconstruction levels of :func:`quantize` codes q (shape (n,) or (n, C)).

    midtread: q Δ_i with Δ_i = 2 s_i / (2^b_i − 1), q in −(2^(b_i−1) − 1) .. 2^(b_i−1) − 1;
    midrise: −s_i + (q + ½) Δ_i with Δ_i = 2 s_i / 2^b_i, q in 0 .. 2^b_i − 1.

    Examples
    --------
    3 midtread bits over [-1, 1]: step 2 / 7, codes -3 .. 3.

    >>> import numpy as np
    >>> from prtkit.fitting import dequantize
    >>> np.round(dequantize([-3, 0, 2], 3, 1.0), 6).tolist()
    [-0.857143, 0.0, 0.571429]
    >>> np.round(dequantize([0, 3], 2, 1.0, mode="midrise"), 6).tolist()  # cell centres -1 + (q + 1/2) / 2
    [-0.75, 0.75]
    """
    mode = _check_mode(mode)
    q = check_finite(codes, "codes", (1, 2))
    n = q.shape[0]
    b = _check_bits(bits, n)
    s = check_finite(scale, "scale", (0, 1))
    s = np.full(n, float(s)) if s.ndim == 0 else s
    if s.shape[0] != n:
        raise ValueError(f"scale: has length {s.shape[0]}, expected {n}")
    if np.any(s <= 0):
        raise ValueError("scale: must be > 0")
    step, lo, hi = _steps(b, s, mode)
    col: _Col = (lambda v: v[:, None]) if q.ndim == 2 else (lambda v: v)
    if np.any(q < col(lo)) or np.any(q > col(hi)) or np.any(q != np.round(q)):
        raise ValueError(f"codes: must be integers in the {mode} code range for these bits")
    return _levels(q, s, step, mode, col)


def quantize(
    coeffs: npt.ArrayLike,
    bits: npt.ArrayLike,
    scale: npt.ArrayLike | None = None,
    *,
    mode: str = "midtread",
    design: npt.ArrayLike | None = None,
    weights: npt.ArrayLike | None = None,
) -> CompressionResult:
    """Uniform quantisation of each coefficient to ``bits`` bits over [−s_i, s_i].

    Two uniform quantisers (both give |c_i − c'_i| <= Δ_i / 2 for |c_i| <= s_i;
    values outside the range are clamped to the end levels):

    * ``"midtread"`` (default, JPEG/MP3 style): levels q Δ_i, q = −(2^(b−1) − 1) ..
      2^(b−1) − 1 (2^b − 1 levels, one code unused), Δ_i = 2 s_i / (2^b_i − 1).
      Zero is a level, so small or already-dropped coefficients stay exactly 0;
      with b = 1 the only level is 0 (the coefficient is dropped).
    * ``"midrise"``: 2^b cells of width Δ_i = 2 s_i / 2^b_i, each replaced by its
      centre, codes 0 .. 2^b − 1.  Uses every code but cannot represent 0.

    Parameters
    ----------
    coeffs : (n,) or (n, C)
    bits : int or (n,) ints, each 1..MAX_BITS.  Per-coefficient counts give the
        MP3/JPEG scheme: fewer bits for less important coefficients.
    scale : None, float or (n,) floats > 0.  Default: one shared s = max |c|
        (stored once, so it costs FLOAT_BITS).  A per-coefficient array is like
        a JPEG quantisation table (and costs FLOAT_BITS each).
    design, weights : optional (N, n) basis-at-samples and (N,) weights for the
        function-space error.

    Examples
    --------
    Every in-range coefficient comes back within half a step, and the codes
    dequantise to the same levels.

    >>> import numpy as np
    >>> from prtkit.fitting import dequantize, quantize
    >>> c = np.array([0.9, -0.35, 0.02, -1.0])
    >>> r = quantize(c, 4)  # shared scale max |c| = 1, step 2 / 15
    >>> r.codes.tolist(), bool(np.all(np.abs(r.coeffs - c) <= r.step / 2 + 1e-12))
    ([7, -3, 0, -7], True)
    >>> bool(np.allclose(dequantize(r.codes, r.bits, r.scale), r.coeffs)), r.stored_bits  # 4 x 4 bits + 1 scale
    (True, 80)
    """
    mode = _check_mode(mode)
    c = check_coeffs(coeffs, "coeffs")
    n = c.shape[0]
    b = _check_bits(bits, n)
    shared_scale = scale is None or np.ndim(scale) == 0
    s = _check_scale(scale, c)
    F, w = _check_design_for(design, weights, n)
    step, lo, hi = _steps(b, s, mode)
    col: _Col = (lambda v: v[:, None]) if c.ndim == 2 else (lambda v: v)
    if mode == "midrise":
        raw = np.floor((c + col(s)) / col(step))
    else:
        raw = np.round(c / col(step))
    q = np.clip(raw, col(lo), col(hi)).astype(np.int64)
    c2 = _levels(q, s, step, mode, col)
    channels = 1 if c.ndim == 1 else c.shape[1]
    stored = int(b.sum()) * channels + FLOAT_BITS * (1 if shared_scale else n)
    errs = _errors(c, c2, F, w)
    return CompressionResult(c2, *errs, stored_bits=stored, codes=q, bits=b, step=step, scale=s)
