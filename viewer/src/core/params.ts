// The page's URL parameters (docs/viewer.md, "URL parameters"), with the
// defaults of prtkit.render.gl so a view can be reproduced exactly.
import { ViewerError } from "./errors.js";

export const DEFAULT_FOV = 35;
export const AUTO_YAW = 0;
export const AUTO_PITCH = 15;
export const DEFAULT_BACKGROUND = [0.2, 0.2, 0.2];

export interface Params {
  /** model=URL: the bake fetched (default data/model.glb); `model=` (empty): start with no bake (core/bake_files.ts). */
  model: string | null;
  /** drop=ID: a bake the user dropped or picked, kept in this browser (core/bake_files.ts); wins over model. */
  drop: string | null;
  light: string | null;
  env: string | null;
  size: [number, number] | null;
  yaw: number;
  pitch: number;
  dist: number | null;
  fov: number;
  rot: [number, number, number];
  exposure: number;
  set: string | null;
  ui: boolean;
  loop: boolean;
  background: "env" | number[] | null;
  /** panel=open|closed: the panel's state on load (null: remembered, or by the window's shape). */
  panel: boolean | null;
  /** exposure=auto: exposure from each map's luminance (the panel's "auto exposure"). */
  autoExposure: boolean;
  /** adapt=0: never lower the resolution while interacting. */
  adapt: boolean;
  /** slowframe=MS: a test hook, every frame busy-waits MS ms more (a slow machine). */
  slowFrameMs: number;
}

const badParam = (message: string) => new ViewerError("Bad URL parameter", message);

export function parseParams(search: string): Params {
  const q = new URLSearchParams(search);
  const nums = (name: string, text: string, min: number, max: number): number[] => {
    const v = text.split(",").map((s) => Number(s.trim()));
    if (v.length < min || v.length > max || v.some((x) => !Number.isFinite(x))) {
      throw badParam(`${name}=${text}: expected ${min === max ? min : `${min} to ${max}`} comma-separated numbers`);
    }
    return v;
  };
  const p: Params = {
    model: q.get("model") === "" ? null : (q.get("model") ?? "data/model.glb"),
    drop: q.get("drop") || null,
    light: q.get("light"),
    env: q.get("env"),
    size: null,
    yaw: AUTO_YAW,
    pitch: AUTO_PITCH,
    dist: null,
    fov: DEFAULT_FOV,
    rot: [0, 0, 0],
    exposure: 0,
    set: q.get("set"),
    ui: q.get("ui") !== "0",
    loop: q.get("loop") !== "0",
    background: null,
    panel: q.get("panel") === "open" ? true : q.get("panel") === "closed" ? false : null,
    autoExposure: q.get("exposure") === "auto",
    adapt: q.get("adapt") !== "0",
    slowFrameMs: 0,
  };
  const slow = q.get("slowframe");
  if (slow) {
    p.slowFrameMs = nums("slowframe", slow, 1, 1)[0];
    if (!(p.slowFrameMs >= 0 && p.slowFrameMs <= 5000)) throw badParam(`slowframe=${slow}: expected 0..5000 ms`);
  }
  const size = q.get("size");
  if (size) {
    const m = /^\s*(\d+)\s*(?:[xX]\s*(\d+))?\s*$/.exec(size);
    const w = m ? Number(m[1]) : NaN, h = m ? Number(m[2] ?? m[1]) : NaN;
    if (!(w >= 16 && w <= 8192 && h >= 16 && h <= 8192)) throw badParam(`size=${size}: expected WxH, 16..8192`);
    p.size = [w, h];
  }
  const cam = q.get("camera");
  if (cam && cam.trim().toLowerCase() !== "auto") {
    const v = nums("camera", cam, 2, 3);
    if (!(v[1] > -90 && v[1] < 90)) throw badParam(`camera=${cam}: pitch must be in (-90, 90)`);
    if (v.length === 3 && !(v[2] > 0)) throw badParam(`camera=${cam}: distance must be positive`);
    [p.yaw, p.pitch] = v;
    p.dist = v.length === 3 ? v[2] : null;
  }
  const fov = q.get("fov");
  if (fov) {
    p.fov = nums("fov", fov, 1, 1)[0];
    if (!(p.fov >= 1 && p.fov <= 170)) throw badParam(`fov=${fov}: expected 1..170 degrees`);
  }
  const rot = q.get("rot");
  if (rot) {
    const v = nums("rot", rot, 1, 3);
    p.rot = [v[0], v[1] ?? 0, v[2] ?? 0];
  }
  const ev = q.get("exposure");
  if (ev && ev !== "auto") p.exposure = nums("exposure", ev, 1, 1)[0];
  const bg = q.get("bg");
  if (bg) {
    if (bg === "env") p.background = "env";
    else {
      const v = nums("bg", bg, 1, 3);
      p.background = v.length === 1 ? [v[0], v[0], v[0]] : v.length === 3 ? v : DEFAULT_BACKGROUND;
    }
  }
  return p;
}
