// The second drag: shift+drag or right-drag turns the light (and the
// background with it) instead of orbiting the camera, 0.4 degrees a pixel.
const LIGHT_DRAG_DEG_PER_PX = 0.4;

/** Calls turn(dYaw, dPitch) in degrees while the light is dragged on `canvas`. */
export function attachLightDrag(canvas: HTMLCanvasElement, turn: (dYaw: number, dPitch: number) => void): void {
  let drag: { x: number; y: number; id: number } | null = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("pointerdown", (e) => {
    if (e.button === 2 || (e.button === 0 && e.shiftKey)) {
      drag = { x: e.clientX, y: e.clientY, id: e.pointerId };
      canvas.setPointerCapture(e.pointerId);
    }
  }, { capture: true });
  canvas.addEventListener("pointermove", (e) => {
    if (!drag || e.pointerId !== drag.id) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    turn(dx * LIGHT_DRAG_DEG_PER_PX, dy * LIGHT_DRAG_DEG_PER_PX);
  });
  const end = (e: PointerEvent) => { if (drag && e.pointerId === drag.id) drag = null; };
  canvas.addEventListener("pointerup", end);
  canvas.addEventListener("pointercancel", end);
}
