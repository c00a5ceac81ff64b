// The per-frame wavelet chain as the worker runs it (issue 30; docs/viewer.md, "Wavelet bakes"): the
// steps of wavelet.js with what does not change between frames kept, and the costly ones rewritten:
// * the cube resampling (resampleCube): the sub-texel directions in float64 and their solid angles per
//   (map height, N), both angles of each lookup from one polynomial atan2 (no Math.atan2 / Math.acos),
//   the output buffer reused; in WebAssembly SIMD, two sub-texels a step (wavelet_wasm.js), where it runs;
// * the light's Haar coefficients for the last (map, rotation): a K or weighting change costs only
//   top K and the product, a turn of the light the resampling and the rest;
// * the ranking weights per weighting; top K by selecting the K-th largest score in O(6 N^2)
//   (topKSelect: the indices and values of wavelet.js topK, ties to the lower index);
// * the transfer copied once into a WebAssembly module's memory for the product (wavelet_wasm.js;
//   1-channel bakes, the JavaScript loop otherwise), bit for bit sparseProduct.
// The cube is prtkit.lights.wavelet.environment_cube's to ~1e-11 of its largest value (wavelet.js
// environmentCube, on float32 directions, to ~1e-6); top K, Haar and the product are exact.  DOM-free:
// the worker (wavelet_worker.js), the benchmark and the node tests call it.
import { ATAN, TAN_PI_8, wasmProduct, wasmResampler } from "./wavelet_wasm.js";
import { defaultSupersample, faceDirection, forwardHaar, gridSolidAngles, selectionWeights, sparseProduct, topK } from "./wavelet.js";
// The cube resampling without Math.atan2 / Math.acos (most of its time): both angles from one atan2
// written here, an octant reduction and a degree-15 odd polynomial (fitted for this file, max error
// 1.4e-13 rad), on float64 unit directions computed once per (N, sub).  The lookups, weights and
// summation order are environmentCube's (wavelet.js).
const [A0, A1, A2, A3, A4, A5, A6, A7] = ATAN;

/**
 * atan2(y, x) in [-pi, pi] to 1.4e-13 rad (0 at the origin).
 * @param {number} y @param {number} x
 * @example fastAtan2(1, -1) // ~ 3 pi / 4
 */
export function fastAtan2(y, x) {
  const ax = Math.abs(x), ay = Math.abs(y);
  let lo = ay > ax ? ax : ay, hi = ay > ax ? ay : ax, a = 0;
  if (lo > TAN_PI_8 * hi) { a = Math.PI / 4; const d = lo - hi; hi += lo; lo = d; } // atan(t) = pi/4 + atan((t-1)/(t+1))
  const t = hi > 0 ? lo / hi : 0, s = t * t, s2 = s * s;
  a += t * (A0 + A1 * s + s2 * (A2 + A3 * s) + s2 * s2 * (A4 + A5 * s + s2 * (A6 + A7 * s)));
  if (ay > ax) a = Math.PI / 2 - a;
  if (x < 0) a = Math.PI - a;
  return y < 0 ? -a : a;
}

/**
 * @typedef {object} ResampleTable
 * @property {number} size N
 * @property {number} sub sub-texels per texel side
 * @property {Float64Array} dirs (6 N^2 sub^2 * 3) unit directions, texel-major (cubeSampler's order)
 * @property {Float64Array} weights (6 N^2 sub^2) exact sub-texel solid angles
 * @property {Float64Array} texelWeight (6 N^2) their sum per texel
 */

/**
 * cubeSampler's sub-texels (prtkit.wavelet.cube.supersample) with the directions kept in float64.
 * @param {number} n @param {number} sub
 * @returns {ResampleTable}
 */
