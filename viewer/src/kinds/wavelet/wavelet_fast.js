// The per-frame wavelet chain as the worker runs it (issue 30; docs/viewer.md, "Wavelet bakes"): the
// steps of wavelet.js with what does not change between frames kept:
// * the sampler's sub-texel directions and solid angles per (map height, N);
// * the light's Haar coefficients for the last (map, rotation): a K or weighting change costs only
//   top K and the product, a turn of the light the resampling and the rest;
// * the ranking weights per weighting.
// * the transfer copied once into a WebAssembly module's memory for the product (wavelet_wasm.js;
//   1-channel bakes, the JavaScript loop otherwise).
// top K selects by one native sort of the scores (wavelet.js topK), the product reads only the K kept
// coefficients' entries; every number is the one the straightforward chain gives, bit for bit.
// DOM-free: the worker (wavelet_worker.js), the benchmark and the node tests call it.
import { wasmProduct } from "./wavelet_wasm.js";
import { cubeSampler, defaultSupersample, environmentCube, forwardHaar, selectionWeights, sparseProduct, topK } from "./wavelet.js";

/**
 * @typedef {object} RelightFrame
 * @property {Float32Array} colours (V*3) exit radiance, vertex-major
 * @property {Int32Array} indices the K kept coefficients, ascending
 * @property {Float64Array} values (K*3) their light values
 * @property {number} ms the whole frame
 * @property {number} resampleMs the cube resampling (0 when the light's coefficients were reused)
 * @property {number} haarMs the Haar transform (0 when reused)
 * @property {number} topMs top K
 * @property {number} productMs the sparse product
 */

/**
 * A relighter for one bake: setEnvironment(rgba, w, h) once per map, then frame(R, K, weighting)
 * per frame (R row-major 3x3, rotating the map: L'(w) = L(R^T w)).  `wasm: false` keeps the
 * product in JavaScript (the benchmark's side-by-side); `wasm` tells which one runs.
 * @param {import("./wavelet.js").WaveletBake} bake
 * @param {{ wasm?: boolean }} [options]
 */
export function waveletRelighter(bake, { wasm = true } = {}) {
  const fast = wasm ? wasmProduct(bake) : null;
  const product = fast ?? ((/** @type {Int32Array} */ i, /** @type {Float64Array} */ v) => sparseProduct(bake, i, v));
  /** @type {{ rgba: Float32Array, w: number, h: number, sampler: import("./wavelet.js").CubeSampler } | null} */
  let env = null;
  /** @type {{ key: string, coeffs: Float64Array } | null} */
  let light = null;
  /** @type {Map<string, Float64Array>} */
  const weights = new Map();
  return {
    wasm: fast !== null,
    /** @param {Float32Array} rgba (H*W*4) @param {number} w @param {number} h */
    setEnvironment(rgba, w, h) {
      const sub = defaultSupersample(h, bake.size);
      const sampler = env && env.sampler.sub === sub ? env.sampler : cubeSampler(bake.size, sub);
      env = { rgba, w, h, sampler };
      light = null;
    },
    /**
     * @param {ArrayLike<number>} R @param {number} terms @param {string} weighting
     * @returns {RelightFrame}
     */
    frame(R, terms, weighting) {
      if (!env) throw new Error("frame before the environment");
      const t0 = performance.now();
      let resampleMs = 0, haarMs = 0;
      const key = Array.from(R).join(",");
      if (!light || light.key !== key) {
        const cube = environmentCube(env.rgba, env.w, env.h, R, env.sampler);
        const t1 = performance.now();
        forwardHaar(cube, bake.size);
        light = { key, coeffs: cube };
        resampleMs = t1 - t0;
        haarMs = performance.now() - t1;
      }
      const t2 = performance.now();
      let w = weights.get(weighting);
      if (!w) weights.set(weighting, (w = selectionWeights(bake.size, weighting, bake)));
      const { indices, values } = topK(light.coeffs, terms, w);
      const t3 = performance.now();
      const colours = product(indices, values);
      const t4 = performance.now();
      return { colours, indices, values, ms: t4 - t0, resampleMs, haarMs, topMs: t3 - t2, productMs: t4 - t3 };
    },
  };
}
