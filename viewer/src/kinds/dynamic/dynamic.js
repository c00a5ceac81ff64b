// The per-frame shading of a dynamic scene (docs/dynamic.md, docs/viewer.md "Dynamic scenes"): a port of
// prtkit.bakes.scene.shade_frame with --method ol (Ren et al. 2006).  Per receiver vertex, in the receiver's
// own frame: the summed log-visibility of the other objects' blocker spheres (the tabulated zonal log* of
// prtkit.sh.exponentiation.log_visibility_table at the sphere's angular radius, pointed at it with Y_lm),
// the OL exponential with DC isolation (prtkit.sh.exponentiation._ol), then B_c = sum_ijk G_ijk T_i V_j L_kc
// (prtkit.relight.dynamic.shade_shadowed) as T . (M_c V), M_c[i][j] = sum_k G_ijk L_kc per object and frame.
// Local (KHR_lights_punctual point / spot) lights as prtkit.relight.dynamic.local_light_field: per object the
// light's SH at the object's centre and its 3 x n^2 gradient (prtkit.lights.gradient.point_light, analytic),
// extrapolated to each vertex (Annen et al. 2004, eq. 5) and added to the distant light before the product.
// With method "fields" (prtkit animate --shadows fields -o OUT.glb) the blockers are the other objects'
// shadow fields instead (dynamic_fields.js, prtkit.kinds.dynamic.fields.shade_frame_fields): V is their SH
// product at the vertex, then the same T . (M_c V).
import { ViewerError } from "../../core/errors.js";
import { glbChunks } from "../../core/glb.js";
import { rotateSH } from "../../math/sh_rotation.js";
import { fieldVisibility, posedBlockers } from "./dynamic_fields.js";
import { checkSources } from "./dynamic_sources.js";

export const DYNAMIC_FORMAT = "prtkit-dynamic-scene";
export const DYNAMIC_VERSION = 1;
const SQRT_4PI = Math.sqrt(4 * Math.PI);

/**
 * @typedef {{ format: string, version: number, order: number, channels: number, method: string,
 *   objects: { node: number, mesh: number }[],
 *   meshes: { vertices: number, albedo: boolean, centers: number[], radii: number[], center?: number[], field?: number, source?: number, selfLight?: boolean }[],
 *   log_visibility: { alpha_max: number, size: number, zonal: number[] },
 *   gaunt: { ijk: number[], values: number[] }, lights?: LightDef[],
 *   fields?: import("./dynamic_fields.js").FieldDef[], sources?: import("./dynamic_sources.js").SourceDef[] }} DynamicInfo
 */

/**
 * The root extras.prtkit_dynamic of a .glb written by prtkit animate -o OUT.glb, or null.
 * @param {ArrayBuffer} buf
 * @returns {DynamicInfo | null}
 */
export function dynamicInfo(buf) {
  const info = glbChunks(buf)?.json?.extras?.prtkit_dynamic;
  return info && info.format === DYNAMIC_FORMAT ? info : null;
}

/**
 * @typedef {{ node: number, kind: string, color: number[], inner: number, outer: number }} LightDef
 *   a KHR_lights_punctual point or spot light as prtkit.io.gltf_scene parses it (colour x intensity)
 * @typedef {{ kind: string, pos: number[], color: number[], axis: number[], inner: number, outer: number }} LocalLight
 *   a light placed in some frame (prtkit.relight.dynamic.LocalLight): axis is the spot's shining direction
 */

/**
 * @typedef {{ kind: "dynamic", buf: ArrayBuffer, name: string, info: DynamicInfo }} DynamicFile
 */

/**
 * @param {ArrayBuffer} buf
 * @returns {boolean}
 */
export const isDynamicGlb = (buf) => dynamicInfo(buf) !== null; // asked by kinds/sniff.ts only

/**
 * The dynamic scene in `buf`, its block checked (ViewerError otherwise); dynamic_view.ts plays it.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @returns {DynamicFile}
 */
export function readDynamicGlb(buf, name) {
  const info = /** @type {DynamicInfo} */ (dynamicInfo(buf));
  checkDynamicInfo(info, name);
  return { kind: "dynamic", buf, name, info };
}

