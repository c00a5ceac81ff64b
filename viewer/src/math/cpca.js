// Relighting a CPCA-compressed diffuse bake straight from its compressed form
// (Sloan, Hall, Hart & Snyder 2003, eq. 4; docs/compression.md):
//
//     B = (m_k . L) + sum_{j < M} w_j (e_kj . L)
//
// The page keeps each vertex's cluster k and its M stored weights on the GPU
// (vertexTexels, the layout of prt_cpca.vert's uVertexData, as
// prtkit.render.cpca_gl.CpcaPrtMesh uploads it) and every frame computes the
// K * (M + 1) per-cluster light products here (clusterLight, a port of
// prtkit.compress.cpca.CompressedTransfer.cluster_light), uploaded as
// uClusterLight.  Nothing is decompressed.
//
// Plain ES module (no build step) so that `node --test` loads the very file the
// viewer bundles (viewer/tests/cpca.test.mjs compares it with Python).

/**
 * @typedef {object} Cpca
 * @property {number} clusters K
 * @property {number} pca M (principal vectors per cluster)
 * @property {number} channels C (1 or 3)
 * @property {number} n2 SH coefficients per channel (order^2)
 * @property {ArrayLike<number>} means K * D stored values (D = C * n2), row-major
 * @property {ArrayLike<number>} bases K * M * D stored values, row-major
 * @property {ArrayLike<number> | null} weightScale K * M (null for float data)
 * @property {ArrayLike<number> | null} meanScale K
 * @property {ArrayLike<number> | null} basisScale K
 */

/**
 * The float32 cluster tables of clusterTables, scales applied.
 * @typedef {object} CpcaTables
 * @property {Float64Array} means K * D
 * @property {Float64Array} bases K * M * D
 */

const f32 = Math.fround;

/**
 * Float32 value of stored table entry i of a row with scale s (CompressedTransfer.cluster_means /
 * cluster_bases: float32(stored) * float32(scale), one float32 rounding).
 * @param {ArrayLike<number>} stored
 * @param {ArrayLike<number> | null} scales one per row
 * @param {number} rowLength
 * @param {number} count
 */
function tableValues(stored, scales, rowLength, count) {
  const out = new Float64Array(count);
  for (let i = 0; i < count; i++) {
    const v = f32(stored[i]);
    out[i] = scales ? f32(v * f32(scales[Math.floor(i / rowLength)])) : v;
  }
  return out;
}

/**
 * The per-cluster light products, scales folded in: mean (K, 3) and principal vectors (K, M, 3),
 * as float32 like CompressedTransfer.cluster_light.
 *
 * light: the (rotated) SH light, n2 rows of RGB, light[3 * k + c].  For one transfer channel each
 * colour of the light meets that channel (v[0] @ L); for three, colour c meets channel c.
 * @param {Cpca} ct
 * @param {ArrayLike<number>} light
 * @param {CpcaTables} [tables] float tables from clusterTables (cached)
 * @returns {{mean: Float32Array, basis: Float32Array}} mean[3 * k + c], basis[(k * M + j) * 3 + c]
 */
export function clusterLight(ct, light, tables) {
  const { clusters: K, pca: M, channels: C, n2 } = ct;
  if (C !== 1 && C !== 3) throw new Error(`cluster_light: channels must be 1 or 3, got ${C}`);
  if (light.length !== 3 * n2) throw new Error(`light: expected ${n2} x 3 values, got ${light.length}`);
  const t = tables ?? clusterTables(ct);
  const D = C * n2;
  const L = new Float64Array(3 * n2);
  for (let i = 0; i < L.length; i++) L[i] = f32(light[i]); // np.asarray(light, dtype=np.float32)
  /** @type {(v: Float64Array, off: number, out: Float64Array, o: number) => void} */
  const dot = (v, off, out, o) => {
    for (let c = 0; c < 3; c++) {
      const ch = C === 1 ? 0 : c;
      let s = 0;
      for (let k = 0; k < n2; k++) s += v[off + ch * n2 + k] * L[3 * k + c];
      out[o + c] = s;
    }
  };
  const mean = new Float32Array(3 * K), basis = new Float32Array(3 * K * M);
  const tmp = new Float64Array(3);
  for (let k = 0; k < K; k++) {
    dot(t.means, k * D, tmp, 0);
    for (let c = 0; c < 3; c++) mean[3 * k + c] = tmp[c];
    for (let j = 0; j < M; j++) {
      dot(t.bases, (k * M + j) * D, tmp, 0);
      const ws = ct.weightScale ? f32(ct.weightScale[k * M + j]) : 1;
      for (let c = 0; c < 3; c++) basis[(k * M + j) * 3 + c] = ct.weightScale ? f32(tmp[c]) * ws : tmp[c];
    }
  }
  return { mean, basis };
}

/**
 * The float32 cluster tables (means K*D, bases K*M*D), scales applied: computed once per bake.
 * @param {Cpca} ct
 * @returns {CpcaTables}
 */
export function clusterTables(ct) {
  const D = ct.channels * ct.n2;
  return {
    means: tableValues(ct.means, ct.meanScale, D, ct.clusters * D),
    bases: tableValues(ct.bases, ct.basisScale, ct.pca * D, ct.clusters * ct.pca * D),
  };
}

/**
 * clusterLight's products as uClusterLight texels (RGBA32F, cluster k owns M + 1 texels from
 * k * (M + 1): the mean's product, then each principal vector's; RGB in .rgb), written into `out`
 * (at least K * (M + 1) * 4 floats) as CpcaPrtMesh.draw packs them.
 * @param {Cpca} ct
 * @param {ArrayLike<number>} light
 * @param {Float32Array} out
 * @param {CpcaTables} [tables]
 */
export function clusterLightTexels(ct, light, out, tables) {
  const { mean, basis } = clusterLight(ct, light, tables);
  const K = ct.clusters, M = ct.pca;
  out.fill(0);
  for (let k = 0; k < K; k++) {
    const base = k * (M + 1) * 4;
    for (let c = 0; c < 3; c++) out[base + c] = mean[3 * k + c];
    for (let j = 0; j < M; j++) for (let c = 0; c < 3; c++) out[base + 4 * (j + 1) + c] = basis[(k * M + j) * 3 + c];
  }
  return out;
}

/**
 * Per-vertex texels of prt_cpca.vert's uVertexData: vertex v owns ceil((M + 1) / 4) texels holding
 * (cluster, w_0, ..., w_{M-1}) zero padded; weights as stored (quantised integers as their integer
 * values: the scales live in the cluster products).  label(v) and weight(v, j) read the data.
 * @param {number} nVertices
 * @param {number} M
 * @param {(v: number) => number} label
 * @param {(v: number, j: number) => number} weight
 * @param {Float32Array} [out] at least nVertices * vquads * 4 floats (zeroed)
 */
export function vertexTexels(nVertices, M, label, weight, out) {
  const stride = 4 * Math.ceil((M + 1) / 4);
  const data = out ?? new Float32Array(nVertices * stride);
  for (let v = 0; v < nVertices; v++) {
    data[v * stride] = label(v);
    for (let j = 0; j < M; j++) data[v * stride + 1 + j] = weight(v, j);
  }
  return data;
}
