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
import { sparseProduct } from "../src/kinds/wavelet/wavelet.js";
import { glossyShader, readWaveletGlossyGlb, rowsAsBake, type WaveletGlossyBake } from "../src/kinds/wavelet_glossy/wavelet_glossy.js";
import type { PrtkitWaveletLit } from "./prtkit-three-wavelet";
import { loadWaveletMap, namedColourMesh, waveletLight } from "./wavelet-light";

export type { WaveletGlossyBake };

export interface PrtkitWaveletGlossy extends PrtkitWaveletLit {
  bake: WaveletGlossyBake;
  kind(): "wavelet_glossy";
  /** R, the transfer rows a vertex holds (the diffuse row when there is one, then the K BRDF terms). */
  rowsPerVertex: number;
  /**
   * Relight the rows if the light, its rotation, K or the mesh's rotation changed, and shade toward `camera`'s
   * eye (in the mesh's frame; default: the camera of the last draw) if it or the rows moved.  The mesh's draw
   * calls it with the camera three.js draws with.  True when the colours changed.
   */
  update(camera?: THREE.Camera): boolean;
  /** The eye (mesh frame) the colours were last shaded toward, or null before the first shading. */
  lastEye(): THREE.Vector3 | null;
  /** The exit radiance drawn (V*3, linear, before exposure). */
  radiance(): Float32Array;
}

/** A glossy wavelet .glb in memory (`prtkit bake ... --basis wavelet --material glossy -o model.glb`) as a PrtkitWaveletGlossy. */
export function prtkitWaveletGlossyFromBuffer(buffer: ArrayBuffer, name = "model.glb"): PrtkitWaveletGlossy {
  const bake = readWaveletGlossyGlb(buffer, name) as WaveletGlossyBake;
  const rows = rowsAsBake(bake); // the V R rows as a one-channel wavelet bake of V R "vertices"
  const shader = glossyShader(bake); // the local frames, once
  const y = new Float32Array(3 * bake.nVertices * bake.rowsPerVertex);
  const { colours, colourAttr, geometry, material, common, mesh, centre, radius } = namedColourMesh(bake, name);
  const lit = waveletLight(bake.size, rows);
  let lastCamera: THREE.Camera | null = null;
  let shadedEye: THREE.Vector3 | null = null, rowsNew = false;
  const eye = new THREE.Vector3(), inverseWorld = new THREE.Matrix4();

  const relight = () => {
    const t = lit.termsFor(mesh.matrixWorld);
    if (!t) return;
    sparseProduct(rows, t.indices, t.values, y);
    rowsNew = true;
  };

  const update = (camera?: THREE.Camera) => {
    if (camera) lastCamera = camera;
    if (!lit.lit() || !lastCamera) return false;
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
    terms: lit.terms,
    setTerms: lit.setTerms,
    setLight: lit.setLight,
    loadLight: loadWaveletMap,
    update,
    lastEye: () => (shadedEye ? shadedEye.clone() : null),
    lastTerms: lit.lastTerms,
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