/**
 * Check the block as prtkit.cli.animate_glb writes it; ViewerError naming the problem.
 * @param {DynamicInfo} info
 * @param {string} name
 */
export function checkDynamicInfo(info, name) {
  const bad = (/** @type {string} */ m) => new ViewerError("Unusable prtkit metadata", `${name}: ${m}`);
  if (info.version !== DYNAMIC_VERSION) throw bad(`dynamic scene version ${info.version}, this viewer reads ${DYNAMIC_VERSION}`);
  if (!Number.isInteger(info.order) || info.order < 1 || info.order > 4) throw bad(`order ${info.order} (the viewer shades 1..4)`);
  if (info.channels !== 1 && info.channels !== 3) throw bad(`channels ${info.channels}`);
  if (!["ol", "fields", "wavelet_fields"].includes(info.method)) throw bad(`method ${info.method} (the viewer shades ol, fields and wavelet_fields)`);
  if (info.method === "fields") {
    // glTF writers (pygltflib, glTF-Transform) drop empty lists: no `fields` is a scene where nothing casts.
    info.fields = info.fields ?? [];
    if (!Array.isArray(info.fields)) throw bad("method fields but no fields");
    for (const f of info.fields) {
      const g = f.grid;
      if (!Array.isArray(g) || g.length !== 4 || g[3] !== info.order * info.order || g[0] < 2 || g[1] < 3 || g[2] < 4) throw bad(`shadow field grid ${g}`);
      if (!Array.isArray(f.radii) || f.radii.length !== g[0] || !Array.isArray(f.center) || f.center.length !== 3) throw bad("bad shadow field radii or centre");
    }
  }
  const lv = info.log_visibility;
  if (!lv || !(lv.size >= 2) || !Array.isArray(lv.zonal) || lv.zonal.length !== lv.size * info.order) throw bad("bad log-visibility table");
  const g = info.gaunt;
  if (!g || !Array.isArray(g.ijk) || !Array.isArray(g.values) || g.ijk.length !== 3 * g.values.length) throw bad("bad Gaunt coefficients");
  if (!Array.isArray(info.objects) || !info.objects.length) throw bad("no objects");
  for (const o of info.objects) {
    const m = info.meshes?.[o.mesh];
    if (!m) throw bad(`object of node ${o.node} names missing mesh ${o.mesh}`);
    // pygltflib drops empty lists: a mesh that casts no shadow may carry neither.
    m.centers = m.centers ?? [];
    m.radii = m.radii ?? [];
    if (m.centers.length !== 3 * m.radii.length) throw bad(`mesh ${o.mesh}: ${m.radii.length} radii, ${m.centers.length} centre values`);
    if (m.selfLight !== undefined && typeof m.selfLight !== "boolean") throw bad(`mesh ${o.mesh}: selfLight ${m.selfLight}`);
    m.field = m.field ?? -1;
    if (info.method === "fields" && !(m.field >= -1 && m.field < (info.fields?.length ?? 0))) throw bad(`mesh ${o.mesh}: field ${m.field}`);
    // wavelet_fields: a file opened in the page directly (prtkit view's Python check is not run)
    const w = /** @type {any} */ (info).wavelet, mw = /** @type {any} */ (m), ok = (/** @type {unknown} */ x, /** @type {number} */ n) => x === undefined || (Number.isInteger(x) && /** @type {number} */ (x) >= -1 && /** @type {number} */ (x) < n);
    if (w && !(ok(mw.field, w.fields?.length ?? 0) && ok(mw.lamp, w.sources?.length ?? 0))) throw bad(`mesh ${o.mesh}: field ${mw.field} or lamp ${mw.lamp} is not in the file's wavelet fields or sources`);
  }
  checkSources(info, bad); // emissive meshes' source radiance fields (dynamic_sources.js)
  info.lights = info.lights ?? [];
  for (const l of info.lights) {
    if (l.kind !== "point" && l.kind !== "spot") throw bad(`light of node ${l.node}: kind ${l.kind}`);
    if (!Array.isArray(l.color) || l.color.length !== 3 || !l.color.every((c) => Number.isFinite(c) && c >= 0)) throw bad(`light of node ${l.node}: bad colour`);
    l.inner = l.inner ?? 0;
    l.outer = l.outer ?? Math.PI / 4;
    if (l.kind === "spot" && !(Math.cos(l.inner) > Math.cos(l.outer))) throw bad(`light of node ${l.node}: inner cone angle not below the outer one`);
  }
  if (info.lights.length && info.meshes.some((m) => !Array.isArray(m.center) || m.center.length !== 3)) throw bad("local lights but no mesh centres");
}

