// The GPU half of the wavelet shadow fields in the page (docs/dynamic.md, "Wavelet shadow fields"): WebGL2 GPGPU
// through the page's three.js renderer.  Pass 1 draws one fragment per (receiver vertex, block of BS texels) into
// an RGBA32F target: for each texel of its block, in order, V = prod_b (1 - O_b) over the blockers in order, O_b
// the 2 x 2 solid-angle-weighted nearest-texel reads of the field's sample pixels at (M^T d) scaled by the shell's
// perspective k, each read the 4-sample interpolation, the two shells blended (prtkit.relight.wavelet_lookup's
// kernel, texel by texel, with its cone, horizon and whole-blocker culls from the CPU plan of dynamic_wavelet.js);
// then the partial sum of L_p T_p V_p over the block.  Pass 2 adds each vertex's blocks in order; the result is
// read back (float32: the page's sums are float32 where Python's are float64, bounded in
// tests/viewer/test_viewer_wavelet_fields.py).  The lamps (wavelet source fields) add, per lamp other than the
// receiver, sum_q S_qc(q) V_q T_q to the same block sums: S the same kernel on the lamp's three radiance channels
// (no 1 - O), V the product of the blockers other than the lamp, kept per lamp in the same texel loop
// (prtkit.relight.wavelet_source_field; tests/viewer/test_viewer_wavelet_lamps.py).  Every array is a float32
// texture read by texelFetch (no filtering, no half floats): linear index i at (i % W, i / W).
import * as THREE from "three";
import { PLAN_VEC4 } from "./dynamic_wavelet.js";

/** What the GPU needs once: the fields' sample pixels, per vertex its normal, object and transfer row, the grids. */
export interface WaveletGpuScene {
  n: number;
  sub: number;
  fieldPixels: Float32Array[]; // the blockers' fields, then each lamp's three channels
  transfers: Float32Array[]; // per mesh, V x 6 N^2
  objects: { mesh: number; normals: Float32Array; vertices: number }[];
  dirs: Float64Array; // sub-texel directions (6 N^2 sub^2 x 3)
  weights: Float64Array; // their normalised weights
  centres: Float64Array; // texel centres (6 N^2 x 3)
  blockers: number; // NB: plan slots per vertex
  lampSkip: number[]; // per lamp slot (NS of them): the blocker slot of the lamp itself (not its own shadow), or -1
}

const texture = (data: Float32Array, w: number, h: number, format: THREE.PixelFormat) => {
  const t = new THREE.DataTexture(data, w, h, format, THREE.FloatType);
  t.minFilter = t.magFilter = THREE.NearestFilter;
  t.generateMipmaps = false;
  t.flipY = false;
  t.needsUpdate = true;
  return t;
};

/** Rows beyond the GPU's texture size: a RangeError the page reports as "too large" (a texture past it would
 * read back zeros: shadows and lamps gone without a word). */
function checkRows(h: number, max: number, what: string) {
  if (h > max) throw new RangeError(`${what} needs ${h} rows of texels, more than this GPU's ${max}`);
}

/** A W-wide float texture of `count` values of `per` components (1: R32F, 4: RGBA32F), zero-padded. */
function linearTexture(values: ArrayLike<number>, per: 1 | 4, W: number, max = Infinity, what = "a table") {
  const texels = Math.max(1, Math.ceil(values.length / per)), h = Math.ceil(texels / W);
  checkRows(h, max, what);
  const data = new Float32Array(W * h * per);
  data.set(values);
  return texture(data, W, h, per === 1 ? THREE.RedFormat : THREE.RGBAFormat);
}

