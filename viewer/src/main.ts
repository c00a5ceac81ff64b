// prtkit web viewer: real-time PRT relighting of what prtkit writes: SH bakes (diffuse, glossy,
// CPCA-compressed), texture-space, wavelet and LDPRT bakes, and dynamic scenes (docs/viewer.md).
//
// What is computed where (docs/viewer.md):
// * prtkit (Python, `prtkit view`) serves the file, the light JSON or the SH projection of an
//   environment map (prtkit.lights.project_environment) and the map's decoded pixels (core/loaders.ts).
// * A bake dropped on the page or picked ("open bake…") replaces the one shown, in a fresh page
//   (core/bake_files.ts); `model=` (empty) starts with none.
// * kinds/index.ts decides which kind the file is and which page shows it; each kind's reader and
//   page sit in kinds/<kind>/ (viewer/src/README.md).  The pages rotate the light every frame
//   (math/sh_rotation.js, never re-projecting it) and draw with the GLSL of `prtkit render`
//   (src/prtkit/runtimes/glsl, core/shaders.ts).
//
// This file only starts the page: the test hooks, the error listeners, core/app.ts.
import { startViewer } from "./core/app";
import { initHooks } from "./core/hooks";
import { parseParams } from "./core/params";
import { reportError } from "./core/ui";
import "./core/style.css";

initHooks();
window.addEventListener("error", (e) => reportError(e.error ?? e.message, "Unexpected error"));
window.addEventListener("unhandledrejection", (e) => reportError(e.reason, "Unexpected error"));

async function main(): Promise<void> {
  await startViewer(parseParams(location.search));
}

main().catch((e) => reportError(e, "The viewer could not start"));
