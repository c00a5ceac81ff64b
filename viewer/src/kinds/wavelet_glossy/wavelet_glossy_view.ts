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
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { loadMapPixels } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { $, fpsMeter, reportError } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, switchEnvironment, updateBackdrop, vertexColorMaterial, wireInput,
} from "../../core/view_common";
import { eulerYXZ } from "../../math/sh_rotation.js";
import { DEFAULT_TERMS, SLIDER_STEPS, sliderOfTerms, termsOfSlider } from "../wavelet/wavelet_view";
import { glossyShader, type WaveletGlossyBake } from "./wavelet_glossy.js";

interface RowsResult {
  type: string;
  id: number;
  rows: Float32Array;
  ms: number;
  resampleMs: number;
  selectMs: number;
  productMs: number;
  wasm?: boolean;
  message?: string;
}

/** The K slider (logarithmic, wavelet_view.ts's scale) and its number box, added to the panel. */
function termsControl(max: number, value: number, on: (k: number) => void): (k: number) => void {
  const label = document.createElement("label");
  label.textContent = "Wavelet terms K (log scale) ";
  const row = document.createElement("span");
  row.className = "row";
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: "0", max: String(SLIDER_STEPS), step: "1", id: "terms", disabled: max <= 1 });
  const box = document.createElement("input");
  Object.assign(box, { type: "number", min: "1", max: String(max), step: "1", id: "terms-box", title: `K: 1..${max} (6 N²)` });
  box.setAttribute("aria-label", "wavelet terms K");
  row.append(input, box);
  label.append(row);
  $("info").before(label);
  const show = (k: number) => { input.value = String(sliderOfTerms(k, max)); box.value = String(k); };
  show(value);
  input.addEventListener("input", () => { const k = termsOfSlider(Number(input.value), max); box.value = String(k); on(k); });
  box.addEventListener("change", () => {
    const k = Math.max(1, Math.min(max, Math.round(Number(box.value))));
    if (!Number.isFinite(k)) return;
    show(k);
    on(k);
  });
  return show;
}

