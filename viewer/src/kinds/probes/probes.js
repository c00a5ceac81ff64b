// Probe grids (prtkit bake SCENE --probes ... -o probes.glb; docs/probes.md, "Files" and "Viewer"): the
// .glb's root extension PRTKIT_probe_transfer read and checked (sizes against the grid before any typed
// array is made), the relight M . L per probe, and the shading of points anywhere in the volume, a port
// of prtkit.kinds.probes.shade: leak-aware trilinear weights (validity, DDGI's Chebyshev test on the
// octahedral depth maps, the wrap term), then irradiance E = sum h_l A_l L_lm(x) y_lm(n) (Ramamoorthi &
// Hanrahan 2001), a diffuse vertex reflecting albedo E / pi.  Plain ES module, no DOM: node tests import it.
// The scene mesh is read as the other pages read theirs (kinds/wavelet/wavelet_glb.js's readBakeMesh), so that
// a file glTF-Transform rewrote reads as prtkit.kinds.probes.glb.load_probes_scene reads it: interleaved
// attributes, normalised BYTE / SHORT ones (quantize) placed by the node's transform (placeScene: turned,
// moved and scaled uniformly, as load_probes_scene), 8- or 16-bit indices; Draco and meshopt data is refused by
// name (the viewer loads neither decoder).
import { glbChunks } from "../../core/glb.js";
import { ViewerError } from "../../core/errors.js";
import { meshPlacement } from "../../core/node_placement.js";
import { clampedCosineFactors } from "../../math/glossy.js";
import { UNDECODED, accessorReader, readBakeMesh } from "../wavelet/wavelet_glb.js";

export const PROBES_EXTENSION = "PRTKIT_probe_transfer";
/** The albedo of the ball and the probe spheres (prtkit.kinds.probes.DEFAULT_ALBEDO). */
export const PROBE_ALBEDO = 0.8;
const MAX_ORDER = 8;
const MAX_PROBES = 1 << 22;

/**
 * @typedef {object} ProbeGrid
 * @property {string} name
 * @property {number} order SH order n
 * @property {[number, number, number]} counts NX, NY, NZ
 * @property {number[][]} bounds [[lo], [hi]]
 * @property {number} probes P
 * @property {number} depthSize S
 * @property {number} far
 * @property {Float64Array} positions (P, 3) where each probe was baked
 * @property {Uint8Array} valid (P,)
 * @property {Float32Array} transfer (P, n^2, n^2) row-major
 * @property {Float32Array} depth (P, S^2, 2) mean, mean square hit distance
 * @property {{positions: Float32Array, normals: Float32Array, indices: Uint32Array} | null} scene
 * @property {Record<string, unknown>} meta
 */

/**
 * The extension object of a .glb's root, or null.
 * @param {ArrayBuffer} buf
 */
function extensionOf(buf) {
  const c = glbChunks(buf);
  const ext = c?.json?.extensions?.[PROBES_EXTENSION];
  return ext && typeof ext === "object" ? { json: c.json, bin: c.bin, ext } : null;
}

/**
 * True when the .glb's root has the PRTKIT_probe_transfer extension; asked by kinds/sniff.ts only.
 * @param {ArrayBuffer} buf
 */
export function isProbesGlb(buf) {
  return extensionOf(buf) !== null;
}

const TYPES = { SCALAR: 1, VEC2: 2, VEC3: 3 };
/** @type {Record<number, { make: (b: ArrayBuffer) => Float32Array | Uint8Array | Uint32Array, size: number }>} */
const CTYPES = {
  5126: { make: (b) => new Float32Array(b), size: 4 },
  5121: { make: (b) => new Uint8Array(b), size: 1 },
  5125: { make: (b) => new Uint32Array(b), size: 4 },
};

/**
 * The probe grid of a .glb, checked as prtkit.kinds.probes.glb.load_probes_glb checks it; ViewerError otherwise.
 * @param {ArrayBuffer} buf
 * @param {string} name
 * @returns {ProbeGrid}
 */
