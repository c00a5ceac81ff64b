// The wavelet bake's .glb reader (docs/format-bake.md, "Wavelet bakes as .glb"), a port of
// prtkit.kinds.wavelet.glb: the transfer is the primitive's vendor extension PRTKIT_wavelet_transfer
// (accessors indptr, rows, values, step), its rows numbered by the vertex attribute _prtkit_vertex, so a
// file that a glTF tool reordered (weld, reorder) or quantised (quantize: normalised attributes and a node
// translation and scale) reads as prtkit reads it.  Draco and meshopt data is refused by name (the viewer
// loads neither decoder).  Files of prtkit before the extension (the arrays in the BIN chunk after every
// bufferView, extras.prtkit.wavelet) still read.  wavelet.js re-exports both functions; isWaveletGlb is
// asked by kinds/sniff.ts only (the viewer's one sniffing place).  The accessor reader, the extension's arrays, the node
// placement, followVertices and openBakeGlb are exported for the glossy wavelet reader (kinds/wavelet_glossy/), whose rows
// are this extension with channels = R.
import { glbChunks } from "../../core/glb.js";
import { meshPlacement } from "../../core/node_placement.js";

export const PRTKIT_WAVELET_TRANSFER = "PRTKIT_wavelet_transfer";
/** The glTF extensions whose data the viewer does not decode. */
export const UNDECODED = ["KHR_draco_mesh_compression", "EXT_meshopt_compression"];
const TYPES = { uint32: Uint32Array, int8: Int8Array, int16: Int16Array, float32: Float32Array };
/** componentType -> typed array. */
const COMPONENTS = { 5120: Int8Array, 5121: Uint8Array, 5122: Int16Array, 5123: Uint16Array, 5125: Uint32Array, 5126: Float32Array };
const NCOMP = { SCALAR: 1, VEC2: 2, VEC3: 3, VEC4: 4 };

/**
 * True when the .glb declares a wavelet bake (meshes[0].extras.prtkit.basis).
 * @param {ArrayBuffer} buf
 */
export function isWaveletGlb(buf) {
  const c = glbChunks(buf);
  const info = c?.json?.meshes?.[0]?.extras?.prtkit;
  return !!info && (info.basis === "wavelet" || info.format === "prtkit-wavelet-bake");
}

/**
 * The parts of a prtkit bake .glb both wavelet readers start from: its JSON and BIN chunk, extras.prtkit (whose
 * basis must be `basis`), the first primitive and `bad`, which makes an Error naming the file.  A file that is
 * no binary glTF, not of `basis` (named `what` in the error), compressed by an extension the viewer does not
 * decode, or without a primitive throws.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @param {string} basis
 * @param {string} what
 */
export function openBakeGlb(buf, name, basis, what) {
  const c = glbChunks(buf);
  if (!c || !c.bin) throw new Error(`${name} is not a binary glTF with a BIN chunk`);
  const { json, bin } = c;
  const info = json.meshes?.[0]?.extras?.prtkit;
  const bad = (/** @type {string} */ m) => new Error(`${name}: ${m}`);
  if (!info || info.basis !== basis) throw bad(`not a prtkit ${what} bake`);
  const packed = UNDECODED.find((e) => (json.extensionsUsed ?? []).includes(e));
  if (packed) throw bad(`compressed with ${packed}, which the viewer does not decode (prtkit relight and render read it)`);
  const prim = json.meshes[0].primitives?.[0];
  if (!prim) throw bad("the bake's mesh has no primitive");
  return { json, bin, info, prim, bad };
}

/**
 * Read a wavelet .glb written by prtkit (prtkit.kinds.wavelet.glb.save_wavelet_glb); Error with the reason otherwise.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @returns {import("./wavelet.js").WaveletBake}
 */