export function resampleTable(n, sub) {
  const m = n * sub, s2 = sub * sub;
  const omega = gridSolidAngles(m);
  const dirs = new Float64Array(6 * n * n * s2 * 3);
  const weights = new Float64Array(6 * n * n * s2);
  const texelWeight = new Float64Array(6 * n * n);
  for (let f = 0; f < 6; f++) {
    for (let row = 0; row < m; row++) {
      for (let col = 0; col < m; col++) {
        const p = (f * n + ((row / sub) | 0)) * n + ((col / sub) | 0);
        const q = p * s2 + (row % sub) * sub + (col % sub);
        dirs.set(faceDirection(f, ((col + 0.5) / m) * 2 - 1, ((row + 0.5) / m) * 2 - 1), 3 * q);
        weights[q] = omega[row * m + col];
      }
    }
  }
  // Summed in the sub-texels' order, as cubeSampler.
  for (let p = 0; p < 6 * n * n; p++) for (let k = p * s2; k < (p + 1) * s2; k++) texelWeight[p] += weights[k];
  return { size: n, sub, dirs, weights, texelWeight };
}

/**
 * environmentCube (wavelet.js) on a ResampleTable: mean radiance per texel of the equirect map rotated
 * by R (row-major 3x3, L'(w) = L(R^T w)), (3, 6 N^2) channel-major, written into `out` when given.
 * @param {Float32Array} rgba (H*W*4) row 0 = the image's top row
 * @param {number} w @param {number} h
 * @param {ArrayLike<number>} R
 * @param {ResampleTable} tb
 * @param {Float64Array} [out]
 * @returns {Float64Array}
 */
export function resampleCube(rgba, w, h, R, tb, out) {
  const P = 6 * tb.size * tb.size, s2 = tb.sub * tb.sub;
  const res = out ?? new Float64Array(3 * P);
  const { dirs, weights, texelWeight } = tb;
  const INV_2PI = 1 / (2 * Math.PI), INV_PI = 1 / Math.PI;
  const r0 = +R[0], r1 = +R[1], r2 = +R[2], r3 = +R[3], r4 = +R[4], r5 = +R[5], r6 = +R[6], r7 = +R[7], r8 = +R[8];
  for (let p = 0; p < P; p++) {
    let r = 0, g = 0, b = 0;
    for (let k = p * s2, e = k + s2; k < e; k++) {
      const dx = dirs[3 * k], dy = dirs[3 * k + 1], dz = dirs[3 * k + 2];
      const x = dx * r0 + dy * r3 + dz * r6; // R^T d (numpy: d @ R)
      const y = dx * r1 + dy * r4 + dz * r7;
      const z = dx * r2 + dy * r5 + dz * r8;
      // fastAtan2(z, x) and fastAtan2(hypot(x, z), y), written out (a call would not be inlined here
      // and would box its result), one division each, the polynomial by Estrin's scheme.
      const ax = Math.abs(x), az = Math.abs(z), ay = Math.abs(y), rho = Math.sqrt(x * x + z * z);
      let lo = az > ax ? ax : az, hi = az > ax ? az : ax, a = 0;
      if (lo > TAN_PI_8 * hi) { a = Math.PI / 4; const d = lo - hi; hi += lo; lo = d; }
      let t = hi > 0 ? lo / hi : 0, s = t * t, s2 = s * s;
      a += t * (A0 + A1 * s + s2 * (A2 + A3 * s) + s2 * s2 * (A4 + A5 * s + s2 * (A6 + A7 * s)));
      if (az > ax) a = Math.PI / 2 - a;
      if (x < 0) a = Math.PI - a;
      let u = (z < 0 ? -a : a) * INV_2PI + 0.5;
      if (u >= 1) u -= 1;
      lo = rho > ay ? ay : rho; hi = rho > ay ? rho : ay; a = 0;
      if (lo > TAN_PI_8 * hi) { a = Math.PI / 4; const d = lo - hi; hi += lo; lo = d; }
      t = hi > 0 ? lo / hi : 0; s = t * t; s2 = s * s;
      a += t * (A0 + A1 * s + s2 * (A2 + A3 * s) + s2 * s2 * (A4 + A5 * s + s2 * (A6 + A7 * s)));
      if (rho > ay) a = Math.PI / 2 - a; // the angle from the y axis, in [0, pi]
      const v = (y < 0 ? Math.PI - a : a) * INV_PI;
      const px = u * w - 0.5; // >= -0.5
      let py = v * h - 0.5;
      py = py < 0 ? 0 : py > h - 1 ? h - 1 : py;
      let x0 = ((px + 1) | 0) - 1; // floor, px + 1 > 0
      const y0 = py | 0;
      const fx = px - x0, fy = py - y0;
      if (x0 < 0) x0 += w;
      const x1 = x0 + 1 === w ? 0 : x0 + 1, y1 = y0 + 1 < h ? y0 + 1 : h - 1;
      const i00 = 4 * (y0 * w + x0), i01 = 4 * (y0 * w + x1), i10 = 4 * (y1 * w + x0), i11 = 4 * (y1 * w + x1);
      const wk = weights[k];
      const a00 = (1 - fx) * (1 - fy), a01 = fx * (1 - fy), a10 = (1 - fx) * fy, a11 = fx * fy;
      r += wk * (rgba[i00] * a00 + rgba[i01] * a01 + rgba[i10] * a10 + rgba[i11] * a11);
      g += wk * (rgba[i00 + 1] * a00 + rgba[i01 + 1] * a01 + rgba[i10 + 1] * a10 + rgba[i11 + 1] * a11);
      b += wk * (rgba[i00 + 2] * a00 + rgba[i01 + 2] * a01 + rgba[i10 + 2] * a10 + rgba[i11 + 2] * a11);
    }
    const tw = texelWeight[p];
    res[p] = r / tw;
    res[P + p] = g / tw;
    res[2 * P + p] = b / tw;
  }
  return res;
}

