// Source radiance fields in the dynamic page (Zhou et al. 2005, sections 3.2 and 4; docs/dynamic.md, "Source
// radiance fields"): a port of prtkit.kinds.dynamic.sources.shade_frame_sources with shadow fields.  A lamp
// (an emissive mesh) carries its radiance field, the SH (S, T, P, n^2) of the radiance arriving from it per
// colour channel on the shadow-field shells; each channel is a table like an occlusion field's, so it is
// prepared and looked up by dynamic_fields.js (prepareField, fieldOcclusion) and rotated by the lamp's pose.
// Per receiver vertex and lamp: S_c, times the visibility V = prod_j (1 - O_j) of every object other than the
// receiver and the lamp (fieldVisibility), dotted with the receiver's transfer: B_c = T_c . (S_c * V), the
// triple product by the Gaunt coefficients (T_c . S_c where nothing else blocks), times the albedo, added to
// the distant light's radiance.  A lamp does not light itself.  Plain ES module, no DOM.
import { rotateSH } from "../../math/sh_rotation.js";
import { fieldCoefficients, fieldOcclusion, fieldVisibility, posedBlockers, prepareField } from "./dynamic_fields.js";

/**
 * @typedef {{ coeffs: number[], grid: number[], radii: number[], center: number[], bound: number }} SourceDef
 *   a source as extras.prtkit_dynamic.sources lists it: coeffs, the accessors of its r, g, b channel tables
 * @typedef {import("./dynamic_fields.js").Field[]} Source  the three channel tables, prepared for look-ups
 */

/**
 * Check the sources block (dynamic.js checkDynamicInfo); `bad` makes the error.
 * @param {import("./dynamic.js").DynamicInfo} info
 * @param {(m: string) => Error} bad
 */
export function checkSources(info, bad) {
  const sources = info.sources ?? [];
  if (sources.length && info.method !== "fields") throw bad("source fields without shadow fields");
  for (const s of sources) {
    const g = s.grid;
    if (!Array.isArray(s.coeffs) || s.coeffs.length !== 3) throw bad("a source field needs three channel tables");
    if (!Array.isArray(g) || g.length !== 4 || g[3] !== info.order * info.order || g[0] < 2 || g[1] < 3 || g[2] < 4) throw bad(`source field grid ${g}`);
    if (!Array.isArray(s.radii) || s.radii.length !== g[0] || !Array.isArray(s.center) || s.center.length !== 3) throw bad("bad source field radii or centre");
  }
  for (const m of info.meshes ?? []) {
    m.source = m.source ?? -1;
    if (!(Number.isInteger(m.source) && m.source >= -1 && m.source < sources.length)) throw bad(`mesh source ${m.source}`);
  }
}

/**
 * Each source's three channel coefficients (flat float32), copied out of the .glb's BIN chunk.
 * @param {ArrayBuffer} buf
 * @param {SourceDef[]} defs
 * @returns {Float32Array[][]}
 */
export function sourceCoefficients(buf, defs) {
  return defs.map((d) => fieldCoefficients(buf, d.coeffs.map((c) => ({ ...d, coeffs: c }))));
}

/**
 * The sources ready for look-ups, one per source def.
 * @param {Float32Array[][]} coeffs sourceCoefficients
 * @param {SourceDef[]} defs
 * @returns {Source[]}
 */
export function prepareSources(coeffs, defs) {
  return defs.map((d, j) => coeffs[j].map((c, k) => prepareField(c, { ...d, coeffs: d.coeffs[k] })));
}

/**
 * Add the sources' radiance to `out.radiance` (what shadeScene wrote): every receiver, every source but itself.
 * @param {import("./dynamic.js").ShadeObject[]} objects
 * @param {import("./dynamic.js").Pose[]} poses
 * @param {import("./dynamic.js").DynamicInfo} info
 * @param {{ radiance: Float32Array }} out
 * @param {(import("./dynamic_fields.js").Field | null)[]} fields each object's shadow field (null: casts nothing)
 * @param {(Source | null)[]} sources each object's source (null: emits nothing)
 */
export function addSources(objects, poses, info, out, fields, sources) {
  const order = info.order, n2 = order * order, C = info.channels;
  const { ijk, values } = info.gaunt;
  const local = new Float64Array(n2), vis = new Float64Array(n2), w = new Float64Array(n2);
  let base = 0;
  objects.forEach((obj, o) => {
    const { positions: P, transfer: T, stride, albedo } = obj;
    const V = P.length / 3;
    sources.forEach((src, j) => {
      if (!src || j === o) return;
      // The lamp in the receiver's frame (one posed "blocker": its pose and rotation blocks), and the others.
      const [lamp] = posedBlockers(o, poses, sources.map((_, q) => (q === j ? src[0] : null)), order);
      const blockers = posedBlockers(o, poses, fields.map((f, q) => (q === j ? null : f)), order);
      const { R, t, s, blocks } = lamp;
      for (let v = 0; v < V; v++) {
        const x = P[3 * v], y = P[3 * v + 1], z = P[3 * v + 2];
        const dx = x - t[0], dy = y - t[1], dz = z - t[2];
        const lx = (R[0] * dx + R[3] * dy + R[6] * dz) / s, ly = (R[1] * dx + R[4] * dy + R[7] * dz) / s, lz = (R[2] * dx + R[5] * dy + R[8] * dz) / s;
        if (blockers.length) fieldVisibility(blockers, x, y, z, info.gaunt, n2, vis);
        for (let c = 0; c < 3; c++) {
          fieldOcclusion(src[c], lx, ly, lz, local);
          const S = rotateSH(local, 1, R, blocks);
          const off = v * stride + (C === 1 ? 0 : c * n2);
          // W_k = sum_ij G_ijk T_i V_j (T itself without blockers), then B_c = W . S_c.
          if (blockers.length) {
            w.fill(0);
            for (let e = 0; e < values.length; e++) w[ijk[3 * e + 2]] += values[e] * T[off + ijk[3 * e]] * vis[ijk[3 * e + 1]];
          } else for (let k = 0; k < n2; k++) w[k] = T[off + k];
          let b = 0;
          for (let k = 0; k < n2; k++) b += w[k] * S[k];
          out.radiance[3 * (base + v) + c] += albedo ? b * albedo[3 * v + c] : b;
        }
      }
    });
    base += V;
  });
}

/**
 * Add each lamp's glow and its own emitters' light on it (the .glb's `_selfLight`, fixed in its frame) to
 * `out.radiance`: prtkit.kinds.dynamic.self_light.scene_self_light, which prtkit animate adds to every frame.
 * @param {import("./dynamic.js").ShadeObject[]} objects
 * @param {{ radiance: Float32Array }} out
 */
export function addSelfLight(objects, out) {
  let base = 0;
  for (const obj of objects) {
    const own = obj.selfLight;
    if (own) for (let i = 0; i < own.length; i++) out.radiance[3 * base + i] += own[i];
    base += obj.positions.length / 3;
  }
}
