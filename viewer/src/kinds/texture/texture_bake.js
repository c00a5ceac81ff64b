// Texture-space bakes (docs/texture-space.md, docs/format-bake.md "Texture
// bakes"): the .glb reader of the viewer.  The mesh has POSITION, NORMAL,
// TEXCOORD_0 and indices.  Material 0's extension PRTKIT_texture_transfer
// lists the transfer textures: real glTF images (a bufferView, image/png),
// 16-bit RGBA PNGs of normalised samples n, value = offset + scale * n / 65535
// per RGBA channel, each entry naming its channel and the coefficient in each
// of R, G, B, A ("png16-unorm").  Files of the old layout (materials[0].extras
// .prtkit, 16-bit PNG data URIs whose samples are IEEE binary16 bit patterns,
// "png16-half") are still read.  The PNGs are inflated with DecompressionStream
// (browsers and node >= 18) and unfiltered here, because a browser's image
// decoder would reduce them to 8 bits.  The result is shaped like
// ../sh/bake_glb.js's Bake (so the camera, the info line and the light loader
// work unchanged) plus a `texture` member: the layers for a sampler2DArray,
// layer c * Q + q holding coefficients 4q..4q+3 of channel c as half floats
// (rounded to nearest even from the float32 value, as numpy's astype(float16)),
// rows top first (glTF's v down = GL's t).
// The mesh's accessors are read by ../wavelet/wavelet_glb.js's accessorReader (any byteStride and component
// type, normalised integers) and placed by the node (quantize's translation and scale), so a file that
// glTF-Transform rewrote reads as prtkit reads it; Draco and meshopt data is refused by name.
import * as THREE from "three";
import { ViewerError } from "../../core/errors.js";
import { UNDECODED, accessorReader, placeMesh, readIndices } from "../wavelet/wavelet_glb.js";

export const TEXTURE_FORMAT = "prtkit-texture-bake";
/** The material extension of the texture layout (prtkit.kinds.texture.glb.EXTENSION). */
export const TEXTURE_EXTENSION = "PRTKIT_texture_transfer";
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

/**
 * The texture bake's description in a .glb's JSON: the extension (current layout) or extras.prtkit (old), or null.
 * @param {any} json @returns {{ legacy: boolean, info: any } | null}
 */
function textureInfo(json) {
  const mat = json?.materials?.[0];
  const ext = mat?.extensions?.[TEXTURE_EXTENSION];
  if (ext?.format === TEXTURE_FORMAT) return { legacy: false, info: ext };
  if (mat?.extras?.prtkit?.format === TEXTURE_FORMAT) return { legacy: true, info: mat.extras.prtkit };
  return null;
}

