// The reader of a `prtkit bake` / `prtkit compress` .glb (docs/format-bake.md,
// docs/glossy.md, docs/compression.md), as prtkit.io.bakefile writes it: the
// mesh (POSITION, NORMAL, indices), dense transfer sets as VEC4 attributes
// (_prt0.., _prt_shadowed_0.., vectors or a glossy bake's matrices) and, for
// a CPCA-compressed bake, the mode's compressed form (_prtcluster, _prtw0..
// and the cluster tables).  GLTFLoader lowercases custom attribute names, so
// names listed in extras are looked up lowercased: older files that list
// _PRT0.. read the same.  Every check names what is wrong with the
// file, so the page can show it (ViewerError).
//
// Plain ES module with JSDoc types (checked by tsc) so that `node --test`
// loads the very file the viewer bundles: viewer/tests/bake_glb.test.mjs
// compares what it reads with numpy's reading of the same bakes as .npz.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { ViewerError } from "../../core/errors.js";
import { glbChunks } from "../../core/glb.js";
import { UNDECODED } from "../wavelet/wavelet_glb.js";
import { clusterTables, vertexTexels } from "../../math/cpca.js";
import { materialFromMeta } from "../../math/glossy.js";
import { dequantInPlace, dequantOf } from "../../math/glossy_quant.js";

/** prtkit.io.bakefile.CONVENTION */
export const CONVENTION_BAKE = "prtkit-sh-v1";
export const BAKE_HINT = "Bake one with: prtkit bake MESH.ply -o model.glb";
/** The highest glossy order the viewer shades: prtkit's glossy baker's (transfer.GLOSSY_ORDER.hi) and the engine's. */
export const GLOSSY_MAX_ORDER = 10;

/**
 * extras.prtkit of the bake's mesh.
 * @typedef {object} PrtMeta
 * @property {string} [format]
 * @property {number} [version]
 * @property {string} [convention]
 * @property {number} order
 * @property {number} channels
 * @property {string} mode
 * @property {Record<string, string[]>} [sets]
 * @property {Record<string, unknown>} [meta]
 * @property {Record<string, unknown>} [compression]
 * @property {Record<string, unknown>} [quantization]
 */

/**
 * The compressed form of a CPCA bake's mode (extras.prtkit.compression), as read from the .glb.
 * @typedef {object} Compressed
 * @property {import("../../math/cpca.js").Cpca} ct
 * @property {import("../../math/cpca.js").CpcaTables} tables
 * @property {number} bits 8, 16 or 32
 * @property {Int32Array} labels the cluster of each vertex (V)
 * @property {Float32Array} weights the stored weights, V * M row-major (integers for 8/16 bits)
 * @property {Float32Array} vertexData per-vertex texels of prt_cpca.vert's uVertexData: (cluster, w_0..w_{M-1}) padded to vec4s
 * @property {number} vquads texels per vertex
 */

/**
 * @typedef {object} Bake
 * @property {string} name
 * @property {PrtMeta} meta
 * @property {number} order
 * @property {number} channels
 * @property {number} quads ceil(order^2 / 4)
 * @property {import("../../math/glossy.js").GlossyMaterial | null} glossy the glossy material (meta.material) of a matrix bake, null for a diffuse one
 * @property {number} perChannel floats per vertex and channel in a set: order^2 (vectors) or order^4 (matrices)
 * @property {Float32Array} positions V * 3
 * @property {Float32Array | null} normals unit vertex normals (NORMAL) V * 3, read for glossy bakes only
 * @property {THREE.BufferAttribute} index the triangles' vertex indices (F * 3)
 * @property {number} nVertices
 * @property {THREE.Vector3} centre bounding-sphere centre (prtkit.render.gl.bounding_sphere)
 * @property {number} radius bounding-sphere radius
 * @property {THREE.BufferGeometry} geometry as GLTFLoader read it (the dense sets' attributes)
 * @property {Record<string, string[]>} sets the dense sets' attribute names (a compressed bake's mode is not among them)
 * @property {Compressed | null} compressed the CPCA data of the mode's set, null for an uncompressed bake
 */

/** @param {unknown} e */
const why = (e) => (e instanceof Error ? e.message : String(e));

/**
 * The first object under (and including) root for which pred holds.
 * @param {THREE.Object3D} root
 * @param {(o: THREE.Object3D) => boolean} pred
 * @returns {THREE.Object3D | null}
 */
function findObject(root, pred) {
  /** @type {THREE.Object3D | null} */
  let found = null;
  root.traverse((o) => {
    if (!found && pred(o)) found = o;
  });
  return found;
}

