// Float textures the vertex shaders read by index (texelFetch), as
// prtkit.render.gl.transfer_texture lays them out: RGBA32F, 2048 texels wide,
// row-major.
import * as THREE from "three";
import { setReader, type Bake } from "./bake_glb.js";
import { ViewerError } from "./errors.js";

const TRANSFER_TEXTURE_WIDTH = 2048;

export interface IndexTexture {
  tex: THREE.DataTexture;
  width: number;
  data: Float32Array;
}

function floatTexture(data: Float32Array, width: number, rows: number): THREE.DataTexture {
  const tex = new THREE.DataTexture(data, width, rows, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return tex;
}

/** Width and rows of a texture of `texels` (at least one row), or ViewerError if it cannot fit. */
function layout(texels: number, maxSize: number, what: string): { width: number; rows: number } {
  let width = TRANSFER_TEXTURE_WIDTH;
  if (Math.ceil(texels / width) > maxSize) width = maxSize;
  const rows = Math.max(1, Math.ceil(texels / width));
  if (rows > maxSize) throw new ViewerError("The model is too large", `${what} does not fit a ${maxSize}^2 texture`);
  return { width, rows };
}

/** An RGBA32F texture of `data` (4 floats a texel) read row-major by index. */
export function indexTexture(data: Float32Array, maxSize: number, what: string): IndexTexture {
  const { width, rows } = layout(data.length / 4, maxSize, what);
  const full = new Float32Array(rows * width * 4);
  full.set(data);
  return { tex: floatTexture(full, width, rows), width, data: full };
}

/**
 * Transfer texels of one dense set (prtkit.render.gl.transfer_texture): vectors in the layout of
 * prt_diffuse.vert (prtkit.render.gl._pack_transfer), matrices in that of prt_glossy.vert
 * (prtkit.render.glossy.pack_matrices).  Both are "rows" of order^2 floats, each padded to
 * whole texels: C rows a vertex (T[v, c]) or C * order^2 (M[v, c, i]).  The VEC4 attributes
 * hold the same rows back to back (docs/format-bake.md).
 */
export function transferTexture(bake: Bake, set: string, maxSize: number): IndexTexture {
  const V = bake.nVertices, Q = bake.quads, n2 = bake.order * bake.order;
  const rowsPerVertex = bake.glossy ? bake.channels * n2 : bake.channels;
  const { width, rows } = layout(V * rowsPerVertex * Q, maxSize, `transfer of ${V} vertices x ${rowsPerVertex * Q} texels`);
  const data = new Float32Array(rows * width * 4);
  const read = setReader(bake, set);
  const flat = new Float32Array(rowsPerVertex * n2);
  for (let v = 0; v < V; v++) {
    read(v, flat);
    const base = v * rowsPerVertex * Q * 4;
    for (let r = 0; r < rowsPerVertex; r++) for (let k = 0; k < n2; k++) data[base + r * Q * 4 + k] = flat[r * n2 + k];
  }
  return { tex: floatTexture(data, width, rows), width, data };
}
