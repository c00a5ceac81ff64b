// THE one place that decides which kind a file's bytes are (viewer/src/README.md), DOM-free so the three.js
// library (viewer/lib) asks it too.  The kinds are asked in one order, the order of the Python registry
// (src/prtkit/kinds/registry.py, KINDS): texture, wavelet, ldprt, dynamic, probes, wavelet_glossy, sh.  The
// first whose sniffer claims the bytes owns them; SH is last and takes what is left, its reader saying what is
// wrong with a file that is no bake.  (The registry's fields, a shadow-field cache, is not viewed.)  Each
// sniffer sits in its kind's folder and is called from here only.
import { isDynamicGlb } from "./dynamic/dynamic.js";
import { isLdprtGlb } from "./ldprt/ldprt.js";
import { isProbesGlb } from "./probes/probes.js";
import { isTextureBake } from "./texture/texture_bake.js";
import { isWaveletGlb } from "./wavelet/wavelet_glb.js";
import { isWaveletGlossyGlb } from "./wavelet_glossy/wavelet_glossy.js";

/** The kinds' names, as prtkit.kinds.registry names them. */
export type KindName = "texture" | "wavelet" | "ldprt" | "dynamic" | "probes" | "wavelet_glossy" | "sh";

/** Every kind but SH with its sniffer (a look at the .glb's JSON chunk, no full read), in the registry's order. */
const SNIFFERS: readonly (readonly [KindName, (buf: ArrayBuffer) => boolean])[] = [
  ["texture", isTextureBake],
  ["wavelet", isWaveletGlb],
  ["ldprt", isLdprtGlb],
  ["dynamic", isDynamicGlb],
  ["probes", isProbesGlb],
  ["wavelet_glossy", isWaveletGlossyGlb],
];

/** The kind of a file's bytes: the first kind whose sniffer claims them, else "sh" (its reader checks the rest). */
export function kindOf(buf: ArrayBuffer): KindName {
  return SNIFFERS.find(([, claims]) => claims(buf))?.[0] ?? "sh";
}
