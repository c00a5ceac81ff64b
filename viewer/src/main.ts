// prtkit web viewer: real-time PRT relighting of a `prtkit bake` .glb, diffuse
// (transfer vectors) or glossy (transfer matrices, docs/glossy.md).
//
// What is computed where (docs/viewer.md):
// * prtkit (Python, `prtkit view`) serves the bake, the light JSON or the SH
//   projection of an environment map (prtkit.lights.project_environment) and
//   the map's decoded pixels.
// * This page rotates the SH light every frame with the Ivanic-Ruedenberg
//   band rotation (sh_rotation.js), never re-projecting it.
// * The GPU evaluates B = T . L per vertex (prt_diffuse.vert) or, for a
//   glossy bake, B = D sum (A_l/pi) (M L)_k y_k(n) + S sum a_l (M L)_k y_k(R)
//   per vertex toward the camera's eye (prt_glossy.vert), and draws the
//   environment behind the mesh with the same GLSL files as `prtkit render`
//   (src/prtkit/shaders), fed the way prtkit/render/gl.py and
//   prtkit/render/glossy.py feed them.
// * A CPCA-compressed diffuse bake (docs/compression.md) is drawn from its
//   compressed form: per vertex a cluster and M weights on the GPU, per frame
//   the K * (M + 1) per-cluster light products computed here (cpca.js) and
//   uploaded; prt_cpca.vert does M multiply-adds per colour, as
//   prtkit/render/cpca_gl.py.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { clusterLightTexels, clusterTables, vertexTexels, type Cpca, type CpcaTables } from "./cpca.js";
import { diffuseFactors, lobeFactors, materialFromMeta, type GlossyMaterial } from "./glossy.js";
import { eulerYXZ, rotateSH } from "./sh_rotation.js";
import { shaderSource } from "./shaders";
import "./style.css";

// ------------------------------------------------------------------ constants (prtkit.render.gl)

const TRANSFER_TEXTURE_WIDTH = 2048;
const DEFAULT_FOV = 35;
const AUTO_MARGIN = 1.08;
const AUTO_YAW = 0;
const AUTO_PITCH = 15;
const DEFAULT_BACKGROUND = [0.2, 0.2, 0.2];
const CONVENTION_BAKE = "prtkit-sh-v1";
const CONVENTION_LIGHT =
  "prtkit-sh-v1: real orthonormal, k=l(l+1)+m, no Condon-Shortley phase, +Y polar axis, glTF frame";
const LIGHT_DRAG_DEG_PER_PX = 0.4;

// ------------------------------------------------------------------ errors shown in the page

class ViewerError extends Error {
  constructor(public title: string, message: string) {
    super(message);
  }
}

declare global {
  interface Window {
    prtkitReady: boolean;
    prtkitFrame: number;
    prtkitError: string | null;
    prtkit: ViewerApi;
  }
}

window.prtkitReady = false;
window.prtkitFrame = 0;
window.prtkitError = null;

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

function showError(title: string, message: string): void {
  const box = $<HTMLDivElement>("error");
  box.replaceChildren();
  const h = document.createElement("h2");
  h.textContent = title;
  const p = document.createElement("div");
  p.className = "message";
  p.textContent = message;
  box.append(h, p);
  if (window.prtkitReady) {
    // After the first frame (e.g. a failed environment switch): keep the view, offer to dismiss.
    const close = document.createElement("button");
    close.textContent = "Dismiss";
    close.addEventListener("click", () => { box.hidden = true; });
    box.append(close);
  } else {
    document.body.classList.add("failed"); // no half-built controls or blank canvas behind the message
  }
  box.hidden = false;
  $("loading").hidden = true;
  window.prtkitError = `${title}: ${message}`;
  console.error(`prtkit viewer: ${title}: ${message}`);
}

function reportError(err: unknown, fallbackTitle = "The viewer failed"): void {
  if (err instanceof ViewerError) showError(err.title, err.message);
  else showError(fallbackTitle, err instanceof Error ? err.message : String(err));
}

window.addEventListener("error", (e) => reportError(e.error ?? e.message, "Unexpected error"));
window.addEventListener("unhandledrejection", (e) => reportError(e.reason, "Unexpected error"));

// ------------------------------------------------------------------ URL parameters

interface Params {
  model: string;
  light: string | null;
  env: string | null;
  size: [number, number] | null;
  yaw: number;
  pitch: number;
  dist: number | null;
  fov: number;
  rot: [number, number, number];
  exposure: number;
  set: string | null;
  ui: boolean;
  loop: boolean;
  background: "env" | number[] | null;
}

