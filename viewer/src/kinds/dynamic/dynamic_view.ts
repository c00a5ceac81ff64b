// The page for a dynamic scene (docs/viewer.md, "Dynamic scenes"; docs/dynamic.md): the .glb of
// `prtkit animate SCENE -o OUT.glb`, its node animation played by three.js's AnimationMixer, and every
// frame shaded LIVE from the current node transforms in a Web Worker (dynamic_worker.js, a port of
// prtkit.bakes.scene.shade_frame --method ol: the other objects' sphere sets as blockers by SH
// exponentiation, Ren et al. 2006).  Dragging a blocker or a light's marker on the floor plane
// (dynamic_drag.ts) pauses the animation and re-shades through the same path.  Drawn by vertex_color.vert + prt.frag, as prtkit.render.ColorMesh.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { orbitCamera } from "../../core/camera";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { lightSourceLoader, lightSources, type LightData } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { fpsMeter, reportError } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, startTime, switchEnvironment, timeControls, updateBackdrop, vertexColorMaterial,
  wireInput,
} from "../../core/view_common";
import { eulerYXZ, rotateSH } from "../../math/sh_rotation.js";
import { rigidParts, type DynamicFile, type ShadeObject } from "./dynamic.js";
import { attachObjectDrag } from "./dynamic_drag";
import { fieldCoefficients } from "./dynamic_fields.js";
import { sourceCoefficients } from "./dynamic_sources.js";
import { lightMarkers } from "./dynamic_lights";
import { waveletPage, type WaveletFrame } from "./dynamic_wavelet_page";

const FRAMING_POSES = 24;

/** A vertex attribute's values item after item: `.array` is the whole buffer view where the file interleaves its
 * attributes (glTF-Transform writes them so), which read as positions would shade the wrong points. */
function attributeValues(a: THREE.BufferAttribute | THREE.InterleavedBufferAttribute, size: number): Float32Array {
  const out = new Float32Array(a.count * size);
  for (let v = 0; v < a.count; v++) for (let c = 0; c < size; c++) out[size * v + c] = a.getComponent(v, c);
  return out;
}

interface FrameResult extends Partial<WaveletFrame> { type: string; id: number; ms: number; radiance: Float32Array; positions: Float32Array; message?: string; gpuMs?: number }

