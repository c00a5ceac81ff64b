"""The CPCA relight kernel (Sloan, Hall, Hart & Snyder 2003, eq. 4) in numba: a label and M weights per vertex.

B[v, c] = A[l_v, c] + sum_j w[v, j] E[l_v, j, c], with A and E the per-cluster light products packed in one
table (K, M+1, 4): row 0 the mean's, row j+1 principal vector j's, the colours in lanes 0..2 (lane 3 zero).

Bits: strict IEEE float32 (no fast-math flags), per colour ((A + w0 E0) + w1 E1) + ... in order j = 0..M-1,
every product and sum rounded, no FMA, no reassociation -- so the bits do not depend on the CPU's vector
width (SSE, AVX2, AVX-512), its FMA, or the thread count, and numpy (``kernels.cpca_numpy``) gives the same.

Speed: one pass over the labels and the weights as stored (int8, int16, float32, ...), the table (K (M+1) 16
bytes) hot in cache, no per-vertex temporaries, the output written once.  Each weight is one 4-wide multiply
and add over the colour lanes (LLVM's SLP vectoriser, which ``kernels`` switches on for this kernel).  The
weights are loaded eight at a time and converted to float32 as one vector (:func:`_load8`, exact for the
integer types): converting them one by one (``cvtsi2ss``) cost 1.4x the whole kernel (measured, 1M vertices,
M = 8).  Indices are unsigned so numba emits no negative-index wraparound per table read.

numba is imported by :func:`compile_cpca` only, when the kernels are first needed.
"""

from __future__ import annotations

#: Vertices per parallel task: the per-vertex work is ~30 flops, so a parallel loop over single
#: vertices cost 1.4x in its per-iteration overhead (measured at 1M vertices).
CPCA_BLOCK = 4096


def compile_cpca(numba, cache: bool = True):
    """The kernel ``cpca(labels (N,), weights_flat (N*M,), m, table_flat (K*(M+1)*4,), out (N, 3))``."""
    import numpy as np
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic

    @intrinsic
    def _load8(typingctx, arr, start):
        # Eight consecutive values of a contiguous 1-D array from index ``start`` as float32, converted as one
        # vector (sitofp / fptrunc: each value rounded as np.float32(value) rounds it).
        if not isinstance(arr, types.Array) or arr.ndim != 1:
            return None
        sig = types.UniTuple(types.float32, 8)(arr, start)

        def codegen(context, builder, signature, args):
            aty = signature.args[0]
            a = context.make_array(aty)(context, builder, args[0])
            elem = context.get_data_type(aty.dtype)
            ptr = builder.gep(a.data, [args[1]])
            vec = builder.load(builder.bitcast(ptr, ir.PointerType(ir.VectorType(elem, 8))), align=1)
            f8 = ir.VectorType(ir.FloatType(), 8)
            if isinstance(aty.dtype, types.Integer):
                vec = builder.sitofp(vec, f8) if aty.dtype.signed else builder.uitofp(vec, f8)
            elif aty.dtype == types.float64:
                vec = builder.fptrunc(vec, f8)
            vals = [builder.extract_element(vec, ir.Constant(ir.IntType(32), i)) for i in range(8)]
            return context.make_tuple(builder, signature.return_type, vals)

        return sig, codegen

    prange = numba.prange
    one, four, eight = np.uint64(1), np.uint64(4), np.uint64(8)

    def cpca(labels, flat, m, table, out):
        n = labels.shape[0]
        mu = np.uint64(m)
        row = four * (mu + one)
        m8 = mu - mu % eight
        for b in prange((n + CPCA_BLOCK - 1) // CPCA_BLOCK):
            acc = np.empty(4, np.float32)
            for vi in range(b * CPCA_BLOCK, min(n, (b + 1) * CPCA_BLOCK)):
                t = np.uint64(labels[vi]) * row
                for q in range(4):
                    acc[q] = table[t + np.uint64(q)]
                w = np.uint64(vi) * mu
                j = np.uint64(0)
                while j < m8:  # eight weights converted at once, then added in order
                    x0, x1, x2, x3, x4, x5, x6, x7 = _load8(flat, w + j)
                    t += four
                    for q in range(4):
                        acc[q] += x0 * table[t + np.uint64(q)]
                    for q in range(4):
                        acc[q] += x1 * table[t + np.uint64(4 + q)]
                    for q in range(4):
                        acc[q] += x2 * table[t + np.uint64(8 + q)]
                    for q in range(4):
                        acc[q] += x3 * table[t + np.uint64(12 + q)]
                    for q in range(4):
                        acc[q] += x4 * table[t + np.uint64(16 + q)]
                    for q in range(4):
                        acc[q] += x5 * table[t + np.uint64(20 + q)]
                    for q in range(4):
                        acc[q] += x6 * table[t + np.uint64(24 + q)]
                    for q in range(4):
                        acc[q] += x7 * table[t + np.uint64(28 + q)]
                    t += np.uint64(28)
                    j += eight
                while j < mu:
                    x = np.float32(flat[w + j])
                    t += four
                    for q in range(4):
                        acc[q] += x * table[t + np.uint64(q)]
                    j += one
                for q in range(3):
                    out[vi, q] = acc[q]

    if cache:
        try:
            return numba.njit(parallel=True, cache=True)(cpca)
        except Exception:  # no writable cache location: compile in memory
            pass
    return numba.njit(parallel=True)(cpca)
