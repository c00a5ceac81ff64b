// The CPU half of the wavelet shadow fields in the page (docs/dynamic.md, "Wavelet shadow fields"; docs/viewer.md,
// "Dynamic scenes"): what prtkit.kinds.dynamic.wavelet_fields.shade_frame_wavelet computes per receiver and per
// (receiver vertex, blocker) before the texel loop, in float64 as there; the texel loop itself (the resampling reads,
// the product of the blockers, the texel sum with light and transfer) runs on the GPU (dynamic_wavelet_gpu.js).
// * waveletData: the fields' and lamps' sparse Haar samples and the meshes' transfer rows inverse-transformed once
//   (prtkit.relight.wavelet_lookup.pixel_samples; inverseHaar is prtkit.wavelet.haar.inverse_haar);
// * receiverLight: the world light cube turned into a receiver's frame by the same 2 x 2 nearest-texel
//   resampling, cut to its K best terms (area weighting) and back to pixels (wavelet_fields.receiver_light);
// * framePlan: per (receiver vertex, blocker) the look-up plan (wavelet_lookup.lookup_plan: shells' weights, the
//   4 samples per shell and their weights, perspective scales, the frame M = R F(u)), the support cone
//   (wavelet_field.support_cone) and the whole-blocker culls (wavelet_lookup.blocker_culls: below the horizon,
//   beyond a last shell of zeros, under half a texel), packed PLAN_VEC4 vec4s each for the shader; and per
//   (receiver vertex, lamp) the same plan for the lamp's wavelet source field, whose three channels are fields of
//   radiance (prtkit.relight.wavelet_source_field: posed_cubes with tiny=False, no half-texel cull).
// Pure functions on typed arrays (no DOM): the worker runs framePlan and receiverLight, node tests can too.
import { glbChunks } from "../../core/glb.js";
import { faceDirection, forwardHaar, gridSolidAngles, selectionWeights, topK } from "../wavelet/wavelet.js";

/** vec4s per (receiver vertex, blocker) in the plan texture (the layout is in framePlan). */
export const PLAN_VEC4 = 9;
/** Extra angle of the support cone in texels (prtkit.relight.wavelet_field.CULL_MARGIN_TEXELS). */
const CULL_MARGIN_TEXELS = 4.0;

/**
 * In-place inverse Haar of every N x N face in `x` (prtkit.wavelet.haar.inverse_haar, the same sums in order).
 * @param {Float64Array} x
 * @param {number} n
 */
export function inverseHaar(x, n) {
  const tmp = new Float64Array(n * n);
  for (let base = 0; base < x.length; base += n * n) {
    for (let m = 2; m <= n; m *= 2) {
      const h = m >> 1;
      for (let i = 0; i < h; i++) {
        for (let j = 0; j < h; j++) {
          const ll = x[base + i * n + j], lh = x[base + i * n + h + j];
          const hl = x[base + (h + i) * n + j], hh = x[base + (h + i) * n + h + j];
          const s = ll + hl, t = lh + hh, u = ll - hl, v = lh - hh;
          tmp[2 * i * n + 2 * j] = 0.5 * (s + t);
          tmp[2 * i * n + 2 * j + 1] = 0.5 * (s - t);
          tmp[(2 * i + 1) * n + 2 * j] = 0.5 * (u + v);
          tmp[(2 * i + 1) * n + 2 * j + 1] = 0.5 * (u - v);
        }
      }
      for (let i = 0; i < m; i++) for (let j = 0; j < m; j++) x[base + i * n + j] = tmp[i * n + j];
    }
  }
  return x;
}

/**
 * Sub-texel directions (6 N^2 sub^2 * 3, texel-major) and their weights normalised per texel, float64
 * (prtkit.wavelet.cube.supersample, w / w.sum per texel as the resampling uses them); texel centres (6 N^2 * 3).
 * @param {number} n @param {number} sub
 */