function parseParams(search: string): Params {
  const q = new URLSearchParams(search);
  const nums = (name: string, text: string, min: number, max: number): number[] => {
    const v = text.split(",").map((s) => Number(s.trim()));
    if (v.length < min || v.length > max || v.some((x) => !Number.isFinite(x))) {
      throw new ViewerError("Bad URL parameter", `${name}=${text}: expected ${min === max ? min : `${min} to ${max}`} comma-separated numbers`);
    }
    return v;
  };
  const p: Params = {
    model: q.get("model") ?? "data/model.glb",
    light: q.get("light"),
    env: q.get("env"),
    size: null,
    yaw: AUTO_YAW,
    pitch: AUTO_PITCH,
    dist: null,
    fov: DEFAULT_FOV,
    rot: [0, 0, 0],
    exposure: 0,
    set: q.get("set"),
    ui: q.get("ui") !== "0",
    loop: q.get("loop") !== "0",
    background: null,
  };
  const size = q.get("size");
  if (size) {
    const m = /^\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*$/.exec(size);
    const w = m ? Number(m[1]) : NaN, h = m ? Number(m[2] ?? m[1]) : NaN;
    if (!(w >= 16 && w <= 8192 && h >= 16 && h <= 8192)) throw new ViewerError("Bad URL parameter", `size=${size}: expected WxH, 16..8192`);
    p.size = [w, h];
  }
  const cam = q.get("camera");
  if (cam && cam.trim().toLowerCase() !== "auto") {
    const v = nums("camera", cam, 2, 3);
    if (!(v[1] > -90 && v[1] < 90)) throw new ViewerError("Bad URL parameter", `camera=${cam}: pitch must be in (-90, 90)`);
    if (v.length === 3 && !(v[2] > 0)) throw new ViewerError("Bad URL parameter", `camera=${cam}: distance must be positive`);
    [p.yaw, p.pitch] = v;
    p.dist = v.length === 3 ? v[2] : null;
  }
  const fov = q.get("fov");
  if (fov) {
    p.fov = nums("fov", fov, 1, 1)[0];
    if (!(p.fov >= 1 && p.fov <= 170)) throw new ViewerError("Bad URL parameter", `fov=${fov}: expected 1..170 degrees`);
  }
  const rot = q.get("rot");
  if (rot) {
    const v = nums("rot", rot, 1, 3);
    p.rot = [v[0], v[1] ?? 0, v[2] ?? 0];
  }
  const ev = q.get("exposure");
  if (ev) p.exposure = nums("exposure", ev, 1, 1)[0];
  const bg = q.get("bg");
  if (bg) {
    if (bg === "env") p.background = "env";
    else {
      const v = nums("bg", bg, 1, 3);
      p.background = v.length === 1 ? [v[0], v[0], v[0]] : v.length === 3 ? v : DEFAULT_BACKGROUND;
    }
  }
  return p;
}

// ------------------------------------------------------------------ loading

async function fetchOk(url: string, what: string): Promise<Response> {
  let r: Response;
  try {
    r = await fetch(url);
  } catch (e) {
    throw new ViewerError(`Cannot load ${what}`, `${url}: ${e instanceof Error ? e.message : e} (is prtkit view still running?)`);
  }
  if (!r.ok) {
    const body = (await r.text().catch(() => "")).trim().split("\n")[0];
    throw new ViewerError(`Cannot load ${what}`, `${url}: HTTP ${r.status} ${r.statusText}${body ? ` (${body})` : ""}`);
  }
  return r;
}

interface PrtMeta {
  format?: string;
  version?: number;
  convention?: string;
  order: number;
  channels: number;
  mode: string;
  sets?: Record<string, string[]>;
  meta?: Record<string, unknown>;
  compression?: Record<string, unknown>;
}

/** The compressed form of a CPCA bake's mode (extras.prtkit.compression), as read from the .glb. */
interface Compressed {
  ct: Cpca;
  tables: CpcaTables;
  bits: number;
  /** per-vertex texels of prt_cpca.vert's uVertexData: (cluster, w_0..w_{M-1}) padded to vec4s */
  vertexData: Float32Array;
  vquads: number;
}

interface Bake {
  name: string;
  meta: PrtMeta;
  order: number;
  channels: number;
  quads: number;
  /** the glossy material (meta.material) of a matrix bake, null for a diffuse one */
  glossy: GlossyMaterial | null;
  /** floats per vertex and channel in a set: order^2 (vectors) or order^4 (matrices) */
  perChannel: number;
  positions: Float32Array;
  /** unit vertex normals (NORMAL), needed by glossy bakes only */
  normals: Float32Array | null;
  index: THREE.BufferAttribute;
  nVertices: number;
  centre: THREE.Vector3;
  radius: number;
  geometry: THREE.BufferGeometry;
  /** the dense sets' attribute names (a compressed bake's mode is not among them) */
  sets: Record<string, string[]>;
  /** the CPCA data of the mode's set, null for an uncompressed bake */
  compressed: Compressed | null;
}

const BAKE_HINT = "Bake one with: prtkit bake MESH.ply -o model.glb";

async function loadBake(url: string): Promise<Bake> {
  const name = decodeURIComponent(url.split("/").pop() || url);
  const buf = await (await fetchOk(url, "the model")).arrayBuffer();
  let gltf;
  try {
    gltf = await new GLTFLoader().parseAsync(buf, "");
  } catch (e) {
    throw new ViewerError(`${name} is not a readable glTF file`,
      `${e instanceof Error ? e.message : e}. The viewer reads the .glb files written by prtkit bake. ${BAKE_HINT}`);
  }
  let holder: THREE.Object3D | null = null;
  gltf.scene.traverse((o) => {
    if (!holder && o.userData && typeof o.userData.prtkit === "object" && o.userData.prtkit) holder = o;
  });
  if (!holder) {
    throw new ViewerError(`${name} holds no PRT data`,
      `It is a glTF file, but its mesh has no extras.prtkit block (the transfer vectors and their metadata that prtkit bake writes). ${BAKE_HINT}`);
  }
  const h = holder as THREE.Object3D;
  let mesh: THREE.Mesh | null = (h as THREE.Mesh).isMesh ? (h as THREE.Mesh) : null;
  if (!mesh) h.traverse((o) => { if (!mesh && (o as THREE.Mesh).isMesh) mesh = o as THREE.Mesh; });
  const bad = (msg: string) => new ViewerError(`${name}: unusable prtkit metadata`, msg);
  const meta = h.userData.prtkit as PrtMeta;
  if (meta.format !== undefined && meta.format !== "prtkit-bake") throw bad(`format is ${JSON.stringify(meta.format)}, expected "prtkit-bake"`);
  if (meta.version !== undefined && meta.version !== 1) throw bad(`version ${meta.version} is not supported (this viewer reads version 1)`);
  if (meta.convention !== undefined && meta.convention !== CONVENTION_BAKE) throw bad(`SH convention ${JSON.stringify(meta.convention)} is not ${CONVENTION_BAKE}`);
  const order = Number(meta.order), channels = Number(meta.channels);
  if (!Number.isInteger(order) || order < 1 || order > 32) throw bad(`order ${JSON.stringify(meta.order)} is not an integer in 1..32`);
  if (channels !== 1 && channels !== 3) throw bad(`channels ${JSON.stringify(meta.channels)} must be 1 or 3`);
  const isCompressed = meta.compression !== undefined;
  // pygltflib drops empty dicts, so a compressed bake without further sets has no "sets" (bakefile.load_glb).
  if (meta.sets !== undefined && (!meta.sets || typeof meta.sets !== "object" || Array.isArray(meta.sets))) throw bad("sets is not an object");
  const sets: Record<string, string[]> = { ...(meta.sets ?? {}) };
  if (!isCompressed && !Object.keys(sets).length) throw bad("sets is missing or empty");
  // The material as prtkit.render.glossy.material_of reads it: none or type "diffuse" = transfer vectors.
  const material = (meta.meta as { material?: { type?: string } } | undefined)?.material;
  let glossy: GlossyMaterial | null = null;
  if (material && typeof material === "object" && (material.type ?? "diffuse") !== "diffuse") {
    if (material.type !== "glossy") throw bad(`material type ${JSON.stringify(material.type)} is not one this viewer shades (diffuse or glossy)`);
    try {
      glossy = materialFromMeta(material);
    } catch (e) {
      throw bad(`glossy material: ${e instanceof Error ? e.message : e}`);
    }
    // prt_glossy.vert evaluates SH with sh_basis.glsl (orders 1..8); prtkit bakes glossy at 3..6.
    if (order > 8) throw bad(`a glossy bake of order ${order}: the shader evaluates SH up to order 8`);
  }
  if (!mesh) throw bad("no mesh");
  const m = mesh as THREE.Mesh;
  const geom = m.geometry as THREE.BufferGeometry;
  const pos = geom.getAttribute("position");
  if (!pos || pos.itemSize !== 3) throw bad("the mesh has no POSITION attribute");
  if (!geom.index) throw bad("the mesh has no indices");
  const n2 = order * order;
  const perChannel = glossy ? n2 * n2 : n2;
  let normals: Float32Array | null = null;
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
  }
  if (typeof meta.mode !== "string") throw bad("mode is missing");
  let compressed: Compressed | null = null;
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
 */