export function readProbesGlb(buf, name) {
  const bad = (/** @type {string} */ msg) => new ViewerError("Unusable probe grid", `${name}: ${msg}`);
  const got = extensionOf(buf);
  if (!got) throw bad(`not a probe grid (the root has no ${PROBES_EXTENSION} extension)`);
  const { json, bin, ext } = got;
  const packed = UNDECODED.find((e) => (json.extensionsUsed ?? []).includes(e));
  if (packed) throw bad(`compressed with ${packed}, which the viewer does not decode (prtkit relight and render read it)`);
  if (ext.format !== "prtkit-probe-bake" || ext.version !== 1) throw bad(`format ${JSON.stringify(ext.format)} version ${JSON.stringify(ext.version)}: expected "prtkit-probe-bake" 1`);
  const int = (/** @type {unknown} */ v, /** @type {string} */ what, lo = 0) => {
    if (!Number.isInteger(v) || /** @type {number} */ (v) < lo) throw bad(`${what}: expected an integer >= ${lo}, got ${JSON.stringify(v)}`);
    return /** @type {number} */ (v);
  };
  if (!Array.isArray(ext.counts) || ext.counts.length !== 3) throw bad("counts: expected [NX, NY, NZ]");
  const counts = /** @type {[number, number, number]} */ (ext.counts.map((/** @type {unknown} */ c) => int(c, "counts", 1)));
  const bounds = ext.bounds;
  if (!Array.isArray(bounds) || bounds.length !== 2 || bounds.some((r) => !Array.isArray(r) || r.length !== 3 || r.some((x) => !Number.isFinite(x)))) throw bad("bounds: expected [[lo], [hi]]");
  const order = int(ext.order, "order", 1), S = int(ext.depthSize, "depthSize", 1);
  if (order > MAX_ORDER) throw bad(`order ${order}: the viewer shades probe orders 1..${MAX_ORDER}`);
  const P = counts[0] * counts[1] * counts[2];
  if (P > MAX_PROBES) throw bad(`${P} probes: more than the viewer's ${MAX_PROBES}`);
  const n2 = order * order;
  if (!bin) throw bad("no BIN chunk");
  /** @param {string} key @param {unknown} index @param {keyof TYPES} type @param {number} ctype @param {number} count */
  const accessorAt = (key, index, type, ctype, count) => {
    const i = int(index, key);
    const a = json.accessors?.[i];
    if (!a) throw bad(`${key}: accessor ${i} does not exist`);
    if (a.type !== type || a.componentType !== ctype || a.count !== count || a.sparse) throw bad(`${key}: expected ${count} x ${type} of componentType ${ctype}, got ${a.count} x ${a.type} of ${a.componentType}`);
    const v = json.bufferViews?.[a.bufferView];
    if (!v || v.buffer !== 0 || v.byteStride) throw bad(`${key}: bufferView ${a.bufferView} is not a tight view of the BIN chunk`);
    const { make, size } = CTYPES[ctype];
    const n = count * TYPES[type], start = (v.byteOffset ?? 0) + (a.byteOffset ?? 0);
    if (start % size || start + n * size > (v.byteOffset ?? 0) + v.byteLength || start + n * size > bin.byteLength) throw bad(`${key}: runs past its bufferView or the BIN chunk`);
    return make(bin.slice(start, start + n * size));
  };
  /** @param {string} key @param {keyof TYPES} type @param {number} ctype @param {number} count */
  const accessor = (key, type, ctype, count) => accessorAt(key, ext[key], type, ctype, count);
  const positions = Float64Array.from(/** @type {Float32Array} */ (accessor("positions", "VEC3", 5126, P)));
  const valid = /** @type {Uint8Array} */ (accessor("valid", "SCALAR", 5121, P));
  const transfer = /** @type {Float32Array} */ (accessor("transfer", "SCALAR", 5126, P * n2 * n2));
  const depth = /** @type {Float32Array} */ (accessor("depth", "VEC2", 5126, P * S * S));
  for (const [what, a] of /** @type {[string, Float32Array | Float64Array][]} */ ([["positions", positions], ["transfer", transfer], ["depth", depth]])) {
    if (!a.every(Number.isFinite)) throw bad(`${what}: NaN or Inf`);
  }
  if (valid.some((x) => x > 1)) throw bad("valid: values must be 0 or 1");
  let scene = null;
  if (json.meshes?.length) {
    const prim = json.meshes[0].primitives?.[0];
    if (!prim) throw bad("the scene mesh has no primitives");
    const reader = accessorReader(json, bin, bad);
    // No nodes for readBakeMesh's placeMesh (translation and scale only, for transfer that cannot turn): a
    // probe grid's scene is plain geometry in the grid's world frame, placed here as prtkit places it.
    const { positions, normals, index } = readBakeMesh({ ...json, nodes: [] }, prim, reader, bad);
    const placed = placeScene(json, positions, normals, bad); // renormalises the normals it turns
    if (!placed && reader(prim.attributes.NORMAL, 3).normalized) { // quantised normals (quantize) back to unit length
      for (let i = 0; i < normals.length; i += 3) {
        const l = Math.hypot(normals[i], normals[i + 1], normals[i + 2]) || 1;
        for (let k = 0; k < 3; k++) normals[i + k] /= l;
      }
    }
    scene = { positions, normals, indices: index };
  }
  const meta = ext.meta && typeof ext.meta === "object" ? ext.meta : {};
  const far = Number(ext.far);
  if (!Number.isFinite(far) || far <= 0) throw bad(`far ${ext.far}: must be a positive number`); // as load_probes_glb
  return { name, order, counts, bounds, probes: P, depthSize: S, far, positions, valid, transfer, depth, scene, meta };
}

