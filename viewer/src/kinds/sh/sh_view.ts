// The page of an SH bake (docs/viewer.md): diffuse (transfer vectors), glossy (transfer matrices,
// docs/glossy.md) or CPCA-compressed (docs/compression.md), and, with the texture kind's drawing
// (kinds/texture/texture_materials.ts), a texture-space bake.
// * The page rotates the SH light every frame with the Ivanic-Ruedenberg band rotation
//   (math/sh_rotation.js), never re-projecting it.
// * The GPU evaluates B = T . L per vertex (prt_diffuse.vert) or, for a glossy bake,
//   B = D sum (A_l/pi) (M L)_k y_k(n) + S sum a_l (M L)_k y_k(R) per vertex toward the camera's eye
//   (prt_glossy.vert), and draws the environment behind the mesh, with the same GLSL files as
//   `prtkit render` (src/prtkit/runtimes/glsl), fed the way prtkit's GL runtime feeds them (materials.ts).
// * A CPCA-compressed diffuse bake is drawn from its compressed form: per vertex a cluster and M weights
//   on the GPU, per frame the K * (M + 1) per-cluster light products computed here (math/cpca.js) and
//   uploaded; prt_cpca.vert does M multiply-adds per colour.
// Per frame: the rotated light and the camera to the materials, then the background and the PRT mesh.
import * as THREE from "three";
import { orbitCamera } from "../../core/camera";
import { ViewerError } from "../../core/errors.js";
import type { ViewerApi } from "../../core/hooks";
import { lightSourceLoader, lightSources, type LightData } from "../../core/loaders";
import { frameScheduler } from "../../core/renderer";
import { fpsMeter } from "../../core/ui";
import { backgroundMesh, clearToBackground, frameDrawn, type PageContext, wireInput } from "../../core/view_common";
import { eulerYXZ, rotateSH } from "../../math/sh_rotation.js";
import type { Bake } from "./bake_glb.js";
import { checkUniformBudget, createMaterials, prtMesh, type PrtMaterials } from "./materials";

/** How a bake's transfer is drawn: its materials and its mesh. */
export interface Drawing<B extends Bake> {
  materials(bake: B, maxTex: number): PrtMaterials;
  mesh(bake: B, material: THREE.Material): THREE.Mesh;
}

/** Per-vertex transfer from textures of the VEC4 attributes (dense) or the compressed form (materials.ts). */
export const VERTEX_DRAWING: Drawing<Bake> = { materials: createMaterials, mesh: prtMesh };

const SET_ORDER = ["unshadowed", "shadowed", "interreflected"];

/** The sets a bake offers, in the order unshadowed, shadowed, interreflected, then the rest. */
function setNamesOf(bake: Bake): string[] {
  const names = [...(bake.compressed ? [bake.meta.mode] : []), ...Object.keys(bake.sets)];
  return names.sort((a, b) => (SET_ORDER.indexOf(a) + 1 || 99) - (SET_ORDER.indexOf(b) + 1 || 99));
}

/** The page's help: what this bake is and what its controls do (texture bakes are drawn by this page too). */
function helpOf(bake: Bake, texture: boolean, sets: string[]): string[] {
  const what = texture
    ? `Texture-space PRT: the transfer is stored per texel of the mesh's UV atlas and shaded per pixel (order ${bake.order}), so shadows keep their detail between vertices.`
    : bake.glossy
      ? `Glossy PRT (${bake.glossy.lobe}:${bake.glossy.exponent}): per-vertex transfer matrices. The highlights are view-dependent: orbit the camera and they slide over the surface; turn the light to move them too.`
      : bake.compressed
        ? `CPCA-compressed diffuse PRT: ${bake.compressed.ct.clusters} clusters of ${bake.compressed.ct.pca} PCA vectors, drawn from the compressed form (per frame the cluster light products, per vertex M multiply-adds).`
        : `Diffuse PRT: each vertex's transfer vector dotted with the rotated SH light (order ${bake.order}); the light is rotated every frame, never re-projected.`;
  const setHelp = sets.length > 1
    ? `Transfer: the stored sets (${sets.join(", ")}); unshadowed ignores occlusion, shadowed adds self-shadowing, interreflected adds bounced light.`
    : `Transfer: this file holds only the ${sets[0]} set (bake with --store-all for unshadowed, shadowed and interreflected).`;
  return [
    what,
    "Drag: orbit · wheel: zoom · shift+drag or right-drag: turn the light and the map together · double-click: reset the view.",
    setHelp,
    "Environment: the bundled maps, or drop an .hdr / .exr map on the page (or open map…). Exposure: EV before the tone map; auto exposure picks it from each map's brightness.",
  ];
}

