// Texture-space bakes (docs/texture-space.md, docs/format-bake.md "Texture
// bakes"): the .glb reader of the viewer.  The mesh has POSITION, NORMAL,
// TEXCOORD_0 and indices; materials[0].extras.prtkit holds the transfer as
// 16-bit RGBA PNG data URIs whose samples are IEEE binary16 bit patterns
// ("png16-half").  The PNGs are inflated with DecompressionStream (browsers
// and node >= 18) and unfiltered here, because a browser's image decoder
// would reduce them to 8 bits.  The result is shaped like ../sh/bake_glb.js's Bake
// (so the camera, the info line and the light loader work unchanged) plus a
// `texture` member: the layers for a sampler2DArray, layer c * Q + q holding
// coefficients 4q..4q+3 of channel c, rows top first (glTF's v down = GL's t).
import * as THREE from "three";
import { ViewerError } from "../../core/errors.js";

export const TEXTURE_FORMAT = "prtkit-texture-bake";
const PNG_URI = "data:image/png;base64,";

/**
 * @typedef {object} TransferLayers
 * @property {number} width
 * @property {number} height
 * @property {number} layers C * ceil(order^2 / 4)
 * @property {Uint16Array} data layers * height * width * 4 half-float bit patterns
 */

/** @param {ArrayBuffer} buffer @returns {{ json: any, bin: Uint8Array | null }} */
function glbChunks(buffer) {
  const dv = new DataView(buffer);
  if (buffer.byteLength < 20 || dv.getUint32(0, true) !== 0x46546c67) throw new ViewerError("Not a glTF binary", "bad GLB header");
  let off = 12;
  let json = null;
  let bin = null;
  while (off + 8 <= buffer.byteLength) {
    const len = dv.getUint32(off, true), type = dv.getUint32(off + 4, true);
    const body = new Uint8Array(buffer, off + 8, Math.min(len, buffer.byteLength - off - 8));
    if (type === 0x4e4f534a) json = JSON.parse(new TextDecoder().decode(body));
    else if (type === 0x004e4942) bin = body;
    off += 8 + len;
  }
  if (!json) throw new ViewerError("Not a glTF binary", "no JSON chunk");
  return { json, bin };
}

/** Whether a .glb's JSON declares a texture bake (asked by kinds/index.ts only). @param {ArrayBuffer} buffer */
export function isTextureBake(buffer) {
  try {
    return glbChunks(buffer).json?.materials?.[0]?.extras?.prtkit?.format === TEXTURE_FORMAT;
  } catch {
    return false;
  }
}

/** @param {Uint8Array} data @returns {Promise<Uint8Array>} zlib-inflated bytes */
async function inflate(data) {
  const stream = new Blob([new Uint8Array(data)]).stream().pipeThrough(new DecompressionStream("deflate"));
  return new Uint8Array(await new Response(stream).arrayBuffer());
}

/**
 * A 16-bit RGBA PNG -> its samples (height * width * 4, the uint16 values) in row order.
 * @param {Uint8Array} png @returns {Promise<{ width: number, height: number, samples: Uint16Array }>}
 */
export async function decodePng16(png) {
  const dv = new DataView(png.buffer, png.byteOffset, png.byteLength);
  if (png.length < 33 || dv.getUint32(0) !== 0x89504e47) throw new ViewerError("Unusable texture bake", "a transfer image is not a PNG");
  let off = 8, width = 0, height = 0;
  const idat = [];
  while (off + 8 <= png.length) {
    const len = dv.getUint32(off), type = String.fromCharCode(...png.subarray(off + 4, off + 8));
    const body = png.subarray(off + 8, off + 8 + len);
    if (type === "IHDR") {
      width = dv.getUint32(off + 8);
      height = dv.getUint32(off + 12);
      if (body[8] !== 16 || body[9] !== 6 || body[12] !== 0) throw new ViewerError("Unusable texture bake", "a transfer image is not a 16-bit RGBA non-interlaced PNG");
    } else if (type === "IDAT") idat.push(body);
    else if (type === "IEND") break;
    off += 12 + len;
  }
  const joined = new Uint8Array(idat.reduce((n, c) => n + c.length, 0));
  let p = 0;
  for (const c of idat) { joined.set(c, p); p += c.length; }
  const raw = await inflate(joined);
  const bpp = 8, stride = width * bpp;
  if (raw.length !== height * (stride + 1)) throw new ViewerError("Unusable texture bake", "a transfer image's data is truncated");
  const out = new Uint8Array(height * stride);
  for (let y = 0; y < height; y++) {
    const f = raw[y * (stride + 1)], src = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = out.subarray(y * stride, (y + 1) * stride), up = y ? out.subarray((y - 1) * stride, y * stride) : null;
    for (let i = 0; i < stride; i++) {
      const a = i >= bpp ? row[i - bpp] : 0, b = up ? up[i] : 0, c = up && i >= bpp ? up[i - bpp] : 0;
      let v = src[i];
      if (f === 1) v += a;
      else if (f === 2) v += b;
      else if (f === 3) v += (a + b) >> 1;
      else if (f === 4) {
        const pp = a + b - c, pa = Math.abs(pp - a), pb = Math.abs(pp - b), pc = Math.abs(pp - c);
        v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
      } else if (f !== 0) throw new ViewerError("Unusable texture bake", `PNG filter ${f} is not defined`);
      row[i] = v & 255;
    }
  }
  const samples = new Uint16Array(height * width * 4);
  for (let i = 0; i < samples.length; i++) samples[i] = (out[2 * i] << 8) | out[2 * i + 1]; // PNG is big-endian
  return { width, height, samples };
}

