// The page for an LDPRT bake (docs/viewer.md, "LDPRT bakes"; Sloan, Luna & Snyder 2005): the .glb's
// skinned mesh and animation built by ldprt_scene.ts (three.js's GLTFLoader, prt_ldprt.vert + prt.frag;
// shared with the three.js module, viewer/lib), posed and relit every frame here: by the bake's lobes, or
// (?selfShadow=rasterize, the transfer set "rasterize") by each pose's own shadows rasterised on the GPU
// (ldprt_raster.ts; Kautz, Lehtinen & Aila 2004), as prtkit animate --self-shadow rasterize shades them.
import * as THREE from "three";
import { orbitCamera } from "../../core/camera";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { lightSourceLoader, lightSources, type LightData } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { fpsMeter } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, startTime, switchEnvironment, timeControls, updateBackdrop, wireInput,
} from "../../core/view_common";
import { eulerYXZ, rotateSH } from "../../math/sh_rotation.js";
import { packLight, type LdprtFile } from "./ldprt.js";
import { createRasterShadow, rasterRadius, type RasterShadow } from "./ldprt_raster";
import { buildLdprtScene } from "./ldprt_scene";

/** What shades each frame (prtkit.kinds.ldprt.animate_raster.SELF_SHADOW): the lobes, or the pose rasterised. */
const SELF_SHADOW = ["lobes", "rasterize"] as const;
type SelfShadow = (typeof SELF_SHADOW)[number];
/** The transfer-set entry of the rasterised shadows (the lobes' entry is the bake's mode). */
const RASTER_SET = "rasterize";

