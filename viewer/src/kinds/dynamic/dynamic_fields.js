// Shadow fields in the dynamic page (Zhou et al. 2005; docs/dynamic.md, "Shadow fields"): a port of
// prtkit.relight.shadow_field (local_table, field_occlusion, posed_occlusion, field_visibility) for the
// worker.  Each blocker's object occlusion field, (S, T, P, n^2) float32 SH of the blocked directions on
// concentric shells, is looked up trilinearly in (shell index = log r, polar angle, azimuth) of its table in
// per-direction frames F(u) (F = Ry(alpha) Rx(beta) carries +Y to u), weighted by r^2; turned back by the
// query direction's F, divided by r^2, rotated by the blocker's pose, and the blockers multiplied as SH
// (the triple product with the Gaunt coefficients the file carries, truncated to the order at each step).
// Plain ES module, no DOM.
import { glbChunks } from "../../core/glb.js";
import { bandBlocks, rotateSH } from "../../math/sh_rotation.js";

const SQRT_4PI = Math.sqrt(4 * Math.PI);

/**
 * @typedef {{ coeffs: number, grid: number[], radii: number[], center: number[], bound: number }} FieldDef
 *   a field as extras.prtkit_dynamic.fields lists it (coeffs: the accessor of its flat float32 coefficients)
 * @typedef {{ grid: number[], radii: Float64Array, logRadii: Float64Array, center: number[], table: Float64Array }} Field
 *   a field ready for look-ups: table (S, T, P, n^2) float64, r^2 O(F(u) w) (prtkit.relight.shadow_field.local_table)
 * @typedef {{ field: Field, R: number[], t: number[], s: number, blocks: Float64Array[] }} PosedField
 *   a blocker placed in a receiver's frame by x = s R p + t (R row-major), blocks = bandBlocks(R)
 */

/**
 * F = Ry(alpha) Rx(beta) with alpha = pi/2 - atan2(sin p, cos p), beta = atan2(sin t, cos t), row-major
 * (prtkit.relight.shadow_field.frame_angles): carries +Y to (sin t cos p, cos t, sin t sin p).
 * @param {number} cosT
 * @param {number} sinT
 * @param {number} cosP
 * @param {number} sinP
 * @returns {number[]}
 */
export function directionFrame(cosT, sinT, cosP, sinP) {
  const a = Math.PI / 2 - Math.atan2(sinP, cosP), b = Math.atan2(sinT, cosT);
  const ca = Math.cos(a), sa = Math.sin(a), cb = Math.cos(b), sb = Math.sin(b);
  return [ca, sa * sb, sa * cb, 0, cb, -sb, -sa, ca * sb, ca * cb];
}

const transpose = (/** @type {number[]} */ m) => [m[0], m[3], m[6], m[1], m[4], m[7], m[2], m[5], m[8]];

/**
 * The field's coefficients (flat float32, as the .glb holds them) and its table in per-direction frames.
 * @param {Float32Array} coeffs S T P n^2 values
 * @param {FieldDef} def
 * @returns {Field}
 */
export function prepareField(coeffs, def) {
  const [S, T, P, n2] = def.grid;
  if (coeffs.length !== S * T * P * n2 || def.radii.length !== S) throw new Error("a shadow field's size differs from its grid");
  const table = new Float64Array(coeffs.length);
  for (let t = 0; t < T; t++) {
    const th = (Math.PI * t) / (T - 1);
    for (let p = 0; p < P; p++) {
      const ph = (2 * Math.PI * p) / P;
      // O(F w) is O rotated by F^T (rotateSH by M gives f(M^T w)).
      const Ft = transpose(directionFrame(Math.cos(th), Math.sin(th), Math.cos(ph), Math.sin(ph)));
      const blocks = bandBlocks(Ft, Math.round(Math.sqrt(n2)));
      for (let s = 0; s < S; s++) {
        const at = ((s * T + t) * P + p) * n2;
        const rot = rotateSH(coeffs.subarray(at, at + n2), 1, Ft, blocks);
        const w = def.radii[s] * def.radii[s];
        for (let k = 0; k < n2; k++) table[at + k] = rot[k] * w;
      }
    }
  }
  const radii = Float64Array.from(def.radii);
  return { grid: def.grid, radii, logRadii: radii.map(Math.log), center: def.center, table };
}

/**
 * The fields of a dynamic scene .glb, each prepared (prepareField), in extras.prtkit_dynamic.fields order.
 * @param {ArrayBuffer} buf the .glb
 * @param {FieldDef[]} defs
 * @returns {Float32Array[]} each field's coefficients, copied out of the BIN chunk
 */
export function fieldCoefficients(buf, defs) {
  const chunks = glbChunks(buf);
  if (!chunks?.bin) throw new Error("the shadow fields' binary chunk is missing");
  const { json, bin } = chunks;
  return defs.map((d) => {
    const acc = json.accessors?.[d.coeffs];
    const view = acc ? json.bufferViews?.[acc.bufferView] : null;
    if (!acc || !view || acc.componentType !== 5126 || acc.type !== "SCALAR") throw new Error(`shadow field accessor ${d.coeffs} is not float SCALAR data`);
    const off = (view.byteOffset ?? 0) + (acc.byteOffset ?? 0);
    if (off + 4 * acc.count > bin.byteLength) throw new Error(`shadow field accessor ${d.coeffs} runs past the binary chunk`);
    return new Float32Array(bin.slice(off, off + 4 * acc.count));
  });
}

