// The three.js materials and mesh of an SH bake: RawShaderMaterials on the
// GLSL shared with `prtkit render` (src/prtkit/runtimes/glsl, core/shaders.ts), with the
// defines and uniforms prtkit.render feeds them:
// * dense diffuse: prt_diffuse.vert, B = T . L (prtkit.render.gl.PrtMesh);
// * dense glossy: prt_glossy.vert, transfer matrices and the material's
//   per-band factors, toward the eye (prtkit.render.glossy.GlossyPrtMesh);
// * CPCA-compressed: prt_cpca.vert, per vertex a cluster and M weights, per
//   frame the K * (M + 1) cluster light products (prtkit.render.cpca_gl.CpcaPrtMesh);
// * the environment behind the mesh: background.vert/.frag (core/view_common.ts).
import * as THREE from "three";
import { ViewerError } from "../../core/errors.js";
import { shaderSource } from "../../core/shaders";
import { floatTexture, indexTexture, textureLayout, type IndexTexture } from "../../core/textures";
import { backgroundMaterial } from "../../core/view_common";
import { clusterLightTexels } from "../../math/cpca.js";
import { diffuseFactors, lobeFactors } from "../../math/glossy.js";
import { setReader, type Bake } from "./bake_glb.js";

export interface PrtMaterials {
  /** The mesh material that draws `set`: the compressed one for a compressed bake's mode, else the dense one. */
  materialFor(set: string): THREE.RawShaderMaterial;
  isCompressedSet(set: string): boolean;
  background: THREE.RawShaderMaterial;
  /** The rotated SH light L (order^2 rows of RGB) and its rotation R (row-major), as drawn for `set`. */
  setLight(L: Float64Array, R: number[], set: string): void;
  setView(viewProj: THREE.Matrix4, eye: THREE.Vector3): void;
  setExposure(scale: number): void;
}

/** ViewerError unless the GPU has the vertex uniforms a bake of this order needs. */
export function checkUniformBudget(bake: Bake, maxVecs: number): void {
  // uLight, plus uDiffuseFactors/uLobeFactors (a vector each element, conservatively) for glossy.
  const uniformVecs = 3 * bake.quads + (bake.glossy ? 2 * bake.order + 3 : 0);
  if (uniformVecs + 8 > maxVecs) {
    throw new ViewerError("The bake's order is too high for this GPU", `order ${bake.order} needs ${uniformVecs} vec4 uniforms, the GPU has ${maxVecs}`);
  }
}

/**
 * Transfer texels of one dense set (prtkit.render.gl.transfer_texture): vectors in the layout of
 * prt_diffuse.vert (prtkit.render.gl._pack_transfer), matrices in that of prt_glossy.vert
 * (prtkit.render.glossy.pack_matrices).  Both are "rows" of order^2 floats, each padded to
 * whole texels: C rows a vertex (T[v, c]) or C * order^2 (M[v, c, i]).  The VEC4 attributes
 * hold the same rows back to back (docs/format-bake.md).
 */
export function transferTexture(bake: Bake, set: string, maxSize: number): IndexTexture {
  const V = bake.nVertices, Q = bake.quads, n2 = bake.order * bake.order;
  const rowsPerVertex = bake.glossy ? bake.channels * n2 : bake.channels;
  const { width, rows } = textureLayout(V * rowsPerVertex * Q, maxSize, `transfer of ${V} vertices x ${rowsPerVertex * Q} texels`);
  const data = new Float32Array(rows * width * 4);
  const read = setReader(bake, set);
  const flat = new Float32Array(rowsPerVertex * n2);
  for (let v = 0; v < V; v++) {
    read(v, flat);
    const base = v * rowsPerVertex * Q * 4;
    for (let r = 0; r < rowsPerVertex; r++) for (let k = 0; k < n2; k++) data[base + r * Q * 4 + k] = flat[r * n2 + k];
  }
  return { tex: floatTexture(data, width, rows), width, data };
}