export async function startLdprtViewer({ params, panel, canvas, renderer, environments }: PageContext, file: LdprtFile): Promise<void> {
  const { info, name } = file;
  const { order, lobes, channels } = info;
  const maxTex = renderer.getContext().getParameter(renderer.getContext().MAX_TEXTURE_SIZE) as number;
  const ld = await buildLdprtScene(file, maxTex);
  const { material, lightUniform, skinned, duration, pose } = ld;
  const q = new URLSearchParams(location.search);
  const asked = q.get("selfShadow") ?? "lobes";
  if (!(SELF_SHADOW as readonly string[]).includes(asked)) throw new ViewerError("Bad URL parameter", `selfShadow=${asked}: expected lobes or rasterize`);
  const radius = rasterRadius(info.meta, q.get("rasterRadius"), name);
  let raster: RasterShadow | null = null;
  const rasterizer = () => (raster ??= createRasterShadow(renderer, ld, info, radius, maxTex, name));
  // The pose and light the radiance texture was shaded for (NaN: none yet).
  const shaded = { time: NaN, light: "" };
  const V = ld.vertices, J = ld.jointCount;
  // Bounding sphere of every pose of the loop at once: box centre and farthest vertex, as
  // prtkit.render.camera.bounding_sphere.
  const sphere = boundingSphere(ld.framingPoints);
  const { centre } = sphere;
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const bg = backdrop();
  const scene = new THREE.Scene();
  scene.add(bg.mesh, ld.root);

  // Light sources as for SH bakes; the lobes meet the first order^2 coefficients.
  const { sources, initial } = lightSources(params, environments);
  panel.fill(panel.envSelect, sources, initial);
  panel.fill(panel.setSelect, [
    { value: info.mode, label: `${info.mode} · LDPRT ${lobes} lobe${lobes > 1 ? "s" : ""}` },
    { value: RASTER_SET, label: "rasterised self-shadow (GPU, Kautz 2004)" },
  ], asked === "rasterize" ? RASTER_SET : info.mode);
  const loadSource = lightSourceLoader(order);
  const state = {
    rot: [...params.rot] as [number, number, number], exposure: params.exposure, source: initial, showBackground: true,
    selfShadow: asked as SelfShadow, rasterMs: 0, ...startTime(duration),
  };
  let light: LightData | null = null;
  const fitErr = (info.meta.fit as { relative_rms?: number } | undefined)?.relative_rms;
  const updateInfo = () => panel.info(
    `${name}: ${V} vertices · order ${order} · ${channels} channel${channels > 1 ? "s" : ""} · LDPRT ${lobes} lobe${lobes > 1 ? "s" : ""}` +
    (typeof fitErr === "number" ? ` (fit ${(100 * fitErr).toFixed(2)} % RMS)` : "") +
    ` · ${skinned ? `${J} joints, ${duration.toFixed(2)} s loop` : "static"} · set ${info.mode}` +
    (state.selfShadow === "rasterize" ? ` · rasterised self-shadow (${radius === null ? "every triangle" : `radius ${radius}`})` : "") +
    `${light?.note ?? ""}`,
  );
  const syncUi = () => panel.sync(state.exposure, state.rot);

  const fps = fpsMeter(panel, params.loop);
  const frames = frameScheduler(renderer, params.loop, render);
  let last = performance.now();
  const showTime = timeControls(duration, () => { state.playing = !state.playing; last = performance.now(); showTime(state.time, state.playing); frames.request(); },
    (t) => { state.playing = false; state.time = t; showTime(t, false); frames.request(); });

  function render(): void {
    if (!light) return;
    const t0 = performance.now();
    if (state.playing) {
      state.time = (state.time + (t0 - last) / 1000) % duration;
      showTime(state.time, true);
    }
    last = t0;
    pose(state.time);
    const vp = view.update();
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    const L = rotateSH(light.coeffs, 3, R);
    const scale = Math.pow(2, state.exposure);
    let drawn = material;
    if (state.selfShadow === "rasterize") {
      const r = rasterizer();
      const r0 = performance.now();
      if (shaded.time !== state.time) { r.update(); shaded.light = ""; }
      const key = `${state.source}|${state.rot.join(",")}`;
      if (shaded.light !== key) r.shade(L);
      if (shaded.time !== state.time || shaded.light !== key) state.rasterMs = performance.now() - r0;
      shaded.time = state.time;
      shaded.light = key;
      drawn = r.material;
      panel.relight(`rasterise ${state.rasterMs.toFixed(1)} ms (CPU side) · ${r.pairs()} pairs`);
    } else {
      packLight(L, order, lightUniform);
      panel.relight("");
    }
    ld.mesh.material = drawn;
    drawn.uniforms.uViewProj.value.copy(vp);
    drawn.uniforms.uExposureScale.value = scale;
    updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, R, scale, light.envTexture);
    renderer.render(scene, camera);
    const frameMs = performance.now() - t0;
    frameDrawn(frames);
    fps(frameMs);
    if (state.playing && !params.loop) frames.request(); // on demand: keep playing
  }

  const togglePlay = () => { if (duration > 0) void api.play(!state.playing); };
  const toggleShadow = () => { void api.setSet(state.selfShadow === "rasterize" ? info.mode : RASTER_SET); };
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: () => frames.request(), setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `LDPRT (local, deformable PRT): ${lobes} zonal lobe${lobes > 1 ? "s" : ""} per vertex in the vertex's own frame, so the shading follows the mesh as it ${skinned ? "bends" : "moves"}: ` +
      "the skinned animation is relit every frame with no re-bake.",
      duration > 0
        ? `Animation: play / pause (Space) and the time slider scrub the ${duration.toFixed(2)} s loop; ?time=T opens paused at T.`
        : "Animation: this file is static (no skin), the time slider is off.",
      "Self-shadow (the transfer set, L, ?selfShadow=rasterize): the lobes keep the rest pose's shadows; " +
      "\"rasterised\" rebuilds each pose's own on the GPU, every triangle within the bake's max distance (?rasterRadius=R) " +
      "rasterised into each vertex's hemisphere (Kautz, Lehtinen & Aila 2004), as prtkit animate --self-shadow rasterize.",
      "Drag: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map · double-click: reset the view.",
      "Environment: the bundled maps, or drop an .hdr / .exr map on the page (or open map…).",
    ],
    keys: [
      { keys: "Space", what: "play / pause the animation", match: [" "], run: togglePlay },
      { keys: "L", what: "self-shadow: lobes / rasterised", match: ["l", "L"], run: toggleShadow },
    ],
  });

  const api: ViewerApi & {
    setTime(t: number): Promise<number>; play(on: boolean): Promise<number>; setSelfShadow(mode: string): Promise<number>;
    radiance(): number[]; rasterTiming(frames: number): Promise<{ ms: number[]; pairs: number; stages: Record<string, number> }>;
  } = {
    setLightRotation(yaw, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); return frames.next(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(s) {
      if (s !== info.mode && s !== RASTER_SET) throw new ViewerError("Unknown transfer set", `${s}: ${name} holds ${info.mode} (or ${RASTER_SET})`);
      return api.setSelfShadow(s === RASTER_SET ? "rasterize" : "lobes");
    },
    /** Shade with the lobes or the rasterised self-shadow ("lobes" | "rasterize"). */
    setSelfShadow(mode) {
      if (!(SELF_SHADOW as readonly string[]).includes(mode)) return Promise.reject(new ViewerError("Bad self-shadow", `${mode}: expected lobes or rasterize`));
      if (mode === "rasterize") {
        try {
          rasterizer(); // a file too large for it fails here, with the lobes still shown
        } catch (e) {
          panel.setSelect.value = info.mode;
          return Promise.reject(e);
        }
      }
      state.selfShadow = mode as SelfShadow;
      panel.setSelect.value = mode === "rasterize" ? RASTER_SET : info.mode;
      updateInfo();
      return frames.next();
    },
    /** The rasterised radiance per vertex of the last frame drawn (linear, V x 3; [] with the lobes). */
    radiance: () => (state.selfShadow === "rasterize" && raster ? Array.from(raster.readRadiance()) : []),
    /** Milliseconds of `n` updates and shades of the current pose, each waited for by a read-back, and one split by stage. */
    async rasterTiming(n) {
      const r = rasterizer(), R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
      const L = light ? rotateSH(light.coeffs, 3, R) : new Float64Array(3 * order * order);
      const ms: number[] = [];
      for (let i = 0; i < n; i++) {
        const t0 = performance.now();
        r.update();
        r.shade(L);
        r.readRadiance();
        ms.push(performance.now() - t0);
      }
      const stages = r.profile(L);
      shaded.time = NaN;
      return { ms, pairs: r.pairs(), stages };
    },
    async setEnvironment(value) {
      state.source = await switchEnvironment(panel, value, async (v) => { light = await loadSource(v); panel.envLoaded(light.envTexture, light.coeffs); });
      updateInfo();
      return frames.next();
    },
    setCamera(yaw, pitch, dist) { view.place(yaw, pitch, dist ?? null); controls.update(); return frames.next(); },
    /** Pause at t seconds (clamped to the loop). */
    setTime(t) {
      state.playing = false;
      state.time = Math.max(0, Math.min(duration, t));
      showTime(state.time, false);
      return frames.next();
    },
    play(on) { state.playing = on && duration > 0; last = performance.now(); showTime(state.time, state.playing); return frames.next(); },
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: state.selfShadow === "rasterize" ? RASTER_SET : info.mode, sets: [info.mode, RASTER_SET], source: state.source, basis: "ldprt", order, channels, lobes,
      selfShadow: state.selfShadow, rasterRadius: radius, rasterPairs: raster ? raster.pairs() : 0, rasterMs: state.rasterMs,
      joints: skinned ? J : 0, time: state.time, duration, playing: state.playing, vertices: V,
      camera: camera.position.toArray(), target: centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  if (asked === "rasterize") rasterizer(); // ?selfShadow=rasterize: its errors before the page is ready
  light = await loadSource(initial);
  panel.envLoaded(light.envTexture, light.coeffs);
  controls.update();
  updateInfo();
  syncUi();
  showTime(state.time, state.playing);
  resize();
  frames.start();
}