/**
 * Real SH Y (order^2) at unit glTF direction (x, y, z) and their tangential gradients on the unit sphere
 * G (3 x order^2, index a order^2 + k, glTF axes): prtkit.lights.gradient.basis_and_gradient, the same
 * associated-Legendre recurrence differentiated term by term (exact, no finite differences).
 * @param {number} x
 * @param {number} y
 * @param {number} z
 * @param {number} order
 * @param {Float64Array} Y order^2 values
 * @param {Float64Array} G 3 order^2 values
 */
export function shBasisGrad(x, y, z, order, Y, G) {
  const n2 = order * order, xm = z, ym = x, zm = y;
  // g: derivatives w.r.t. the math axes (xm, ym, zm), index a n2 + k.
  const g = new Float64Array(3 * n2);
  let cm = 1, sm = 0, cmPrev = 0, smPrev = 0, qmm = Math.sqrt(1 / (4 * Math.PI));
  const r2 = Math.SQRT2;
  for (let m = 0; m < order; m++) {
    if (m > 0) {
      qmm *= Math.sqrt((2 * m + 1) / (2 * m));
      cmPrev = cm; smPrev = sm;
      cm = xm * cmPrev - ym * smPrev; sm = xm * smPrev + ym * cmPrev;
    }
    // d/dx (x + iy)^m = m (x + iy)^(m-1); d/dy = i m (x + iy)^(m-1).
    const dc0 = m * cmPrev, dc1 = -m * smPrev, ds0 = m * smPrev, ds1 = m * cmPrev;
    let q2 = qmm, q1 = qmm, dq2 = 0, dq1 = 0;
    for (let l = m; l < order; l++) {
      let q, dq;
      if (l === m) { q = qmm; dq = 0; }
      else if (l === m + 1) { q = Math.sqrt(2 * m + 3) * zm * qmm; dq = Math.sqrt(2 * m + 3) * qmm; }
      else {
        const a = Math.sqrt((4 * l * l - 1) / (l * l - m * m));
        const b = Math.sqrt(((l - 1) ** 2 - m * m) / (4 * (l - 1) ** 2 - 1));
        q = a * (zm * q1 - b * q2); dq = a * (q1 + zm * dq1 - b * dq2);
      }
      if (l > m) { q2 = q1; q1 = q; dq2 = dq1; dq1 = dq; }
      const base = l * (l + 1);
      if (m === 0) {
        Y[base] = q;
        g[base] = 0; g[n2 + base] = 0; g[2 * n2 + base] = dq;
      } else {
        Y[base + m] = r2 * q * cm;
        Y[base - m] = r2 * q * sm;
        g[base + m] = r2 * q * dc0; g[n2 + base + m] = r2 * q * dc1; g[2 * n2 + base + m] = r2 * dq * cm;
        g[base - m] = r2 * q * ds0; g[n2 + base - m] = r2 * q * ds1; g[2 * n2 + base - m] = r2 * dq * sm;
      }
    }
  }
  const d = [x, y, z];
  for (let k = 0; k < n2; k++) {
    // Back to glTF (x, y, z) = (ym, zm, xm), then only the tangential part belongs to the sphere.
    const gx = g[n2 + k], gy = g[2 * n2 + k], gz = g[k];
    const radial = x * gx + y * gy + z * gz;
    G[k] = gx - d[0] * radial; G[n2 + k] = gy - d[1] * radial; G[2 * n2 + k] = gz - d[2] * radial;
  }
}

