// The page for a glossy wavelet bake (docs/viewer.md, "Glossy wavelet bakes"; Liu et al. 2004): the relight
// in its two halves, as prtkit render does it (runtimes/gl/wavelet_glossy_gl.py):
// * when the light turns (or K, the map, the weighting): the worker (wavelet_glossy_worker.js) runs the
//   wavelet kind's chain on the V R rows: the row radiances y_r = T_r . L;
// * when the camera moves, or new rows come: this thread turns y toward the eye, per vertex
//   B = D y_0 + S sum_k g_k(wo) y_k (wavelet_glossy.js glossyShader: the frames built once at load, a
//   bilinear g_k lookup per vertex), a few multiply-adds per vertex and term;
// the vertex colours drawn by vertex_color.vert + prt.frag as prtkit render's ColorMesh draws them, the map
// behind the mesh, a K control and the ms/frame of each stage.
import * as THREE from "three";
import { orbitCamera } from "../../core/camera";
import type { ViewerApi } from "../../core/hooks";
import { frameScheduler } from "../../core/renderer";
import { fpsMeter } from "../../core/ui";
import { boundingSphere, type PageContext, wireInput } from "../../core/view_common";
import { eulerYXZ } from "../../math/sh_rotation.js";
import { colourScene, drawFrame, mapPage, relightLoop, type StageTimes, termsControl, termsKeys, waveletApi } from "../wavelet/wavelet_view";
import { glossyShader, type WaveletGlossyBake } from "./wavelet_glossy.js";

interface RowsResult extends StageTimes {
  rows: Float32Array;
}

export async function startWaveletGlossyViewer(ctx: PageContext, bake: WaveletGlossyBake): Promise<void> {
  const { params, panel, canvas, renderer } = ctx;
  const page = mapPage(ctx, bake, "glossy wavelet");
  const { M, weighting } = page;
  let terms = page.terms;

  const P = bake.positions;
  const sphere = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const { colours, colourAttr, common, bg, scene } = colourScene(bake);
  const shader = glossyShader(bake); // the local frames, once

  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, showBackground: true };
  const info = () => panel.info(`${bake.name} · ${bake.nVertices} vertices · glossy wavelet N ${bake.size}, ${bake.bits}-bit, ` +
    `${bake.brdfTerms} BRDF terms${bake.diffuseRow ? " + diffuse" : ""} · K ${terms} (${weighting})`);

  const worker = new Worker(new URL("./wavelet_glossy_worker.js", import.meta.url), { type: "module" });
  let rows: Float32Array | null = null, rowsNew = false, shadeMs = 0;
  const shadedEye = new THREE.Vector3(NaN, NaN, NaN);
  const frames = frameScheduler(renderer, params.loop, render);
  const loop = relightLoop<RowsResult>(
    worker, bake, panel, frames, "Glossy wavelet", page.source,
    () => ({ R: eulerYXZ(state.rot[0], state.rot[1], state.rot[2]), terms, weighting }),
    (m) => { rows = m.rows; rowsNew = true; },
  );
  const { relight } = loop;

  const fps = fpsMeter(panel, params.loop);
  function render(): void {
    if (loop.applied < 0 || !rows) return;
    const lastMs = loop.last;
    const t0 = performance.now();
    const vp = view.update();
    if (rowsNew || !shadedEye.equals(camera.position)) { // the view half: only when the rows or the eye moved
      const t1 = performance.now();
      shader.shade(rows, camera.position.toArray(), colours);
      shadeMs = performance.now() - t1;
      colourAttr.needsUpdate = true;
      shadedEye.copy(camera.position);
      rowsNew = false;
    }
    drawFrame(ctx, { common, bg, scene }, state, camera, vp, frames, loop);
    fps(performance.now() - t0);
    if (lastMs) {
      panel.relight(`light ${lastMs.ms.toFixed(1)} ms/frame (cube ${lastMs.resampleMs.toFixed(1)}, Haar + top K ${lastMs.selectMs.toFixed(1)}, ` +
        `product ${lastMs.productMs.toFixed(1)}${lastMs.wasm ? " wasm" : ""} on ${bake.rowsPerVertex} rows a vertex) · view ${shadeMs.toFixed(1)} ms/frame (g_k, sum)`);
    }
  }

  const syncUi = () => panel.sync(state.exposure, state.rot);
  const showTerms = termsControl(M, terms, (k) => { terms = k; info(); relight(); });
  const setK = (k: number) => { terms = Math.max(1, Math.min(M, Math.round(k))); showTerms(terms); info(); relight(); };
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: relight, setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `All-frequency glossy PRT (a ${bake.brdfTerms}-term separable BRDF × Haar wavelets on a ${bake.size}×${bake.size} cube): when the light turns, ` +
      `the worker multiplies the K largest wavelet terms of the rotated map with each vertex's ${bake.rowsPerVertex} sparse rows; ` +
      "when the camera moves, each vertex's rows are weighted by the BRDF's view factors g_k toward the eye (no new product).",
      `K (wavelet terms, 1…${M}): more terms keep sharper shadows and highlights of small bright lights and cost more per light turn. ` +
      "The slider is logarithmic; type an exact K in the box.",
      "Drag: orbit (the highlight follows the eye) · wheel: zoom · shift+drag or right-drag: turn the light and the map · double-click: reset the view.",
      "Environment: the bundled maps, or drop an .hdr / .exr map on the page (or open map…).",
    ],
    keys: termsKeys(() => terms, setK),
  });

  const api: ViewerApi & { setTerms(k: number): Promise<number>; radiance(): number[] } = {
    ...waveletApi(state, syncUi, frames, loop, bake, panel, view, M, (k) => { terms = k; showTerms(k); info(); }),
    /** The exit radiance drawn (V*3, linear, before exposure), shaded toward the eye of the last frame. */
    radiance: () => Array.from(colours),
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: bake.mode, sets: [bake.mode], source: loop.source, basis: "wavelet_glossy", cubeSize: bake.size, bits: bake.bits,
      brdfTerms: bake.brdfTerms, rowsPerVertex: bake.rowsPerVertex, terms, weighting, relightMs: loop.last?.ms ?? null,
      shadeMs, vertices: bake.nVertices, camera: camera.position.toArray(), eye: shadedEye.toArray(),
      target: sphere.centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  await loop.loadEnv(page.source);
  controls.update();
  info();
  syncUi();
  resize();
  relight();
  frames.start();
}
