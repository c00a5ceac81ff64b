// A probe grid (docs/probes.md; `prtkit bake SCENE --probes ... -o probes.glb`) in a plain three.js scene: the
// grid read by the viewer's reader and relit and interpolated by its functions (src/kinds/probes/probes.js:
// M . L per probe, then prtkit.kinds.probes.probe_irradiance's leak-aware trilinear rule), so a user's own
// moving mesh is lit by the grid: `shade(mesh)` gives it the page's vertex_color.vert + prt.frag material,
// its vertices shaded albedo E / pi at their world positions and normals whenever it moves or the light changes.
import * as THREE from "three";
import { lightSourceLoader } from "../src/core/loaders";
import { vertexColorMaterial } from "../src/core/view_common";
import { PROBE_ALBEDO, probeIrradiance, readProbesGlb, relightProbes, type ProbeGrid } from "../src/kinds/probes/probes.js";
import { rotateSH } from "../src/math/sh_rotation.js";
import { IDENTITY, flatLight, rotationOf, type LightRotation, type ShLight } from "./light";

export type { ProbeGrid };

/** A user's mesh lit by the grid (shade): its mesh, drawn with a vertex-colour material, and its re-shading. */
export interface PrtkitProbeShaded {
  mesh: THREE.Mesh;
  /** Re-shade now if the mesh moved or the light changed (its draw calls it too); whether it did. */
  update(): boolean;
  dispose(): void;
}

export interface PrtkitProbeGrid {
  grid: ProbeGrid;
  kind(): "probes";
  order: number;
  /** The probes' count, NX * NY * NZ. */
  probes: number;
  /** The SH light in world space (prtkit's basis, radiance), turned by `rotation` first: relights every probe. */
  setLight(light: ShLight, rotation?: LightRotation): void;
  /** A prtkit light JSON read at the grid's order; pass it to setLight. */
  loadLight(url: string): Promise<Float64Array>;
  /** The irradiance E (RGB) at a world point with a unit normal (prtkit.kinds.probes.probe_irradiance). */
  irradianceAt(point: THREE.Vector3 | ArrayLike<number>, normal: THREE.Vector3 | ArrayLike<number>): [number, number, number];
  /** E (V, 3) at many points (V, 3) with unit normals (V, 3), world space. */
  irradianceOf(points: ArrayLike<number>, normals: ArrayLike<number>): Float64Array;
  /** Light `mesh` (its geometry's `position` and `normal`) by the grid, albedo `albedo` (default PROBE_ALBEDO, 0.8). */
  shade(mesh: THREE.Mesh, albedo?: number): PrtkitProbeShaded;
}

const xyz = (v: THREE.Vector3 | ArrayLike<number>) => (v instanceof THREE.Vector3 ? [v.x, v.y, v.z] : [v[0], v[1], v[2]]);

/** A probe-grid .glb in memory as a PrtkitProbeGrid (unlit until setLight). */
export function prtkitProbeGridFromBuffer(buffer: ArrayBuffer, name = "probes.glb"): PrtkitProbeGrid {
  const grid = readProbesGlb(buffer, name) as ProbeGrid;
  const n2 = grid.order * grid.order;
  let incident: Float64Array<ArrayBufferLike> = new Float64Array(grid.probes * n2 * 3);
  let version = 0;
  const loadSource = lightSourceLoader(grid.order);
  const irradianceOf = (points: ArrayLike<number>, normals: ArrayLike<number>) => {
    if (points.length % 3 !== 0 || normals.length !== points.length) throw new RangeError(`irradiance: ${points.length} point and ${normals.length} normal values (3 each)`);
    return probeIrradiance(grid, incident, points, normals) as Float64Array;
  };
  return {
    grid, order: grid.order, probes: grid.probes,
    kind: () => "probes",
    setLight(light, rotation) {
      const L = flatLight(light, grid.order);
      const R = rotationOf(rotation);
      incident = relightProbes(grid, R === IDENTITY ? L : rotateSH(L, 3, R), incident) as Float64Array;
      version++;
    },
    async loadLight(url) {
      return Float64Array.from((await loadSource("light:" + url)).coeffs);
    },
    irradianceAt(point, normal) {
      const E = irradianceOf(xyz(point), xyz(normal));
      return [E[0], E[1], E[2]];
    },
    irradianceOf,
    shade(mesh, albedo = PROBE_ALBEDO) {
      const src = mesh.geometry;
      const P = src.getAttribute("position"), N = src.getAttribute("normal");
      if (!P || !N) throw new RangeError(`shade: ${mesh.name || "the mesh"} needs position and normal attributes`);
      const V = P.count;
      // vertex_color.vert's attributes beside three's own (raycasting and bounds keep `position`).
      const colours = new Float32Array(3 * V);
      const colourAttr = new THREE.BufferAttribute(colours, 3).setUsage(THREE.DynamicDrawUsage);
      src.setAttribute("aPosition", P);
      src.setAttribute("aColor", colourAttr);
      if (!src.index) src.setIndex(Array.from({ length: V }, (_, i) => i));
      const { material, common } = vertexColorMaterial();
      mesh.material = material;
      const world = new Float32Array(3 * V), normals = new Float32Array(3 * V);
      const v = new THREE.Vector3(), normalMatrix = new THREE.Matrix3();
      let key = "";
      const update = () => {
        mesh.updateWorldMatrix(true, false);
        const k = `${version}|${mesh.matrixWorld.elements.join(",")}`;
        if (k === key) return false;
        normalMatrix.getNormalMatrix(mesh.matrixWorld);
        for (let i = 0; i < V; i++) {
          v.fromBufferAttribute(P, i).applyMatrix4(mesh.matrixWorld).toArray(world, 3 * i);
          v.fromBufferAttribute(N, i).applyMatrix3(normalMatrix).normalize().toArray(normals, 3 * i);
        }
        const E = irradianceOf(world, normals);
        for (let i = 0; i < 3 * V; i++) colours[i] = (albedo * E[i]) / Math.PI; // radiance of a Lambertian albedo
        colourAttr.needsUpdate = true;
        key = k;
        return true;
      };
      mesh.onBeforeRender = (_renderer, _scene, camera) => {
        common.uViewProj.value.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(mesh.matrixWorld);
        update();
      };
      return { mesh, update, dispose: () => material.dispose() };
    },
  };
}

/** Fetch a probe-grid .glb (`prtkit bake SCENE --probes ... -o probes.glb`) as a PrtkitProbeGrid. */
export async function loadPrtkitProbeGrid(url: string): Promise<PrtkitProbeGrid> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
  return prtkitProbeGridFromBuffer(await r.arrayBuffer(), decodeURIComponent(url.split("/").pop() || url));
}