async function readCompressed(parser: { getDependency(type: string, index: number): Promise<unknown> }, geom: THREE.BufferGeometry,
  block: unknown, order: number, channels: number, V: number, bad: (msg: string) => ViewerError): Promise<Compressed> {
  if (!block || typeof block !== "object") throw bad("compression is not an object");
  const b = block as Record<string, unknown>;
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
  const attr = (name: unknown, what: string) => {
    const a = typeof name === "string" ? geom.getAttribute(name.toLowerCase()) : undefined;
    if (!a) throw bad(`compression: the ${what} attribute ${JSON.stringify(name)} is missing`);
    if (a.count !== V) throw bad(`compression: attribute ${name} has ${a.count} values, the mesh ${V} vertices`);
    return a;
  };
  const labels = attr(b.cluster_attribute, "cluster");
  if (labels.itemSize !== 1) throw bad(`compression: the cluster attribute ${b.cluster_attribute} is not SCALAR`);
  if (!Array.isArray(b.weight_attributes)) throw bad("compression: weight_attributes is not a list");
  const wAttrs = b.weight_attributes.map((n) => attr(n, "weight"));
  if (wAttrs.some((a) => a.itemSize !== 4)) throw bad("compression: a weight attribute is not VEC4");
  if (4 * wAttrs.length < M) throw bad(`compression: ${4 * wAttrs.length} weights per vertex, pca is ${M}`);
  const table = async (key: string, count: number): Promise<ArrayLike<number>> => {
    const idx = b[key];
    if (!Number.isInteger(idx)) throw bad(`compression: ${key} is not an accessor index`);
    let a: THREE.BufferAttribute;
    try {
      a = (await parser.getDependency("accessor", idx as number)) as THREE.BufferAttribute;
    } catch (e) {
      throw bad(`compression: accessor ${key} (${idx}) cannot be read (${e instanceof Error ? e.message : e})`);
    }
    if (!a || a.count * a.itemSize !== count) throw bad(`compression: ${key} holds ${a ? a.count * a.itemSize : 0} values, expected ${count}`);
    const out = new Float64Array(count);
    for (let i = 0; i < count; i++) {
      out[i] = a.getComponent(Math.floor(i / a.itemSize), i % a.itemSize);
      if (!Number.isFinite(out[i])) throw bad(`compression: ${key} contain NaN or Inf`);
    }
    return out;
  };
  const quantised = bits !== 32;
  const scale = async (key: string, count: number) => {
    if (!quantised) return null;
    if (b[key] === undefined) throw bad(`compression: ${key} missing for ${bits}-bit data`);
    return table(key, count);
  };
  const [means, bases, weightScale, meanScale, basisScale] = await Promise.all([
    table("means", K * D), table("bases", K * M * D), scale("weight_scale", K * M), scale("mean_scale", K), scale("basis_scale", K)]);
  const label = (v: number) => labels.getX(v);
  for (let v = 0; v < V; v++) {
    const k = label(v);
    if (!(Number.isInteger(k) && k >= 0 && k < K)) throw bad(`compression: cluster index ${k} of vertex ${v} is out of range (${K} clusters)`);
  }
  const weight = (v: number, j: number) => wAttrs[j >> 2].getComponent(v, j & 3);
  const vertexData = vertexTexels(V, M, label, weight);
  for (let i = 0; i < vertexData.length; i++) if (!Number.isFinite(vertexData[i])) throw bad("compression: weights contain NaN or Inf");
  const ct: Cpca = { clusters: K, pca: M, channels, n2, means, bases, weightScale, meanScale, basisScale };
  return { ct, tables: clusterTables(ct), bits, vertexData, vquads: Math.ceil((M + 1) / 4) };
}

