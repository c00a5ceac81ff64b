// Wavelet PRT in the browser (Ng, Ramamoorthi & Hanrahan 2003; docs/wavelet.md, docs/viewer.md
// "Wavelet bakes"): the .glb reader and the per-frame chain, each a port of prtkit's Python:
// * readWaveletGlb (wavelet_glb.js): prtkit.kinds.wavelet.glb (the transfer: PRTKIT_wavelet_transfer);
// * cubeSampler + environmentCube: prtkit.lights.wavelet.environment_cube (area-weighted
//   resampling of the equirect map on the cube, rotated first: L'(w) = L(R^T w));
// * forwardHaar: prtkit.wavelet.haar.forward_haar (orthonormal non-standard 2D Haar, Mallat layout);
// * selectionWeights + topK: prtkit.wavelet.approx (rank = |Lhat_i| x weight, ties to the lower index);
// * sparseProduct: prtkit.wavelet.SparseTransfer.dot (B = step x sum_k q Lhat_k).
// Pure functions on typed arrays, no DOM: the worker (through wavelet_fast.js, which keeps what does not
// change between frames, and wavelet_wasm.js, the product in WebAssembly) and node tests use them;
// isWaveletGlb is asked by kinds/sniff.ts only (the viewer's one sniffing place).
export { isWaveletGlb, readWaveletGlb } from "./wavelet_glb.js";

/**
 * @typedef {object} WaveletBake
 * @property {"wavelet"} basis
 * @property {string} name
 * @property {number} size cube face size N
 * @property {number} bits
 * @property {number} channels 1 or 3
 * @property {number} nVertices
 * @property {string} mode
 * @property {Record<string, any>} meta
 * @property {Float32Array} positions (V*3)
 * @property {Float32Array} normals (V*3)
 * @property {Uint32Array} index (3F)
 * @property {Uint32Array} indptr (6N^2+1)
 * @property {Uint32Array} rows (nnz) row = vertex*C + channel
 * @property {Int8Array|Int16Array|Float32Array} values (nnz) q
 * @property {Float32Array} step (V*C)
 */

/** @param {number} x @param {number} y */
const rectArea = (x, y) => Math.atan2(x * y, Math.sqrt(x * x + y * y + 1));

/**
 * Exact solid angles (S*S, row-major) of an S x S face (prtkit.wavelet.cube.grid_solid_angles).
 * @param {number} s
 */
export function gridSolidAngles(s) {
  const e = (/** @type {number} */ k) => (k / s) * 2 - 1;
  const out = new Float64Array(s * s);
  for (let t = 0; t < s; t++) {
    for (let c = 0; c < s; c++) {
      out[t * s + c] = rectArea(e(c + 1), e(t + 1)) - rectArea(e(c + 1), e(t)) - rectArea(e(c), e(t + 1)) + rectArea(e(c), e(t));
    }
  }
  return out;
}

/**
 * Unit glTF direction of face f at face-plane coordinates a (columns), b (rows) (prtkit.wavelet.cube).
 * @param {number} f @param {number} a @param {number} b
 * @returns {[number, number, number]}
 */
export function faceDirection(f, a, b) {
  const g = [
    [1, -b, -a], [-1, -b, a], [a, 1, b], [a, -1, -b], [a, -b, 1], [-a, -b, -1],
  ][f];
  const x = -g[0], y = g[1], z = g[2]; // GL lookup vector -> glTF direction
  const r = Math.hypot(x, y, z);
  return [x / r, y / r, z / r];
}

/**
 * @typedef {object} CubeSampler
 * @property {number} size N
 * @property {number} sub sub-texels per texel side
 * @property {Float32Array} dirs (6 N^2 sub^2 * 3), texel-major: texel p's sub-texels are p*sub^2 ..
 * @property {Float64Array} weights (6 N^2 sub^2) exact sub-texel solid angles
 * @property {Float64Array} texelWeight (6 N^2) their sum per texel
 */

/**
 * The sub-texel directions and solid angles of prtkit.wavelet.cube.supersample(N, sub).
 * @param {number} n @param {number} sub
 * @returns {CubeSampler}
 */
export function cubeSampler(n, sub) {
  const m = n * sub;
  const omega = gridSolidAngles(m);
  const s2 = sub * sub;
  const dirs = new Float32Array(6 * n * n * s2 * 3);
  const weights = new Float64Array(6 * n * n * s2);
  const texelWeight = new Float64Array(6 * n * n);
  for (let f = 0; f < 6; f++) {
    for (let t = 0; t < n; t++) {
      for (let s = 0; s < n; s++) {
        const p = (f * n + t) * n + s;
        for (let i = 0; i < sub; i++) {
          for (let j = 0; j < sub; j++) {
            const row = t * sub + i, col = s * sub + j;
            const d = faceDirection(f, ((col + 0.5) / m) * 2 - 1, ((row + 0.5) / m) * 2 - 1);
            const q = p * s2 + i * sub + j;
            dirs.set(d, 3 * q);
            weights[q] = omega[row * m + col];
            texelWeight[p] += omega[row * m + col];
          }
        }
      }
    }
  }
  return { size: n, sub, dirs, weights, texelWeight };
}

