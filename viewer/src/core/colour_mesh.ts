// The mesh of a page or runtime that shades its vertices on the CPU (the wavelet kinds' pages and three.js
// runtimes): one vertex colour per vertex, drawn by vertex_color.vert + prt.frag as prtkit.render.ColorMesh draws it.
import * as THREE from "three";
import { vertexColorMaterial } from "./view_common";

/**
 * A mesh of `positions` (V*3) and triangle `index`, with aPosition and aColor (`colours`, V*3 linear radiance,
 * rewritten per relight: set `colourAttr.needsUpdate`); `common` holds the material's shared uniforms.
 */
export function colourMesh(bake: { positions: Float32Array; index: Uint32Array; nVertices: number }) {
  const colours = new Float32Array(3 * bake.nVertices);
  const colourAttr = new THREE.BufferAttribute(colours, 3).setUsage(THREE.DynamicDrawUsage);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("aPosition", new THREE.BufferAttribute(bake.positions, 3));
  geometry.setAttribute("aColor", colourAttr);
  geometry.setIndex(new THREE.BufferAttribute(bake.index, 1));
  const { material, common } = vertexColorMaterial();
  const mesh = new THREE.Mesh(geometry, material);
  mesh.frustumCulled = false; // drawn with aPosition only: three's bounds would be empty
  return { colours, colourAttr, geometry, material, common, mesh };
}