export async function startDynamicViewer({ params, panel, canvas, renderer, environments }: PageContext, file: DynamicFile): Promise<void> {
  const { info, name } = file;
  const order = info.order, n2 = order * order;
  const gltf = await new GLTFLoader().parseAsync(file.buf, "").catch((e: unknown) => {
    throw new ViewerError(`${name} is not a readable glTF file`, e instanceof Error ? e.message : String(e));
  });
  const byNode = new Map<number, THREE.Mesh>();
  gltf.scene.traverse((o) => {
    const a = gltf.parser.associations.get(o);
    if ((o as THREE.Mesh).isMesh && a?.nodes !== undefined) byNode.set(a.nodes, o as THREE.Mesh);
  });
  // The scene's point / spot lights, posed by their (animated) nodes and shaded in the worker (dynamic.js);
  // the wavelet shadow fields shade a distant light only (prtkit animate refuses lights without --no-local-lights).
  if ((info as { method: string }).method === "wavelet_fields") info.lights = [];
  const lightNodes = (info.lights ?? []).map((l) => {
    let found: THREE.Object3D | null = null;
    gltf.scene.traverse((o) => { if (!found && gltf.parser.associations.get(o)?.nodes === l.node) found = o; });
    if (!found) throw new ViewerError("Unusable prtkit metadata", `${name}: light node ${l.node} is not in the scene`);
    return found as THREE.Object3D;
  });

  // Per object: the bake's data for the worker, a drawn copy (world positions and radiance per frame).
  const shade: ShadeObject[] = [], nodes: THREE.Mesh[] = [], drawn: THREE.BufferGeometry[] = [], draggable: THREE.Object3D[] = [];
  const normals: Float32Array[] = []; // the wavelet fields' horizon culls (method wavelet_fields)
  let vertices = 0, spheres = 0;
  for (const o of info.objects) {
    const node = byNode.get(o.node);
    if (!node) throw new ViewerError("Unusable prtkit metadata", `${name}: node ${o.node} has no mesh`);
    const m = info.meshes[o.mesh];
    const g = node.geometry;
    const P = g.getAttribute("position");
    if (!P || P.count !== m.vertices || !g.index) throw new ViewerError("Unusable prtkit metadata", `${name}: node ${o.node}: expected ${m.vertices} indexed vertices`);
    const V = P.count, stride = 4 * Math.ceil((info.channels * n2) / 4);
    const T = new Float32Array(V * stride);
    for (let j = 0; j < stride / 4; j++) {
      const a = g.getAttribute(`_prt${j}`) ?? g.getAttribute(`_PRT${j}`);
      if (!a) throw new ViewerError("Unusable prtkit metadata", `${name}: node ${o.node}: no _PRT${j} attribute`);
      for (let v = 0; v < V; v++) for (let c = 0; c < 4; c++) T[v * stride + 4 * j + c] = a.getComponent(v, c);
    }
    const nrm = g.getAttribute("normal");
    normals.push(nrm ? attributeValues(nrm, 3) : new Float32Array(3 * V));
    const alb = m.albedo ? (g.getAttribute("_albedo") ?? g.getAttribute("_ALBEDO")) : null;
    if (m.albedo && !alb) throw new ViewerError("Unusable prtkit metadata", `${name}: node ${o.node}: no _ALBEDO attribute`);
    // A lamp's glow and own light (three.js lower-cases custom attribute names).
    const own = m.selfLight ? (g.getAttribute("_selflight") ?? g.getAttribute("_selfLight") ?? g.getAttribute("_SELFLIGHT")) : null;
    if (m.selfLight && !own) throw new ViewerError("Unusable prtkit metadata", `${name}: node ${o.node}: no _selfLight attribute`);
    shade.push({
      positions: attributeValues(P, 3), transfer: T, stride,
      albedo: alb ? attributeValues(alb, 3) : null,
      centers: new Float64Array(m.centers), radii: new Float64Array(m.radii),
      selfLight: own ? attributeValues(own, 3) : null,
    });
    const d = new THREE.BufferGeometry();
    d.setAttribute("aPosition", new THREE.BufferAttribute(new Float32Array(3 * V), 3).setUsage(THREE.DynamicDrawUsage));
    d.setAttribute("aColor", new THREE.BufferAttribute(new Float32Array(3 * V), 3).setUsage(THREE.DynamicDrawUsage));
    d.setIndex(g.index);
    drawn.push(d);
    nodes.push(node);
    if (m.radii.length || Math.max(m.source ?? -1, (m as { lamp?: number }).lamp ?? -1) >= 0 || (m.field ?? -1) >= 0) draggable.push(node); // blockers and lamps; a floor keeps the drag for the camera
    vertices += V;
    spheres += m.radii.length;
  }

  // The animation: every clip, looped, driven by the page's clock (or set by the slider / API).
  const mixer = new THREE.AnimationMixer(gltf.scene);
  // Played once and clamped: the page loops the time itself, so t = duration is the last key (as prtkit animate).
  for (const clip of gltf.animations) mixer.clipAction(clip).setLoop(THREE.LoopOnce, 1).play().clampWhenFinished = true;
  const duration = Math.max(0, ...gltf.animations.map((c) => c.duration));
  const pose = (t: number) => {
    mixer.setTime(t);
    gltf.scene.updateMatrixWorld(true);
  };
  const poses = () => nodes.map((n) => rigidParts(n.matrixWorld.elements));

  // Bounding sphere of the loop's poses (box centre, farthest vertex), so the camera holds still.
  const overPoses = (each: (x: number, y: number, z: number) => void) => {
    const p = new THREE.Vector3();
    for (let f = 0; f < (duration > 0 ? FRAMING_POSES : 1); f++) {
      pose((duration * f) / FRAMING_POSES);
      nodes.forEach((n, o) => {
        const P = shade[o].positions;
        for (let i = 0; i < P.length; i += 3) {
          p.set(P[i], P[i + 1], P[i + 2]).applyMatrix4(n.matrixWorld);
          each(p.x, p.y, p.z);
        }
      });
    }
  };
  const sphere = boundingSphere(overPoses, 1e-24);
  let floorY = Infinity; // the scene's lowest point over the loop: a drag keeps objects above it
  overPoses((_x, y) => { floorY = Math.min(floorY, y); });
  const { centre } = sphere;
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  const { material, common } = vertexColorMaterial();
  const bg = backdrop();
  const scene = new THREE.Scene();
  scene.add(bg.mesh);
  for (const d of drawn) {
    const mesh = new THREE.Mesh(d, material);
    mesh.frustumCulled = false; // positions are rewritten every frame
    scene.add(mesh);
  }
  const lamps = lightMarkers(info.lights ?? [], lightNodes, 0.03 * sphere.radius);
  for (const m of lamps.markers) { scene.add(m); draggable.push(m); } // dragged like a blocker, moving the light node

  const { sources, initial } = lightSources(params, environments);
  panel.fill(panel.envSelect, sources, initial);
  const withFields = info.method === "fields" || info.method === "wavelet_fields";
  // A lamp: an SH source field (`source`) or a wavelet one (`lamp`, method wavelet_fields).
  const lampCount = info.objects.filter((o) => { const m = info.meshes[o.mesh]; return Math.max(m.source ?? -1, (m as { lamp?: number }).lamp ?? -1) >= 0; }).length;
  // (glTF writers drop an empty list: a wavelet scene where nothing casts has no `fields`)
  const waveInfo = info as unknown as { method: string; wavelet?: { fields?: unknown[] } };
  const blockers = (waveInfo.wavelet ? `${waveInfo.wavelet.fields?.length ?? 0} wavelet shadow fields` : withFields ? `${info.fields?.length ?? 0} shadow fields` : `${spheres} spheres (OL)`) + (lampCount ? ` · ${lampCount} lamp${lampCount > 1 ? "s" : ""}` : "");
  panel.fill(panel.setSelect, [{ value: "dynamic", label: `dynamic · ${blockers}` }], "dynamic");
  let loadSource = lightSourceLoader(order);
  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, source: initial, showBackground: true, ...startTime(duration) };
  let light: LightData | null = null;
  const updateInfo = () => panel.info(
    `${name}: ${info.objects.length} objects · ${vertices} vertices · ${withFields ? blockers : `${spheres} blocker spheres`} · order ${order} · ` +
    `${duration > 0 ? `${duration.toFixed(2)} s loop` : "static"} · ${lightNodes.length} local lights${light?.note ?? ""}`,
  );
  const syncUi = () => panel.sync(state.exposure, state.rot);

  // The worker: the objects once, a frame per state change (at most one in flight).
  const worker = new Worker(new URL("./dynamic_worker.js", import.meta.url), { type: "module" });
  const [fieldCoeffs, sourceCoeffs] = (() => {
    try {
      return [withFields ? fieldCoefficients(file.buf, info.fields ?? []) : [], sourceCoefficients(file.buf, info.sources ?? [])];
    } catch (e) {
      throw new ViewerError("Unusable prtkit metadata", `${name}: ${e instanceof Error ? e.message : String(e)}`);
    }
  })();
  // Wavelet shadow fields: the worker makes each frame's plan, the GPU the texel loop (dynamic_wavelet_page.ts).
  const wave = waveInfo.method === "wavelet_fields"
    ? waveletPage(renderer, worker, file.buf, info, shade.map((o, i) => ({ positions: o.positions, normals: normals[i], albedo: o.albedo, selfLight: o.selfLight })), name)
    : null;
  if (wave) loadSource = wave.loadLight;
  else worker.postMessage({ type: "scene", objects: shade, info, vertices, fieldCoeffs, sourceCoeffs });
  let version = 0, applied = -1, inFlight = false;
  let last: FrameResult | null = null;
  const waiters: { v: number; resolve: () => void }[] = [];
  const frames = frameScheduler(renderer, params.loop, render);
  const send = () => {
    if (inFlight || !light) return;
    inFlight = true;
    lamps.follow();
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    if (wave) worker.postMessage({ type: "frame", id: version, poses: poses(), lightR: R });
    else worker.postMessage({ type: "frame", id: version, poses: poses(), lightMatrices: lightNodes.map((o) => Array.from(o.matrixWorld.elements)), light: rotateSH(light.coeffs, 3, R) });
  };
  const relight = () => { version++; send(); };
  worker.onmessage = (e: MessageEvent<FrameResult>) => {
    const m = e.data;
    inFlight = false;
    if (m.type === "error") { reportError(new ViewerError("Dynamic shading failed", m.message ?? "")); return; }
    if (wave) {
      try {
        Object.assign(m, wave.shade(m as FrameResult & WaveletFrame));
      } catch (err) {
        reportError(new ViewerError("Dynamic shading failed", err instanceof Error ? err.message : String(err)));
        return;
      }
    }
    let base = 0;
    for (const d of drawn) {
      const pa = d.getAttribute("aPosition") as THREE.BufferAttribute, ca = d.getAttribute("aColor") as THREE.BufferAttribute;
      (pa.array as Float32Array).set(m.positions.subarray(base, base + pa.array.length));
      (ca.array as Float32Array).set(m.radiance.subarray(base, base + ca.array.length));
      pa.needsUpdate = ca.needsUpdate = true;
      base += pa.array.length;
    }
    applied = m.id;
    last = m;
    if (applied < version) send(); // the state moved on while this frame was shaded
    frames.request();
  };
  worker.onerror = (e) => reportError(new ViewerError("The dynamic-scene worker failed", e.message));
  const untilShaded = () => new Promise<void>((resolve) => { waiters.push({ v: version, resolve }); });

  const fps = fpsMeter(panel, params.loop);
  let clock = performance.now();
  const showTime = timeControls(duration, () => { state.playing = !state.playing; clock = performance.now(); showTime(state.time, state.playing); frames.request(); },
    (t) => { state.playing = false; state.time = t; showTime(t, false); pose(t); relight(); });

  function render(): void {
    const now = performance.now();
    if (state.playing) {
      state.time = (state.time + (now - clock) / 1000) % duration;
      showTime(state.time, true);
      pose(state.time);
      relight();
    }
    clock = now;
    if (applied < 0) return;
    const t0 = performance.now();
    const vp = view.update();
    common.uViewProj.value.copy(vp);
    const scale = Math.pow(2, state.exposure);
    common.uExposureScale.value = scale;
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, R, scale, light?.envTexture ?? null);
    renderer.render(scene, camera);
    const drawMs = performance.now() - t0;
    frameDrawn(frames);
    for (const w of waiters.splice(0)) {
      if (w.v <= applied) w.resolve();
      else waiters.push(w);
    }
    fps(drawMs);
    if (last && wave) {
      const total = last.ms + (last.gpuMs ?? 0);
      panel.relight(`shade ${total.toFixed(1)} ms/frame: light cube ${last.cubeMs?.toFixed(1)} + plan ${last.planMs?.toFixed(1)} (worker) + GPU ${last.gpuMs?.toFixed(1)} ms (${vertices} vertices × ${blockers}) · ${(1000 / Math.max(total, drawMs, 1e-3)).toFixed(0)} Hz`);
    } else if (last) panel.relight(`shade ${last.ms.toFixed(1)} ms/frame (worker, ${vertices} vertices × ${withFields ? blockers : `${spheres} spheres`}) · ${(1000 / Math.max(last.ms, drawMs, 1e-3)).toFixed(0)} Hz`);
    if (state.playing && !params.loop) frames.request(); // on demand: keep playing
  }

  const togglePlay = () => { state.playing = !state.playing && duration > 0; clock = performance.now(); showTime(state.time, state.playing); frames.request(); };
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: relight, setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `Dynamic scene: ${info.objects.length} objects shaded live every frame (${wave ? `${blockers}: looked up, resampled and multiplied texel by texel on the GPU, the plan in a worker` : withFields ? `${blockers}: looked up, rotated and multiplied as SH, in a worker` : `SH exponentiation of ${spheres} blocker spheres, in a worker`}), so shadows follow whatever moves.`,
      `Drag a ball or object that casts shadows to move it on the floor plane${lamps.markers.length ? `; drag a lamp — the small dot in its light's colour (yellow for a warm lamp) — to move that light` : ""}; ` +
      "alt+drag moves it up and down. Objects stay above the floor; a drag pauses the animation.",
      "Drag elsewhere: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map · double-click: reset the view.",
      duration > 0 ? `Animation: play / pause (Space) and the time slider scrub the ${duration.toFixed(2)} s loop.` : "This scene is static (no animation).",
    ],
    keys: [{ keys: "Space", what: "play / pause the animation", match: [" "], run: togglePlay }],
  });
  // Dragging a blocker or a lamp marker on the floor plane (dynamic_drag.ts): left button only (right-drag
  // turns the light), the nearest draggable under the pointer.
  const worldOf = (o: THREE.Object3D) => new THREE.Vector3().setFromMatrixPosition(o.matrixWorld);
  const pickAt = attachObjectDrag({
    canvas, camera, objects: draggable, floorY, controls, centre, reach: 20 * sphere.radius,
    depthBelow(o) {
      const k = nodes.indexOf(o as THREE.Mesh);
      if (k < 0) return 0.03 * sphere.radius; // a marker: its radius
      const P = shade[k].positions, e = o.matrixWorld.elements;
      let lo = Infinity;
      for (let i = 0; i < P.length; i += 3) lo = Math.min(lo, e[1] * P[i] + e[5] * P[i + 1] + e[9] * P[i + 2] + e[13]);
      return worldOf(o).y - lo;
    },
    start() { state.playing = false; showTime(state.time, false); },
    move(o, p) {
      const i = lamps.markers.indexOf(o as THREE.Mesh);
      if (i >= 0) lamps.moveTo(i, p);
      else {
        o.parent?.updateMatrixWorld(true);
        o.position.copy(o.parent ? o.parent.worldToLocal(p.clone()) : p);
      }
      gltf.scene.updateMatrixWorld(true);
      relight();
    },
  });

  const afterShade = async () => { relight(); await untilShaded(); return frames.next(); };
  const api: ViewerApi & Record<string, unknown> = {
    setLightRotation(yaw, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); return afterShade(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(s) {
      if (s !== "dynamic") throw new ViewerError("Unknown transfer set", `${s}: ${name} is a dynamic scene`);
      return frames.next();
    },
    async setEnvironment(value) {
      state.source = await switchEnvironment(panel, value, async (v) => { light = await loadSource(v); panel.envLoaded(light.envTexture, light.coeffs); });
      updateInfo();
      return afterShade();
    },
    setCamera(yaw, pitch, dist) { view.place(yaw, pitch, dist ?? null); controls.update(); return frames.next(); },
    /** Pause at t seconds (clamped to the loop) and shade that pose. */
    setTime(t: number) {
      state.playing = false;
      state.time = Math.max(0, Math.min(duration, t));
      showTime(state.time, false);
      pose(state.time);
      return afterShade();
    },
    play(on: boolean) { state.playing = on && duration > 0; clock = performance.now(); showTime(state.time, state.playing); return frames.next(); },
    /** Move node `node` to `xyz` in its parent's frame, as a drag does (pauses the animation). */
    moveObject(node: number, xyz: [number, number, number]) {
      const o = byNode.get(node);
      if (!o) return Promise.reject(new ViewerError("Unknown node", `${node}: not a mesh node of ${name}`));
      state.playing = false;
      showTime(state.time, false);
      o.position.set(xyz[0], xyz[1], xyz[2]);
      gltf.scene.updateMatrixWorld(true);
      return afterShade();
    },
    /** Move local light `i` (info.lights order) to world `xyz`, as a drag of its marker does. */
    moveLight(i: number, xyz: [number, number, number]) {
      if (!lamps.markers[i]) return Promise.reject(new ViewerError("Unknown light", `${i}: ${name} has ${lamps.markers.length} local lights`));
      state.playing = false;
      showTime(state.time, false);
      lamps.moveTo(i, new THREE.Vector3(...xyz));
      gltf.scene.updateMatrixWorld(true);
      return afterShade();
    },
    /** The node (or light marker: "light N") a press at client (x, y) would drag, null for none. */
    pickAt(x: number, y: number) {
      const o = pickAt(x, y);
      if (!o) return null;
      const i = lamps.markers.indexOf(o as THREE.Mesh);
      return i >= 0 ? `light ${i}` : gltf.parser.associations.get(o)?.nodes ?? null;
    },
    /** Where node `node`'s origin is on the canvas, in CSS pixels from its top left (to drag it in a test). */
    screenOf(node: number) {
      const o: THREE.Object3D | undefined = byNode.get(node) ?? lightNodes[(info.lights ?? []).findIndex((l) => l.node === node)];
      if (!o) throw new ViewerError("Unknown node", `${node}: not a mesh node of ${name}`);
      view.update();
      const p = new THREE.Vector3().setFromMatrixPosition(o.matrixWorld).project(camera);
      const r = canvas.getBoundingClientRect();
      return [r.left + ((p.x + 1) / 2) * r.width, r.top + ((1 - p.y) / 2) * r.height];
    },
    /** The last shaded frame: radiance and world positions of every vertex in object (node) order. */
    radiance: () => ({ radiance: Array.from(last?.radiance ?? []), positions: Array.from(last?.positions ?? []), time: state.time }),
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure, set: "dynamic",
      sets: ["dynamic"], source: state.source, basis: "dynamic", order, channels: info.channels, objects: info.objects.length,
      spheres, vertices, lights: lamps.markers.map((m) => m.position.toArray()), time: state.time, duration, playing: state.playing, shadeMs: last?.ms ?? null,
      stages: last && wave ? { cube: last.cubeMs, plan: last.planMs, gpu: last.gpuMs } : null,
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
  pose(state.time);
  relight();
  frames.start();
}
