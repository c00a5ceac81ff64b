// THE one place that decides which page shows a loaded file (viewer/src/README.md).  Which kind the bytes
// are is decided by kinds/sniff.ts (kindOf, DOM-free: the three.js library asks it too), in the order of
// the Python registry (src/prtkit/kinds/registry.py, KINDS); here each kind's reader and page are bound
// to its name.  Each kind's sniffer and reader sit in its folder (DOM-free, so node tests import them);
// nothing else in the viewer tests what kind a file or a read object is.
//
// A new kind: add viewer/src/kinds/<name>/ (reader with its sniffer, page, worker), its sniffer in
// sniff.ts, and one entry in PAGES below.
import type { PageContext } from "../core/view_common";
import { readDynamicGlb } from "./dynamic/dynamic.js";
import { startDynamicViewer } from "./dynamic/dynamic_view";
import { readLdprtGlb } from "./ldprt/ldprt.js";
import { startLdprtViewer } from "./ldprt/ldprt_view";
import { readProbesGlb } from "./probes/probes.js";
import { startProbesViewer } from "./probes/probes_view";
import { readBake } from "./sh/bake_glb.js";
import { startShViewer, VERTEX_DRAWING } from "./sh/sh_view";
import { kindOf, type KindName } from "./sniff";
import { readTextureBake } from "./texture/texture_bake.js";
import { TEXTURE_DRAWING } from "./texture/texture_materials";
import { readWaveletGlb } from "./wavelet/wavelet.js";
import { startWaveletViewer } from "./wavelet/wavelet_view";
import { readWaveletGlossyGlb } from "./wavelet_glossy/wavelet_glossy.js";
import { startWaveletGlossyViewer } from "./wavelet_glossy/wavelet_glossy_view";

export type { KindName } from "./sniff";

/** A kind as the viewer shows it: how its files are read, the page that shows the result. */
interface Kind<F> {
  name: KindName;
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

type Entry = (buf: ArrayBuffer, name: string) => Promise<OpenedFile>;

/** A registry entry: the kind's reader and page typed together, its file type hidden behind the call. */
function entry<F>(k: Kind<F>): Entry {
  return async (buf, name) => {
    const file = await k.read(buf, name);
    return { kind: k.name, show: (page) => k.show(page, file) };
  };
}

/** Every kind's reader and page, by name. */
const PAGES: Readonly<Record<KindName, Entry>> = {
  // per texel, drawn by the SH page with the texture material (docs/texture-space.md)
  texture: entry({ name: "texture", read: readTextureBake, show: (page, bake) => startShViewer(page, bake, TEXTURE_DRAWING) }),
  wavelet: entry({ name: "wavelet", read: readWaveletGlb, show: startWaveletViewer }),
  ldprt: entry({ name: "ldprt", read: readLdprtGlb, show: startLdprtViewer }),
  dynamic: entry({ name: "dynamic", read: readDynamicGlb, show: startDynamicViewer }),
  probes: entry({ name: "probes", read: readProbesGlb, show: startProbesViewer }),
  // the wavelet chain on K + 1 rows a vertex, turned toward the eye per camera move (docs/viewer.md)
  wavelet_glossy: entry({ name: "wavelet_glossy", read: readWaveletGlossyGlb, show: startWaveletGlossyViewer }),
  sh: entry({ name: "sh", read: readBake, show: (page, bake) => startShViewer(page, bake, VERTEX_DRAWING) }),
};

/** The file `name` (its bytes `buf`) read by the kind that claims it (kindOf). */
export function openFile(buf: ArrayBuffer, name: string): Promise<OpenedFile> {
  return PAGES[kindOf(buf)](buf, name);
}