/**
 * The K-th smallest of `a` (0-based), reordering `a` in place (Hoare partitions, median of three).
 * @param {Float64Array} a @param {number} k
 */
function kthSmallest(a, k) {
  let lo = 0, hi = a.length - 1;
  while (hi > lo) {
    const x = a[lo], y = a[(lo + hi) >> 1], z = a[hi];
    const pivot = x < y ? (y < z ? y : x < z ? z : x) : x < z ? x : y < z ? z : y;
    let i = lo, j = hi;
    while (i <= j) {
      while (a[i] < pivot) i++;
      while (a[j] > pivot) j--;
      if (i <= j) { const t = a[i]; a[i] = a[j]; a[j] = t; i++; j--; }
    }
    if (k <= j) hi = j;
    else if (k >= i) lo = i;
    else return a[k];
  }
  return a[k];
}

/**
 * wavelet.js topK with the K-th largest score found by selection, O(M), not a sort: the same indices
 * (ascending) and values (K*3).  Scores that are not finite go to topK itself.
 * @param {Float64Array} coeffs (3, M) channel-major
 * @param {number} k
 * @param {Float64Array} weights (M)
 * @returns {{ indices: Int32Array, values: Float64Array }}
 */
export function topKSelect(coeffs, k, weights) {
  const M = weights.length;
  const n = Math.max(0, Math.min(k, M));
  const score = new Float64Array(M);
  for (let i = 0; i < M; i++) {
    const r = coeffs[i], g = coeffs[M + i], b = coeffs[2 * M + i];
    score[i] = Math.sqrt(r * r + g * g + b * b) * weights[i];
    if (!Number.isFinite(score[i])) return topK(coeffs, k, weights);
  }
  const indices = new Int32Array(n);
  if (n > 0) {
    const thr = kthSmallest(Float64Array.from(score), M - n);
    let c = 0;
    for (let i = 0; i < M; i++) if (score[i] > thr) c++;
    let ties = n - c;
    c = 0;
    for (let i = 0; i < M && c < n; i++) {
      if (score[i] > thr) indices[c++] = i;
      else if (score[i] === thr && ties > 0) { indices[c++] = i; ties--; }
    }
  }
  const values = new Float64Array(3 * n);
  for (let t = 0; t < n; t++) {
    const i = indices[t];
    values[3 * t] = coeffs[i];
    values[3 * t + 1] = coeffs[M + i];
    values[3 * t + 2] = coeffs[2 * M + i];
  }
  return { indices, values };
}

