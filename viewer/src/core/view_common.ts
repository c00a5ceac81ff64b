// What the pages of every kind (kinds/<kind>/*_view.ts: the SH page, shared by texture bakes, and the
// wavelet, LDPRT and dynamic-scene pages) share: what a page is given (PageContext), the background
// pass, the vertex-colour material, the framing sphere, the panel / light-drag / orbit wiring, the
// time controls and the end of a frame.
import * as THREE from "three";
import type { Framing, OrbitCamera } from "./camera";
import { ViewerError } from "./errors.js";
import { attachLightDrag } from "./light_drag";
import { acceptMaps, adaptiveResolution, autoExposureControl, commonShortcuts, type PageKey, screenshot, viewUrl } from "./page_tools";
import type { EnvEntry } from "./loaders";
import { DEFAULT_BACKGROUND, type Params } from "./params";
import type { FrameScheduler } from "./renderer";
import { shaderSource } from "./shaders";
import { $, type Panel, reportError } from "./ui";

/** What core/app.ts hands the page of a file's kind (kinds/index.ts picks the page). */
export interface PageContext {
  params: Params;
  panel: Panel;
  canvas: HTMLCanvasElement;
  renderer: THREE.WebGLRenderer;
  /** The environments the server offers (env/index.json). */
  environments: EnvEntry[];
}

/** An angle in degrees wrapped to [-180, 180). */
export const wrap180 = (a: number): number => ((((a + 180) % 360) + 360) % 360) - 180;

/** The light state every page keeps: rotation (yaw, pitch, roll in degrees), EV, the background checkbox. */
export interface LightState {
  rot: [number, number, number];
  exposure: number;
  showBackground: boolean;
}

/** The map behind the mesh: its material and full-screen triangle (drawn first). */
export interface Backdrop {
  material: THREE.RawShaderMaterial;
  mesh: THREE.Mesh;
}

/** The background's material on background.vert/.frag: the map seen through each pixel (uEnvFromWorld = R^T). */
export function backgroundMaterial(): THREE.RawShaderMaterial {
  return new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("background.vert"),
    fragmentShader: shaderSource("background.frag"),
    uniforms: {
      uEnv: { value: null as THREE.Texture | null },
      uInvViewProj: { value: new THREE.Matrix4() },
      uEye: { value: new THREE.Vector3() },
      uEnvFromWorld: { value: new THREE.Matrix3() },
      uExposureScale: { value: 1 },
      uOutputLinear: { value: 0 },
    },
    depthTest: false,
    depthWrite: false,
  });
}

/** The full-screen background triangle (gl_VertexID 0..2, no attributes), drawn first. */
export function backgroundMesh(material: THREE.Material): THREE.Mesh {
  const geometry = new THREE.BufferGeometry();
  geometry.setDrawRange(0, 3);
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false;
  mesh.renderOrder = -1;
  return mesh;
}

export function backdrop(): Backdrop {
  const material = backgroundMaterial();
  return { material, mesh: backgroundMesh(material) };
}

/**
 * Set the background pass for this frame and clear to the solid colour, as kinds/sh/materials.ts does for SH bakes.
 *
 * `R` is the row-major 3x3 light rotation (eulerYXZ); `scale` = 2^EV; `env` the map's texture or null.
 */
export function updateBackdrop(
  renderer: THREE.WebGLRenderer, bg: Backdrop, params: Params, showBackground: boolean,
  viewProj: THREE.Matrix4, eye: THREE.Vector3, R: number[], scale: number, env: THREE.Texture | null,
): void {
  const u = bg.material.uniforms;
  u.uInvViewProj.value.copy(viewProj).invert();
  u.uEye.value.copy(eye);
  // Matrix3.elements is column-major: R's rows make the GLSL matrix R^T = uEnvFromWorld (as kinds/sh/materials.ts).
  u.uEnvFromWorld.value = new THREE.Matrix3().fromArray(R);
  u.uExposureScale.value = scale;
  bg.mesh.visible = (params.background === "env" || (params.background === null && showBackground)) && env !== null;
  u.uEnv.value = env;
  clearToBackground(renderer, params);
}

/** The clear colour: bg=R,G,B, else the default grey (the map, when shown, is drawn over it). */
export function clearToBackground(renderer: THREE.WebGLRenderer, params: Params): void {
  const solid = Array.isArray(params.background) ? params.background : DEFAULT_BACKGROUND;
  renderer.setClearColor(new THREE.Color(solid[0], solid[1], solid[2]), 1);
}

/** After a draw: count the frame, the first one hides "loading" and makes the page ready, wake frame() waiters. */
export function frameDrawn(frames: FrameScheduler): void {
  window.prtkitFrame++;
  if (!window.prtkitReady && !window.prtkitError) {
    window.prtkitReady = true;
    $("loading").hidden = true;
  }
  frames.drawn(window.prtkitFrame);
}

