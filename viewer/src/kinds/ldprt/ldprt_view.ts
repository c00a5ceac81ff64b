// The page for an LDPRT bake (docs/viewer.md, "LDPRT bakes"; Sloan, Luna & Snyder 2005): the .glb's
// skinned mesh and animation from three.js's GLTFLoader (SkinnedMesh, Skeleton, AnimationMixer), drawn
// with the shared prt_ldprt.vert + prt.frag, which skin the normal and tangent, turn each zonal lobe with
// the vertex's frame and dot it with the rotated SH light, fed as prtkit.render.ldprt_gl.LdprtGpuMesh
// feeds them.  The joint matrices come from three's skeleton (bone.matrixWorld * boneInverse, the glTF
// world(joint, t) * inverse bind of prtkit.render.ldprt_gl.joint_matrices) every frame.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { orbitCamera } from "../../core/camera";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { lightSourceLoader, lightSources, type LightData } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { shaderSource } from "../../core/shaders";
import { indexTexture } from "../../core/textures";
import { fpsMeter } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, startTime, switchEnvironment, timeControls, updateBackdrop, wireInput,
} from "../../core/view_common";
import { eulerYXZ, rotateSH } from "../../math/sh_rotation.js";
import { lobeTexels, packLight, type LdprtFile } from "./ldprt.js";

/** Poses over one loop that the camera frames (prtkit render's default --frames: a still at --time T matches). */
const FRAMING_POSES = 48;
/** Joints prt_ldprt.vert takes (prtkit.render.ldprt_gl.MAX_JOINTS). */
const MAX_JOINTS = 64;

