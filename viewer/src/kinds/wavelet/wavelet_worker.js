// The per-frame wavelet relighting off the page's thread (docs/viewer.md, "Wavelet bakes"):
// resample the rotated environment on the cube, Haar-transform it, keep the K best terms,
// sparse product with the bake's transfer; the vertex colours go back (transferred, not copied).
import { cubeSampler, defaultSupersample, environmentCube, forwardHaar, selectionWeights, sparseProduct, topK } from "./wavelet.js";

/** @type {import("./wavelet.js").WaveletBake | null} */
let bake = null;
/** @type {{ rgba: Float32Array, w: number, h: number } | null} */
let env = null;
/** @type {import("./wavelet.js").CubeSampler | null} */
let sampler = null;
/** @type {Map<string, Float64Array>} */
const weights = new Map();

self.onmessage = (/** @type {MessageEvent} */ e) => {
  const m = e.data;
  try {
    if (m.type === "bake") {
      bake = m.bake;
      weights.clear();
    } else if (m.type === "env") {
      env = { rgba: m.rgba, w: m.w, h: m.h };
      if (!bake) throw new Error("environment before the bake");
      sampler = cubeSampler(bake.size, defaultSupersample(m.h, bake.size));
    } else if (m.type === "frame") {
      if (!bake || !env || !sampler) throw new Error("frame before the bake and the environment");
      const t0 = performance.now();
      const cube = environmentCube(env.rgba, env.w, env.h, m.R, sampler);
      const t1 = performance.now();
      forwardHaar(cube, bake.size);
      let w = weights.get(m.weighting);
      if (!w) weights.set(m.weighting, (w = selectionWeights(bake.size, m.weighting, bake)));
      const { indices, values } = topK(cube, m.terms, w);
      const t2 = performance.now();
      const colours = sparseProduct(bake, indices, values);
      const t3 = performance.now();
      self.postMessage({ type: "frame", id: m.id, colours, ms: t3 - t0, resampleMs: t1 - t0, selectMs: t2 - t1, productMs: t3 - t2 }, { transfer: [colours.buffer] });
    }
  } catch (err) {
    self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
};