/**
 * The node's world transform applied in place (core/node_placement.js): positions p -> A p + t, normals
 * n -> A n renormalised (A = s R: the inverse-transpose's direction), as prtkit.kinds.probes.glb.load_probes_scene
 * (prtkit.io.gltf_nodes.mesh_similarity).  False, nothing changed, for no node or the identity; a non-uniform
 * scale, shear or mirror is refused.
 * @param {any} json @param {Float32Array} positions @param {Float32Array} normals @param {(m: string) => Error} bad
 */
export function placeScene(json, positions, normals, bad) {
  const refusal = (/** @type {number} */ node) =>
    `node ${node} (${json.nodes[node].name ?? "unnamed"}) has a non-uniform scale, shear or mirror, which the probe page does not follow`;
  const p = meshPlacement(json, bad, refusal);
  if (!p) return false;
  const { a, t } = p;
  for (let v = 0; v < positions.length; v += 3) {
    const [x, y, z] = [positions[v], positions[v + 1], positions[v + 2]];
    const [nx, ny, nz] = [normals[v], normals[v + 1], normals[v + 2]];
    const n = [0, 1, 2].map((r) => a(r, 0) * nx + a(r, 1) * ny + a(r, 2) * nz);
    const len = Math.hypot(n[0], n[1], n[2]) || 1;
    for (let r = 0; r < 3; r++) {
      positions[v + r] = a(r, 0) * x + a(r, 1) * y + a(r, 2) * z + t[r];
      normals[v + r] = n[r] / len;
    }
  }
  return true;
}

/**
 * Incident SH per probe, L_in(p) = M_p L: (P, n^2, 3) for the light `light` (n^2 x 3, row k).
 * @param {ProbeGrid} g
 * @param {ArrayLike<number>} light
 * @param {Float64Array} [out]
 */
export function relightProbes(g, light, out) {
  const n2 = g.order * g.order;
  const o = out ?? new Float64Array(g.probes * n2 * 3);
  for (let p = 0; p < g.probes; p++) {
    const M = p * n2 * n2;
    for (let i = 0; i < n2; i++) {
      let r = 0, gr = 0, b = 0;
      for (let j = 0; j < n2; j++) {
        const m = g.transfer[M + i * n2 + j];
        r += m * light[3 * j]; gr += m * light[3 * j + 1]; b += m * light[3 * j + 2];
      }
      const k = (p * n2 + i) * 3;
      o[k] = r; o[k + 1] = gr; o[k + 2] = b;
    }
  }
  return o;
}

