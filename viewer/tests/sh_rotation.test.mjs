// The viewer's SH rotation (src/math/sh_rotation.js) against prtkit.sh.rotate,
// through the shared vectors of tools/make_sh_vectors.py.
//
//   node --test viewer/tests/            (or: cd viewer && npm test)
//
// PRTKIT_SH_VECTORS=path.json reads another vector file (tests/viewer/test_viewer.py
// regenerates one from the current Python code).
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { fileURLToPath } from "node:url";
import { bandBlocks, eulerYXZ, rotateSH, rotationMatrix } from "../src/math/sh_rotation.js";

const path = process.env.PRTKIT_SH_VECTORS || fileURLToPath(new URL("./sh_rotation_vectors.json", import.meta.url));
const doc = JSON.parse(readFileSync(path, "utf8"));
const TOL = 1e-5;

function maxAbsDiff(a, b) {
  assert.equal(a.length, b.length);
  let m = 0;
  for (let i = 0; i < a.length; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}

test("vector file is present and covers orders 1..6", () => {
  const orders = new Set(doc.cases.map((c) => c.order));
  for (let o = 1; o <= 6; o++) assert.ok(orders.has(o), `order ${o} missing from ${path}`);
  assert.ok(doc.cases.length >= 30);
});

test("rotateSH matches prtkit.sh.rotate to 1e-5", () => {
  let worst = 0;
  for (const [i, c] of doc.cases.entries()) {
    const R = c.R.flat();
    const got = rotateSH(c.coeffs.flat(), 3, R);
    const d = maxAbsDiff(got, c.rotated.flat());
    worst = Math.max(worst, d);
    assert.ok(d < TOL, `case ${i} (order ${c.order}): max |js - python| = ${d}`);
  }
  console.log(`# ${doc.cases.length} cases, worst |js - python| = ${worst.toExponential(2)}`);
});

test("eulerYXZ matches prtkit.sh.euler_yxz", () => {
  for (const e of doc.euler_yxz) {
    const d = maxAbsDiff(eulerYXZ(...e.ypr), e.R.flat());
    assert.ok(d < 1e-12, `ypr ${e.ypr}: ${d}`);
  }
});

test("band matrices are orthogonal and band 1 is R", () => {
  for (const c of doc.cases.filter((c) => c.order === 6)) {
    const blocks = bandBlocks(c.R.flat(), 6);
    assert.ok(maxAbsDiff(blocks[1], c.R.flat()) === 0);
    const n = 36, M = rotationMatrix(c.R.flat(), 6);
    for (let i = 0; i < n; i++) {
      for (let j = 0; j < n; j++) {
        let s = 0;
        for (let k = 0; k < n; k++) s += M[i * n + k] * M[j * n + k];
        assert.ok(Math.abs(s - (i === j ? 1 : 0)) < 1e-9, `M M^T [${i},${j}] = ${s}`);
      }
    }
  }
});

test("rotations compose: rotate(rotate(c, A), B) = rotate(c, B A)", () => {
  const A = eulerYXZ(30, 40, 50), B = eulerYXZ(-70, 10, 200);
  const BA = [0, 1, 2].flatMap((i) => [0, 1, 2].map((j) => B[3 * i] * A[j] + B[3 * i + 1] * A[3 + j] + B[3 * i + 2] * A[6 + j]));
  const c = doc.cases.find((x) => x.order === 5).coeffs.flat();
  const d = maxAbsDiff(rotateSH(rotateSH(c, 3, A), 3, B), rotateSH(c, 3, BA));
  assert.ok(d < 1e-9, `${d}`);
});