export function readWaveletGlb(buf, name) {
  const { json, bin, info, prim, bad } = openBakeGlb(buf, name, "wavelet", "wavelet");
  const ext = prim.extensions?.[PRTKIT_WAVELET_TRANSFER];
  if (!ext && !info.wavelet) {
    throw bad(`wavelet data missing: the primitive has no ${PRTKIT_WAVELET_TRANSFER} extension: a glTF tool without prtkit's extension dropped it (glTF-Transform keeps it with --config viewer/gltf-transform/gltf-transform.config.mjs); re-bake`);
  }
  const src = ext ?? info;
  const n = ext ? ext.cubeSize : info.cube_size, C = src.channels, V = src.vertices, nnz = src.nnz, bits = src.bits;
  if (!Number.isInteger(n) || n < 1 || n > 1024 || (n & (n - 1)) !== 0) throw bad(`cube_size ${n} is not a power of two`);
  if (C !== 1 && C !== 3) throw bad(`channels ${C} (1 or 3)`);
  if (![6, 7, 8, 16, 32].includes(bits)) throw bad(`bits ${bits}`);
  if (!Number.isInteger(V) || V < 1 || !Number.isInteger(nnz) || nnz < 0 || nnz > V * C * 6 * n * n) throw bad("vertices or nnz out of range");
  const M = 6 * n * n;
  const reader = accessorReader(json, bin, bad);
  const vtype = bits <= 8 ? "int8" : bits === 16 ? "int16" : "float32";
  /** @type {{ indptr: Uint32Array, rows: Uint32Array, values: Int8Array | Int16Array | Float32Array, step: Float32Array }} */
  const t = ext ? extensionArrays(ext, reader, { M, V, C, nnz, vtype }, bad) : oldArrays(info, bin, { M, V, C, nnz, vtype }, bad);
  if (t.indptr[0] !== 0 || t.indptr[M] !== nnz) throw bad("wavelet indptr must rise from 0 to nnz");
  for (let j = 0; j < nnz; j++) if (t.rows[j] >= V * C) throw bad(`wavelet rows: a row index lies outside 0..${V * C - 1}`);
  const { positions, normals, index, nv } = readBakeMesh(json, prim, reader, bad);
  if (reader(prim.attributes?.NORMAL, 3).normalized) { // quantised normals (quantize, meshopt) back to unit length
    for (let i = 0; i < normals.length; i += 3) {
      const l = Math.hypot(normals[i], normals[i + 1], normals[i + 2]) || 1;
      for (let k = 0; k < 3; k++) normals[i + k] /= l;
    }
  }
  let bake = { indptr: t.indptr, rows: t.rows, values: t.values, step: t.step, nVertices: V };
  if (ext) {
    const ids = vertexIds(prim, ext, reader, nv, V, bad);
    bake = followVertices(bake, ids, C, M);
  } else if (nv !== V) {
    throw bad(`POSITION has ${nv} vertices, extras say ${V}`);
  }
  return {
    basis: "wavelet", name, size: n, bits, channels: C, nVertices: bake.nVertices, mode: String(info.mode), meta: info.meta ?? {},
    positions, normals, index, indptr: bake.indptr, rows: bake.rows, values: bake.values, step: bake.step,
  };
}

/**
 * A primitive's indices as glTF 2.0 (3.7.2.1) allows them: SCALAR UNSIGNED_BYTE/SHORT/INT, not normalised (read
 * as normalised they would all be 0, a wrong mesh with no error); as prtkit.io.gltf_indices.read_faces.
 * @param {unknown} i accessor index @param {ReturnType<typeof accessorReader>} reader @param {(m: string) => Error} bad
 */
export function readIndices(i, reader, bad) {
  const r = reader(i, 1);
  if (r.normalized || ![5121, 5123, 5125].includes(r.componentType)) throw bad(`indices: accessor ${String(i)} is not unsigned integers`);
  if (r.count % 3) throw bad(`indices: ${r.count} indices are not 3 per triangle`);
  return Uint32Array.from(r.values);
}

/**
 * The bake primitive's POSITION, NORMAL (VEC3, as stored) and indices, checked, the node's placement applied
 * to the positions (placeMesh); `nv` the vertex count.
 * @param {any} json @param {any} prim @param {ReturnType<typeof accessorReader>} reader @param {(m: string) => Error} bad
 */
export function readBakeMesh(json, prim, reader, bad) {
  const positions = Float32Array.from(reader(prim.attributes?.POSITION, 3).values);
  const normals = Float32Array.from(reader(prim.attributes?.NORMAL, 3).values);
  const index = readIndices(prim.indices, reader, bad);
  const nv = positions.length / 3;
  if (normals.length !== positions.length) throw bad("POSITION and NORMAL must be VEC3, one NORMAL per POSITION");
  for (let i = 0; i < index.length; i++) if (index[i] >= nv) throw bad("an index lies outside the vertices");
  placeMesh(json, positions, bad);
  return { positions, normals, index, nv };
}

/**
 * The vertex numbers (nv, in 0..V-1) of the attribute the extension names (_prtkit_vertex by default, two
 * UNSIGNED_SHORTs a vertex): file vertex j is the bake's vertex ids[j].
 * @param {any} prim @param {any} ext @param {ReturnType<typeof accessorReader>} reader @param {number} nv
 * @param {number} V @param {(m: string) => Error} bad
 */
