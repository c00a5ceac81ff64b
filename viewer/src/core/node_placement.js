// The world placement of a glTF file's mesh 0: its node's matrix or T R S, times its parents' (glTF 2.0 3.5.3),
// as prtkit.io.gltf_nodes reads it (node_matrix, mesh_similarity).  One owner for the pages: the transfer pages
// (wavelet, texture) follow a translation and a uniform scale only (their transfer does not turn: placeMesh
// in kinds/wavelet/wavelet_glb.js), the probe page any similarity (placeScene in kinds/probes/probes.js).
// Plain ES module, no DOM: node tests import it.

/**
 * The world transform of the node holding mesh 0, or null (no such node, or the identity to 1e-9).
 * Returned: `a(r, c)` the 3 x 3 part (s R, column-major underneath), `t` the translation, `s` the scale,
 * `turned` whether R is not the identity (to 1e-6 relative), `node` its index.  Anything but a similarity
 * (a non-uniform scale, shear, mirror) is refused with `refusal(node)`; a malformed node or a cycle in one line.
 * @param {any} json @param {(m: string) => Error} bad @param {(node: number) => string} refusal
 */
export function meshPlacement(json, bad, refusal) {
  const nodes = Array.isArray(json.nodes) ? json.nodes : [];
  /** @type {Map<number, number>} */
  const parent = new Map();
  nodes.forEach((/** @type {any} */ nd, /** @type {number} */ i) => (nd.children ?? []).forEach((/** @type {number} */ c) => parent.set(c, i)));
  let at = nodes.findIndex((/** @type {any} */ nd) => nd.mesh === 0);
  if (at < 0) return null;
  const node = at;
  let w = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]; // column-major, as glTF's matrix
  for (let hops = 0; at >= 0; hops++, at = parent.get(at) ?? -1) {
    if (hops > nodes.length) throw bad("the node hierarchy has a cycle");
    const l = localMatrix(nodes[at], at, bad), m = new Array(16).fill(0);
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) for (let k = 0; k < 4; k++) m[c * 4 + r] += l[k * 4 + r] * w[c * 4 + k];
    w = m;
  }
  if (w.every((x, i) => Math.abs(x - (i % 5 === 0 ? 1 : 0)) <= 1e-9)) return null;
  const a = (/** @type {number} */ r, /** @type {number} */ c) => w[c * 4 + r];
  const det = a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)) +
    a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
  const s2 = det > 0 ? Math.cbrt(det) ** 2 : 0;
  let similar = s2 > 0;
  for (let i = 0; similar && i < 3; i++) {
    for (let j = 0; j < 3; j++) {
      const dot = a(0, i) * a(0, j) + a(1, i) * a(1, j) + a(2, i) * a(2, j);
      if (Math.abs(dot - (i === j ? s2 : 0)) > 1e-5 * s2) similar = false;
    }
  }
  if (!similar) throw bad(refusal(node));
  const s = Math.sqrt(s2);
  let turned = false;
  for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) if (Math.abs(a(r, c) - (r === c ? s : 0)) > 1e-6 * s) turned = true;
  // Not turned: the scale is the diagonal itself (the chain's product, exact), not cbrt(det)'s rounding.
  return { a, t: [w[12], w[13], w[14]], s: turned ? s : a(0, 0), turned, node };
}

/**
 * Node `i`'s local matrix, column-major: its `matrix` or T * R * S (prtkit.io.gltf_nodes.node_matrix).
 * @param {any} nd @param {number} i @param {(m: string) => Error} bad
 */
export function localMatrix(nd, i, bad) {
  const nums = (/** @type {unknown} */ v, /** @type {number} */ n, /** @type {string} */ what) => {
    if (!Array.isArray(v) || v.length !== n || !v.every(Number.isFinite)) throw bad(`node ${i} ${what} must be ${n} finite numbers`);
    return /** @type {number[]} */ (v);
  };
  if (nd.matrix !== undefined) {
    const m = nums(nd.matrix, 16, "matrix");
    if (Math.abs(m[3]) + Math.abs(m[7]) + Math.abs(m[11]) + Math.abs(m[15] - 1) > 1e-8) throw bad(`node ${i} matrix is not affine (its last row is not 0 0 0 1)`);
    return m;
  }
  const [tx, ty, tz] = nd.translation !== undefined ? nums(nd.translation, 3, "translation") : [0, 0, 0];
  const [sx, sy, sz] = nd.scale !== undefined ? nums(nd.scale, 3, "scale") : [1, 1, 1];
  const q = nd.rotation !== undefined ? nums(nd.rotation, 4, "rotation") : [0, 0, 0, 1];
  const qn = Math.hypot(...q);
  if (!(qn > 0.5 && qn < 2)) throw bad(`node ${i} rotation is not a unit quaternion (norm ${qn.toPrecision(3)})`);
  const [x, y, z, w] = q.map((c) => c / qn);
  return [
    (1 - 2 * (y * y + z * z)) * sx, 2 * (x * y + z * w) * sx, 2 * (x * z - y * w) * sx, 0,
    2 * (x * y - z * w) * sy, (1 - 2 * (x * x + z * z)) * sy, 2 * (y * z + x * w) * sy, 0,
    2 * (x * z + y * w) * sz, 2 * (y * z - x * w) * sz, (1 - 2 * (x * x + y * y)) * sz, 0,
    tx, ty, tz, 1,
  ];
}