const fmtColour = (c: number[]) => (c[0] === c[1] && c[1] === c[2] ? `${c[0]}` : c.join(","));

/** The info line: file, source mesh, size, order, channels, material, set (and its compression), light note. */
function infoText(bake: Bake, set: string, compressedSet: boolean, lightNote: string): string {
  const { glossy, compressed } = bake;
  const src = bake.meta.meta?.source ? `${bake.meta.meta.source} · ` : "";
  const mat = glossy ? ` · glossy ${glossy.lobe}:${glossy.exponent} (D ${fmtColour(glossy.diffuse)}, S ${fmtColour(glossy.specular)})` : "";
  const cpca = compressedSet && compressed
    ? ` (compressed: CPCA K ${compressed.ct.clusters}, M ${compressed.ct.pca}, ${compressed.bits}-bit)` : "";
  return `${bake.name}: ${src}${bake.nVertices} vertices · order ${bake.order} · ${bake.channels} channel${bake.channels > 1 ? "s" : ""}${mat} · set ${set}${cpca}${lightNote}`;
}

/** Show `bake` drawn by `drawing` (VERTEX_DRAWING for a .glb of prtkit bake, the texture kind's for a texture bake). */
export async function startShViewer<B extends Bake>({ params, panel, canvas, renderer, environments }: PageContext, bake: B, drawing: Drawing<B>): Promise<void> {
  // Light sources: the given light JSON, the given/bundled environments.
  const { sources, initial: initialSource } = lightSources(params, environments);
  panel.fill(panel.envSelect, sources, initialSource);

  const gl = renderer.getContext();
  const maxTex = gl.getParameter(gl.MAX_TEXTURE_SIZE) as number;
  checkUniformBudget(bake, gl.getParameter(gl.MAX_VERTEX_UNIFORM_VECTORS) as number);

  // Transfer sets.  A compressed bake's mode is drawn from its CPCA form (prt_cpca.vert); any
  // further set it holds is dense (prt_diffuse.vert).
  const materials = drawing.materials(bake, maxTex);
  const { compressed, glossy } = bake;
  const setNames = setNamesOf(bake);
  const hasSet = (s: string) => setNames.includes(s);
  const setLabel = (s: string) => s + (s === bake.meta.mode ? " (baked)" : "") + (materials.isCompressedSet(s) ? " · CPCA" : "");
  let currentSet = params.set ?? bake.meta.mode;
  panel.fill(panel.setSelect, setNames.map((s) => ({ value: s, label: setLabel(s) })), currentSet);
  if (!hasSet(currentSet)) throw new ViewerError("Unknown transfer set", `set=${currentSet}: ${bake.name} holds ${setNames.join(", ")}`);

  // Scene: background triangle + PRT mesh, both RawShaderMaterials on prtkit's GLSL.
  const mesh = drawing.mesh(bake, materials.materialFor(currentSet));
  const bgMesh = backgroundMesh(materials.background);
  const scene = new THREE.Scene();
  scene.add(bgMesh, mesh);
  const view = orbitCamera(canvas, bake, params);
  const { camera, controls } = view;

  // State.
  const state = {
    rot: [...params.rot] as [number, number, number],
    exposure: params.exposure,
    source: initialSource,
    showBackground: true,
  };
  let light: LightData | null = null;
  const loadSource = lightSourceLoader(bake.order);
  const updateInfo = () => panel.info(infoText(bake, currentSet, materials.isCompressedSet(currentSet), light?.note ?? ""));
  const syncUi = () => panel.sync(state.exposure, state.rot);

  const fps = fpsMeter(panel, params.loop);
  const frames = frameScheduler(renderer, params.loop, render);
  const requestRender = frames.request;

  function render(): void {
    if (!light) return;
    const t0 = performance.now();
    materials.setView(view.update(), camera.position);
    const R = eulerYXZ(state.rot[0], state.rot[1], state.rot[2]);
    materials.setLight(rotateSH(light.coeffs, 3, R), R, currentSet);
    materials.setExposure(Math.pow(2, state.exposure));
    const env = light.envTexture;
    const bgIsEnv = params.background === "env" || (params.background === null && env !== null && state.showBackground);
    bgMesh.visible = bgIsEnv && env !== null;
    materials.background.uniforms.uEnv.value = env;
    clearToBackground(renderer, params);
    renderer.render(scene, camera);
    const frameMs = performance.now() - t0;
    frameDrawn(frames);
    fps(frameMs);
  }

  // Input: the panel, the light drag, the orbit controls.
  const resize = wireInput({
    params, panel, canvas, renderer, view, frames, state, onLight: requestRender,
    setEnvironment: (v) => api.setEnvironment(v), setSet: (name) => api.setSet(name),
    help: helpOf(bake, drawing !== (VERTEX_DRAWING as unknown as Drawing<B>), setNames),
  });

  const api: ViewerApi = {
    setLightRotation(yaw, pitch = 0, roll = 0) {
      state.rot = [yaw, pitch, roll];
      syncUi();
      return frames.next();
    },
    getLightRotation: () => [...state.rot] as [number, number, number],
    setExposure(ev) {
      state.exposure = ev;
      syncUi();
      return frames.next();
    },
    async setSet(name) {
      if (!hasSet(name)) throw new ViewerError("Unknown transfer set", `${name}: ${bake.name} holds ${setNames.join(", ")}`);
      currentSet = name;
      panel.setSelect.value = name;
      mesh.material = materials.materialFor(name);
      updateInfo();
      return frames.next();
    },
    async setEnvironment(value) {
      const v = value.includes(":") ? value : "env:" + value;
      panel.envSelect.disabled = true;
      try {
        light = await loadSource(v);
      } finally {
        panel.envSelect.disabled = false;
      }
      state.source = v;
      panel.envSelect.value = v;
      panel.envLoaded(light.envTexture, light.coeffs);
      updateInfo();
      return frames.next();
    },
    setCamera(yaw, pitch, dist) {
      view.place(yaw, pitch, dist ?? null);
      controls.update();
      return frames.next();
    },
    frame: frames.next,
    state: () => ({
      ready: window.prtkitReady, frame: window.prtkitFrame, rot: [...state.rot], exposure: state.exposure,
      set: currentSet, sets: setNames, source: state.source, order: bake.order, channels: bake.channels,
      material: glossy ? { ...glossy } : "diffuse",
      compression: compressed ? { method: "cpca", clusters: compressed.ct.clusters, pca: compressed.ct.pca, bits: compressed.bits, set: bake.meta.mode } : null,
      vertices: bake.nVertices, lightCoeffs: light ? Array.from(light.coeffs) : null, camera: camera.position.toArray(), target: bake.centre.toArray(),
      canvas: [canvas.width, canvas.height], error: window.prtkitError,
    }),
  };
  window.prtkit = api;

  light = await loadSource(initialSource);
  panel.envLoaded(light.envTexture, light.coeffs);
  controls.update();
  updateInfo();
  syncUi();
  resize();
  frames.start();
}