export function cubeGrid(n, sub) {
  const m = n * sub, s2 = sub * sub, M = 6 * n * n;
  const omega = gridSolidAngles(m);
  const dirs = new Float64Array(M * s2 * 3), weights = new Float64Array(M * s2), centres = new Float64Array(M * 3);
  for (let f = 0; f < 6; f++) {
    for (let t = 0; t < n; t++) {
      for (let s = 0; s < n; s++) {
        const p = (f * n + t) * n + s;
        centres.set(faceDirection(f, ((s + 0.5) / n) * 2 - 1, ((t + 0.5) / n) * 2 - 1), 3 * p);
        let sum = 0;
        for (let i = 0; i < sub; i++) for (let j = 0; j < sub; j++) sum += omega[(t * sub + i) * m + s * sub + j];
        for (let i = 0; i < sub; i++) {
          for (let j = 0; j < sub; j++) {
            const row = t * sub + i, col = s * sub + j, q = p * s2 + i * sub + j;
            dirs.set(faceDirection(f, ((col + 0.5) / m) * 2 - 1, ((row + 0.5) / m) * 2 - 1), 3 * q);
            weights[q] = omega[row * m + col] / sum;
          }
        }
      }
    }
  }
  return { n, sub, dirs, weights, centres, omegaMin: Math.min(...gridSolidAngles(n)) };
}

/**
 * Texel of direction (gx, gy, gz) (prtkit.wavelet.texel_kernel, the numba one, written out).
 * @param {number} gx @param {number} gy @param {number} gz @param {number} n
 */
export function texelOf(gx, gy, gz, n) {
  const ax = Math.abs(gx), ay = Math.abs(gy), az = Math.abs(gz);
  const face = ax >= ay && ax >= az ? (gx > 0 ? 0 : 1) : ay >= az ? (gy > 0 ? 2 : 3) : gz > 0 ? 4 : 5;
  const sc = face === 0 ? -gz : face === 1 ? gz : face === 5 ? -gx : gx;
  const tc = face === 2 ? gz : face === 3 ? -gz : -gy;
  let ma = face < 2 ? ax : face < 4 ? ay : az;
  if (ma === 0) ma = 1;
  const col = Math.min(Math.max(Math.floor(0.5 * (sc / ma + 1) * n), 0), n - 1);
  const row = Math.min(Math.max(Math.floor(0.5 * (tc / ma + 1) * n), 0), n - 1);
  return (face * n + row) * n + col;
}

/**
 * Accessor `index` of the .glb's JSON / BIN as a typed array of its SCALAR component type (5125 or 5126).
 * @param {any} json @param {ArrayBuffer} bin @param {number} index @param {number} count
 */
function scalars(json, bin, index, count) {
  const acc = json.accessors?.[index];
  const view = acc ? json.bufferViews?.[acc.bufferView] : null;
  if (!acc || !view || acc.type !== "SCALAR" || acc.count !== count || ![5125, 5126].includes(acc.componentType)) {
    throw new Error(`wavelet fields: accessor ${index} is not ${count} 32-bit SCALAR values`);
  }
  const off = (view.byteOffset ?? 0) + (acc.byteOffset ?? 0);
  if (off + 4 * count > bin.byteLength) throw new Error(`wavelet fields: accessor ${index} runs past the binary chunk`);
  const raw = bin.slice(off, off + 4 * count);
  return acc.componentType === 5125 ? new Uint32Array(raw) : new Float32Array(raw);
}

/**
 * One field entry's sample cubes in pixels (S T P x 6 N^2, float32 of the float64 inverse) and whether its last
 * shell is all zeros; `what` names it in errors.
 * @param {any} json @param {ArrayBuffer} bin @param {any} d @param {string} what @param {number} n
 * @returns {WaveletField}
 */
function fieldPixels(json, bin, d, what, n) {
  const M = 6 * n * n;
  const [S, T, P, K] = d.grid;
  const idx = scalars(json, bin, d.indices, S * T * P * K), val = scalars(json, bin, d.values, S * T * P * K);
  const pix = new Float32Array(S * T * P * M), row = new Float64Array(M);
  let lastZero = true;
  for (let r = 0; r < S * T * P; r++) {
    row.fill(0);
    for (let k = 0; k < K; k++) {
      const c = idx[r * K + k];
      if (c >= M) throw new Error(`wavelet fields: ${what} index ${c} is not below ${M}`);
      row[c] = val[r * K + k];
    }
    inverseHaar(row, n);
    pix.set(row, r * M);
    if (r >= (S - 1) * T * P) for (let p = 0; p < M; p++) if (row[p] !== 0) lastZero = false;
  }
  return { grid: d.grid, radii: d.radii, logRadii: d.radii.map(Math.log), center: d.center, bound: d.bound, lastZero, pix };
}

