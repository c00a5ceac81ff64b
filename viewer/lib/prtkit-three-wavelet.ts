// A wavelet bake (docs/wavelet.md; Ng, Ramamoorthi & Hanrahan 2003) in a plain three.js scene: the bake read by
// the viewer's reader (src/kinds/wavelet/wavelet_glb.js), relit on the CPU by the viewer's chain
// (src/kinds/wavelet/wavelet.js: the rotated map resampled on the cube, Haar, the K best terms, the sparse
// product, the steps of the page's worker) into vertex colours drawn by the page's vertex_color.vert + prt.frag
// (core/view_common.ts).  The map is in world space: when the mesh is turned, it is turned into the mesh's
// frame before the resampling (L_mesh(w) = L(R_mesh w)), as prtkit-three.ts does for SH lights.
import * as THREE from "three";
import { decodeMap } from "../src/core/env_files";
import { boundingSphere, vertexColorMaterial } from "../src/core/view_common";
import {
  cubeSampler, defaultSupersample, environmentCube, forwardHaar, readWaveletGlb, selectionWeights, sparseProduct, topK,
  type WaveletBake,
} from "../src/kinds/wavelet/wavelet.js";
import { IDENTITY, rotationOf, type LightRotation } from "./light";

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

export interface PrtkitWavelet {
  /** What to add to a scene: the mesh itself (aPosition, aColor; a RawShaderMaterial on prtkit's GLSL). */
  object: THREE.Mesh;
  mesh: THREE.Mesh;
  bake: WaveletBake;
  kind(): "wavelet";
  channels: number;
  /** The cube face size N: a light has 6 N^2 wavelet terms. */
  cubeSize: number;
  /** K, the terms kept per relight (default min(200, 6 N^2), prtkit relight's). */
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
  /** Relight now if the light, its rotation, K or the mesh's rotation changed (the mesh's draw calls it too). */
  update(): boolean;
  /** The terms of the last relight (the rotated map's K best, or those given). */
  lastTerms(): WaveletTerms | null;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  dispose(): void;
}

/** Default K: prtkit.kinds.wavelet.relight.DEFAULT_TERMS (the page's DEFAULT_TERMS). */
const DEFAULT_TERMS = 200;

/** Row-major a x b of two row-major 3x3s. */
const mul3 = (a: number[], b: number[]) =>
  Array.from({ length: 9 }, (_, i) => a[3 * ((i / 3) | 0)] * b[i % 3] + a[3 * ((i / 3) | 0) + 1] * b[3 + (i % 3)] + a[3 * ((i / 3) | 0) + 2] * b[6 + (i % 3)]);

/** A wavelet .glb in memory (`prtkit bake ... --basis wavelet -o model.glb`) as a PrtkitWavelet. */
export function prtkitWaveletFromBuffer(buffer: ArrayBuffer, name = "model.glb"): PrtkitWavelet {
  const bake = readWaveletGlb(buffer, name) as WaveletBake;
  const M = 6 * bake.size * bake.size;
  const colours = new Float32Array(3 * bake.nVertices);
  const colourAttr = new THREE.BufferAttribute(colours, 3).setUsage(THREE.DynamicDrawUsage);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("aPosition", new THREE.BufferAttribute(bake.positions, 3));
  geometry.setAttribute("aColor", colourAttr);
  geometry.setIndex(new THREE.BufferAttribute(bake.index, 1));
  const { material, common } = vertexColorMaterial();
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false; // drawn with aPosition only: three's bounds would be empty
  mesh.name = name;
  const P = bake.positions;
  const { centre, radius } = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });

  let terms = Math.min(DEFAULT_TERMS, M), weighting: WaveletWeighting = "area";
  const weights = new Map<string, Float64Array>();
  let light: WaveletMap | WaveletTerms | null = null, lightR = IDENTITY;
  let sampler: ReturnType<typeof cubeSampler> | null = null, samplerFor = 0;
  let drawnKey = "", last: WaveletTerms | null = null;
  const quat = new THREE.Quaternion(), scratch = new THREE.Vector3(), scratchScale = new THREE.Vector3(), m4 = new THREE.Matrix4();

  const update = () => {
    if (!light) return false;
    mesh.updateWorldMatrix(true, false);
    mesh.matrixWorld.decompose(scratch, quat, scratchScale);
    const key = `${terms}|${weighting}|${quat.x},${quat.y},${quat.z},${quat.w}`;
    if (key === drawnKey) return false;
    if ("indices" in light) {
      last = light;
    } else {
      const m = m4.makeRotationFromQuaternion(quat).elements; // column-major: R_mesh^T row-major is its columns
      const R = mul3([m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]], lightR);
      if (!sampler || samplerFor !== light.height) {
        sampler = cubeSampler(bake.size, defaultSupersample(light.height, bake.size));
        samplerFor = light.height;
      }
      const cube = environmentCube(light.rgba, light.width, light.height, R, sampler);
      forwardHaar(cube, bake.size);
      let w = weights.get(weighting);
      if (!w) weights.set(weighting, (w = selectionWeights(bake.size, weighting, bake) as Float64Array));
      last = topK(cube, terms, w);
    }
    sparseProduct(bake, last.indices, last.values, colours);
    colourAttr.needsUpdate = true;
    drawnKey = key;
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
    terms: () => terms,
    setTerms(k, w = weighting) {
      if (!Number.isInteger(k) || k < 1 || k > M) throw new RangeError(`terms ${k}: expected an integer in 1..${M} (6 N^2 for N = ${bake.size})`);
      if (!["area", "none", "transport"].includes(w)) throw new RangeError(`weighting ${w}: expected area, none or transport`);
      terms = k;
      weighting = w;
    },
    setLight(l, rotation) {
      if ("indices" in l) {
        if (l.values.length !== 3 * l.indices.length || l.indices.some((i) => i < 0 || i >= M)) throw new RangeError(`light terms: ${l.indices.length} indices in 0..${M - 1} and 3 values each`);
        if (l !== light) drawnKey = "";
        light = l;
        return;
      }
      if (!(l.width > 0 && l.height > 0) || l.rgba.length !== 4 * l.width * l.height) throw new RangeError(`light map: ${l.width}x${l.height} needs ${4 * l.width * l.height} RGBA floats`);
      const R = rotationOf(rotation);
      if (l !== light || R.some((x, i) => x !== lightR[i])) drawnKey = "";
      light = l;
      lightR = R;
    },
    async loadLight(url) {
      const r = await fetch(url);
      if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
      const map = decodeMap(decodeURIComponent(url.split("/").pop() || url), await r.arrayBuffer());
      return { rgba: map.rgba, width: map.width, height: map.height };
    },
    update,
    lastTerms: () => last,
    setExposure(ev) {
      common.uExposureScale.value = Math.pow(2, ev);
    },
    dispose() {
      geometry.dispose();
      material.dispose();
    },
  };
}
