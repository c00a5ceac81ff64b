// What the page fetches from `prtkit view` (src/prtkit/cli/viewer_server.py): the
// file's bytes (read by the kind kinds/index.ts picks), the light JSON or an
// environment's SH projection and decoded pixels, and the index of the
// environments it offers.
import * as THREE from "three";
import { droppedMaps, mapTexture, projectEquirect } from "./env_files";
import { ViewerError } from "./errors.js";
import type { Params } from "./params";

const CONVENTION_LIGHT =
  "prtkit-sh-v1: real orthonormal, k=l(l+1)+m, no Condon-Shortley phase, +Y polar axis, glTF frame";

export async function fetchOk(url: string, what: string): Promise<Response> {
  let r: Response;
  try {
    r = await fetch(url);
  } catch (e) {
    throw new ViewerError(`Cannot load ${what}`, `${url}: ${e instanceof Error ? e.message : e} (is prtkit view still running?)`);
  }
  if (!r.ok) {
    const body = (await r.text().catch(() => "")).trim().split("\n")[0];
    throw new ViewerError(`Cannot load ${what}`, `${url}: HTTP ${r.status} ${r.statusText}${body ? ` (${body})` : ""}`);
  }
  return r;
}

/** The bytes of the file at `url` and its name (the last path segment), for kinds/index.ts to read. */
export async function loadModel(url: string): Promise<{ buf: ArrayBuffer; name: string }> {
  const name = decodeURIComponent(url.split("/").pop() || url);
  const buf = await (await fetchOk(url, "the model")).arrayBuffer();
  return { buf, name };
}

interface RawLight {
  coeffs: Float64Array; // order^2 x 3, row k
  order: number;
}

/** A light source as the page uses it: SH coefficients at the bake's order, the map's pixels if any. */
export interface LightData {
  label: string;
  coeffs: Float64Array; // order^2 x 3, row k
  order: number;
  envTexture: THREE.DataTexture | null;
  note: string;
}

function parseLight(doc: unknown, url: string): RawLight {
  const bad = (msg: string) => new ViewerError("Unusable light", `${url}: ${msg}`);
  if (!doc || typeof doc !== "object") throw bad("not a JSON object");
  const d = doc as Record<string, unknown>;
  if (d.format !== undefined && d.format !== "prtkit-light") throw bad(`format is ${JSON.stringify(d.format)}, expected "prtkit-light"`);
  if (d.convention !== CONVENTION_LIGHT) throw bad(`convention ${JSON.stringify(d.convention)} is not prtkit's (${CONVENTION_LIGHT})`);
  const order = Number(d.order);
  if (!Number.isInteger(order) || order < 1 || order > 32) throw bad(`order ${JSON.stringify(d.order)} is not an integer in 1..32`);
  const rows = d.coefficients;
  if (!Array.isArray(rows) || rows.length !== order * order) throw bad(`expected ${order * order} coefficient rows`);
  const coeffs = new Float64Array(order * order * 3);
  rows.forEach((row, k) => {
    if (!Array.isArray(row) || row.length !== 3 || row.some((x) => typeof x !== "number" || !Number.isFinite(x))) throw bad(`row ${k} is not three finite numbers`);
    for (let c = 0; c < 3; c++) coeffs[3 * k + c] = row[c];
  });
  return { coeffs, order };
}

async function loadLightJson(url: string): Promise<RawLight> {
  const text = await (await fetchOk(url, "the light")).text();
  let doc;
  try {
    doc = JSON.parse(text);
  } catch (e) {
    throw new ViewerError("Unusable light", `${url}: not JSON (${e instanceof Error ? e.message : e})`);
  }
  return parseLight(doc, url);
}

