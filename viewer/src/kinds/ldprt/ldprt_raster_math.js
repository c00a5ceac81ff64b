// The CPU half of the page's rasterised self-shadow (Kautz, Lehtinen & Aila 2004; docs/ldprt.md, "Animated
// self-shadow by rasterisation"), DOM-free: the hemisphere grid's tables as prtkit.transfer.hemi_grid builds
// them (concentric map + equal-area lift, 32 x 32 cells about the local +Y, the per-cell SH integrals of
// Y_k cos / pi by 8 x 8 samples), each pose skinned as prtkit.kinds.ldprt.animate_raster.skin_frames skins it
// (linear blend, normals by the blended 3x3, renormalised), each vertex's ray origin and local frame as
// prtkit.transfer.hemi_raster takes them (origin = p + 1e-4 diag n, frame Ry(alpha) Rx(beta) carrying +Y to n),
// and the (receiver, triangle) pairs the GPU rasterises: triangles with a corner within the radius of the
// origin and above its horizon, in vertex order.  ldprt_raster.ts runs the GPU passes on these.

/** Cells per side of a vertex's hemisphere grid (prtkit.transfer.hemi_grid.DEFAULT_GRID). */
export const HEMI_SIZE = 32;
/** Octahedral bins per side of the edge-plane LUT (hemi_grid.DEFAULT_LUT); the shader quantises to their centres. */
export const LUT_SIZE = 128;
/** Sub-samples per cell side of the SH table (hemi_grid.hemi_grid's `sub`). */
const SUB = 8;

/**
 * Real orthonormal SH of prtkit (docs/conventions.md: k = l(l+1)+m, no Condon-Shortley phase, +Y polar),
 * the recurrence of prtkit.sh.eval_basis / prtkit.glsl's prtEvalSH, in float64.
 * @param {number} x @param {number} y @param {number} z a unit direction
 * @param {number} order
 * @param {Float64Array} out order^2 values
 */
export function evalSH(x, y, z, order, out) {
  const xm = z, ym = x, zm = y;
  let cm = 1, sm = 0, qmm = 0.28209479177387814;
  for (let m = 0; m < order; m++) {
    if (m > 0) {
      qmm *= Math.sqrt((2 * m + 1) / (2 * m));
      const c2 = xm * cm - ym * sm;
      sm = xm * sm + ym * cm;
      cm = c2;
    }
    let p2 = 0, p1 = qmm;
    for (let l = m; l < order; l++) {
      let q;
      if (l === m) q = qmm;
      else if (l === m + 1) q = Math.sqrt(2 * m + 3) * zm * qmm;
      else {
        const a = Math.sqrt((4 * l * l - 1) / (l * l - m * m));
        const b = Math.sqrt(((l - 1) * (l - 1) - m * m) / (4 * (l - 1) * (l - 1) - 1));
        q = a * (zm * p1 - b * p2);
      }
      if (l > m) { p2 = p1; p1 = q; }
      const base = l * (l + 1);
      if (m === 0) out[base] = q;
      else { out[base + m] = q * Math.SQRT2 * cm; out[base - m] = q * Math.SQRT2 * sm; }
    }
  }
}

/**
 * The direction about +Y of square coordinates (u, v) in [0, 1] (hemi_grid.concentric_hemisphere).
 * @param {number} u @param {number} v
 * @returns {[number, number, number]}
 */
export function concentricHemisphere(u, v) {
  const a = 2 * u - 1, b = 2 * v - 1;
  let r, phi;
  if (Math.abs(a) > Math.abs(b)) { r = a; phi = 0.25 * Math.PI * b / (a === 0 ? 1 : a); }
  else { r = b; phi = 0.5 * Math.PI - 0.25 * Math.PI * a / (b === 0 ? 1 : b); }
  const x = r * Math.cos(phi), z = r * Math.sin(phi), r2 = x * x + z * z, s = Math.sqrt(Math.max(2 - r2, 0));
  return [x * s, 1 - r2, z * s];
}

/**
 * @typedef {object} HemiTables
 * @property {Float32Array} directions cell centres, 4 floats a texel, texel (i, j) of a HEMI_SIZE^2 texture at j * HEMI_SIZE + i
 * @property {Float32Array} table texel (q, c) of a quads x HEMI_SIZE^2 texture: the cell c = i * HEMI_SIZE + j's integrals of Y_4q..4q+3 cos / pi
 * @property {Float64Array} dc the table's first column (HEMI_SIZE^2), for tests
 */

/**
 * The grid's tables of prtkit.transfer.hemi_grid.hemi_grid(HEMI_SIZE, order), laid out for the shaders.
 * @param {number} order SH order 1..8
 * @returns {HemiTables}
 */
