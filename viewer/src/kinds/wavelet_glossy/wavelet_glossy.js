// Glossy wavelet PRT in the browser (Liu, Sloan, Shum & Snyder 2004; docs/wavelet.md "Glossy wavelet bakes",
// docs/viewer.md "Glossy wavelet bakes"): the .glb reader and the view-dependent half of the relight, ports
// of prtkit's Python:
// * readWaveletGlossyGlb: prtkit.kinds.wavelet_glossy.glb (the rows in PRTKIT_wavelet_transfer with
//   channels = R, read by the wavelet reader's own functions; the factored BRDF in PRTKIT_wavelet_glossy);
// * localFrames: prtkit.transfer.separable_brdf.local_frames (Duff et al. 2017, from the normal alone);
// * glossyShader: prtkit.relight.wavelet_glossy.shade_wavelet_glossy with view_directions and the bilinear
//   paraboloid lookup of SeparableBRDF.view (prtkit.transfer.separable_brdf.lookup).
// The view-independent half, y_r = T_r . L for the V R rows, is the wavelet kind's chain unchanged
// (wavelet_fast.js on rowsAsBake(bake)).  DOM-free: the page, its worker and node tests import it;
// isWaveletGlossyGlb is asked by kinds/sniff.ts only (the viewer's one sniffing place).
import { glbChunks } from "../../core/glb.js";
import {
  accessorReader, extensionArrays, followVertices, openBakeGlb, PRTKIT_WAVELET_TRANSFER, readBakeMesh, vertexIds,
} from "../wavelet/wavelet_glb.js";

export const PRTKIT_WAVELET_GLOSSY = "PRTKIT_wavelet_glossy";

/**
 * @typedef {object} WaveletGlossyBake
 * @property {"wavelet_glossy"} basis
 * @property {string} name
 * @property {number} size cube face size N
 * @property {number} bits
 * @property {number} nVertices V
 * @property {number} rowsPerVertex R = K + diffuseRow
 * @property {boolean} diffuseRow row 0 of a vertex is the exact diffuse row
 * @property {number} brdfTerms K
 * @property {number} brdfResolution M
 * @property {Float32Array} brdfView g_k (K*M*M): term-major, then paraboloid rows t, then columns s
 * @property {[number, number, number]} diffuse D (linear)
 * @property {[number, number, number]} specular S (linear)
 * @property {string} mode
 * @property {Record<string, any>} meta
 * @property {Float32Array} positions (V*3)
 * @property {Float32Array} normals (V*3)
 * @property {Uint32Array} index (3F)
 * @property {Uint32Array} indptr (6N^2+1)
 * @property {Uint32Array} rows (nnz) row = vertex*R + r
 * @property {Int8Array|Int16Array|Float32Array} values (nnz) q
 * @property {Float32Array} step (V*R)
 */

/**
 * True when the .glb declares a glossy wavelet bake (meshes[0].extras.prtkit.basis).
 * @param {ArrayBuffer} buf
 */
export function isWaveletGlossyGlb(buf) {
  const info = glbChunks(buf)?.json?.meshes?.[0]?.extras?.prtkit;
  return !!info && (info.basis === "wavelet_glossy" || info.format === "prtkit-wavelet-glossy-bake");
}

/** @param {unknown} c @param {string} what @param {(m: string) => Error} bad @returns {[number, number, number]} */
function colour(c, what, bad) {
  if (!Array.isArray(c) || c.length !== 3 || !c.every((x) => typeof x === "number" && Number.isFinite(x) && x >= 0)) {
    throw bad(`${PRTKIT_WAVELET_GLOSSY}.${what}: expected 3 finite values >= 0`);
  }
  return [c[0], c[1], c[2]];
}

/**
 * Read a glossy wavelet .glb written by prtkit (prtkit.kinds.wavelet_glossy.glb.save_wavelet_glossy_glb);
 * Error with the reason otherwise.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @returns {WaveletGlossyBake}
 */