export function vertexIds(prim, ext, reader, nv, V, bad) {
  const attr = String(ext.vertexAttribute ?? "_prtkit_vertex");
  const key = Object.keys(prim.attributes ?? {}).find((k) => k.toLowerCase() === attr.toLowerCase());
  if (key === undefined) throw bad(`wavelet data cannot be matched to the vertices: attribute ${attr} is missing (a tool dropped it); re-bake`);
  const a = reader(prim.attributes[key], 2);
  if (a.normalized || a.values.length !== 2 * nv) throw bad(`attribute ${attr} must hold one vertex number per vertex (two UNSIGNED_SHORTs)`);
  const ids = new Uint32Array(nv);
  for (let j = 0; j < nv; j++) {
    const id = a.values[2 * j] + 65536 * a.values[2 * j + 1];
    if (!Number.isInteger(id) || id < 0 || id >= V) throw bad(`attribute ${attr} must hold vertex numbers in 0..${V - 1}`);
    ids[j] = id;
  }
  return ids;
}

/**
 * Reads accessors of the .glb's JSON from its BIN chunk (buffer 0): any componentType, byteStride,
 * normalised integers as floats (glTF 2.0 section 3.11).
 * @param {any} json @param {ArrayBuffer} bin @param {(m: string) => Error} bad
 */
export function accessorReader(json, bin, bad) {
  /**
   * @param {unknown} i accessor index
   * @param {number} comps components expected per element
   * @returns {{ values: ArrayLike<number>, normalized: boolean, componentType: number, count: number }}
   */
  return (i, comps) => {
    const a = Number.isInteger(i) ? json.accessors?.[/** @type {number} */ (i)] : undefined;
    const v = a && json.bufferViews?.[a.bufferView];
    if (!a || !v || (v.buffer ?? 0) !== 0 || a.sparse) throw bad(`accessor ${i} is missing, sparse or outside the BIN chunk`);
    const T = COMPONENTS[/** @type {keyof typeof COMPONENTS} */ (a.componentType)];
    const k = NCOMP[/** @type {keyof typeof NCOMP} */ (a.type)];
    if (!T || k !== comps) throw bad(`accessor ${i}: ${a.type} of componentType ${a.componentType}, expected ${comps} components`);
    const size = T.BYTES_PER_ELEMENT, item = size * k, stride = v.byteStride || item;
    const start = (v.byteOffset ?? 0) + (a.byteOffset ?? 0);
    const count = a.count;
    if (!Number.isInteger(count) || count < 0 || (count && start + stride * (count - 1) + item > (v.byteOffset ?? 0) + v.byteLength) || (v.byteOffset ?? 0) + v.byteLength > bin.byteLength) {
      throw bad(`accessor ${i} runs past the end of its bufferView or of the BIN chunk`);
    }
    const dv = new DataView(bin);
    const get = {
      5120: (/** @type {number} */ o) => dv.getInt8(o), 5121: (/** @type {number} */ o) => dv.getUint8(o),
      5122: (/** @type {number} */ o) => dv.getInt16(o, true), 5123: (/** @type {number} */ o) => dv.getUint16(o, true),
      5125: (/** @type {number} */ o) => dv.getUint32(o, true), 5126: (/** @type {number} */ o) => dv.getFloat32(o, true),
    }[/** @type {keyof typeof COMPONENTS} */ (a.componentType)];
    const normalized = a.normalized === true && a.componentType !== 5126;
    const max = { 5120: 127, 5121: 255, 5122: 32767, 5123: 65535, 5125: 4294967295, 5126: 1 }[/** @type {keyof typeof COMPONENTS} */ (a.componentType)];
    const out = normalized ? new Float32Array(count * k) : new T(count * k);
    for (let e = 0; e < count; e++) {
      for (let j = 0; j < k; j++) {
        const x = get(start + e * stride + j * size);
        out[e * k + j] = normalized ? Math.max(x / max, -1) : x;
      }
    }
    return { values: out, normalized, componentType: a.componentType, count };
  };
}

/**
 * The four arrays of PRTKIT_wavelet_transfer (values 4 per VEC4 BYTE, 2 per VEC2 SHORT or 1 per FLOAT, padded).
 * @param {any} ext @param {ReturnType<typeof accessorReader>} reader
 * @param {{ M: number, V: number, C: number, nnz: number, vtype: string }} s @param {(m: string) => Error} bad
 */