/** An RGBA32F texture of `texels` read row-major by index (prtkit.render.gl.transfer_texture: 2048 wide). */
function indexTexture(data: Float32Array, maxSize: number, what: string): { tex: THREE.DataTexture; width: number; data: Float32Array } {
  const texels = data.length / 4;
  let width = TRANSFER_TEXTURE_WIDTH;
  if (Math.ceil(texels / width) > maxSize) width = maxSize;
  const rows = Math.max(1, Math.ceil(texels / width));
  if (rows > maxSize) throw new ViewerError("The model is too large", `${what} does not fit a ${maxSize}^2 texture`);
  const full = new Float32Array(rows * width * 4);
  full.set(data);
  const tex = new THREE.DataTexture(full, width, rows, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return { tex, width, data: full };
}

/**
 * Transfer texels of one set (prtkit.render.gl.transfer_texture): vectors in the layout of
 * prt_diffuse.vert (prtkit.render.gl._pack_transfer), matrices in that of prt_glossy.vert
 * (prtkit.render.glossy.pack_matrices).  Both are "rows" of order^2 floats, each padded to
 * whole texels: C rows a vertex (T[v, c]) or C * order^2 (M[v, c, i]).  The VEC4 attributes
 * hold the same rows back to back (docs/format-bake.md).
 */
function transferTexture(bake: Bake, set: string, maxSize: number): { tex: THREE.DataTexture; width: number } {
  const names = bake.sets[set].map((n) => n.toLowerCase());
  const attrs = names.map((n) => bake.geometry.getAttribute(n) as THREE.BufferAttribute);
  const V = bake.nVertices, C = bake.channels, Q = bake.quads, n2 = bake.order * bake.order;
  const rowsPerVertex = bake.glossy ? C * n2 : C;
  const texels = V * rowsPerVertex * Q;
  let width = TRANSFER_TEXTURE_WIDTH;
  if (Math.ceil(texels / width) > maxSize) width = maxSize;
  const rows = Math.ceil(texels / width);
  if (rows > maxSize) throw new ViewerError("The model is too large", `transfer of ${V} vertices x ${rowsPerVertex * Q} texels does not fit a ${maxSize}^2 texture`);
  const data = new Float32Array(rows * width * 4);
  const flat = new Float32Array(attrs.length * 4);
  const fast = attrs.map((a) => (a.array instanceof Float32Array && !(a as unknown as THREE.InterleavedBufferAttribute).isInterleavedBufferAttribute && !a.normalized ? a.array : null));
  for (let v = 0; v < V; v++) {
    for (let a = 0; a < attrs.length; a++) {
      const arr = fast[a];
      if (arr) for (let j = 0; j < 4; j++) flat[4 * a + j] = arr[4 * v + j];
      else for (let j = 0; j < 4; j++) flat[4 * a + j] = attrs[a].getComponent(v, j);
    }
    const base = v * rowsPerVertex * Q * 4;
    for (let r = 0; r < rowsPerVertex; r++) for (let k = 0; k < n2; k++) data[base + r * Q * 4 + k] = flat[r * n2 + k];
  }
  const tex = new THREE.DataTexture(data, width, rows, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return { tex, width };
}

interface LightData {
  label: string;
  coeffs: Float64Array; // order^2 x 3, row k
  order: number;
  envTexture: THREE.DataTexture | null;
  note: string;
}

function parseLight(doc: unknown, url: string): { coeffs: Float64Array; order: number } {
  const bad = (msg: string) => new ViewerError("Unusable light", `${url}: ${msg}`);
  if (!doc || typeof doc !== "object") throw bad("not a JSON object");
  const d = doc as Record<string, unknown>;
  if (d.format !== undefined && d.format !== "prtkit-light") throw bad(`format is ${JSON.stringify(d.format)}, expected "prtkit-light"`);
  if (d.convention !== CONVENTION_LIGHT) throw bad(`convention ${JSON.stringify(d.convention)} is not prtkit's (${CONVENTION_LIGHT})`);
  const order = Number(d.order);
  if (!Number.isInteger(order) || order < 1 || order > 32) throw bad(`order ${JSON.stringify(d.order)} is not an integer in 1..32`);
  const rows = d.coefficients;
  if (!Array.isArray(rows) || rows.length !== order * order) throw bad(`expected ${order * order} coefficient rows`);
  const coeffs = new Float64Array(order * order * 3);
  rows.forEach((row, k) => {
    if (!Array.isArray(row) || row.length !== 3 || row.some((x) => typeof x !== "number" || !Number.isFinite(x))) throw bad(`row ${k} is not three finite numbers`);
    for (let c = 0; c < 3; c++) coeffs[3 * k + c] = row[c];
  });
  return { coeffs, order };
}

async function loadLightJson(url: string): Promise<{ coeffs: Float64Array; order: number }> {
  const text = await (await fetchOk(url, "the light")).text();
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    throw new ViewerError("Unusable light", `${url}: not JSON (${e instanceof Error ? e.message : e})`);
  }
  return parseLight(doc, url);
}

async function loadEnvPixels(url: string): Promise<THREE.DataTexture> {
  const buf = await (await fetchOk(url, "the environment map")).arrayBuffer();
  const dv = new DataView(buf);
  const magic = String.fromCharCode(...new Uint8Array(buf, 0, Math.min(4, buf.byteLength)));
  if (buf.byteLength < 16 || magic !== "PRTE") throw new ViewerError("Unusable environment map", `${url}: not a prtkit pixel buffer`);
  const w = dv.getUint32(4, true), h = dv.getUint32(8, true), ch = dv.getUint32(12, true);
  if (ch !== 3 || buf.byteLength !== 16 + w * h * 12) throw new ViewerError("Unusable environment map", `${url}: size mismatch`);
  const rgb = new Float32Array(buf, 16, w * h * 3);
  const rgba = new Float32Array(w * h * 4);
  for (let i = 0; i < w * h; i++) {
    rgba[4 * i] = rgb[3 * i];
    rgba[4 * i + 1] = rgb[3 * i + 1];
    rgba[4 * i + 2] = rgb[3 * i + 2];
    rgba[4 * i + 3] = 1;
  }
  // Row 0 = the image's top row, uploaded unflipped, as gl.py does (texelFetch row 0 = top).
  const tex = new THREE.DataTexture(rgba, w, h, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter; // the shader filters by hand
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return tex;
}

interface EnvEntry {
  name: string;
  label: string;
}

async function loadEnvIndex(): Promise<{ environments: EnvEntry[]; light: string | null }> {
  try {
    const r = await fetch("env/index.json");
    if (!r.ok) return { environments: [], light: null };
    return await r.json();
  } catch {
    return { environments: [], light: null };
  }
}

// ------------------------------------------------------------------ the viewer

interface ViewerApi {
  setLightRotation(yaw: number, pitch?: number, roll?: number): Promise<number>;
  getLightRotation(): [number, number, number];
  setExposure(ev: number): Promise<number>;
  setSet(name: string): Promise<number>;
  setEnvironment(name: string): Promise<number>;
  setCamera(yaw: number, pitch: number, dist?: number): Promise<number>;
  frame(): Promise<number>;
  state(): Record<string, unknown>;
}

const fmtColour = (c: number[]) => (c[0] === c[1] && c[1] === c[2] ? `${c[0]}` : c.join(","));

async function main(): Promise<void> {
  const params = parseParams(location.search);
  if (!params.ui) document.body.classList.add("noui");

  const canvas = document.createElement("canvas");
  $("stage").append(canvas);
  const gl = canvas.getContext("webgl2", { antialias: true, alpha: false, preserveDrawingBuffer: true, powerPreference: "high-performance" });
  if (!gl) throw new ViewerError("WebGL2 is not available", "This browser or GPU offers no WebGL2 context, which the viewer needs (float textures, texelFetch, gl_VertexID).");

  THREE.ColorManagement.enabled = false; // the GLSL writes display values itself
  const renderer = new THREE.WebGLRenderer({ canvas, context: gl, antialias: true });
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  renderer.autoClear = true;
  renderer.debug.onShaderError = (g, _program, vs, fs) => {
    const log = [g.getShaderInfoLog(vs), g.getShaderInfoLog(fs)].filter(Boolean).join("\n").trim();
    showError("A shader failed to compile", log.slice(0, 2000) || "(no compiler log)");
  };

  const [indexDoc, bake] = await Promise.all([loadEnvIndex(), loadBake(params.model)]);

  // Light sources: the given light JSON, the given/bundled environments.
  const envSelect = $<HTMLSelectElement>("env");
  const sources: { value: string; label: string }[] = [];
  if (params.light) sources.push({ value: "light:" + params.light, label: `${decodeURIComponent(params.light.split("/").pop() || params.light)} (given, SH only)` });
  for (const e of indexDoc.environments) sources.push({ value: "env:" + e.name, label: e.label });
  if (params.env && !sources.some((s) => s.value === "env:" + params.env)) sources.push({ value: "env:" + params.env, label: params.env });
  if (!sources.length) throw new ViewerError("No light", "Give ?light=light.json or ?env=NAME (prtkit view --light MAP|light.json does).");
  for (const s of sources) envSelect.add(new Option(s.label, s.value));
  const initialSource = params.light ? "light:" + params.light : params.env ? "env:" + params.env : sources[0].value;
  envSelect.value = initialSource;

  const maxTex = gl.getParameter(gl.MAX_TEXTURE_SIZE) as number;
  const maxVecs = gl.getParameter(gl.MAX_VERTEX_UNIFORM_VECTORS) as number;
  // uLight, plus uDiffuseFactors/uLobeFactors (a vector each element, conservatively) for glossy.
  const uniformVecs = 3 * bake.quads + (bake.glossy ? 2 * bake.order + 3 : 0);
  if (uniformVecs + 8 > maxVecs) {
    throw new ViewerError("The bake's order is too high for this GPU", `order ${bake.order} needs ${uniformVecs} vec4 uniforms, the GPU has ${maxVecs}`);
  }

  // Transfer sets: one texture each, built on first use.  A compressed bake's mode is drawn from its
  // CPCA form (prt_cpca.vert); any further set it holds is dense (prt_diffuse.vert).
  const compressed = bake.compressed;
  const isCompressedSet = (s: string) => compressed !== null && s === bake.meta.mode;
  const setNames = [...(compressed ? [bake.meta.mode] : []), ...Object.keys(bake.sets)];
  const hasSet = (s: string) => setNames.includes(s);
  const setSelect = $<HTMLSelectElement>("set");
  const setOrder = ["unshadowed", "shadowed", "interreflected"];
  setNames.sort((a, b) => (setOrder.indexOf(a) + 1 || 99) - (setOrder.indexOf(b) + 1 || 99));
  for (const s of setNames) setSelect.add(new Option(s + (s === bake.meta.mode ? " (baked mode)" : "") + (isCompressedSet(s) ? " · compressed" : ""), s));
  let currentSet = params.set ?? bake.meta.mode;
  if (!hasSet(currentSet)) throw new ViewerError("Unknown transfer set", `set=${currentSet}: ${bake.name} holds ${setNames.join(", ")}`);
  setSelect.value = currentSet;
  const textures = new Map<string, { tex: THREE.DataTexture; width: number }>();
  const textureOf = (s: string) => {
    if (!textures.has(s)) textures.set(s, transferTexture(bake, s, maxTex));
    return textures.get(s)!;
  };

  // Scene: background triangle + PRT mesh, both RawShaderMaterials on prtkit's GLSL.
  const quads = bake.quads;
  const lightUniform = new Float32Array(3 * quads * 4);
  const glossy = bake.glossy;
  // Shared by the dense and the compressed material.
  const common: Record<string, THREE.IUniform> = {
    uViewProj: { value: new THREE.Matrix4() },
    uExposureScale: { value: 1 },
    uOutputLinear: { value: 0 },
  };
  // The dense material: the defines and uniforms of prtkit.render.gl.PrtMesh / prtkit.render.glossy.GlossyPrtMesh.draw.
  let denseMaterial: THREE.RawShaderMaterial | null = null;
  const denseMaterialFor = (set: string) => {
    if (!denseMaterial) {
      const defines: Record<string, number> = glossy
        ? { PRT_CHANNELS: bake.channels, PRT_QUADS: quads, PRT_ORDER: bake.order }
        : { PRT_CHANNELS: bake.channels, PRT_QUADS: quads };
      const uniforms: Record<string, THREE.IUniform> = {
        ...common,
        uTransfer: { value: null },
        uTexWidth: { value: 0 },
        uLight: { value: lightUniform },
      };
      if (glossy) {
        // float32 like GlossyPrtMesh.draw's .astype(np.float32); uEye follows the camera every frame.
        uniforms.uEye = { value: new THREE.Vector3() };
        uniforms.uDiffuseFactors = { value: Float32Array.from(diffuseFactors(bake.order)) };
        uniforms.uLobeFactors = { value: Float32Array.from(lobeFactors(glossy, bake.order)) };
        uniforms.uDiffuse = { value: new THREE.Vector3(...glossy.diffuse) };
        uniforms.uSpecular = { value: new THREE.Vector3(...glossy.specular) };
      }
      denseMaterial = new THREE.RawShaderMaterial({
        glslVersion: THREE.GLSL3,
        vertexShader: shaderSource(glossy ? "prt_glossy.vert" : "prt_diffuse.vert", defines),
        fragmentShader: shaderSource("prt.frag", defines),
        uniforms,
        side: THREE.DoubleSide, // prtkit render draws without face culling
      });
    }
    const t = textureOf(set);
    denseMaterial.uniforms.uTransfer.value = t.tex;
    denseMaterial.uniforms.uTexWidth.value = t.width;
    return denseMaterial;
  };
  // The compressed material: prt_cpca.vert fed as prtkit.render.cpca_gl.CpcaPrtMesh feeds it. The
  // per-vertex texture (cluster, weights as stored) is uploaded once; the cluster-light texture
  // (K * (M + 1) texels) is refilled from the rotated light every frame (updateLight).
  let cpcaMaterial: THREE.RawShaderMaterial | null = null;
  let clusterTex: { tex: THREE.DataTexture; width: number; data: Float32Array } | null = null;
  if (compressed) {
    const { clusters: K, pca: M } = compressed.ct;
    const vertexTex = indexTexture(compressed.vertexData, maxTex, `the compressed data of ${bake.nVertices} vertices`);
    clusterTex = indexTexture(new Float32Array(K * (M + 1) * 4), maxTex, "the cluster light");
    const defines = { PRT_PCA: M, PRT_VQUADS: compressed.vquads };
    cpcaMaterial = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaderSource("prt_cpca.vert", defines),
      fragmentShader: shaderSource("prt.frag", defines),
      uniforms: {
        ...common,
        uVertexData: { value: vertexTex.tex },
        uTexWidth: { value: vertexTex.width },
        uClusterLight: { value: clusterTex.tex },
        uClusterTexWidth: { value: clusterTex.width },
      },
      side: THREE.DoubleSide,
    });
  }
  const materialFor = (set: string) => (isCompressedSet(set) ? cpcaMaterial! : denseMaterialFor(set));
  const prtGeometry = new THREE.BufferGeometry();
  prtGeometry.setAttribute("aPosition", new THREE.BufferAttribute(bake.positions, 3));
  if (bake.normals) prtGeometry.setAttribute("aNormal", new THREE.BufferAttribute(bake.normals, 3));
  prtGeometry.setIndex(bake.index);
  const prtMesh = new THREE.Mesh(prtGeometry, materialFor(currentSet));
  prtMesh.frustumCulled = false;

  const bgMaterial = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("background.vert"),
    fragmentShader: shaderSource("background.frag"),
    uniforms: {
      uEnv: { value: null as THREE.Texture | null },
      uInvViewProj: { value: new THREE.Matrix4() },
      uEye: { value: new THREE.Vector3() },
      uEnvFromWorld: { value: new THREE.Matrix3() },
      uExposureScale: { value: 1 },
      uOutputLinear: { value: 0 },
    },
    depthTest: false,
    depthWrite: false,
  });
  const bgGeometry = new THREE.BufferGeometry();
  bgGeometry.setDrawRange(0, 3); // gl_VertexID 0..2, no attributes
  const bgMesh = new THREE.Mesh(bgGeometry, bgMaterial);
  bgMesh.frustumCulled = false;
  bgMesh.renderOrder = -1;

  const scene = new THREE.Scene();
  scene.add(bgMesh, prtMesh);

  // Camera (prtkit.render.gl.orbit_camera) and OrbitControls around the bounding sphere.
  const camera = new THREE.PerspectiveCamera(params.fov, 1, 0.01, 100);
  const controls = new OrbitControls(camera, canvas);
  controls.enablePan = false; // shift/right drag rotate the light instead
  controls.enableDamping = false;
  controls.target.copy(bake.centre);
  controls.minDistance = bake.radius * 1.05;
  controls.maxDistance = bake.radius * 50;

  const size = () => (params.size ? { w: params.size[0], h: params.size[1] } : { w: window.innerWidth, h: window.innerHeight });
  const autoDist = () => {
    const { w, h } = size();
    const halfY = (params.fov * Math.PI) / 360;
    const halfX = Math.atan((Math.tan(halfY) * w) / h);
    return AUTO_MARGIN / Math.sin(Math.min(halfX, halfY));
  };
  const placeCamera = (yaw: number, pitch: number, dist: number | null) => {
    const d = dist ?? autoDist();
    const y = (yaw * Math.PI) / 180, p = (pitch * Math.PI) / 180;
    const dir = new THREE.Vector3(Math.sin(y) * Math.cos(p), Math.sin(p), Math.cos(y) * Math.cos(p));
    camera.position.copy(bake.centre).addScaledVector(dir, d * bake.radius);
    camera.up.set(0, 1, 0);
    camera.lookAt(bake.centre);
  };
  placeCamera(params.yaw, params.pitch, params.dist);

  const resize = () => {
    const { w, h } = size();
    renderer.setPixelRatio(params.size ? 1 : window.devicePixelRatio);
    renderer.setSize(w, h, true);
    camera.aspect = w / h;
    requestRender();
  };
  window.addEventListener("resize", resize);

  // State.
  const state = {
    rot: [...params.rot] as [number, number, number],
    exposure: params.exposure,
    source: initialSource,
    showBackground: true,
  };
  let light: LightData | null = null;
  const lightCache = new Map<string, LightData>();
  const n2 = bake.order * bake.order;

  async function loadSource(value: string): Promise<LightData> {
    const cached = lightCache.get(value);
    if (cached) return cached;
    let raw: { coeffs: Float64Array; order: number };
    let envTexture: THREE.DataTexture | null = null;
    let label: string;
    if (value.startsWith("light:")) {
      const url = value.slice(6);
      raw = await loadLightJson(url);
      label = url;
    } else {
      const name = encodeURIComponent(value.slice(4));
      [raw, envTexture] = await Promise.all([
        (async () => parseLight(await (await fetchOk(`env/${name}/sh.json?order=${bake.order}`, "the environment's SH light")).json(), `env/${name}/sh.json`))(),
        loadEnvPixels(`env/${name}/pixels.f32`),
      ]);
      label = value.slice(4);
    }
    // Pad or truncate to the bake's order: T . L only meets the first order^2 coefficients.
    const coeffs = new Float64Array(n2 * 3);
    coeffs.set(raw.coeffs.subarray(0, Math.min(raw.coeffs.length, coeffs.length)));
    const note = raw.order === bake.order ? "" : ` (light order ${raw.order} ${raw.order > bake.order ? "truncated" : "zero-padded"} to ${bake.order})`;
    const data = { label, coeffs, order: raw.order, envTexture, note };
    lightCache.set(value, data);
    return data;
  }

  // Per-frame light: rotate the SH coefficients (never re-project), pack as gl.py's _pack_light.
  const rotation = new THREE.Matrix3();
  function updateLight(): void {
    if (!light) return;
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    const L = rotateSH(light.coeffs, 3, R);
    lightUniform.fill(0);
    for (let c = 0; c < 3; c++) for (let k = 0; k < n2; k++) lightUniform[c * quads * 4 + k] = L[3 * k + c];
    if (compressed && clusterTex && isCompressedSet(currentSet)) {
      // The per-frame CPU work of a compressed bake: K * (M + 1) products (CpcaPrtMesh.draw's cluster_light).
      clusterLightTexels(compressed.ct, L, clusterTex.data, compressed.tables);
      clusterTex.tex.needsUpdate = true;
    }
    // Matrix3.elements is column-major: filling it with R's rows makes the GLSL matrix R^T = uEnvFromWorld.
    rotation.fromArray(R);
    bgMaterial.uniforms.uEnvFromWorld.value = rotation;
  }

  const viewProj = new THREE.Matrix4();
  function updateCamera(): void {
    camera.updateMatrixWorld();
    const dist = camera.position.distanceTo(bake.centre) / bake.radius;
    camera.near = Math.max((dist - 1) * bake.radius * 0.9, dist * bake.radius * 1e-3);
    camera.far = (dist + 1) * bake.radius * 1.1;
    camera.updateProjectionMatrix();
    viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
    common.uViewProj.value.copy(viewProj);
    bgMaterial.uniforms.uInvViewProj.value.copy(viewProj).invert();
    bgMaterial.uniforms.uEye.value.copy(camera.position);
    // Glossy: each vertex's view direction is toward the eye (GlossyPrtMesh.draw: uEye = camera.eye).
    if (glossy && denseMaterial) denseMaterial.uniforms.uEye.value.copy(camera.position);
  }

  // UI.
  const exposureInput = $<HTMLInputElement>("exposure"), yawInput = $<HTMLInputElement>("yaw"), pitchInput = $<HTMLInputElement>("pitch");
  const syncUi = () => {
    exposureInput.value = String(state.exposure);
    $("exposure-out").textContent = `${state.exposure >= 0 ? "+" : ""}${state.exposure.toFixed(1)} EV`;
    yawInput.value = String(state.rot[0]);
    $("yaw-out").textContent = `${Math.round(state.rot[0])}°`;
    pitchInput.value = String(state.rot[1]);
    $("pitch-out").textContent = `${Math.round(state.rot[1])}°`;
  };
  const wrap180 = (a: number) => ((((a + 180) % 360) + 360) % 360) - 180;
  exposureInput.addEventListener("input", () => { state.exposure = Number(exposureInput.value); syncUi(); requestRender(); });
  yawInput.addEventListener("input", () => { state.rot[0] = Number(yawInput.value); syncUi(); requestRender(); });
  pitchInput.addEventListener("input", () => { state.rot[1] = Number(pitchInput.value); syncUi(); requestRender(); });
  setSelect.addEventListener("change", () => { void api.setSet(setSelect.value).catch(reportError); });
  envSelect.addEventListener("change", () => { void api.setEnvironment(envSelect.value).catch(reportError); });
  const showBg = $<HTMLInputElement>("showbg");
  showBg.addEventListener("change", () => { state.showBackground = showBg.checked; requestRender(); });

  // Second drag: shift+drag or right-drag turns the light (and the background with it).
  let lightDrag: { x: number; y: number; id: number } | null = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    if (e.button === 2 || (e.button === 0 && e.shiftKey)) {
      lightDrag = { x: e.clientX, y: e.clientY, id: e.pointerId };
      canvas.setPointerCapture(e.pointerId);
    }
  }, { capture: true });
  canvas.addEventListener("pointermove", (e) => {
    if (!lightDrag || e.pointerId !== lightDrag.id) return;
    state.rot[0] = wrap180(state.rot[0] + (e.clientX - lightDrag.x) * LIGHT_DRAG_DEG_PER_PX);
    state.rot[1] = Math.max(-90, Math.min(90, state.rot[1] + (e.clientY - lightDrag.y) * LIGHT_DRAG_DEG_PER_PX));
    lightDrag.x = e.clientX;
    lightDrag.y = e.clientY;
    syncUi();
    requestRender();
  });
  const endDrag = (e: PointerEvent) => { if (lightDrag && e.pointerId === lightDrag.id) lightDrag = null; };
  canvas.addEventListener("pointerup", endDrag);
  canvas.addEventListener("pointercancel", endDrag);
  canvas.addEventListener("dblclick", () => { placeCamera(params.yaw, params.pitch, params.dist); controls.update(); requestRender(); });
  controls.addEventListener("change", () => requestRender());

  // Rendering: continuous (FPS readout) unless ?loop=0, then on demand.
  const fpsEl = $("fps");
  let framesInWindow = 0, windowStart = performance.now(), lastFrameMs = 0;
  const waiters: ((n: number) => void)[] = [];
  let dirty = true, scheduled = false;

  function render(): void {
    if (!light) return;
    const t0 = performance.now();
    updateCamera();
    updateLight();
    const scale = Math.pow(2, state.exposure);
    common.uExposureScale.value = scale;
    bgMaterial.uniforms.uExposureScale.value = scale;
    const env = light.envTexture;
    const bgIsEnv = params.background === "env" || (params.background === null && env !== null && state.showBackground);
    bgMesh.visible = bgIsEnv && env !== null;
    bgMaterial.uniforms.uEnv.value = env;
    const solid = Array.isArray(params.background) ? params.background : DEFAULT_BACKGROUND;
    renderer.setClearColor(new THREE.Color(solid[0], solid[1], solid[2]), 1);
    renderer.render(scene, camera);
    lastFrameMs = performance.now() - t0;
    window.prtkitFrame++;
    if (!window.prtkitReady && !window.prtkitError) {
      window.prtkitReady = true;
      $("loading").hidden = true;
    }
    waiters.splice(0).forEach((f) => f(window.prtkitFrame));
    if (!params.loop) {
      fpsEl.textContent = `on demand (loop=0) · last frame ${lastFrameMs.toFixed(1)} ms to submit`;
      return;
    }
    framesInWindow++;
    const now = performance.now();
    if (now - windowStart >= 500) {
      const fps = (framesInWindow * 1000) / (now - windowStart);
      fpsEl.textContent = `${fps.toFixed(fps < 10 ? 1 : 0)} fps · ${(1000 / Math.max(fps, 1e-3)).toFixed(1)} ms/frame`;
      framesInWindow = 0;
      windowStart = now;
    }
  }

  function requestRender(): void {
    dirty = true;
    if (params.loop || scheduled) return;
    scheduled = true;
    requestAnimationFrame(() => {
      scheduled = false;
      if (dirty) {
        dirty = false;
        render();
      }
    });
  }

  const nextFrame = () => new Promise<number>((resolve) => { waiters.push(resolve); requestRender(); });

  const api: ViewerApi = {
    setLightRotation(yaw, pitch = 0, roll = 0) {
      state.rot = [yaw, pitch, roll];
      syncUi();
      return nextFrame();
    },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) {
      state.exposure = ev;
      syncUi();
      return nextFrame();
    },
    async setSet(name) {
      if (!hasSet(name)) throw new ViewerError("Unknown transfer set", `${name}: ${bake.name} holds ${setNames.join(", ")}`);
      currentSet = name;
      setSelect.value = name;
      prtMesh.material = materialFor(name);
      updateInfo();
      return nextFrame();
    },
    async setEnvironment(value) {
      const v = value.includes(":") ? value : "env:" + value;
      envSelect.disabled = true;
      try {
        light = await loadSource(v);
      } finally {
        envSelect.disabled = false;
      }
      state.source = v;
      envSelect.value = v;
      updateInfo();
      return nextFrame();
    },
    setCamera(yaw, pitch, dist) {
      placeCamera(yaw, pitch, dist ?? null);
      controls.update();
      return nextFrame();
    },
    frame: nextFrame,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: currentSet, sets: setNames, source: state.source, order: bake.order, channels: bake.channels,
      material: glossy ? { ...glossy } : "diffuse",
      compression: compressed ? { method: "cpca", clusters: compressed.ct.clusters, pca: compressed.ct.pca, bits: compressed.bits, set: bake.meta.mode } : null,
      vertices: bake.nVertices, camera: camera.position.toArray(), target: bake.centre.toArray(),
      canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  function updateInfo(): void {
    const src = bake.meta.meta?.source ? `${bake.meta.meta.source} · ` : "";
    const mat = glossy ? ` · glossy ${glossy.lobe}:${glossy.exponent} (D ${fmtColour(glossy.diffuse)}, S ${fmtColour(glossy.specular)})` : "";
    const cpca = isCompressedSet(currentSet) && compressed
      ? ` (compressed: CPCA K ${compressed.ct.clusters}, M ${compressed.ct.pca}, ${compressed.bits}-bit)` : "";
    $("info").textContent = `${bake.name}: ${src}${bake.nVertices} vertices · order ${bake.order} · ${bake.channels} channel${bake.channels > 1 ? "s" : ""}${mat} · set ${currentSet}${cpca}${light?.note ?? ""}`;
  }

  light = await loadSource(initialSource);
  controls.update();
  updateInfo();
  syncUi();
  resize();
  if (params.loop) renderer.setAnimationLoop(render);
  else requestRender();
}

main().catch((e) => reportError(e, "The viewer could not start"));