/**
 * The wavelet block's arrays, once: each field's sample cubes in pixels (S T P x 6 N^2, float32 of the float64
 * inverse), whether its last shell is all zeros, each source's three channels so (the grid of channel 0, lastZero
 * of all three), and each mesh's transfer rows in pixels (V x 6 N^2).
 * @param {ArrayBuffer} buf the .glb
 * @param {any} info its extras.prtkit_dynamic (method wavelet_fields)
 */
export function waveletData(buf, info) {
  const chunks = glbChunks(buf);
  if (!chunks?.bin) throw new Error("wavelet fields: the binary chunk is missing");
  const { json, bin } = chunks;
  const w = info.wavelet, n = w.size, M = 6 * n * n;
  /** @type {WaveletField[]} */
  // glTF writers drop empty lists: no `fields` is a scene where nothing casts (lamps and a floor), no `sources` one
  // where nothing emits; a mesh naming either is refused by prtkit view's check (wavelet_glb_read.py).
  const fields = (w.fields ?? []).map((/** @type {any} */ d, /** @type {number} */ j) => fieldPixels(json, bin, d, `field ${j}`, n));
  // A lamp's three channels are fields of radiance on one grid: one plan poses them (its cull: all three zero).
  const sources = (w.sources ?? []).map((/** @type {any} */ d, /** @type {number} */ j) => {
    const channels = d.channels.map((/** @type {any} */ c, /** @type {number} */ k) => fieldPixels(json, bin, c, `source ${j} channel ${k}`, n));
    return { ...channels[0], lastZero: channels.every((/** @type {WaveletField} */ c) => c.lastZero), channels };
  });
  const transfers = info.meshes.map((/** @type {any} */ me) => {
    const V = me.vertices, t = me.transfer;
    const ptr = scalars(json, bin, t.indptr, V + 1), nnz = ptr[V];
    const cols = scalars(json, bin, t.columns, nnz), vals = scalars(json, bin, t.values, nnz);
    const pix = new Float32Array(V * M), row = new Float64Array(M);
    for (let v = 0; v < V; v++) {
      row.fill(0);
      for (let k = ptr[v]; k < ptr[v + 1]; k++) {
        if (cols[k] >= M) throw new Error(`wavelet fields: transfer column ${cols[k]} is not below ${M}`);
        row[cols[k]] = vals[k];
      }
      inverseHaar(row, n);
      pix.set(row, v * M);
    }
    return pix;
  });
  return { n, M, fields, sources, transfers };
}

/**
 * @typedef {{ grid: number[], radii: number[], logRadii: number[], center: number[], bound: number, lastZero: boolean,
 *   pix: Float32Array }} WaveletField  a field of waveletData: its grid and its sample pixels
 */

/**
 * The K-term light (3 x 6 N^2 pixels, channel-major) a receiver turned by R (row-major) from the world sees:
 * L_i(w) = L(R w) resampled 2 x 2 nearest (the identity keeps the cube), Haar, top K area-weighted, inverse
 * (wavelet_fields.receiver_light, then shade_visible's wavelet_to_cube).
 * @param {Float64Array} cube the world light (3 x 6 N^2 mean radiance per texel)
 * @param {number[]} R @param {number} terms @param {ReturnType<typeof cubeGrid>} grid @param {Float64Array} weights
 */
