// The second drag: shift+drag or right-drag turns the light (and the
// background with it) instead of orbiting the camera, 0.4 degrees a pixel.  The moves are summed and
// applied once per animation frame, so slow frames never queue input behind them.
const LIGHT_DRAG_DEG_PER_PX = 0.4;

/** Calls turn(dYaw, dPitch) in degrees while the light is dragged on `canvas`. */
export function attachLightDrag(canvas: HTMLCanvasElement, turn: (dYaw: number, dPitch: number) => void): void {
  let drag: { x: number; y: number; id: number } | null = null;
  let dx = 0, dy = 0, scheduled = false;
  const apply = () => {
    scheduled = false;
    if (dx === 0 && dy === 0) return;
    const x = dx, y = dy;
    dx = dy = 0;
    turn(x * LIGHT_DRAG_DEG_PER_PX, y * LIGHT_DRAG_DEG_PER_PX);
  };
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    if (e.button === 2 || (e.button === 0 && e.shiftKey)) {
      drag = { x: e.clientX, y: e.clientY, id: e.pointerId };
      canvas.setPointerCapture(e.pointerId);
    }
  }, { capture: true });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag || e.pointerId !== drag.id) return;
    dx += e.clientX - drag.x;
    dy += e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (!scheduled) { scheduled = true; requestAnimationFrame(apply); }
  });
  const end = (e: PointerEvent) => { if (drag && e.pointerId === drag.id) { drag = null; apply(); } };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
}
