// The WebGL2 context and three.js renderer (colour management off: the GLSL
// writes display values itself), and when frames are drawn: continuously
// (?loop=1, the default, for the FPS readout) or on demand (?loop=0).
import * as THREE from "three";
import { ViewerError } from "./errors.js";
import { showError } from "./ui";

export function createRenderer(canvas: HTMLCanvasElement): { renderer: THREE.WebGLRenderer; gl: WebGL2RenderingContext } {
  const gl = canvas.getContext("webgl2", { antialias: true, alpha: false, preserveDrawingBuffer: true, powerPreference: "high-performance" });
  if (!gl) throw new ViewerError("WebGL2 is not available", "This browser or GPU offers no WebGL2 context, which the viewer needs (float textures, texelFetch, gl_VertexID).");
  THREE.ColorManagement.enabled = false;
  const renderer = new THREE.WebGLRenderer({ canvas, context: gl, antialias: true });
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  renderer.autoClear = true;
  renderer.debug.onShaderError = (g, _program, vs, fs) => {
    const log = [g.getShaderInfoLog(vs), g.getShaderInfoLog(fs)].filter(Boolean).join("\n").trim();
    showError("A shader failed to compile", log.slice(0, 2000) || "(no compiler log)");
  };
  return { renderer, gl };
}

export interface FrameScheduler {
  /** Ask for a frame (a no-op while looping: every frame is drawn). */
  request(): void;
  /** A promise of the number of the next frame drawn. */
  next(): Promise<number>;
  /** Called by the draw function after each frame. */
  drawn(frame: number): void;
  start(): void;
  /** Called with each frame's time in ms (the draw, plus the slow-frame stub), after the draw. */
  observe(cb: (ms: number) => void): void;
  /** ?slowframe=MS: busy-wait this long in every frame (a test hook standing in for a slow machine). */
  slowMs: number;
}

export function frameScheduler(renderer: THREE.WebGLRenderer, loop: boolean, drawPage: () => void): FrameScheduler {
  const waiters: ((n: number) => void)[] = [];
  const observers: ((ms: number) => void)[] = [];
  let dirty = true, scheduled = false;
  const draw = () => {
    const t0 = performance.now();
    drawPage();
    if (self.slowMs > 0) while (performance.now() - t0 < self.slowMs) { /* a slow machine */ }
    const ms = performance.now() - t0;
    for (const cb of observers) cb(ms);
  };
  const request = () => {
    dirty = true;
    if (loop || scheduled) return;
    scheduled = true;
    requestAnimationFrame(() => {
      scheduled = false;
      if (dirty) {
        dirty = false;
        draw();
      }
    });
  };
  const self: FrameScheduler = {
    request,
    next: () => new Promise<number>((resolve) => { waiters.push(resolve); request(); }),
    drawn: (frame) => waiters.splice(0).forEach((f) => f(frame)),
    start: () => (loop ? renderer.setAnimationLoop(draw) : request()),
    observe: (cb) => { observers.push(cb); },
    slowMs: 0,
  };
  return self;
}