export function hemiTables(order) {
  const n = HEMI_SIZE, n2 = order * order, quads = Math.ceil(n2 / 4), cells = n * n;
  const directions = new Float32Array(4 * cells), table = new Float32Array(4 * quads * cells), dc = new Float64Array(cells);
  const y = new Float64Array(n2), acc = new Float64Array(n2);
  const w = (2 * Math.PI) / (cells * SUB * SUB) / Math.PI;
  for (let i = 0; i < n; i++) {
    for (let j = 0; j < n; j++) {
      const d = concentricHemisphere((i + 0.5) / n, (j + 0.5) / n);
      directions.set([d[0], d[1], d[2], 0], 4 * (j * n + i));
      acc.fill(0);
      for (let a = 0; a < SUB; a++) {
        for (let b = 0; b < SUB; b++) {
          const s = concentricHemisphere((i * SUB + a + 0.5) / (n * SUB), (j * SUB + b + 0.5) / (n * SUB));
          evalSH(s[0], s[1], s[2], order, y);
          const cos = Math.max(s[1], 0);
          for (let k = 0; k < n2; k++) acc[k] += y[k] * cos;
        }
      }
      const c = i * n + j;
      for (let k = 0; k < n2; k++) table[4 * (c * quads) + k] = acc[k] * w;
      dc[c] = acc[0] * w;
    }
  }
  return { directions, table, dc };
}

/**
 * Directions and the least-squares projection that turn a vertex's local transfer into world radiance with
 * no SH rotation matrix: a band-limited T_local(F^T w) sampled at `count` fixed directions d_s projects back
 * exactly, so B = sum_s T_local(F^T d_s) * W[s], W[s] = sum_k P[k, s] L[k] (prtkit.sh.rotate_euler_yxy's
 * result dotted with L, to rounding).  Fibonacci directions, P = (Y^T Y)^-1 Y^T.
 * @param {number} order
 * @returns {{ count: number, dirs: Float64Array, proj: Float64Array }} dirs (count x 3), proj (order^2 x count)
 */
export function projectionSamples(order) {
  const n2 = order * order, count = Math.max(2 * n2, 4);
  const dirs = new Float64Array(3 * count), Y = new Float64Array(count * n2), y = new Float64Array(n2);
  const golden = Math.PI * (3 - Math.sqrt(5));
  for (let s = 0; s < count; s++) {
    const yy = 1 - (2 * s + 1) / count, r = Math.sqrt(1 - yy * yy), ph = golden * s;
    dirs.set([r * Math.cos(ph), yy, r * Math.sin(ph)], 3 * s);
    evalSH(dirs[3 * s], yy, dirs[3 * s + 2], order, y);
    Y.set(y, s * n2);
  }
  // A = Y^T Y (n2 x n2), solved against Y^T by Gauss-Jordan with partial pivoting.
  const A = new Float64Array(n2 * n2), B = new Float64Array(n2 * count);
  for (let a = 0; a < n2; a++) {
    for (let b = 0; b < n2; b++) { let t = 0; for (let s = 0; s < count; s++) t += Y[s * n2 + a] * Y[s * n2 + b]; A[a * n2 + b] = t; }
    for (let s = 0; s < count; s++) B[a * count + s] = Y[s * n2 + a];
  }
  for (let c = 0; c < n2; c++) {
    let p = c;
    for (let r = c + 1; r < n2; r++) if (Math.abs(A[r * n2 + c]) > Math.abs(A[p * n2 + c])) p = r;
    for (let k = 0; k < n2; k++) { const t = A[c * n2 + k]; A[c * n2 + k] = A[p * n2 + k]; A[p * n2 + k] = t; }
    for (let k = 0; k < count; k++) { const t = B[c * count + k]; B[c * count + k] = B[p * count + k]; B[p * count + k] = t; }
    const inv = 1 / A[c * n2 + c];
    for (let k = 0; k < n2; k++) A[c * n2 + k] *= inv;
    for (let k = 0; k < count; k++) B[c * count + k] *= inv;
    for (let r = 0; r < n2; r++) {
      const f = A[r * n2 + c];
      if (r === c || f === 0) continue;
      for (let k = 0; k < n2; k++) A[r * n2 + k] -= f * A[c * n2 + k];
      for (let k = 0; k < count; k++) B[r * count + k] -= f * B[c * count + k];
    }
  }
  return { count, dirs, proj: B };
}

/**
 * The light at the sample directions: out[3 s + c] = sum_k proj[k, s] L[k, c] (L row k at 3k + c).
 * @param {{ count: number, proj: Float64Array }} ps
 * @param {ArrayLike<number>} L at least order^2 rows
 * @param {number} order
 * @param {Float32Array} out 3 * count floats
 */
