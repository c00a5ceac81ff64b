// Rasterised self-shadow of a skinned LDPRT animation on the GPU (WebGL2 through three.js), the page's twin of
// prtkit.kinds.ldprt.animate_raster.animate_ldprt(..., self_shadow="rasterize") (Kautz, Lehtinen & Aila 2004;
// docs/ldprt.md, "Animated self-shadow by rasterisation"; docs/viewer.md, "LDPRT bakes").  Per pose: skin on
// the CPU (ldprt_raster_math.skinPose), list the (receiver, triangle) pairs within the radius, rasterise them
// into the mask atlas (a 32 x 32 tile a vertex; a quad a pair), reduce each tile to the local transfer; per
// light: shade each vertex into a float texture that the draw's vertex shader reads (ldprt_raster_glsl.ts).
import * as THREE from "three";
import { ViewerError } from "../../core/errors.js";
import { shaderSource } from "../../core/shaders";
import { floatTexture, textureLayout } from "../../core/textures";
import type { LdprtInfo } from "./ldprt.js";
import { drawVert, QUAD_VERT, rasterFrag, rasterVert, reduceFrag, setupFrag, shadeFrag } from "./ldprt_raster_glsl";
import { HEMI_SIZE, hemiTables, pairGrid, pairs, type Pose, projectionSamples, sampleLight, skinPose } from "./ldprt_raster_math.js";
import type { LdprtScene } from "./ldprt_scene";

/** Largest atlas side in texels: 128 x 128 tiles (16,384 vertices) a batch, 16 MB of R8. */
const MAX_ATLAS = 4096;
/** Pairs a draw takes (more go in further draws into the same atlas); the setup targets hold that many. */
const PAIR_CHUNK = 1 << 18;
/** Texels a row of the pair texture and the setup targets. */
const PAIR_WIDTH = 2048;

export interface RasterShadow {
  /** The draw material: the skinned positions and the shaded radiance per vertex, prt.frag's tone map. */
  material: THREE.RawShaderMaterial;
  /** Shadow the pose the scene's skeleton stands in (rasterise and reduce), after ld.pose(t). */
  update(): void;
  /** Shade every vertex under the SH light `L` (order^2 rows of 3, row k at 3k + c) after update(). */
  shade(L: ArrayLike<number>): void;
  /** The last shade's linear radiance, V x 3 (a GPU read-back: tests and measurements). */
  readRadiance(): Float32Array;
  /** The cut-off radius (null: every triangle). */
  radius: number | null;
  /** Pairs rasterised by the last update. */
  pairs(): number;
  /** Milliseconds of each stage of one update and shade, each waited for by a read-back, and the raster's
   * fragments (measurements only). */
  profile(L: ArrayLike<number>): Record<string, number>;
}

/**
 * The radius of the rasterised shadows, as prtkit.kinds.ldprt.raster_shadow.raster_radius: `override`
 * (?rasterRadius=R), else the bake's max_distance, else null (every triangle); a ViewerError unless > 0.
 */
export function rasterRadius(meta: Record<string, unknown>, override: string | null, name: string): number | null {
  if (override !== null) {
    const r = Number(override);
    if (!(Number.isFinite(r) && r > 0)) throw new ViewerError("Bad URL parameter", `rasterRadius=${override}: expected a distance > 0`);
    return r;
  }
  const r = meta.max_distance;
  if (r === undefined || r === null) return null;
  if (!(typeof r === "number" && Number.isFinite(r) && r > 0)) throw new ViewerError("Unusable prtkit metadata", `${name}: max_distance ${JSON.stringify(r)}: expected a distance > 0`);
  return r;
}

/** Whether the bake's lobes carry an albedo other than 1 (raster_shadow.bake_albedo: its source_meta albedo). */
function carriesAlbedo(meta: Record<string, unknown>): boolean {
  const src = meta.source_meta;
  if (!src || typeof src !== "object") return false;
  const a = (src as Record<string, unknown>).albedo;
  return a !== undefined && a !== "1";
}

/** A pass over the first rows of its target (uRows: their fraction). */
const ROWS_VERT = `precision highp float;
uniform float uRows;
in vec3 position;
void main() { gl_Position = vec4(position.x, -1.0 + (position.y + 1.0) * uRows, 0.0, 1.0); }
`;

const rt = (w: number, h: number, type: THREE.TextureDataType, format: THREE.PixelFormat) => new THREE.WebGLRenderTarget(w, h, {
  type, format, depthBuffer: false, stencilBuffer: false, generateMipmaps: false,
  minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
});