const fragment1 = (d: Record<string, number | string>) => `
precision highp float; precision highp int; precision highp sampler2D;
#define W ${d.W}
#define M ${d.M}
#define NN ${d.n}
#define S2 ${d.S2}
#define BS ${d.BS}
#define BLOCKS ${d.BLOCKS}
#define VPR ${d.VPR}
#define NB ${d.NB}
#define NF ${d.NF}
#define PV ${PLAN_VEC4}
#define NS ${d.NS}
uniform sampler2D uPix, uPlan, uVert, uTrans, uLight, uDirs, uCent, uSrcPlan;
#if NS > 0
const int LAMP_SKIP[NS] = int[NS](${d.lampSkip});
#endif
uniform int uBase[NF];
uniform int uV;
out vec4 frag;
vec4 at4(sampler2D s, int i) { return texelFetch(s, ivec2(i % W, i / W), 0); }
float at1(sampler2D s, int i) { return texelFetch(s, ivec2(i % W, i / W), 0).r; }
// The 4-sample interpolation of one read: samples' pixels at q, weights w (the order of the blockers' reads).
float read4(ivec4 q, vec4 w) { return ((w.x * at1(uPix, q.x) + w.y * at1(uPix, q.y)) + w.z * at1(uPix, q.z)) + w.w * at1(uPix, q.w); }
int texelOf(float gx, float gy, float gz) {
  float ax = abs(gx), ay = abs(gy), az = abs(gz);
  int face = (ax >= ay && ax >= az) ? (gx > 0.0 ? 0 : 1) : (ay >= az ? (gy > 0.0 ? 2 : 3) : (gz > 0.0 ? 4 : 5));
  float sc = face == 0 ? -gz : (face == 1 ? gz : (face == 5 ? -gx : gx));
  float tc = face == 2 ? gz : (face == 3 ? -gz : -gy);
  float ma = face < 2 ? ax : (face < 4 ? ay : az);
  if (ma == 0.0) ma = 1.0;
  int col = clamp(int(floor(0.5 * (sc / ma + 1.0) * float(NN))), 0, NN - 1);
  int row = clamp(int(floor(0.5 * (tc / ma + 1.0) * float(NN))), 0, NN - 1);
  return (face * NN + row) * NN + col;
}
void main() {
  int x = int(gl_FragCoord.x), y = int(gl_FragCoord.y);
  int v = y * VPR + x / BLOCKS, blk = x - (x / BLOCKS) * BLOCKS;
  if (v >= uV) { frag = vec4(0.0); return; }
  vec4 nv = at4(uVert, 2 * v), iv = at4(uVert, 2 * v + 1);
  int p0 = blk * BS;
  float vis[BS];
  for (int k = 0; k < BS; k++) vis[k] = 1.0;
#if NS > 0
  float visS[NS * BS]; // per lamp: the blockers but the lamp itself
  for (int k = 0; k < NS * BS; k++) visS[k] = 1.0;
#endif
  for (int b = 0; b < NB; b++) {
    int pb = (v * NB + b) * PV;
    vec4 e = at4(uPlan, pb + 4);
    if (e.x == 0.0 && e.y == 0.0) continue; // no blocker in this slot, or culled whole: O = 0
    ivec4 id0 = ivec4(at4(uPlan, pb)), id1 = ivec4(at4(uPlan, pb + 1));
    vec4 sw0 = at4(uPlan, pb + 2), sw1 = at4(uPlan, pb + 3);
    vec4 m0 = at4(uPlan, pb + 5), m1 = at4(uPlan, pb + 6), m2 = at4(uPlan, pb + 7), ax = at4(uPlan, pb + 8);
    // M row-major: m00 m01 m02 m10 | m11 m12 m20 m21 | m22 lim
    float m00 = m0.x, m01 = m0.y, m02 = m0.z, m10 = m0.w, m11 = m1.x, m12 = m1.y, m20 = m1.z, m21 = m1.w, m22 = m2.x;
    float lim = m2.y;
    int base = uBase[int(ax.w)];
    for (int k = 0; k < BS; k++) {
      int p = p0 + k;
      vec3 c = at4(uCent, p).xyz;
      if ((c.x * ax.x + c.y * ax.y) + c.z * ax.z < lim) continue;
      if ((c.x * nv.x + c.y * nv.y) + c.z * nv.z < nv.w) continue;
      float o = 0.0;
      for (int s = 0; s < 2; s++) {
        float wsh = s == 0 ? e.x : e.y;
        if (wsh == 0.0) continue;
        float kk = s == 0 ? e.z : e.w;
        ivec4 a = s == 0 ? id0 : id1;
        vec4 w = s == 0 ? sw0 : sw1;
        a = base + a * M;
        float acc = 0.0;
        for (int j = 0; j < S2; j++) {
          vec4 dw = at4(uDirs, p * S2 + j);
          float gx = -(((dw.x * m00 + dw.y * m10) + dw.z * m20) * kk);
          float gy = (dw.x * m01 + dw.y * m11) + dw.z * m21;
          float gz = ((dw.x * m02 + dw.y * m12) + dw.z * m22) * kk;
          int t = texelOf(gx, gy, gz);
          float r = ((w.x * at1(uPix, a.x + t) + w.y * at1(uPix, a.y + t)) + w.z * at1(uPix, a.z + t)) + w.w * at1(uPix, a.w + t);
          acc = acc + r * dw.w;
        }
        o = o + wsh * acc;
      }
      vis[k] = vis[k] * (1.0 - o);
#if NS > 0
      for (int s = 0; s < NS; s++) if (LAMP_SKIP[s] != b) visS[s * BS + k] = visS[s * BS + k] * (1.0 - o);
#endif
    }
  }
  int obj = int(iv.x), row = int(iv.y);
  vec3 sum = vec3(0.0);
  for (int k = 0; k < BS; k++) {
    int p = p0 + k;
    sum = sum + (vis[k] * at1(uTrans, row * M + p)) * at4(uLight, obj * M + p).rgb;
  }
#if NS > 0
  // The lamps (prtkit.relight.wavelet_source_field): B_c += sum_q S_qc (T_q V_q), S the blockers' kernel on the
  // lamp's three radiance channels (no 1 - O), V the blockers but the receiver and the lamp.
  for (int sl = 0; sl < NS; sl++) {
    int pb = (v * NS + sl) * PV;
    vec4 e = at4(uSrcPlan, pb + 4);
    if (e.x == 0.0 && e.y == 0.0) continue; // the receiver itself, or the lamp culled whole
    ivec4 id0 = ivec4(at4(uSrcPlan, pb)), id1 = ivec4(at4(uSrcPlan, pb + 1));
    vec4 sw0 = at4(uSrcPlan, pb + 2), sw1 = at4(uSrcPlan, pb + 3);
    vec4 m0 = at4(uSrcPlan, pb + 5), m1 = at4(uSrcPlan, pb + 6), m2 = at4(uSrcPlan, pb + 7), ax = at4(uSrcPlan, pb + 8);
    float m00 = m0.x, m01 = m0.y, m02 = m0.z, m10 = m0.w, m11 = m1.x, m12 = m1.y, m20 = m1.z, m21 = m1.w, m22 = m2.x;
    float lim = m2.y;
    int fi = int(ax.w);
    ivec3 base = ivec3(uBase[fi], uBase[fi + 1], uBase[fi + 2]);
    for (int k = 0; k < BS; k++) {
      int p = p0 + k;
      vec3 c = at4(uCent, p).xyz;
      if ((c.x * ax.x + c.y * ax.y) + c.z * ax.z < lim) continue;
      if ((c.x * nv.x + c.y * nv.y) + c.z * nv.z < nv.w) continue;
      vec3 r3 = vec3(0.0);
      for (int s = 0; s < 2; s++) {
        float wsh = s == 0 ? e.x : e.y;
        if (wsh == 0.0) continue;
        float kk = s == 0 ? e.z : e.w;
        ivec4 a = (s == 0 ? id0 : id1) * M;
        vec4 w = s == 0 ? sw0 : sw1;
        vec3 acc = vec3(0.0);
        for (int j = 0; j < S2; j++) {
          vec4 dw = at4(uDirs, p * S2 + j);
          float gx = -(((dw.x * m00 + dw.y * m10) + dw.z * m20) * kk);
          float gy = (dw.x * m01 + dw.y * m11) + dw.z * m21;
          float gz = ((dw.x * m02 + dw.y * m12) + dw.z * m22) * kk;
          ivec4 q = a + texelOf(gx, gy, gz);
          acc = acc + vec3(read4(base.x + q, w), read4(base.y + q, w), read4(base.z + q, w)) * dw.w;
        }
        r3 = r3 + wsh * acc;
      }
      sum = sum + (at1(uTrans, row * M + p) * visS[sl * BS + k]) * r3;
    }
  }
#endif
  frag = vec4(sum, 1.0);
}`;

