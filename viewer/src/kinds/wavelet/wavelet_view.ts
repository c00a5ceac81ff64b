// The page for a wavelet bake (docs/viewer.md, "Wavelet bakes"): all-frequency relighting
// (Ng, Ramamoorthi & Hanrahan 2003) with the per-frame chain in a Web Worker
// (wavelet_worker.js: resample the rotated map on the cube, Haar, top K, sparse product),
// the vertex colours drawn by vertex_color.vert + prt.frag as prtkit.render.ColorMesh draws
// them, the map behind the mesh as for SH bakes, a K slider and the relight ms/frame.
import * as THREE from "three";
import { orbitCamera } from "../../core/camera";
import { colourMesh } from "../../core/colour_mesh";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import type { FrameScheduler } from "../../core/renderer";
import { loadMapPixels } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { $, fpsMeter, type Panel, reportError } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, switchEnvironment, updateBackdrop, wireInput,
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

interface FrameResult extends StageTimes {
  colours: Float32Array;
  wasmCube?: boolean;
}

const stages = (m: FrameResult | null) =>
  m ? { cube: m.resampleMs, select: m.selectMs, product: m.productMs, wasm: !!m.wasm, wasmCube: !!m.wasmCube } : null;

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

/** The K slider (logarithmic) and its number box, added to the panel; returns the function that shows a K. */
export function termsControl(max: number, value: number, on: (k: number) => void): (k: number) => void {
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

/** What a wavelet page's worker answers per frame: the frame's id and each stage's ms (wasm: in WebAssembly). */
export interface StageTimes {
  type: string;
  id: number;
  ms: number;
  resampleMs: number;
  selectMs: number;
  productMs: number;
  wasm?: boolean;
  message?: string;
}

/**
 * The checks and controls a page lit by a map starts with, the same for every wavelet kind: no SH light, the
 * URL's terms=K (default DEFAULT_TERMS capped at M = 6 N^2) and weighting=, the environments in the panel.
 * `what` names the bake in errors and the set list ("wavelet", "glossy wavelet"); `source` is the map shown.
 */
export function mapPage({ params, panel, environments }: PageContext, bake: { size: number; mode: string }, what: string): { M: number; terms: number; weighting: string; source: string } {
  if (params.light) throw new ViewerError(`A ${what} bake needs an environment map`, "An SH light JSON cannot light a wavelet bake: give prtkit view --light MAP (or ?env=NAME).");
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
  if (!sources.length) throw new ViewerError("No environment map", `A ${what} bake is lit by a map: prtkit view BAKE --light MAP, or ?env=NAME.`);
  const source = params.env ? "env:" + params.env : sources[0].value;
  panel.fill(panel.envSelect, sources, source);
  panel.fill(panel.setSelect, [{ value: bake.mode, label: `${bake.mode} · ${what}` }], bake.mode);
  return { M, terms, weighting, source };
}

/**
 * The mesh of a page shaded per vertex: aPosition, aColor (`colours`, V*3, rewritten per relight: set
 * `colourAttr.needsUpdate`), vertex_color.vert + prt.frag as prtkit.render.ColorMesh draws it, and the map behind it.
 */
export function colourScene(bake: { positions: Float32Array; index: Uint32Array; nVertices: number }) {
  const { colours, colourAttr, common, mesh } = colourMesh(bake);
  const bg = backdrop();
  const scene = new THREE.Scene();
  scene.add(bg.mesh, mesh);
  return { colours, colourAttr, common, bg, scene };
}

/** The relight of a wavelet page: its worker, the map it holds and the frames asked of it. */
export interface RelightLoop<T> {
  /** Ask the worker for a frame of the present state (at most one in flight; the latest state wins). */
  relight(): void;
  /** Resolves once a frame of the state at the call has been drawn (see settle). */
  untilRelit(): Promise<void>;
  /** Load map `value` into the worker, the backdrop and the panel. */
  loadEnv(value: string): Promise<void>;
  /** After a frame is drawn: resolve the untilRelit promises it answers. */
  settle(): void;
  readonly applied: number;
  readonly last: T | null;
  readonly envTexture: THREE.DataTexture | null;
  readonly source: string;
}

/**
 * The worker loop both wavelet pages share: the bake posted once, the map on change, a frame per state change
 * with `frame()`'s fields (R, terms, weighting) and at most one in flight; `onResult` takes each answer before it
 * counts as applied.  `title` names the kind in errors ("Wavelet", "Glossy wavelet").
 */
export function relightLoop<T extends StageTimes>(
  worker: Worker, bake: object, panel: Panel, frames: FrameScheduler, title: string, source: string,
  frame: () => object, onResult: (m: T) => void,
): RelightLoop<T> {
  let envTexture: THREE.DataTexture | null = null;
  let version = 0, applied = -1, inFlight = false, last: T | null = null;
  const waiters: { v: number; resolve: () => void }[] = [];
  const relight = () => {
    version++;
    if (inFlight || !envTexture) return;
    inFlight = true;
    worker.postMessage({ type: "frame", id: version, ...frame() });
  };
  worker.onmessage = (e: MessageEvent<T>) => {
    const m = e.data;
    inFlight = false;
    if (m.type === "error") { reportError(new ViewerError(`${title} relighting failed`, m.message ?? "")); return; }
    onResult(m);
    applied = m.id;
    last = m;
    if (applied < version) {
      const v = version;
      version = v - 1;
      relight(); // the state moved on while this frame was computed
    }
    frames.request();
  };
  worker.onerror = (e) => reportError(new ViewerError(`The ${title.toLowerCase()} worker failed`, e.message));
  worker.postMessage({ type: "bake", bake: { ...bake } });
  return {
    relight,
    untilRelit: () => new Promise<void>((resolve) => { waiters.push({ v: version, resolve }); }),
    async loadEnv(value: string): Promise<void> {
      const tex = await loadMapPixels(value);
      const img = tex.image as { data: Float32Array; width: number; height: number };
      worker.postMessage({ type: "env", rgba: img.data, w: img.width, h: img.height });
      envTexture?.dispose();
      envTexture = tex;
      source = value;
      panel.envSelect.value = value;
      panel.envLoaded(tex, null);
    },
    settle() {
      for (const w of waiters.splice(0)) {
        if (w.v <= applied) w.resolve();
        else waiters.push(w);
      }
    },
    get applied() { return applied; },
    get last() { return last; },
    get envTexture() { return envTexture; },
    get source() { return source; },
  };
}

/**
 * Draw a frame of a wavelet page: the mesh (viewProj `vp`, the exposure) and the map behind it turned by the
 * light's rotation, then resolve the untilRelit promises the frame answers.
 */
export function drawFrame(
  { renderer, params }: PageContext, { common, bg, scene }: Pick<ReturnType<typeof colourScene>, "common" | "bg" | "scene">,
  state: { rot: [number, number, number]; exposure: number; showBackground: boolean }, camera: THREE.Camera & { position: THREE.Vector3 },
  vp: THREE.Matrix4, frames: FrameScheduler, loop: RelightLoop<StageTimes>,
): void {
  common.uViewProj.value.copy(vp);
  const scale = Math.pow(2, state.exposure);
  common.uExposureScale.value = scale;
  const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
  updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, R, scale, loop.envTexture);
  renderer.render(scene, camera);
  frameDrawn(frames);
  loop.settle();
}