/**
 * Add a point / spot light's SH at `p` and its gradient in p (prtkit.lights.gradient.point_light): L_k = I Y_k(w)
 * / d^2 with w = (q - p) / d, times the KHR spot attenuation t^2, t the linear ramp between the cone cosines.
 * @param {LocalLight} light
 * @param {ArrayLike<number>} p the point (3)
 * @param {number} order
 * @param {Float64Array} F n2 x 3 (index 3 k + c), added to
 * @param {Float64Array} DF 3 x n2 x 3 (index 3 (a n2 + k) + c), added to
 */
export function addPointLight(light, p, order, F, DF) {
  const n2 = order * order;
  const v = [light.pos[0] - p[0], light.pos[1] - p[1], light.pos[2] - p[2]];
  const d = Math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(d > 0)) throw new Error("a receiver's centre coincides with a light");
  const w = v.map((c) => c / d);
  // dw/dp = -(I - w w^T) / d.
  const proj = [0, 1, 2].map((i) => [0, 1, 2].map((j) => ((i === j ? 1 : 0) - w[i] * w[j]) / d));
  const Y = new Float64Array(n2), GS = new Float64Array(3 * n2);
  shBasisGrad(w[0], w[1], w[2], order, Y, GS);
  const amp = 1 / (d * d);
  const f = new Float64Array(n2), df = new Float64Array(3 * n2);
  for (let k = 0; k < n2; k++) f[k] = amp * Y[k];
  for (let a = 0; a < 3; a++) {
    const damp = (2 * w[a]) / (d * d * d); // grad_p d^-2 = 2 (q - p) / d^4
    for (let k = 0; k < n2; k++) {
      const dy = -(proj[0][a] * GS[k] + proj[1][a] * GS[n2 + k] + proj[2][a] * GS[2 * n2 + k]);
      df[a * n2 + k] = damp * Y[k] + amp * dy;
    }
  }
  if (light.kind === "spot") {
    const al = Math.hypot(light.axis[0], light.axis[1], light.axis[2]);
    const s = light.axis.map((c) => c / al);
    const ci = Math.cos(light.inner), co = Math.cos(light.outer);
    const cosT = -(w[0] * s[0] + w[1] * s[1] + w[2] * s[2]); // the light shines along s, toward p at -w
    const t0 = (cosT - co) / (ci - co);
    const inside = t0 > 0 && t0 < 1;
    const t = Math.min(Math.max(t0, 0), 1), sf = t * t;
    for (let a = 0; a < 3; a++) {
      const dcos = proj[a][0] * s[0] + proj[a][1] * s[1] + proj[a][2] * s[2];
      const dsf = inside ? (2 * t * dcos) / (ci - co) : 0;
      for (let k = 0; k < n2; k++) df[a * n2 + k] = sf * df[a * n2 + k] + dsf * f[k];
    }
    for (let k = 0; k < n2; k++) f[k] *= sf;
  }
  for (let k = 0; k < n2; k++) for (let c = 0; c < 3; c++) {
    F[3 * k + c] += f[k] * light.color[c];
    for (let a = 0; a < 3; a++) DF[3 * (a * n2 + k) + c] += df[a * n2 + k] * light.color[c];
  }
}

/**
 * The scene's lights posed by their nodes' world matrices (column-major 4x4, three.js Matrix4.elements), as
 * prtkit.bakes.scene.scene_lights: at the node's origin, a spot shining along the node's -Z.
 * @param {LightDef[]} defs
 * @param {ArrayLike<number>[]} matrices one per light
 * @returns {LocalLight[]}
 */
export function placeLights(defs, matrices) {
  return defs.map((l, i) => {
    const e = matrices[i];
    const zl = Math.hypot(e[8], e[9], e[10]);
    return { kind: l.kind, pos: [e[12], e[13], e[14]], color: l.color, axis: [-e[8] / zl, -e[9] / zl, -e[10] / zl], inner: l.inner, outer: l.outer };
  });
}

/**
 * Real SH of orders <= 4 at unit glTF direction (x, y, z), as prtkit.sh.exponentiation._fast_basis
 * (math frame (xm, ym, zm) = (z, x, y), no Condon-Shortley phase).
 * @param {number} x
 * @param {number} y
 * @param {number} z
 * @param {number} order
 * @param {Float64Array} out order^2 values
 */
