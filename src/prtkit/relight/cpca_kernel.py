"""The CPCA relight kernel (Sloan, Hall, Hart & Snyder 2003, eq. 4) in numba: a label and M weights per vertex.

B[v, c] = A[l_v, c] + sum_j w[v, j] E[l_v, j, c], with A and E the per-cluster light products packed in one
table (K, M+1, 4): row 0 the mean's, row j+1 principal vector j's, the colours in lanes 0..2 (lane 3 zero).

Bits: strict IEEE float32 (no fast-math flags), per colour ((A + w0 E0) + w1 E1) + ... in order j = 0..M-1,
every product and sum rounded, no FMA, no reassociation -- so the bits do not depend on the CPU's vector
width (SSE, AVX2, AVX-512), its FMA, or the thread count, and numpy (``kernels.cpca_numpy``) gives the same.

Speed: the sum of one vertex is a chain of M dependent adds (3 cycles each), and that chain, not the memory
read, bounds the kernel: written vertex by vertex (one 4-lane vector per vertex, LLVM's SLP vectoriser), the
CPU overlapped about two vertices and took ~14 cycles per vertex (AMD EPYC, AVX2, 1M vertices, M = 8: 4.7 ms
of CPU on one thread, the same with the table in L1; a plain read of the labels and weights takes 1.4 ms).
So the code is written in LLVM vectors by hand (the intrinsics below), which took it to 3.6-3.8 ms:

* two vertices share one 8-lane vector, [a's 4 colour lanes | b's 4], so one chain of adds serves both;
* :data:`CPCA_PAIRS` such pairs are interleaved in program order, so their independent chains issue together,
  and the next group's labels and mean rows are loaded while this group adds;
* the weights are read as stored (int8, int16, float32, ...) eight at a time and converted as one vector
  (``sitofp``, exact for the integer types), then splat per weight by in-lane shuffles;
* each vertex is stored as one 4-lane write whose fourth float lands on the next vertex's first, written
  next by the same thread; the last vertex of every block (the unit a thread takes) writes exactly 3 floats,
  so no thread writes into another's rows and nothing is written past row N-1.

Each lane does exactly the per-vertex operations above, in the same order, so the bits are those of a plain
loop.  numba is imported by :func:`compile_cpca` only, when the kernels are first needed.
"""

from __future__ import annotations

#: Vertices per parallel task: the per-vertex work is ~30 flops, so a parallel loop over single
#: vertices cost 1.4x in its per-iteration overhead (measured at 1M vertices).
CPCA_BLOCK = 4096
#: Pairs of vertices whose sums are interleaved (one 8-lane chain per pair): 2 measured fastest (1M vertices,
#: M = 8, CPU time on one thread, one run: 1 pair 4.1 ms, 2 pairs 3.8, 3 pairs 4.0, 4 pairs 4.2; the
#: vertex-by-vertex kernel 4.8 in that run).  Weights converted to float32 first and broadcast from memory
#: (no shuffles) measured slower: 5.9 ms, the extra pass over the weights not hidden behind the adds.
CPCA_PAIRS = 2