/** The K keys of a wavelet page's help: − and + divide and multiply K by 1.25 (by 1 at least). */
export function termsKeys(terms: () => number, setK: (k: number) => void) {
  return [
    { keys: "−  +", what: "K ÷/× 1.25", match: ["-", "_"], run: () => setK(Math.min(terms() - 1, terms() / 1.25)) },
    { keys: "", what: "", match: ["+", "="], run: () => setK(Math.max(terms() + 1, terms() * 1.25)) },
  ];
}

/**
 * The ViewerApi calls both wavelet pages answer alike (the light's rotation, exposure, the one transfer set,
 * the environment, the camera, K in 1..M); `onTerms` shows a K that setTerms accepted, then the page relights.
 */
export function waveletApi(
  state: { rot: [number, number, number]; exposure: number }, syncUi: () => void, frames: FrameScheduler,
  loop: RelightLoop<StageTimes>, bake: { mode: string; name: string }, panel: Panel, view: ReturnType<typeof orbitCamera>,
  M: number, onTerms: (k: number) => void,
) {
  const afterRelight = async () => { loop.relight(); await loop.untilRelit(); return frames.next(); };
  return {
    setLightRotation(yaw: number, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); return afterRelight(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev: number) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(name: string) {
      if (name !== bake.mode) throw new ViewerError("Unknown transfer set", `${name}: ${bake.name} holds ${bake.mode}`);
      return frames.next();
    },
    async setEnvironment(value: string) {
      await switchEnvironment(panel, value, loop.loadEnv);
      return afterRelight();
    },
    setCamera(yaw: number, pitch: number, dist?: number | null) { view.place(yaw, pitch, dist ?? null); view.controls.update(); return frames.next(); },
    setTerms(k: number) {
      if (!Number.isInteger(k) || k < 1 || k > M) return Promise.reject(new ViewerError("Bad terms", `K ${k}: expected 1..${M}`));
      onTerms(k);
      return afterRelight();
    },
  };
}