export function shBasis(x, y, z, order, out) {
  const xm = z, ym = x, zm = y;
  out[0] = 0.28209479177387814;
  if (order < 2) return;
  const c1 = 0.4886025119029199;
  out[1] = c1 * ym; out[2] = c1 * zm; out[3] = c1 * xm;
  if (order < 3) return;
  const c2 = 1.0925484305920792, x2 = xm * xm, y2 = ym * ym, z2 = zm * zm;
  out[4] = c2 * xm * ym; out[5] = c2 * ym * zm; out[7] = c2 * xm * zm;
  out[6] = 0.31539156525252005 * (3 * z2 - 1); out[8] = 0.5462742152960396 * (x2 - y2);
  if (order < 4) return;
  const a = 0.5900435899266435, b = 2.890611442640554, c = 0.4570457994644658, f = 5 * z2 - 1;
  out[9] = a * ym * (3 * x2 - y2); out[10] = b * xm * ym * zm; out[11] = c * ym * f;
  out[12] = 0.3731763325901154 * zm * (5 * z2 - 3); out[13] = c * xm * f;
  out[14] = 1.445305721320277 * zm * (x2 - y2); out[15] = a * xm * (x2 - 3 * y2);
}

/**
 * exp*(f) in place by DC isolation + OL (prtkit.sh.exponentiation._ol): exp(f0/sqrt(4 pi)) (a 1 + b f^),
 * a = sinh h / h, b = 3 (h cosh h - sinh h) / h^3, h = sqrt(3) ||f^|| / sqrt(4 pi), a folded into the exponent.
 * @param {Float64Array} f order^2 values, replaced by exp*(f)
 * @param {number} n2
 */
export function olExp(f, n2) {
  let s2 = 0;
  for (let i = 1; i < n2; i++) s2 += f[i] * f[i];
  const h = (Math.sqrt(3) * Math.sqrt(s2)) / SQRT_4PI;
  let logA, ratio;
  if (h < 1e-3) {
    logA = (h * h) / 6;
    ratio = 1 - (h * h) / 15;
  } else {
    logA = h - Math.log(2 * h) + Math.log1p(-Math.exp(-2 * h));
    ratio = (3 * (1 / Math.tanh(h) - 1 / h)) / h;
  }
  const scale = Math.exp(f[0] / SQRT_4PI + logA);
  f[0] = SQRT_4PI * scale;
  for (let i = 1; i < n2; i++) f[i] *= ratio * scale;
}

/**
 * M_c[i][j] = sum_k G_ijk L_kc for the three colours: Float64Array(3 n2 n2), index (c n2 + i) n2 + j.
 * @param {Float64Array} light n2 x 3, row k
 * @param {{ ijk: number[], values: number[] }} gaunt
 * @param {number} n2
 */
export function lightProducts(light, gaunt, n2) {
  const m = new Float64Array(3 * n2 * n2);
  const { ijk, values } = gaunt;
  for (let t = 0; t < values.length; t++) {
    const i = ijk[3 * t], j = ijk[3 * t + 1], k = ijk[3 * t + 2], g = values[t];
    for (let c = 0; c < 3; c++) m[(c * n2 + i) * n2 + j] += g * light[3 * k + c];
  }
  return m;
}

/**
 * @typedef {{ positions: Float32Array, transfer: Float32Array, stride: number, albedo: Float32Array | null,
 *   centers: Float64Array, radii: Float64Array, center?: number[], selfLight?: Float32Array | null }} ShadeObject
 *   positions V x 3 and transfer V x stride (channel-major C n^2, padded) in the object's frame; blocker spheres
 *   in the object's frame (K x 3, K); center: where local lights are expanded (the bounding-box centre, object frame);
 *   selfLight: a lamp's glow and own light (V x 3), added to every frame (prtkit.kinds.dynamic.self_light)
 * @typedef {{ R: number[], t: number[], s: number }} Pose  row-major rotation, translation, uniform scale
 */

/**
 * (R, t, s) of a column-major 4x4 (three.js Matrix4.elements) of rotation x uniform scale + translation.
 * @param {ArrayLike<number>} e
 * @returns {Pose}
 */
