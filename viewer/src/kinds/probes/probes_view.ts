// The page of a probe grid (docs/probes.md, "Viewer"): the .glb of `prtkit bake SCENE --probes ... -o
// probes.glb` (or `prtkit view PROBES --scene MESH`, which adds the scene's mesh).  Per light change the
// probes are relit on the CPU, M . L per probe (probes.js), then the scene's vertices, each probe's small
// sphere (its own irradiance: the grid shows the light) and a draggable ball are shaded as
// prtkit.kinds.probes.object_radiance shades a dynamic object: leak-aware trilinear interpolation, then
// albedo E / pi.  The ball is re-shaded every time it moves (a drag on the floor plane, dynamic_drag.ts).
// Drawn by vertex_color.vert + prt.frag, as prtkit.runtimes.gl.ColorMesh.
import * as THREE from "three";
import { orbitCamera } from "../../core/camera";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { lightSourceLoader, lightSources, type LightData } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { $, fpsMeter } from "../../core/ui";
import {
  backdrop, boundingSphere, frameDrawn, type PageContext, switchEnvironment, updateBackdrop, vertexColorMaterial, wireInput,
} from "../../core/view_common";
import { eulerYXZ, rotateSH } from "../../math/sh_rotation.js";
import { attachObjectDrag } from "../dynamic/dynamic_drag";
import { PROBE_ALBEDO, probeIrradiance, probeSelfIrradiance, relightProbes, type ProbeGrid } from "./probes.js";

/** A drawn mesh: world positions and radiance per vertex (vertex_color.vert's aPosition, aColor). */
function colourMesh(positions: Float32Array, indices: ArrayLike<number> | null, material: THREE.Material): THREE.Mesh {
  const g = new THREE.BufferGeometry();
  g.setAttribute("aPosition", new THREE.BufferAttribute(positions, 3));
  g.setAttribute("aColor", new THREE.BufferAttribute(new Float32Array(positions.length), 3).setUsage(THREE.DynamicDrawUsage));
  // Always indexed: three.js takes a non-indexed draw's count from `position`, which these meshes lack.
  g.setIndex(new THREE.BufferAttribute(indices ? new Uint32Array(indices) : Uint32Array.from({ length: positions.length / 3 }, (_, i) => i), 1));
  const mesh = new THREE.Mesh(g, material);
  mesh.frustumCulled = false;
  return mesh;
}

/** Radiance albedo E / pi into a mesh's aColor. */
function setRadiance(mesh: THREE.Mesh, E: Float64Array): void {
  const a = mesh.geometry.getAttribute("aColor") as THREE.BufferAttribute;
  const c = a.array as Float32Array;
  for (let i = 0; i < c.length; i++) c[i] = (PROBE_ALBEDO * E[i]) / Math.PI;
  a.needsUpdate = true;
}

