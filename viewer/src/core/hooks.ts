// The page's test hooks (viewer/tests/e2e.mjs, docs/viewer.md "Tests"):
// window.prtkitReady / prtkitFrame / prtkitError / prtkitKind / prtkitFile and the window.prtkit API.

export interface ViewerApi {
  setLightRotation(yaw: number, pitch?: number, roll?: number): Promise<number>;
  getLightRotation(): [number, number, number];
  setExposure(ev: number): Promise<number>;
  setSet(name: string): Promise<number>;
  setEnvironment(name: string): Promise<number>;
  setCamera(yaw: number, pitch: number, dist?: number): Promise<number>;
  frame(): Promise<number>;
  state(): Record<string, unknown>;
}

declare global {
  interface Window {
    /** true from the first frame drawn */
    prtkitReady: boolean;
    /** frames drawn */
    prtkitFrame: number;
    /** "title: message" of the error shown, if any */
    prtkitError: string | null;
    /** The kind of the bake shown (kinds/index.ts names it), null on the page with no bake. */
    prtkitKind: string | null;
    /** The name of the bake file shown (the last segment of model=, or the dropped file's name), else null. */
    prtkitFile: string | null;
    prtkit: ViewerApi;
    /** What every page adds (core/page_tools.ts): the view URL, the resolution scale while interacting. */
    prtkitTools: { viewUrl(): string; resolutionScale(): number };
  }
}

export function initHooks(): void {
  window.prtkitReady = false;
  window.prtkitFrame = 0;
  window.prtkitError = null;
  window.prtkitKind = null;
  window.prtkitFile = null;
}