/**
 * Reads a bake .glb; throws ViewerError saying what is wrong with a file that is not a usable bake.
 * @param {ArrayBuffer} buffer the file's bytes
 * @param {string} name the file name, for the messages
 * @returns {Promise<Bake>}
 */
export async function readBake(buffer, name) {
  // GLTFLoader's own error for these names no extension ("No DRACOLoader instance provided").
  const packed = UNDECODED.find((e) => (glbChunks(buffer)?.json?.extensionsUsed ?? []).includes(e));
  if (packed) throw new ViewerError(`${name} is compressed with ${packed}`, `The viewer does not decode ${packed} (prtkit relight and render read it).`);
  let gltf;
  try {
    gltf = await new GLTFLoader().parseAsync(buffer, "");
  } catch (e) {
    throw new ViewerError(`${name} is not a readable glTF file`,
      `${why(e)}. The viewer reads the .glb files written by prtkit bake. ${BAKE_HINT}`);
  }
  const holder = findObject(gltf.scene, (o) => !!o.userData && typeof o.userData.prtkit === "object" && !!o.userData.prtkit);
  if (!holder) {
    throw new ViewerError(`${name} holds no PRT data`,
      `It is a glTF file, but its mesh has no extras.prtkit block (the transfer vectors and their metadata that prtkit bake writes). ${BAKE_HINT}`);
  }
  const mesh = /** @type {THREE.Mesh | null} */ (findObject(holder, (o) => !!(/** @type {THREE.Mesh} */ (o).isMesh)));
  /** @param {string} msg */
  const bad = (msg) => new ViewerError(`${name}: unusable prtkit metadata`, msg);
  const meta = /** @type {PrtMeta} */ (holder.userData.prtkit);
  if (meta.format !== undefined && meta.format !== "prtkit-bake") throw bad(`format is ${JSON.stringify(meta.format)}, expected "prtkit-bake"`);
  if (meta.version !== undefined && meta.version !== 1) throw bad(`version ${meta.version} is not supported (this viewer reads version 1)`);
  if (meta.convention !== undefined && meta.convention !== CONVENTION_BAKE) throw bad(`SH convention ${JSON.stringify(meta.convention)} is not ${CONVENTION_BAKE}`);
  const order = Number(meta.order), channels = Number(meta.channels);
  if (!Number.isInteger(order) || order < 1 || order > 32) throw bad(`order ${JSON.stringify(meta.order)} is not an integer in 1..32`);
  if (channels !== 1 && channels !== 3) throw bad(`channels ${JSON.stringify(meta.channels)} must be 1 or 3`);
  const isCompressed = meta.compression !== undefined;
  // pygltflib drops empty dicts, so a compressed bake without further sets has no "sets" (bakefile.load_glb).
  if (meta.sets !== undefined && (!meta.sets || typeof meta.sets !== "object" || Array.isArray(meta.sets))) throw bad("sets is not an object");
  /** @type {Record<string, string[]>} */
  const sets = { ...(meta.sets ?? {}) };
  if (!isCompressed && !Object.keys(sets).length) throw bad("sets is missing or empty");
  // The material as prtkit.render.glossy.material_of reads it: none or type "diffuse" = transfer vectors.
  const material = /** @type {{type?: string} | undefined} */ (meta.meta?.material);
  /** @type {import("../../math/glossy.js").GlossyMaterial | null} */
  let glossy = null;
  if (material && typeof material === "object" && (material.type ?? "diffuse") !== "diffuse") {
    if (material.type !== "glossy") throw bad(`material type ${JSON.stringify(material.type)} is not one this viewer shades (diffuse or glossy)`);
    try {
      glossy = materialFromMeta(material);
    } catch (e) {
      throw bad(`glossy material: ${why(e)}`);
    }
    // prt_glossy.vert evaluates SH with prtkit.glsl's prtEvalSH (orders 1..10), as high as prtkit bakes glossy.
    if (order > GLOSSY_MAX_ORDER) throw bad(`a glossy bake of order ${order}: the viewer shades glossy orders up to ${GLOSSY_MAX_ORDER}`);
  }
  if (!mesh) throw bad("no mesh");
  const geom = mesh.geometry;
  const pos = geom.getAttribute("position");
  if (!pos || pos.itemSize !== 3) throw bad("the mesh has no POSITION attribute");
  if (!geom.index) throw bad("the mesh has no indices");
  const n2 = order * order;
  const perChannel = glossy ? n2 * n2 : n2;
  /** @type {Float32Array | null} */
  let normals = null;
  if (glossy) {
    const nrm = geom.getAttribute("normal");
    if (!nrm || nrm.itemSize !== 3 || nrm.count !== pos.count) throw bad("a glossy bake needs vertex normals (NORMAL) for its view-dependent shading");
    normals = new Float32Array(pos.count * 3);
    for (let i = 0; i < pos.count; i++) {
      normals[3 * i] = nrm.getX(i);
      normals[3 * i + 1] = nrm.getY(i);
      normals[3 * i + 2] = nrm.getZ(i);
    }
  }
  for (const [set, names] of Object.entries(sets)) {
    if (!Array.isArray(names)) throw bad(`set ${set}: expected a list of attribute names`);
    for (const an of names) {
      const a = geom.getAttribute(String(an).toLowerCase());
      if (!a) throw bad(`attribute ${an} named in extras.prtkit is missing`);
      if (a.itemSize !== 4 || a.count !== pos.count) throw bad(`attribute ${an} is not a VEC4 per vertex`);
    }
    if (names.length * 4 < channels * perChannel) throw bad(`transfer set ${set} has ${names.length * 4} values per vertex, expected ${channels * perChannel}${glossy ? ` (${channels} x ${n2}x${n2} matrices)` : ""}`);
    dequantOf(meta.quantization, set, channels * perChannel, bad); // checked here, applied by setReader
  }
  if (typeof meta.mode !== "string") throw bad("mode is missing");
  /** @type {Compressed | null} */
  let compressed = null;
  if (isCompressed) {
    if (glossy) throw bad("a compressed glossy bake (CPCA of transfer matrices): the viewer draws compressed diffuse bakes only; view the uncompressed glossy bake");
    compressed = await readCompressed(gltf.parser, geom, meta.compression, order, channels, pos.count, bad);
    delete sets[meta.mode]; // the mode is drawn from its compressed form
  } else if (!(meta.mode in sets)) throw bad(`mode ${JSON.stringify(meta.mode)} has no attributes`);
  const positions = new Float32Array(pos.count * 3);
  for (let i = 0; i < pos.count; i++) {
    positions[3 * i] = pos.getX(i);
    positions[3 * i + 1] = pos.getY(i);
    positions[3 * i + 2] = pos.getZ(i);
  }
  // Bounding sphere as prtkit.render.gl.bounding_sphere: box centre, farthest vertex.
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < positions.length; i++) {
    lo[i % 3] = Math.min(lo[i % 3], positions[i]);
    hi[i % 3] = Math.max(hi[i % 3], positions[i]);
  }
  const c = [0, 1, 2].map((k) => 0.5 * (lo[k] + hi[k]));
  let r2 = 0;
  for (let i = 0; i < pos.count; i++) {
    const dx = positions[3 * i] - c[0], dy = positions[3 * i + 1] - c[1], dz = positions[3 * i + 2] - c[2];
    r2 = Math.max(r2, dx * dx + dy * dy + dz * dz);
  }
  const index = geom.index;
  for (let i = 0; i < index.count; i++) {
    const v = index.getX(i);
    if (!(v >= 0 && v < pos.count)) throw bad(`index ${v} at ${i} is out of range (${pos.count} vertices)`);
  }
  return {
    name, meta, order, channels, quads: Math.ceil(n2 / 4), glossy, perChannel, positions, normals, index, nVertices: pos.count,
    centre: new THREE.Vector3(c[0], c[1], c[2]), radius: r2 > 0 ? Math.sqrt(r2) : 1, geometry: geom, sets, compressed,
  };
}