/**
 * @typedef {object} RelightFrame
 * @property {Float32Array} colours (V*3) exit radiance, vertex-major
 * @property {Int32Array} indices the K kept coefficients, ascending
 * @property {Float64Array} values (K*3) their light values
 * @property {number} ms the whole frame
 * @property {number} resampleMs the cube resampling (0 when the light's coefficients were reused)
 * @property {number} haarMs the Haar transform (0 when reused)
 * @property {number} topMs top K
 * @property {number} productMs the sparse product
 */

/**
 * A relighter for one bake: setEnvironment(rgba, w, h) once per map, then frame(R, K, weighting)
 * per frame (R row-major 3x3, rotating the map: L'(w) = L(R^T w)).  `wasm: false` keeps the
 * resampling and the product in JavaScript (the benchmark's side-by-side); `wasm` tells whether the
 * product runs in WebAssembly, `wasmCube` the resampling (wavelet_wasm.js wasmResampler).
 * @param {import("./wavelet.js").WaveletBake} bake
 * @param {{ wasm?: boolean }} [options]
 */
export function waveletRelighter(bake, { wasm = true } = {}) {
  const fast = wasm ? wasmProduct(bake) : null;
  const product = fast ?? ((/** @type {Int32Array} */ i, /** @type {Float64Array} */ v) => sparseProduct(bake, i, v));
  /** @type {{ rgba: Float32Array, w: number, h: number, sampler: ResampleTable, resample: ((R: ArrayLike<number>, out: Float64Array) => Float64Array) | null } | null} */
  let env = null;
  /** @type {{ key: string, coeffs: Float64Array } | null} */
  let light = null;
  const cubeBuf = new Float64Array(3 * 6 * bake.size * bake.size);
  /** @type {Map<string, Float64Array>} */
  const weights = new Map();
  return {
    wasm: fast !== null,
    wasmCube: false,
    /** @param {Float32Array} rgba (H*W*4) @param {number} w @param {number} h */
    setEnvironment(rgba, w, h) {
      const sub = defaultSupersample(h, bake.size);
      const sampler = env && env.sampler.sub === sub ? env.sampler : resampleTable(bake.size, sub);
      env = { rgba, w, h, sampler, resample: wasm ? wasmResampler(rgba, w, h, sampler) : null };
      this.wasmCube = env.resample !== null;
      light = null;
    },
    /**
     * @param {ArrayLike<number>} R @param {number} terms @param {string} weighting
     * @returns {RelightFrame}
     */
    frame(R, terms, weighting) {
      if (!env) throw new Error("frame before the environment");
      const t0 = performance.now();
      let resampleMs = 0, haarMs = 0;
      const key = Array.from(R).join(",");
      if (!light || light.key !== key) {
        const cube = env.resample ? env.resample(R, cubeBuf) : resampleCube(env.rgba, env.w, env.h, R, env.sampler, cubeBuf);
        const t1 = performance.now();
        forwardHaar(cube, bake.size);
        light = { key, coeffs: cube };
        resampleMs = t1 - t0;
        haarMs = performance.now() - t1;
      }
      const t2 = performance.now();
      let w = weights.get(weighting);
      if (!w) weights.set(weighting, (w = selectionWeights(bake.size, weighting, bake)));
      const { indices, values } = topKSelect(light.coeffs, terms, w);
      const t3 = performance.now();
      const colours = product(indices, values);
      const t4 = performance.now();
      return { colours, indices, values, ms: t4 - t0, resampleMs, haarMs, topMs: t3 - t2, productMs: t4 - t3 };
    },
  };
}
