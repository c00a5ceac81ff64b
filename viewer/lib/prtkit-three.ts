// prtkit in a plain three.js scene (docs/runtime.md "three.js module"): a prtkit .glb bake becomes a
// ready THREE.Mesh with its shader material, lit by an SH light that may change every frame.  This file
// draws the SH kinds and texture-space bakes (per texel: src/kinds/texture/, the SH page's texture drawing)
// and hands LDPRT and wavelet bakes to prtkit-three-ldprt.ts and prtkit-three-wavelet.ts (loadPrtkit);
// dynamic scenes (prtkit animate) are built by prtkit-three-dynamic.ts; probe grids are read by prtkit-three-probes.ts.
//
// Nothing here is a second implementation: the bake is read by the viewer's reader
// (src/kinds/sh/bake_glb.js, every check of prtkit.kinds.sh.load_glb), drawn by the viewer's materials
// (src/kinds/sh/materials.ts: prt_diffuse.vert, prt_glossy.vert, prt_cpca.vert and prt.frag of
// src/prtkit/runtimes/glsl, the files `prtkit render` compiles), the light JSON is read by the viewer's
// loader (src/core/loaders.ts) and turned by its SH rotation (src/math/sh_rotation.js).  What this file
// adds is the wiring to a user's scene: the mesh's onBeforeRender takes the camera three.js draws with
// (projection x view x the mesh's world matrix, and the eye in the mesh's frame for glossy bakes) and
// turns the world-space light into the mesh's frame when the mesh is rotated.
//
// The kind of a file's bytes is decided by the viewer's one sniffing place, src/kinds/sniff.ts (kindOf, DOM-free).
import * as THREE from "three";
import { lightSourceLoader } from "../src/core/loaders";
import { readBake, type Bake } from "../src/kinds/sh/bake_glb.js";
import { checkUniformBudget, createMaterials, prtMesh, type PrtMaterials } from "../src/kinds/sh/materials";
import { kindOf } from "../src/kinds/sniff";
import { readTextureBake } from "../src/kinds/texture/texture_bake.js";
import { createTextureMaterials, textureMesh, type TextureBake } from "../src/kinds/texture/texture_materials";
import { rotateSH } from "../src/math/sh_rotation.js";
import { IDENTITY, flatLight, rotationOf, type LightRotation, type ShLight } from "./light";
import { prtkitDynamicFromBuffer, type PrtkitDynamic } from "./prtkit-three-dynamic";
import { prtkitLdprtFromBuffer, type PrtkitLdprt } from "./prtkit-three-ldprt";
import { prtkitWaveletFromBuffer, type PrtkitWavelet } from "./prtkit-three-wavelet";
import { prtkitWaveletGlossyFromBuffer, type PrtkitWaveletGlossy } from "./prtkit-three-wavelet-glossy";

export type { Bake, TextureBake, LightRotation, ShLight };

export interface PrtkitBakeOptions {
  /** The renderer the mesh will be drawn by: its texture size and vertex uniform limits are checked (else WebGL2's minimum texture size, 2048). */
  renderer?: THREE.WebGLRenderer;
  /** The transfer set drawn first (default: the bake's mode). */
  set?: string;
}

export interface PrtkitBake {
  /** What to add to a scene: the mesh itself. */
  object: THREE.Mesh;
  /** The mesh to add to a scene: attributes aPosition (and aNormal for glossy), a RawShaderMaterial on prtkit's GLSL. */
  mesh: THREE.Mesh;
  /** The bake as the viewer's reader returns it (order, channels, glossy material, compression, sets, ...). */
  bake: Bake;
  order: number;
  channels: number;
  /** "diffuse", "glossy" or "cpca" (the set drawn now), or "texture" for a texture-space bake (per-texel lightmap). */
  kind(): "diffuse" | "glossy" | "cpca" | "texture";
  /** The transfer sets the file holds (a compressed bake's mode among them). */
  sets: string[];
  /** The bounding sphere in the mesh's frame (prtkit.runtimes.gl.camera.bounding_sphere). */
  centre: THREE.Vector3;
  radius: number;
  /**
   * The SH light in world space (prtkit's basis, radiance), optionally turned by `rotation` first: the per-frame call.
   * A light of another order is truncated or zero padded to the bake's.
   */
  setLight(light: ShLight, rotation?: LightRotation): void;
  /** A prtkit light JSON (`prtkit light ... -o light.json`) read at the bake's order; pass it to setLight. */
  loadLight(url: string): Promise<Float64Array>;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  /** Draw another transfer set (unshadowed, shadowed, interreflected, when the file holds them). */
  setSet(name: string): void;
  dispose(): void;
}

/**
 * A bake already in memory (the bytes of a .glb) as a PrtkitBake: an SH bake (dense, CPCA, glossy) drawn per
 * vertex, or a texture-space bake (`prtkit bake --texture`) drawn per texel with prt_texture.vert/.frag.
 */