/**
 * The CPCA block of a compressed .glb (bakefile._glb_add_cpca; checked as _glb_read_cpca and
 * compress.cpca.validate_compressed check it): the cluster and weight attributes of the primitive and
 * the cluster tables, accessors the primitive does not reference, loaded through the GLTFLoader parser.
 * @param {{getDependency(type: string, index: number): Promise<unknown>}} parser
 * @param {THREE.BufferGeometry} geom
 * @param {unknown} block extras.prtkit.compression
 * @param {number} order
 * @param {number} channels
 * @param {number} V vertices
 * @param {(msg: string) => ViewerError} bad
 * @returns {Promise<Compressed>}
 */
async function readCompressed(parser, geom, block, order, channels, V, bad) {
  if (!block || typeof block !== "object") throw bad("compression is not an object");
  const b = /** @type {Record<string, unknown>} */ (block);
  if (b.method !== undefined && b.method !== "cpca") throw bad(`compression method ${JSON.stringify(b.method)} is not cpca`);
  const K = Number(b.clusters), M = Number(b.pca), bits = Number(b.bits);
  if (!Number.isInteger(K) || K < 1) throw bad(`compression: clusters ${JSON.stringify(b.clusters)} is not a positive integer`);
  if (!Number.isInteger(M) || M < 0) throw bad(`compression: pca ${JSON.stringify(b.pca)} is not an integer >= 0`);
  if (![8, 16, 32].includes(bits)) throw bad(`compression: bits ${JSON.stringify(b.bits)} is not 8, 16 or 32`);
  const n2 = order * order, D = channels * n2;
  const shape = b.shape;
  if (!Array.isArray(shape) || shape.length !== 2 || shape[0] !== channels || shape[1] !== n2) {
    throw bad(`compression: per-vertex shape ${JSON.stringify(shape)} is not [${channels}, ${n2}] (channels, order^2)`);
  }
  if (M > D) throw bad(`compression: pca ${M} is more than the transfer's ${D} values`);
  /** @param {unknown} name @param {string} what */
  const attr = (name, what) => {
    const a = typeof name === "string" ? geom.getAttribute(name.toLowerCase()) : undefined;
    if (!a) throw bad(`compression: the ${what} attribute ${JSON.stringify(name)} is missing`);
    if (a.count !== V) throw bad(`compression: attribute ${name} has ${a.count} values, the mesh ${V} vertices`);
    return a;
  };
  const labelAttr = attr(b.cluster_attribute, "cluster");
  // VEC4 (k, 0, 0, 0) since every custom attribute VEC4 lets Blender import the file; SCALAR in older files.
  if (labelAttr.itemSize !== 1 && labelAttr.itemSize !== 4) throw bad(`compression: the cluster attribute ${b.cluster_attribute} is not SCALAR or VEC4`);
  // pygltflib drops empty lists too: a VQ bake (pca 0) has no weight_attributes.
  const wNames = b.weight_attributes ?? [];
  if (!Array.isArray(wNames)) throw bad("compression: weight_attributes is not a list");
  const wAttrs = wNames.map((n) => attr(n, "weight"));
  if (wAttrs.some((a) => a.itemSize !== 4)) throw bad("compression: a weight attribute is not VEC4");
  if (4 * wAttrs.length < M) throw bad(`compression: ${4 * wAttrs.length} weights per vertex, pca is ${M}`);
  /** @param {string} key @param {number} count @returns {Promise<Float64Array>} */
  const table = async (key, count) => {
    const idx = b[key];
    if (idx && typeof idx === "object") return blob(key, /** @type {Record<string, unknown>} */ (idx), count);
    if (typeof idx !== "number" || !Number.isInteger(idx)) throw bad(`compression: ${key} is not an accessor index`);
    /** @type {THREE.BufferAttribute} */
    let a;
    try {
      a = /** @type {THREE.BufferAttribute} */ (await parser.getDependency("accessor", idx));
    } catch (e) {
      throw bad(`compression: accessor ${key} (${idx}) cannot be read (${why(e)})`);
    }
    if (!a || a.count * a.itemSize !== count) throw bad(`compression: ${key} holds ${a ? a.count * a.itemSize : 0} values, expected ${count}`);
    const out = new Float64Array(count);
    for (let i = 0; i < count; i++) {
      out[i] = a.getComponent(Math.floor(i / a.itemSize), i % a.itemSize);
      if (!Number.isFinite(out[i])) throw bad(`compression: ${key} contain NaN or Inf`);
    }
    return out;
  };
  /** A table as prtkit writes it: base64 little-endian values of componentType in extras (older files: an accessor).
   * @param {string} key @param {Record<string, unknown>} ref @param {number} count @returns {Float64Array} */
  const blob = (key, ref, count) => {
    const kinds = { 5120: Int8Array, 5122: Int16Array, 5126: Float32Array };
    const Kind = kinds[/** @type {5120 | 5122 | 5126} */ (Number(ref.componentType))];
    if (!Kind) throw bad(`compression: ${key} has componentType ${JSON.stringify(ref.componentType)} (5120, 5122 or 5126)`);
    if (ref.count !== count) throw bad(`compression: ${key} holds ${JSON.stringify(ref.count)} values, expected ${count}`);
    let bytes;
    try {
      const text = atob(typeof ref.base64 === "string" ? ref.base64 : "");
      bytes = new Uint8Array(text.length);
      for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
    } catch (e) {
      throw bad(`compression: ${key} is not valid base64 (${why(e)})`);
    }
    if (bytes.length !== count * Kind.BYTES_PER_ELEMENT) throw bad(`compression: ${key} holds ${bytes.length} bytes, expected ${count * Kind.BYTES_PER_ELEMENT}`);
    const view = new DataView(bytes.buffer);
    const out = new Float64Array(count);
    for (let i = 0; i < count; i++) {
      out[i] = Kind === Float32Array ? view.getFloat32(4 * i, true) : Kind === Int16Array ? view.getInt16(2 * i, true) : view.getInt8(i);
      if (!Number.isFinite(out[i])) throw bad(`compression: ${key} contain NaN or Inf`);
    }
    return out;
  };
  const quantised = bits !== 32;
  /** @param {string} key @param {number} count */
  const scale = async (key, count) => {
    if (!quantised) return null;
    if (b[key] === undefined) throw bad(`compression: ${key} missing for ${bits}-bit data`);
    return table(key, count);
  };
  const [means, bases, weightScale, meanScale, basisScale] = await Promise.all([
    table("means", K * D), table("bases", K * M * D), scale("weight_scale", K * M), scale("mean_scale", K), scale("basis_scale", K)]);
  const labels = new Int32Array(V);
  for (let v = 0; v < V; v++) {
    const k = labelAttr.getX(v);
    if (!(Number.isInteger(k) && k >= 0 && k < K)) throw bad(`compression: cluster index ${k} of vertex ${v} is out of range (${K} clusters)`);
    labels[v] = k;
  }
  const weights = new Float32Array(V * M);
  // FLOAT weights hold q itself; normalized BYTE / SHORT ones (--glb-weights normalized) read as q / qmax: back to q.
  const qmax = 2 ** (bits - 1) - 1;
  const wRead = wAttrs.map((a) => (a.normalized && quantised ? (/** @type {number} */ v, /** @type {number} */ j) => Math.round(a.getComponent(v, j) * qmax) : (/** @type {number} */ v, /** @type {number} */ j) => a.getComponent(v, j)));
  for (let v = 0; v < V; v++) for (let j = 0; j < M; j++) weights[v * M + j] = wRead[j >> 2](v, j & 3);
  const vertexData = vertexTexels(V, M, (v) => labels[v], (v, j) => weights[v * M + j]);
  for (let i = 0; i < vertexData.length; i++) if (!Number.isFinite(vertexData[i])) throw bad("compression: weights contain NaN or Inf");
  /** @type {import("../../math/cpca.js").Cpca} */
  const ct = { clusters: K, pca: M, channels, n2, means, bases, weightScale, meanScale, basisScale };
  return { ct, tables: clusterTables(ct), bits, labels, weights, vertexData, vquads: Math.ceil((M + 1) / 4) };
}

