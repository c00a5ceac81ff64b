// The page for an LDPRT bake (docs/viewer.md, "LDPRT bakes"; Sloan, Luna & Snyder 2005): the .glb's
// skinned mesh and animation built by ldprt_scene.ts (three.js's GLTFLoader, prt_ldprt.vert + prt.frag;
// shared with the three.js module, viewer/lib), posed and relit every frame here.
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
import { buildLdprtScene } from "./ldprt_scene";

export async function startLdprtViewer({ params, panel, canvas, renderer, environments }: PageContext, file: LdprtFile): Promise<void> {
  const { info, name } = file;
  const { order, lobes, channels } = info;
  const maxTex = renderer.getContext().getParameter(renderer.getContext().MAX_TEXTURE_SIZE) as number;
  const ld = await buildLdprtScene(file, maxTex);
  const { material, lightUniform, skinned, duration, pose } = ld;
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
  panel.fill(panel.setSelect, [{ value: info.mode, label: `${info.mode} · LDPRT ${lobes} lobe${lobes > 1 ? "s" : ""}` }], info.mode);
  const loadSource = lightSourceLoader(order);
  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, source: initial, showBackground: true, ...startTime(duration) };
  let light: LightData | null = null;
  const fitErr = (info.meta.fit as { relative_rms?: number } | undefined)?.relative_rms;
  const updateInfo = () => panel.info(
    `${name}: ${V} vertices · order ${order} · ${channels} channel${channels > 1 ? "s" : ""} · LDPRT ${lobes} lobe${lobes > 1 ? "s" : ""}` +
    (typeof fitErr === "number" ? ` (fit ${(100 * fitErr).toFixed(2)} % RMS)` : "") +
    ` · ${skinned ? `${J} joints, ${duration.toFixed(2)} s loop` : "static"} · set ${info.mode}${light?.note ?? ""}`,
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
    material.uniforms.uViewProj.value.copy(vp);
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    packLight(rotateSH(light.coeffs, 3, R), order, lightUniform);
    const scale = Math.pow(2, state.exposure);
    material.uniforms.uExposureScale.value = scale;
    updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, R, scale, light.envTexture);
    renderer.render(scene, camera);
    const frameMs = performance.now() - t0;
    frameDrawn(frames);
    fps(frameMs);
    if (state.playing && !params.loop) frames.request(); // on demand: keep playing
  }

  const togglePlay = () => { if (duration > 0) void api.play(!state.playing); };
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: () => frames.request(), setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `LDPRT (local, deformable PRT): ${lobes} zonal lobe${lobes > 1 ? "s" : ""} per vertex in the vertex's own frame, so the shading follows the mesh as it ${skinned ? "bends" : "moves"}: ` +
      "the skinned animation is relit every frame with no re-bake.",
      duration > 0
        ? `Animation: play / pause (Space) and the time slider scrub the ${duration.toFixed(2)} s loop; ?time=T opens paused at T.`
        : "Animation: this file is static (no skin), the time slider is off.",
      "Drag: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map · double-click: reset the view.",
      "Environment: the bundled maps, or drop an .hdr / .exr map on the page (or open map…).",
    ],
    keys: [{ keys: "Space", what: "play / pause the animation", match: [" "], run: togglePlay }],
  });

  const api: ViewerApi & { setTime(t: number): Promise<number>; play(on: boolean): Promise<number> } = {
    setLightRotation(yaw, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); return frames.next(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(s) {
      if (s !== info.mode) throw new ViewerError("Unknown transfer set", `${s}: ${name} holds ${info.mode}`);
      return frames.next();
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
      set: info.mode, sets: [info.mode], source: state.source, basis: "ldprt", order, channels, lobes,
      joints: skinned ? J : 0, time: state.time, duration, playing: state.playing, vertices: V,
      camera: camera.position.toArray(), target: centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  light = await loadSource(initial);
  panel.envLoaded(light.envTexture, light.coeffs);
  controls.update();
  updateInfo();
  syncUi();
  showTime(state.time, state.playing);
  resize();
  frames.start();
}
