// prtkit's three.js light export (prtkit.lights.exports.to_three) read by the
// real three (viewer/node_modules, r187): ObjectLoader().parse of the exported
// LightProbe JSON, then sh.getIrradianceAt / sh.getAt at normals against
// prtkit's irradiance and radiance.  tests/runtimes/test_light_exports.py writes the
// cases and runs
//
//   PRTKIT_THREE_LIGHTPROBE=cases.json node --test viewer/tests/three_lightprobe.test.mjs
//
// Without PRTKIT_THREE_LIGHTPROBE (a plain `node --test viewer/tests/`) the
// test is skipped and three is not loaded.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";

const path = process.env.PRTKIT_THREE_LIGHTPROBE;

function relError(got, want) {
  let num = 0;
  let den = 0;
  for (let i = 0; i < want.length; i++) {
    for (let c = 0; c < 3; c++) {
      num = Math.max(num, Math.abs(got[i][c] - want[i][c]));
      den = Math.max(den, Math.abs(want[i][c]));
    }
  }
  return num / den;
}

if (!path) {
  test("three LightProbe export", { skip: "PRTKIT_THREE_LIGHTPROBE is not set (tests/runtimes/test_light_exports.py sets it)" }, () => {});
} else {
  const THREE = await import("three");
  const doc = JSON.parse(readFileSync(path, "utf8"));
  const probe = new THREE.ObjectLoader().parse(doc.probe);
  const at = (fn) =>
    doc.normals.map(([x, y, z]) => {
      const v = fn.call(probe.sh, new THREE.Vector3(x, y, z), new THREE.Vector3());
      return [v.x, v.y, v.z];
    });

  test("ObjectLoader gives a LightProbe whose toJSON is the exported layout", () => {
    assert.ok(probe.isLightProbe);
    assert.equal(probe.intensity, doc.probe.object.intensity);
    const back = probe.toJSON();
    assert.deepEqual(back.metadata, doc.probe.metadata);
    assert.deepEqual(Object.keys(back.object).sort(), Object.keys(doc.probe.object).sort());
    assert.deepEqual(back.object.sh, doc.probe.object.sh);
    assert.equal(back.object.uuid, doc.probe.object.uuid);
  });

  test("sh.getIrradianceAt matches prtkit's irradiance to 1e-6", () => {
    const e = relError(at(probe.sh.getIrradianceAt), doc.irradiance);
    console.log(`# three getIrradianceAt: rel ${e.toExponential(2)} over ${doc.normals.length} normals`);
    assert.ok(e < 1e-6, `relative error ${e}`);
  });

  test("sh.getAt matches prtkit's radiance to 1e-6", () => {
    const e = relError(at(probe.sh.getAt), doc.radiance);
    console.log(`# three getAt: rel ${e.toExponential(2)} over ${doc.normals.length} normals`);
    assert.ok(e < 1e-6, `relative error ${e}`);
  });
}
