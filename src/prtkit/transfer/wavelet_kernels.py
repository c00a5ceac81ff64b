"""Compiled loops of the wavelet bakes (numba, GIL released; loaded by :mod:`.trace_kernels`).

The same bits as the numpy code of :mod:`prtkit.transfer.wavelet_glossy` and :mod:`prtkit.transfer.wavelet`
(the tests compare the two):

* :func:`_glossy_rays` -- a block's hashed strata (splitmix64 of (seed, vertex, index), as
  ``_hash_uniform``), their global directions (:func:`prtkit.wavelet.face_directions`), the local ones
  (:func:`prtkit.transfer.tangent_frames.to_local`), and the rays of those above the tangent plane, in the
  numpy path's order (vertex, face, row, column);
* :func:`_glossy_rows` -- the R = K (+1) texel sums of a block, each stratum's solid angle times
  cos / pi (the diffuse row) or h_k (the bilinear :func:`prtkit.transfer.separable_brdf.lookup`), added in
  the strata's order as ``np.bincount`` adds them.  Occluded strata add nothing: bincount adds their 0.0
  (or -0.0), which leaves every partial sum's bits as they are;
* :func:`_wavelet_rays`, :func:`_wavelet_geo`, :func:`_unshadowed` -- the diffuse bake's strata, rays and
  per-texel visible fractions, and the unshadowed texel integrals, in the fixed orders of
  :mod:`prtkit.transfer.wavelet`'s numpy code;
* :func:`_encode` -- a row's Haar transform, quantisation and non-zeros (``cube_to_wavelet``,
  ``quantize``, ``np.nonzero``).

Each is written as plain Python over scalars for :func:`compile_kernels` to jit.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_VERTEX = np.uint64(0xD1B54A32D192ED03)
_MIX2 = np.uint64(0x94D049BB133111EB)
_SALT = np.uint64(0x5741_5647)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_UNIT = 1.0 / (1 << 53)


def seed_key(seed: int) -> np.uint64:
    """The seed's part of the strata hash, seed * 0x9E3779B97F4A7C15 mod 2**64 (``_glossy_rays``' ``s0``).

    >>> int(seed_key(1)) == 0x9E3779B97F4A7C15
    True
    """
    with np.errstate(over="ignore"):
        return np.uint64(seed) * _GOLDEN


def _face_plane(f, n0, n1, n2):
    """n.g over face f as c0 + ca a + cb b (g = _face_vector(f, a, b) is linear in a and b), each dot product
    summed (n0 x + n1 y) + n2 z: the bounds the ray makers skip rows and texels below the plane with."""
    x0, y0, z0 = _face_vector(f, 0.0, 0.0)
    xa, ya, za = _face_vector(f, 1.0, 0.0)
    xb, yb, zb = _face_vector(f, 0.0, 1.0)
    c0 = (n0 * x0 + n1 * y0) + n2 * z0
    return c0, ((n0 * xa + n1 * ya) + n2 * za) - c0, ((n0 * xb + n1 * yb) + n2 * zb) - c0


def _glossy_rays(s0, lo, hi, m, centres, frames, origins, o_out, d_out, loc_out, index_out):
    """Fill the rays of the lit strata of vertices lo..hi; returns how many.  index_out: the stratum's
    (vertex - lo) 6 M^2 + (face M + row) M + column; s0: :func:`seed_key`."""
    per = 6 * m * m
    scale = 2.0 / m
    count = 0
    for v in range(lo, hi):
        z0 = s0 + np.uint64(v) * _VERTEX
        f00, f01, f02 = frames[v, 0, 0], frames[v, 0, 1], frames[v, 0, 2]
        f10, f11, f12 = frames[v, 1, 0], frames[v, 1, 1], frames[v, 1, 2]
        f20, f21, f22 = frames[v, 2, 0], frames[v, 2, 1], frames[v, 2, 2]
        for f in range(6):
            # n.g is linear in the face coordinates: c0 + ca a + cb b (face_vector's entries are +-1, +-a, +-b)
            c0, ca, cb = _face_plane(f, f20, f21, f22)
            ca = abs(ca)
            for i in range(m):
                if c0 + cb * centres[i] + abs(cb) * _ROW_HALF * scale + ca * _FACE_HALF < _ROW_BELOW:
                    continue  # every stratum of the row fails the test below: none is written, none hashed
                for j in range(m):
                    s = (f * m + i) * m + j
                    a = b = 0.0
                    for h in range(2):  # wavelet_glossy._hash_uniform at indices s (a) and 6 M^2 + s (b)
                        z = (z0 + np.uint64(s + h * per) * _MIX2) + _SALT
                        z = (z ^ (z >> _S30)) * _MIX1
                        z = (z ^ (z >> _S27)) * _MIX2
                        z = z ^ (z >> _S31)
                        jit = (np.float64(np.int64(z >> _S11)) * _UNIT - 0.5) * scale  # < 2**53: exact
                        if h == 0:
                            a = centres[j] + jit
                        else:
                            b = centres[i] + jit
                    x, y, z = _face_vector(f, a, b)
                    if (f20 * x + f21 * y) + f22 * z < _SURELY_BELOW:
                        continue
                    norm = math.sqrt((x * x + y * y) + z * z)  # face_directions' np.linalg.norm
                    x, y, z = x / norm, y / norm, z / norm
                    lz = (f20 * x + f21 * y) + f22 * z
                    if lz > 0:
                        loc_out[count, 0] = (f00 * x + f01 * y) + f02 * z
                        loc_out[count, 1] = (f10 * x + f11 * y) + f12 * z
                        loc_out[count, 2] = lz
                        d_out[count, 0] = x
                        d_out[count, 1] = y
                        d_out[count, 2] = z
                        o_out[count, 0] = origins[v, 0]
                        o_out[count, 1] = origins[v, 1]
                        o_out[count, 2] = origins[v, 2]
                        index_out[count] = (v - lo) * per + s
                        count += 1
    return count


def _glossy_rows(count, index, loc, occluded, omega, texels, res, m, sub, n, d0, terms, rows):
    """Add the lit strata 0..count into rows (vb R 6 N^2) float64, zeroed by the caller."""
    per = 6 * m * m
    bins = 6 * n * n
    r_rows = terms + d0
    half = 0.5 * res
    top = res - 1.0
    inv_pi = 1.0 / math.pi
    # Per stratum of a vertex: its texel and solid angle, so the loop below divides no integers (a 64-bit
    # division costs more than the rest of a stratum's index arithmetic); the vertex is found again only
    # when the index leaves the current one's range.
    texel_of = np.empty(per, np.int64)
    omega_of = np.empty(per)
    for f in range(6):
        for i in range(m):
            for j in range(m):
                texel_of[(f * m + i) * m + j] = (f * n + i // sub) * n + j // sub
                omega_of[(f * m + i) * m + j] = omega[i, j]
    first, end, row0 = 0, 0, 0
    for t in range(count):
        if occluded[t]:
            continue
        s = index[t]
        if s < first or s >= end:
            v = s // per
            first, end, row0 = v * per, v * per + per, v * (r_rows * bins)
        rem = s - first
        w = omega_of[rem]
        base = row0 + texel_of[rem]
        lx, ly, lz = loc[t, 0], loc[t, 1], loc[t, 2]
        if d0:
            rows[base] += w * (lz * inv_pi)
        # lookup(): the paraboloid texel and its bilinear weights
        zz = max(lz, 0.0)
        u, vv = lx / (1.0 + zz), ly / (1.0 + zz)
        r = math.sqrt(u * u + vv * vv)
        sc = 1.0 / max(r, 1e-300) if r > 1.0 else 1.0
        x = min(max(((u * sc) + 1.0) * half - 0.5, 0.0), top)
        y = min(max(((vv * sc) + 1.0) * half - 0.5, 0.0), top)
        x0 = min(int(math.floor(x)), res - 2) if res > 1 else 0
        y0 = min(int(math.floor(y)), res - 2) if res > 1 else 0
        fx, fy = x - x0, y - y0
        x1, y1 = min(x0 + 1, res - 1), min(y0 + 1, res - 1)
        ta, tb, tc, te = y0 * res + x0, y0 * res + x1, y1 * res + x0, y1 * res + x1
        for k in range(terms):
            h = (texels[ta, k] * (1.0 - fx) + texels[tb, k] * fx) * (1.0 - fy) + (
                texels[tc, k] * (1.0 - fx) + texels[te, k] * fx
            ) * fy
            rows[base + (d0 + k) * bins] += h * w


def _face_vector(f, a, b):
    # face_gl_vectors, then the x flip (GL lookup vector -> glTF direction): |g| >= 1, its largest entry is +-1
    if f == 0:
        return -1.0, -b, -a
    if f == 1:
        return 1.0, -b, a
    if f == 2:
        return -a, 1.0, b
    if f == 3:
        return -a, -1.0, -b
    if f == 4:
        return -a, -b, 1.0
    return a, -b, -1.0


#: n.g below this (g unnormalised, |g| >= 1) is below the horizon whatever the rounding (~1e-15) of the
#: normalised n.w: such strata skip the square root and divisions of face_directions' normalisation.
_SURELY_BELOW = -1e-9
#: A row of strata is skipped when a bound of n.g over it is below this: far enough under _SURELY_BELOW that
#: the bound's own rounding (~1e-15) and that of each stratum's n.g cannot bring one of them back above it.
_ROW_BELOW = _SURELY_BELOW - 1e-6
#: Half the row's extent in b, in jitter steps (2 / M), and half a face's extent in a, both with a margin
#: (a = centre + jitter lies in [-1, 1] and b within half a step of the row's centre, up to rounding).
_ROW_HALF, _FACE_HALF = 0.5 + 1e-9, 1.0 + 1e-9
#: The four bounds, for the C loop that makes the glossy strata too (geometry/embree_rays.c).
STRATA_BOUNDS = (_SURELY_BELOW, _ROW_BELOW, _ROW_HALF, _FACE_HALF)
#: Vertices whose jitter uniforms the diffuse bake draws at once (trace_block): 2 x 6 M^2 doubles each.
_CHUNK = 4


def _wavelet_rays(
    uniforms, lo, hi, m, centres, normals, origins, omega, n, sub, den, cw_out, texel_out, o_out, d_out, t0
):
    """The diffuse wavelet bake's strata of vertices lo..hi (jitter uniforms (2, vb, 6, M, M)): the rays of
    the lit ones (cos > 0) in stratum order, each with its c Omega and texel (t0 + w 6 N^2 + texel); the c
    Omega added into den (vb 6 N^2,; zeroed by the caller) row by row, column by column: _trace_block's
    pooling order, whose other terms (cos <= 0) are +0.0.  A row of strata that a bound of n.g puts wholly
    below the plane (as in ``_glossy_rays``) is skipped whole.  Returns how many rays."""
    scale = 2.0 / m
    count = 0
    for v in range(lo, hi):
        w = v - lo
        n0, n1, n2 = normals[v, 0], normals[v, 1], normals[v, 2]
        for f in range(6):
            c0, ca, cb = _face_plane(f, n0, n1, n2)
            ca = abs(ca)
            for i in range(m):
                if c0 + cb * centres[i] + abs(cb) * _ROW_HALF * scale + ca * _FACE_HALF < _ROW_BELOW:
                    continue  # every stratum's n.g is below _SURELY_BELOW: the test below would skip it
                row = ((w * 6 + f) * n + i // sub) * n
                for j in range(m):
                    a = centres[j] + (uniforms[0, w, f, i, j] - 0.5) * scale
                    b = centres[i] + (uniforms[1, w, f, i, j] - 0.5) * scale
                    x, y, z = _face_vector(f, a, b)
                    if (x * n0 + y * n1) + z * n2 < _SURELY_BELOW:
                        continue
                    norm = math.sqrt((x * x + y * y) + z * z)
                    x, y, z = x / norm, y / norm, z / norm
                    c = (x * n0 + y * n1) + z * n2
                    if c > 0:
                        cw = c * omega[i, j]
                        t = row + j // sub
                        den[t] += cw
                        cw_out[count], texel_out[count] = cw, t0 + t
                        d_out[count, 0], d_out[count, 1], d_out[count, 2] = x, y, z
                        o_out[count, 0], o_out[count, 1], o_out[count, 2] = origins[v, 0], origins[v, 1], origins[v, 2]
                        count += 1
    return count


def _wavelet_geo(count, texel, cw, occluded, den, unsh, num, geo):
    """Per texel of a block (all (vb 6 N^2,)): (U_p / den) num, U_p where no stratum is lit (_trace_block's);
    num (zeroed by the caller) the unoccluded rays' c Omega added in ray order, the strata's."""
    for p in range(count):
        if not occluded[p]:
            num[texel[p]] += cw[p]
    for k in range(num.shape[0]):
        u, d = unsh[k], den[k]
        geo[k] = (u / d) * num[k] if d > 0 else u


def _unshadowed(normals, dirs, weights, n, out):
    """out (V, 6 N^2): sum over each texel's S sub-directions dirs (6 N^2, S, 3) of max(n.d, 0) w, in order.

    A texel wholly below the tangent plane adds only +0.0 terms: it is set to 0.0 without them when a bound of
    n.g over its face rectangle (n.g linear in the face coordinates, as in ``_glossy_rays``) is below
    :data:`_ROW_BELOW` -- about half the texels, the same bits."""
    step = 2.0 / n
    for v in range(normals.shape[0]):
        n0, n1, n2 = normals[v, 0], normals[v, 1], normals[v, 2]
        for f in range(6):
            c0, ca, cb = _face_plane(f, n0, n1, n2)
            for ti in range(n):
                b0 = ti * step - 1.0
                top_b = max(cb * b0, cb * (b0 + step))
                for tj in range(n):
                    a0 = tj * step - 1.0
                    t = (f * n + ti) * n + tj
                    if c0 + max(ca * a0, ca * (a0 + step)) + top_b < _ROW_BELOW:
                        out[v, t] = 0.0
                        continue
                    acc = 0.0
                    for k in range(dirs.shape[1]):
                        c = (n0 * dirs[t, k, 0] + n1 * dirs[t, k, 1]) + n2 * dirs[t, k, 2]
                        acc += max(c, 0.0) * weights[t, k]
                    out[v, t] = acc


def _encode(x, n, qmax, row0, rows_out, cols_out, vals_out, steps_out):
    """Haar-transform each row of x (R, 6 N^2) per face in place (forward_haar's operations), quantise it
    (quantize: qmax 0 for float32) and write its non-zeros in np.nonzero's order, row numbers from row0
    (int32, as a SparseTransfer keeps them); returns how many."""
    nn = n * n
    tmp = np.empty(nn)
    qrow = np.empty(6 * nn)
    count = 0
    for r in range(x.shape[0]):
        for f in range(6):
            o = f * nn
            m = n
            while m > 1:
                h = m // 2
                for p in range(m):
                    for q in range(m):
                        tmp[p * m + q] = x[r, o + p * n + q]
                for p in range(h):
                    for q in range(h):
                        k = 2 * p * m + 2 * q
                        a, b, c, d = tmp[k], tmp[k + 1], tmp[k + m], tmp[k + m + 1]
                        s, t = a + b, a - b
                        u, v = c + d, c - d
                        x[r, o + p * n + q] = 0.5 * (s + u)
                        x[r, o + p * n + h + q] = 0.5 * (t + v)
                        x[r, o + (h + p) * n + q] = 0.5 * (s - u)
                        x[r, o + (h + p) * n + h + q] = 0.5 * (t - v)
                m = h
        row = r + row0
        if qmax == 0:  # 32 bits: float32 values, step 1
            steps_out[r] = 1.0
            for c in range(6 * nn):
                val = np.float32(x[r, c])
                if val != 0:
                    rows_out[count], cols_out[count], vals_out[count] = row, c, val
                    count += 1
            continue
        peak = 0.0
        for c in range(6 * nn):
            peak = max(peak, abs(x[r, c]))
        step = peak / qmax
        safe = step if step > 0 else 1.0
        steps_out[r] = step
        # Two passes: the quantisation alone is a loop LLVM can vectorise (the same operations, lane by lane).
        for c in range(6 * nn):
            qrow[c] = min(max(np.rint(x[r, c] / safe), -qmax), qmax)
        for c in range(6 * nn):
            if qrow[c] != 0:
                rows_out[count], cols_out[count], vals_out[count] = row, c, qrow[c]
                count += 1
    return count


def trace_block(kern: dict, scene, origins, normals, strata, lo: int, hi: int, tfar, bufs, unsh):
    """The shadowed diffuse wavelet block of vertices lo..hi by the compiled loops: (geo (vb, 6 N^2), rays
    cast), the bits of ``wavelet._trace_block`` without hits.  strata: its ``_Strata``; unsh: the block's
    :func:`prtkit.transfer.wavelet.unshadowed_cubes`; bufs: a ``threading.local`` whose arrays are reused.
    The uniforms (2, vb, 6, M, M) are drawn :data:`_CHUNK` vertices at a time from two copies of the block's
    generator, the second advanced to the second half: the same numbers, in a chunk the core's cache keeps."""
    vb, m, n = hi - lo, strata.m, strata.n
    cap, t, ck = vb * 6 * m * m, vb * 6 * n * n, min(vb, _CHUNK)
    buf = getattr(bufs, "arrays", None)
    if buf is None or buf[0].shape[0] < cap or buf[3].shape[1] < ck:  # reused: fresh arrays fault every 4 kB
        buf = bufs.arrays = (
            np.empty(cap), np.empty((cap, 3), np.float32), np.empty((cap, 3), np.float32),
            np.empty((2, ck, 6, m, m)), np.empty(cap, np.int32), np.empty(t), np.empty(t),
        )  # fmt: skip
    cw, o, d, uni, texel, den, num = buf
    den[:t], num[:t] = 0.0, 0.0
    first = strata.generator(lo)
    pcg = np.random.PCG64()  # default_rng's bit generator: one 64-bit draw per double, so advance(cap) skips cap
    pcg.state = first.bit_generator.state
    second = np.random.Generator(pcg.advance(cap))
    cnt = 0
    for c0 in range(lo, hi, ck):
        c1 = min(c0 + ck, hi)
        u = uni[:, : c1 - c0]
        first.random(out=u[0])
        second.random(out=u[1])
        nn6 = (c0 - lo) * 6 * n * n
        cnt += kern["wavelet_rays"](
            u, c0, c1, m, strata.centres, normals, origins, strata.omega, n, strata.sub,
            den[nn6 : nn6 + (c1 - c0) * 6 * n * n], cw[cnt:], texel[cnt:], o[cnt:], d[cnt:], nn6,
        )  # fmt: skip
    hit = scene.occluded(o[:cnt], d[:cnt], tfar)
    geo = np.empty((vb, 6 * n * n))
    kern["wavelet_geo"](cnt, texel, cw, hit, den[:t], unsh.reshape(-1), num[:t], geo.reshape(-1))
    return geo, cnt


def encode_rows(kern: dict, x: np.ndarray, size: int, bits: int, row0: int, bufs=None, compact: bool = False):
    """Pixel-domain rows x (R, 6 N^2) float64 (overwritten) -> ((rows + row0, cols, q), steps): the bits of
    ``cube_to_wavelet``, ``quantize`` and ``np.nonzero`` one after the other; rows int32 (a SparseTransfer's
    row index), cols int64 (``compact``: the narrowest of int16 / int32 that holds 6 N^2, what the bakes keep
    until :func:`sparse_rows`: their parts' new pages cost more than the loop).  bufs: a ``threading.local``
    whose scratch arrays are reused (fresh ones cost a page fault per 4 kB each block); parts are copies."""
    from ..wavelet import value_dtype

    r, width = x.shape
    cap, dt = r * width, value_dtype(bits)
    ct = np.dtype(np.int64 if not compact else np.int16 if width <= 1 << 15 else np.int32)
    scratch = None if bufs is None else getattr(bufs, "encode", None)
    if scratch is None or scratch[0].shape[0] < cap or scratch[1].dtype != ct or scratch[2].dtype != dt:
        scratch = (np.empty(cap, np.int32), np.empty(cap, ct), np.empty(cap, dt))
        if bufs is not None:
            bufs.encode = scratch
    rows, cols, vals = scratch
    steps = np.empty(r)
    cnt = kern["encode"](x, size, 0 if bits == 32 else 2 ** (bits - 1) - 1, row0, rows, cols, vals, steps)
    return (rows[:cnt].copy(), cols[:cnt].copy(), vals[:cnt].copy()), steps


def _count_columns(cols, counts):
    for t in range(cols.shape[0]):
        counts[cols[t]] += 1


def _scatter_columns(cols, rows, vals, pos, rows_out, vals_out):
    # One part of a counting sort: each entry goes to the next free place of its column (pos, this part's
    # own start of every column), so a part's entries keep their order and follow those of earlier parts.
    for t in range(cols.shape[0]):
        c = cols[t]
        rows_out[pos[c]] = rows[t]
        vals_out[pos[c]] = vals[t]
        pos[c] += 1


def sparse_rows(kern: dict, size: int, n_vertices: int, channels: int, bits: int, parts, step, threads: int = 1):
    """:func:`prtkit.wavelet.sparse_from_rows` (the same arrays) with the regrouping by coefficient as a
    counting sort: its stable argsort of every entry's column was the bake's longest serial step.

    The parts are counted and scattered in one contiguous run of parts per thread (the loops release the GIL):
    part p's entries of column c land after those of parts 0..p-1, in their order, which is where the stable
    sort of the concatenation puts them, so the arrays do not depend on the threads.  Memory: one (m,) count
    table per run beside the output."""
    from ..wavelet import SparseTransfer, check_bits, value_dtype

    m = 6 * size * size
    dt = value_dtype(bits)
    parts = [p for p in parts if len(p[1])]
    # No copies: encode_rows' parts have these types already (columns of any integer type).
    parts = [(p[0].astype(np.int32, copy=False), p[1] if p[1].dtype.kind == "i" else p[1].astype(np.int64),
              p[2].astype(dt, copy=False)) for p in parts]  # fmt: skip
    # Parts in one contiguous run per thread: a run's count table is (m,), not one per part (10k parts of a
    # big bake at N 64 would be (10k, 24576) int64), and a run scatters its parts in order with one cursor.
    n_runs = max(1, min(int(threads), len(parts)))
    bounds = [len(parts) * r // n_runs for r in range(n_runs + 1)]
    counts = np.zeros((n_runs, m), np.int64)
    indptr = np.zeros(m + 1, np.int64)

    def count(r: int) -> None:
        for i in range(bounds[r], bounds[r + 1]):
            kern["count_columns"](parts[i][1], counts[r])

    def scatter(r: int) -> None:
        for i in range(bounds[r], bounds[r + 1]):  # each part after those before it, column by column
            rows, cols, vals = parts[i]
            kern["scatter_columns"](cols, rows, vals, starts[r], rows_out, vals_out)

    with ThreadPoolExecutor(n_runs) as ex:
        list(ex.map(count, range(n_runs)))
        np.cumsum(counts.sum(axis=0), out=indptr[1:])
        # Run r's start in column c: the column's start plus the entries of c in the runs before it.
        starts = indptr[:-1] + (np.cumsum(counts, axis=0) - counts)
        rows_out, vals_out = np.empty(int(indptr[-1]), np.int32), np.empty(int(indptr[-1]), dt)
        list(ex.map(scatter, range(n_runs)))
    st = np.asarray(step, dtype=np.float32)
    return SparseTransfer(size, int(n_vertices), int(channels), check_bits(bits), indptr, rows_out, vals_out, st)


def compile_kernels(jit) -> dict:
    """The loops above compiled by ``jit`` (numba.njit with the GIL released), by name."""
    face = jit(_face_vector)
    globals()["_face_vector"] = face  # the kernels below call it (and _face_plane) natively
    globals()["_face_plane"] = jit(_face_plane)
    names = (
        "_glossy_rays", "_glossy_rows", "_encode", "_wavelet_rays", "_wavelet_geo", "_unshadowed",
        "_count_columns", "_scatter_columns",
    )  # fmt: skip
    return {"face_vector": face} | {k[1:]: jit(globals()[k]) for k in names}