/**
 * Default sub-texels per side (prtkit.lights.wavelet._default_supersample for an equirect of height h).
 * @param {number} h @param {number} n
 */
export const defaultSupersample = (h, n) => Math.min(16, Math.max(2, Math.ceil(h / (2 * n))));

/**
 * Mean radiance per texel of the equirect map rotated by R (row-major 3x3): (3, 6 N^2) channel-major,
 * float64.  Bilinear lookups as prtkit.lights.envmap.sample_equirect at R^T d.
 * @param {Float32Array} rgba (H*W*4) row 0 = the image's top row
 * @param {number} w @param {number} h
 * @param {ArrayLike<number>} R
 * @param {CubeSampler} sp
 * @returns {Float64Array}
 */
export function environmentCube(rgba, w, h, R, sp) {
  const P = 6 * sp.size * sp.size;
  const s2 = sp.sub * sp.sub;
  const out = new Float64Array(3 * P);
  const { dirs, weights } = sp;
  const TWO_PI = 2 * Math.PI;
  const r0 = R[0], r1 = R[1], r2 = R[2], r3 = R[3], r4 = R[4], r5 = R[5], r6 = R[6], r7 = R[7], r8 = R[8];
  for (let p = 0; p < P; p++) {
    let r = 0, g = 0, b = 0;
    for (let k = p * s2; k < (p + 1) * s2; k++) {
      const dx = dirs[3 * k], dy = dirs[3 * k + 1], dz = dirs[3 * k + 2];
      // R^T d (numpy: d @ R).
      const x = dx * r0 + dy * r3 + dz * r6;
      const y = dx * r1 + dy * r4 + dz * r7;
      const z = dx * r2 + dy * r5 + dz * r8;
      let u = Math.atan2(z, x) / TWO_PI + 0.5;
      u -= Math.floor(u);
      const v = Math.acos(Math.max(-1, Math.min(1, y))) / Math.PI;
      const px = u * w - 0.5;
      const py = Math.max(0, Math.min(h - 1, v * h - 0.5));
      let x0 = Math.floor(px);
      const y0 = Math.min(Math.floor(py), h - 1);
      const fx = px - x0, fy = py - y0;
      x0 = ((x0 % w) + w) % w;
      const x1 = (x0 + 1) % w, y1 = Math.min(y0 + 1, h - 1);
      const i00 = 4 * (y0 * w + x0), i01 = 4 * (y0 * w + x1), i10 = 4 * (y1 * w + x0), i11 = 4 * (y1 * w + x1);
      const wk = weights[k];
      const a00 = (1 - fx) * (1 - fy), a01 = fx * (1 - fy), a10 = (1 - fx) * fy, a11 = fx * fy;
      r += wk * (rgba[i00] * a00 + rgba[i01] * a01 + rgba[i10] * a10 + rgba[i11] * a11);
      g += wk * (rgba[i00 + 1] * a00 + rgba[i01 + 1] * a01 + rgba[i10 + 1] * a10 + rgba[i11 + 1] * a11);
      b += wk * (rgba[i00 + 2] * a00 + rgba[i01 + 2] * a01 + rgba[i10 + 2] * a10 + rgba[i11 + 2] * a11);
    }
    const tw = sp.texelWeight[p];
    out[p] = r / tw;
    out[P + p] = g / tw;
    out[2 * P + p] = b / tw;
  }
  return out;
}

/**
 * In-place forward Haar of every N x N face in `x` (any number of faces back to back, row-major).
 * @param {Float64Array} x
 * @param {number} n
 */
export function forwardHaar(x, n) {
  const tmp = new Float64Array(n * n);
  for (let base = 0; base < x.length; base += n * n) {
    for (let m = n; m > 1; m >>= 1) {
      const h = m >> 1;
      for (let i = 0; i < h; i++) {
        for (let j = 0; j < h; j++) {
          const a = x[base + 2 * i * n + 2 * j], b = x[base + 2 * i * n + 2 * j + 1];
          const c = x[base + (2 * i + 1) * n + 2 * j], d = x[base + (2 * i + 1) * n + 2 * j + 1];
          const s = a + b, t = a - b, u = c + d, v = c - d;
          tmp[i * n + j] = 0.5 * (s + u);
          tmp[i * n + h + j] = 0.5 * (t + v);
          tmp[(h + i) * n + j] = 0.5 * (s - u);
          tmp[(h + i) * n + h + j] = 0.5 * (t - v);
        }
      }
      for (let i = 0; i < m; i++) for (let j = 0; j < m; j++) x[base + i * n + j] = tmp[i * n + j];
    }
  }
  return x;
}

