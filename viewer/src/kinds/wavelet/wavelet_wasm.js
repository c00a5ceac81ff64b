// The sparse product of a 1-channel wavelet transfer in WebAssembly SIMD (issue 30): the loop of
// wavelet.js sparseProduct, acc[r] += q * Lhat per stored entry of each kept coefficient, with a
// vertex's three colours (and a zero pad) as two f64x2 lanes.  Float64 multiplies and adds in the same
// order as the JavaScript (wasm has no fused multiply-add), so the colours are bit for bit
// sparseProduct's.  The module is a few hundred bytes emitted here (no toolchain, nothing to fetch);
// without WebAssembly SIMD, or for a 3-channel transfer, wasmProduct returns null and the caller keeps
// the JavaScript loop.  Below it the cube resampling (wasmResampler), the same way.

/** Unsigned LEB128. @param {number} n */
function leb(n) {
  const out = [];
  do {
    let b = n & 0x7f;
    n >>>= 7;
    if (n) b |= 0x80;
    out.push(b);
  } while (n);
  return out;
}

/** A section: id, then its byte length and bytes. @param {number} id @param {number[]} body */
const section = (id, body) => [id, ...leb(body.length), ...body];

/**
 * The module: import e.m (memory), export p(idx, K, L, indptr, rows, q, acc) (all byte addresses):
 * for t < K, i = idx[t], entries j of column i: acc[rows[j]] (4 f64) += q[j] * L[t] (4 f64).
 * @param {"int8" | "int16" | "float32"} vtype the stored q
 * @param {boolean} rows16 rows stored as uint16 (fewer than 65536 vertices: less memory read per entry)
 */
function moduleBytes(vtype, rows16) {
  const [P_IDX, P_K, P_L, P_PTR, P_ROWS, P_Q, P_ACC, T, J, END, A, LA, LB, X] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13];
  const get = (/** @type {number} */ l) => [0x20, l], set = (/** @type {number} */ l) => [0x21, l], tee = (/** @type {number} */ l) => [0x22, l];
  const i32 = (/** @type {number} */ c) => [0x41, ...leb(c)];
  const SHL = 0x74, ADD = 0x6a, GE_U = 0x4f;
  const load32 = (/** @type {number} */ off) => [0x28, 2, ...leb(off)];
  const vload = (/** @type {number} */ off) => [0xfd, 0x00, 4, ...leb(off)];
  const vstore = (/** @type {number} */ off) => [0xfd, 0x0b, 4, ...leb(off)];
  const F64X2_SPLAT = [0xfd, 0x14], F64X2_ADD = [0xfd, 0xf0, 0x01], F64X2_MUL = [0xfd, 0xf2, 0x01];
  const qload = {
    int8: [0x2c, 0, 0, 0xb7], // i32.load8_s, f64.convert_i32_s
    int16: [...i32(1), SHL, 0x2e, 1, 0, 0xb7], // (j << 1), i32.load16_s, f64.convert_i32_s
    float32: [...i32(2), SHL, 0x2a, 2, 0, 0xbb], // (j << 2), f32.load, f64.promote_f32
  }[vtype];
  const lane = (/** @type {number} */ off, /** @type {number} */ l) => [...get(A), ...get(A), ...vload(off), ...get(X), ...get(l), ...F64X2_MUL, ...F64X2_ADD, ...vstore(off)];
  const code = [
    0x02, 0x40, 0x03, 0x40, // block, loop (terms)
    ...get(T), ...get(P_K), GE_U, 0x0d, 1,
    ...get(P_IDX), ...get(T), ...i32(2), SHL, ADD, ...load32(0), ...i32(2), SHL, ...get(P_PTR), ADD, ...tee(A),
    ...load32(0), ...set(J), ...get(A), ...load32(4), ...set(END),
    ...get(P_L), ...get(T), ...i32(5), SHL, ADD, ...tee(A), ...vload(0), ...set(LA), ...get(A), ...vload(16), ...set(LB),
    0x02, 0x40, 0x03, 0x40, // block, loop (entries)
    ...get(J), ...get(END), GE_U, 0x0d, 1,
    ...get(P_ROWS), ...get(J), ...(rows16 ? [...i32(1), SHL, ADD, 0x2f, 1, 0] : [...i32(2), SHL, ADD, ...load32(0)]), // i32.load16_u or i32.load
    ...i32(5), SHL, ...get(P_ACC), ADD, ...set(A),
    ...get(P_Q), ...get(J), ...qload.slice(0, -4), ADD, ...qload.slice(-4), ...F64X2_SPLAT, ...set(X),
    ...lane(0, LA), ...lane(16, LB),
    ...get(J), ...i32(1), ADD, ...set(J), 0x0c, 0, 0x0b, 0x0b,
    ...get(T), ...i32(1), ADD, ...set(T), 0x0c, 0, 0x0b, 0x0b,
    0x0b,
  ];
  const body = [2, 4, 0x7f, 3, 0x7b, ...code]; // locals: 4 i32 (t, j, end, a), 3 v128 (la, lb, x)
  const name = (/** @type {string} */ s) => [...leb(s.length), ...[...s].map((c) => c.charCodeAt(0))];
  return new Uint8Array([
    0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00,
    ...section(1, [1, 0x60, 7, ...Array(7).fill(0x7f), 0]),
    ...section(2, [1, ...name("e"), ...name("m"), 0x02, 0x00, 1]),
    ...section(3, [1, 0]),
    ...section(7, [1, ...name("p"), 0x00, 0]),
    ...section(10, [1, ...leb(body.length), ...body]),
  ]);
}

