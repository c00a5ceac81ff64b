// Quantised dense transfer sets of a bake .glb (prtkit.bakes.glossy_glb, docs/format-bake.md):
// a set listed in extras.prtkit.quantization is stored as normalized SHORT/BYTE VEC4 attributes,
// which GLTFLoader's getComponent gives back as n = max(q / qmax, -1); the value is
// offset[d] + scale[d] * n for value index d of the set (channel-major, then matrix row and
// column, or SH index).  Plain ES module with JSDoc types, like kinds/sh/bake_glb.js.

/**
 * The per-value dequantisation of one set, checked as prtkit.bakes.glossy_glb.glb_read_quantized checks it.
 * @typedef {{ bits: number, scale: Float64Array, offset: Float64Array }} Dequant
 */

/**
 * The dequantisation of set `set` (null when the set is stored as floats); throws bad(reason) for a malformed entry.
 * @param {unknown} quantization extras.prtkit.quantization (undefined for a float file)
 * @param {string} set
 * @param {number} width values per vertex of the set (channels * perChannel)
 * @param {(msg: string) => Error} bad
 * @returns {Dequant | null}
 */
export function dequantOf(quantization, set, width, bad) {
  if (quantization === undefined || quantization === null) return null;
  if (typeof quantization !== "object" || Array.isArray(quantization)) throw bad("quantization is not an object");
  const entry = /** @type {Record<string, unknown>} */ (quantization)[set];
  if (entry === undefined) return null;
  if (!entry || typeof entry !== "object") throw bad(`quantization of set ${set} is not an object`);
  const e = /** @type {Record<string, unknown>} */ (entry);
  const bits = Number(e.bits);
  if (bits !== 8 && bits !== 16) throw bad(`quantization of set ${set}: bits ${JSON.stringify(e.bits)} is not 8 or 16`);
  /** @param {string} key */
  const list = (key) => {
    const v = e[key];
    if (!Array.isArray(v) || v.length !== width) throw bad(`quantization of set ${set}: ${key} is not a list of ${width} numbers`);
    // Rounded to float32 as prtkit writes and reads them (the JSON holds the shortest decimal of each).
    const out = Float64Array.from(v, (x) => Math.fround(Number(x)));
    if (!out.every(Number.isFinite)) throw bad(`quantization of set ${set}: ${key} holds a value that is not a finite number`);
    return out;
  };
  const scale = list("scale"), offset = list("offset");
  if (scale.some((s) => s < 0)) throw bad(`quantization of set ${set}: a scale is negative`);
  return { bits, scale, offset };
}

/**
 * Dequantises in place the `n` values of `out` from index `o` (the set's values o .. o + n - 1).
 * @param {Dequant} dq
 * @param {Float32Array} out
 * @param {number} o
 * @param {number} n
 */
export function dequantInPlace(dq, out, o, n) {
  for (let j = 0; j < n; j++) out[o + j] = dq.offset[o + j] + dq.scale[o + j] * out[o + j];
}