export async function loadEnvPixels(url: string): Promise<THREE.DataTexture> {
  const buf = await (await fetchOk(url, "the environment map")).arrayBuffer();
  const dv = new DataView(buf);
  const magic = String.fromCharCode(...new Uint8Array(buf, 0, Math.min(4, buf.byteLength)));
  if (buf.byteLength < 16 || magic !== "PRTE") throw new ViewerError("Unusable environment map", `${url}: not a prtkit pixel buffer`);
  const w = dv.getUint32(4, true), h = dv.getUint32(8, true), ch = dv.getUint32(12, true);
  if (ch !== 3 || buf.byteLength !== 16 + w * h * 12) throw new ViewerError("Unusable environment map", `${url}: size mismatch`);
  const rgb = new Float32Array(buf, 16, w * h * 3);
  const rgba = new Float32Array(w * h * 4);
  for (let i = 0; i < w * h; i++) {
    rgba[4 * i] = rgb[3 * i];
    rgba[4 * i + 1] = rgb[3 * i + 1];
    rgba[4 * i + 2] = rgb[3 * i + 2];
    rgba[4 * i + 3] = 1;
  }
  // Row 0 = the image's top row, uploaded unflipped, as gl.py does (texelFetch row 0 = top).
  const tex = new THREE.DataTexture(rgba, w, h, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter; // the shader filters by hand
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return tex;
}

export interface EnvEntry {
  name: string;
  label: string;
}

export async function loadEnvIndex(): Promise<{ environments: EnvEntry[]; light: string | null }> {
  try {
    const r = await fetch("env/index.json");
    if (!r.ok) return { environments: [], light: null };
    return await r.json();
  } catch {
    return { environments: [], light: null };
  }
}

/** The pixels of "env:NAME" (the server's decoding) or "drop:NAME" (a map the user brought, core/env_files.ts). */
export async function loadMapPixels(value: string): Promise<THREE.DataTexture> {
  if (value.startsWith("drop:")) {
    const map = droppedMaps.get(value);
    if (!map) throw new ViewerError("Unknown environment", `${value.slice(5)}: no such dropped map`);
    return mapTexture(map);
  }
  return loadEnvPixels(`env/${encodeURIComponent(value.slice(4))}/pixels.f32`);
}

/**
 * Loader of light sources ("light:URL", "env:NAME" or "drop:NAME") for a bake of `order`, each loaded once:
 * the coefficients padded or truncated to the bake's order (T . L only meets the first order^2).
 */
export function lightSourceLoader(order: number): (value: string) => Promise<LightData> {
  const cache = new Map<string, LightData>();
  const n2 = order * order;
  return async (value) => {
    const cached = cache.get(value);
    if (cached) return cached;
    let raw: RawLight;
    let envTexture: THREE.DataTexture | null = null;
    let label: string;
    if (value.startsWith("drop:")) {
      // A map the user dropped or picked (core/env_files.ts): projected here at the bake's order.
      const map = droppedMaps.get(value);
      if (!map) throw new ViewerError("Unknown environment", `${value.slice(5)}: no such dropped map`);
      raw = { coeffs: projectEquirect(map, order), order };
      envTexture = mapTexture(map);
      label = map.name;
    } else if (value.startsWith("light:")) {
      const url = value.slice(6);
      raw = await loadLightJson(url);
      label = url;
    } else {
      const name = encodeURIComponent(value.slice(4));
      [raw, envTexture] = await Promise.all([
        (async () => parseLight(await (await fetchOk(`env/${name}/sh.json?order=${order}`, "the environment's SH light")).json(), `env/${name}/sh.json`))(),
        loadEnvPixels(`env/${name}/pixels.f32`),
      ]);
      label = value.slice(4);
    }
    const coeffs = new Float64Array(n2 * 3);
    coeffs.set(raw.coeffs.subarray(0, Math.min(raw.coeffs.length, coeffs.length)));
    const note = raw.order === order ? "" : ` (light order ${raw.order} ${raw.order > order ? "truncated" : "zero-padded"} to ${order})`;
    const data = { label, coeffs, order: raw.order, envTexture, note };
    cache.set(value, data);
    return data;
  };
}

/** The light sources the page offers (the given light JSON, the server's environments, ?env=) and the first one shown. */
export function lightSources(params: Params, environments: EnvEntry[]): { sources: { value: string; label: string }[]; initial: string } {
  const sources: { value: string; label: string }[] = [];
  if (params.light) sources.push({ value: "light:" + params.light, label: `${decodeURIComponent(params.light.split("/").pop() || params.light)} (given, SH only)` });
  for (const e of environments) sources.push({ value: "env:" + e.name, label: e.label });
  if (params.env && !sources.some((s) => s.value === "env:" + params.env)) sources.push({ value: "env:" + params.env, label: params.env });
  if (!sources.length) throw new ViewerError("No light", "Give ?light=light.json or ?env=NAME (prtkit view --light MAP|light.json does).");
  const initial = params.light ? "light:" + params.light : params.env ? "env:" + params.env : sources[0].value;
  return { sources, initial };
}