/**
 * Real SH y_k(d), k = l(l+1)+m, of prtkit's basis (prtkit.sh.eval_basis, glTF frame, +Y the polar axis).
 * @param {number} x @param {number} y @param {number} z @param {number} order
 * @param {Float64Array} out order^2 values
 */
export function shBasis(x, y, z, order, out) {
  const xm = z, ym = x, zm = y;
  let cm = 1, sm = 0, qmm = Math.sqrt(1 / (4 * Math.PI));
  for (let m = 0; m < order; m++) {
    if (m > 0) {
      qmm *= Math.sqrt((2 * m + 1) / (2 * m));
      const c = xm * cm - ym * sm;
      sm = xm * sm + ym * cm;
      cm = c;
    }
    let q2 = qmm, q1 = qmm;
    for (let l = m; l < order; l++) {
      let q;
      if (l === m) q = qmm;
      else if (l === m + 1) q = Math.sqrt(2 * m + 3) * zm * qmm;
      else q = Math.sqrt((4 * l * l - 1) / (l * l - m * m)) * (zm * q1 - Math.sqrt(((l - 1) ** 2 - m * m) / (4 * (l - 1) ** 2 - 1)) * q2);
      if (l > m) { q2 = q1; q1 = q; }
      const base = l * (l + 1);
      if (m === 0) out[base] = q;
      else { out[base + m] = q * cm * Math.SQRT2; out[base - m] = q * sm * Math.SQRT2; }
    }
  }
  return out;
}

/**
 * The octahedral texel, row-major v * S + u, of the unit direction d (prtkit.transfer.probes.oct_texel).
 * @param {number} x @param {number} y @param {number} z @param {number} S
 */
export function octTexel(x, y, z, S) {
  const a = Math.abs(x) + Math.abs(y) + Math.abs(z);
  let u = x / a, v = z / a;
  if (y < 0) {
    const uu = (1 - Math.abs(v)) * (u >= 0 ? 1 : -1);
    v = (1 - Math.abs(u)) * (v >= 0 ? 1 : -1);
    u = uu;
  }
  const iu = Math.min(S - 1, Math.max(0, Math.trunc((u + 1) * 0.5 * S)));
  const iv = Math.min(S - 1, Math.max(0, Math.trunc((v + 1) * 0.5 * S)));
  return iv * S + iu;
}

/**
 * The 8 probes around x and their normalised weights (prtkit.kinds.probes.probe_weights, leak "chebyshev",
 * the wrap term when a normal is given); rows and weights are written into `rows` and `w` (8 each).
 * @param {ProbeGrid} g @param {number[]} x @param {number[] | null} n
 * @param {Int32Array} rows @param {Float64Array} w
 */
export function probeWeights(g, x, n, rows, w) {
  const [lo, hi] = g.bounds, c = g.counts;
  const i0 = [0, 0, 0], i1 = [0, 0, 0], f = [0, 0, 0];
  for (let a = 0; a < 3; a++) {
    const cell = (hi[a] - lo[a]) / c[a];
    let t = cell > 0 ? (x[a] - lo[a]) / cell - 0.5 : 0;
    t = Math.min(Math.max(t, 0), c[a] - 1);
    i0[a] = Math.min(Math.floor(t), Math.max(c[a] - 2, 0));
    f[a] = t - i0[a];
    i1[a] = Math.min(i0[a] + 1, c[a] - 1);
  }
  const S = g.depthSize, S2 = S * S;
  let total = 0;
  for (let k = 0; k < 8; k++) {
    let wk = 1;
    const ix = [0, 0, 0];
    for (let a = 0; a < 3; a++) {
      const bit = (k >> a) & 1;
      ix[a] = bit ? i1[a] : i0[a];
      wk *= bit ? f[a] : 1 - f[a];
    }
    const row = (ix[0] * c[1] + ix[1]) * c[2] + ix[2];
    rows[k] = row;
    wk *= g.valid[row];
    const dx = x[0] - g.positions[3 * row], dy = x[1] - g.positions[3 * row + 1], dz = x[2] - g.positions[3 * row + 2];
    const r = Math.sqrt(dx * dx + dy * dy + dz * dz);
    const [ux, uy, uz] = r > 0 ? [dx / r, dy / r, dz / r] : [0, 1, 0];
    const t = (row * S2 + octTexel(ux, uy, uz, S)) * 2;
    const mu = g.depth[t], mu2 = g.depth[t + 1];
    const v = Math.max(mu2 - mu * mu, (mu / 50) ** 2 + 1e-12);
    const cheb = r > mu ? v / (v + (r - mu) ** 2) : 1;
    wk *= cheb ** 3;
    if (n) {
      const cos = -(ux * n[0] + uy * n[1] + uz * n[2]);
      wk *= ((1 + cos) * 0.5) ** 2 + 0.2;
    }
    w[k] = wk;
    total += wk;
  }
  for (let k = 0; k < 8; k++) w[k] = total > 0 ? w[k] / total : 0;
}

