// The worker loop of the wavelet pages (wavelet_worker.js, kinds/wavelet_glossy/wavelet_glossy_worker.js): the
// bake once ("bake"), the map on change ("env"), a frame per request ("frame": R, terms, weighting) through
// wavelet_fast.js's relighter; each answer carries the frame's id and the stages' ms, its per-vertex (or
// per-row) radiances transferred, not copied, and an error goes back as one message.
import { waveletRelighter } from "./wavelet_fast.js";

/**
 * Serve the page's messages on this worker's `self`.
 * @param {(bake: any) => any} asBake what the relighter takes from the posted bake (the identity for a wavelet bake)
 * @param {(f: any, relighter: ReturnType<typeof waveletRelighter>) => object} fields the frame's radiances
 *   (f.colours, transferred) under the name the page reads, and any more fields of the answer
 */
export function serveRelighter(asBake, fields) {
  /** @type {ReturnType<typeof waveletRelighter> | null} */
  let relighter = null;
  self.onmessage = (/** @type {MessageEvent} */ e) => {
    const m = e.data;
    try {
      if (m.type === "bake") {
        relighter = waveletRelighter(asBake(m.bake));
      } else if (m.type === "env") {
        if (!relighter) throw new Error("environment before the bake");
        relighter.setEnvironment(m.rgba, m.w, m.h);
      } else if (m.type === "frame") {
        if (!relighter) throw new Error("frame before the bake and the environment");
        const f = relighter.frame(m.R, m.terms, m.weighting);
        self.postMessage({
          type: "frame", id: m.id, ...fields(f, relighter), ms: f.ms, resampleMs: f.resampleMs, selectMs: f.haarMs + f.topMs,
          productMs: f.productMs, wasm: relighter.wasm,
        }, { transfer: [f.colours.buffer] });
      }
    } catch (err) {
      self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
    }
  };
}
