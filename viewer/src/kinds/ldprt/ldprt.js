// LDPRT .glb files (prtkit ldprt -o X.glb; docs/ldprt.md, docs/format-bake.md "LDPRT bakes"):
// recognising one from its JSON chunk, checking extras.prtkit, and repacking the lobe
// attributes that three.js's GLTFLoader exposes into the lobe texture of prt_ldprt.vert,
// exactly as prtkit.render.ldprt_gl.LdprtGpuMesh packs it.
import { ViewerError } from "../../core/errors.js";
import { glbChunks } from "../../core/glb.js";
import { UNDECODED } from "../wavelet/wavelet_glb.js";

/** Highest SH order prt_ldprt.vert takes (its PRT_ORDER range). */
export const LDPRT_MAX_ORDER = 8;
/** Most lobes per vertex (prtkit.sh.MAX_LOBES). */
export const LDPRT_MAX_LOBES = 4;

/**
 * @typedef {object} LdprtInfo
 * @property {number} order SH order n (bands 0..n-1)
 * @property {number} lobes zonal lobes per vertex
 * @property {number} channels 1 or 3
 * @property {string} mode the fitted bake's transfer mode
 * @property {Record<string, unknown>} meta the fitted bake's metadata and the fit error
 */

/**
 * @typedef {object} LdprtFile
 * @property {"ldprt"} basis
 * @property {ArrayBuffer} buf the whole .glb (parsed again by GLTFLoader)
 * @property {string} name
 * @property {LdprtInfo} info
 */

/**
 * `meshes[0].extras.prtkit` of a .glb when it declares an LDPRT bake, else null.
 * @param {ArrayBuffer} buf
 * @returns {Record<string, unknown> | null}
 */
function ldprtExtras(buf) {
  if (buf.byteLength < 20) return null;
  const dv = new DataView(buf);
  if (dv.getUint32(0, true) !== 0x46546c67 || dv.getUint32(16, true) !== 0x4e4f534a) return null; // "glTF", "JSON"
  const len = dv.getUint32(12, true);
  if (20 + len > buf.byteLength) return null;
  try {
    const json = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 20, len)));
    const info = json?.meshes?.[0]?.extras?.prtkit;
    return info && typeof info === "object" && info.basis === "ldprt" ? info : null;
  } catch {
    return null;
  }
}

/**
 * True when the .glb is an LDPRT bake (`extras.prtkit.basis` "ldprt"); asked by kinds/sniff.ts only.
 * @param {ArrayBuffer} buf
 */
export function isLdprtGlb(buf) {
  return ldprtExtras(buf) !== null;
}

/**
 * The LDPRT file with its checked metadata (as prtkit.bakes.ldprt_glb.load_ldprt_glb checks it);
 * ViewerError otherwise.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @returns {LdprtFile}
 */
export function readLdprtGlb(buf, name) {
  const x = ldprtExtras(buf);
  const bad = (/** @type {string} */ msg) => new ViewerError("Unusable prtkit metadata", `${name}: ${msg}`);
  if (!x) throw bad("not an LDPRT .glb (no extras.prtkit with basis ldprt)");
  const packed = UNDECODED.find((e) => (glbChunks(buf)?.json?.extensionsUsed ?? []).includes(e));
  if (packed) throw bad(`compressed with ${packed}, which the viewer does not decode (prtkit relight and render read it)`);
  const order = Number(x.order), lobes = Number(x.lobes), channels = Number(x.channels);
  if (!Number.isInteger(order) || order < 1 || order > LDPRT_MAX_ORDER) throw bad(`order ${JSON.stringify(x.order)}: the viewer draws LDPRT orders 1..${LDPRT_MAX_ORDER}`);
  if (!Number.isInteger(lobes) || lobes < 1 || lobes > LDPRT_MAX_LOBES) throw bad(`lobes ${JSON.stringify(x.lobes)}: expected 1..${LDPRT_MAX_LOBES}`);
  if (channels !== 1 && channels !== 3) throw bad(`channels ${JSON.stringify(x.channels)}: expected 1 or 3`);
  const meta = x.meta && typeof x.meta === "object" ? /** @type {Record<string, unknown>} */ (x.meta) : {};
  return { basis: "ldprt", buf, name, info: { order, lobes, channels, mode: String(x.mode ?? "?"), meta } };
}

/**
 * @typedef {object} AttributeLike
 * @property {number} count
 * @property {number} itemSize
 * @property {(i: number, k: number) => number} getComponent
 */

/**
 * The lobe texels of prt_ldprt.vert: vertex v owns lobes * (1 + channels * chunks) texels, first its
 * lobe axes (x, y, z, 0), then for lobe i and channel c the chunks j = 0..ceil(order/4)-1 holding
 * z_l for l = 4j..4j+3 (the `_ldprt_z{i}_{c}_{j}` VEC4 attributes, zero past the order).
 * `attr(name)` returns the geometry attribute GLTFLoader made of glTF attribute `name` (lower-cased).
 * @param {LdprtInfo} info
 * @param {number} nVertices
 * @param {(name: string) => AttributeLike | undefined} attr
 * @param {string} fileName for messages
 * @returns {Float32Array} (nVertices * texels per vertex * 4) floats
 */
export function lobeTexels(info, nVertices, attr, fileName) {
  const { order, lobes, channels } = info;
  const chunks = Math.ceil(order / 4);
  const per = lobes * (1 + channels * chunks);
  const out = new Float32Array(nVertices * per * 4);
  /** @param {string} name @param {number} size */
  const need = (name, size) => {
    const a = attr(name.toLowerCase());
    if (!a || a.count !== nVertices || a.itemSize !== size) {
      throw new ViewerError("Unusable prtkit metadata", `${fileName}: attribute ${name} is missing or not ${size} floats per vertex`);
    }
    return a;
  };
  for (let i = 0; i < lobes; i++) {
    const ax = need(`_ldprt_axis${i}`, 3);
    for (let v = 0; v < nVertices; v++) for (let k = 0; k < 3; k++) out[(v * per + i) * 4 + k] = ax.getComponent(v, k);
    for (let c = 0; c < channels; c++) {
      for (let j = 0; j < chunks; j++) {
        const z = need(`_ldprt_z${i}_${c}_${j}`, 4);
        const t = lobes + (i * channels + c) * chunks + j;
        for (let v = 0; v < nVertices; v++) for (let k = 0; k < 4; k++) out[(v * per + t) * 4 + k] = z.getComponent(v, k);
      }
    }
  }
  for (let n = 0; n < out.length; n++) {
    if (!Number.isFinite(out[n])) throw new ViewerError("Unusable prtkit metadata", `${fileName}: a lobe holds NaN or Inf`);
  }
  return out;
}

/**
 * `L` (order^2 x 3, row k) packed as prtkit.render.pack_light for `uniform vec4 uLight[3 * quads]`:
 * element (c * quads + j) * 4 + e = L[4j + e, c], zero padded.
 * @param {Float64Array} L
 * @param {number} order
 * @param {Float32Array} out 3 * quads * 4 floats
 */
export function packLight(L, order, out) {
  const n2 = order * order, quads = Math.ceil(n2 / 4);
  out.fill(0);
  for (let c = 0; c < 3; c++) for (let k = 0; k < n2; k++) out[(c * quads) * 4 + k] = L[3 * k + c];
}
