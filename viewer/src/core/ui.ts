// The page around the canvas (index.html): the error box, the control panel
// (environment and transfer selects, exposure and light sliders, background
// checkbox, map picker, auto exposure, screenshot and view-URL buttons), its
// collapse button (remembered in localStorage), the kind's help with the
// keyboard shortcuts, the info line, the frame-rate and relight readouts, and
// the notice at the bottom left (reduced resolution while moving).
import type * as THREE from "three";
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

/** localStorage key of the panel's open / collapsed state. */
export const PANEL_KEY = "prtkit.viewer.panel";
/** The panel's width plus margins: wider windows than tall by this leave room beside a framed model. */
const PANEL_ROOM = 2 * 280;

/** A keyboard shortcut as the help lists it. */
export interface Shortcut { keys: string; what: string }

/** The control panel: its selects filled by the caller, its inputs reported to `on`. */
export class Panel {
  readonly envSelect = $<HTMLSelectElement>("env");
  readonly setSelect = $<HTMLSelectElement>("set");
  readonly autoExposure = $<HTMLInputElement>("autoexp");
  private readonly exposureInput = $<HTMLInputElement>("exposure");
  private readonly yawInput = $<HTMLInputElement>("yaw");
  private readonly pitchInput = $<HTMLInputElement>("pitch");
  private readonly fpsEl = $("fps-draw");
  private readonly toggle = $<HTMLButtonElement>("panel-toggle");
  /** Pages call this after each map / light they load (auto exposure, set up by view_common.wireInput). */
  envLoaded: (tex: THREE.DataTexture | null, coeffs: Float64Array | null) => void = () => {};

  /**
   * `hidden`: ?ui=0.  `open`: ?panel=open|closed, else the state remembered in localStorage, else open
   * only where the window leaves room beside the model (collapsed on narrow windows, e.g. 1024x768).
   */
  constructor(hidden: boolean, open: boolean | null = null) {
    if (hidden) document.body.classList.add("noui");
    let stored: string | null = null;
    try { stored = localStorage.getItem(PANEL_KEY); } catch { /* storage off */ }
    const initial = open ?? (stored === "open" ? true : stored === "closed" ? false : window.innerWidth - window.innerHeight >= PANEL_ROOM);
    this.setOpen(initial, false);
    this.toggle.addEventListener("click", () => this.setOpen(!this.isOpen()));
  }

  isOpen(): boolean { return !document.body.classList.contains("panel-collapsed"); }

  /** Open or collapse the panel (remembered unless `remember` is false). */
  setOpen(open: boolean, remember = true): void {
    document.body.classList.toggle("panel-collapsed", !open);
    this.toggle.setAttribute("aria-expanded", String(open));
    this.toggle.title = `${open ? "hide" : "show"} the controls (H)`;
    if (remember) { try { localStorage.setItem(PANEL_KEY, open ? "open" : "closed"); } catch { /* storage off */ } }
  }

  fill(select: HTMLSelectElement, options: { value: string; label: string }[], value: string): void {
    for (const o of options) select.add(new Option(o.label, o.value));
    select.value = value;
    select.disabled = select.options.length < 2; // one option: shown, nothing to pick
  }

  /** Add an option (a dropped map) unless it is there; select it. */
  addOption(select: HTMLSelectElement, value: string, label: string): void {
    if (![...select.options].some((o) => o.value === value)) select.add(new Option(label, value));
    select.disabled = select.options.length < 2;
  }

  /** The kind's help: its paragraphs, then its keyboard shortcuts. */
  help(paragraphs: string[], shortcuts: Shortcut[]): void {
    const el = $("help");
    el.replaceChildren();
    for (const t of paragraphs) {
      const p = document.createElement("p");
      p.textContent = t;
      el.append(p);
    }
    const dl = document.createElement("dl");
    dl.setAttribute("aria-label", "keyboard shortcuts");
    for (const s of shortcuts) {
      const dt = document.createElement("dt"), dd = document.createElement("dd");
      dt.textContent = s.keys;
      dd.textContent = s.what;
      dl.append(dt, dd);
    }
    el.append(dl);
  }

  /** The line under the fps: the per-frame relight time of pages that relight on the CPU ("" hides it). */
  relight(text: string): void {
    $("relight").textContent = text;
  }

  /** The notice at the bottom left ("" hides it). */
  notice(text: string): void {
    const n = $("notice");
    n.textContent = text;
    n.hidden = !text;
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

/**
 * The frame-rate readout of every page: draw frames per second over half-second windows and the last
 * draw's time, or the last frame's time without a loop (?loop=0).
 */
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
      panel.fps(`${fps.toFixed(fps < 10 ? 1 : 0)} fps · ${(1000 / Math.max(fps, 1e-3)).toFixed(1)} ms/frame · draw ${frameMs.toFixed(1)} ms`);
      frames = 0;
      windowStart = now;
    }
  };
}