const align = (/** @type {number} */ n) => Math.ceil(n / 16) * 16;

/**
 * The WebAssembly product for a 1-channel bake, or null (3 channels, no WebAssembly SIMD, or a
 * transfer past 2 GiB): a function (indices, values (K*3)) -> colours (V*3, vertex-major), the
 * contract and the bits of sparseProduct.  Copies the transfer into the module's memory once.
 * @param {import("./wavelet.js").WaveletBake} bake
 * @returns {((indices: Int32Array, values: Float64Array) => Float32Array) | null}
 */
export function wasmProduct(bake) {
  if (bake.channels !== 1 || typeof WebAssembly !== "object") return null;
  const vtype = bake.values instanceof Int8Array ? "int8" : bake.values instanceof Int16Array ? "int16" : "float32";
  const V = bake.nVertices, M = bake.indptr.length - 1, nnz = bake.rows.length;
  const rows16 = V <= 65536;
  const bytes = moduleBytes(vtype, rows16);
  if (!WebAssembly.validate(bytes)) return null;
  // Byte addresses in the module's memory, each 16-aligned: accumulators (4 f64 per vertex), the light
  // (4 f64 per term), the kept indices, then the transfer.
  /** @type {Record<string, number>} */
  const a = {};
  let end = 0;
  for (const [key, bytes] of /** @type {[string, number][]} */ ([["acc", 32 * V], ["L", 32 * M], ["idx", 4 * M], ["indptr", 4 * (M + 1)],
    ["rows", (rows16 ? 2 : 4) * nnz], ["q", bake.values.BYTES_PER_ELEMENT * nnz]])) {
    a[key] = end;
    end += align(bytes);
  }
  if (end > 2 ** 31) return null;
  const memory = new WebAssembly.Memory({ initial: Math.ceil(end / 65536) });
  const run = /** @type {(...a: number[]) => void} */ (new WebAssembly.Instance(new WebAssembly.Module(bytes), { e: { m: memory } }).exports.p);
  const { buffer } = memory;
  new Uint32Array(buffer, a.indptr, M + 1).set(bake.indptr);
  new (rows16 ? Uint16Array : Uint32Array)(buffer, a.rows, nnz).set(bake.rows);
  const Q = /** @type {Int8ArrayConstructor | Int16ArrayConstructor | Float32ArrayConstructor} */ (bake.values.constructor);
  new Q(buffer, a.q, nnz).set(bake.values);
  const acc = new Float64Array(buffer, a.acc, 4 * V);
  const L = new Float64Array(buffer, a.L, 4 * M);
  const idx = new Int32Array(buffer, a.idx, M);
  const step = bake.step;
  return (indices, values) => {
    const K = indices.length;
    if (K > M) throw new Error(`K ${K}: more terms than the ${M} coefficients`);
    for (let t = 0; t < K; t++) {
      if (!(indices[t] >= 0 && indices[t] < M)) throw new Error(`coefficient ${indices[t]} outside 0..${M - 1}`);
      L[4 * t] = values[3 * t];
      L[4 * t + 1] = values[3 * t + 1];
      L[4 * t + 2] = values[3 * t + 2];
      L[4 * t + 3] = 0;
    }
    idx.set(indices);
    acc.fill(0);
    run(a.idx, K, a.L, a.indptr, a.rows, a.q, a.acc);
    const res = new Float32Array(3 * V);
    for (let v = 0; v < V; v++) {
      const s = step[v];
      res[3 * v] = acc[4 * v] * s;
      res[3 * v + 1] = acc[4 * v + 1] * s;
      res[3 * v + 2] = acc[4 * v + 2] * s;
    }
    return res;
  };
}

