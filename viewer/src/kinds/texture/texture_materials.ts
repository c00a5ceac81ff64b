// The material and mesh of a texture-space bake (texture_bake.js): the same GLSL
// as prtkit.runtimes.gl.texture_gl.TexturePrtMesh (runtimes/glsl/prt_texture.vert
// and .frag), the transfer layers as an RGBA16F DataArrayTexture, GL_LINEAR,
// clamp to edge, and the light packed as prt_diffuse.vert's uLight.  The page is
// the SH page (kinds/sh/sh_view.ts) with TEXTURE_DRAWING; the background comes
// from kinds/sh/materials.ts unchanged.
import * as THREE from "three";
import { shaderSource } from "../../core/shaders";
import type { Bake } from "../sh/bake_glb.js";
import { createMaterials, type PrtMaterials } from "../sh/materials";
import type { Drawing } from "../sh/sh_view";
import type { TransferLayers } from "./texture_bake.js";

export type TextureBake = Bake & { texture: TransferLayers };

export function createTextureMaterials(bake: TextureBake, maxTex: number): PrtMaterials {
  const base = createMaterials(bake, maxTex); // the background; its dense material is never built
  const { width, height, layers, data } = bake.texture;
  const tex = new THREE.DataArrayTexture(data, width, height, layers);
  tex.format = THREE.RGBAFormat;
  tex.type = THREE.HalfFloatType;
  tex.minFilter = tex.magFilter = THREE.LinearFilter;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  const quads = bake.quads, n2 = bake.order * bake.order;
  const light = new Float32Array(3 * quads * 4);
  const defines = { PRT_CHANNELS: bake.channels, PRT_QUADS: quads };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("prt_texture.vert", defines),
    fragmentShader: shaderSource("prt_texture.frag", defines),
    uniforms: {
      uViewProj: { value: new THREE.Matrix4() },
      uExposureScale: { value: 1 },
      uOutputLinear: { value: 0 },
      uTransfer: { value: tex },
      uLight: { value: light },
    },
    side: THREE.DoubleSide,
  });
  return {
    ...base,
    materialFor: () => material,
    isCompressedSet: () => false,
    setLight(L, R, set) {
      base.setLight(L, R, set);
      light.fill(0);
      for (let c = 0; c < 3; c++) for (let k = 0; k < n2; k++) light[c * quads * 4 + k] = L[3 * k + c];
    },
    setView(viewProj, eye) {
      base.setView(viewProj, eye);
      material.uniforms.uViewProj.value.copy(viewProj);
    },
    setExposure(scale) {
      base.setExposure(scale);
      material.uniforms.uExposureScale.value = scale;
    },
  };
}

/** The mesh of a texture bake: positions and UVs as attributes (texture_bake.js built the geometry). */
export function textureMesh(bake: TextureBake, material: THREE.Material): THREE.Mesh {
  const mesh = new THREE.Mesh(bake.geometry, material);
  mesh.frustumCulled = false;
  return mesh;
}

/** How the SH page draws a texture bake (kinds/index.ts hands it to startShViewer). */
export const TEXTURE_DRAWING: Drawing<TextureBake> = { materials: createTextureMaterials, mesh: textureMesh };