export async function startLdprtViewer({ params, panel, canvas, renderer, environments }: PageContext, file: LdprtFile): Promise<void> {
  const { info, name } = file;
  const { order, lobes, channels } = info;
  const quads = Math.ceil((order * order) / 4);
  const gltf = await new GLTFLoader().parseAsync(file.buf, "").catch((e: unknown) => {
    throw new ViewerError(`${name} is not a readable glTF file`, e instanceof Error ? e.message : String(e));
  });
  let found: THREE.Mesh | null = null;
  gltf.scene.traverse((o) => { if (!found && (o as THREE.Mesh).isMesh) found = o as THREE.Mesh; });
  if (!found) throw new ViewerError("Unusable prtkit metadata", `${name}: no mesh`);
  const mesh: THREE.Mesh = found;
  const geometry = mesh.geometry;
  const skinned = (mesh as THREE.SkinnedMesh).isSkinnedMesh ? (mesh as THREE.SkinnedMesh) : null;
  const V = geometry.getAttribute("position").count;
  for (const a of ["position", "normal", "tangent"]) {
    if (!geometry.getAttribute(a)) throw new ViewerError("Unusable prtkit metadata", `${name}: the LDPRT mesh has no ${a.toUpperCase()}`);
  }
  if (!geometry.index) throw new ViewerError("Unusable prtkit metadata", `${name}: the mesh has no indices`);

  // Attributes under prt_ldprt.vert's names (the static mesh: joint 0 = identity, weight 1, as LdprtGpuMesh).
  const J = skinned ? skinned.skeleton.bones.length : 1;
  if (J < 1 || J > MAX_JOINTS) throw new ViewerError("Unusable prtkit metadata", `${name}: ${J} joints (the shader takes 1..${MAX_JOINTS})`);
  geometry.setAttribute("aPosition", geometry.getAttribute("position"));
  geometry.setAttribute("aNormal", geometry.getAttribute("normal"));
  geometry.setAttribute("aTangent", geometry.getAttribute("tangent"));
  if (skinned) {
    geometry.setAttribute("aJoints", geometry.getAttribute("skinIndex"));
    geometry.setAttribute("aWeights", geometry.getAttribute("skinWeight"));
  } else {
    const w = new Float32Array(4 * V);
    for (let v = 0; v < V; v++) w[4 * v] = 1;
    geometry.setAttribute("aJoints", new THREE.BufferAttribute(new Float32Array(4 * V), 4));
    geometry.setAttribute("aWeights", new THREE.BufferAttribute(w, 4));
  }
  const maxTex = renderer.getContext().getParameter(renderer.getContext().MAX_TEXTURE_SIZE) as number;
  const lobeTex = indexTexture(lobeTexels(info, V, (n) => geometry.getAttribute(n) as never, name), maxTex, `the lobes of ${V} vertices`);

  const lightUniform = new Float32Array(3 * quads * 4);
  const joints = new Float32Array(16 * J);
  const defines = { PRT_ORDER: order, PRT_QUADS: quads, PRT_CHANNELS: channels, LDPRT_LOBES: lobes, LDPRT_CHUNKS: Math.ceil(order / 4), LDPRT_JOINTS: J };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("prt_ldprt.vert", defines),
    fragmentShader: shaderSource("prt.frag", defines),
    uniforms: {
      uViewProj: { value: new THREE.Matrix4() },
      uJoints: { value: joints },
      uLobes: { value: lobeTex.tex },
      uTexWidth: { value: lobeTex.width },
      uLight: { value: lightUniform },
      uExposureScale: { value: 1 },
      uOutputLinear: { value: 0 },
    },
    side: THREE.DoubleSide, // prtkit render draws without face culling
  });
  mesh.material = material;
  mesh.frustumCulled = false; // the shader skins: three's bounds are the rest pose's

  // The animation: the first clip, looped, driven by the page's clock (or set by the slider / API).
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const clip = skinned ? gltf.animations[0] : undefined;
  if (clip) mixer.clipAction(clip).play();
  const duration = clip ? clip.duration : 0;
  const pose = (t: number) => {
    if (clip) mixer.setTime(t);
    gltf.scene.updateMatrixWorld(true);
    if (skinned) {
      skinned.skeleton.update(); // boneMatrices[j] = bone.matrixWorld * boneInverse[j]
      joints.set((skinned.skeleton.boneMatrices as Float32Array).subarray(0, 16 * J));
    } else {
      joints.set(new THREE.Matrix4().elements);
    }
  };

  // Bounding sphere of every pose of the loop at once (prtkit render frames the same poses, so the camera
  // holds still while the mesh moves): box centre and farthest vertex, as prtkit.render.camera.bounding_sphere.
  const P = geometry.getAttribute("position"), JI = geometry.getAttribute("aJoints"), WT = geometry.getAttribute("aWeights");
  const posed: Float32Array[] = [];
  for (let f = 0; f < (clip ? FRAMING_POSES : 1); f++) {
    pose((duration * f) / FRAMING_POSES);
    const q = new Float32Array(3 * V);
    for (let v = 0; v < V; v++) {
      const x = P.getX(v), y = P.getY(v), z = P.getZ(v);
      for (let k = 0; k < 4; k++) {
        const w = WT.getComponent(v, k);
        if (w === 0) continue;
        const m = 16 * JI.getComponent(v, k);
        q[3 * v] += w * (joints[m] * x + joints[m + 4] * y + joints[m + 8] * z + joints[m + 12]);
        q[3 * v + 1] += w * (joints[m + 1] * x + joints[m + 5] * y + joints[m + 9] * z + joints[m + 13]);
        q[3 * v + 2] += w * (joints[m + 2] * x + joints[m + 6] * y + joints[m + 10] * z + joints[m + 14]);
      }
    }
    posed.push(q);
  }
  const sphere = boundingSphere((each) => { for (const q of posed) for (let i = 0; i < q.length; i += 3) each(q[i], q[i + 1], q[i + 2]); });
  const { centre } = sphere;
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const bg = backdrop();
  const scene = new THREE.Scene();
  scene.add(bg.mesh, gltf.scene);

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