// The cube resampling (wavelet_fast.js resampleCube) in WebAssembly SIMD: two sub-texels per step as
// f64x2 lanes, the rotation, both angles (the same octant reduction and polynomial, branch-free by lane
// masks), the bilinear weights and indices; each lane's four RGBA pixels loaded as one v128, widened to
// float64 and summed with its weight into the texel's (r, g) and (b, a) sums.  float64 throughout:
// the cube agrees with resampleCube to rounding (the sums' order differs), with Python's to ~1e-11.

/**
 * atan(t) = t P(t^2) on |t| <= tan(pi / 8), P of degree 7 (fitted for prtkit, max error 1.4e-13 rad);
 * wavelet_fast.js uses the same.
 */
export const ATAN = [0.9999999999941733, -0.3333333316748324, 0.19999986207954767, -0.14285197507046574,
  0.11100774465515464, -0.08972155139901337, 0.06895165560622447, -0.03642974344622918];
export const TAN_PI_8 = Math.SQRT2 - 1;

/** f64x2 / v128 ops, by their SIMD opcode. @param {number} op */
const V = (op) => [0xfd, ...leb(op)];
/** f64.const x, splatted. @param {number} x */
const splat = (x) => [0x44, ...new Uint8Array(new Float64Array([x]).buffer), ...V(0x14)];

/**
 * The resampling module: import e.m, export c(dx, dy, dz, wk, img, out, prm, P, s2b) (byte addresses;
 * P texels of s2b / 8 sub-texels each; prm: R row-major then W, H as f64): for each texel p the sums
 * of wk x bilinear(img at R^T d) over its sub-texels, (r, g, b, a) f64 at out + 32 p.
 */
