// The page for a wavelet bake (docs/viewer.md, "Wavelet bakes"): all-frequency relighting
// (Ng, Ramamoorthi & Hanrahan 2003) with the per-frame chain in a Web Worker
// (wavelet_worker.js: resample the rotated map on the cube, Haar, top K, sparse product),
// the vertex colours drawn by vertex_color.vert + prt.frag as prtkit.render.ColorMesh draws
// them, the map behind the mesh as for SH bakes, a K slider and the relight ms/frame.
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
import type { WaveletBake } from "./wavelet.js";

/**
 * K when the URL gives no terms=K: prtkit.kinds.wavelet.relight.DEFAULT_TERMS (`prtkit relight`'s
 * default), capped at 6 N^2.  A copy, since nothing the server sends carries it: the page URL of
 * `prtkit view` has model and light / env only, env/index.json the environments, the bake's extras
 * no K.  Keep the two equal.
 */
export const DEFAULT_TERMS = 200;

interface FrameResult {
  type: string;
  id: number;
  colours: Float32Array;
  ms: number;
  resampleMs: number;
  selectMs: number;
  productMs: number;
  wasm?: boolean;
  wasmCube?: boolean;
  message?: string;
}

/** Positions of the K slider: 0..SLIDER_STEPS, logarithmic in K (fine steps at small K, e.g. ~1.7 near 200 of 6144). */
export const SLIDER_STEPS = 1000;

/** K at slider position `s` of 0..SLIDER_STEPS: exp(s / SLIDER_STEPS * ln M), rounded, in 1..M. */
export function termsOfSlider(s: number, max: number): number {
  if (max <= 1) return 1;
  return Math.max(1, Math.min(max, Math.round(Math.exp((s / SLIDER_STEPS) * Math.log(max)))));
}

/** The slider position nearest K (the inverse of termsOfSlider). */
export function sliderOfTerms(k: number, max: number): number {
  if (max <= 1) return 0;
  return Math.round((SLIDER_STEPS * Math.log(Math.max(1, k))) / Math.log(max));
}

/** The K slider (logarithmic) and its number box, added to the panel. */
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
    if (!Number.isFinite(k)) { box.value = String(value); return; }
    show(k);
    on(k);
  });
  return show;
}

export async function startWaveletViewer({ params, panel, canvas, renderer, environments }: PageContext, bake: WaveletBake): Promise<void> {
  if (params.light) throw new ViewerError("A wavelet bake needs an environment map", "An SH light JSON cannot light a wavelet bake: give prtkit view --light MAP (or ?env=NAME).");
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
  if (!sources.length) throw new ViewerError("No environment map", "A wavelet bake is lit by a map: prtkit view BAKE --light MAP, or ?env=NAME.");
  let source = params.env ? "env:" + params.env : sources[0].value;
  panel.fill(panel.envSelect, sources, source);
  panel.fill(panel.setSelect, [{ value: bake.mode, label: `${bake.mode} · wavelet` }], bake.mode);

  // Bounding sphere as prtkit.render.camera.bounding_sphere: box centre, farthest vertex.
  const P = bake.positions;
  const sphere = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });
  const { centre } = sphere;
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  // The mesh: aPosition, aColor (rewritten per relight), vertex_color.vert + prt.frag (ColorMesh).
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

  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, showBackground: true };
  const info = () => panel.info(`${bake.name} · ${bake.nVertices} vertices · wavelet N ${bake.size}, ${bake.bits}-bit, ${bake.channels} ch · K ${terms} (${weighting})`);

  // The worker: bake once, environment on change, a frame per state change (at most one in flight).
  const worker = new Worker(new URL("./wavelet_worker.js", import.meta.url), { type: "module" });
  let envTexture: THREE.DataTexture | null = null;
  let version = 0, applied = -1, inFlight = false, lastMs: FrameResult | null = null;
  const relightWaiters: { v: number; resolve: () => void }[] = [];
  const frames = frameScheduler(renderer, params.loop, render);
  const relight = () => {
    version++;
    if (inFlight || !envTexture) return;
    inFlight = true;
    worker.postMessage({ type: "frame", id: version, R: eulerYXZ(state.rot[0], state.rot[1], state.rot[2]), terms, weighting });
  };
  worker.onmessage = (e: MessageEvent<FrameResult>) => {
    const m = e.data;
    inFlight = false;
    if (m.type === "error") { reportError(new ViewerError("Wavelet relighting failed", m.message ?? "")); return; }
    colours.set(m.colours);
    colourAttr.needsUpdate = true;
    applied = m.id;
    lastMs = m;
    if (applied < version) {
      const v = version;
      version = v - 1;
      relight(); // the state moved on while this frame was computed
    }
    frames.request();
  };
  worker.onerror = (e) => reportError(new ViewerError("The wavelet worker failed", e.message));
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
    if (applied < 0) return;
    const t0 = performance.now();
    const vp = view.update();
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
    if (lastMs) panel.relight(`relight ${lastMs.ms.toFixed(1)} ms/frame (cube ${lastMs.resampleMs.toFixed(1)}${lastMs.wasmCube ? " wasm" : ""}, Haar + top K ${lastMs.selectMs.toFixed(1)}, product ${lastMs.productMs.toFixed(1)}${lastMs.wasm ? " wasm" : ""}) · ${(1000 / Math.max(lastMs.ms, 1e-3)).toFixed(0)} Hz`);
  }

  const syncUi = () => panel.sync(state.exposure, state.rot);
  const showTerms = termsControl(M, terms, (k) => { terms = k; info(); relight(); });
  const setK = (k: number) => { terms = Math.max(1, Math.min(M, Math.round(k))); showTerms(terms); info(); relight(); };
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: relight, setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `All-frequency wavelet PRT (Haar wavelets on a ${bake.size}×${bake.size} cube): every frame the rotated map is resampled on the cube, ` +
      "transformed, and only its K largest wavelet terms are multiplied with each vertex's sparse transfer.",
      `K (wavelet terms, 1…${M}): more terms keep sharper shadows and highlights of small bright lights and cost more per frame; ` +
      `${Math.min(DEFAULT_TERMS, M)} is prtkit relight's default. The slider is logarithmic; type an exact K in the box.`,
      "Drag: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map (re-lit in the worker) · double-click: reset the view.",
      "Environment: the bundled maps, or drop an .hdr / .exr map on the page (or open map…).",
    ],
    keys: [
      { keys: "−  +", what: "K ÷/× 1.25", match: ["-", "_"], run: () => setK(Math.min(terms - 1, terms / 1.25)) },
      { keys: "", what: "", match: ["+", "="], run: () => setK(Math.max(terms + 1, terms * 1.25)) },
    ],
  });

  const afterRelight = async () => { relight(); await untilRelit(); return frames.next(); };
  const api: ViewerApi & { setTerms(k: number): Promise<number> } = {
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
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: bake.mode, sets: [bake.mode], source, basis: "wavelet", cubeSize: bake.size, bits: bake.bits,
      channels: bake.channels, terms, weighting, relightMs: lastMs?.ms ?? null, vertices: bake.nVertices,
      relightStages: lastMs ? { cube: lastMs.resampleMs, select: lastMs.selectMs, product: lastMs.productMs, wasm: !!lastMs.wasm, wasmCube: !!lastMs.wasmCube } : null,
      camera: camera.position.toArray(), target: centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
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
