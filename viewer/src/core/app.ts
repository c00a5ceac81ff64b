// The page's wiring: the panel, the canvas and the WebGL2 renderer, the file and the environment
// index fetched side by side, then the page of the file's kind.  Which kind a file is and which page
// shows it is decided in kinds/index.ts, nowhere else.  The file is model=URL (fetched), drop=ID (a
// bake the user dropped or picked, core/bake_files.ts), or none (`model=`: a page that waits for one).
import type * as THREE from "three";
import { openFile } from "../kinds/index";
import { bakeRow, loadStashedBake, openBakeFile } from "./bake_files";
import { loadEnvIndex, loadModel } from "./loaders";
import { acceptDrops } from "./page_tools";
import type { Params } from "./params";
import { createRenderer } from "./renderer";
import { clearToBackground } from "./view_common";
import { $, Panel, reportError } from "./ui";

/** The help of the page with no bake. */
const NO_BAKE_HELP = [
  "No bake is open. Drop any .glb prtkit writes on the page (SH diffuse, glossy or CPCA, texture-space, wavelet, LDPRT, a dynamic scene) or pick one with open bake….",
];

export async function startViewer(params: Params): Promise<void> {
  const panel = new Panel(!params.ui, params.panel);
  const canvas = document.createElement("canvas");
  $("stage").append(canvas);
  const { renderer } = createRenderer(canvas);
  // Drops and both file inputs answer from the start, also while the bake loads and after it failed.
  const bakeInput = bakeRow(params.drop || params.model ? "loading…" : "no bake open");
  acceptDrops(bakeInput, (file) => openBakeFile(file, openFile));

  const bytes = params.drop ? loadStashedBake(params.drop) : params.model ? loadModel(params.model) : null;
  if (!bytes) return showNoBake(params, panel, renderer);
  let gone: unknown = null;
  const [indexDoc, file] = await Promise.all([
    loadEnvIndex(),
    bytes.catch((e) => {
      if (!params.drop) throw e;
      gone = e; // a dropped bake no longer stored: the page that waits for one, and why
      return null;
    }).then(async (b) => (b ? { name: b.name, opened: await openFile(b.buf, b.name) } : null)),
  ]);
  if (!file) {
    showNoBake(params, panel, renderer);
    reportError(gone);
    return;
  }
  window.prtkitKind = file.opened.kind;
  window.prtkitFile = file.name;
  bakeRow(`${file.name} · ${file.opened.kind}`);
  document.title = `${file.name} · prtkit viewer`;
  await file.opened.show({ params, panel, canvas, renderer, environments: indexDoc.environments });
}

/** The page with no bake: the panel with "open bake…" and its help, the canvas cleared, ready for a drop. */
function showNoBake(params: Params, panel: Panel, renderer: THREE.WebGLRenderer): void {
  panel.help(NO_BAKE_HELP, []);
  panel.info("");
  const draw = () => {
    renderer.setPixelRatio(params.size ? 1 : window.devicePixelRatio);
    renderer.setSize(params.size?.[0] ?? window.innerWidth, params.size?.[1] ?? window.innerHeight, true);
    clearToBackground(renderer, params);
    renderer.clear();
  };
  window.addEventListener("resize", draw);
  draw();
  $("loading").hidden = true;
  window.prtkitReady = true;
}