export function sampleLight(ps, L, order, out) {
  const n2 = order * order;
  for (let s = 0; s < ps.count; s++) {
    for (let c = 0; c < 3; c++) { let t = 0; for (let k = 0; k < n2; k++) t += ps.proj[k * ps.count + s] * L[3 * k + c]; out[3 * s + c] = t; }
  }
}

/**
 * @typedef {object} Pose
 * @property {Float64Array} positions (V x 3) skinned
 * @property {Float64Array} normals (V x 3) unit
 * @property {Float32Array} frameTexels 4 texels a vertex: the ray origin, then the local frame's columns (the second is the normal)
 * @property {Float32Array} positionTexels 1 texel a vertex: the skinned position
 */

/**
 * Linear blend skinning of the rest pose by joint matrices `joints` (16 floats each, column-major, world x
 * inverse bind), then each vertex's origin and frame (hemi_raster.raster_masks' origins and local_frames).
 * @param {ArrayLike<number>} P rest positions (V x 3)
 * @param {ArrayLike<number>} N rest normals (V x 3)
 * @param {ArrayLike<number>} JI joint indices (V x 4)
 * @param {ArrayLike<number>} WT weights (V x 4)
 * @param {ArrayLike<number> | null} joints null: the rest pose as it is
 * @param {Pose} out
 */
export function skinPose(P, N, JI, WT, joints, out) {
  const V = out.positions.length / 3, p = out.positions, n = out.normals;
  const m = new Float64Array(12);
  for (let v = 0; v < V; v++) {
    const x = P[3 * v], y = P[3 * v + 1], z = P[3 * v + 2], nx = N[3 * v], ny = N[3 * v + 1], nz = N[3 * v + 2];
    if (joints) {
      m.fill(0);
      for (let k = 0; k < 4; k++) {
        const w = WT[4 * v + k];
        if (w === 0) continue;
        const b = 16 * JI[4 * v + k];
        for (let e = 0; e < 3; e++) for (let r = 0; r < 4; r++) m[4 * e + r] += w * joints[b + 4 * r + e]; // row e, column r
      }
      p[3 * v] = m[0] * x + m[1] * y + m[2] * z + m[3];
      p[3 * v + 1] = m[4] * x + m[5] * y + m[6] * z + m[7];
      p[3 * v + 2] = m[8] * x + m[9] * y + m[10] * z + m[11];
      n[3 * v] = m[0] * nx + m[1] * ny + m[2] * nz;
      n[3 * v + 1] = m[4] * nx + m[5] * ny + m[6] * nz;
      n[3 * v + 2] = m[8] * nx + m[9] * ny + m[10] * nz;
    } else {
      p.set([x, y, z], 3 * v);
      n.set([nx, ny, nz], 3 * v);
    }
    const len = Math.hypot(n[3 * v], n[3 * v + 1], n[3 * v + 2]) || 1;
    for (let k = 0; k < 3; k++) n[3 * v + k] /= len;
  }
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let v = 0; v < V; v++) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[3 * v + k]); hi[k] = Math.max(hi[k], p[3 * v + k]); }
  const eps = 1e-4 * Math.max(Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]), 1e-30); // geometry.raycast.ray_epsilon
  const f = out.frameTexels, q = out.positionTexels;
  for (let v = 0; v < V; v++) {
    const nx = n[3 * v], ny = n[3 * v + 1], nz = n[3 * v + 2];
    const al = Math.atan2(nx, nz), be = Math.acos(Math.min(Math.max(ny, -1), 1));
    const ca = Math.cos(al), sa = Math.sin(al), cb = Math.cos(be), sb = Math.sin(be);
    const o = 16 * v;
    for (let k = 0; k < 3; k++) f[o + k] = p[3 * v + k] + eps * n[3 * v + k];
    // Ry(alpha) Rx(beta) (prtkit.sh.euler_yxy_matrix, gamma 0), by columns
    f.set([ca, 0, -sa, 0, sa * sb, cb, ca * sb, 0, sa * cb, -sb, ca * cb, 0], o + 4);
    q.set([p[3 * v], p[3 * v + 1], p[3 * v + 2], 1], 4 * v);
  }
}

/**
 * The (receiver, triangle) pairs of a pose, vertex by vertex from `first`: each triangle with a corner within
 * `radius` of the vertex's origin (null: every triangle) and above its horizon, as hemi_raster's kernel keeps
 * them; the grid of pairGrid finds the candidates.  Written to `buf` as (v, t) floats until the next vertex's
 * pairs would not fit (a buffer of at least 2 T floats always takes one vertex); returns the next vertex
 * (`last` when done) and the pairs written.
 * @param {Pose} pose
 * @param {ArrayLike<number>} faces (T x 3)
 * @param {number | null} radius
 * @param {number} first
 * @param {number} last one past the last vertex of this batch
 * @param {PairGrid | null} grid from pairGrid(pose, faces, radius)
 * @param {Float32Array} buf
 * @returns {{ next: number, count: number }}
 */