export function createMaterials(bake: Bake, maxTex: number): PrtMaterials {
  const { quads, glossy, compressed } = bake;
  const isCompressedSet = (s: string) => compressed !== null && s === bake.meta.mode;
  const lightUniform = new Float32Array(3 * quads * 4);
  // Shared by the dense and the compressed material.
  const common: Record<string, THREE.IUniform> = {
    uViewProj: { value: new THREE.Matrix4() },
    uExposureScale: { value: 1 },
    uOutputLinear: { value: 0 },
  };

  // Transfer sets: one texture each, built on first use.
  const textures = new Map<string, IndexTexture>();
  const textureOf = (s: string) => {
    let t = textures.get(s);
    if (!t) textures.set(s, (t = transferTexture(bake, s, maxTex)));
    return t;
  };
  // The dense material: the defines and uniforms of prtkit.render.gl.PrtMesh / prtkit.render.glossy.GlossyPrtMesh.draw.
  let dense: THREE.RawShaderMaterial | null = null;
  const denseMaterialFor = (set: string) => {
    if (!dense) {
      const defines: Record<string, number> = glossy
        ? { PRT_CHANNELS: bake.channels, PRT_QUADS: quads, PRT_ORDER: bake.order }
        : { PRT_CHANNELS: bake.channels, PRT_QUADS: quads };
      const uniforms: Record<string, THREE.IUniform> = {
        ...common,
        uTransfer: { value: null },
        uTexWidth: { value: 0 },
        uLight: { value: lightUniform },
      };
      if (glossy) {
        // float32 like GlossyPrtMesh.draw's .astype(np.float32); uEye follows the camera every frame.
        uniforms.uEye = { value: new THREE.Vector3() };
        uniforms.uDiffuseFactors = { value: Float32Array.from(diffuseFactors(bake.order)) };
        uniforms.uLobeFactors = { value: Float32Array.from(lobeFactors(glossy, bake.order)) };
        uniforms.uDiffuse = { value: new THREE.Vector3(...glossy.diffuse) };
        uniforms.uSpecular = { value: new THREE.Vector3(...glossy.specular) };
      }
      dense = new THREE.RawShaderMaterial({
        glslVersion: THREE.GLSL3,
        vertexShader: shaderSource(glossy ? "prt_glossy.vert" : "prt_diffuse.vert", defines),
        fragmentShader: shaderSource("prt.frag", defines),
        uniforms,
        side: THREE.DoubleSide, // prtkit render draws without face culling
      });
    }
    const t = textureOf(set);
    dense.uniforms.uTransfer.value = t.tex;
    dense.uniforms.uTexWidth.value = t.width;
    return dense;
  };

  // The compressed material: prt_cpca.vert fed as prtkit.render.cpca_gl.CpcaPrtMesh feeds it. The
  // per-vertex texture (cluster, weights as stored) is uploaded once; the cluster-light texture
  // (K * (M + 1) texels) is refilled from the rotated light every frame (setLight).
  let cpca: THREE.RawShaderMaterial | null = null;
  let clusterTex: IndexTexture | null = null;
  if (compressed) {
    const { clusters: K, pca: M } = compressed.ct;
    const vertexTex = indexTexture(compressed.vertexData, maxTex, `the compressed data of ${bake.nVertices} vertices`);
    clusterTex = indexTexture(new Float32Array(K * (M + 1) * 4), maxTex, "the cluster light");
    const defines = { PRT_PCA: M, PRT_VQUADS: compressed.vquads };
    cpca = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaderSource("prt_cpca.vert", defines),
      fragmentShader: shaderSource("prt.frag", defines),
      uniforms: {
        ...common,
        uVertexData: { value: vertexTex.tex },
        uTexWidth: { value: vertexTex.width },
        uClusterLight: { value: clusterTex.tex },
        uClusterTexWidth: { value: clusterTex.width },
      },
      side: THREE.DoubleSide,
    });
  }

  const background = backgroundMaterial();

  const rotation = new THREE.Matrix3();
  const n2 = bake.order * bake.order;
  return {
    materialFor: (set) => (isCompressedSet(set) && cpca ? cpca : denseMaterialFor(set)),
    isCompressedSet,
    background,
    setLight(L, R, set) {
      // Packed as gl.py's _pack_light.
      lightUniform.fill(0);
      for (let c = 0; c < 3; c++) for (let k = 0; k < n2; k++) lightUniform[c * quads * 4 + k] = L[3 * k + c];
      if (compressed && clusterTex && isCompressedSet(set)) {
        // The per-frame CPU work of a compressed bake: K * (M + 1) products (CpcaPrtMesh.draw's cluster_light).
        clusterLightTexels(compressed.ct, L, clusterTex.data, compressed.tables);
        clusterTex.tex.needsUpdate = true;
      }
      // Matrix3.elements is column-major: filling it with R's rows makes the GLSL matrix R^T = uEnvFromWorld.
      rotation.fromArray(R);
      background.uniforms.uEnvFromWorld.value = rotation;
    },
    setView(viewProj, eye) {
      common.uViewProj.value.copy(viewProj);
      background.uniforms.uInvViewProj.value.copy(viewProj).invert();
      background.uniforms.uEye.value.copy(eye);
      // Glossy: each vertex's view direction is toward the eye (GlossyPrtMesh.draw: uEye = camera.eye).
      if (glossy && dense) dense.uniforms.uEye.value.copy(eye);
    },
    setExposure(scale) {
      common.uExposureScale.value = scale;
      background.uniforms.uExposureScale.value = scale;
    },
  };
}

/** The PRT mesh: positions (and normals for glossy) as attributes; the transfer comes from textures. */
export function prtMesh(bake: Bake, material: THREE.Material): THREE.Mesh {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("aPosition", new THREE.BufferAttribute(bake.positions, 3));
  if (bake.normals) geometry.setAttribute("aNormal", new THREE.BufferAttribute(bake.normals, 3));
  geometry.setIndex(bake.index);
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false;
  return mesh;
}
