// prtkit web viewer: real-time PRT relighting of a `prtkit bake` .glb, diffuse
// (transfer vectors), glossy (transfer matrices, docs/glossy.md) or
// CPCA-compressed (docs/compression.md).
//
// What is computed where (docs/viewer.md):
// * prtkit (Python, `prtkit view`) serves the bake, the light JSON or the SH
//   projection of an environment map (prtkit.lights.project_environment) and
//   the map's decoded pixels (loaders.ts).
// * This page reads the bake (bake_glb.js) and rotates the SH light every
//   frame with the Ivanic-Ruedenberg band rotation (sh_rotation.js), never
//   re-projecting it.
// * The GPU evaluates B = T . L per vertex (prt_diffuse.vert) or, for a
//   glossy bake, B = D sum (A_l/pi) (M L)_k y_k(n) + S sum a_l (M L)_k y_k(R)
//   per vertex toward the camera's eye (prt_glossy.vert), and draws the
//   environment behind the mesh, with the same GLSL files as `prtkit render`
//   (src/prtkit/runtimes/glsl), fed the way prtkit/render/gl.py and
//   prtkit/render/glossy.py feed them (materials.ts).
// * A CPCA-compressed diffuse bake is drawn from its compressed form: per
//   vertex a cluster and M weights on the GPU, per frame the K * (M + 1)
//   per-cluster light products computed here (cpca.js) and uploaded;
//   prt_cpca.vert does M multiply-adds per colour, as prtkit/render/cpca_gl.py.
//
// The modules: params (URL parameters), loaders (fetching), bake_glb (the
// .glb reader), textures and materials (GPU data and shaders), camera and
// light_drag (the two drags), renderer (context, frame scheduling), ui (the
// panel and error box), hooks (test API), app (wiring them into the page).
import { startViewer } from "./app";
import { initHooks } from "./hooks";
import { parseParams } from "./params";
import { reportError } from "./ui";
import "./style.css";

initHooks();
window.addEventListener("error", (e) => reportError(e.error ?? e.message, "Unexpected error"));
window.addEventListener("unhandledrejection", (e) => reportError(e.reason, "Unexpected error"));

async function main(): Promise<void> {
  await startViewer(parseParams(location.search));
}

main().catch((e) => reportError(e, "The viewer could not start"));
