// The page around the canvas (index.html): the error box, the control panel
// (environment and transfer selects, exposure and light sliders, background
// checkbox), the info line and the frame-rate readout.
import { ViewerError } from "./errors.js";

export const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

export function showError(title: string, message: string): void {
  const box = $<HTMLDivElement>("error");
  box.replaceChildren();
  const h = document.createElement("h2");
  h.textContent = title;
  const p = document.createElement("div");
  p.className = "message";
  p.textContent = message;
  box.append(h, p);
  if (window.prtkitReady) {
    // After the first frame (e.g. a failed environment switch): keep the view, offer to dismiss.
    const close = document.createElement("button");
    close.textContent = "Dismiss";
    close.addEventListener("click", () => { box.hidden = true; });
    box.append(close);
  } else {
    document.body.classList.add("failed"); // no half-built controls or blank canvas behind the message
  }
  box.hidden = false;
  $("loading").hidden = true;
  window.prtkitError = `${title}: ${message}`;
  console.error(`prtkit viewer: ${title}: ${message}`);
}

export function reportError(err: unknown, fallbackTitle = "The viewer failed"): void {
  if (err instanceof ViewerError) showError(err.title, err.message);
  else showError(fallbackTitle, err instanceof Error ? err.message : String(err));
}

export interface PanelHandlers {
  exposure(ev: number): void;
  yaw(deg: number): void;
  pitch(deg: number): void;
  set(name: string): void;
  environment(value: string): void;
  showBackground(on: boolean): void;
}

/** The control panel: its selects filled by the caller, its inputs reported to `on`. */
export class Panel {
  readonly envSelect = $<HTMLSelectElement>("env");
  readonly setSelect = $<HTMLSelectElement>("set");
  private readonly exposureInput = $<HTMLInputElement>("exposure");
  private readonly yawInput = $<HTMLInputElement>("yaw");
  private readonly pitchInput = $<HTMLInputElement>("pitch");
  private readonly fpsEl = $("fps");

  constructor(hidden: boolean) {
    if (hidden) document.body.classList.add("noui");
  }

  fill(select: HTMLSelectElement, options: { value: string; label: string }[], value: string): void {
    for (const o of options) select.add(new Option(o.label, o.value));
    select.value = value;
  }

  listen(on: PanelHandlers): void {
    this.exposureInput.addEventListener("input", () => on.exposure(Number(this.exposureInput.value)));
    this.yawInput.addEventListener("input", () => on.yaw(Number(this.yawInput.value)));
    this.pitchInput.addEventListener("input", () => on.pitch(Number(this.pitchInput.value)));
    this.setSelect.addEventListener("change", () => on.set(this.setSelect.value));
    this.envSelect.addEventListener("change", () => on.environment(this.envSelect.value));
    const showBg = $<HTMLInputElement>("showbg");
    showBg.addEventListener("change", () => on.showBackground(showBg.checked));
  }

  /** Show the exposure and light rotation in the sliders and their readouts. */
  sync(exposure: number, rot: readonly number[]): void {
    this.exposureInput.value = String(exposure);
    $("exposure-out").textContent = `${exposure >= 0 ? "+" : ""}${exposure.toFixed(1)} EV`;
    this.yawInput.value = String(rot[0]);
    $("yaw-out").textContent = `${Math.round(rot[0])}°`;
    this.pitchInput.value = String(rot[1]);
    $("pitch-out").textContent = `${Math.round(rot[1])}°`;
  }

  info(text: string): void {
    $("info").textContent = text;
  }

  fps(text: string): void {
    this.fpsEl.textContent = text;
  }
}

/** The frame-rate readout: frames per second over half-second windows, or the last frame's time without a loop. */
export function fpsMeter(panel: Panel, loop: boolean): (frameMs: number) => void {
  let frames = 0, windowStart = performance.now();
  return (frameMs) => {
    if (!loop) {
      panel.fps(`on demand (loop=0) · last frame ${frameMs.toFixed(1)} ms to submit`);
      return;
    }
    frames++;
    const now = performance.now();
    if (now - windowStart >= 500) {
      const fps = (frames * 1000) / (now - windowStart);
      panel.fps(`${fps.toFixed(fps < 10 ? 1 : 0)} fps · ${(1000 / Math.max(fps, 1e-3)).toFixed(1)} ms/frame`);
      frames = 0;
      windowStart = now;
    }
  };
}
