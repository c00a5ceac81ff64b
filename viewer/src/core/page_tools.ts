// What every page gets around its picture (wired by view_common.wireInput): the keyboard shortcuts and the
// kind's help, the screenshot and "copy view URL" buttons, files dropped on the page or picked: maps
// (core/env_files.ts) and bakes (core/bake_files.ts), auto exposure per map, and the resolution lowered by itself while the
// user interacts and frames are slow (said so in the notice), restored once the input stops.
import type * as THREE from "three";
import type { OrbitCamera } from "./camera";
import { autoExposure, decodeMap, droppedMaps, isMapFile } from "./env_files";
import { ViewerError } from "./errors.js";
import type { Params } from "./params";
import type { FrameScheduler } from "./renderer";
import { $, type Panel, reportError, type Shortcut } from "./ui";

/** A page's own key (play / pause, K up / down), listed in its help. */
export interface PageKey extends Shortcut {
  /** KeyboardEvent.key values it answers. */
  match: string[];
  run(): void;
}

/** Frames slower than this while interacting lower the resolution (a step of 1/2, down to MIN_SCALE). */
export const SLOW_FRAME_MS = 50;
export const MIN_SCALE = 0.25;
/** Input this recent counts as interacting. */
const QUIET_MS = 400;

/** The shortcuts of every page, then the page's own. */
export function commonShortcuts(): Shortcut[] {
  return [
    { keys: "H", what: "show / hide this panel" },
    { keys: "R", what: "reset the view (or double-click)" },
    { keys: "← →  ↑ ↓", what: "turn the light 15° (yaw, pitch)" },
    { keys: "[  ]", what: "exposure −/+ 0.5 EV" },
    { keys: "A", what: "auto exposure on / off" },
    { keys: "B", what: "environment as background on / off" },
    { keys: "S", what: "screenshot (PNG)" },
    { keys: "U", what: "copy the view URL" },
  ];
}

/** The view's URL: the page's URL with camera, light, exposure, set, time and K of the current state. */
export function viewUrl(params: Params, view: OrbitCamera, autoOn: boolean, showBackground: boolean): string {
  const st = window.prtkit.state() as Record<string, unknown>;
  const q = new URLSearchParams(location.search);
  const r = (x: number, d = 3) => String(Number(x.toFixed(d)));
  const { yaw, pitch, dist } = view.pose();
  q.set("camera", `${r(yaw)},${r(pitch)},${r(dist, 4)}`);
  const rot = st.rot as number[];
  q.set("rot", rot.map((x) => r(x)).join(","));
  q.set("exposure", autoOn ? "auto" : r(st.exposure as number, 2));
  const source = String(st.source ?? "");
  if (source.startsWith("env:")) { q.set("env", source.slice(4)); q.delete("light"); }
  else if (source.startsWith("light:")) { q.set("light", source.slice(6)); q.delete("env"); }
  if (Array.isArray(st.sets) && st.sets.length > 1) q.set("set", String(st.set));
  if (typeof st.duration === "number" && st.duration > 0 && typeof st.time === "number") q.set("time", r(st.time));
  if (typeof st.terms === "number") q.set("terms", String(st.terms));
  if (!showBackground && params.background === null) q.set("bg", "0.2");
  return `${location.origin}${location.pathname}?${q.toString()}`;
}

/** Download the canvas as PNG (the drawing buffer is preserved, so the last frame is there). */
export function screenshot(canvas: HTMLCanvasElement, params: Params): void {
  const file = window.prtkitFile ?? decodeURIComponent(params.model?.split("/").pop() || "view");
  const stem = file.replace(/\.[^.]*$/, "") || "view";
  canvas.toBlob((blob) => {
    if (!blob) return;
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = `${stem}.png`;
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
  }, "image/png");
}

/** What a file brought to the page opens: a map lights the bake shown; any other file is taken for a bake. */
interface FileRoutes {
  map: ((file: File) => Promise<void>) | null;
  bake: (file: File) => Promise<void>;
}

const routes: FileRoutes = {
  map: null,
  bake: async (file) => { throw new ViewerError("Cannot open a bake here", `${file.name}: this page opens no bakes`); },
};

/** Route a file dropped or picked to the map or the bake handler (its error shown, the page kept). */
function bring(file: File): Promise<void> {
  if (!isMapFile(file.name)) return routes.bake(file);
  if (!routes.map) return Promise.reject(new ViewerError("No bake to light", `${file.name}: a map lights a bake; open a bake first (drop a .glb, or open bake…)`));
  return routes.map(file);
}