function resampleBytes() {
  const names = ["dx", "dy", "dz", "wk", "img", "out", "prm", "P", "s2b", "k", "e", "p",
    "r0", "r1", "r2", "r3", "r4", "r5", "r6", "r7", "r8", "W", "H", "Hm1", "X", "Y", "Z", "SW", "LO", "HI", "RED",
    "T", "S", "S2", "A", "U", "PX", "PY", "X0", "X1", "Y0", "Y1", "FX", "FY", "WK", "I00", "I01", "I10", "I11",
    "W00", "W01", "W10", "W11", "RG", "BA", "PIX"];
  /** @type {Record<string, number>} */
  const L = Object.fromEntries(names.map((n, i) => [n, i]));
  const get = (/** @type {string} */ n) => [0x20, L[n]], set = (/** @type {string} */ n, /** @type {number[]} */ v) => [...v, 0x21, L[n]];
  const i32 = (/** @type {number} */ c) => [0x41, ...leb(c)];
  /** @param {number} op @returns {(...a: number[][]) => number[]} */
  const f = (op) => (...a) => [...a.flat(), ...V(op)];
  const add = f(0xf0), sub = f(0xf1), mul = f(0xf2), div = f(0xf3), pmin = f(0xf6), pmax = f(0xf7);
  const abs = f(0xec), neg = f(0xed), sqrt = f(0xef), floor = f(0x75), lt = f(0x49), gt = f(0x4a), ge = f(0x4c), eq = f(0x47);
  const and = f(0x4e), andnot = f(0x4f), promote = f(0x5f), toI32 = f(0xfc);
  const sel = (/** @type {number[]} */ a, /** @type {number[]} */ b, /** @type {number[]} */ m) => [...a, ...b, ...m, ...V(0x52)]; // m ? a : b
  const vload = (/** @type {number[]} */ addr, off = 0) => [...addr, ...V(0x00), 4, ...leb(off)];
  const addr = (/** @type {string} */ base) => [...get(base), ...get("k"), 0x6a];
  const r = (/** @type {number} */ i) => get(`r${i}`);
  // atan(LO / HI) for LO <= HI (0 where HI = 0), then pi / 2 minus it where SW: into A.
  const atan = [
    ...set("RED", gt(get("LO"), mul(get("HI"), splat(TAN_PI_8)))),
    ...set("T", div(sel(sub(get("LO"), get("HI")), get("LO"), get("RED")), sel(add(get("LO"), get("HI")), get("HI"), get("RED")))),
    ...set("T", and(get("T"), gt(get("HI"), splat(0)))),
    ...set("S", mul(get("T"), get("T"))), ...set("S2", mul(get("S"), get("S"))),
    ...set("A", add(and(get("RED"), splat(Math.PI / 4)), mul(get("T"), add(
      add(add(splat(ATAN[0]), mul(splat(ATAN[1]), get("S"))), mul(get("S2"), add(splat(ATAN[2]), mul(splat(ATAN[3]), get("S"))))),
      mul(mul(get("S2"), get("S2")), add(add(splat(ATAN[4]), mul(splat(ATAN[5]), get("S"))), mul(get("S2"), add(splat(ATAN[6]), mul(splat(ATAN[7]), get("S")))))))))),
    ...set("A", sel(sub(splat(Math.PI / 2), get("A")), get("A"), get("SW"))),
  ];
  const lane = (/** @type {number} */ l) => [["I00", "W00"], ["I01", "W01"], ["I10", "W10"], ["I11", "W11"]].flatMap(([I, Wt]) => [
    ...set("PIX", vload([...get("img"), ...get(I), ...V(0x1b), l, 0x6a])),
    ...set("S", [...get(Wt), ...V(0x21), l, ...V(0x14)]),
    ...set("RG", add(get("RG"), mul(promote(get("PIX")), get("S")))),
    ...set("BA", add(get("BA"), mul(promote([...get("PIX"), ...get("PIX"), ...V(0x0d), 8, 9, 10, 11, 12, 13, 14, 15, 8, 9, 10, 11, 12, 13, 14, 15]), get("S")))),
  ]);
  const idx = (/** @type {string} */ y, /** @type {string} */ x) => toI32(mul(add(mul(get(y), get("W")), get(x)), splat(16)));
  const pair = [
    ...set("X", add(add(mul(vload(addr("dx")), r(0)), mul(vload(addr("dy")), r(3))), mul(vload(addr("dz")), r(6)))),
    ...set("Y", add(add(mul(vload(addr("dx")), r(1)), mul(vload(addr("dy")), r(4))), mul(vload(addr("dz")), r(7)))),
    ...set("Z", add(add(mul(vload(addr("dx")), r(2)), mul(vload(addr("dy")), r(5))), mul(vload(addr("dz")), r(8)))),
    // u = atan2(z, x) / 2 pi + 1/2, in [0, 1)
    ...set("SW", gt(abs(get("Z")), abs(get("X")))),
    ...set("LO", sel(abs(get("X")), abs(get("Z")), get("SW"))), ...set("HI", sel(abs(get("Z")), abs(get("X")), get("SW"))),
    ...atan,
    ...set("A", sel(sub(splat(Math.PI), get("A")), get("A"), lt(get("X"), splat(0)))),
    ...set("A", sel(neg(get("A")), get("A"), lt(get("Z"), splat(0)))),
    ...set("U", add(mul(get("A"), splat(1 / (2 * Math.PI))), splat(0.5))),
    ...set("U", sel(sub(get("U"), splat(1)), get("U"), ge(get("U"), splat(1)))),
    // v = atan2(hypot(x, z), y) / pi (LO, HI reused for |y| and the hypotenuse)
    ...set("HI", sqrt(add(mul(get("X"), get("X")), mul(get("Z"), get("Z"))))),
    ...set("SW", gt(get("HI"), abs(get("Y")))),
    ...set("LO", sel(abs(get("Y")), get("HI"), get("SW"))), ...set("HI", sel(get("HI"), abs(get("Y")), get("SW"))),
    ...atan,
    ...set("A", sel(sub(splat(Math.PI), get("A")), get("A"), lt(get("Y"), splat(0)))),
    ...set("PX", sub(mul(get("U"), get("W")), splat(0.5))),
    ...set("PY", pmin(pmax(sub(mul(mul(get("A"), splat(1 / Math.PI)), get("H")), splat(0.5)), splat(0)), get("Hm1"))),
    ...set("X0", floor(get("PX"))), ...set("Y0", floor(get("PY"))),
    ...set("FX", sub(get("PX"), get("X0"))), ...set("FY", sub(get("PY"), get("Y0"))),
    ...set("X0", sel(add(get("X0"), get("W")), get("X0"), lt(get("X0"), splat(0)))),
    ...set("X1", add(get("X0"), splat(1))), ...set("X1", andnot(get("X1"), eq(get("X1"), get("W")))),
    ...set("Y1", pmin(add(get("Y0"), splat(1)), get("Hm1"))),
    ...set("I00", idx("Y0", "X0")), ...set("I01", idx("Y0", "X1")), ...set("I10", idx("Y1", "X0")), ...set("I11", idx("Y1", "X1")),
    ...set("WK", vload(addr("wk"))),
    ...set("LO", sub(splat(1), get("FX"))), ...set("HI", sub(splat(1), get("FY"))),
    ...set("W00", mul(mul(get("LO"), get("HI")), get("WK"))), ...set("W01", mul(mul(get("FX"), get("HI")), get("WK"))),
    ...set("W10", mul(mul(get("LO"), get("FY")), get("WK"))), ...set("W11", mul(mul(get("FX"), get("FY")), get("WK"))),
    ...lane(0), ...lane(1),
  ];
  const f64load = (/** @type {number} */ i) => [...get("prm"), 0x2b, 3, ...leb(8 * i), ...V(0x14)];
  const zero = [...V(0x0c), ...Array(16).fill(0)];
  const code = [
    ...[0, 1, 2, 3, 4, 5, 6, 7, 8].flatMap((i) => set(`r${i}`, f64load(i))),
    ...set("W", f64load(9)), ...set("H", f64load(10)), ...set("Hm1", sub(get("H"), splat(1))),
    0x02, 0x40, 0x03, 0x40, // block, loop (texels)
    ...get("p"), ...get("P"), 0x4f, 0x0d, 1,
    ...set("RG", zero), ...set("BA", zero),
    ...get("k"), ...get("s2b"), 0x6a, 0x21, L.e,
    0x02, 0x40, 0x03, 0x40, // block, loop (sub-texel pairs)
    ...get("k"), ...get("e"), 0x4f, 0x0d, 1,
    ...pair,
    ...get("k"), ...i32(16), 0x6a, 0x21, L.k, 0x0c, 0, 0x0b, 0x0b,
    ...get("out"), ...get("p"), ...i32(5), 0x74, 0x6a, 0x22, L.e, ...get("RG"), ...V(0x0b), 4, 0,
    ...get("e"), ...get("BA"), ...V(0x0b), 4, 16,
    ...get("p"), ...i32(1), 0x6a, 0x21, L.p, 0x0c, 0, 0x0b, 0x0b,
    0x0b,
  ];
  const nParams = 9, nI32 = 3, nV = names.length - nParams - nI32;
  const body = [2, nI32, 0x7f, nV, 0x7b, ...code];
  const name = (/** @type {string} */ s) => [...leb(s.length), ...[...s].map((c) => c.charCodeAt(0))];
  return new Uint8Array([
    0x00, 0x61, 0x73, 0x6d, 0x01, 0x00, 0x00, 0x00,
    ...section(1, [1, 0x60, nParams, ...Array(nParams).fill(0x7f), 0]),
    ...section(2, [1, ...name("e"), ...name("m"), 0x02, 0x00, 1]),
    ...section(3, [1, 0]),
    ...section(7, [1, ...name("c"), 0x00, 0]),
    ...section(10, [1, ...leb(body.length), ...body]),
  ]);
}