export function receiverLight(cube, R, terms, grid, weights) {
  const { n, sub, dirs, weights: w } = grid, M = 6 * n * n, s2 = sub * sub;
  const identity = R.every((v, i) => v === (i % 4 === 0 ? 1 : 0));
  const turned = identity ? Float64Array.from(cube) : new Float64Array(3 * M);
  if (!identity) {
    // texel w of the receiver's frame reads the world at R w: frames M = R^T, so M^T d = R d
    for (let p = 0; p < M; p++) {
      let a0 = 0, a1 = 0, a2 = 0;
      for (let j = 0; j < s2; j++) {
        const q = p * s2 + j, dx = dirs[3 * q], dy = dirs[3 * q + 1], dz = dirs[3 * q + 2];
        const gx = -((dx * R[0] + dy * R[1]) + dz * R[2]);
        const gy = (dx * R[3] + dy * R[4]) + dz * R[5];
        const gz = (dx * R[6] + dy * R[7]) + dz * R[8];
        const t = texelOf(gx, gy, gz, n), wq = w[q];
        a0 = a0 + cube[t] * wq;
        a1 = a1 + cube[M + t] * wq;
        a2 = a2 + cube[2 * M + t] * wq;
      }
      turned[p] = a0;
      turned[M + p] = a1;
      turned[2 * M + p] = a2;
    }
  }
  forwardHaar(turned, n);
  const { indices, values } = topK(turned, terms, weights);
  const out = new Float64Array(3 * M);
  indices.forEach((i, k) => { out[i] = values[3 * k]; out[M + i] = values[3 * k + 1]; out[2 * M + i] = values[3 * k + 2]; });
  return inverseHaar(out, n);
}

/** The area weights of the light's top K (prtkit.wavelet.approx "area"). @param {number} n */
export const areaWeights = (n) => selectionWeights(n, "area");

/**
 * One receiver vertex's plan against one blocker: PLAN_VEC4 vec4s into `out` at `at` (all zero: skipped).
 * Layout: ids of shell 0 (4), of shell 1 (4), their weights (4, 4), [ws0, ws1, k0, k1], M row-major (9) and the
 * cone's cosine (3 vec4s), the cone's axis and the field's index.
 * @param {any} f the field (waveletData) @param {number} fi its index @param {number[]} R @param {number[]} tr
 * @param {number} sc the blocker in the receiver's frame: x = sc R p + tr
 * @param {number} px @param {number} py @param {number} pz the vertex @param {number} nx @param {number} ny @param {number} nz its normal
 * @param {number} n @param {number} omegaMin @param {Float32Array} out @param {number} at
 * @param {boolean} [tiny] cull a blocker under half a texel (not a source: a small far lamp must not go dark)
 */