export function extensionArrays(ext, reader, s, bad) {
  const per = s.vtype === "int8" ? 4 : s.vtype === "int16" ? 2 : 1;
  const vctype = s.vtype === "int8" ? 5120 : s.vtype === "int16" ? 5122 : 5126;
  /** @type {Record<string, [number, number, number]>} */
  const want = { indptr: [s.M + 1, 1, 5125], step: [s.V * s.C, 1, 5126] };
  if (s.nnz) Object.assign(want, { rows: [s.nnz, 1, 5125], values: [Math.ceil(s.nnz / per), per, vctype] });
  /** @type {Record<string, ArrayLike<number>>} */
  const got = {};
  for (const [key, [count, comps, ctype]] of Object.entries(want)) {
    const a = reader(ext[key], comps);
    if (a.count !== count || a.componentType !== ctype || a.normalized) throw bad(`${PRTKIT_WAVELET_TRANSFER}.${key}: expected ${count} elements of componentType ${ctype}`);
    got[key] = a.values;
  }
  const V = TYPES[/** @type {keyof typeof TYPES} */ (s.vtype)];
  return {
    indptr: Uint32Array.from(got.indptr), rows: Uint32Array.from(got.rows ?? []), step: Float32Array.from(got.step),
    values: /** @type {Int8Array | Int16Array | Float32Array} */ (V.from(Array.prototype.slice.call(got.values ?? [], 0, s.nnz))),
  };
}

/**
 * The arrays of the layout before the extension: after every bufferView, extras.prtkit.wavelet names them.
 * @param {any} info @param {ArrayBuffer} bin
 * @param {{ M: number, V: number, C: number, nnz: number, vtype: string }} s @param {(m: string) => Error} bad
 */
function oldArrays(info, bin, s, bad) {
  /** @type {Record<string, [number, string]>} */
  const want = { indptr: [s.M + 1, "uint32"], rows: [s.nnz, "uint32"], values: [s.nnz, s.vtype], step: [s.V * s.C, "float32"] };
  /** @type {Record<string, any>} */
  const arrays = {};
  for (const [key, [count, type]] of Object.entries(want)) {
    const b = info.wavelet?.[key];
    if (!b || b.count !== count || b.componentType !== type) throw bad(`wavelet ${key}: expected ${count} of ${type}`);
    const T = TYPES[/** @type {keyof typeof TYPES} */ (type)];
    if (b.byteOffset % 4 || b.byteOffset + count * T.BYTES_PER_ELEMENT > bin.byteLength) {
      throw bad(`wavelet data missing: ${key} lies outside the buffer (a glTF tool that rewrote this file of an earlier prtkit dropped it; re-bake)`);
    }
    arrays[key] = new T(bin, b.byteOffset, count);
  }
  return /** @type {any} */ (arrays);
}

/**
 * The world transform of the node holding mesh 0 applied to the positions: a translation and a uniform scale
 * (quantize's); a rotation, shear or mirror is refused (wavelet transfer does not rotate).
 * @param {any} json @param {Float32Array} positions @param {(m: string) => Error} bad
 */
export function placeMesh(json, positions, bad) {
  const refusal = () => "the bake's node has a rotation, shear, mirror or non-uniform scale: the transfer does not rotate (bake it in place)";
  const p = meshPlacement(json, bad, refusal);
  if (!p) return;
  if (p.turned) throw bad(refusal());
  const { s, t } = p;
  for (let i = 0; i < positions.length; i += 3) for (let k = 0; k < 3; k++) positions[i + k] = s * positions[i + k] + t[k];
}

/**
 * The transfer over the file's vertices: vertex j gets the rows of vertex ids[j] as prtkit wrote it
 * (prtkit.kinds.wavelet.glb_transfer.follow_vertices).
 * @param {{ indptr: Uint32Array, rows: Uint32Array, values: Int8Array | Int16Array | Float32Array, step: Float32Array, nVertices: number }} t
 * @param {Uint32Array} ids @param {number} C @param {number} M
 */
export function followVertices(t, ids, C, M) {
  const nv = ids.length;
  if (nv === t.nVertices && ids.every((id, j) => id === j)) return t;
  /** @type {number[][]} */
  const copies = Array.from({ length: t.nVertices }, () => []);
  ids.forEach((id, j) => copies[id].push(j));
  const indptr = new Uint32Array(M + 1);
  /** @type {number[]} */
  const rows = [];
  /** @type {number[]} */
  const values = [];
  for (let i = 0; i < M; i++) {
    /** @type {[number, number][]} */
    const col = [];
    for (let e = t.indptr[i]; e < t.indptr[i + 1]; e++) {
      const v = Math.floor(t.rows[e] / C), c = t.rows[e] % C;
      for (const j of copies[v]) col.push([j * C + c, t.values[e]]);
    }
    col.sort((a, b) => a[0] - b[0]);
    for (const [r, q] of col) {
      rows.push(r);
      values.push(q);
    }
    indptr[i + 1] = rows.length;
  }
  const step = new Float32Array(nv * C);
  for (let j = 0; j < nv; j++) for (let c = 0; c < C; c++) step[j * C + c] = t.step[ids[j] * C + c];
  const Values = /** @type {Int8ArrayConstructor | Int16ArrayConstructor | Float32ArrayConstructor} */ (t.values.constructor);
  return { indptr, rows: Uint32Array.from(rows), values: Values.from(values), step, nVertices: nv };
}
