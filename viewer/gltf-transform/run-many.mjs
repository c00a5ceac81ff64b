// Run many glTF-Transform CLI commands in one node process: the CLI's own program (what
// @gltf-transform/cli/bin/cli.js runs), its arguments parsed as on the command line, with
// --config loaded once.  Each bin/cli.js start spends about a second on node and the Draco and
// meshopt codecs; tests/io/test_gltf_tools_matrix.py runs dozens of commands through this.
//
//   node viewer/gltf-transform/run-many.mjs [--config CONFIG.mjs] JOBS.json RESULTS.json
//
// JOBS.json: [["copy", "in.glb", "out.glb"], ["draco", "in.glb", "out2.glb", "--method", "sequential"], ...]
// RESULTS.json: [{"ok": true} | {"ok": false, "error": "the message"}, ...], one per job, in order.
import console from "node:console";
import { readFileSync, writeFileSync } from "node:fs";
import process from "node:process";

const args = process.argv.slice(2);
const at = args.indexOf("--config");
const config = at >= 0 ? args.splice(at, 2)[1] : null;
const [jobsFile, resultsFile] = args;
if (!jobsFile || !resultsFile) {
  console.error("usage: node run-many.mjs [--config CONFIG.mjs] JOBS.json RESULTS.json");
  process.exit(2);
}
// The CLI looks for --config in process.argv when it is first imported (cli/src/cli.ts).
process.argv = [process.argv[0], process.argv[1], ...(config ? ["--config", config] : [])];
const { program, programReady } = await import("@gltf-transform/cli");
const caporal = await import("@donmccurdy/caporal"); // the instance the CLI's program wraps
program.disableGlobalOption("--silent"); // as bin/cli.js
await programReady;

const jobs = JSON.parse(readFileSync(jobsFile, "utf8"));
const results = [];
for (const job of jobs) {
  try {
    await caporal.program.run(job.map(String));
    results.push({ ok: true });
  } catch (e) {
    results.push({ ok: false, error: String(/** @type {any} */ (e)?.message ?? e) });
  }
}
writeFileSync(resultsFile, JSON.stringify(results));