/**
 * Per coefficient k the factor A_l(k) of the clamped cosine (no window: prtkit's default).
 * @param {number} order
 */
export function irradianceFactors(order) {
  const A = clampedCosineFactors(order), out = new Float64Array(order * order);
  for (let l = 0; l < order; l++) for (let m = -l; m <= l; m++) out[l * (l + 1) + m] = A[l];
  return out;
}

/**
 * Irradiance E (V, 3) at points with unit normals from the probes' incident SH (P, n^2, 3)
 * (prtkit.kinds.probes.probe_irradiance, leak "chebyshev", window "none").
 * @param {ProbeGrid} g @param {Float64Array} incident
 * @param {ArrayLike<number>} points (V, 3) @param {ArrayLike<number>} normals (V, 3)
 * @param {Float64Array} [out]
 */
export function probeIrradiance(g, incident, points, normals, out) {
  const n2 = g.order * g.order, V = points.length / 3;
  const E = out ?? new Float64Array(3 * V);
  const A = irradianceFactors(g.order), Y = new Float64Array(n2), rows = new Int32Array(8), w = new Float64Array(8);
  for (let v = 0; v < V; v++) {
    const x = [points[3 * v], points[3 * v + 1], points[3 * v + 2]];
    const nx = normals[3 * v], ny = normals[3 * v + 1], nz = normals[3 * v + 2];
    const len = Math.sqrt(nx * nx + ny * ny + nz * nz);
    probeWeights(g, x, [nx, ny, nz], rows, w); // the wrap term takes the normal as given, as shade.py
    shBasis(nx / len, ny / len, nz / len, g.order, Y);
    let r = 0, gr = 0, b = 0;
    for (let k = 0; k < n2; k++) {
      let lr = 0, lg = 0, lb = 0;
      for (let c = 0; c < 8; c++) {
        const i = (rows[c] * n2 + k) * 3;
        lr += w[c] * incident[i]; lg += w[c] * incident[i + 1]; lb += w[c] * incident[i + 2];
      }
      const f = A[k] * Y[k];
      r += f * lr; gr += f * lg; b += f * lb;
    }
    E[3 * v] = r; E[3 * v + 1] = gr; E[3 * v + 2] = b;
  }
  return E;
}

/**
 * Irradiance (V, 3) of probe `p` alone at unit normals (its own incident SH, no interpolation): the
 * colour of that probe's sphere.
 * @param {ProbeGrid} g @param {Float64Array} incident @param {number} p
 * @param {ArrayLike<number>} normals @param {Float64Array} out
 */
export function probeSelfIrradiance(g, incident, p, normals, out) {
  const n2 = g.order * g.order, A = irradianceFactors(g.order), Y = new Float64Array(n2);
  for (let v = 0; v < normals.length / 3; v++) {
    shBasis(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2], g.order, Y);
    for (let ch = 0; ch < 3; ch++) {
      let e = 0;
      for (let k = 0; k < n2; k++) e += A[k] * Y[k] * incident[(p * n2 + k) * 3 + ch];
      out[3 * v + ch] = e;
    }
  }
  return out;
}
