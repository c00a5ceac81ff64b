// Maps the user brings: an equirect .hdr (Radiance RGBE) or .exr dropped on the page or picked with the
// panel's "open map…", decoded in the browser (three.js HDRLoader / EXRLoader, negative values clamped to 0
// as prtkit.lights.load_environment does) and kept under "drop:NAME" beside the server's maps.  Their SH
// light is projected here at the bake's order, as prtkit.lights.project_equirect does (pixel centres, the
// exact solid angle of each row, prtkit's real SH: k = l(l+1)+m, no Condon-Shortley phase, +Y polar axis,
// azimuth atan2(x, z)); the server's maps keep the Python projection.  Also: the auto exposure of a map.
import * as THREE from "three";
import { EXRLoader } from "three/examples/jsm/loaders/EXRLoader.js";
import { HDRLoader } from "three/examples/jsm/loaders/HDRLoader.js";
import { ViewerError } from "./errors.js";

/** A decoded map: RGBA float32, row 0 = the image's top row (the layout of loaders.loadEnvPixels). */
export interface DroppedMap {
  name: string;
  width: number;
  height: number;
  rgba: Float32Array;
}

/** The maps brought this session, by "drop:NAME". */
export const droppedMaps = new Map<string, DroppedMap>();

/** Whether the file `name` is taken for a map (by its extension, as decodeMap reads it); any other is offered as a bake. */
export function isMapFile(name: string): boolean {
  return ["hdr", "pic", "exr"].includes(name.toLowerCase().split(".").pop() ?? "");
}

/** Decode an .hdr / .exr file into a map (ViewerError if it is neither or not 2:1 equirect). */
export function decodeMap(name: string, buf: ArrayBuffer): DroppedMap {
  const ext = name.toLowerCase().split(".").pop() ?? "";
  let out: { width: number; height: number; data: Float32Array; channels: number; bottomUp: boolean };
  try {
    if (ext === "exr") {
      const d = new EXRLoader().setDataType(THREE.FloatType).parse(buf) as unknown as { width: number; height: number; data: Float32Array; format: number };
      out = { width: d.width, height: d.height, data: d.data, channels: d.format === THREE.RGBAFormat ? 4 : 1, bottomUp: true };
    } else if (ext === "hdr" || ext === "pic") {
      const d = new HDRLoader().setDataType(THREE.FloatType).parse(buf) as unknown as { width: number; height: number; data: Float32Array };
      out = { width: d.width, height: d.height, data: d.data, channels: 4, bottomUp: false };
    } else {
      throw new ViewerError("Not an environment map", `${name}: drop an equirect .hdr or .exr map`);
    }
  } catch (e) {
    if (e instanceof ViewerError) throw e;
    throw new ViewerError("Unreadable environment map", `${name}: ${e instanceof Error ? e.message : String(e)}`);
  }
  const { width: w, height: h, data, channels } = out;
  if (ext !== "exr") rgbeAsPrtkit(data, w * h);
  if (!(w > 0 && h > 0) || w !== 2 * h) {
    throw new ViewerError("Unusable environment map", `${name}: ${w}x${h} is not a 2:1 equirect map (prtkit view --light reads crosses and faces)`);
  }
  const rgba = new Float32Array(w * h * 4);
  for (let y = 0; y < h; y++) {
    const src = out.bottomUp ? h - 1 - y : y;
    for (let x = 0; x < w; x++) {
      const i = (src * w + x) * channels, o = (y * w + x) * 4;
      for (let c = 0; c < 3; c++) {
        const v = data[i + (channels === 4 ? c : 0)];
        rgba[o + c] = v > 0 && Number.isFinite(v) ? v : 0; // negative (DWAA ringing) and NaN to 0
      }
      rgba[o + 3] = 1;
    }
  }
  return { name, width: w, height: h, rgba };
}

/**
 * HDRLoader decodes RGBE as m 2^(e-128) / 255; Radiance and OpenCV (prtkit's reader) as m 2^(e-136), i.e.
 * / 256.  Rescale so that a dropped .hdr projects as `prtkit render --light` would.
 */
function rgbeAsPrtkit(data: Float32Array, pixels: number): void {
  for (let i = 0; i < 4 * pixels; i++) if (i % 4 !== 3) data[i] *= 255 / 256;
}

/** The map as the texture the background and the wavelet worker use (row 0 = top, nearest: filtered by hand). */
export function mapTexture(m: DroppedMap): THREE.DataTexture {
  const tex = new THREE.DataTexture(m.rgba, m.width, m.height, THREE.RGBAFormat, THREE.FloatType);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.wrapS = tex.wrapT = THREE.ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.needsUpdate = true;
  return tex;
}

/**
 * SH coefficients (order^2 x 3, row k) of an equirect map, as prtkit.lights.project_equirect: per row a
 * Fourier sum over the columns (azimuth phi = pi/2 - alpha of each column centre), weighted by the row's
 * exact solid angle (2 pi / W)(cos theta_top - cos theta_bottom), times K_lm P_l^m(cos theta).
 */
