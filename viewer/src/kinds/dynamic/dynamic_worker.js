// The per-frame shading of a dynamic scene off the page's thread (docs/viewer.md, "Dynamic scenes"):
// the objects once, then per frame the node poses, the world light and the world matrices of the scene's
// point / spot light nodes (info.lights order); the radiance and the world positions of every vertex go back
// (transferred, not copied).  With shadow fields, their coefficients come with the scene and their tables in
// per-direction frames are made here once (dynamic_fields.js); so are the lamps' source radiance fields'
// (dynamic_sources.js), whose light is added to every frame's.
import { placeLights, shadeScene } from "./dynamic.js";
import { prepareField } from "./dynamic_fields.js";
import { addSources, prepareSources } from "./dynamic_sources.js";

/** @type {{ objects: import("./dynamic.js").ShadeObject[], info: import("./dynamic.js").DynamicInfo, vertices: number,
 *   fields: (import("./dynamic_fields.js").Field | null)[] | null, sources: (import("./dynamic_sources.js").Source | null)[] | null } | null} */
let scene = null;

self.onmessage = (/** @type {MessageEvent} */ e) => {
  const m = e.data;
  try {
    if (m.type === "scene") {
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
      const ms = performance.now() - t0;
      self.postMessage({ type: "frame", id: m.id, ms, ...out }, { transfer: [out.radiance.buffer, out.positions.buffer] });
    }
  } catch (err) {
    self.postMessage({ type: "error", message: err instanceof Error ? err.message : String(err) });
  }
};