export async function startWaveletViewer(ctx: PageContext, bake: WaveletBake): Promise<void> {
  const { params, panel, canvas, renderer } = ctx;
  const page = mapPage(ctx, bake, "wavelet");
  const { M, weighting } = page;
  let terms = page.terms;

  // Bounding sphere as prtkit.render.camera.bounding_sphere: box centre, farthest vertex.
  const P = bake.positions;
  const sphere = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });
  const { centre } = sphere;
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const { colours, colourAttr, common, bg, scene } = colourScene(bake);

  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, showBackground: true };
  const info = () => panel.info(`${bake.name} · ${bake.nVertices} vertices · wavelet N ${bake.size}, ${bake.bits}-bit, ${bake.channels} ch · K ${terms} (${weighting})`);

  // The worker: bake once, environment on change, a frame per state change (at most one in flight).
  const worker = new Worker(new URL("./wavelet_worker.js", import.meta.url), { type: "module" });
  const frames = frameScheduler(renderer, params.loop, render);
  const loop = relightLoop<FrameResult>(
    worker, bake, panel, frames, "Wavelet", page.source,
    () => ({ R: eulerYXZ(state.rot[0], state.rot[1], state.rot[2]), terms, weighting }),
    (m) => { colours.set(m.colours); colourAttr.needsUpdate = true; },
  );
  const { relight } = loop;

  const fps = fpsMeter(panel, params.loop);
  function render(): void {
    if (loop.applied < 0) return;
    const lastMs = loop.last;
    const t0 = performance.now();
    const vp = view.update();
    drawFrame(ctx, { common, bg, scene }, state, camera, vp, frames, loop);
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
    keys: termsKeys(() => terms, setK),
  });

  const api: ViewerApi & { setTerms(k: number): Promise<number> } = {
    ...waveletApi(state, syncUi, frames, loop, bake, panel, view, M, (k) => { terms = k; showTerms(k); info(); }),
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: bake.mode, sets: [bake.mode], source: loop.source, basis: "wavelet", cubeSize: bake.size, bits: bake.bits,
      channels: bake.channels, terms, weighting, relightMs: loop.last?.ms ?? null, vertices: bake.nVertices,
      relightStages: stages(loop.last),
      camera: camera.position.toArray(), target: centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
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
