// The viewer's bake reader (src/kinds/sh/bake_glb.js) against .glb files written by
// the prtkit CLI, compared with numpy's reading of the same bakes as .npz.
// tests/viewer/test_viewer_glb.py writes the files and PRTKIT_BAKE_GLB_DIR/cases.json
// and runs
//
//   PRTKIT_BAKE_GLB_DIR=DIR node --test viewer/tests/bake_glb.test.mjs
//
// Without PRTKIT_BAKE_GLB_DIR (a plain `node --test viewer/tests/`) the test
// is skipped, and the reader (which needs three from viewer/node_modules) is
// not even loaded.
import { test } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { join } from "node:path";

const dir = process.env.PRTKIT_BAKE_GLB_DIR;
const REL = 1e-6;

if (!dir) {
  test("bake .glb reader vs numpy", { skip: "PRTKIT_BAKE_GLB_DIR is not set (tests/viewer/test_viewer_glb.py sets it)" }, () => {});
} else {
  const { readBake, setValues } = await import("../src/kinds/sh/bake_glb.js");
  const { ViewerError } = await import("../src/core/errors.js");
  const doc = JSON.parse(readFileSync(join(dir, "cases.json"), "utf8"));

  const read = (name) => {
    const b = readFileSync(join(dir, name));
    return readBake(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), name);
  };

  /** Every value of `actual` within REL (relative) of `expected`. */
  const close = (actual, expected, what) => {
    assert.ok(actual, `${what}: missing`);
    assert.equal(actual.length, expected.length, `${what}: ${actual.length} values, expected ${expected.length}`);
    for (let i = 0; i < expected.length; i++) {
      const a = actual[i], e = expected[i];
      if (!(Math.abs(a - e) <= REL * Math.max(Math.abs(a), Math.abs(e)))) {
        assert.fail(`${what}[${i}] = ${a}, expected ${e}`);
      }
    }
  };

  const attribute = (geometry, name) => {
    const a = geometry.getAttribute(name);
    return a && Array.from({ length: a.count * a.itemSize }, (_, i) => a.getComponent(Math.floor(i / a.itemSize), i % a.itemSize));
  };

  for (const [name, c] of Object.entries(doc.cases)) {
    test(`${name}: ${c.glb} as written by prtkit`, async () => {
      const bake = await read(c.glb);
      assert.equal(bake.order, c.order);
      assert.equal(bake.channels, c.channels);
      assert.equal(bake.meta.mode, c.mode);
      assert.equal(bake.nVertices, c.positions.length / 3);
      close(bake.positions, c.positions, "positions");
      close(Array.from(bake.index.array), c.faces, "faces");
      close(bake.centre.toArray(), c.centre, "bounding-sphere centre");
      close([bake.radius], [c.radius], "bounding-sphere radius");
      const n2 = c.order * c.order;
      if (c.material && c.material.type === "glossy") {
        assert.ok(bake.glossy, "a glossy bake read as diffuse");
        assert.equal(bake.glossy.lobe, c.material.lobe);
        assert.equal(bake.glossy.exponent, c.material.exponent);
        close([bake.glossy.phongExponent], [c.material.phong_exponent], "Phong exponent");
        close(bake.glossy.diffuse, c.material.diffuse, "diffuse colour");
        close(bake.glossy.specular, c.material.specular, "specular colour");
        assert.equal(bake.perChannel, n2 * n2);
        close(bake.normals, c.normals, "normals");
      } else {
        assert.equal(bake.glossy, null);
        assert.equal(bake.perChannel, n2);
        assert.equal(bake.normals, null, "normals are read for glossy bakes only");
        close(attribute(bake.geometry, "normal"), c.normals, "NORMAL");
      }
      assert.deepEqual(Object.keys(bake.sets).sort(), Object.keys(c.sets).sort(), "dense transfer sets");
      for (const [set, values] of Object.entries(c.sets)) close(setValues(bake, set), values, `set ${set}`);
      if (!c.compression) {
        assert.equal(bake.compressed, null);
        return;
      }
      const x = c.compression, got = bake.compressed;
      assert.ok(got, "a compressed bake read as dense");
      assert.equal(got.bits, x.bits);
      assert.equal(got.ct.clusters, x.clusters);
      assert.equal(got.ct.pca, x.pca);
      assert.deepEqual([got.ct.channels, got.ct.n2], x.shape);
      close(got.labels, x.labels, "CPCA labels");
      close(got.weights, x.weights, "CPCA weights");
      close(got.ct.means, x.means, "CPCA means");
      close(got.ct.bases, x.bases, "CPCA bases");
      for (const [key, field] of [["weight_scale", "weightScale"], ["mean_scale", "meanScale"], ["basis_scale", "basisScale"]]) {
        if (x[key] === null) assert.equal(got.ct[field], null, `${key}: expected none for ${x.bits}-bit data`);
        else close(got.ct[field], x[key], `CPCA ${key}`);
      }
      // The texels prt_cpca.vert reads: (cluster, weights) per vertex, padded to vec4s.
      const stride = 4 * got.vquads, V = bake.nVertices, M = x.pca;
      assert.equal(got.vertexData.length, V * stride);
      for (let v = 0; v < V; v++) {
        assert.equal(got.vertexData[v * stride], x.labels[v]);
        for (let j = 0; j < M; j++) assert.equal(got.vertexData[v * stride + 1 + j], got.weights[v * M + j]);
      }
    });
  }

  test("files that are not prtkit bakes: a ViewerError saying what is wrong", async () => {
    for (const [name, parts] of Object.entries(doc.broken)) {
      await assert.rejects(read(name), (e) => {
        assert.ok(e instanceof ViewerError, `${name}: ${e}`);
        const text = `${e.title}: ${e.message}`;
        for (const p of parts) assert.ok(text.includes(p), `${name}: ${JSON.stringify(text)} does not say ${JSON.stringify(p)}`);
        return true;
      });
    }
  });
}