export async function prtkitBakeFromBuffer(buffer: ArrayBuffer, name = "model.glb", options: PrtkitBakeOptions = {}): Promise<PrtkitBake> {
  const texture = kindOf(buffer) === "texture";
  const bake: Bake = texture ? ((await readTextureBake(buffer, name)) as TextureBake) : await readBake(buffer, name);
  const gl = options.renderer?.getContext();
  if (gl && !texture) checkUniformBudget(bake, gl.getParameter(gl.MAX_VERTEX_UNIFORM_VECTORS) as number);
  const maxTex = gl ? (gl.getParameter(gl.MAX_TEXTURE_SIZE) as number) : 2048;
  const materials: PrtMaterials = texture ? createTextureMaterials(bake as TextureBake, maxTex) : createMaterials(bake, maxTex);
  const sets = [...(bake.compressed ? [bake.meta.mode] : []), ...Object.keys(bake.sets).filter((s) => !(bake.compressed && s === bake.meta.mode))];
  let set = options.set ?? bake.meta.mode;
  if (!sets.includes(set)) throw new RangeError(`set ${set}: ${name} holds ${sets.join(", ")}`);
  const mesh = texture ? textureMesh(bake as TextureBake, materials.materialFor(set)) : prtMesh(bake, materials.materialFor(set));
  mesh.name = name;

  // The light in world space; drawn turned into the mesh's frame (L_mesh(w) = L(R_mesh w): rotate by R_mesh^T).
  let worldLight: Float64Array = new Float64Array(bake.order * bake.order * 3);
  let drawnKey = "";
  const meshRotation = new THREE.Matrix4(), scratchScale = new THREE.Vector3(), scratchPos = new THREE.Vector3();
  const quat = new THREE.Quaternion();
  const applyLight = (key: string) => {
    const m = meshRotation.makeRotationFromQuaternion(quat).elements; // column-major: m[col*4+row]
    // R_mesh^T row-major = R_mesh column-major rows: (m[0], m[1], m[2]), ...
    const Rt = [m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]];
    const identity = Rt.every((x, i) => Math.abs(x - IDENTITY[i]) < 1e-12);
    materials.setLight(identity ? worldLight : rotateSH(worldLight, 3, Rt), IDENTITY, set);
    drawnKey = key;
  };

  const viewProj = new THREE.Matrix4(), eye = new THREE.Vector3(), inverseWorld = new THREE.Matrix4();
  mesh.onBeforeRender = (_renderer, _scene, camera) => {
    // The camera three.js draws with: clip = P V M p (prt_*.vert take one uViewProj); glossy's eye in the mesh's frame.
    viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(mesh.matrixWorld);
    eye.setFromMatrixPosition(camera.matrixWorld).applyMatrix4(inverseWorld.copy(mesh.matrixWorld).invert());
    materials.setView(viewProj, eye);
    mesh.matrixWorld.decompose(scratchPos, quat, scratchScale);
    const key = `${set}|${quat.x},${quat.y},${quat.z},${quat.w}`;
    if (key !== drawnKey) applyLight(key);
  };

  const loadSource = lightSourceLoader(bake.order);
  const handle: PrtkitBake = {
    object: mesh, mesh, bake, sets, order: bake.order, channels: bake.channels,
    centre: bake.centre.clone(), radius: bake.radius,
    kind: () => (texture ? "texture" : materials.isCompressedSet(set) ? "cpca" : bake.glossy ? "glossy" : "diffuse"),
    setLight(light, rotation) {
      const L = flatLight(light, bake.order);
      const R = rotationOf(rotation);
      worldLight = R === IDENTITY ? L : rotateSH(L, 3, R);
      drawnKey = ""; // turned into the mesh's frame at its next draw
    },
    async loadLight(url) {
      return Float64Array.from((await loadSource("light:" + url)).coeffs);
    },
    setExposure(ev) {
      materials.setExposure(Math.pow(2, ev));
    },
    setSet(name) {
      if (!sets.includes(name)) throw new RangeError(`set ${name}: ${bake.name} holds ${sets.join(", ")}`);
      set = name;
      mesh.material = materials.materialFor(name);
      drawnKey = "";
    },
    dispose() {
      mesh.geometry.dispose();
      for (const m of new Set(sets.map((s) => materials.materialFor(s)))) {
        for (const u of Object.values(m.uniforms)) if (u.value instanceof THREE.Texture) u.value.dispose();
        m.dispose();
      }
    },
  };
  return handle;
}

/** What `loadPrtkit` returns: a per-vertex or per-texel SH bake, an LDPRT or a wavelet bake (diffuse or glossy), a dynamic scene; `kind()` tells which. */
export type PrtkitObject = PrtkitBake | PrtkitLdprt | PrtkitWavelet | PrtkitWaveletGlossy | PrtkitDynamic;

