// The sparse product of a 1-channel wavelet transfer in WebAssembly SIMD (issue 30): the loop of
// wavelet.js sparseProduct, acc[r] += q * Lhat per stored entry of each kept coefficient, with a
// vertex's three colours (and a zero pad) as two f64x2 lanes.  Float64 multiplies and adds in the same
// order as the JavaScript (wasm has no fused multiply-add), so the colours are bit for bit
// sparseProduct's.  The module is a few hundred bytes emitted here (no toolchain, nothing to fetch);
// without WebAssembly SIMD, or for a 3-channel transfer, wasmProduct returns null and the caller keeps
// the JavaScript loop.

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
 */
function moduleBytes(vtype) {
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
    ...get(P_ROWS), ...get(J), ...i32(2), SHL, ADD, ...load32(0), ...i32(5), SHL, ...get(P_ACC), ADD, ...set(A),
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
  const bytes = moduleBytes(vtype);
  if (!WebAssembly.validate(bytes)) return null;
  const V = bake.nVertices, M = bake.indptr.length - 1, nnz = bake.rows.length;
  // Byte addresses in the module's memory, each 16-aligned: accumulators (4 f64 per vertex), the light
  // (4 f64 per term), the kept indices, then the transfer.
  /** @type {Record<string, number>} */
  const a = {};
  let end = 0;
  for (const [key, bytes] of /** @type {[string, number][]} */ ([["acc", 32 * V], ["L", 32 * M], ["idx", 4 * M], ["indptr", 4 * (M + 1)],
    ["rows", 4 * nnz], ["q", bake.values.BYTES_PER_ELEMENT * nnz]])) {
    a[key] = end;
    end += align(bytes);
  }
  if (end > 2 ** 31) return null;
  const memory = new WebAssembly.Memory({ initial: Math.ceil(end / 65536) });
  const run = /** @type {(...a: number[]) => void} */ (new WebAssembly.Instance(new WebAssembly.Module(bytes), { e: { m: memory } }).exports.p);
  const { buffer } = memory;
  new Uint32Array(buffer, a.indptr, M + 1).set(bake.indptr);
  new Uint32Array(buffer, a.rows, nnz).set(bake.rows);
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