/**
 * Reader of dense set `set`: read(v, out) writes vertex v's channels * perChannel transfer values
 * (channel-major, then SH index, or matrix row then column) into out[0..], from the set's VEC4
 * attributes, the padding left out.
 * @param {Bake} bake
 * @param {string} set
 * @returns {(v: number, out: Float32Array) => void}
 */
export function setReader(bake, set) {
  const names = bake.sets[set];
  if (!names) throw new ViewerError("Unknown transfer set", `${set}: ${bake.name} holds no dense set of that name`);
  const width = bake.channels * bake.perChannel;
  const attrs = names.slice(0, Math.ceil(width / 4))
    .map((n) => /** @type {THREE.BufferAttribute} */ (bake.geometry.getAttribute(n.toLowerCase())));
  const fast = attrs.map((a) => (a.array instanceof Float32Array && !(/** @type {any} */ (a).isInterleavedBufferAttribute) && !a.normalized ? a.array : null));
  const dq = dequantOf(bake.meta.quantization, set, width, (m) => new ViewerError(`${bake.name}: unusable prtkit metadata`, m));
  return (v, out) => {
    for (let a = 0; a < attrs.length; a++) {
      const arr = fast[a], n = Math.min(4, width - 4 * a), o = 4 * a;
      if (arr) for (let j = 0; j < n; j++) out[o + j] = arr[4 * v + j];
      else for (let j = 0; j < n; j++) out[o + j] = attrs[a].getComponent(v, j);
      if (dq) dequantInPlace(dq, out, o, n);
    }
  };
}

/**
 * All of dense set `set`: nVertices * channels * perChannel floats, the layout of the .npz's
 * (V, C, order^2) or (V, C, order^2, order^2) arrays.
 * @param {Bake} bake
 * @param {string} set
 * @returns {Float32Array}
 */
export function setValues(bake, set) {
  const width = bake.channels * bake.perChannel;
  const read = setReader(bake, set);
  const out = new Float32Array(bake.nVertices * width);
  for (let v = 0; v < bake.nVertices; v++) read(v, out.subarray(v * width, (v + 1) * width));
  return out;
}