export function vertexPlan(f, fi, R, tr, sc, px, py, pz, nx, ny, nz, n, omegaMin, out, at, tiny = true) {
  const [S, T, P] = f.grid, radii = f.radii, lr = f.logRadii, c = f.center;
  // local = (x - t) @ R / s
  const ax = px - tr[0], ay = py - tr[1], az = pz - tr[2];
  const lx = ((ax * R[0] + ay * R[3]) + az * R[6]) / sc, ly = ((ax * R[1] + ay * R[4]) + az * R[7]) / sc, lz = ((ax * R[2] + ay * R[5]) + az * R[8]) / sc;
  const qx = lx - c[0], qy = ly - c[1], qz = lz - c[2];
  const d = Math.sqrt((qx * qx + qy * qy) + qz * qz);
  const safe = d > 0;
  const ux = safe ? qx / d : 0, uy = safe ? qy / d : 1, uz = safe ? qz / d : 0;
  const lv = Math.log(Math.max(d, radii[0]));
  let x = S - 1; // np.interp, clamped beyond the last shell
  for (let i = 0; i < S - 1; i++) if (lv <= lr[i + 1]) { x = i + (lv - lr[i]) / (lr[i + 1] - lr[i]); break; }
  const i0 = Math.min(Math.floor(x), S - 2), fx = x - i0;
  const y = (Math.acos(Math.max(-1, Math.min(1, uy))) / Math.PI) * (T - 1);
  const j0 = Math.min(Math.floor(y), T - 2), fy = y - j0;
  let phi = Math.atan2(uz, ux) % (2 * Math.PI);
  if (phi < 0) phi += 2 * Math.PI;
  const z = (phi / (2 * Math.PI)) * P, k0f = Math.floor(z), fz = z - k0f;
  const k0 = k0f % P, k1 = (k0 + 1) % P;
  const shrink = [0, 1].map((di) => (d > 0 ? d : radii[i0 + di]) / radii[i0 + di]);
  // support cone
  const bound = f.bound * (1 + 1e-3);
  let full = d <= bound, angle = 0;
  for (let di = 0; di < 2; di++) {
    const rs = radii[i0 + di];
    full = full || rs <= bound;
    const tanA = bound / Math.sqrt(Math.max(rs * rs - bound * bound, 1e-300));
    angle = Math.max(angle, Math.atan(tanA / Math.max(shrink[di], 1e-12)));
  }
  angle += CULL_MARGIN_TEXELS * ((0.5 * Math.PI) / n);
  const lim = full || angle >= Math.PI ? -2 : Math.cos(Math.min(angle, Math.PI));
  const cx = sc * ((R[0] * c[0] + R[1] * c[1]) + R[2] * c[2]) + tr[0];
  const cy = sc * ((R[3] * c[0] + R[4] * c[1]) + R[5] * c[2]) + tr[1];
  const cz = sc * ((R[6] * c[0] + R[7] * c[1]) + R[8] * c[2]) + tr[2];
  const bx = cx - px, by = cy - py, bz = cz - pz;
  const dist = Math.sqrt((bx * bx + by * by) + bz * bz), na = dist > 0 ? dist : 1;
  const vx = bx / na, vy = by / na, vz = bz / na;
  // whole-blocker culls: below the horizon (exact), beyond a last shell of zeros (exact), under half a texel
  const cosAn = (vx * nx + vy * ny) + vz * nz;
  const half = Math.acos(Math.max(-1, Math.min(1, lim))) + 2 / n;
  let skip = lim > -2 && half < 0.5 * Math.PI && cosAn < -Math.sin(Math.min(half, 0.5 * Math.PI));
  if (f.lastZero && d >= radii[S - 1]) skip = true;
  const radius = sc * f.bound * (1 + 1e-3);
  const sinR = Math.min(1, radius / Math.max(dist, 1e-300));
  const solid = 2 * Math.PI * (1 - Math.sqrt(Math.max(0, 1 - sinR * sinR)));
  if (tiny && dist > radius && solid < 0.5 * omegaMin) skip = true;
  out.fill(0, at, at + 4 * PLAN_VEC4);
  if (skip) return;
  const wy = [1 - fy, fy], wz = [1 - fz, fz], kk = [k0, k1];
  for (let di = 0; di < 2; di++) {
    let cc = 0;
    for (let dj = 0; dj < 2; dj++) {
      for (let e = 0; e < 2; e++) {
        out[at + 4 * di + cc] = ((i0 + di) * T + (j0 + dj)) * P + kk[e];
        out[at + 8 + 4 * di + cc] = wy[dj] * wz[e];
        cc++;
      }
    }
  }
  out.set([1 - fx, fx, shrink[0], shrink[1]], at + 16);
  // M = R F(u), F's columns e_theta, u, e_phi
  const rho = Math.sqrt(ux * ux + uz * uz), ph = Math.atan2(uz, ux), cp = Math.cos(ph), sp = Math.sin(ph);
  const F = [uy * cp, ux, -sp, -rho, uy, 0, uy * sp, uz, cp];
  for (let i = 0; i < 3; i++) {
    for (let k = 0; k < 3; k++) out[at + 20 + 3 * i + k] = (R[3 * i] * F[k] + R[3 * i + 1] * F[3 + k]) + R[3 * i + 2] * F[6 + k];
  }
  out[at + 29] = lim;
  out.set([vx, vy, vz, fi], at + 32);
}

