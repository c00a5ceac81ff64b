// End-to-end checks of the viewer in a real browser (headless Chromium on
// SwiftShader through playwright-core).  Run by tests/viewer/test_viewer.py, which
// starts the `prtkit view` servers, bakes the model and compares the
// screenshots written here with `prtkit render`:
//
//   node viewer/tests/e2e.mjs CONFIG.json
//
// CONFIG: {"chromium": "/usr/bin/chromium", "out": DIR, "size": "256x256",
//          "env": BASE_URL (a bake served with --light MAP),
//          "sun": BASE_URL (the same bake with a sun light JSON),
//          "glossy": BASE_URL (a glossy bake, served with the sun light JSON),
//          "compressed": {"name": BASE_URL, ...} (CPCA-compressed bakes served with --light MAP),
//          "broken": {"name": BASE_URL, ...} (servers of unusable .glb files),
//          "cases": {...} (camera/rotation/exposure per screenshot, see below)}
//
// Writes DIR/<name>.png screenshots of the canvas and DIR/results.json, and
// exits non-zero with a message when the page itself misbehaves (never
// ready, script errors, no readable error element for a broken file).
import { readFileSync, writeFileSync, mkdtempSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { chromium } from "playwright-core";

const config = JSON.parse(readFileSync(process.argv[2], "utf8"));
const out = config.out;
const size = config.size ?? "256x256";
const results = { shots: {}, checks: {}, errors: {}, timings: {} };
const failures = [];
const check = (name, ok, detail) => {
  results.checks[name] = { ok: !!ok, detail };
  if (!ok) failures.push(`${name}: ${detail}`);
};

const profile = mkdtempSync(join(tmpdir(), "prtkit-e2e-"));
const t0 = Date.now();
const context = await chromium.launchPersistentContext(profile, {
  executablePath: config.chromium ?? "/usr/bin/chromium",
  headless: true,
  viewport: { width: 640, height: 480 },
  deviceScaleFactor: 1,
  args: ["--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-quic",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--force-color-profile=srgb"],
});
results.timings.launch_ms = Date.now() - t0;

async function open(url, { expectError = false } = {}) {
  const page = await context.newPage();
  const problems = [];
  page.on("pageerror", (e) => problems.push(`pageerror: ${e.message}`));
  page.on("console", (m) => { if (m.type() === "error") problems.push(`console: ${m.text()}`); });
  const t = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.prtkitReady || window.prtkitError, null, { timeout: 60000 });
  const err = await page.evaluate(() => window.prtkitError);
  if (!expectError && err) throw new Error(`${url}: the page reports an error: ${err}`);
  return { page, problems, ms: Date.now() - t };
}

async function shot(page, name) {
  const path = join(out, `${name}.png`);
  await page.locator("canvas").screenshot({ path });
  results.shots[name] = path;
}

const q = (o) => Object.entries(o).map(([k, v]) => `${k}=${encodeURIComponent(String(v)).replace(/%2C/g, ",")}`).join("&");
const C = config.cases;

try {
  // (1) The bake under an environment map, compared with prtkit render by the caller.
  {
    const d = C.env_default;
    const { page, problems, ms } = await open(`${config.env}/?${q({ model: "data/model.glb", env: "user", size, camera: d.camera, exposure: d.exposure ?? 0, ui: 0, loop: 0 })}`);
    results.timings.first_load_ms = ms;
    await shot(page, "env_default");
    // Through the page API: rotate the light, change exposure and transfer set.
    const r = C.env_rotated;
    await page.evaluate(async (r) => {
      await window.prtkit.setSet(r.set);
      await window.prtkit.setExposure(r.exposure);
      await window.prtkit.setLightRotation(...r.rot);
    }, r);
    await shot(page, "env_rotated");
    const l = C.bundled;
    await page.evaluate(async (l) => {
      await window.prtkit.setEnvironment(l.env);
      await window.prtkit.setSet(l.set);
      await window.prtkit.setExposure(l.exposure ?? 0);
      await window.prtkit.setLightRotation(0, 0, 0);
    }, l);
    await shot(page, "bundled");
    results.state_bundled = await page.evaluate(() => window.prtkit.state());
    check("no script errors (env page)", problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // The same rotated view set entirely through URL parameters.
  {
    const r = C.env_rotated;
    const { page, problems } = await open(`${config.env}/?${q({ model: "data/model.glb", env: "user", size, camera: r.camera, rot: r.rot.join(","), exposure: r.exposure, set: r.set, ui: 0, loop: 0 })}`);
    await shot(page, "env_rotated_url");
    check("no script errors (URL page)", problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // (2) A sun from +X, then the light turned by yaw 180 (the caller checks the lit side moved).
  {
    const s = C.sun;
    const { page, problems } = await open(`${config.sun}/?${q({ model: "data/model.glb", light: "data/light.json", size, camera: s.camera, bg: s.bg, set: s.set, ui: 0, loop: 0 })}`);
    await shot(page, "sun_0");
    await page.evaluate(async () => { await window.prtkit.setLightRotation(180, 0, 0); });
    await shot(page, "sun_180");
    check("no script errors (sun page)", problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // (2b) A glossy bake (transfer matrices): the sun seen from two camera yaws (the caller checks the
  // highlight moves as in prtkit render), then a bundled HDRI from the same two yaws, the camera
  // moved through the page API so the per-frame view direction (uEye) is what changes.
  if (config.glossy) {
    const g = C.glossy;
    const { page, problems, ms } = await open(`${config.glossy}/?${q({ model: "data/model.glb", light: "data/light.json", size, camera: g.cameras[0].join(","), bg: g.bg, exposure: g.sun_exposure, ui: 0, loop: 0 })}`);
    results.timings.glossy_load_ms = ms;
    await shot(page, "glossy_sun_a");
    await page.evaluate(async (c) => { await window.prtkit.setCamera(...c); }, g.cameras[1]);
    await shot(page, "glossy_sun_b");
    await page.evaluate(async (g) => {
      await window.prtkit.setEnvironment(g.env);
      await window.prtkit.setExposure(g.env_exposure);
    }, g);
    await shot(page, "glossy_env_b");
    await page.evaluate(async (c) => { await window.prtkit.setCamera(...c); }, g.cameras[0]);
    await shot(page, "glossy_env_a");
    results.state_glossy = await page.evaluate(() => window.prtkit.state());
    results.info_glossy = await page.textContent("#info");
    check("no script errors (glossy page)", problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // (2c) CPCA-compressed bakes, drawn from the compressed form (prt_cpca.vert, cluster light per frame):
  // the map as given, then rotated through the page API (only the per-frame cluster products change).
  for (const [name, base] of Object.entries(config.compressed ?? {})) {
    const c = C.compressed;
    const { page, problems, ms } = await open(`${base}/?${q({ model: "data/model.glb", env: "user", size, camera: c.camera, exposure: c.exposure, ui: 0, loop: 0 })}`);
    results.timings[`${name}_load_ms`] = ms;
    await shot(page, `${name}_default`);
    await page.evaluate(async (r) => { await window.prtkit.setLightRotation(...r); }, c.rot);
    await shot(page, `${name}_rotated`);
    results[`state_${name}`] = await page.evaluate(() => window.prtkit.state());
    results[`info_${name}`] = await page.textContent("#info");
    check(`no script errors (${name} page)`, problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // Interaction: the full UI, continuous rendering, FPS readout, mouse drags.
  {
    const { page, problems } = await open(`${config.env}/?${q({ model: "data/model.glb", env: "user", panel: "open" })}`);
    await page.waitForFunction(() => /\d fps/.test(document.querySelector("#fps")?.textContent ?? ""), null, { timeout: 20000 });
    results.fps_text = await page.textContent("#fps");
    const envOptions = await page.$$eval("#env option", (os) => os.map((o) => o.value));
    const setOptions = await page.$$eval("#set option", (os) => os.map((o) => o.value));
    check("environment select lists the bundled HDRIs", envOptions.length >= 3 && envOptions.includes("env:user"), envOptions.join(", "));
    check("transfer select lists the stored sets", ["unshadowed", "shadowed", "interreflected"].every((s) => setOptions.includes(s)), setOptions.join(", "));
    const box = await page.locator("canvas").boundingBox();
    const cx = box.x + box.width * 0.65, cy = box.y + box.height * 0.5;
    const before = await page.evaluate(() => window.prtkit.state());
    // shift+drag: light yaw follows the horizontal motion, the camera stays.
    await page.keyboard.down("Shift");
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.mouse.move(cx + 100, cy, { steps: 5 });
    await page.mouse.up();
    await page.keyboard.up("Shift");
    const afterLight = await page.evaluate(() => window.prtkit.state());
    check("shift+drag rotates the light", Math.abs(afterLight.rot[0] - before.rot[0] - 40) < 1e-6 &&
      JSON.stringify(afterLight.camera) === JSON.stringify(before.camera), `${before.rot} -> ${afterLight.rot}`);
    // right-drag: the same.
    await page.mouse.move(cx, cy);
    await page.mouse.down({ button: "right" });
    await page.mouse.move(cx, cy + 50, { steps: 5 });
    await page.mouse.up({ button: "right" });
    const afterRight = await page.evaluate(() => window.prtkit.state());
    check("right-drag rotates the light", Math.abs(afterRight.rot[1] - afterLight.rot[1] - 20) < 1e-6, `${afterLight.rot} -> ${afterRight.rot}`);
    // plain drag orbits the camera (OrbitControls), the light stays.
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.mouse.move(cx - 120, cy, { steps: 5 });
    await page.mouse.up();
    const afterOrbit = await page.evaluate(() => window.prtkit.state());
    check("drag orbits the camera", JSON.stringify(afterOrbit.camera) !== JSON.stringify(afterRight.camera) &&
      JSON.stringify(afterOrbit.rot) === JSON.stringify(afterRight.rot), `${afterRight.camera} -> ${afterOrbit.camera}`);
    // The sliders follow the drags and drive the light.
    const yawSlider = await page.inputValue("#yaw");
    check("yaw slider shows the light yaw", Math.abs(Number(yawSlider) - afterOrbit.rot[0]) <= 1, `${yawSlider} vs ${afterOrbit.rot[0]}`);
    await page.locator("#exposure").fill("1.5");
    const ev = await page.evaluate(() => window.prtkit.state().exposure);
    check("exposure slider", ev === 1.5, String(ev));
    await page.selectOption("#set", "unshadowed");
    await page.waitForFunction(() => window.prtkit.state().set === "unshadowed");
    await page.selectOption("#env", "env:studio_small_03_512");
    await page.waitForFunction(() => window.prtkit.state().source === "env:studio_small_03_512", null, { timeout: 20000 });
    await page.evaluate(() => window.prtkit.frame());
    await page.screenshot({ path: join(out, "ui.png") });
    results.shots.ui = join(out, "ui.png");
    check("no script errors (UI page)", problems.length === 0, problems.join(" | "));
    await page.close();
  }
  // (3) Unusable files: a readable message in the page, not a blank canvas.
  for (const [name, base] of Object.entries(config.broken ?? {})) {
    const { page } = await open(`${base}/?${q({ model: "data/model.glb", env: "user", size })}`, { expectError: true });
    const box = page.locator("#error");
    const visible = await box.isVisible();
    const text = visible ? (await box.innerText()).trim() : "";
    const ready = await page.evaluate(() => window.prtkitReady);
    results.errors[name] = text;
    check(`error shown for ${name}`, visible && text.length > 20 && !ready, `visible=${visible} ready=${ready} text=${JSON.stringify(text)}`);
    await page.screenshot({ path: join(out, `error_${name}.png`) });
    await page.close();
  }
} catch (e) {
  failures.push(`exception: ${e && e.stack ? e.stack : e}`);
} finally {
  results.timings.total_ms = Date.now() - t0;
  results.failures = failures;
  writeFileSync(join(out, "results.json"), JSON.stringify(results, null, 2));
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
if (failures.length) {
  console.error(failures.join("\n"));
  process.exit(1);
}
console.log(`e2e: ${Object.keys(results.shots).length} screenshots, ${Object.keys(results.checks).length} checks passed in ${results.timings.total_ms} ms`);
