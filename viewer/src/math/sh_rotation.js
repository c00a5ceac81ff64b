// Rotation of real SH coefficient vectors in prtkit's convention
// (docs/conventions.md: index k = l(l+1)+m, no Condon-Shortley phase, +Y
// polar axis, band 1 proportional to (x, y, z)).
//
// A JavaScript port of prtkit.sh.rotation._band_blocks: the recurrence of
// Ivanic & Ruedenberg, J. Phys. Chem. 100 (1996) 6342, corrected in
// J. Phys. Chem. A 102 (1998) 9099 (the u, v, w / P formulation).  Because
// band 1 is proportional to (x, y, z), the band-1 block is R itself.
//
// Rotating a light by R gives L'(w) = L(R^T w): a feature that was at
// direction d is now at R d.  Plain ES module (no build step) so that
// `node --test` loads the very file the viewer bundles.
//
// Matrices are row-major arrays: R[3 * i + j] is row i, column j.

/** Degrees to radians. */
const RAD = Math.PI / 180;

/**
 * R = Ry(yaw) Rx(pitch) Rz(roll), degrees, each right-handed about the glTF
 * axis (prtkit.sh.euler_yxz; the CLI's --rotate Y,P,R).
 * @param {number} yawDeg
 * @param {number} [pitchDeg]
 * @param {number} [rollDeg]
 * @returns {number[]} row-major 3x3
 */
export function eulerYXZ(yawDeg, pitchDeg = 0, rollDeg = 0) {
  const cy = Math.cos(yawDeg * RAD), sy = Math.sin(yawDeg * RAD);
  const cp = Math.cos(pitchDeg * RAD), sp = Math.sin(pitchDeg * RAD);
  const cr = Math.cos(rollDeg * RAD), sr = Math.sin(rollDeg * RAD);
  const ry = [cy, 0, sy, 0, 1, 0, -sy, 0, cy];
  const rx = [1, 0, 0, 0, cp, -sp, 0, sp, cp];
  const rz = [cr, -sr, 0, sr, cr, 0, 0, 0, 1];
  return matMul3(matMul3(ry, rx), rz);
}

/**
 * Product of two row-major 3x3 matrices.
 * @param {ArrayLike<number>} a
 * @param {ArrayLike<number>} b
 * @returns {number[]}
 */
export function matMul3(a, b) {
  const out = new Array(9).fill(0);
  for (let i = 0; i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      let s = 0;
      for (let k = 0; k < 3; k++) s += a[3 * i + k] * b[3 * k + j];
      out[3 * i + j] = s;
    }
  }
  return out;
}

/**
 * Per-band rotation blocks for l = 0 .. order-1: block l is a row-major
 * Float64Array of (2l+1)^2 entries, entry (m + l, n + l) for -l <= m, n <= l.
 * @param {ArrayLike<number>} R row-major 3x3 rotation
 * @param {number} order SH order (bands 0 .. order-1), >= 1
 * @returns {Float64Array[]}
 */
export function bandBlocks(R, order) {
  if (!Number.isInteger(order) || order < 1) throw new RangeError(`order: expected an integer >= 1, got ${order}`);
  const blocks = [new Float64Array([1])];
  if (order === 1) return blocks;
  const r1 = Float64Array.from(R);
  blocks.push(r1);
  /** @param {number} i @param {number} j */
  const R1 = (i, j) => r1[3 * (i + 1) + (j + 1)];

  for (let l = 2; l < order; l++) {
    const prev = blocks[l - 1];
    const pw = 2 * l - 1; // width of the previous block
    /** @param {number} a @param {number} b */
    const M = (a, b) => prev[(a + l - 1) * pw + (b + l - 1)];
    /** @param {number} i @param {number} a @param {number} b */
    const P = (i, a, b) => {
      if (b === l) return R1(i, 1) * M(a, l - 1) - R1(i, -1) * M(a, -l + 1);
      if (b === -l) return R1(i, 1) * M(a, -l + 1) + R1(i, -1) * M(a, l - 1);
      return R1(i, 0) * M(a, b);
    };
    const w2 = 2 * l + 1;
    const cur = new Float64Array(w2 * w2);
    for (let m = -l; m <= l; m++) {
      const am = Math.abs(m);
      const d = m === 0 ? 1 : 0;
      for (let n = -l; n <= l; n++) {
        const denom = Math.abs(n) === l ? (2 * l) * (2 * l - 1) : (l + n) * (l - n);
        const u = Math.sqrt(((l + m) * (l - m)) / denom);
        const v = 0.5 * Math.sqrt(((1 + d) * (l + am - 1) * (l + am)) / denom) * (1 - 2 * d);
        const w = -0.5 * Math.sqrt((Math.max(l - am - 1, 0) * (l - am)) / denom) * (1 - d);
        let val = 0;
        if (u !== 0) val += u * P(0, m, n);
        if (v !== 0) {
          let V;
          if (m === 0) {
            V = P(1, 1, n) + P(-1, -1, n);
          } else if (m > 0) {
            const d1 = m === 1 ? 1 : 0;
            V = P(1, m - 1, n) * Math.sqrt(1 + d1) - P(-1, -m + 1, n) * (1 - d1);
          } else {
            const d1 = m === -1 ? 1 : 0;
            V = P(1, m + 1, n) * (1 - d1) + P(-1, -m - 1, n) * Math.sqrt(1 + d1);
          }
          val += v * V;
        }
        if (w !== 0) {
          const W = m > 0 ? P(1, m + 1, n) + P(-1, -m - 1, n) : P(1, m - 1, n) - P(-1, -m + 1, n);
          val += w * W;
        }
        cur[(m + l) * w2 + (n + l)] = val;
      }
    }
    blocks.push(cur);
  }
  return blocks;
}

/**
 * Rotate SH coefficients by R: the coefficients of g(w) = f(R^T w).
 * @param {ArrayLike<number>} coeffs order^2 * channels values, row k = l(l+1)+m, channel c at k * channels + c
 * @param {number} channels values per row (3 for an RGB light)
 * @param {ArrayLike<number>} R row-major 3x3 rotation
 * @param {Float64Array[]} [blocks] precomputed bandBlocks(R, order)
 * @returns {Float64Array}
 */
export function rotateSH(coeffs, channels, R, blocks) {
  const n2 = coeffs.length / channels;
  const order = Math.round(Math.sqrt(n2));
  if (!Number.isInteger(n2) || order * order !== n2 || order < 1) {
    throw new RangeError(`coeffs: ${coeffs.length} values is not order^2 x ${channels} for any order`);
  }
  const blk = blocks ?? bandBlocks(R, order);
  const out = new Float64Array(coeffs.length);
  for (let l = 0; l < order; l++) {
    const s = l * l, w = 2 * l + 1, b = blk[l];
    for (let i = 0; i < w; i++) {
      for (let c = 0; c < channels; c++) {
        let acc = 0;
        for (let j = 0; j < w; j++) acc += b[i * w + j] * coeffs[(s + j) * channels + c];
        out[(s + i) * channels + c] = acc;
      }
    }
  }
  return out;
}

/**
 * The full block-diagonal matrix (order^2 x order^2, row-major), for tests.
 * @param {ArrayLike<number>} R
 * @param {number} order
 * @returns {Float64Array}
 */
export function rotationMatrix(R, order) {
  const n = order * order;
  const out = new Float64Array(n * n);
  bandBlocks(R, order).forEach((b, l) => {
    const s = l * l, w = 2 * l + 1;
    for (let i = 0; i < w; i++) for (let j = 0; j < w; j++) out[(s + i) * n + (s + j)] = b[i * w + j];
  });
  return out;
}