export async function startProbesViewer({ params, panel, canvas, renderer, environments }: PageContext, grid: ProbeGrid): Promise<void> {
  const { order, name, probes: P } = grid;
  const [lo, hi] = grid.bounds;
  const cell = Math.min(...[0, 1, 2].map((a) => (hi[a] - lo[a]) / grid.counts[a]).filter((c) => c > 0), Infinity);
  const { material, common } = vertexColorMaterial();
  const scene = new THREE.Scene();
  const bg = backdrop();
  scene.add(bg.mesh);

  // The scene's mesh, if the file carries one; its lowest point is the floor the ball is dragged on.
  const room = grid.scene ? colourMesh(new Float32Array(grid.scene.positions), grid.scene.indices, material) : null;
  if (room) scene.add(room);
  const visit = (each: (x: number, y: number, z: number) => void) => {
    for (let i = 0; i < 3 * P; i += 3) each(grid.positions[i], grid.positions[i + 1], grid.positions[i + 2]);
    each(lo[0], lo[1], lo[2]); each(hi[0], hi[1], hi[2]);
    const s = grid.scene?.positions;
    if (s) for (let i = 0; i < s.length; i += 3) each(s[i], s[i + 1], s[i + 2]);
  };
  const sphere = boundingSphere(visit, 1e-24);
  let floorY = lo[1];
  if (grid.scene) { floorY = Infinity; visit((_x, y) => { floorY = Math.min(floorY, y); }); }
  const view = orbitCamera(canvas, sphere, params);
  const { camera, controls } = view;

  // One small sphere per probe, merged into one mesh, each shaded by its own probe alone.
  const unit = new THREE.IcosahedronGeometry(1, 2);
  const unitN = unit.getAttribute("position").array as Float32Array; // unit positions = normals
  const per = unitN.length, dot = Number.isFinite(cell) ? 0.12 * cell : 0.02 * sphere.radius;
  const dotPositions = new Float32Array(P * per);
  for (let p = 0; p < P; p++) for (let i = 0; i < per; i++) dotPositions[p * per + i] = grid.positions[3 * p + (i % 3)] + dot * unitN[i];
  const dots = colourMesh(dotPositions, null, material);
  scene.add(dots);

  // The ball: unit icosphere scaled to a tenth of the scene's radius (prtkit render --probes' default),
  // at the grid's centre.  `position` is the local sphere (for picking), aPosition the world one (drawn).
  const ballR = sphere.radius / 10;
  const ballGeom = new THREE.IcosahedronGeometry(1, 4);
  const ballN = ballGeom.getAttribute("position").array as Float32Array;
  const ballWorld = new Float32Array(ballN.length);
  ballGeom.setAttribute("position", new THREE.BufferAttribute(ballN.map((v) => v * ballR), 3));
  ballGeom.setAttribute("aPosition", new THREE.BufferAttribute(ballWorld, 3).setUsage(THREE.DynamicDrawUsage));
  ballGeom.setAttribute("aColor", new THREE.BufferAttribute(new Float32Array(ballN.length), 3).setUsage(THREE.DynamicDrawUsage));
  const ball = new THREE.Mesh(ballGeom, material);
  ball.frustumCulled = false;
  ball.position.set((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2);
  scene.add(ball);

  const { sources, initial } = lightSources(params, environments);
  panel.fill(panel.envSelect, sources, initial);
  panel.fill(panel.setSelect, [{ value: "probes", label: `probe grid · ${P} probes` }], "probes");
  const loadSource = lightSourceLoader(order);
  const state = { rot: [...params.rot] as [number, number, number], exposure: params.exposure, source: initial, showBackground: true, spheres: true };
  let light: LightData | null = null;
  let incident: Float64Array = new Float64Array(P * order * order * 3), rotated: number[] = [];
  let ballE: Float64Array = new Float64Array(ballN.length), relightMs = 0, ballMs = 0;
  const invalid = grid.valid.reduce((n, v) => n + (v ? 0 : 1), 0);
  const updateInfo = () => panel.info(
    `${name}: ${grid.counts.join(" × ")} probes (${invalid} invalid) · order ${order} · ` +
    `${grid.scene ? `scene ${grid.scene.positions.length / 3} vertices` : "no scene mesh (prtkit view --scene MESH)"}${light?.note ?? ""}`,
  );
  const syncUi = () => panel.sync(state.exposure, state.rot);

  // The ball: moved, then shaded at its world vertices (probeIrradiance: the 8 probes around each).
  const shadeBall = () => {
    const t0 = performance.now();
    const c = ball.position;
    for (let i = 0; i < ballN.length; i += 3) {
      ballWorld[i] = c.x + ballR * ballN[i]; ballWorld[i + 1] = c.y + ballR * ballN[i + 1]; ballWorld[i + 2] = c.z + ballR * ballN[i + 2];
    }
    ballE = probeIrradiance(grid, incident, ballWorld, ballN);
    setRadiance(ball, ballE);
    (ballGeom.getAttribute("aPosition") as THREE.BufferAttribute).needsUpdate = true;
    ballMs = performance.now() - t0;
  };
  // A new light or rotation: relight the probes, then everything they shade.
  const relight = () => {
    if (!light) return;
    const t0 = performance.now();
    rotated = Array.from(rotateSH(light.coeffs, 3, eulerYXZ(state.rot[0], state.rot[1], state.rot[2])));
    incident = relightProbes(grid, rotated, incident);
    const E = new Float64Array(P * per);
    for (let p = 0; p < P; p++) {
      if (grid.valid[p]) probeSelfIrradiance(grid, incident, p, unitN, E.subarray(p * per, (p + 1) * per));
      else for (let i = 0; i < per; i += 3) E[p * per + i] = Math.PI; // invalid probes: red (no weight in shading)
    }
    setRadiance(dots, E);
    if (room && grid.scene) setRadiance(room, probeIrradiance(grid, incident, grid.scene.positions, grid.scene.normals));
    relightMs = performance.now() - t0;
    shadeBall();
    frames.request();
  };

  const fps = fpsMeter(panel, params.loop);
  const frames = frameScheduler(renderer, params.loop, render);
  function render(): void {
    const t0 = performance.now();
    const vp = view.update();
    common.uViewProj.value.copy(vp);
    const scale = Math.pow(2, state.exposure);
    common.uExposureScale.value = scale;
    dots.visible = state.spheres;
    updateBackdrop(renderer, bg, params, state.showBackground, vp, camera.position, eulerYXZ(state.rot[0], state.rot[1], state.rot[2]), scale, light?.envTexture ?? null);
    renderer.render(scene, camera);
    const drawMs = performance.now() - t0;
    frameDrawn(frames);
    fps(drawMs);
    panel.relight(`relight ${relightMs.toFixed(1)} ms (${P} probes, M·L) · ball ${ballMs.toFixed(1)} ms (${ballN.length / 3} vertices × 8 probes)`);
  }

  // The probe-sphere toggle, in the panel.
  const label = document.createElement("label");
  label.className = "check";
  const box = Object.assign(document.createElement("input"), { type: "checkbox", id: "probe-spheres", checked: true });
  label.append(box, " probe spheres");
  $("info").before(label);
  const setSpheres = (on: boolean) => { state.spheres = on; box.checked = on; frames.request(); };
  box.addEventListener("change", () => setSpheres(box.checked));

  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: relight, setEnvironment: (v) => api.setEnvironment(v),
    help: [
      `Probe grid: ${P} volume PRT probes (${grid.counts.join(" × ")}), each a transfer matrix relit live (M·L per probe) whenever the light turns.`,
      "Each small sphere is one probe shaded by its own irradiance, so the grid shows the light in the volume (red: an invalid probe, inside geometry, given no weight). P toggles them.",
      "Drag the ball to move it on the floor plane (alt+drag: up and down): it is lit by the 8 probes around it, with the leak test against walls, as prtkit render --probes lights an object." +
      (grid.scene ? " The scene is lit by the probes too (not by a surface bake)." : ""),
      "Drag elsewhere: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map · double-click: reset the view.",
    ],
    keys: [{ keys: "P", what: "show / hide the probe spheres", match: ["p", "P"], run: () => setSpheres(!state.spheres) }],
  });
  const centre = sphere.centre;
  attachObjectDrag({
    canvas, camera, objects: [ball], floorY, controls, centre, reach: 20 * sphere.radius,
    depthBelow: () => ballR,
    move(_o, p) { ball.position.copy(p); ball.updateMatrixWorld(true); shadeBall(); frames.request(); },
  });

  const api: ViewerApi & Record<string, unknown> = {
    setLightRotation(yaw, pitch = 0, roll = 0) { state.rot = [yaw, pitch, roll]; syncUi(); relight(); return frames.next(); },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) { state.exposure = ev; syncUi(); return frames.next(); },
    async setSet(s) {
      if (s !== "probes") throw new ViewerError("Unknown transfer set", `${s}: ${name} is a probe grid`);
      return frames.next();
    },
    async setEnvironment(value) {
      state.source = await switchEnvironment(panel, value, async (v) => { light = await loadSource(v); panel.envLoaded(light.envTexture, light.coeffs); });
      updateInfo();
      relight();
      return frames.next();
    },
    setCamera(yaw, pitch, dist) { view.place(yaw, pitch, dist ?? null); controls.update(); return frames.next(); },
    /** Show or hide the probe spheres (the panel's checkbox, key P). */
    setSpheres(on: boolean) { setSpheres(on); return frames.next(); },
    /** Move the ball's centre to world `xyz`, as a drag does, and shade it. */
    moveBall(xyz: [number, number, number]) { ball.position.set(...xyz); ball.updateMatrixWorld(true); shadeBall(); return frames.next(); },
    /** Where the ball's centre is on the canvas, in CSS pixels from its top left (to drag it in a test). */
    ballOnScreen() {
      view.update();
      const p = ball.position.clone().project(camera), r = canvas.getBoundingClientRect();
      return [r.left + ((p.x + 1) / 2) * r.width, r.top + ((1 - p.y) / 2) * r.height];
    },
    /** The ball as last shaded: world positions, unit normals, irradiance E per vertex, the rotated light (n^2 x 3). */
    ball: () => ({ positions: Array.from(ballWorld), normals: Array.from(ballN), irradiance: Array.from(ballE), light: rotated, centre: ball.position.toArray(), radius: ballR }),
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure, set: "probes", sets: ["probes"],
      source: state.source, basis: "probes", order, probes: P, counts: [...grid.counts], invalid, spheres: state.spheres && dots.visible,
      scene: grid.scene ? grid.scene.positions.length / 3 : 0, ball: ball.position.toArray(), camera: camera.position.toArray(),
      target: centre.toArray(), canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  light = await loadSource(initial);
  panel.envLoaded(light.envTexture, light.coeffs);
  controls.update();
  updateInfo();
  syncUi();
  resize();
  relight();
  frames.start();
}