/** Whether a .glb's JSON declares a texture bake (asked by kinds/sniff.ts only). @param {ArrayBuffer} buffer */
export function isTextureBake(buffer) {
  try {
    return textureInfo(glbChunks(buffer).json) !== null;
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

/** @param {unknown} v @param {number} n @returns {v is number[]} */
const numbers = (v, n) => Array.isArray(v) && v.length === n && v.every((x) => typeof x === "number" && Number.isFinite(x));

/**
 * The bytes of image `j` of the .glb: a PNG in a bufferView inside the BIN chunk.
 * @param {any} json @param {Uint8Array | null} bin @param {number} j @param {string} what
 */
function imageBytes(json, bin, j, what) {
  const img = json.images?.[j];
  const v = img && json.bufferViews?.[img.bufferView];
  if (!img || img.mimeType !== "image/png" || !v || !bin || (v.buffer || 0) !== 0) throw new ViewerError("Unusable texture bake", `${what}: image ${j} is not a PNG in a bufferView`);
  const off = v.byteOffset || 0;
  if (!(off >= 0 && v.byteLength >= 0 && off + v.byteLength <= bin.length)) throw new ViewerError("Unusable texture bake", `${what}: bufferView ${img.bufferView} runs past the buffer`);
  return bin.subarray(off, off + v.byteLength);
}

/**
 * The transfer layers of the current layout: each texture of the extension decoded and dequantised into its
 * channel's layers, every coefficient of every channel held exactly once.
 * @param {any} json @param {Uint8Array | null} bin @param {any} info @param {string} name
 * @param {number} channels @param {number} n2 @param {number} width @param {number} height
 */
async function extensionLayers(json, bin, info, name, channels, n2, width, height) {
  const quads = Math.ceil(n2 / 4), texels = width * height;
  const entries = info.textures;
  if (info.encoding !== "png16-unorm") throw new ViewerError("Unusable texture bake", `${name}: encoding ${info.encoding}`);
  if (!Array.isArray(entries) || entries.length !== channels * quads) throw new ViewerError("Unusable texture bake", `${name}: expected ${channels * quads} transfer textures`);
  const data = new Uint16Array(channels * quads * texels * 4);
  const held = new Set();
  for (let i = 0; i < entries.length; i++) {
    const e = entries[i], what = `${name}: ${TEXTURE_EXTENSION} texture ${i}`;
    const tex = json.textures?.[e?.index];
    const { channel, coefficients: ks, scale, offset } = e ?? {};
    if (!tex || !Number.isInteger(tex.source)) throw new ViewerError("Unusable texture bake", `${what}: texture ${e?.index} does not exist`);
    if (!Number.isInteger(channel) || channel < 0 || channel >= channels) throw new ViewerError("Unusable texture bake", `${what}: channel ${channel}`);
    if (!Array.isArray(ks) || ks.length !== 4 || !ks.every((k) => Number.isInteger(k) && k >= -1 && k < n2)) throw new ViewerError("Unusable texture bake", `${what}: coefficients`);
    if (!numbers(scale, 4) || !numbers(offset, 4)) throw new ViewerError("Unusable texture bake", `${what}: scale and offset must be 4 numbers each`);
    const img = await decodePng16(imageBytes(json, bin, tex.source, what));
    if (img.width !== width || img.height !== height) throw new ViewerError("Unusable texture bake", `${what}: image is ${img.width}x${img.height}`);
    for (let j = 0; j < 4; j++) {
      const k = ks[j];
      if (k < 0) continue;
      if (held.has(channel * n2 + k)) throw new ViewerError("Unusable texture bake", `${what}: channel ${channel} coefficient ${k} is held twice`);
      held.add(channel * n2 + k);
      const base = (channel * quads + (k >> 2)) * texels * 4 + (k & 3);
      for (let t = 0; t < texels; t++) data[base + 4 * t] = floatToHalf(offset[j] + scale[j] * (img.samples[4 * t + j] / 65535));
    }
  }
  if (held.size !== channels * n2) throw new ViewerError("Unusable texture bake", `${name}: the transfer textures do not hold every coefficient`);
  return data;
}

/**
 * The transfer layers of the old layout: the data URIs of extras.prtkit, already half-float bit patterns.
 * @param {any} info @param {string} name @param {number} layers @param {number} width @param {number} height
 */
async function legacyLayers(info, name, layers, width, height) {
  if (info.encoding !== "png16-half") throw new ViewerError("Unusable texture bake", `${name}: encoding ${info.encoding}`);
  const uris = info.transfer_images;
  if (!Array.isArray(uris) || uris.length !== layers) throw new ViewerError("Unusable texture bake", `${name}: expected ${layers} transfer images`);
  const data = new Uint16Array(layers * width * height * 4);
  for (let i = 0; i < uris.length; i++) {
    if (typeof uris[i] !== "string" || !uris[i].startsWith(PNG_URI)) throw new ViewerError("Unusable texture bake", `${name}: transfer image ${i} is not a PNG data URI`);
    const img = await decodePng16(fromBase64(uris[i].slice(PNG_URI.length)));
    if (img.width !== width || img.height !== height) throw new ViewerError("Unusable texture bake", `${name}: transfer image ${i} is ${img.width}x${img.height}`);
    data.set(img.samples, i * width * height * 4);
  }
  return data;
}

/** Read a texture bake .glb (either layout). @param {ArrayBuffer} buffer @param {string} name */
export async function readTextureBake(buffer, name) {
  const { json, bin } = glbChunks(buffer);
  const found = textureInfo(json);
  if (!found) throw new ViewerError("Not a texture bake", `${name}: materials[0].extensions.${TEXTURE_EXTENSION}.format`);
  const info = found.info;
  const packed = UNDECODED.find((e) => (json.extensionsUsed ?? []).includes(e));
  if (packed) throw new ViewerError("Unusable texture bake", `${name}: compressed with ${packed}, which the viewer does not decode (prtkit relight and render read it)`);
  const order = info.order, channels = info.channels, quads = Math.ceil((order * order) / 4);
  if (!Number.isInteger(order) || order < 1 || order > 16 || (channels !== 1 && channels !== 3)) throw new ViewerError("Unusable texture bake", `${name}: order ${order}, channels ${channels}`);
  const [width, height] = Array.isArray(info.texture_size) ? info.texture_size : [0, 0];
  if (!Number.isInteger(width) || !Number.isInteger(height) || width < 16 || height < 16 || width > 8192 || height > 8192) throw new ViewerError("Unusable texture bake", `${name}: texture_size ${info.texture_size}`);
  const layers = channels * quads;
  const data = found.legacy
    ? await legacyLayers(info, name, layers, width, height)
    : await extensionLayers(json, bin, info, name, channels, order * order, width, height);
  const prim = json.meshes?.[0]?.primitives?.[0];
  const bad = (/** @type {string} */ m) => new ViewerError("Unusable texture bake", `${name}: ${m}`);
  if (!prim || !bin) throw bad("no mesh primitive or no BIN chunk");
  // A glTF tool may interleave (byteStride), quantise (normalised integers, a node scale) or renumber the mesh.
  const read = accessorReader(json, buffer.slice(bin.byteOffset, bin.byteOffset + bin.byteLength), bad);
  const positions = Float32Array.from(read(prim.attributes?.POSITION, 3).values);
  const uvs = Float32Array.from(read(prim.attributes?.TEXCOORD_0, 2).values);
  const indices = readIndices(prim.indices, read, bad);
  const nVertices = positions.length / 3;
  if (uvs.length !== 2 * nVertices) throw bad("TEXCOORD_0 must hold one uv per POSITION");
  if (indices.some((i) => i >= nVertices)) throw bad("an index lies outside the vertices");
  placeMesh(json, positions, bad);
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
    texture: /** @type {TransferLayers} */ ({ width, height, layers, data }),
  };
}

const f32 = new Float32Array(1), u32 = new Uint32Array(f32.buffer);

/**
 * Number → half-float bits, rounded to nearest even from its float32 value (numpy's float32 → float16;
 * THREE.DataUtils.toHalfFloat truncates).  Beyond the half range: ±Infinity.  @param {number} v
 */
export function floatToHalf(v) {
  f32[0] = v;
  const x = u32[0], sign = (x >>> 16) & 0x8000, exp = (x >>> 23) & 0xff;
  let m = x & 0x7fffff;
  if (exp === 0xff) return sign | 0x7c00 | (m ? 0x200 : 0);
  const e = exp - 112; // the half's biased exponent
  if (e >= 31) return sign | 0x7c00;
  if (e <= 0) { // a subnormal half (or zero)
    if (e < -10) return sign;
    m |= 0x800000;
    const shift = 14 - e, rem = m & ((1 << shift) - 1), halfway = 1 << (shift - 1);
    let h = m >>> shift;
    if (rem > halfway || (rem === halfway && h & 1)) h++;
    return sign | h;
  }
  let h = (e << 10) | (m >>> 13);
  const rem = m & 0x1fff;
  if (rem > 0x1000 || (rem === 0x1000 && h & 1)) h++; // a carry into the exponent is still right (up to Infinity)
  return sign | h;
}

/** Half-float bits → number (for tests and the CPU side). @param {number} h */
export function halfToFloat(h) {
  const s = h & 0x8000 ? -1 : 1, e = (h >> 10) & 31, m = h & 1023;
  if (e === 0) return s * m * 2 ** -24;
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * 2 ** (e - 15);
}