export async function startWaveletGlossyViewer({ params, panel, canvas, renderer, environments }: PageContext, bake: WaveletGlossyBake): Promise<void> {
  if (params.light) throw new ViewerError("A glossy wavelet bake needs an environment map", "An SH light JSON cannot light a wavelet bake: give prtkit view --light MAP (or ?env=NAME).");
  const q = new URLSearchParams(location.search);
  const M = 6 * bake.size * bake.size;
  let terms = Math.min(DEFAULT_TERMS, M);
  if (q.get("terms") !== null) {
    terms = Number(q.get("terms"));
    if (!Number.isInteger(terms) || terms < 1 || terms > M) throw new ViewerError("Bad URL parameter", `terms=${q.get("terms")}: expected an integer in 1..${M} (6 N^2 for N = ${bake.size})`);
  }
  const weighting = q.get("weighting") ?? "area";
  if (!["area", "none", "transport"].includes(weighting)) throw new ViewerError("Bad URL parameter", `weighting=${weighting}: expected area, none or transport`);

  const sources = environments.map((e) => ({ value: "env:" + e.name, label: e.label }));
  if (params.env && !sources.some((s) => s.value === "env:" + params.env)) sources.push({ value: "env:" + params.env, label: params.env });
  if (!sources.length) throw new ViewerError("No environment map", "A glossy wavelet bake is lit by a map: prtkit view BAKE --light MAP, or ?env=NAME.");
  let source = params.env ? "env:" + params.env : sources[0].value;
  panel.fill(panel.envSelect, sources, source);
  panel.fill(panel.setSelect, [{ value: bake.mode, label: `${bake.mode} · glossy wavelet` }], bake.mode);

  const P = bake.positions;
  const sphere = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const colours = new Float32Array(3 * bake.nVertices);
  const colourAttr = new THREE.BufferAttribute(colours, 3).setUsage(THREE.DynamicDrawUsage);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("aPosition", new THREE.BufferAttribute(bake.positions, 3));
  geometry.setAttribute("aColor", colourAttr);
  geometry.setIndex(new THREE.BufferAttribute(bake.index, 1));
  const { material, common } = vertexColorMaterial();
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false;
  const bg = backdrop();
  const scene = new THREE.Scene();
  scene.add(bg.mesh, mesh);
  const shader = glossyShader(bake); // the local frames, once

  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, showBackground: true };
  const info = () => panel.info(`${bake.name} · ${bake.nVertices} vertices · glossy wavelet N ${bake.size}, ${bake.bits}-bit, ` +
    `${bake.brdfTerms} BRDF terms${bake.diffuseRow ? " + diffuse" : ""} · K ${terms} (${weighting})`);

  const worker = new Worker(new URL("./wavelet_glossy_worker.js", import.meta.url), { type: "module" });
  let envTexture: THREE.DataTexture | null = null;
  let version = 0, applied = -1, inFlight = false, lastMs: RowsResult | null = null;
  let rows: Float32Array | null = null, rowsNew = false, shadeMs = 0;
  const shadedEye = new THREE.Vector3(NaN, NaN, NaN);
  const relightWaiters: { v: number; resolve: () => void }[] = [];
  const frames = frameScheduler(renderer, params.loop, render);
  const relight = () => {
    version++;
    if (inFlight || !envTexture) return;
    inFlight = true;
    worker.postMessage({ type: "frame", id: version, R: eulerYXZ(state.rot[0], state.rot[1], state.rot[2]), terms, weighting });
  };
  worker.onmessage = (e: MessageEvent<RowsResult>) => {
    const m = e.data;
    inFlight = false;
    if (m.type === "error") { reportError(new ViewerError("Glossy wavelet relighting failed", m.message ?? "")); return; }
    rows = m.rows;
    rowsNew = true;
    applied = m.id;
    lastMs = m;
    if (applied < version) {
      const v = version;
      version = v - 1;
      relight(); // the state moved on while these rows were computed
    }
    frames.request();
  };
  worker.onerror = (e) => reportError(new ViewerError("The glossy wavelet worker failed", e.message));
  worker.postMessage({ type: "bake", bake: { ...bake } });
  const untilRelit = () => new Promise<void>((resolve) => { relightWaiters.push({ v: version, resolve }); });

  async function loadEnv(value: string): Promise<void> {
    const tex = await loadMapPixels(value);
    const img = tex.image as { data: Float32Array; width: number; height: number };
    worker.postMessage({ type: "env", rgba: img.data, w: img.width, h: img.height });
    envTexture?.dispose();
    envTexture = tex;
    source = value;
    panel.envSelect.value = value;
    panel.envLoaded(tex, null);
  }

  const fps = fpsMeter(panel, params.loop);
  function render(): void {
    if (applied < 0 || !rows) return;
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
    common.uViewProj.value.copy(vp);
    const scale = Math.pow(2, state.exposure);
    common.uExposureScale.value = scale;
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, R, scale, envTexture);
    renderer.render(scene, camera);
    frameDrawn(frames);
    for (const w of relightWaiters.splice(0)) {
      if (w.v <= applied) w.resolve();
      else relightWaiters.push(w);
    }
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
    keys: [
      { keys: "−  +", what: "K ÷/× 1.25", match: ["-", "_"], run: () => setK(Math.min(terms - 1, terms / 1.25)) },
      { keys: "", what: "", match: ["+", "="], run: () => setK(Math.max(terms + 1, terms * 1.25)) },
    ],
  });

  const afterRelight = async () => { relight(); await untilRelit(); return frames.next(); };
  const api: ViewerApi & { setTerms(k: number): Promise<number>; radiance(): number[] } = {
    setLightRotation(yaw, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); return afterRelight(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(name) {
      if (name !== bake.mode) throw new ViewerError("Unknown transfer set", `${name}: ${bake.name} holds ${bake.mode}`);
      return frames.next();
    },
    async setEnvironment(value) {
      await switchEnvironment(panel, value, loadEnv);
      return afterRelight();
    },
    setCamera(yaw, pitch, dist) { view.place(yaw, pitch, dist ?? null); controls.update(); return frames.next(); },
    setTerms(k) {
      if (!Number.isInteger(k) || k < 1 || k > M) return Promise.reject(new ViewerError("Bad terms", `K ${k}: expected 1..${M}`));
      terms = k; showTerms(k); info(); return afterRelight();
    },
    /** The exit radiance drawn (V*3, linear, before exposure), shaded toward the eye of the last frame. */
    radiance: () => Array.from(colours),
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: bake.mode, sets: [bake.mode], source, basis: "wavelet_glossy", cubeSize: bake.size, bits: bake.bits,
      brdfTerms: bake.brdfTerms, rowsPerVertex: bake.rowsPerVertex, terms, weighting, relightMs: lastMs?.ms ?? null,
      shadeMs, vertices: bake.nVertices, camera: camera.position.toArray(), eye: shadedEye.toArray(),
      target: sphere.centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  await loadEnv(source);
  controls.update();
  info();
  syncUi();
  resize();
  relight();
  frames.start();
}
