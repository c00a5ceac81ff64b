// The wavelet shadow fields' part of the dynamic page (dynamic_view.ts; docs/viewer.md, "Dynamic scenes"): the
// file's wavelet block read and inverse-transformed once (dynamic_wavelet.js), the GPU passes built
// (dynamic_wavelet_gpu.ts), the light a map (its pixels sent to the worker, which makes each frame's world cube,
// receivers' lights and plans), and per frame the worker's plans (the blockers' and the lamps') shaded on the GPU,
// times each vertex's albedo, plus the lamps' glow.
import type * as THREE from "three";
import { ViewerError } from "../../core/errors.js";
import { loadMapPixels, type LightData } from "../../core/loaders";
import { cubeGrid, waveletData } from "./dynamic_wavelet.js";
import { waveletGpu } from "./dynamic_wavelet_gpu";

/** The worker's answer for a wavelet frame (dynamic_worker.js). */
export interface WaveletFrame { plan: Float32Array; srcPlan: Float32Array; light: Float32Array; positions: Float32Array; cubeMs: number; planMs: number }

/** An object: its vertices, normals, albedo (or null) and a lamp's glow and own light (`_selfLight`, or null). */
interface Receiver { positions: Float32Array; normals: Float32Array; albedo: Float32Array | null; selfLight?: Float32Array | null }

/**
 * Build the wavelet path of a dynamic scene of method wavelet_fields; `objects` in info.objects order.  The
 * worker gets the scene here; `loadLight(value)` loads a map ("env:" / "drop:"; an SH light JSON is refused).
 */
// eslint-disable-next-line @typescript-eslint/no-explicit-any
export function waveletPage(renderer: THREE.WebGLRenderer, worker: Worker, buf: ArrayBuffer, info: any, objects: Receiver[], name: string) {
  const w = info.wavelet;
  let data;
  try {
    data = waveletData(buf, info);
  } catch (e) {
    throw new ViewerError("Unusable prtkit metadata", `${name}: ${e instanceof Error ? e.message : String(e)}`);
  }
  const grid = cubeGrid(w.size, w.sub);
  const plain = (f: { grid: number[]; radii: number[]; logRadii: number[]; center: number[]; bound: number; lastZero: boolean }) =>
    ({ grid: f.grid, radii: f.radii, logRadii: f.logRadii, center: f.center, bound: f.bound, lastZero: f.lastZero });
  const fieldOf: number[] = info.objects.map((o: { mesh: number }) => info.meshes[o.mesh].field ?? -1);
  const sourceOf: number[] = info.objects.map((o: { mesh: number }) => info.meshes[o.mesh].lamp ?? -1);
  const casters = fieldOf.map((f, i) => (f >= 0 ? i : -1)).filter((i) => i >= 0);
  const blockers = Math.max(1, casters.length);
  // Per lamp slot (the emitting objects in order, as framePlan's), the blocker slot of the lamp itself.
  const lampSkip = sourceOf.map((s, i) => (s >= 0 ? casters.indexOf(i) : -2)).filter((k) => k > -2);
  let gpu;
  try {
    gpu = waveletGpu(renderer, {
      n: w.size, sub: w.sub, transfers: data.transfers, blockers, lampSkip,
      fieldPixels: [...data.fields.map((f) => f.pix), ...data.sources.flatMap((s: { channels: { pix: Float32Array }[] }) => s.channels.map((c) => c.pix))],
      objects: info.objects.map((o: { mesh: number }, i: number) => ({ mesh: o.mesh, normals: objects[i].normals, vertices: objects[i].positions.length / 3 })),
      dirs: grid.dirs, weights: grid.weights, centres: grid.centres,
    });
  } catch (e) {
    if (e instanceof RangeError) throw new ViewerError("The scene is too large for this GPU", `${name}: ${e.message}; bake fewer or smaller fields (--cube-size, --field-terms) or fewer receivers`);
    throw new ViewerError("The wavelet shadow fields need WebGL2 float render targets", e instanceof Error ? e.message : String(e));
  }
  worker.postMessage({
    type: "scene",
    wavelet: {
      n: w.size, sub: w.sub, terms: w.terms,
      fields: data.fields.map(plain),
      sources: data.sources.map(plain),
      objects: objects.map((o, i) => ({ positions: o.positions, normals: o.normals, field: fieldOf[i], lamp: sourceOf[i] })),
    },
  });
  const cache = new Map<string, LightData>();
  const lamps = lampSkip.length;
  return {
    label: `${data.fields.length} wavelet shadow field${data.fields.length === 1 ? "" : "s"}${lamps ? ` · ${lamps} lamp${lamps === 1 ? "" : "s"}` : ""} (N ${w.size}, K ${w.terms}, GPU)`,
    blocks: gpu.blocks,
    /** The map `value` as the page's light; its pixels go to the worker (each time it is chosen). */
    async loadLight(value: string): Promise<LightData> {
      if (value.startsWith("light:")) {
        throw new ViewerError("A wavelet-fields scene needs an environment map", "An SH light JSON cannot light wavelet shadow fields: give prtkit view --light MAP (or ?env=NAME).");
      }
      let light = cache.get(value);
      if (!light) {
        const tex = await loadMapPixels(value);
        light = { label: value.slice(value.indexOf(":") + 1), coeffs: new Float64Array(3), order: 1, envTexture: tex, note: "" };
        cache.set(value, light);
      }
      const img = light.envTexture!.image as { data: Float32Array; width: number; height: number };
      worker.postMessage({ type: "env", rgba: img.data, w: img.width, h: img.height });
      return light;
    },
    /**
     * Radiance (Vtot x 3) of the worker's frame: the GPU's sums times each vertex's albedo, plus a lamp's glow
     * and own light (prtkit.kinds.dynamic.self_light, which prtkit animate adds to every frame); the GPU's ms.
     */
    shade(m: WaveletFrame): { radiance: Float32Array; gpuMs: number } {
      const r = gpu.shade(m.plan, m.light, m.srcPlan);
      let base = 0;
      for (const o of objects) {
        const V = o.positions.length / 3;
        if (o.albedo) for (let k = 0; k < 3 * V; k++) r.radiance[3 * base + k] *= o.albedo[k];
        if (o.selfLight) for (let k = 0; k < 3 * V; k++) r.radiance[3 * base + k] += o.selfLight[k];
        base += V;
      }
      return r;
    },
  };
}
