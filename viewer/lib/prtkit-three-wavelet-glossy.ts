// A glossy wavelet bake (docs/glossy.md; Ng, Ramamoorthi & Hanrahan 2004, the BRDF factored as
// sum_k g_k(wo) h_k(wi)) in a plain three.js scene, relit in the viewer page's two halves
// (src/kinds/wavelet_glossy/): when the light changes, the wavelet chain of prtkit-three-wavelet.ts
// (src/kinds/wavelet/wavelet.js: the rotated map resampled on the cube, Haar, the K best terms, the sparse
// product) on the bake's V R rows gives the row radiances y = T . L; when the eye moves, each vertex's rows are
// turned toward it by the view factors g_k in its local frame (wavelet_glossy.js glossyShader), as
// `prtkit relight --view EYE`.  The eye is the camera's, in the mesh's frame; the map is in world space and turned
// into the mesh's frame when the mesh is rotated (L_mesh(w) = L(R_mesh w)).  Drawn by the page's
// vertex_color.vert + prt.frag (core/view_common.ts).
import * as THREE from "three";
import { decodeMap } from "../src/core/env_files";
import { boundingSphere, vertexColorMaterial } from "../src/core/view_common";
import {
  cubeSampler, defaultSupersample, environmentCube, forwardHaar, selectionWeights, sparseProduct, topK,
} from "../src/kinds/wavelet/wavelet.js";
import { glossyShader, readWaveletGlossyGlb, rowsAsBake, type WaveletGlossyBake } from "../src/kinds/wavelet_glossy/wavelet_glossy.js";
import { IDENTITY, rotationOf, type LightRotation } from "./light";
import type { WaveletMap, WaveletTerms, WaveletWeighting } from "./prtkit-three-wavelet";

export type { WaveletGlossyBake };

export interface PrtkitWaveletGlossy {
  /** What to add to a scene: the mesh itself (aPosition, aColor; a RawShaderMaterial on prtkit's GLSL). */
  object: THREE.Mesh;
  mesh: THREE.Mesh;
  bake: WaveletGlossyBake;
  kind(): "wavelet_glossy";
  /** The cube face size N: a light has 6 N^2 wavelet terms. */
  cubeSize: number;
  /** R, the transfer rows a vertex holds (the diffuse row when there is one, then the K BRDF terms). */
  rowsPerVertex: number;
  /** K, the light terms kept per relight (default min(200, 6 N^2), prtkit relight's). */
  terms(): number;
  /** The bounding sphere in the mesh's frame. */
  centre: THREE.Vector3;
  radius: number;
  /** K (1..6 N^2) and the ranking of the terms, as prtkit relight --terms K --weighting W. */
  setTerms(k: number, weighting?: WaveletWeighting): void;
  /**
   * The light: an equirect map in world space, turned by `rotation` first (as prtkit relight --rotate), or the terms
   * themselves (in the mesh's frame: no rotation).  Relit at the next draw or `update()`, only if changed.
   */
  setLight(light: WaveletMap | WaveletTerms, rotation?: LightRotation): void;
  /** An equirect .hdr or .exr map (as prtkit relight --light reads it); pass it to setLight. */
  loadLight(url: string): Promise<WaveletMap>;
  /**
   * Relight the rows if the light, its rotation, K or the mesh's rotation changed, and shade toward `camera`'s
   * eye (in the mesh's frame; default: the camera of the last draw) if it or the rows moved.  The mesh's draw
   * calls it with the camera three.js draws with.  True when the colours changed.
   */
  update(camera?: THREE.Camera): boolean;
  /** The eye (mesh frame) the colours were last shaded toward, or null before the first shading. */
  lastEye(): THREE.Vector3 | null;
  /** The terms of the last relight (the rotated map's K best, or those given). */
  lastTerms(): WaveletTerms | null;
  /** The exit radiance drawn (V*3, linear, before exposure). */
  radiance(): Float32Array;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  dispose(): void;
}

/** Default K: prtkit.kinds.wavelet.relight.DEFAULT_TERMS (the page's DEFAULT_TERMS). */
const DEFAULT_TERMS = 200;