def _intrinsics(numba):
    """The LLVM-level pieces of the kernel for groups of 2 * CPCA_PAIRS consecutive vertices."""
    from llvmlite import ir
    from numba import types
    from numba.extending import intrinsic, models, register_model

    f4, f8 = ir.VectorType(ir.FloatType(), 4), ir.VectorType(ir.FloatType(), 8)
    i32, i64 = ir.IntType(32), ir.IntType(64)
    g, nv = CPCA_PAIRS, 2 * CPCA_PAIRS

    class Vec8(types.Type):  # an <8 x float> value: [vertex a's 4 lanes | vertex b's 4 lanes]
        def __init__(self):
            super().__init__(name="prtkit.cpca.Vec8f")

    vec8 = Vec8()

    @register_model(Vec8)
    class _Vec8Model(models.PrimitiveModel):
        def __init__(self, dmm, fe_type):
            super().__init__(dmm, fe_type, f8)

    idx_t, acc_t = types.UniTuple(types.uint64, nv), types.UniTuple(vec8, g)

    def c64(v):
        return ir.Constant(i64, v)

    def data(context, builder, aty, arr):
        return context.make_array(aty)(context, builder, arr).data

    def shuffle(builder, a, b, idx):
        return builder.shuffle_vector(a, b, ir.Constant(ir.VectorType(i32, len(idx)), list(idx)))

    def lane(builder, v, i):
        return builder.extract_element(v, ir.Constant(i32, i))

    def madd(builder, acc, x, r):  # acc + x r: the product rounded, then the sum (no FMA: no fast-math flags)
        return builder.fadd(acc, builder.fmul(x, r))

    def to_float(builder, dtype, val, fty):  # as np.float32(value) rounds it
        if isinstance(dtype, types.Integer):
            return builder.sitofp(val, fty) if dtype.signed else builder.uitofp(val, fty)
        return builder.fptrunc(val, fty) if dtype == types.float64 else val

    def pack(builder, context, vals, ty):
        t = ir.Constant(context.get_value_type(ty), ir.Undefined)
        for i, v in enumerate(vals):
            t = builder.insert_value(t, v, i)
        return t

    def rows(builder, tab, ts, p, off):  # the table rows of pair p's two vertices at offset off, as one vector
        def row(i):
            at = builder.gep(tab, [builder.add(builder.extract_value(ts, i), off)])
            return builder.load(builder.bitcast(at, f4.as_pointer()), align=4)

        return shuffle(builder, row(2 * p), row(2 * p + 1), range(8))

    def contiguous(*arrays):
        return all(isinstance(a, types.Array) and a.layout == "C" for a in arrays)

    @intrinsic
    def setup(typingctx, labels, v0, e, mu):
        """Table and weight offsets of vertices v0 .. v0+nv-1 (those past e: vertex e-1's, never stored)."""
        if not (contiguous(labels) and isinstance(labels.dtype, types.Integer)):
            return None

        def codegen(context, builder, sig, args):
            lab, ldt = data(context, builder, sig.args[0], args[0]), sig.args[0].dtype
            v0, e, mu = args[1:]
            width = builder.mul(builder.add(mu, c64(1)), c64(4))
            ts, ws = [], []
            for i in range(nv):
                vi = builder.add(v0, c64(i))
                vi = builder.select(builder.icmp_unsigned("<", vi, e), vi, builder.sub(e, c64(1)))
                lv = builder.load(builder.gep(lab, [vi]))
                if ldt.bitwidth < 64:  # labels are checked to lie in 0..K-1 by the caller
                    lv = builder.sext(lv, i64) if ldt.signed else builder.zext(lv, i64)
                ts.append(builder.mul(lv, width))
                ws.append(builder.mul(vi, mu))
            return context.make_tuple(builder, sig.return_type, [pack(builder, context, x, idx_t) for x in (ts, ws)])

        return types.Tuple((idx_t, idx_t))(labels, v0, e, mu), codegen

    @intrinsic
    def start(typingctx, table, ts):
        """Each pair's accumulator: its two vertices' mean rows A."""

        def codegen(context, builder, sig, args):
            tab = data(context, builder, sig.args[0], args[0])
            return pack(builder, context, [rows(builder, tab, args[1], p, c64(0)) for p in range(g)], acc_t)

        return (acc_t(table, ts), codegen) if contiguous(table) else None

    @intrinsic
    def madd8(typingctx, accs, flat, table, ws, ts, j):
        """accs + w_q E_q for the eight weights q = j .. j+7 of every vertex, added in that order."""
        if not (contiguous(flat, table) and isinstance(flat.dtype, (types.Integer, types.Float))):
            return None

        def codegen(context, builder, sig, args):
            accs, _, _, ws, ts, j = args
            w, tab = data(context, builder, sig.args[1], args[1]), data(context, builder, sig.args[2], args[2])
            wdt = sig.args[1].dtype
            vty = ir.VectorType(context.get_data_type(wdt), 8).as_pointer()

            def eight(i):  # vertex i's weights j .. j+7 as float32, converted as one vector
                at = builder.gep(w, [builder.add(builder.extract_value(ws, i), j)])
                return to_float(builder, wdt, builder.load(builder.bitcast(at, vty), align=1), f8)

            halves = []  # per pair: [a's weights 0-3 | b's 0-3], [a's 4-7 | b's 4-7]
            for p in range(g):
                xa, xb = eight(2 * p), eight(2 * p + 1)
                low, high = (0, 1, 2, 3, 8, 9, 10, 11), (4, 5, 6, 7, 12, 13, 14, 15)
                halves.append((shuffle(builder, xa, xb, low), shuffle(builder, xa, xb, high)))
            acc = [builder.extract_value(accs, p) for p in range(g)]
            base = builder.mul(j, c64(4))
            for q in range(8):
                off = builder.add(base, c64(4 * (q + 1)))
                for p in range(g):  # the pairs' chains interleaved
                    h, r = halves[p][q // 4], q % 4
                    x = shuffle(builder, h, h, (r, r, r, r, 4 + r, 4 + r, 4 + r, 4 + r))
                    acc[p] = madd(builder, acc[p], x, rows(builder, tab, ts, p, off))
            return pack(builder, context, acc, acc_t)

        return acc_t(accs, flat, table, ws, ts, j), codegen

    @intrinsic
    def madd1(typingctx, accs, flat, table, ws, ts, j):
        """accs + w_j E_j for one weight j of every vertex."""
        if not (contiguous(flat, table) and isinstance(flat.dtype, (types.Integer, types.Float))):
            return None

        def codegen(context, builder, sig, args):
            accs, _, _, ws, ts, j = args
            w, tab = data(context, builder, sig.args[1], args[1]), data(context, builder, sig.args[2], args[2])
            wdt = sig.args[1].dtype
            off = builder.add(builder.mul(j, c64(4)), c64(4))

            def one(i):  # vertex i's weight j as float32
                at = builder.gep(w, [builder.add(builder.extract_value(ws, i), j)])
                return to_float(builder, wdt, builder.load(at), ir.FloatType())

            acc = []
            for p in range(g):
                xs = (one(2 * p), one(2 * p + 1))
                x = ir.Constant(f8, ir.Undefined)
                for i in range(8):
                    x = builder.insert_element(x, xs[i // 4], ir.Constant(i32, i))
                acc.append(madd(builder, builder.extract_value(accs, p), x, rows(builder, tab, ts, p, off)))
            return pack(builder, context, acc, acc_t)

        return acc_t(accs, flat, table, ws, ts, j), codegen

    @intrinsic
    def store(typingctx, out, v0, e, accs):
        """Rows v0 .. of out (N, 3): 4-lane writes while the next row is this block's, then 3 floats each."""
        if not contiguous(out):
            return None

        def codegen(context, builder, sig, args):
            o, v0, e, accs = args
            base = data(context, builder, sig.args[0], o)
            lanes = []
            for p in range(g):
                a = builder.extract_value(accs, p)
                lanes += [shuffle(builder, a, a, range(4)), shuffle(builder, a, a, range(4, 8))]
            full = builder.icmp_unsigned("<", builder.add(v0, c64(nv)), e)
            with builder.if_else(full, likely=True) as (whole, tail):
                with whole:  # in order: each row's fourth float is overwritten by the next row's write
                    for i in range(nv):
                        at = builder.gep(base, [builder.mul(builder.add(v0, c64(i)), c64(3))])
                        builder.store(lanes[i], builder.bitcast(at, f4.as_pointer()), align=4)
                with tail:
                    for i in range(nv):
                        vi = builder.add(v0, c64(i))
                        with builder.if_then(builder.icmp_unsigned("<", vi, e)):
                            at = builder.gep(base, [builder.mul(vi, c64(3))])
                            for c in range(3):
                                builder.store(lane(builder, lanes[i], c), builder.gep(at, [c64(c)]))
            return context.get_dummy_value()

        return types.none(out, v0, e, accs), codegen

    return setup, start, madd8, madd1, store


def compile_cpca(numba, cache: bool = True):
    """The kernel ``cpca(labels (N,), weights_flat (N*M,), m, table_flat (K*(M+1)*4,), out (N, 3))``.

    All arrays C-contiguous; labels any integer type with values in 0..K-1 (not checked here: the caller,
    ``kernels.cpca``, checks them); weights int8/16/32 or float32/64, read as stored.
    """
    import numpy as np

    setup, start, madd8, madd1, store = _intrinsics(numba)
    prange = numba.prange
    zero, one, eight = np.uint64(0), np.uint64(1), np.uint64(8)
    block, group = np.uint64(CPCA_BLOCK), np.uint64(2 * CPCA_PAIRS)

    def cpca(labels, flat, m, table, out):
        n = np.uint64(labels.shape[0])
        mu = np.uint64(m)
        m8 = mu - mu % eight
        for b in prange((labels.shape[0] + CPCA_BLOCK - 1) // CPCA_BLOCK):
            s = np.uint64(b) * block
            e = min(n, s + block)
            ts, ws = setup(labels, s, e, mu)
            accs = start(table, ts)
            for v0 in range(s, e, group):
                # The next group's labels and mean rows, loaded a group ahead so its chains start at once
                # (5-8 % faster, measured); past the block they are row e-1's, read and never used.
                tn, wn = setup(labels, v0 + group, e, mu)
                an = start(table, tn)
                j = zero
                while j < m8:
                    accs = madd8(accs, flat, table, ws, ts, j)
                    j += eight
                while j < mu:
                    accs = madd1(accs, flat, table, ws, ts, j)
                    j += one
                store(out, v0, e, accs)
                ts, ws, accs = tn, wn, an

    if cache:
        try:
            return numba.njit(parallel=True, cache=True)(cpca)
        except Exception:  # no writable cache location: compile in memory
            pass
    return numba.njit(parallel=True)(cpca)
