// The view-independent half of the glossy wavelet relight off the page's thread (docs/viewer.md, "Glossy
// wavelet bakes"): when the light turns (or K, the map or the weighting change), the wavelet kind's chain
// (wavelet_fast.js: resample the rotated map on the cube, Haar, top K, the sparse product, WebAssembly when
// it can) on the bake's V R rows, giving the row radiances y_r = T_r . L; y goes back (transferred, not
// copied) and the page turns it toward the eye per camera move (wavelet_glossy.js glossyShader).
import { waveletRelighter } from "../wavelet/wavelet_fast.js";
import { rowsAsBake } from "./wavelet_glossy.js";

/** @type {ReturnType<typeof waveletRelighter> | null} */
let relighter = null;

self.onmessage = (/** @type {MessageEvent} */ e) => {
  const m = e.data;
  try {
    if (m.type === "bake") {
      relighter = waveletRelighter(rowsAsBake(m.bake));
    } else if (m.type === "env") {
      if (!relighter) throw new Error("environment before the bake");
      relighter.setEnvironment(m.rgba, m.w, m.h);
    } else if (m.type === "frame") {
      if (!relighter) throw new Error("frame before the bake and the environment");
      const f = relighter.frame(m.R, m.terms, m.weighting);
      const rows = f.colours;
      self.postMessage({
        type: "frame", id: m.id, rows, ms: f.ms, resampleMs: f.resampleMs, selectMs: f.haarMs + f.topMs,
        productMs: f.productMs, wasm: relighter.wasm,
      }, { transfer: [rows.buffer] });
    }
  } catch (err) {
    self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
};