export function readWaveletGlossyGlb(buf, name) {
  const { json, bin, info, prim, bad } = openBakeGlb(buf, name, "wavelet_glossy", "glossy wavelet");
  const ext = prim.extensions?.[PRTKIT_WAVELET_TRANSFER], ge = prim.extensions?.[PRTKIT_WAVELET_GLOSSY];
  for (const [key, e] of [[PRTKIT_WAVELET_TRANSFER, ext], [PRTKIT_WAVELET_GLOSSY, ge]]) {
    if (!e || typeof e !== "object") {
      throw bad(`glossy wavelet data missing: the primitive has no ${key} extension: a glTF tool without prtkit's extensions dropped it; re-bake`);
    }
  }
  const n = ext.cubeSize, R = ext.channels, V = ext.vertices, nnz = ext.nnz, bits = ext.bits;
  const K = ge.brdfTerms, Mb = ge.brdfResolution, d0 = ge.diffuseRow;
  if (!Number.isInteger(n) || n < 1 || n > 1024 || (n & (n - 1)) !== 0) throw bad(`cube_size ${n} is not a power of two`);
  if (![6, 7, 8, 16, 32].includes(bits)) throw bad(`bits ${bits}`);
  if (!Number.isInteger(K) || K < 1 || K > 64 || !Number.isInteger(Mb) || Mb < 4 || Mb > 64) throw bad(`brdfTerms ${K} (1..64), brdfResolution ${Mb} (4..64)`);
  if (typeof d0 !== "boolean" || ge.rowsPerVertex !== K + (d0 ? 1 : 0) || R !== ge.rowsPerVertex) {
    throw bad(`${PRTKIT_WAVELET_GLOSSY}.rowsPerVertex and ${PRTKIT_WAVELET_TRANSFER}.channels must both be brdfTerms + diffuseRow`);
  }
  const M = 6 * n * n;
  if (!Number.isInteger(V) || V < 1 || !Number.isInteger(nnz) || nnz < 0 || nnz > V * R * M) throw bad("vertices or nnz out of range");
  const reader = accessorReader(json, bin, bad);
  const vtype = bits <= 8 ? "int8" : bits === 16 ? "int16" : "float32";
  const t = extensionArrays(ext, reader, { M, V, C: R, nnz, vtype }, bad);
  if (t.indptr[0] !== 0 || t.indptr[M] !== nnz) throw bad("wavelet indptr must rise from 0 to nnz");
  for (let j = 0; j < nnz; j++) if (t.rows[j] >= V * R) throw bad(`wavelet rows: a row index lies outside 0..${V * R - 1}`);
  const g = reader(ge.brdfView, 1);
  if (g.count !== K * Mb * Mb || g.componentType !== 5126) throw bad(`${PRTKIT_WAVELET_GLOSSY}.brdfView: expected ${K * Mb * Mb} FLOAT (K M M)`);
  const brdfView = Float32Array.from(g.values);
  if (!brdfView.every(Number.isFinite)) throw bad(`${PRTKIT_WAVELET_GLOSSY}.brdfView: NaN or Inf`);
  const { positions, normals, index, nv } = readBakeMesh(json, prim, reader, bad);
  const ids = vertexIds(prim, ext, reader, nv, V, bad);
  if (ge.frameNormals !== undefined) {
    // The normals the frames were built from (NORMAL may be quantised across the frames' seam n.z = 0).
    const f = reader(ge.frameNormals, 3);
    if (f.count !== V || f.componentType !== 5126) throw bad(`${PRTKIT_WAVELET_GLOSSY}.frameNormals: expected ${V} FLOAT VEC3`);
    for (let j = 0; j < nv; j++) for (let c = 0; c < 3; c++) normals[3 * j + c] = f.values[3 * ids[j] + c];
  }
  const rows = followVertices({ ...t, nVertices: V }, ids, R, M); // file vertex j: rows ids[j] R + 0..R-1
  return {
    basis: "wavelet_glossy", name, size: n, bits, nVertices: nv, rowsPerVertex: R, diffuseRow: d0, brdfTerms: K,
    brdfResolution: Mb, brdfView, diffuse: colour(ge.diffuse, "diffuse", bad), specular: colour(ge.specular, "specular", bad),
    mode: String(info.mode), meta: info.meta ?? {}, positions, normals, index,
    indptr: rows.indptr, rows: rows.rows, values: rows.values, step: rows.step,
  };
}

/**
 * The V R rows as the 1-channel wavelet bake of V R "vertices" that the wavelet chain (wavelet_fast.js,
 * wavelet.js sparseProduct) relights: its colours are y (V*R*3), row v R + r at 3 (v R + r).
 * @param {WaveletGlossyBake} bake
 * @returns {import("../wavelet/wavelet.js").WaveletBake}
 */
export function rowsAsBake(bake) {
  return {
    basis: "wavelet", name: bake.name, size: bake.size, bits: bake.bits, channels: 1,
    nVertices: bake.nVertices * bake.rowsPerVertex, mode: bake.mode, meta: bake.meta,
    positions: new Float32Array(0), normals: new Float32Array(0), index: new Uint32Array(0),
    indptr: bake.indptr, rows: bake.rows, values: bake.values, step: bake.step,
  };
}

/**
 * Each normal's local frame (V*9, rows tangent, bitangent, normal; local = frame . w), float64, as
 * prtkit.transfer.separable_brdf.local_frames (the frames the bake's h_k and the relight's g_k use).
 * @param {ArrayLike<number>} normals (V*3)
 * @returns {Float64Array}
 */