/**
 * The WebAssembly resampling of one map on one sampler table, or null without WebAssembly SIMD: a
 * function (R row-major 3x3, out (3, 6 N^2)) -> out, the contract of wavelet_fast.js resampleCube.
 * Copies the table (as x, y, z, weight arrays) and the map into the module's memory once.
 * @param {Float32Array} rgba (H*W*4) @param {number} w @param {number} h
 * @param {{ size: number, sub: number, dirs: Float64Array, weights: Float64Array, texelWeight: Float64Array }} tb
 * @returns {((R: ArrayLike<number>, out: Float64Array) => Float64Array) | null}
 */
export function wasmResampler(rgba, w, h, tb) {
  if (typeof WebAssembly !== "object") return null;
  const bytes = resampleBytes();
  if (!WebAssembly.validate(bytes)) return null;
  const S = tb.weights.length, P = tb.texelWeight.length, s2 = S / P;
  if (s2 % 2 || rgba.length !== 4 * w * h) return null;
  /** @type {Record<string, number>} */
  const a = {};
  let end = 0;
  for (const [key, n] of /** @type {[string, number][]} */ ([["dx", 8 * S], ["dy", 8 * S], ["dz", 8 * S], ["wk", 8 * S],
    ["img", 4 * rgba.length], ["out", 32 * P], ["prm", 88]])) {
    a[key] = end;
    end += align(n);
  }
  if (end > 2 ** 31) return null;
  const memory = new WebAssembly.Memory({ initial: Math.ceil(end / 65536) });
  const run = /** @type {(...a: number[]) => void} */ (new WebAssembly.Instance(new WebAssembly.Module(bytes), { e: { m: memory } }).exports.c);
  const { buffer } = memory;
  const dx = new Float64Array(buffer, a.dx, S), dy = new Float64Array(buffer, a.dy, S), dz = new Float64Array(buffer, a.dz, S);
  for (let k = 0; k < S; k++) { dx[k] = tb.dirs[3 * k]; dy[k] = tb.dirs[3 * k + 1]; dz[k] = tb.dirs[3 * k + 2]; }
  new Float64Array(buffer, a.wk, S).set(tb.weights);
  new Float32Array(buffer, a.img, rgba.length).set(rgba);
  const sums = new Float64Array(buffer, a.out, 4 * P), prm = new Float64Array(buffer, a.prm, 11);
  const tw = tb.texelWeight;
  return (R, out) => {
    for (let i = 0; i < 9; i++) prm[i] = R[i];
    prm[9] = w;
    prm[10] = h;
    run(a.dx, a.dy, a.dz, a.wk, a.img, a.out, a.prm, P, 8 * s2);
    for (let p = 0; p < P; p++) {
      out[p] = sums[4 * p] / tw[p];
      out[P + p] = sums[4 * p + 1] / tw[p];
      out[2 * P + p] = sums[4 * p + 2] / tw[p];
    }
    return out;
  };
}