/**
 * Files dropped on the page or picked with "open map…" / "open bake…" (core/app.ts, once per page): an
 * .hdr / .exr map goes to the page's map handler (acceptMaps), any other file to `openBake`
 * (core/bake_files.ts: the kind registry decides whether it is a bake).
 */
export function acceptDrops(bakeInput: HTMLInputElement, openBake: (file: File) => Promise<void>): void {
  routes.bake = openBake;
  const zone = $("dropzone");
  zone.textContent = "drop a prtkit bake (.glb) to show it, or an .hdr / .exr map to light it";
  const hasFiles = (e: DragEvent) => !!e.dataTransfer && [...e.dataTransfer.types].includes("Files");
  window.addEventListener("dragover", (e) => { if (hasFiles(e)) { e.preventDefault(); zone.hidden = false; } });
  window.addEventListener("dragleave", (e) => { if (e.relatedTarget === null) zone.hidden = true; });
  window.addEventListener("drop", (e) => {
    e.preventDefault();
    zone.hidden = true;
    const file = e.dataTransfer?.files[0];
    if (file) void bring(file).catch(reportError);
  });
  for (const input of [$<HTMLInputElement>("envfile"), bakeInput]) {
    input.addEventListener("change", () => {
      const file = input.files?.[0];
      // "open map…" with a .glb, or "open bake…" with a map, opens what the file is.
      if (file) void bring(file).catch(reportError).finally(() => { input.value = ""; });
    });
  }
}

/** Maps dropped on the page or picked with "open map…": decoded, added to the environment select, shown. */
export function acceptMaps(panel: Panel, setEnvironment: (value: string) => Promise<unknown>): void {
  routes.map = async (file: File) => {
    const map = decodeMap(file.name, await file.arrayBuffer());
    const value = `drop:${file.name}`;
    droppedMaps.set(value, map);
    panel.addOption(panel.envSelect, value, `${file.name} (dropped)`);
    await setEnvironment(value);
  };
}

/** Auto exposure: after each map the page loads (`loaded`), and when the checkbox turns on. */
export function autoExposureControl(panel: Panel, on: boolean, setExposure: (ev: number) => void): (tex: THREE.DataTexture | null, coeffs: Float64Array | null) => void {
  let last: { tex: THREE.DataTexture | null; coeffs: Float64Array | null } | null = null;
  panel.autoExposure.checked = on;
  const apply = () => { if (last && panel.autoExposure.checked) setExposure(autoExposure(last.tex, last.coeffs)); };
  panel.autoExposure.addEventListener("change", apply);
  return (tex, coeffs) => { last = { tex, coeffs }; apply(); };
}

/**
 * Lower the render resolution while the user interacts and frames are slow: each frame slower than
 * SLOW_FRAME_MS (smoothed) halves the pixel ratio, down to MIN_SCALE; QUIET_MS after the last input it is
 * restored and a frame drawn at full resolution.  Returns the current scale (for the resize handler).
 */
export function adaptiveResolution(
  params: Params, panel: Panel, canvas: HTMLCanvasElement, frames: FrameScheduler, apply: () => void,
): () => number {
  let scale = 1, ema = 0, pointerDown = false, lastInput = -Infinity, timer = 0;
  const enabled = params.adapt && !params.size; // a fixed ?size= canvas is for reproducible pictures
  const interacting = () => pointerDown || performance.now() - lastInput < QUIET_MS;
  const show = () => panel.notice(scale < 1 ? `resolution lowered to ${Math.round(scale * 100)} % while moving (frames take ${ema.toFixed(0)} ms)` : "");
  const restore = () => {
    if (interacting()) { timer = window.setTimeout(restore, QUIET_MS); return; }
    timer = 0;
    if (scale < 1) { scale = 1; ema = 0; apply(); show(); frames.request(); }
  };
  const input = () => {
    lastInput = performance.now();
    if (!timer) timer = window.setTimeout(restore, QUIET_MS);
  };
  canvas.addEventListener("pointerdown", () => { pointerDown = true; input(); }, { capture: true });
  window.addEventListener("pointerup", () => { pointerDown = false; input(); });
  window.addEventListener("pointercancel", () => { pointerDown = false; input(); });
  canvas.addEventListener("pointermove", () => { if (pointerDown) input(); });
  canvas.addEventListener("wheel", input, { passive: true });
  $("panel").addEventListener("input", input);
  window.addEventListener("keydown", input);
  frames.observe((ms) => {
    ema = ema ? 0.5 * ema + 0.5 * ms : ms;
    if (!enabled || !interacting()) return;
    if (ema > SLOW_FRAME_MS && scale > MIN_SCALE) {
      scale = Math.max(MIN_SCALE, scale / 2);
      apply();
      show();
    }
  });
  return () => scale;
}
