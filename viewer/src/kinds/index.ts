// THE one place that decides which kind a loaded file is and which page shows it (viewer/src/README.md).
// The kinds are asked in one order, the order of the Python registry (src/prtkit/kinds/registry.py,
// KINDS): texture, wavelet, ldprt, dynamic, probes, sh (the registry's wavelet_glossy and fields, a glossy wavelet
// .npz and a shadow-field cache, are not viewed).  The first whose sniffer claims the bytes reads them;
// SH is last and takes what is left, its reader saying what is wrong with a file that is no bake.
// Each kind's sniffer and reader sit in its folder (DOM-free, so node tests import them) and are
// called from here only; nothing else in the viewer tests what kind a file or a read object is.
//
// A new kind: add viewer/src/kinds/<name>/ (reader with its sniffer, page, worker) and one entry in
// KINDS below.
import type { PageContext } from "../core/view_common";
import { isDynamicGlb, readDynamicGlb } from "./dynamic/dynamic.js";
import { startDynamicViewer } from "./dynamic/dynamic_view";
import { isLdprtGlb, readLdprtGlb } from "./ldprt/ldprt.js";
import { startLdprtViewer } from "./ldprt/ldprt_view";
import { isProbesGlb, readProbesGlb } from "./probes/probes.js";
import { startProbesViewer } from "./probes/probes_view";
import { readBake } from "./sh/bake_glb.js";
import { startShViewer, VERTEX_DRAWING } from "./sh/sh_view";
import { isTextureBake, readTextureBake } from "./texture/texture_bake.js";
import { TEXTURE_DRAWING } from "./texture/texture_materials";
import { isWaveletGlb, readWaveletGlb } from "./wavelet/wavelet.js";
import { startWaveletViewer } from "./wavelet/wavelet_view";

/** The kinds' names, as prtkit.kinds.registry names them. */
export type KindName = "texture" | "wavelet" | "ldprt" | "dynamic" | "probes" | "sh";

/** A kind as the viewer knows it: whether a file's bytes are of it, how they are read, the page that shows the result. */
interface Kind<F> {
  name: KindName;
  /** Whether the file's bytes are of this kind (a look at the .glb's JSON chunk, no full read). */
  sniff(buf: ArrayBuffer): boolean;
  /** The file read and checked (ViewerError, or Error, saying what is wrong). */
  read(buf: ArrayBuffer, name: string): F | Promise<F>;
  /** The page: builds the scene, the panel and window.prtkit, and starts drawing. */
  show(page: PageContext, file: F): Promise<void>;
}

/** A file read by its kind, ready for its page. */
export interface OpenedFile {
  kind: KindName;
  show(page: PageContext): Promise<void>;
}

interface Entry {
  name: KindName;
  sniff(buf: ArrayBuffer): boolean;
  open(buf: ArrayBuffer, name: string): Promise<OpenedFile>;
}

/** A registry entry: the kind's reader and page typed together, its file type hidden behind `open`. */
function entry<F>(k: Kind<F>): Entry {
  return {
    name: k.name,
    sniff: k.sniff,
    async open(buf, name) {
      const file = await k.read(buf, name);
      return { kind: k.name, show: (page) => k.show(page, file) };
    },
  };
}

/** Every kind, in the order their sniffers are asked (prtkit.kinds.registry.KINDS; SH last: it takes what is left). */
const KINDS: readonly Entry[] = [
  // per texel, drawn by the SH page with the texture material (docs/texture-space.md)
  entry({ name: "texture", sniff: isTextureBake, read: readTextureBake, show: (page, bake) => startShViewer(page, bake, TEXTURE_DRAWING) }),
  entry({ name: "wavelet", sniff: isWaveletGlb, read: readWaveletGlb, show: startWaveletViewer }),
  entry({ name: "ldprt", sniff: isLdprtGlb, read: readLdprtGlb, show: startLdprtViewer }),
  entry({ name: "dynamic", sniff: isDynamicGlb, read: readDynamicGlb, show: startDynamicViewer }),
  entry({ name: "probes", sniff: isProbesGlb, read: readProbesGlb, show: startProbesViewer }),
  entry({ name: "sh", sniff: () => true, read: readBake, show: (page, bake) => startShViewer(page, bake, VERTEX_DRAWING) }),
];

/** The file `name` (its bytes `buf`) read by the first kind that claims it. */
export function openFile(buf: ArrayBuffer, name: string): Promise<OpenedFile> {
  const kind = KINDS.find((k) => k.sniff(buf)) ?? KINDS[KINDS.length - 1];
  return kind.open(buf, name);
}
