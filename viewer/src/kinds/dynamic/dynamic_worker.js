// The per-frame shading of a dynamic scene off the page's thread (docs/viewer.md, "Dynamic scenes"):
// the objects once, then per frame the node poses, the world light and the world matrices of the scene's
// point / spot light nodes (info.lights order); the radiance and the world positions of every vertex go back
// (transferred, not copied).  With shadow fields, their coefficients come with the scene and their tables in
// per-direction frames are made here once (dynamic_fields.js); so are the lamps' source radiance fields'
// (dynamic_sources.js), whose light is added to every frame's.  With wavelet shadow fields (method
// wavelet_fields) the worker makes each frame's plans (blockers and lamps) and lights (dynamic_wavelet.js) from the node poses, the map
// (an "env" message) and its rotation, and the page runs the texel loop on the GPU (dynamic_wavelet_gpu.ts).
import { placeLights, shadeScene } from "./dynamic.js";
import { areaWeights, cubeGrid, framePlan } from "./dynamic_wavelet.js";
import { cubeSampler, defaultSupersample, environmentCube } from "../wavelet/wavelet.js";
import { prepareField } from "./dynamic_fields.js";
import { addSelfLight, addSources, prepareSources } from "./dynamic_sources.js";

/** @type {{ objects: import("./dynamic.js").ShadeObject[], info: import("./dynamic.js").DynamicInfo, vertices: number,
 *   fields: (import("./dynamic_fields.js").Field | null)[] | null, sources: (import("./dynamic_sources.js").Source | null)[] | null } | null} */
let scene = null;
/** @type {any} the wavelet fields' scene: objects, fields, grid, weights, terms; the map and its last cube */
let wave = null;

self.onmessage = (/** @type {MessageEvent} */ e) => {
  const m = e.data;
  try {
    if (m.type === "scene" && m.wavelet) {
      const w = m.wavelet;
      wave = { ...w, grid: cubeGrid(w.n, w.sub), weights: areaWeights(w.n), env: null, cube: null, cubeKey: "" };
    } else if (m.type === "env") {
      if (!wave) throw new Error("a map before the scene");
      wave.env = { rgba: m.rgba, w: m.w, h: m.h };
      wave.cubeKey = "";
    } else if (m.type === "frame" && wave) {
      if (!wave.env) throw new Error("a frame before the map");
      const t0 = performance.now();
      const key = m.lightR.join(",");
      if (key !== wave.cubeKey) { // the world light on the cube, L'(w) = L(R^T w), once per map and rotation
        const e = wave.env;
        wave.cube = environmentCube(e.rgba, e.w, e.h, m.lightR, cubeSampler(wave.n, defaultSupersample(e.h, wave.n)));
        wave.cubeKey = key;
      }
      const t1 = performance.now();
      const out = framePlan(wave.objects, m.poses, wave.fields, wave.cube, wave.terms, wave.grid, wave.weights, wave.sources ?? []);
      const t2 = performance.now();
      self.postMessage({ type: "frame", id: m.id, ms: t2 - t0, cubeMs: t1 - t0, planMs: t2 - t1, ...out },
        { transfer: [out.plan.buffer, out.srcPlan.buffer, out.light.buffer, out.positions.buffer] });
    } else if (m.type === "scene") {
      const info = /** @type {import("./dynamic.js").DynamicInfo} */ (m.info);
      // Where each object's local lights are expanded: its mesh's centre, as prtkit wrote it.
      m.objects.forEach((/** @type {import("./dynamic.js").ShadeObject} */ o, /** @type {number} */ i) => { o.center = info.meshes[info.objects[i].mesh].center; });
      let fields = null;
      if (info.method === "fields") {
        const defs = info.fields ?? [];
        const prepared = defs.map((d, j) => prepareField(m.fieldCoeffs[j], d));
        fields = info.objects.map((o) => { const j = info.meshes[o.mesh].field ?? -1; return j >= 0 ? prepared[j] : null; });
      }
      let sources = null;
      if (info.sources?.length) {
        const prepared = prepareSources(m.sourceCoeffs, info.sources);
        sources = info.objects.map((o) => { const j = info.meshes[o.mesh].source ?? -1; return j >= 0 ? prepared[j] : null; });
      }
      scene = { objects: m.objects, info, vertices: m.vertices, fields, sources };
    } else if (m.type === "frame") {
      if (!scene) throw new Error("frame before the scene");
      const t0 = performance.now();
      const out = { radiance: new Float32Array(3 * scene.vertices), positions: new Float32Array(3 * scene.vertices) };
      const lights = placeLights(scene.info.lights ?? [], m.lightMatrices ?? []);
      shadeScene(scene.objects, m.poses, m.light, scene.info, out, lights, scene.fields);
      if (scene.sources && scene.fields) addSources(scene.objects, m.poses, scene.info, out, scene.fields, scene.sources);
      addSelfLight(scene.objects, out); // the lamps' glow (prtkit animate adds it to every frame too)
      const ms = performance.now() - t0;
      self.postMessage({ type: "frame", id: m.id, ms, ...out }, { transfer: [out.radiance.buffer, out.positions.buffer] });
    }
  } catch (err) {
    self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
};
