// What the two wavelet runtimes of the three.js module share (prtkit-three-wavelet.ts, prtkit-three-wavelet-
// glossy.ts): the vertex-colour mesh they draw, and the light: an equirect map in world space (or its terms),
// turned into the mesh's frame (L_mesh(w) = L(R_mesh w)), resampled on the cube, Haar, the K best terms
// (src/kinds/wavelet/wavelet.js, the steps of the page's worker), computed again only when the light, its
// rotation, K, the weighting or the mesh's rotation changed.
import * as THREE from "three";
import { decodeMap } from "../src/core/env_files";
import { colourMesh } from "../src/core/colour_mesh";
import { boundingSphere } from "../src/core/view_common";
import { cubeSampler, defaultSupersample, environmentCube, forwardHaar, selectionWeights, topK } from "../src/kinds/wavelet/wavelet.js";
import { IDENTITY, rotationOf, type LightRotation } from "./light";
import type { WaveletMap, WaveletTerms, WaveletWeighting } from "./prtkit-three-wavelet";

/** Default K: prtkit.kinds.wavelet.relight.DEFAULT_TERMS (the page's DEFAULT_TERMS). */
const DEFAULT_TERMS = 200;

/** Row-major a x b of two row-major 3x3s. */
const mul3 = (a: number[], b: number[]) =>
  Array.from({ length: 9 }, (_, i) => a[3 * ((i / 3) | 0)] * b[i % 3] + a[3 * ((i / 3) | 0) + 1] * b[3 + (i % 3)] + a[3 * ((i / 3) | 0) + 2] * b[6 + (i % 3)]);

/**
 * The mesh of a bake shaded per vertex on the CPU: aPosition, aColor (`colours`, V*3; set
 * `colourAttr.needsUpdate` when rewritten) drawn by vertex_color.vert + prt.frag, and its bounding sphere.
 */
export function namedColourMesh(bake: { positions: Float32Array; index: Uint32Array; nVertices: number }, name: string) {
  const { colours, colourAttr, geometry, material, common, mesh } = colourMesh(bake);
  mesh.name = name;
  const P = bake.positions;
  const { centre, radius } = boundingSphere((each) => { for (let i = 0; i < P.length; i += 3) each(P[i], P[i + 1], P[i + 2]); });
  return { colours, colourAttr, geometry, material, common, mesh, centre, radius };
}

/** An equirect .hdr or .exr map at `url` (as prtkit render --light reads it), for setLight. */
export async function loadWaveletMap(url: string): Promise<WaveletMap> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
  const map = decodeMap(decodeURIComponent(url.split("/").pop() || url), await r.arrayBuffer());
  return { rgba: map.rgba, width: map.width, height: map.height };
}

/**
 * The light of a wavelet bake of cube face size `size`: K (default min(200, 6 N^2)), the weighting, the map or
 * terms set, and `termsFor`, the light's K terms in the mesh's frame.  `selection` is the bake the transport
 * weighting reads (the bake itself, or a glossy bake's rows).
 */
export function waveletLight(size: number, selection: Parameters<typeof selectionWeights>[2]) {
  const M = 6 * size * size;
  let terms = Math.min(DEFAULT_TERMS, M), weighting: WaveletWeighting = "area";
  const weights = new Map<string, Float64Array>();
  let light: WaveletMap | WaveletTerms | null = null, lightR = IDENTITY;
  let sampler: ReturnType<typeof cubeSampler> | null = null, samplerFor = 0;
  let litKey = "", last: WaveletTerms | null = null;
  const quat = new THREE.Quaternion(), scratch = new THREE.Vector3(), scratchScale = new THREE.Vector3(), m4 = new THREE.Matrix4();
  return {
    M,
    /** Whether a light was set. */
    lit: () => light !== null,
    terms: () => terms,
    lastTerms: () => last,
    /** K (1..6 N^2) and the ranking of the terms, as prtkit relight --terms K --weighting W. */
    setTerms(k: number, w: WaveletWeighting = weighting) {
      if (!Number.isInteger(k) || k < 1 || k > M) throw new RangeError(`terms ${k}: expected an integer in 1..${M} (6 N^2 for N = ${size})`);
      if (!["area", "none", "transport"].includes(w)) throw new RangeError(`weighting ${w}: expected area, none or transport`);
      terms = k;
      weighting = w;
    },
    /** A map in world space turned by `rotation` first, or the terms themselves (in the mesh's frame). */
    setLight(l: WaveletMap | WaveletTerms, rotation?: LightRotation) {
      if ("indices" in l) {
        if (l.values.length !== 3 * l.indices.length || l.indices.some((i) => i < 0 || i >= M)) throw new RangeError(`light terms: ${l.indices.length} indices in 0..${M - 1} and 3 values each`);
        if (l !== light) litKey = "";
        light = l;
        return;
      }
      if (!(l.width > 0 && l.height > 0) || l.rgba.length !== 4 * l.width * l.height) throw new RangeError(`light map: ${l.width}x${l.height} needs ${4 * l.width * l.height} RGBA floats`);
      const R = rotationOf(rotation);
      if (l !== light || R.some((x, i) => x !== lightR[i])) litKey = "";
      light = l;
      lightR = R;
    },
    /**
     * The light's K terms for a mesh whose world matrix is `matrixWorld` (updated by the caller), or null when
     * there is no light or nothing changed since the last terms returned.
     */
    termsFor(matrixWorld: THREE.Matrix4): WaveletTerms | null {
      if (!light) return null;
      matrixWorld.decompose(scratch, quat, scratchScale);
      const key = `${terms}|${weighting}|${quat.x},${quat.y},${quat.z},${quat.w}`;
      if (key === litKey) return null;
      if ("indices" in light) {
        last = light;
      } else {
        const m = m4.makeRotationFromQuaternion(quat).elements; // column-major: R_mesh^T row-major is its columns
        const R = mul3([m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]], lightR);
        if (!sampler || samplerFor !== light.height) {
          sampler = cubeSampler(size, defaultSupersample(light.height, size));
          samplerFor = light.height;
        }
        const cube = environmentCube(light.rgba, light.width, light.height, R, sampler);
        forwardHaar(cube, size);
        let w = weights.get(weighting);
        if (!w) weights.set(weighting, (w = selectionWeights(size, weighting, selection) as Float64Array));
        last = topK(cube, terms, w);
      }
      litKey = key;
      return last;
    },
  };
}
