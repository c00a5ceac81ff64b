// prtkit in a plain three.js scene (docs/runtime.md "three.js module"): a prtkit .glb bake becomes a
// ready THREE.Mesh with its shader material, lit by an SH light that may change every frame.
//
// Nothing here is a second implementation: the bake is read by the viewer's reader
// (src/kinds/sh/bake_glb.js, every check of prtkit.kinds.sh.load_glb), drawn by the viewer's materials
// (src/kinds/sh/materials.ts: prt_diffuse.vert, prt_glossy.vert, prt_cpca.vert and prt.frag of
// src/prtkit/runtimes/glsl, the files `prtkit render` compiles), the light JSON is read by the viewer's
// loader (src/core/loaders.ts) and turned by its SH rotation (src/math/sh_rotation.js).  What this file
// adds is the wiring to a user's scene: the mesh's onBeforeRender takes the camera three.js draws with
// (projection x view x the mesh's world matrix, and the eye in the mesh's frame for glossy bakes) and
// turns the world-space light into the mesh's frame when the mesh is rotated.
import * as THREE from "three";
import { lightSourceLoader } from "../src/core/loaders";
import { readBake, type Bake } from "../src/kinds/sh/bake_glb.js";
import { checkUniformBudget, createMaterials, prtMesh, type PrtMaterials } from "../src/kinds/sh/materials";
import { eulerYXZ, rotateSH } from "../src/math/sh_rotation.js";

export type { Bake };

/** The SH light: order^2 rows of RGB radiance in prtkit's basis, flat (row k at 3k..3k+2), as rows, or a prtkit light JSON. */
export type ShLight = ArrayLike<number> | number[][] | { coefficients: number[][] };

/** A light rotation as `prtkit render --rotate-light`: yaw, pitch, roll in degrees (R = Ry Rx Rz), or a row-major 3x3. */
export type LightRotation = [number, number, number] | number[];

export interface PrtkitBakeOptions {
  /** The renderer the mesh will be drawn by: its texture size and vertex uniform limits are checked (else WebGL2's minimum texture size, 2048). */
  renderer?: THREE.WebGLRenderer;
  /** The transfer set drawn first (default: the bake's mode). */
  set?: string;
}

export interface PrtkitBake {
  /** The mesh to add to a scene: attributes aPosition (and aNormal for glossy), a RawShaderMaterial on prtkit's GLSL. */
  mesh: THREE.Mesh;
  /** The bake as the viewer's reader returns it (order, channels, glossy material, compression, sets, ...). */
  bake: Bake;
  order: number;
  channels: number;
  /** "diffuse", "glossy" or "cpca" (the set drawn now). */
  kind(): "diffuse" | "glossy" | "cpca";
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

const IDENTITY = [1, 0, 0, 0, 1, 0, 0, 0, 1];

/** The flat (order^2 x 3) light of `light`, truncated or zero padded to `order`. */
function flatLight(light: ShLight, order: number): Float64Array {
  const n2 = order * order;
  const out = new Float64Array(n2 * 3);
  const rows = Array.isArray(light) && Array.isArray(light[0]) ? (light as number[][])
    : !Array.isArray(light) && typeof light === "object" && "coefficients" in light ? light.coefficients : null;
  if (rows) {
    for (let k = 0; k < Math.min(n2, rows.length); k++) for (let c = 0; c < 3; c++) out[3 * k + c] = Number(rows[k][c]);
  } else {
    const flat = light as ArrayLike<number>;
    if (flat.length % 3 !== 0) throw new RangeError(`light: ${flat.length} values is not a multiple of 3 (rows of RGB)`);
    for (let i = 0; i < Math.min(out.length, flat.length); i++) out[i] = flat[i];
  }
  if (out.some((x) => !Number.isFinite(x))) throw new RangeError("light: the coefficients must be finite numbers");
  return out;
}

/** The row-major 3x3 of a rotation given as yaw, pitch, roll or as 9 numbers. */
function rotationOf(rotation: LightRotation | undefined): number[] {
  if (!rotation) return IDENTITY;
  if (rotation.length === 9) return Array.from(rotation);
  if (rotation.length === 3) return eulerYXZ(rotation[0], rotation[1], rotation[2]);
  throw new RangeError("rotation: give [yaw, pitch, roll] in degrees or a row-major 3x3");
}

/** A bake already in memory (the bytes of a .glb) as a PrtkitBake. */
export async function prtkitBakeFromBuffer(buffer: ArrayBuffer, name = "model.glb", options: PrtkitBakeOptions = {}): Promise<PrtkitBake> {
  const bake = await readBake(buffer, name);
  const gl = options.renderer?.getContext();
  if (gl) checkUniformBudget(bake, gl.getParameter(gl.MAX_VERTEX_UNIFORM_VECTORS) as number);
  const maxTex = gl ? (gl.getParameter(gl.MAX_TEXTURE_SIZE) as number) : 2048;
  const materials: PrtMaterials = createMaterials(bake, maxTex);
  const sets = [...(bake.compressed ? [bake.meta.mode] : []), ...Object.keys(bake.sets).filter((s) => !(bake.compressed && s === bake.meta.mode))];
  let set = options.set ?? bake.meta.mode;
  if (!sets.includes(set)) throw new RangeError(`set ${set}: ${name} holds ${sets.join(", ")}`);
  const mesh = prtMesh(bake, materials.materialFor(set));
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
    mesh, bake, sets, order: bake.order, channels: bake.channels,
    centre: bake.centre.clone(), radius: bake.radius,
    kind: () => (materials.isCompressedSet(set) ? "cpca" : bake.glossy ? "glossy" : "diffuse"),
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

/** Fetch a prtkit .glb (`prtkit bake ... -o model.glb`, `prtkit compress ...`) and make it a ready mesh: the ten-line entry. */
export async function loadPrtkitBake(url: string, options: PrtkitBakeOptions = {}): Promise<PrtkitBake> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
  return prtkitBakeFromBuffer(await r.arrayBuffer(), decodeURIComponent(url.split("/").pop() || url), options);
}

/**
 * Place `camera` as `prtkit render --camera=YAW,PITCH[,DIST]` does (prtkit.runtimes.gl.camera.orbit_camera; the
 * viewer's core/camera.ts): on a sphere around the bake's bounding sphere, looking at its centre, +Y up; `dist` in
 * bounding radii, or fitting the sphere (x 1.08) in the camera's field of view and aspect; near and far around it.
 */
export function placeCamera(camera: THREE.PerspectiveCamera, prt: PrtkitBake, yaw = 0, pitch = 15, dist?: number): void {
  const halfY = (camera.fov * Math.PI) / 360;
  const halfX = Math.atan(Math.tan(halfY) * camera.aspect);
  const d = dist ?? 1.08 / Math.sin(Math.min(halfX, halfY));
  const y = (yaw * Math.PI) / 180, p = (pitch * Math.PI) / 180;
  prt.mesh.updateWorldMatrix(true, false);
  const centre = prt.centre.clone().applyMatrix4(prt.mesh.matrixWorld);
  const r = prt.radius * prt.mesh.matrixWorld.getMaxScaleOnAxis();
  camera.position.copy(centre).addScaledVector(new THREE.Vector3(Math.sin(y) * Math.cos(p), Math.sin(p), Math.cos(y) * Math.cos(p)), d * r);
  camera.up.set(0, 1, 0);
  camera.lookAt(centre);
  camera.near = Math.max((d - 1) * r * 0.9, d * r * 1e-3);
  camera.far = (d + 1) * r * 1.1;
  camera.updateProjectionMatrix();
}