/**
 * Ranking weights (6 N^2) for "area" (support solid angles, prtkit.wavelet.haar.support_solid_angles),
 * "none" (ones) or "transport" (mean |T_i| over the rows, SparseTransfer.column_weights).
 * @param {number} n
 * @param {string} weighting
 * @param {WaveletBake | null} bake
 */
export function selectionWeights(n, weighting, bake = null) {
  const M = 6 * n * n;
  const out = new Float64Array(M);
  if (weighting === "none") return out.fill(1);
  if (weighting === "transport") {
    if (!bake) throw new Error("transport weighting needs the bake");
    const rowsTotal = bake.nVertices * bake.channels;
    for (let i = 0; i < M; i++) {
      let s = 0;
      for (let j = bake.indptr[i]; j < bake.indptr[i + 1]; j++) s += Math.abs(bake.values[j]) * bake.step[bake.rows[j]];
      out[i] = s / rowsTotal;
    }
    return out;
  }
  if (weighting !== "area") throw new Error(`weighting ${weighting}: expected area, none or transport`);
  const omega = gridSolidAngles(n);
  const face = new Float64Array(n * n);
  face[0] = omega.reduce((a, b) => a + b, 0);
  for (let h = 1; h < n; h *= 2) {
    const k = n / h;
    for (let i = 0; i < h; i++) {
      for (let j = 0; j < h; j++) {
        let s = 0;
        for (let r = i * k; r < (i + 1) * k; r++) for (let c = j * k; c < (j + 1) * k; c++) s += omega[r * n + c];
        face[i * n + h + j] = face[(h + i) * n + j] = face[(h + i) * n + h + j] = s;
      }
    }
  }
  for (let f = 0; f < 6; f++) out.set(face, f * n * n);
  return out;
}

/**
 * The K best terms of a light (3, M) channel-major: indices ascending and their values (K*3, term-major).
 * @param {Float64Array} coeffs
 * @param {number} k
 * @param {Float64Array} weights
 * @returns {{ indices: Int32Array, values: Float64Array }}
 */
export function topK(coeffs, k, weights) {
  const M = weights.length;
  const score = new Float64Array(M);
  for (let i = 0; i < M; i++) {
    const r = coeffs[i], g = coeffs[M + i], b = coeffs[2 * M + i];
    score[i] = Math.sqrt(r * r + g * g + b * b) * weights[i];
  }
  // Ranked by score, ties to the lower index: everything above the K-th largest score, then the
  // indices at that score in ascending order (one native sort, no comparator calls).
  const n = Math.max(0, Math.min(k, M));
  const indices = new Int32Array(n);
  if (n > 0) {
    const thr = Float64Array.from(score).sort()[M - n];
    let c = 0;
    for (let i = 0; i < M; i++) if (score[i] > thr) c++;
    let ties = n - c;
    c = 0;
    for (let i = 0; i < M && c < n; i++) {
      if (score[i] > thr) indices[c++] = i;
      else if (score[i] === thr && ties > 0) { indices[c++] = i; ties--; }
    }
  }
  const values = new Float64Array(indices.length * 3);
  indices.forEach((i, t) => {
    values[3 * t] = coeffs[i];
    values[3 * t + 1] = coeffs[M + i];
    values[3 * t + 2] = coeffs[2 * M + i];
  });
  return { indices, values };
}

/**
 * Exit radiance (V*3, vertex-major) = step[row] * sum_k q[row, i_k] Lhat[k, c] (SparseTransfer.dot):
 * a 1-channel transfer meets all three colours, row 3v + c of a 3-channel one meets colour c.
 * @param {WaveletBake} bake
 * @param {Int32Array} indices
 * @param {Float64Array} values (K*3)
 * @param {Float32Array} [out]
 * @returns {Float32Array}
 */
export function sparseProduct(bake, indices, values, out) {
  const V = bake.nVertices, C = bake.channels;
  const acc = new Float64Array(3 * V);
  const { indptr, rows, values: q, step } = bake;
  for (let t = 0; t < indices.length; t++) {
    const i = indices[t];
    const l0 = values[3 * t], l1 = values[3 * t + 1], l2 = values[3 * t + 2];
    const end = indptr[i + 1];
    if (C === 1) {
      for (let j = indptr[i]; j < end; j++) {
        const r = 3 * rows[j], x = q[j];
        acc[r] += x * l0;
        acc[r + 1] += x * l1;
        acc[r + 2] += x * l2;
      }
    } else {
      const L = [l0, l1, l2];
      for (let j = indptr[i]; j < end; j++) acc[rows[j]] += q[j] * L[rows[j] % 3];
    }
  }
  const res = out ?? new Float32Array(3 * V);
  for (let r = 0; r < 3 * V; r++) res[r] = acc[r] * step[C === 1 ? (r / 3) | 0 : r];
  return res;
}
