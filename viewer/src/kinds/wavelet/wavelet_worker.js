// The per-frame wavelet relighting off the page's thread (docs/viewer.md, "Wavelet bakes"):
// resample the rotated environment on the cube, Haar-transform it, keep the K best terms,
// sparse product with the bake's transfer (wavelet_fast.js: the light's coefficients are reused
// while the map and its rotation stay; the resampling and the product in WebAssembly SIMD where it
// runs); the vertex colours go back (transferred, not copied).
import { waveletRelighter } from "./wavelet_fast.js";

/** @type {ReturnType<typeof waveletRelighter> | null} */
let relighter = null;

self.onmessage = (/** @type {MessageEvent} */ e) => {
  const m = e.data;
  try {
    if (m.type === "bake") {
      relighter = waveletRelighter(m.bake);
    } else if (m.type === "env") {
      if (!relighter) throw new Error("environment before the bake");
      relighter.setEnvironment(m.rgba, m.w, m.h);
    } else if (m.type === "frame") {
      if (!relighter) throw new Error("frame before the bake and the environment");
      const f = relighter.frame(m.R, m.terms, m.weighting);
      const { colours } = f;
      self.postMessage({
        type: "frame", id: m.id, colours, ms: f.ms, resampleMs: f.resampleMs, selectMs: f.haarMs + f.topMs, productMs: f.productMs, wasm: relighter.wasm,
        wasmCube: relighter.wasmCube,
      }, { transfer: [colours.buffer] });
    }
  } catch (err) {
    self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
};
