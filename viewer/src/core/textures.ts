// Float textures the vertex shaders read by index (texelFetch), as
// prtkit.render.gl.transfer_texture lays them out: RGBA32F, 2048 texels wide,
// row-major.
import * as THREE from "three";
import { ViewerError } from "./errors.js";

/** Texels per row (prtkit.render.gl.transfer_texture). */
const TRANSFER_TEXTURE_WIDTH = 2048;

export interface IndexTexture {
  tex: THREE.DataTexture;
  width: number;
  data: Float32Array;
}

/** An RGBA32F texture of `data` (width x rows texels), nearest-filtered, read by texelFetch. */
export function floatTexture(data: Float32Array, width: number, rows: number): THREE.DataTexture {
  const tex = new THREE.DataTexture(data, width, rows, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return tex;
}

/** Width and rows of a texture of `texels` (at least one row), or ViewerError if it cannot fit. */
export function textureLayout(texels: number, maxSize: number, what: string): { width: number; rows: number } {
  let width = TRANSFER_TEXTURE_WIDTH;
  if (Math.ceil(texels / width) > maxSize) width = maxSize;
  const rows = Math.max(1, Math.ceil(texels / width));
  if (rows > maxSize) throw new ViewerError("The model is too large", `${what} does not fit a ${maxSize}^2 texture`);
  return { width, rows };
}

/** An RGBA32F texture of `data` (4 floats a texel) read row-major by index. */
export function indexTexture(data: Float32Array, maxSize: number, what: string): IndexTexture {
  const { width, rows } = textureLayout(data.length / 4, maxSize, what);
  const full = new Float32Array(rows * width * 4);
  full.set(data);
  return { tex: floatTexture(full, width, rows), width, data: full };
}
