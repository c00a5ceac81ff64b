// The viewer's glossy material factors (src/math/glossy.js) against
// prtkit.transfer.glossy.GlossyMaterial (lobe_factors, diffuse_factors,
// from_meta), through vectors written by tests/viewer/test_viewer.py
// (write_glossy_vectors).
//
//   node --test viewer/tests/            (or: cd viewer && npm test)
//
// PRTKIT_GLOSSY_VECTORS=path.json reads another vector file (tests/viewer/test_viewer.py
// regenerates one from the current Python code).
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { diffuseFactors, lobeFactors, materialFromMeta } from "../src/math/glossy.js";

const path = process.env.PRTKIT_GLOSSY_VECTORS || fileURLToPath(new URL("./glossy_vectors.json", import.meta.url));
const doc = JSON.parse(readFileSync(path, "utf8"));
const TOL = 1e-7; // below float32 uniform precision; the worst case is Python's quadrature of t^0.125

test("lobe and diffuse factors match GlossyMaterial to 1e-7", () => {
  assert.ok(doc.cases.length >= 40, `only ${doc.cases.length} cases in ${path}`);
  let worst = 0;
  for (const c of doc.cases) {
    const m = materialFromMeta(c.meta);
    assert.equal(m.phongExponent, c.phong_exponent, `phong exponent of ${JSON.stringify(c.meta)}`);
    const got = [...lobeFactors(m, c.order)], dif = [...diffuseFactors(c.order)];
    assert.equal(got.length, c.lobe_factors.length);
    for (let l = 0; l < c.order; l++) {
      const d = Math.max(Math.abs(got[l] - c.lobe_factors[l]), Math.abs(dif[l] - c.diffuse_factors[l]));
      worst = Math.max(worst, d);
      assert.ok(d < TOL, `${c.meta.lobe}:${c.meta.exponent} order ${c.order} band ${l}: js ${got[l]} / ${dif[l]}, python ${c.lobe_factors[l]} / ${c.diffuse_factors[l]}`);
    }
    assert.deepEqual(m.diffuse, c.diffuse);
    assert.deepEqual(m.specular, c.specular);
  }
  console.log(`# ${doc.cases.length} cases, worst |js - python| = ${worst.toExponential(2)}`);
});

test("materials Python refuses are refused", () => {
  assert.ok(doc.refused.length >= 5);
  for (const meta of doc.refused) assert.throws(() => materialFromMeta(meta), undefined, JSON.stringify(meta));
});