/**
 * O (n^2) at point (x, y, z) of the field's own frame (prtkit.relight.shadow_field.field_occlusion).
 * @param {Field} f
 * @param {number} x
 * @param {number} y
 * @param {number} z
 * @param {Float64Array} out n^2 values
 */
export function fieldOcclusion(f, x, y, z, out) {
  const [S, T, P, n2] = f.grid;
  const qx = x - f.center[0], qy = y - f.center[1], qz = z - f.center[2];
  const d = Math.sqrt(qx * qx + qy * qy + qz * qz);
  const ux = d > 0 ? qx / d : 0, uy = d > 0 ? qy / d : 1, uz = d > 0 ? qz / d : 0;
  const lr = f.logRadii, r = Math.max(d, f.radii[0]), lv = Math.log(r);
  let sx = S - 1; // np.interp: clamped to the last shell beyond it
  for (let i = 0; i < S - 1; i++) {
    if (lv <= lr[i + 1]) { sx = i + (lv - lr[i]) / (lr[i + 1] - lr[i]); break; }
  }
  const i0 = Math.min(Math.floor(sx), S - 2), fx = sx - i0;
  const ty = (Math.acos(Math.min(Math.max(uy, -1), 1)) / Math.PI) * (T - 1);
  const j0 = Math.min(Math.floor(ty), T - 2), fy = ty - j0;
  const az = Math.atan2(uz, ux), tau = 2 * Math.PI;
  const pz = ((((az % tau) + tau) % tau) / tau) * P;
  const k0f = Math.floor(pz), fz = pz - k0f;
  const k0 = ((k0f % P) + P) % P, k1 = (k0 + 1) % P;
  out.fill(0);
  const tab = f.table;
  for (let di = 0; di < 2; di++) {
    const wi = di ? fx : 1 - fx;
    for (let dj = 0; dj < 2; dj++) {
      const wj = dj ? fy : 1 - fy;
      for (let dk = 0; dk < 2; dk++) {
        const w = wi * wj * (dk ? fz : 1 - fz);
        const at = (((i0 + di) * T + (j0 + dj)) * P + (dk ? k1 : k0)) * n2;
        for (let k = 0; k < n2; k++) out[k] += w * tab[at + k];
      }
    }
  }
  const F = directionFrame(uy, Math.sqrt(ux * ux + uz * uz), ux, uz); // back from the query's frame F
  const back = rotateSH(out, 1, F);
  const inv = 1 / (r * r); // the table holds r^2 O
  for (let k = 0; k < n2; k++) out[k] = back[k] * inv;
}

/**
 * V (n^2) = prod_j (1 - O_j) at point (x, y, z) of a receiver's frame (prtkit.relight.shadow_field.field_visibility):
 * each blocker looked up at R^T (x - t) / s and rotated by R, the products truncated to the order.
 * @param {PosedField[]} blockers at least one
 * @param {number} x
 * @param {number} y
 * @param {number} z
 * @param {{ ijk: number[], values: number[] }} gaunt
 * @param {number} n2
 * @param {Float64Array} out n^2 values
 */
export function fieldVisibility(blockers, x, y, z, gaunt, n2, out) {
  const o = new Float64Array(n2), g = new Float64Array(n2);
  const { ijk, values } = gaunt;
  blockers.forEach((b, j) => {
    const { R, t, s } = b;
    const dx = x - t[0], dy = y - t[1], dz = z - t[2];
    fieldOcclusion(b.field, (R[0] * dx + R[3] * dy + R[6] * dz) / s, (R[1] * dx + R[4] * dy + R[7] * dz) / s, (R[2] * dx + R[5] * dy + R[8] * dz) / s, o);
    const rot = rotateSH(o, 1, R, b.blocks);
    for (let k = 0; k < n2; k++) g[k] = (k === 0 ? SQRT_4PI : 0) - rot[k];
    if (j === 0) { out.set(g); return; }
    const v = Float64Array.from(out);
    out.fill(0);
    for (let e = 0; e < values.length; e++) out[ijk[3 * e + 2]] += values[e] * v[ijk[3 * e]] * g[ijk[3 * e + 1]];
  });
}

/**
 * The blockers of receiver `o` in its frame: every other object's field posed by x_o = R_o^T (R_q s_q p + t_q - t_o) / s_o.
 * @param {number} o
 * @param {{ R: number[], t: number[], s: number }[]} poses
 * @param {(Field | null)[]} fields one per object (null: it casts nothing)
 * @param {number} order
 * @returns {PosedField[]}
 */
export function posedBlockers(o, poses, fields, order) {
  const { R: Ro, t: to, s: so } = poses[o];
  const out = [];
  for (let q = 0; q < poses.length; q++) {
    const field = fields[q];
    if (q === o || !field) continue;
    const { R: Rq, t: tq, s: sq } = poses[q];
    const R = new Array(9).fill(0);
    for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) R[3 * i + j] += Ro[3 * k + i] * Rq[3 * k + j];
    const d = [tq[0] - to[0], tq[1] - to[1], tq[2] - to[2]];
    const t = [0, 1, 2].map((a) => (Ro[a] * d[0] + Ro[3 + a] * d[1] + Ro[6 + a] * d[2]) / so);
    out.push({ field, R, t, s: sq / so, blocks: bandBlocks(R, order) });
  }
  return out;
}