/** Row-major a x b of two row-major 3x3s. */
const mul3 = (a: number[], b: number[]) =>
  Array.from({ length: 9 }, (_, i) => a[3 * ((i / 3) | 0)] * b[i % 3] + a[3 * ((i / 3) | 0) + 1] * b[3 + (i % 3)] + a[3 * ((i / 3) | 0) + 2] * b[6 + (i % 3)]);

/** A glossy wavelet .glb in memory (`prtkit bake ... --basis wavelet --material glossy -o model.glb`) as a PrtkitWaveletGlossy. */
export function prtkitWaveletGlossyFromBuffer(buffer: ArrayBuffer, name = "model.glb"): PrtkitWaveletGlossy {
  const bake = readWaveletGlossyGlb(buffer, name) as WaveletGlossyBake;
  const rows = rowsAsBake(bake); // the V R rows as a one-channel wavelet bake of V R "vertices"
  const shader = glossyShader(bake); // the local frames, once
  const M = 6 * bake.size * bake.size, V = bake.nVertices;
  const y = new Float32Array(3 * V * bake.rowsPerVertex);
  const colours = new Float32Array(3 * V);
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
  let relitKey = "", last: WaveletTerms | null = null, lastCamera: THREE.Camera | null = null;
  let shadedEye: THREE.Vector3 | null = null, rowsNew = false;
  const quat = new THREE.Quaternion(), scratch = new THREE.Vector3(), scratchScale = new THREE.Vector3(), m4 = new THREE.Matrix4();
  const eye = new THREE.Vector3(), inverseWorld = new THREE.Matrix4();

  const relight = () => {
    if (!light) return;
    mesh.matrixWorld.decompose(scratch, quat, scratchScale);
    const key = `${terms}|${weighting}|${quat.x},${quat.y},${quat.z},${quat.w}`;
    if (key === relitKey) return;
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
      if (!w) weights.set(weighting, (w = selectionWeights(bake.size, weighting, rows) as Float64Array));
      last = topK(cube, terms, w);
    }
    sparseProduct(rows, last.indices, last.values, y);
    relitKey = key;
    rowsNew = true;
  };

  const update = (camera?: THREE.Camera) => {
    if (camera) lastCamera = camera;
    if (!light || !lastCamera) return false;
    mesh.updateWorldMatrix(true, false);
    lastCamera.updateWorldMatrix(true, false);
    relight();
    eye.setFromMatrixPosition(lastCamera.matrixWorld).applyMatrix4(inverseWorld.copy(mesh.matrixWorld).invert());
    if (!rowsNew && shadedEye && shadedEye.equals(eye)) return false;
    shader.shade(y, [eye.x, eye.y, eye.z], colours);
    colourAttr.needsUpdate = true;
    shadedEye = (shadedEye ?? new THREE.Vector3()).copy(eye);
    rowsNew = false;
    return true;
  };

  const viewProj = common.uViewProj.value;
  mesh.onBeforeRender = (_renderer, _scene, camera) => {
    viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(mesh.matrixWorld);
    update(camera);
  };

  return {
    object: mesh, mesh, bake, cubeSize: bake.size, rowsPerVertex: bake.rowsPerVertex, centre, radius,
    kind: () => "wavelet_glossy",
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
        if (l !== light) relitKey = "";
        light = l;
        return;
      }
      if (!(l.width > 0 && l.height > 0) || l.rgba.length !== 4 * l.width * l.height) throw new RangeError(`light map: ${l.width}x${l.height} needs ${4 * l.width * l.height} RGBA floats`);
      const R = rotationOf(rotation);
      if (l !== light || R.some((x, i) => x !== lightR[i])) relitKey = "";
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
    lastEye: () => (shadedEye ? shadedEye.clone() : null),
    lastTerms: () => last,
    radiance: () => colours,
    setExposure(ev) {
      common.uExposureScale.value = Math.pow(2, ev);
    },
    dispose() {
      geometry.dispose();
      material.dispose();
    },
  };
}
