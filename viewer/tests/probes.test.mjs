// The viewer's probe-grid reader and shading (src/kinds/probes/probes.js):
// * on a .glb built here, byte by byte, in the layout of docs/probes.md ("Files"), against closed forms:
//   an open sky (M = I) under L(w) = c + g.w gives E(n) = pi c + (2 pi / 3) g.n at every point; half-way
//   between two probes whose light differs only in c, with a normal across the axis, E is the mean of the
//   two; the SH basis and the octahedral texel at known directions; a file whose counts do not match the
//   grid is refused naming it;
// * on the .glb prtkit writes for a room (a floor and a crate, probes moved and invalid), against
//   prtkit.kinds.probes.probe_irradiance at points and normals in PRTKIT_PROBES_DIR/cases.json (1e-6 of
//   the largest: Python's relight_probes rounds the incident SH to float32, probes.js keeps float64).
// tests/viewer/test_viewer_probes.py writes that folder and runs
//
//   PRTKIT_PROBES_DIR=DIR node --test viewer/tests/probes.test.mjs
//
// Without PRTKIT_PROBES_DIR (a plain `node --test viewer/tests/`) the tests are skipped.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";

const dir = process.env.PRTKIT_PROBES_DIR;
if (!dir) {
  test("probe grid reader and shading", { skip: "PRTKIT_PROBES_DIR is not set (tests/viewer/test_viewer_probes.py sets it)" }, () => {});
} else {
  const { isProbesGlb, octTexel, probeIrradiance, readProbesGlb, relightProbes, shBasis } = await import("../src/kinds/probes/probes.js");

  const K1 = Math.sqrt(3 / (4 * Math.PI)); // band-1 normalisation: y_1m = K1 (x, y, z) for m = -1, 0, 1

  /** A probe .glb of a 2 x 1 x 1 grid over [0, 2] x [0, 1] x [0, 1], order 2, depth maps of size S. */
  function probeGlb({ transfer = null, counts = [2, 1, 1], S = 4 } = {}) {
    const P = 2, n2 = 4;
    const arrays = [
      ["positions", "VEC3", 5126, new Float32Array([0.5, 0.5, 0.5, 1.5, 0.5, 0.5])],
      ["requested", "VEC3", 5126, new Float32Array([0.5, 0.5, 0.5, 1.5, 0.5, 0.5])],
      ["valid", "SCALAR", 5121, new Uint8Array([1, 1])],
      ["moved", "SCALAR", 5121, new Uint8Array([0, 0])],
      ["backFraction", "SCALAR", 5126, new Float32Array(P)],
      ["meanDistance", "SCALAR", 5126, new Float32Array([100, 100])],
      ["transfer", "SCALAR", 5126, transfer ?? new Float32Array(P * n2 * n2).map((_, i) => (Math.floor(i / n2) % n2 === i % n2 ? 1 : 0))],
      ["depth", "VEC2", 5126, new Float32Array(P * S * S * 2).map((_, i) => (i % 2 ? 1e4 : 100))],
    ];
    const ext = { format: "prtkit-probe-bake", version: 1, convention: "prtkit-sh-v1", counts, bounds: [[0, 0, 0], [2, 1, 1]], order: 2, rays: 64, mode: "shadowed", far: 100, depthSize: S, meta: {} };
    const views = [], accessors = [], parts = [];
    let off = 0;
    const comps = { SCALAR: 1, VEC2: 2, VEC3: 3 };
    for (const [key, type, ctype, a] of arrays) {
      const bytes = new Uint8Array(a.buffer);
      views.push({ buffer: 0, byteOffset: off, byteLength: bytes.length });
      accessors.push({ bufferView: views.length - 1, componentType: ctype, count: a.length / comps[type], type });
      ext[key] = accessors.length - 1;
      const padded = new Uint8Array(Math.ceil(bytes.length / 4) * 4);
      padded.set(bytes);
      parts.push(padded);
      off += padded.length;
    }
    const json = { asset: { version: "2.0" }, extensionsUsed: ["PRTKIT_probe_transfer"], extensions: { PRTKIT_probe_transfer: ext }, accessors, bufferViews: views, buffers: [{ byteLength: off }] };
    const text = new TextEncoder().encode(JSON.stringify(json));
    const jlen = Math.ceil(text.length / 4) * 4;
    const out = new Uint8Array(12 + 8 + jlen + 8 + off);
    const dv = new DataView(out.buffer);
    dv.setUint32(0, 0x46546c67, true); dv.setUint32(4, 2, true); dv.setUint32(8, out.length, true);
    dv.setUint32(12, jlen, true); dv.setUint32(16, 0x4e4f534a, true);
    out.fill(0x20, 20, 20 + jlen);
    out.set(text, 20);
    dv.setUint32(20 + jlen, off, true); dv.setUint32(24 + jlen, 0x004e4942, true);
    let at = 28 + jlen;
    for (const p of parts) { out.set(p, at); at += p.length; }
    return out.buffer;
  }

  /** The SH light (4 x 3) of L(w) = c + g.w per channel. */
  const linearLight = (c, g) => [0, 1, 2, 3].flatMap((k) => [0, 1, 2].map((ch) => (k === 0 ? c[ch] * Math.sqrt(4 * Math.PI) : g[ch][k - 1] / K1)));

  test("the sniffer claims a probe .glb only", () => {
    assert.equal(isProbesGlb(probeGlb()), true);
    assert.equal(isProbesGlb(new ArrayBuffer(40)), false);
    assert.equal(isProbesGlb(new TextEncoder().encode("not a glb at all, just text").buffer), false);
  });

  test("an open sky gives E = pi c + 2 pi / 3 g.n everywhere", () => {
    const grid = readProbesGlb(probeGlb(), "p.glb");
    assert.deepEqual(grid.counts, [2, 1, 1]);
    assert.equal(grid.probes, 2);
    const c = [1, 0.5, 0.25], g = [[0.1, 0.2, 0.3], [0, 0, 0.4], [-0.2, 0.1, 0]];
    const inc = relightProbes(grid, linearLight(c, g));
    const pts = [0.5, 0.5, 0.5, 1.2, 0.3, 0.9, 1.5, 0.5, 0.5, -3, 2, 5];
    const nrm = [0, 1, 0, 0.6, 0, 0.8, -1, 0, 0, 0, 0, -1];
    const E = probeIrradiance(grid, inc, pts, nrm);
    for (let v = 0; v < 4; v++) {
      for (let ch = 0; ch < 3; ch++) {
        const gn = g[ch][0] * nrm[3 * v] + g[ch][1] * nrm[3 * v + 1] + g[ch][2] * nrm[3 * v + 2];
        const want = Math.PI * c[ch] + ((2 * Math.PI) / 3) * gn;
        assert.ok(Math.abs(E[3 * v + ch] - want) < 1e-6, `vertex ${v} channel ${ch}: ${E[3 * v + ch]} vs ${want}`);
      }
    }
  });

  test("half-way between two probes, a normal across the axis gets the mean", () => {
    const M = new Float32Array(2 * 16);
    for (let i = 0; i < 4; i++) { M[i * 4 + i] = 1; M[16 + i * 4 + i] = 0.5; } // probe 1 sees half the sky
    const grid = readProbesGlb(probeGlb({ transfer: M }), "p.glb");
    const inc = relightProbes(grid, linearLight([1, 1, 1], [[0, 0, 0], [0, 0, 0], [0, 0, 0]]));
    const E = probeIrradiance(grid, inc, [1, 0.5, 0.5], [0, 1, 0]);
    assert.ok(Math.abs(E[0] - Math.PI * 0.75) < 1e-6, `${E[0]}`);
  });

  test("the SH basis and the octahedral texel at known directions", () => {
    const y = shBasis(0, 1, 0, 2, new Float64Array(4));
    [0.282095, 0, 0.488603, 0].forEach((v, i) => assert.ok(Math.abs(y[i] - v) < 1e-6, `y[${i}] = ${y[i]}`));
    const x = shBasis(1, 0, 0, 2, new Float64Array(4));
    assert.ok(Math.abs(x[1] - K1) < 1e-12 && Math.abs(x[3]) < 1e-12);
    assert.equal(octTexel(0, 1, 0, 8), 4 * 8 + 4); // straight up: the centre texel
    assert.equal(octTexel(1, 0, 0, 8), 4 * 8 + 7); // +x: u = 1, the last column
  });

  test("a file whose counts do not match the grid is refused naming it", () => {
    assert.throws(() => readProbesGlb(probeGlb({ counts: [3, 1, 1] }), "bad.glb"), (e) => e.title === "Unusable probe grid" && /^bad\.glb: positions: expected 3 x VEC3/.test(e.message));
    assert.throws(() => readProbesGlb(new ArrayBuffer(8), "x.glb"), /x\.glb: not a probe grid/);
  });

  test("prtkit's .glb of a room shades as probe_irradiance", () => {
    const doc = JSON.parse(readFileSync(join(dir, "cases.json"), "utf8"));
    const b = readFileSync(join(dir, doc.file));
    const grid = readProbesGlb(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), doc.file);
    assert.deepEqual(grid.counts, doc.counts);
    assert.equal(grid.valid.reduce((n, v) => n + v, 0), doc.valid);
    assert.equal(grid.scene?.positions.length, 3 * doc.sceneVertices);
    const E = probeIrradiance(grid, relightProbes(grid, doc.light), doc.points, doc.normals);
    const scale = Math.max(...doc.irradiance.map(Math.abs));
    let worst = 0;
    doc.irradiance.forEach((e, i) => { worst = Math.max(worst, Math.abs(E[i] - e) / scale); });
    console.log(`probe_irradiance vs probes.js: max |dE| / max E = ${worst.toExponential(2)} at ${doc.points.length / 3} points`);
    assert.ok(worst < 1e-6, `${worst}`); // relight_probes rounds the incident SH to float32; probes.js keeps float64
  });
}