/** vertex_color.vert + prt.frag (as prtkit.render.ColorMesh) and its uniforms, shared by every mesh drawn with it. */
export function vertexColorMaterial(): {
  material: THREE.RawShaderMaterial;
  common: { uViewProj: { value: THREE.Matrix4 }; uExposureScale: { value: number }; uOutputLinear: { value: number } };
} {
  const common = { uViewProj: { value: new THREE.Matrix4() }, uExposureScale: { value: 1 }, uOutputLinear: { value: 0 } };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("vertex_color.vert"),
    fragmentShader: shaderSource("prt.frag"),
    uniforms: common,
    side: THREE.DoubleSide,
  });
  return { material, common };
}

/**
 * The bounding sphere as prtkit.render.camera.bounding_sphere: box centre, farthest point.
 *
 * `visit(each)` calls `each(x, y, z)` for every point and is called twice (box, then radius).  A zero
 * radius becomes `sqrt(minR2)` when `minR2` is given, else 1.
 */
export function boundingSphere(
  visit: (each: (x: number, y: number, z: number) => void) => void, minR2?: number,
): Framing {
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  visit((x, y, z) => {
    lo[0] = Math.min(lo[0], x); lo[1] = Math.min(lo[1], y); lo[2] = Math.min(lo[2], z);
    hi[0] = Math.max(hi[0], x); hi[1] = Math.max(hi[1], y); hi[2] = Math.max(hi[2], z);
  });
  const centre = new THREE.Vector3((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  let r2 = minR2 ?? 0;
  visit((x, y, z) => { r2 = Math.max(r2, (x - centre.x) ** 2 + (y - centre.y) ** 2 + (z - centre.z) ** 2); });
  return { centre, radius: minR2 !== undefined || r2 > 0 ? Math.sqrt(r2) : 1 };
}

/** The help's last paragraph on every page: another bake replaces this one (core/bake_files.ts). */
export const OPEN_HELP =
  "Another bake: drop any .glb prtkit writes on the page (or open bake…), of any kind; the page reloads on it with this light, exposure and camera direction. A file that is no bake is refused and this one stays.";

/** What wireInput needs of a page. */
export interface InputWiring {
  params: Params;
  panel: Panel;
  canvas: HTMLCanvasElement;
  renderer: THREE.WebGLRenderer;
  view: OrbitCamera;
  frames: FrameScheduler;
  state: LightState;
  /** The light turned (sliders or drag): redraw, or re-shade first. */
  onLight: () => void;
  /** The api's setEnvironment / setSet (a failure is shown by reportError). */
  setEnvironment: (value: string) => Promise<unknown>;
  setSet?: (name: string) => Promise<unknown>;
  /** The kind's help (what its controls do), shown above the keyboard shortcuts. */
  help: string[];
  /** The page's own keys (play / pause, K), listed after the common ones. */
  keys?: PageKey[];
}

/**
 * The panel, the light drag (wrapped yaw, clamped pitch), double-click reset, the orbit controls, the
 * keyboard shortcuts and help, screenshot / view URL, dropped maps, auto exposure, the resolution lowered
 * while interacting on slow frames (core/page_tools.ts), and the resize handler (returned: call it once
 * the page is set up).
 */
export function wireInput(w: InputWiring): () => void {
  const { params, panel, canvas, renderer, view, frames, state } = w;
  const { camera, controls } = view;
  frames.slowMs = params.slowFrameMs;
  const syncUi = () => panel.sync(state.exposure, state.rot);
  let scale = () => 1;
  const resize = () => {
    const { w: width, h } = view.size();
    renderer.setPixelRatio((params.size ? 1 : window.devicePixelRatio) * scale());
    renderer.setSize(width, h, true);
    camera.aspect = width / h;
    frames.request();
  };
  scale = adaptiveResolution(params, panel, canvas, frames, resize);
  window.addEventListener("resize", resize);
  const setExposure = (ev: number) => { state.exposure = Math.max(-6, Math.min(6, ev)); syncUi(); frames.request(); };
  const turn = (dYaw: number, dPitch: number) => {
    state.rot[0] = wrap180(state.rot[0] + dYaw);
    state.rot[1] = Math.max(-90, Math.min(90, state.rot[1] + dPitch));
    syncUi();
    w.onLight();
  };
  const showBg = $<HTMLInputElement>("showbg");
  const setBackground = (on: boolean) => { state.showBackground = on; showBg.checked = on; frames.request(); };
  const resetView = () => { view.reset(); controls.update(); frames.request(); };
  panel.listen({
    exposure: (ev) => { panel.autoExposure.checked = false; setExposure(ev); },
    yaw: (deg) => { state.rot[0] = deg; syncUi(); w.onLight(); },
    pitch: (deg) => { state.rot[1] = deg; syncUi(); w.onLight(); },
    set: (name) => { if (w.setSet) void w.setSet(name).catch(reportError); },
    environment: (value) => { void w.setEnvironment(value).catch(reportError); },
    showBackground: setBackground,
  });
  panel.envLoaded = autoExposureControl(panel, params.autoExposure, setExposure);
  acceptMaps(panel, w.setEnvironment);
  attachLightDrag(canvas, turn);
  canvas.addEventListener("dblclick", resetView);
  controls.addEventListener("change", () => frames.request());

  // Screenshot, view URL, keys and help.
  const url = () => viewUrl(params, view, panel.autoExposure.checked, state.showBackground);
  const copyUrl = () => {
    const u = url();
    navigator.clipboard.writeText(u).then(
      () => panel.notice("view URL copied"),
      () => panel.notice(`copy this URL: ${u}`),
    ).finally(() => setTimeout(() => panel.notice(""), 4000));
  };
  $("screenshot").addEventListener("click", () => screenshot(canvas, params));
  $("copyurl").addEventListener("click", copyUrl);
  window.prtkitTools = { viewUrl: url, resolutionScale: () => scale() };
  const keys: PageKey[] = [
    { keys: "H", what: "", match: ["h", "H", "?"], run: () => panel.setOpen(!panel.isOpen()) },
    { keys: "R", what: "", match: ["r", "R"], run: resetView },
    { keys: "", what: "", match: ["ArrowLeft"], run: () => turn(-15, 0) },
    { keys: "", what: "", match: ["ArrowRight"], run: () => turn(15, 0) },
    { keys: "", what: "", match: ["ArrowUp"], run: () => turn(0, 15) },
    { keys: "", what: "", match: ["ArrowDown"], run: () => turn(0, -15) },
    { keys: "", what: "", match: ["["], run: () => { panel.autoExposure.checked = false; setExposure(state.exposure - 0.5); } },
    { keys: "", what: "", match: ["]"], run: () => { panel.autoExposure.checked = false; setExposure(state.exposure + 0.5); } },
    { keys: "A", what: "", match: ["a", "A"], run: () => { panel.autoExposure.checked = !panel.autoExposure.checked; panel.autoExposure.dispatchEvent(new Event("change")); } },
    { keys: "B", what: "", match: ["b", "B"], run: () => setBackground(!state.showBackground) },
    { keys: "S", what: "", match: ["s", "S"], run: () => screenshot(canvas, params) },
    { keys: "U", what: "", match: ["u", "U"], run: copyUrl },
    ...(w.keys ?? []),
  ];
  window.addEventListener("keydown", (e) => {
    const t = e.target as HTMLElement | null;
    if (e.ctrlKey || e.metaKey || e.altKey || (t && /^(INPUT|SELECT|TEXTAREA)$/.test(t.tagName) && (t as HTMLInputElement).type !== "range" && (t as HTMLInputElement).type !== "checkbox")) return;
    const k = keys.find((x) => x.match.includes(e.key));
    if (!k) return;
    e.preventDefault();
    k.run();
  });
  panel.help([...w.help, OPEN_HELP], [...commonShortcuts(), ...(w.keys ?? []).filter((k) => k.keys).map(({ keys: k, what }) => ({ keys: k, what }))]);
  return resize;
}

/** `time=T` and `play=0` (docs/viewer.md, URL parameters): the start time (clamped to the loop) and whether it plays. */
export function startTime(duration: number): { time: number; playing: boolean } {
  const q = new URLSearchParams(location.search);
  const timeParam = q.get("time");
  let time = 0;
  if (timeParam !== null) {
    time = Number(timeParam);
    if (!Number.isFinite(time) || time < 0) throw new ViewerError("Bad URL parameter", `time=${timeParam}: expected seconds >= 0`);
  }
  return { time: Math.min(time, duration), playing: duration > 0 && timeParam === null && q.get("play") !== "0" };
}

/** The play/pause button and the time slider, added to the panel; returns the function that shows a time. */
export function timeControls(duration: number, onPlay: () => void, onTime: (t: number) => void): (t: number, playing: boolean) => void {
  const label = document.createElement("label");
  label.textContent = "Animation ";
  const row = document.createElement("span");
  row.className = "row";
  const button = document.createElement("button");
  Object.assign(button, { id: "play", type: "button", disabled: duration <= 0 });
  const input = document.createElement("input");
  Object.assign(input, { type: "range", min: "0", max: String(duration), step: String(duration / 1000 || 1), value: "0", id: "time", disabled: duration <= 0 });
  const out = document.createElement("output");
  out.id = "time-out";
  row.append(button, input, out);
  label.append(row);
  $("info").before(label);
  button.addEventListener("click", (e) => { e.preventDefault(); onPlay(); });
  input.addEventListener("input", () => onTime(Number(input.value)));
  return (t, playing) => {
    input.value = String(t);
    out.textContent = `${t.toFixed(2)} / ${duration.toFixed(2)} s`;
    button.textContent = playing ? "pause" : "play";
  };
}

/** Switch the environment `<select>` to `value` ("env:NAME", or a bare NAME) while `load` runs; returns the value. */
export async function switchEnvironment(panel: Panel, value: string, load: (v: string) => Promise<void>): Promise<string> {
  const v = value.includes(":") ? value : "env:" + value;
  panel.envSelect.disabled = true;
  try { await load(v); } finally { panel.envSelect.disabled = false; }
  panel.envSelect.value = v;
  return v;
}