export function projectEquirect(m: DroppedMap, order: number): Float64Array {
  const { width: w, height: h, rgba } = m;
  const n2 = order * order;
  const out = new Float64Array(n2 * 3);
  const cosm = new Float64Array(w * order), sinm = new Float64Array(w * order);
  for (let x = 0; x < w; x++) {
    const phi = Math.PI / 2 - 2 * Math.PI * ((x + 0.5) / w - 0.5);
    for (let mm = 0; mm < order; mm++) { cosm[x * order + mm] = Math.cos(mm * phi); sinm[x * order + mm] = Math.sin(mm * phi); }
  }
  // K_lm (with sqrt 2 for m > 0) for the normalised basis.
  const fact = (n: number) => { let f = 1; for (let i = 2; i <= n; i++) f *= i; return f; };
  const K = new Float64Array(n2);
  for (let l = 0; l < order; l++) for (let mm = 0; mm <= l; mm++) {
    K[l * (l + 1) + mm] = Math.sqrt(((2 * l + 1) / (4 * Math.PI)) * (fact(l - mm) / fact(l + mm))) * (mm > 0 ? Math.SQRT2 : 1);
  }
  const fc = new Float64Array(order * 3), fs = new Float64Array(order * 3), P = new Float64Array(n2);
  for (let y = 0; y < h; y++) {
    const t0 = (Math.PI * y) / h, t1 = (Math.PI * (y + 1)) / h, theta = (Math.PI * (y + 0.5)) / h;
    const dOmega = ((2 * Math.PI) / w) * (Math.cos(t0) - Math.cos(t1));
    fc.fill(0); fs.fill(0);
    for (let x = 0; x < w; x++) {
      const o = (y * w + x) * 4;
      for (let mm = 0; mm < order; mm++) {
        const c = cosm[x * order + mm], s = sinm[x * order + mm];
        for (let ch = 0; ch < 3; ch++) { fc[mm * 3 + ch] += rgba[o + ch] * c; fs[mm * 3 + ch] += rgba[o + ch] * s; }
      }
    }
    // Associated Legendre P_l^m(cos theta), no Condon-Shortley phase.
    const z = Math.cos(theta), st = Math.sin(theta);
    for (let mm = 0; mm < order; mm++) {
      let pmm = 1;
      for (let i = 1; i <= mm; i++) pmm *= (2 * i - 1) * st;
      P[mm * (mm + 1) + mm] = pmm;
      if (mm + 1 < order) P[(mm + 1) * (mm + 2) + mm] = z * (2 * mm + 1) * pmm;
      for (let l = mm + 2; l < order; l++) {
        P[l * (l + 1) + mm] = ((2 * l - 1) * z * P[(l - 1) * l + mm] - (l + mm - 1) * P[(l - 2) * (l - 1) + mm]) / (l - mm);
      }
    }
    for (let l = 0; l < order; l++) for (let mm = 0; mm <= l; mm++) {
      const wgt = dOmega * K[l * (l + 1) + mm] * P[l * (l + 1) + mm];
      for (let ch = 0; ch < 3; ch++) {
        out[3 * (l * (l + 1) + mm) + ch] += wgt * fc[mm * 3 + ch];
        if (mm > 0) out[3 * (l * (l + 1) - mm) + ch] += wgt * fs[mm * 3 + ch];
      }
    }
  }
  return out;
}

/** Luminance (Rec. 709) percentile of a map, each pixel weighted by its solid angle; the map as RGBA rows, top first. */
export function luminancePercentile(rgba: Float32Array, w: number, h: number, q: number): number {
  const step = Math.max(1, Math.floor(Math.sqrt((w * h) / 65536))); // at most ~64k samples
  const lum: number[] = [], wts: number[] = [];
  for (let y = 0; y < h; y += step) {
    const wt = Math.sin((Math.PI * (y + 0.5)) / h);
    for (let x = 0; x < w; x += step) {
      const o = (y * w + x) * 4;
      lum.push(0.2126 * rgba[o] + 0.7152 * rgba[o + 1] + 0.0722 * rgba[o + 2]);
      wts.push(wt);
    }
  }
  const idx = lum.map((_, i) => i).sort((a, b) => lum[a] - lum[b]);
  const total = wts.reduce((a, b) => a + b, 0);
  let acc = 0;
  for (const i of idx) { acc += wts[i]; if (acc >= q * total) return lum[i]; }
  return lum[idx[idx.length - 1]] ?? 0;
}

/** The percentile and the display value it is mapped to by auto exposure. */
export const AUTO_PERCENTILE = 0.9, AUTO_TARGET = 0.5;

/**
 * Auto exposure (EV, a tenth, -6..6): the map's 90th luminance percentile (by solid angle) shown at half
 * white, so the sky is not blown out; without pixels (a light JSON) the mean radiance, L00 Y00, the same way.
 */
export function autoExposure(tex: THREE.DataTexture | null, coeffs: Float64Array | null): number {
  let key = 0;
  if (tex) {
    const img = tex.image as { data: Float32Array; width: number; height: number };
    key = luminancePercentile(img.data, img.width, img.height, AUTO_PERCENTILE);
  } else if (coeffs) {
    key = 0.28209479177387814 * (0.2126 * coeffs[0] + 0.7152 * coeffs[1] + 0.0722 * coeffs[2]);
  }
  if (!(key > 0)) return 0;
  return Math.max(-6, Math.min(6, Math.round(10 * Math.log2(AUTO_TARGET / key)) / 10));
}