/** Whether `prt` is an LDPRT bake (skinned: `setTime`, `mixer`, `clips`). */
export function isPrtkitLdprt(prt: PrtkitObject): prt is PrtkitLdprt {
  return prt.kind() === "ldprt";
}

/** Whether `prt` is a dynamic scene (`prtkit animate ... -o scene.glb`: `setTime`, `radiance`, `duration`). */
export function isPrtkitDynamic(prt: PrtkitObject): prt is PrtkitDynamic {
  return prt.kind() === "dynamic";
}

/** Whether `prt` is a wavelet bake, diffuse or glossy (lit by an environment map or its wavelet terms: `setLight`, `setTerms`, `update`). */
export function isPrtkitWavelet(prt: PrtkitObject): prt is PrtkitWavelet | PrtkitWaveletGlossy {
  const kind = prt.kind();
  return kind === "wavelet" || kind === "wavelet_glossy";
}

/**
 * A prtkit .glb of any kind the module draws, in memory: texture-space, wavelet, LDPRT (skinned) or SH (dense,
 * CPCA, glossy) or a dynamic scene (`prtkit animate`, shaded per vertex).  The kinds are asked in the viewer's
 * registry order (src/kinds/index.ts: texture, wavelet, ldprt, dynamic, probes, sh); a probe grid, which lights
 * the user's meshes rather than being drawn, is read by loadPrtkitProbeGrid.
 */
export async function prtkitFromBuffer(buffer: ArrayBuffer, name = "model.glb", options: PrtkitBakeOptions = {}): Promise<PrtkitObject> {
  const kind = kindOf(buffer);
  if (kind === "ldprt") return prtkitLdprtFromBuffer(buffer, name, options);
  if (kind === "wavelet") return prtkitWaveletFromBuffer(buffer, name);
  if (kind === "wavelet_glossy") return prtkitWaveletGlossyFromBuffer(buffer, name);
  if (kind === "dynamic") return prtkitDynamicFromBuffer(buffer, name);
  if (kind === "probes") throw new RangeError(`${name}: a probe grid lights other meshes: read it with loadPrtkitProbeGrid`);
  if (kind !== "texture" && kind !== "sh") throw new RangeError(`${name}: a ${kind} bake, which the three.js module does not draw yet (prtkit view does)`);
  return prtkitBakeFromBuffer(buffer, name, options);
}

async function fetchGlb(url: string): Promise<[ArrayBuffer, string]> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
  return [await r.arrayBuffer(), decodeURIComponent(url.split("/").pop() || url)];
}

/** Fetch a prtkit .glb of any kind the module draws (prtkitFromBuffer) and make it ready to add: the ten-line entry. */
export async function loadPrtkit(url: string, options: PrtkitBakeOptions = {}): Promise<PrtkitObject> {
  const [buffer, name] = await fetchGlb(url);
  return prtkitFromBuffer(buffer, name, options);
}

/** Fetch an SH or texture-space .glb (`prtkit bake ... -o model.glb`, `prtkit compress ...`) and make it a ready mesh. */
export async function loadPrtkitBake(url: string, options: PrtkitBakeOptions = {}): Promise<PrtkitBake> {
  const [buffer, name] = await fetchGlb(url);
  return prtkitBakeFromBuffer(buffer, name, options);
}

/**
 * Place `camera` as `prtkit render --camera=YAW,PITCH[,DIST]` does (prtkit.runtimes.gl.camera.orbit_camera; the
 * viewer's core/camera.ts): on a sphere around the bake's bounding sphere, looking at its centre, +Y up; `dist` in
 * bounding radii, or fitting the sphere (x 1.08) in the camera's field of view and aspect; near and far around it.
 */
export function placeCamera(camera: THREE.PerspectiveCamera, prt: PrtkitObject, yaw = 0, pitch = 15, dist?: number): void {
  const halfY = (camera.fov * Math.PI) / 360;
  const halfX = Math.atan(Math.tan(halfY) * camera.aspect);
  const d = dist ?? 1.08 / Math.sin(Math.min(halfX, halfY));
  const y = (yaw * Math.PI) / 180, p = (pitch * Math.PI) / 180;
  prt.object.updateWorldMatrix(true, false);
  const centre = prt.centre.clone().applyMatrix4(prt.object.matrixWorld);
  const r = prt.radius * prt.object.matrixWorld.getMaxScaleOnAxis();
  camera.position.copy(centre).addScaledVector(new THREE.Vector3(Math.sin(y) * Math.cos(p), Math.sin(p), Math.cos(y) * Math.cos(p)), d * r);
  camera.up.set(0, 1, 0);
  camera.lookAt(centre);
  camera.near = Math.max((d - 1) * r * 0.9, d * r * 1e-3);
  camera.far = (d + 1) * r * 1.1;
  camera.updateProjectionMatrix();
}