export function pairs(pose, faces, radius, first, last, grid, buf) {
  const p = pose.positions, n = pose.normals, f = pose.frameTexels, T = faces.length / 3, r2 = radius === null ? Infinity : radius * radius;
  const chosen = new Int32Array(T);
  let count = 0;
  for (let v = first; v < last; v++) {
    const ox = f[16 * v], oy = f[16 * v + 1], oz = f[16 * v + 2], nx = n[3 * v], ny = n[3 * v + 1], nz = n[3 * v + 2];
    let k = 0;
    const test = (/** @type {number} */ t) => {
      let near = false, up = false;
      for (let q = 0; q < 3; q++) {
        const c = 3 * faces[3 * t + q], dx = p[c] - ox, dy = p[c + 1] - oy, dz = p[c + 2] - oz;
        if (dx * dx + dy * dy + dz * dz <= r2) near = true;
        if (dx * nx + dy * ny + dz * nz > 0) up = true;
      }
      if (near && up) chosen[k++] = t;
    };
    if (!grid) {
      for (let t = 0; t < T; t++) test(t);
    } else {
      const o = [ox, oy, oz], g = [0, 0, 0];
      for (let a = 0; a < 3; a++) g[a] = Math.min(Math.max(Math.floor((o[a] - grid.lo[a]) / grid.cell), 0), grid.dims[a] - 1);
      for (let dx = Math.max(g[0] - 1, 0); dx < Math.min(g[0] + 2, grid.dims[0]); dx++) {
        for (let dy = Math.max(g[1] - 1, 0); dy < Math.min(g[1] + 2, grid.dims[1]); dy++) {
          for (let dz = Math.max(g[2] - 1, 0); dz < Math.min(g[2] + 2, grid.dims[2]); dz++) {
            const key = (dx * grid.dims[1] + dy) * grid.dims[2] + dz;
            for (let i = grid.starts[key]; i < grid.starts[key + 1]; i++) test(grid.order[i]);
          }
        }
      }
    }
    if (2 * (count + k) > buf.length) return { next: v, count };
    for (let i = 0; i < k; i++) { buf[2 * count] = v; buf[2 * count + 1] = chosen[i]; count++; }
  }
  return { next: last, count };
}

/**
 * @typedef {object} PairGrid
 * @property {number[]} lo
 * @property {number} cell
 * @property {number[]} dims
 * @property {Int32Array} starts
 * @property {Int32Array} order
 */

/**
 * The centroid grid of hemi_raster._triangle_grid: cells at least radius + the largest centroid-corner
 * distance wide, at most 128 a side; null without a radius (every triangle is a candidate).
 * @param {Pose} pose
 * @param {ArrayLike<number>} faces
 * @param {number | null} radius
 * @returns {PairGrid | null}
 */
export function pairGrid(pose, faces, radius) {
  const T = faces.length / 3, p = pose.positions;
  if (radius === null || T === 0) return null;
  const cen = new Float64Array(3 * T);
  let reach = 0;
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let t = 0; t < T; t++) {
    for (let k = 0; k < 3; k++) cen[3 * t + k] = (p[3 * faces[3 * t] + k] + p[3 * faces[3 * t + 1] + k] + p[3 * faces[3 * t + 2] + k]) / 3;
    for (let q = 0; q < 3; q++) {
      const c = 3 * faces[3 * t + q];
      reach = Math.max(reach, Math.hypot(p[c] - cen[3 * t], p[c + 1] - cen[3 * t + 1], p[c + 2] - cen[3 * t + 2]));
    }
    for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], cen[3 * t + k]); hi[k] = Math.max(hi[k], cen[3 * t + k]); }
  }
  const extent = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  const cell = Math.max(radius + reach, extent / 128, 1e-30);
  const ijk = new Int32Array(3 * T), dims = [1, 1, 1];
  for (let t = 0; t < T; t++) for (let k = 0; k < 3; k++) { ijk[3 * t + k] = Math.min(Math.floor((cen[3 * t + k] - lo[k]) / cell), 127); dims[k] = Math.max(dims[k], ijk[3 * t + k] + 1); }
  const cells = dims[0] * dims[1] * dims[2], starts = new Int32Array(cells + 1), key = new Int32Array(T);
  for (let t = 0; t < T; t++) { key[t] = (ijk[3 * t] * dims[1] + ijk[3 * t + 1]) * dims[2] + ijk[3 * t + 2]; starts[key[t] + 1]++; }
  for (let c = 0; c < cells; c++) starts[c + 1] += starts[c];
  const fill = starts.slice(0, cells), order = new Int32Array(T);
  for (let t = 0; t < T; t++) order[fill[key[t]]++] = t;
  return { lo, cell, dims, starts, order };
}