/** base64 → bytes @param {string} text */
function fromBase64(text) {
  const bin = atob(text);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

/**
 * Copy of accessor `i` (the layouts prtkit writes: tightly packed, FLOAT or UNSIGNED_INT).
 * @param {any} json @param {Uint8Array | null} bin @param {number} i @param {number} comps
 * @param {boolean} integer whether the accessor must be UNSIGNED_INT (else FLOAT)
 * @returns {Float32Array | Uint32Array}
 */
function accessor(json, bin, i, comps, integer) {
  const a = json.accessors?.[i];
  const v = a && json.bufferViews?.[a.bufferView];
  if (!a || !v || !bin) throw new ViewerError("Unusable texture bake", `accessor ${i} is missing`);
  const off = bin.byteOffset + (v.byteOffset || 0) + (a.byteOffset || 0);
  const n = a.count * comps;
  if (a.componentType === (integer ? 5125 : 5126)) {
    const bytes = bin.buffer.slice(off, off + 4 * n);
    return integer ? new Uint32Array(bytes) : new Float32Array(bytes);
  }
  throw new ViewerError("Unusable texture bake", `accessor ${i}: component type ${a.componentType} is not read`);
}

/** Read a texture bake .glb. @param {ArrayBuffer} buffer @param {string} name */
export async function readTextureBake(buffer, name) {
  const { json, bin } = glbChunks(buffer);
  const info = json.materials?.[0]?.extras?.prtkit;
  if (info?.format !== TEXTURE_FORMAT) throw new ViewerError("Not a texture bake", `${name}: materials[0].extras.prtkit.format`);
  if (info.encoding !== "png16-half") throw new ViewerError("Unusable texture bake", `${name}: encoding ${info.encoding}`);
  const order = info.order, channels = info.channels, quads = Math.ceil((order * order) / 4);
  const [width, height] = info.texture_size;
  const uris = info.transfer_images;
  if (!Array.isArray(uris) || uris.length !== channels * quads) throw new ViewerError("Unusable texture bake", `${name}: expected ${channels * quads} transfer images`);
  const data = new Uint16Array(uris.length * width * height * 4);
  for (let i = 0; i < uris.length; i++) {
    if (typeof uris[i] !== "string" || !uris[i].startsWith(PNG_URI)) throw new ViewerError("Unusable texture bake", `${name}: transfer image ${i} is not a PNG data URI`);
    const img = await decodePng16(fromBase64(uris[i].slice(PNG_URI.length)));
    if (img.width !== width || img.height !== height) throw new ViewerError("Unusable texture bake", `${name}: transfer image ${i} is ${img.width}x${img.height}`);
    data.set(img.samples, i * width * height * 4);
  }
  const prim = json.meshes?.[0]?.primitives?.[0];
  const positions = /** @type {Float32Array} */ (accessor(json, bin, prim.attributes.POSITION, 3, false));
  const uvs = /** @type {Float32Array} */ (accessor(json, bin, prim.attributes.TEXCOORD_0, 2, false));
  const indices = /** @type {Uint32Array} */ (accessor(json, bin, prim.indices, 1, true));
  const nVertices = positions.length / 3;
  // Bounding sphere as prtkit.render.gl.bounding_sphere: box centre, farthest vertex.
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let v = 0; v < nVertices; v++) for (let k = 0; k < 3; k++) {
    lo[k] = Math.min(lo[k], positions[3 * v + k]);
    hi[k] = Math.max(hi[k], positions[3 * v + k]);
  }
  const c = lo.map((l, k) => 0.5 * (l + hi[k]));
  let r2 = 0;
  for (let v = 0; v < nVertices; v++) {
    const dx = positions[3 * v] - c[0], dy = positions[3 * v + 1] - c[1], dz = positions[3 * v + 2] - c[2];
    r2 = Math.max(r2, dx * dx + dy * dy + dz * dz);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("aPosition", new THREE.BufferAttribute(positions, 3));
  geometry.setAttribute("aUV", new THREE.BufferAttribute(uvs, 2));
  const index = new THREE.BufferAttribute(indices, 1);
  geometry.setIndex(index);
  return {
    name, order, channels, quads, glossy: null, compressed: null, perChannel: order * order,
    meta: { format: info.format, convention: info.convention, order, channels, mode: info.mode, meta: info.meta },
    positions, normals: null, index, nVertices, uvs,
    centre: new THREE.Vector3(c[0], c[1], c[2]), radius: r2 > 0 ? Math.sqrt(r2) : 1, geometry,
    sets: { [info.mode]: [] },
    texture: /** @type {TransferLayers} */ ({ width, height, layers: uris.length, data }),
  };
}

/** Half-float bits → number (for tests and the CPU side). @param {number} h */
export function halfToFloat(h) {
  const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 31, m = h & 1023;
  if (e === 0) return s * m * 2 ** -24;
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * 2 ** (e - 15);
}