/**
 * A frame's plan (Vtot x NB x PLAN_VEC4 vec4s; NB = the casting objects, slot b blocker b, zero for itself), the
 * lamps' plan (Vtot x NS x PLAN_VEC4; NS = the emitting objects, slot s lamp s, zero for itself: the look-up of
 * the blockers without the half-texel cull, the plan's index that of the lamp's first channel among the GPU's
 * fields, after the `fields.length` blockers' fields), each object's light (objects x 6 N^2 vec4s, rgb), world
 * positions (Vtot x 3).
 * @param {{ positions: Float32Array, normals: Float32Array, field: number, lamp?: number }[]} objects
 * @param {{ R: number[], t: number[], s: number }[]} poses
 * @param {any[]} fields @param {Float64Array} cube the world light @param {number} terms
 * @param {ReturnType<typeof cubeGrid>} grid @param {Float64Array} weights
 * @param {any[]} [sources] the lamps' fields (waveletData's sources: grid and lastZero of the three channels)
 */
export function framePlan(objects, poses, fields, cube, terms, grid, weights, sources = []) {
  const n = grid.n, M = 6 * n * n;
  const casters = objects.map((o, i) => (o.field >= 0 ? i : -1)).filter((i) => i >= 0), NB = Math.max(1, casters.length);
  const lamps = objects.map((o, i) => ((o.lamp ?? -1) >= 0 ? i : -1)).filter((i) => i >= 0), NS = lamps.length;
  const total = objects.reduce((a, o) => a + o.positions.length / 3, 0);
  const plan = new Float32Array(total * NB * 4 * PLAN_VEC4), light = new Float32Array(objects.length * M * 4);
  const srcPlan = new Float32Array(total * NS * 4 * PLAN_VEC4);
  const positions = new Float32Array(3 * total);
  let base = 0;
  objects.forEach((o, i) => {
    const { R: Ri, t: ti, s: si } = poses[i];
    const L = receiverLight(cube, Ri, terms, grid, weights);
    for (let p = 0; p < M; p++) for (let ch = 0; ch < 3; ch++) light[4 * (i * M + p) + ch] = L[ch * M + p];
    // Object j in receiver i's frame: x_i = R_i^T (R_j s_j p + t_j - t_i) / s_i.
    const place = (/** @type {number} */ j) => {
      const { R: Rj, t: tj, s: sj } = poses[j];
      const R = new Array(9).fill(0), tr = [0, 0, 0];
      for (let a = 0; a < 3; a++) for (let b = 0; b < 3; b++) R[3 * a + b] = (Ri[a] * Rj[b] + Ri[3 + a] * Rj[3 + b]) + Ri[6 + a] * Rj[6 + b];
      const dx = tj[0] - ti[0], dy = tj[1] - ti[1], dz = tj[2] - ti[2];
      for (let a = 0; a < 3; a++) tr[a] = ((dx * Ri[a] + dy * Ri[3 + a]) + dz * Ri[6 + a]) / si;
      return { R, tr, s: sj / si };
    };
    const posed = casters.map((j) => (j === i ? null : { f: fields[objects[j].field], fi: objects[j].field, ...place(j) }));
    const lit = lamps.map((j) => {
      const k = /** @type {number} */ (objects[j].lamp);
      return j === i ? null : { f: sources[k], fi: fields.length + 3 * k, ...place(j) };
    });
    const P = o.positions, N = o.normals, V = P.length / 3;
    for (let v = 0; v < V; v++) {
      const x = P[3 * v], y = P[3 * v + 1], z = P[3 * v + 2];
      posed.forEach((b, k) => {
        const at = ((base + v) * NB + k) * 4 * PLAN_VEC4;
        if (b) vertexPlan(b.f, b.fi, b.R, b.tr, b.s, x, y, z, N[3 * v], N[3 * v + 1], N[3 * v + 2], n, grid.omegaMin, plan, at);
      });
      lit.forEach((b, k) => {
        const at = ((base + v) * NS + k) * 4 * PLAN_VEC4;
        if (b) vertexPlan(b.f, b.fi, b.R, b.tr, b.s, x, y, z, N[3 * v], N[3 * v + 1], N[3 * v + 2], n, grid.omegaMin, srcPlan, at, false);
      });
      for (let a = 0; a < 3; a++) positions[3 * (base + v) + a] = si * ((Ri[3 * a] * x + Ri[3 * a + 1] * y) + Ri[3 * a + 2] * z) + ti[a];
    }
    base += V;
  });
  return { plan, light, positions, NB, srcPlan, NS };
}
