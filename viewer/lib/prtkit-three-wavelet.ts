// A wavelet bake (docs/wavelet.md; Ng, Ramamoorthi & Hanrahan 2003) in a plain three.js scene: the bake read by
// the viewer's reader (src/kinds/wavelet/wavelet_glb.js), relit on the CPU by the viewer's chain
// (src/kinds/wavelet/wavelet.js: the rotated map resampled on the cube, Haar, the K best terms, the sparse
// product, the steps of the page's worker) into vertex colours drawn by the page's vertex_color.vert + prt.frag
// (core/view_common.ts).  The map is in world space: when the mesh is turned, it is turned into the mesh's
// frame before the resampling (L_mesh(w) = L(R_mesh w)), as prtkit-three.ts does for SH lights.
import * as THREE from "three";
import { readWaveletGlb, sparseProduct, type WaveletBake } from "../src/kinds/wavelet/wavelet.js";
import type { LightRotation } from "./light";
import { loadWaveletMap, namedColourMesh, waveletLight } from "./wavelet-light";

export type { WaveletBake };

/** An equirect environment map, linear radiance, row 0 the top row (what `loadLight` returns for a .hdr / .exr). */
export interface WaveletMap {
  rgba: Float32Array;
  width: number;
  height: number;
}

/** A light's wavelet terms in the bake's cube frame: K indices ascending and their RGB values (K*3, term-major). */
export interface WaveletTerms {
  indices: Int32Array;
  values: Float64Array;
}

/** How the K terms are ranked (prtkit relight --weighting): area (default), none, or transport. */
export type WaveletWeighting = "area" | "none" | "transport";

/** What the wavelet kinds' three.js objects share (PrtkitWavelet, PrtkitWaveletGlossy). */
export interface PrtkitWaveletLit {
  /** What to add to a scene: the mesh itself (aPosition, aColor; a RawShaderMaterial on prtkit's GLSL). */
  object: THREE.Mesh;
  mesh: THREE.Mesh;
  /** The cube face size N: a light has 6 N^2 wavelet terms. */
  cubeSize: number;
  /** K, the light terms kept per relight (default min(200, 6 N^2), prtkit relight's). */
  terms(): number;
  /** The bounding sphere in the mesh's frame. */
  centre: THREE.Vector3;
  radius: number;
  /** K (1..6 N^2) and the ranking of the terms, as prtkit relight --terms K --weighting W. */
  setTerms(k: number, weighting?: WaveletWeighting): void;
  /**
   * The light: an equirect map in world space, turned by `rotation` first (as prtkit render --rotate-light), or
   * the terms themselves (in the mesh's frame: no rotation).  Relit at the next draw or `update()`, only if changed.
   */
  setLight(light: WaveletMap | WaveletTerms, rotation?: LightRotation): void;
  /** An equirect .hdr or .exr map (as prtkit render --light reads it); pass it to setLight. */
  loadLight(url: string): Promise<WaveletMap>;
  /** The terms of the last relight (the rotated map's K best, or those given). */
  lastTerms(): WaveletTerms | null;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  dispose(): void;
}

export interface PrtkitWavelet extends PrtkitWaveletLit {
  bake: WaveletBake;
  kind(): "wavelet";
  channels: number;
  /** Relight now if the light, its rotation, K or the mesh's rotation changed (the mesh's draw calls it too). */
  update(): boolean;
}

/** A wavelet .glb in memory (`prtkit bake ... --basis wavelet -o model.glb`) as a PrtkitWavelet. */
export function prtkitWaveletFromBuffer(buffer: ArrayBuffer, name = "model.glb"): PrtkitWavelet {
  const bake = readWaveletGlb(buffer, name) as WaveletBake;
  const { colours, colourAttr, geometry, material, common, mesh, centre, radius } = namedColourMesh(bake, name);
  const lit = waveletLight(bake.size, bake);

  const update = () => {
    if (!lit.lit()) return false;
    mesh.updateWorldMatrix(true, false);
    const t = lit.termsFor(mesh.matrixWorld);
    if (!t) return false;
    sparseProduct(bake, t.indices, t.values, colours);
    colourAttr.needsUpdate = true;
    return true;
  };

  const viewProj = common.uViewProj.value;
  mesh.onBeforeRender = (_renderer, _scene, camera) => {
    viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(mesh.matrixWorld);
    update();
  };

  return {
    object: mesh, mesh, bake, channels: bake.channels, cubeSize: bake.size, centre, radius,
    kind: () => "wavelet",
    terms: lit.terms,
    setTerms: lit.setTerms,
    setLight: lit.setLight,
    loadLight: loadWaveletMap,
    update,
    lastTerms: lit.lastTerms,
    setExposure(ev) {
      common.uExposureScale.value = Math.pow(2, ev);
    },
    dispose() {
      geometry.dispose();
      material.dispose();
    },
  };
}
