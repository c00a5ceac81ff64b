// The light a user hands the three.js module (prtkit-three.ts, prtkit-three-ldprt.ts): SH radiance rows in
// prtkit's basis, flat or as rows or as a light JSON, and its rotation as prtkit render's --rotate-light.
import { eulerYXZ } from "../src/math/sh_rotation.js";

/** The SH light: order^2 rows of RGB radiance in prtkit's basis, flat (row k at 3k..3k+2), as rows, or a prtkit light JSON. */
export type ShLight = ArrayLike<number> | number[][] | { coefficients: number[][] };

/** A light rotation as `prtkit render --rotate-light`: yaw, pitch, roll in degrees (R = Ry Rx Rz), or a row-major 3x3. */
export type LightRotation = [number, number, number] | number[];

export const IDENTITY = [1, 0, 0, 0, 1, 0, 0, 0, 1];

/** The flat (order^2 x 3) light of `light`, truncated or zero padded to `order`. */
export function flatLight(light: ShLight, order: number): Float64Array {
  const n2 = order * order;
  const out = new Float64Array(n2 * 3);
  const rows = Array.isArray(light) && Array.isArray(light[0]) ? (light as number[][])
    : !Array.isArray(light) && typeof light === "object" && "coefficients" in light ? light.coefficients : null;
  if (rows) {
    for (let k = 0; k < Math.min(n2, rows.length); k++) for (let c = 0; c < 3; c++) out[3 * k + c] = Number(rows[k][c]);
  } else {
    const flat = light as ArrayLike<number>;
    if (flat.length % 3 !== 0) throw new RangeError(`light: ${flat.length} values is not a multiple of 3 (rows of RGB)`);
    for (let i = 0; i < Math.min(out.length, flat.length); i++) out[i] = flat[i];
  }
  if (out.some((x) => !Number.isFinite(x))) throw new RangeError("light: the coefficients must be finite numbers");
  return out;
}

/** The row-major 3x3 of a rotation given as yaw, pitch, roll or as 9 numbers. */
export function rotationOf(rotation: LightRotation | undefined): number[] {
  if (!rotation) return IDENTITY;
  if (rotation.length === 9) return Array.from(rotation);
  if (rotation.length === 3) return eulerYXZ(rotation[0], rotation[1], rotation[2]);
  throw new RangeError("rotation: give [yaw, pitch, roll] in degrees or a row-major 3x3");
}