const fragment2 = (d: Record<string, number>) => `
precision highp float; precision highp int; precision highp sampler2D;
uniform sampler2D uPart;
uniform int uV;
out vec4 frag;
void main() {
  int x = int(gl_FragCoord.x), y = int(gl_FragCoord.y);
  if (y * ${d.VPR} + x >= uV) { frag = vec4(0.0); return; }
  vec3 sum = vec3(0.0);
  for (int k = 0; k < ${d.BLOCKS}; k++) sum = sum + texelFetch(uPart, ivec2(x * ${d.BLOCKS} + k, y), 0).rgb;
  frag = vec4(sum, 1.0);
}`;

const VERTEX = "in vec3 position;\nvoid main() { gl_Position = vec4(position.xy, 0.0, 1.0); }";

/** The two passes, built once for a scene; `shade` runs a frame's plan and lights and returns radiance (Vtot x 3). */
export function waveletGpu(renderer: THREE.WebGLRenderer, sc: WaveletGpuScene) {
  if (!renderer.extensions.has("EXT_color_buffer_float")) throw new Error("this WebGL2 cannot render to float textures (EXT_color_buffer_float)");
  const MAX = renderer.capabilities.maxTextureSize, W = Math.min(4096, MAX);
  const n = sc.n, M = 6 * n * n, S2 = sc.sub * sc.sub;
  const BS = Math.min(64, n * n), BLOCKS = M / BS, VPR = Math.max(1, Math.floor(W / BLOCKS));
  const V = sc.objects.reduce((a, o) => a + o.vertices, 0), rows = Math.ceil(V / VPR);
  checkRows(rows, MAX, `${V} receivers`);
  // Static data: the fields' pixels back to back, per vertex (normal, horizon cosine) and (object, transfer row).
  const bases: number[] = [];
  let total = 0;
  for (const f of sc.fieldPixels) { bases.push(total); total += f.length; }
  const pix = new Float32Array(Math.max(1, total));
  sc.fieldPixels.forEach((f, i) => pix.set(f, bases[i]));
  const meshRow: number[] = [];
  let rowsSoFar = 0;
  sc.transfers.forEach((t) => { meshRow.push(rowsSoFar); rowsSoFar += t.length / M; });
  const trans = new Float32Array(Math.max(1, rowsSoFar * M));
  sc.transfers.forEach((t, i) => trans.set(t, meshRow[i] * M));
  const vert = new Float32Array(8 * V), hlim = -Math.sin(2 / n);
  let g = 0;
  sc.objects.forEach((o, i) => {
    for (let v = 0; v < o.vertices; v++, g++) {
      vert.set([o.normals[3 * v], o.normals[3 * v + 1], o.normals[3 * v + 2], hlim, i, meshRow[o.mesh] + v, 0, 0], 8 * g);
    }
  });
  const dirs = new Float32Array(4 * M * S2), cent = new Float32Array(4 * M);
  for (let q = 0; q < M * S2; q++) dirs.set([sc.dirs[3 * q], sc.dirs[3 * q + 1], sc.dirs[3 * q + 2], sc.weights[q]], 4 * q);
  for (let p = 0; p < M; p++) cent.set([sc.centres[3 * p], sc.centres[3 * p + 1], sc.centres[3 * p + 2], 0], 4 * p);
  const plan = linearTexture(new Float32Array(4 * PLAN_VEC4 * V * sc.blockers), 4, W, MAX, "the blockers' plan");
  const NS = sc.lampSkip.length;
  const srcPlan = linearTexture(new Float32Array(4 * PLAN_VEC4 * V * NS), 4, W, MAX, "the lamps' plan");
  const light = linearTexture(new Float32Array(4 * M * sc.objects.length), 4, W, MAX, "the objects' lights");
  const uniforms = {
    uPix: { value: linearTexture(pix, 1, W, MAX, "the fields' pixels") }, uPlan: { value: plan },
    uVert: { value: linearTexture(vert, 4, W, MAX, "the receivers") },
    uTrans: { value: linearTexture(trans, 1, W, MAX, "the transfer") }, uLight: { value: light },
    uDirs: { value: linearTexture(dirs, 4, W, MAX, "the sub-texel directions") },
    uCent: { value: linearTexture(cent, 4, W, MAX, "the texel centres") }, uSrcPlan: { value: srcPlan }, uBase: { value: bases.length ? bases : [0] }, uV: { value: V },
  };
  const defs = { W, M, n, S2, BS, BLOCKS, VPR, NB: sc.blockers, NF: Math.max(1, bases.length), NS };
  const pass = (fragmentShader: string, u: Record<string, THREE.IUniform>) => {
    const m = new THREE.RawShaderMaterial({ vertexShader: VERTEX, fragmentShader, uniforms: u, glslVersion: THREE.GLSL3, depthTest: false, depthWrite: false });
    const mesh = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), m);
    mesh.frustumCulled = false;
    const scene = new THREE.Scene();
    scene.add(mesh);
    return scene;
  };
  const target = (w: number, h: number) => new THREE.WebGLRenderTarget(w, h, {
    type: THREE.FloatType, format: THREE.RGBAFormat, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, depthBuffer: false, generateMipmaps: false,
  });
  const part = target(VPR * BLOCKS, rows), sums = target(VPR, rows);
  const scene1 = pass(fragment1({ ...defs, lampSkip: sc.lampSkip.join(", ") }), uniforms), scene2 = pass(fragment2(defs), { uPart: { value: part.texture }, uV: { value: V } });
  const camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  const read = new Float32Array(4 * VPR * rows);
  const upload = (tex: THREE.DataTexture, values: Float32Array) => {
    (tex.image.data as Float32Array).set(values);
    tex.needsUpdate = true;
  };
  return {
    blocks: BLOCKS,
    /** Radiance (Vtot x 3, before albedo) of a frame's plans (framePlan) and lights; the GPU's ms with it. */
    shade(planValues: Float32Array, lightValues: Float32Array, srcPlanValues: Float32Array): { radiance: Float32Array; gpuMs: number } {
      const t0 = performance.now();
      upload(plan, planValues);
      if (NS) upload(srcPlan, srcPlanValues);
      upload(light, lightValues);
      const before = renderer.getRenderTarget();
      renderer.setRenderTarget(part);
      renderer.render(scene1, camera);
      renderer.setRenderTarget(sums);
      renderer.render(scene2, camera);
      renderer.readRenderTargetPixels(sums, 0, 0, VPR, rows, read);
      renderer.setRenderTarget(before);
      const radiance = new Float32Array(3 * V);
      for (let v = 0; v < V; v++) for (let c = 0; c < 3; c++) radiance[3 * v + c] = read[4 * v + c];
      return { radiance, gpuMs: performance.now() - t0 };
    },
  };
}