function pass(fragmentShader: string, uniforms: Record<string, THREE.IUniform>, vertexShader = QUAD_VERT): THREE.RawShaderMaterial {
  return new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3, vertexShader, fragmentShader, uniforms,
    depthTest: false, depthWrite: false, blending: THREE.NoBlending, side: THREE.DoubleSide,
  });
}

/** The rasteriser for the LDPRT scene `ld` (its geometry's rest pose, skin and lobes); `maxTex`: the GPU's texture size. */
export function createRasterShadow(renderer: THREE.WebGLRenderer, ld: LdprtScene, info: LdprtInfo, radius: number | null, maxTex: number, name: string): RasterShadow {
  const { order, lobes, channels } = info;
  const n2 = order * order, quads = Math.ceil(n2 / 4);
  const geometry = ld.mesh.geometry;
  const V = ld.vertices;
  const copy = (a: string, size: number) => {
    const at = geometry.getAttribute(a), out = new Float64Array(at.count * size);
    for (let v = 0; v < at.count; v++) for (let k = 0; k < size; k++) out[size * v + k] = at.getComponent(v, k);
    return out;
  };
  const P = copy("position", 3), N = copy("normal", 3), JI = copy("aJoints", 4), WT = copy("aWeights", 4);
  const faces = Int32Array.from(geometry.index!.array as ArrayLike<number>);
  const T = faces.length / 3;
  if (V > 1 << 24 || T > 1 << 24) throw new ViewerError("The model is too large", `${name}: rasterised self-shadow takes up to 2^24 vertices and triangles`);

  // Data textures, updated per pose: positions, origins + frames; fixed: faces, cell directions, SH table.
  const posL = textureLayout(V, maxTex, `${name}: ${V} positions`), frameL = textureLayout(4 * V, maxTex, `${name}: ${V} frames`);
  const pose: Pose = {
    positions: new Float64Array(3 * V), normals: new Float64Array(3 * V),
    positionTexels: new Float32Array(4 * posL.width * posL.rows), frameTexels: new Float32Array(4 * frameL.width * frameL.rows),
  };
  const posTex = floatTexture(pose.positionTexels, posL.width, posL.rows);
  const frameTex = floatTexture(pose.frameTexels, frameL.width, frameL.rows);
  const faceL = textureLayout(Math.max(T, 1), maxTex, `${name}: ${T} triangles`);
  const faceData = new Float32Array(4 * faceL.width * faceL.rows);
  for (let t = 0; t < T; t++) faceData.set([faces[3 * t], faces[3 * t + 1], faces[3 * t + 2], 0], 4 * t);
  const faceTex = floatTexture(faceData, faceL.width, faceL.rows);
  const tables = hemiTables(order);
  const dirTex = floatTexture(tables.directions, HEMI_SIZE, HEMI_SIZE);
  const tableTex = floatTexture(tables.table, quads, HEMI_SIZE * HEMI_SIZE);

  // Targets: the mask atlas (a batch of vertices), the local transfer, the radiance.
  const side = Math.floor(Math.min(maxTex, MAX_ATLAS) / HEMI_SIZE);
  const tilesX = Math.min(side, Math.max(1, Math.ceil(Math.sqrt(V)))), tilesY = Math.min(side, Math.ceil(V / tilesX));
  const batch = tilesX * tilesY;
  const atlas = rt(tilesX * HEMI_SIZE, tilesY * HEMI_SIZE, THREE.UnsignedByteType, THREE.RedFormat);
  const tL = textureLayout(V * quads, maxTex, `${name}: the transfer of ${V} vertices`);
  const tTarget = rt(tL.width, tL.rows, THREE.FloatType, THREE.RGBAFormat);
  const radL = textureLayout(V, maxTex, `${name}: the radiance of ${V} vertices`);
  const radTarget = rt(radL.width, radL.rows, THREE.FloatType, THREE.RGBAFormat);
  const albL = textureLayout(V, maxTex, `${name}: the albedo of ${V} vertices`);
  const albedoData = new Float32Array(4 * albL.width * albL.rows).fill(1);
  const albedoTex = floatTexture(albedoData, albL.width, albL.rows);

  // The pairs of a draw (a texel each), their planes and boxes (SETUP, four targets), and the
  // raster pass over them: a quad (six corners) a pair, by gl_VertexID (the attribute only sets the count).
  const pairRows = Math.ceil(Math.max(PAIR_CHUNK, T) / PAIR_WIDTH);
  if (pairRows > maxTex) throw new ViewerError("The model is too large", `${name}: ${T} triangles do not fit the pair texture`);
  const pairBuf = new Float32Array(2 * PAIR_WIDTH * pairRows);
  const pairTex = new THREE.DataTexture(pairBuf, PAIR_WIDTH, pairRows, THREE.RGFormat, THREE.FloatType);
  pairTex.minFilter = pairTex.magFilter = THREE.NearestFilter;
  pairTex.generateMipmaps = false;
  const setup = new THREE.WebGLRenderTarget(PAIR_WIDTH, pairRows, {
    count: 4, type: THREE.FloatType, format: THREE.RGBAFormat, depthBuffer: false, stencilBuffer: false, generateMipmaps: false,
    minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
  });
  const setupMat = pass(setupFrag(), {
    uPos: { value: posTex }, uFrame: { value: frameTex }, uFaces: { value: faceTex }, uPairs: { value: pairTex },
    uPosWidth: { value: posL.width }, uFrameWidth: { value: frameL.width }, uFaceWidth: { value: faceL.width },
    uPairWidth: { value: PAIR_WIDTH }, uCount: { value: 0 }, uRows: { value: 1 },
  }, ROWS_VERT);
  const rasterGeom = new THREE.BufferGeometry();
  rasterGeom.setAttribute("position", new THREE.BufferAttribute(new Float32Array(6 * PAIR_WIDTH * pairRows), 1));
  rasterGeom.boundingSphere = new THREE.Sphere(new THREE.Vector3(), 1); // three sorts by it; the corners are no positions
  const rasterMat = pass(rasterFrag(), {
    uE0: { value: setup.textures[0] }, uE1: { value: setup.textures[1] }, uE2: { value: setup.textures[2] }, uBox: { value: setup.textures[3] },
    uDirs: { value: dirTex }, uPairWidth: { value: PAIR_WIDTH },
    uFirst: { value: 0 }, uTilesX: { value: tilesX }, uAtlas: { value: new THREE.Vector2(atlas.width, atlas.height) },
  }, rasterVert());
  const reduceMat = pass(reduceFrag(quads), {
    uMask: { value: atlas.texture }, uTable: { value: tableTex }, uWidth: { value: tL.width },
    uFirst: { value: 0 }, uCount: { value: 0 }, uTilesX: { value: tilesX },
  });
  const ps = projectionSamples(order);
  const sampled = new Float32Array(3 * ps.count);
  const sampleLightU = Array.from({ length: ps.count }, () => new THREE.Vector3());
  const shadeMat = pass(shadeFrag(order, ps.dirs, ps.count), {
    uT: { value: tTarget.texture }, uFrame: { value: frameTex }, uAlbedo: { value: albedoTex },
    uTWidth: { value: tL.width }, uFrameWidth: { value: frameL.width }, uAlbedoWidth: { value: albL.width },
    uWidth: { value: radL.width }, uCount: { value: V }, uSampleLight: { value: sampleLightU },
  });
  const defines = { PRT_ORDER: order, PRT_QUADS: quads, PRT_CHANNELS: channels };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3, vertexShader: drawVert(), fragmentShader: shaderSource("prt.frag", defines),
    uniforms: {
      uViewProj: { value: new THREE.Matrix4() }, uPos: { value: posTex }, uRadiance: { value: radTarget.texture },
      uPosWidth: { value: posL.width }, uRadWidth: { value: radL.width }, uExposureScale: { value: 1 }, uOutputLinear: { value: 0 },
    },
    side: THREE.DoubleSide,
  });

  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  const quadScene = (mat: THREE.Material) => {
    const s = new THREE.Scene(), m = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), mat);
    m.frustumCulled = false;
    s.add(m);
    return s;
  };
  const rasterScene = new THREE.Scene();
  const rasterMesh = new THREE.Mesh(rasterGeom, rasterMat);
  rasterMesh.frustumCulled = false;
  rasterScene.add(rasterMesh);
  const reduceScene = quadScene(reduceMat), shadeScene = quadScene(shadeMat), setupScene = quadScene(setupMat);

  /** Draw `scene` into `target`, cleared first when `clear`, leaving the renderer's own state as it was. */
  const draw = (scene: THREE.Scene, target: THREE.WebGLRenderTarget, clear: boolean) => {
    const prev = renderer.getRenderTarget(), auto = renderer.autoClear, colour = renderer.getClearColor(new THREE.Color()), alpha = renderer.getClearAlpha();
    renderer.setRenderTarget(target);
    renderer.autoClear = false;
    if (clear) { renderer.setClearColor(0x000000, 0); renderer.clear(true, false, false); }
    renderer.render(scene, camera);
    renderer.setRenderTarget(prev);
    renderer.autoClear = auto;
    renderer.setClearColor(colour, alpha);
  };

  let lastPairs = 0;
  const px = new Float32Array(4), pxByte = new Uint8Array(4);
  let marks: Record<string, number> | null = null;
  /** With `marks` (a profile): wait for the GPU, then add the time since `t0` to stage `name`. */
  const mark = (name: string, target: THREE.WebGLRenderTarget, t0: number) => {
    if (!marks) return;
    renderer.readRenderTargetPixels(target, 0, 0, 1, 1, target === atlas ? pxByte : px);
    marks[name] = (marks[name] ?? 0) + performance.now() - t0;
  };
  /** Rasterise and reduce the pose in `pose` (its textures uploaded). */
  const shadow = () => {
    posTex.needsUpdate = true;
    frameTex.needsUpdate = true;
    const grid = pairGrid(pose, faces, radius);
    lastPairs = 0;
    for (let first = 0; first < V; first += batch) {
      const last = Math.min(V, first + batch);
      let clear = true;
      for (let v = first; v < last || clear;) {
        let t0 = performance.now();
        const got = pairs(pose, faces, radius, v, last, grid, pairBuf);
        if (marks) { marks.pairs = (marks.pairs ?? 0) + performance.now() - t0; t0 = performance.now(); }
        v = got.next;
        lastPairs += got.count;
        const rows = Math.max(1, Math.ceil(got.count / PAIR_WIDTH));
        pairTex.needsUpdate = true;
        setupMat.uniforms.uCount.value = got.count;
        setupMat.uniforms.uRows.value = rows / pairRows;
        draw(setupScene, setup, false);
        mark("setup", setup, t0);
        if (marks) { // the fragments the raster pass will shade: the boxes' cells
          const box = new Float32Array(4 * PAIR_WIDTH * rows);
          renderer.readRenderTargetPixels(setup, 0, 0, PAIR_WIDTH, rows, box, undefined, 3);
          for (let i = 0; i < got.count; i++) if (box[4 * i] <= box[4 * i + 2]) marks.fragments = (marks.fragments ?? 0) + (box[4 * i + 2] - box[4 * i] + 1) * (box[4 * i + 3] - box[4 * i + 1] + 1);
        }
        t0 = performance.now();
        rasterGeom.setDrawRange(0, 6 * got.count);
        rasterMat.uniforms.uFirst.value = first;
        draw(rasterScene, atlas, clear);
        mark("raster", atlas, t0);
        clear = false;
      }
      const t0 = performance.now();
      reduceMat.uniforms.uFirst.value = first;
      reduceMat.uniforms.uCount.value = last - first;
      draw(reduceScene, tTarget, first === 0);
      mark("reduce", tTarget, t0);
    }
  };

  // The albedo the lobes carry (raster_shadow.bake_albedo): their rest DC over the rest pose's rasterised DC.
  if (carriesAlbedo(info.meta)) {
    skinPose(P, N, JI, WT, null, pose);
    shadow();
    const tq = new Float32Array(4 * tL.width * tL.rows);
    renderer.readRenderTargetPixels(tTarget, 0, 0, tL.width, tL.rows, tq);
    for (let c = 0; c < channels; c++) {
      const z = Array.from({ length: lobes }, (_, i) => geometry.getAttribute(`_ldprt_z${i}_${c}_0`));
      for (let v = 0; v < V; v++) {
        let dc = 0;
        for (const a of z) dc += a.getComponent(v, 0);
        const ratio = Math.min(Math.max(dc / Math.max(tq[4 * v * quads], 1e-6), 0), 1);
        for (let k = 0; k < 3; k++) if (channels === 3 ? k === c : true) albedoData[4 * v + k] = ratio;
      }
    }
    albedoTex.needsUpdate = true;
  }

  return {
    material,
    radius,
    update() {
      skinPose(P, N, JI, WT, ld.joints, pose);
      shadow();
    },
    shade(L) {
      sampleLight(ps, L, order, sampled);
      for (let s = 0; s < ps.count; s++) sampleLightU[s].set(sampled[3 * s], sampled[3 * s + 1], sampled[3 * s + 2]);
      draw(shadeScene, radTarget, false);
    },
    readRadiance() {
      const all = new Float32Array(4 * radL.width * radL.rows), out = new Float32Array(3 * V);
      renderer.readRenderTargetPixels(radTarget, 0, 0, radL.width, radL.rows, all);
      for (let v = 0; v < V; v++) for (let k = 0; k < 3; k++) out[3 * v + k] = all[4 * v + k];
      return out;
    },
    pairs: () => lastPairs,
    profile(L) {
      marks = {};
      let t0 = performance.now();
      skinPose(P, N, JI, WT, ld.joints, pose);
      marks.skin = performance.now() - t0;
      shadow();
      t0 = performance.now();
      this.shade(L);
      mark("shade", radTarget, t0);
      const out = marks;
      marks = null;
      return out;
    },
  };
}