export function rigidParts(e) {
  const s = (Math.hypot(e[0], e[1], e[2]) + Math.hypot(e[4], e[5], e[6]) + Math.hypot(e[8], e[9], e[10])) / 3;
  const R = [e[0], e[4], e[8], e[1], e[5], e[9], e[2], e[6], e[10]].map((v) => v / s);
  return { R, t: [e[12], e[13], e[14]], s };
}

/**
 * Shade every object at one pose of the scene: radiance and world positions (sum V) x 3, in object order.
 * @param {ShadeObject[]} objects
 * @param {Pose[]} poses
 * @param {Float64Array} light the distant SH light, world frame, n2 x 3
 * @param {DynamicInfo} info
 * @param {{ radiance: Float32Array, positions: Float32Array }} out
 * @param {LocalLight[]} [lights] the local lights, world frame (placeLights)
 * @param {(import("./dynamic_fields.js").Field | null)[] | null} [fields] with method "fields": each object's
 *   prepared shadow field (null: it casts nothing), in place of the sphere sets
 */
export function shadeScene(objects, poses, light, info, out, lights = [], fields = null) {
  const order = info.order, n2 = order * order, C = info.channels;
  const { alpha_max: alphaMax, size: A, zonal } = info.log_visibility;
  const step = alphaMax / (A - 1);
  const band = new Int32Array(n2), scale = new Float64Array(n2);
  for (let l = 0; l < order; l++) for (let m = -l; m <= l; m++) { band[l * l + l + m] = l; scale[l * l + l + m] = Math.sqrt((4 * Math.PI) / (2 * l + 1)); }
  // World spheres of every object: c_w = s R c + t, r_w = s r.
  const world = poses.map((p, o) => {
    const { centers, radii } = objects[o];
    const c = new Float64Array(centers.length), r = new Float64Array(radii.length);
    for (let k = 0; k < radii.length; k++) {
      const x = centers[3 * k], y = centers[3 * k + 1], z = centers[3 * k + 2];
      for (let a = 0; a < 3; a++) c[3 * k + a] = p.s * (p.R[3 * a] * x + p.R[3 * a + 1] * y + p.R[3 * a + 2] * z) + p.t[a];
      r[k] = p.s * radii[k];
    }
    return { c, r };
  });
  const Y = new Float64Array(n2), f = new Float64Array(n2), u = new Float64Array(n2);
  let base = 0;
  objects.forEach((obj, o) => {
    const { R, t, s } = poses[o];
    // The blockers in this object's frame: R^T (c - t) / s, r / s.
    const bc = [], br = [];
    for (let q = 0; q < objects.length; q++) {
      if (q === o) continue;
      const w = world[q];
      for (let k = 0; k < w.r.length; k++) {
        const d = [w.c[3 * k] - t[0], w.c[3 * k + 1] - t[1], w.c[3 * k + 2] - t[2]];
        for (let a = 0; a < 3; a++) bc.push((R[a] * d[0] + R[3 + a] * d[1] + R[6 + a] * d[2]) / s);
        br.push(w.r[k] / s);
      }
    }
    const blockers = fields ? posedBlockers(o, poses, fields, order) : null;
    const K = blockers ? blockers.length : br.length;
    // The light as seen in the object's frame, L_local(w) = L(R w): rotateSH by R^T.
    const Rt = [R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8]];
    const L = rotateSH(light, 3, Rt);
    // Local lights in this frame (LocalLight.transformed): R^T (q - t) / s, axis R^T a, intensity / s^2;
    // L + sum_a (p - c)_a LG[a] is then the light at vertex p (Annen et al. 2004, eq. 5).
    const LG = lights.length ? [0, 1, 2].map(() => new Float64Array(3 * n2)) : null;
    if (LG) {
      const DF = new Float64Array(9 * n2);
      for (const lt of lights) {
        const d = [lt.pos[0] - t[0], lt.pos[1] - t[1], lt.pos[2] - t[2]];
        const pos = [0, 1, 2].map((a) => (R[a] * d[0] + R[3 + a] * d[1] + R[6 + a] * d[2]) / s);
        const axis = [0, 1, 2].map((a) => R[a] * lt.axis[0] + R[3 + a] * lt.axis[1] + R[6 + a] * lt.axis[2]);
        addPointLight({ ...lt, pos, axis, color: lt.color.map((c) => c / (s * s)) }, obj.center ?? [0, 0, 0], order, L, DF);
      }
      for (let a = 0; a < 3; a++) LG[a].set(DF.subarray(3 * a * n2, 3 * (a + 1) * n2));
    }
    const M = K ? lightProducts(L, info.gaunt, n2) : null;
    // With blockers and local lights the light differs per vertex: B_c = sum_ijk G_ijk T_i V_j Lv_kc straight
    // from the sparse G (about 3 nnz(G) products, cheaper than extrapolating M_c: 4 dense n2 x n2 per colour).
    const Lv = M && LG ? new Float64Array(3 * n2) : null;
    const { ijk, values: gv } = info.gaunt;
    const cen = obj.center ?? [0, 0, 0];
    const { positions: P, transfer: T, stride, albedo } = obj;
    const V = P.length / 3;
    for (let v = 0; v < V; v++) {
      const px = P[3 * v], py = P[3 * v + 1], pz = P[3 * v + 2];
      const gi = 3 * (base + v);
      const ox = px - cen[0], oy = py - cen[1], oz = pz - cen[2];
      for (let a = 0; a < 3; a++) out.positions[gi + a] = s * (R[3 * a] * px + R[3 * a + 1] * py + R[3 * a + 2] * pz) + t[a];
      if (M && blockers) fieldVisibility(blockers, px, py, pz, info.gaunt, n2, f);
      else if (M) {
        f.fill(0);
        for (let k = 0; k < K; k++) {
          let dx = bc[3 * k] - px, dy = bc[3 * k + 1] - py, dz = bc[3 * k + 2] - pz;
          const d = Math.max(Math.sqrt(dx * dx + dy * dy + dz * dz), 1e-300);
          dx /= d; dy /= d; dz /= d;
          const alpha = Math.min(Math.asin(Math.min(br[k] / d, 1)), alphaMax);
          const x = alpha / step;
          const i0 = Math.min(Math.floor(x), A - 2), w1 = x - i0;
          shBasis(dx, dy, dz, order, Y);
          for (let i = 0; i < n2; i++) {
            const l = band[i];
            f[i] += Y[i] * ((1 - w1) * zonal[i0 * order + l] + w1 * zonal[(i0 + 1) * order + l]) * scale[i];
          }
        }
        olExp(f, n2);
      }
      if (Lv && LG) {
        const [g0, g1, g2] = LG;
        for (let k = 0; k < 3 * n2; k++) Lv[k] = L[k] + ox * g0[k] + oy * g1[k] + oz * g2[k];
      }
      for (let c = 0; c < 3; c++) {
        const off = v * stride + (C === 1 ? 0 : c * n2);
        let b = 0;
        if (Lv) {
          // W_k = sum_ij G_ijk T_i V_j (one per vertex for a white bake), then B_c = W . Lv_c.
          if (c === 0 || C !== 1) {
            u.fill(0);
            for (let e = 0; e < gv.length; e++) u[ijk[3 * e + 2]] += gv[e] * T[off + ijk[3 * e]] * f[ijk[3 * e + 1]];
          }
          for (let k = 0; k < n2; k++) b += u[k] * Lv[3 * k + c];
        } else if (M) {
          for (let i = 0; i < n2; i++) {
            let acc = 0;
            const row = (c * n2 + i) * n2;
            for (let j = 0; j < n2; j++) acc += M[row + j] * f[j];
            u[i] = acc;
          }
          for (let i = 0; i < n2; i++) b += T[off + i] * u[i];
        } else if (LG) {
          const [g0, g1, g2] = LG;
          for (let i = 0; i < n2; i++) { const k = 3 * i + c; b += T[off + i] * (L[k] + ox * g0[k] + oy * g1[k] + oz * g2[k]); }
        } else {
          for (let i = 0; i < n2; i++) b += T[off + i] * L[3 * i + c];
        }
        out.radiance[gi + c] = albedo ? b * albedo[3 * v + c] : b;
      }
    }
    base += V;
  });
}