export function localFrames(normals) {
  const V = normals.length / 3;
  const out = new Float64Array(9 * V);
  for (let v = 0; v < V; v++) {
    let x = normals[3 * v], y = normals[3 * v + 1], z = normals[3 * v + 2];
    const l = Math.max(Math.sqrt((x * x + y * y) + z * z), 1e-300);
    x /= l; y /= l; z /= l;
    const sign = z >= 0 ? 1 : -1;
    const a = -1 / (sign + z);
    const b = x * y * a;
    out.set([1 + sign * x * x * a, sign * b, -sign * x, b, sign + y * y * a, -y, x, y, z], 9 * v);
  }
  return out;
}

/**
 * The view-dependent half of the relight for one bake, frames built once: shade(y, eye, out) is the exit
 * radiance (V*3, float32) toward the eye point (3) from the row radiances y (V*R*3) of the worker:
 * B = D y_0 + S sum_k g_k(wo) y_{d+k}, wo = normalise(eye - x) in the vertex's local frame, summed in the
 * order of k in float64 (prtkit.relight.wavelet_glossy.shade_wavelet_glossy).  The g_k table is copied
 * texel-major (M^2, K), as SeparableBRDF's lookup gathers it, so a vertex's four texels are read in a row.
 * @param {WaveletGlossyBake} bake
 */
export function glossyShader(bake) {
  const frames = localFrames(bake.normals);
  const V = bake.nVertices, R = bake.rowsPerVertex, K = bake.brdfTerms, m = bake.brdfResolution;
  const d0 = bake.diffuseRow ? 1 : 0;
  const [D0, D1, D2] = bake.diffuse, [S0, S1, S2] = bake.specular;
  const P = bake.positions, mm = m * m;
  const tt = new Float64Array(mm * K);
  for (let k = 0; k < K; k++) for (let i = 0; i < mm; i++) tt[i * K + k] = bake.brdfView[k * mm + i];
  return {
    frames,
    /**
     * @param {ArrayLike<number>} y (V*R*3) @param {ArrayLike<number>} eye (3) @param {Float32Array} [out] (V*3)
     * @returns {Float32Array}
     */
    shade(y, eye, out) {
      const res = out ?? new Float32Array(3 * V);
      const ex = eye[0], ey = eye[1], ez = eye[2];
      for (let v = 0; v < V; v++) {
        let wx = ex - P[3 * v], wy = ey - P[3 * v + 1], wz = ez - P[3 * v + 2];
        const l = Math.sqrt(wx * wx + wy * wy + wz * wz) || 1;
        wx /= l; wy /= l; wz /= l;
        const f = 9 * v;
        const lx = (frames[f] * wx + frames[f + 1] * wy) + frames[f + 2] * wz;
        const ly = (frames[f + 3] * wx + frames[f + 4] * wy) + frames[f + 5] * wz;
        const lz = (frames[f + 6] * wx + frames[f + 7] * wy) + frames[f + 8] * wz;
        // The bilinear paraboloid lookup of prtkit.transfer.separable_brdf.lookup: below the horizon the rim's
        // value; the four texels' K values side by side.
        const z = Math.max(lz, 0);
        const u = lx / (1 + z), w = ly / (1 + z);
        const r = Math.sqrt(u * u + w * w);
        const s = r > 1 ? 1 / Math.max(r, 1e-300) : 1;
        const x = Math.min(Math.max((u * s + 1) * (0.5 * m) - 0.5, 0), m - 1);
        const yy = Math.min(Math.max((w * s + 1) * (0.5 * m) - 0.5, 0), m - 1);
        const x0 = Math.min(Math.floor(x), m - 2), y0 = Math.min(Math.floor(yy), m - 2);
        const fx = x - x0, fy = yy - y0;
        const x1 = Math.min(x0 + 1, m - 1), y1 = Math.min(y0 + 1, m - 1);
        const a = (y0 * m + x0) * K, b = (y0 * m + x1) * K, c = (y1 * m + x0) * K, e = (y1 * m + x1) * K;
        let s0 = 0, s1 = 0, s2 = 0;
        const base = 3 * R * v;
        for (let k = 0; k < K; k++) {
          const g = (tt[a + k] * (1 - fx) + tt[b + k] * fx) * (1 - fy) + (tt[c + k] * (1 - fx) + tt[e + k] * fx) * fy;
          const o = base + 3 * (d0 + k);
          s0 += g * y[o];
          s1 += g * y[o + 1];
          s2 += g * y[o + 2];
        }
        let rr = S0 * s0, gg = S1 * s1, bb = S2 * s2;
        if (d0) { rr += D0 * y[base]; gg += D1 * y[base + 1]; bb += D2 * y[base + 2]; }
        res[3 * v] = rr; res[3 * v + 1] = gg; res[3 * v + 2] = bb;
      }
      return res;
    },
  };
}
