// The viewer's CPCA relighting (src/math/cpca.js) against
// prtkit.compress.cpca.CompressedTransfer.cluster_light, through the vectors of
// tools/make_cpca_vectors.py.
//
//   node --test viewer/tests/            (or: cd viewer && npm test)
//
// PRTKIT_CPCA_VECTORS=path.json reads another vector file (tests/viewer/test_viewer.py
// regenerates one from the current Python code).
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { clusterLight, clusterLightTexels, clusterTables, vertexTexels } from "../src/math/cpca.js";

const path = process.env.PRTKIT_CPCA_VECTORS || fileURLToPath(new URL("./cpca_vectors.json", import.meta.url));
const doc = JSON.parse(readFileSync(path, "utf8"));
const TOL = 1e-5;

const cpcaOf = (c) => ({
  clusters: c.clusters, pca: c.pca, channels: c.channels, n2: c.order * c.order,
  means: c.means, bases: c.bases, weightScale: c.weight_scale, meanScale: c.mean_scale, basisScale: c.basis_scale,
});

test("vector file covers 1 and 3 channels, 8/16/32 bits, VQ and PCA", () => {
  const has = (f) => doc.cases.some(f);
  assert.ok(doc.cases.length >= 8, `only ${doc.cases.length} cases in ${path}`);
  for (const bits of [8, 16, 32]) assert.ok(has((c) => c.bits === bits), `no ${bits}-bit case`);
  for (const ch of [1, 3]) assert.ok(has((c) => c.channels === ch), `no ${ch}-channel case`);
  assert.ok(has((c) => c.pca === 0) && has((c) => c.clusters === 1) && has((c) => c.pca % 4 === 1));
});

test("clusterLight matches CompressedTransfer.cluster_light to 1e-5", () => {
  let worst = 0;
  for (const c of doc.cases) {
    const ct = cpcaOf(c);
    const L = c.light.flat();
    const { mean, basis } = clusterLight(ct, L);
    const wantMean = c.mean_light.flat(), wantBasis = c.basis_light.flat(2);
    assert.equal(mean.length, wantMean.length);
    assert.equal(basis.length, wantBasis.length);
    const scale = Math.max(1, ...wantMean.map(Math.abs), ...wantBasis.map(Math.abs));
    const what = `C ${c.channels} order ${c.order} K ${c.clusters} M ${c.pca} ${c.bits}-bit`;
    for (let i = 0; i < mean.length; i++) {
      const d = Math.abs(mean[i] - wantMean[i]) / scale;
      worst = Math.max(worst, d);
      assert.ok(d < TOL, `${what}: mean product ${i}: js ${mean[i]}, python ${wantMean[i]}`);
    }
    for (let i = 0; i < basis.length; i++) {
      const d = Math.abs(basis[i] - wantBasis[i]) / scale;
      worst = Math.max(worst, d);
      assert.ok(d < TOL, `${what}: basis product ${i}: js ${basis[i]}, python ${wantBasis[i]}`);
    }
    // The texels of uClusterLight: cluster k owns M + 1 texels, mean's product first, RGB in .rgb.
    const M = c.pca, tex = clusterLightTexels(ct, L, new Float32Array(c.clusters * (M + 1) * 4).fill(7), clusterTables(ct));
    for (let k = 0; k < c.clusters; k++) {
      for (let j = 0; j <= M; j++) {
        const t = (k * (M + 1) + j) * 4;
        const want = j === 0 ? c.mean_light[k] : c.basis_light[k][j - 1];
        for (let ch = 0; ch < 3; ch++) assert.ok(Math.abs(tex[t + ch] - want[ch]) / scale < TOL, `${what}: texel ${t / 4}`);
        assert.equal(tex[t + 3], 0);
      }
    }
  }
  console.log(`# ${doc.cases.length} compressed transfers, worst |js - python| / scale = ${worst.toExponential(2)}`);
});

test("vertexTexels packs (cluster, stored weights) per vertex as CpcaPrtMesh", () => {
  for (const c of doc.cases) {
    const M = c.pca, V = c.labels.length, stride = 4 * Math.ceil((M + 1) / 4);
    const data = vertexTexels(V, M, (v) => c.labels[v], (v, j) => c.weights[v * M + j]);
    assert.equal(data.length, V * stride);
    for (let v = 0; v < V; v++) {
      assert.equal(data[v * stride], c.labels[v]);
      for (let j = 0; j < M; j++) assert.equal(data[v * stride + 1 + j], Math.fround(c.weights[v * M + j]));
      for (let j = M + 1; j < stride; j++) assert.equal(data[v * stride + j], 0);
    }
  }
});
