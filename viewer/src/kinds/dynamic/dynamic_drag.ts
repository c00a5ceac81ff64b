// Dragging in a dynamic scene (docs/viewer.md, "Dynamic scenes"): a left-drag on a draggable object (a
// blocker or a light's marker) moves it on the floor plane, the horizontal plane through the point
// grabbed, so it keeps its height and never goes under the floor; alt+drag moves it up and down, kept
// above the floor.  The object picked is the draggable nearest the camera under the pointer (other
// meshes, such as the floor, are not hit-tested and never hide one).  Pointer moves are coalesced: the
// latest one is applied once per animation frame, so slow frames never queue input.
import * as THREE from "three";

export interface DragOptions {
  canvas: HTMLCanvasElement;
  camera: THREE.PerspectiveCamera;
  /** The objects that can be dragged (world matrices kept current by the page). */
  objects: THREE.Object3D[];
  /** The floor's height: a drag keeps an object's lowest point at or above it. */
  floorY: number;
  /** The lowest point of `o` below its origin (origin y minus its lowest world y), for the floor clamp. */
  depthBelow(o: THREE.Object3D): number;
  /** The camera's controls, off while an object is held. */
  controls: { enabled: boolean };
  /** How far from the scene's centre a point may be moved (grazing rays give far points). */
  centre: THREE.Vector3;
  reach: number;
  /** Put `o`'s origin at world `p` (the page moves the node and re-shades). */
  move(o: THREE.Object3D, p: THREE.Vector3): void;
  start?(o: THREE.Object3D): void;
}

/** Attach the drag; returns the function that picks the draggable under a client point (for tests). */
export function attachObjectDrag(d: DragOptions): (x: number, y: number) => THREE.Object3D | null {
  const ray = new THREE.Raycaster();
  const ndc = new THREE.Vector2();
  const rayAt = (x: number, y: number) => {
    const r = d.canvas.getBoundingClientRect();
    ndc.set(((x - r.left) / r.width) * 2 - 1, -((y - r.top) / r.height) * 2 + 1);
    ray.setFromCamera(ndc, d.camera);
    return ray.ray;
  };
  const pick = (x: number, y: number) => {
    rayAt(x, y);
    const hits = ray.intersectObjects(d.objects, false); // sorted nearest first
    return hits.length ? { object: hits[0].object, point: hits[0].point } : null;
  };
  let held: { o: THREE.Object3D; id: number; plane: THREE.Plane; offset: THREE.Vector3; vertical: boolean } | null = null;
  let pending: { x: number; y: number } | null = null, scheduled = false;
  const apply = () => {
    scheduled = false;
    if (!held || !pending) return;
    const { x, y } = pending;
    pending = null;
    const hit = rayAt(x, y).intersectPlane(held.plane, new THREE.Vector3());
    if (!hit || hit.distanceTo(d.centre) > d.reach) return; // parallel, behind, or toward the horizon
    const origin = new THREE.Vector3().setFromMatrixPosition(held.o.matrixWorld);
    const p = hit.add(held.offset);
    if (held.vertical) { p.x = origin.x; p.z = origin.z; } else p.y = origin.y;
    p.y = Math.max(p.y, d.floorY + d.depthBelow(held.o));
    d.move(held.o, p);
  };
  d.canvas.addEventListener("pointerdown", (e) => {
    if (e.button !== 0 || e.shiftKey || e.ctrlKey || e.metaKey) return;
    const h = pick(e.clientX, e.clientY);
    if (!h) return;
    e.stopImmediatePropagation(); // not an orbit
    d.controls.enabled = false;
    const origin = new THREE.Vector3().setFromMatrixPosition(h.object.matrixWorld);
    const vertical = e.altKey;
    const normal = vertical
      ? new THREE.Vector3().subVectors(d.camera.position, h.point).setY(0).normalize()
      : new THREE.Vector3(0, 1, 0);
    if (normal.lengthSq() === 0) normal.set(0, 0, 1);
    held = { o: h.object, id: e.pointerId, plane: new THREE.Plane().setFromNormalAndCoplanarPoint(normal, h.point), offset: origin.sub(h.point), vertical };
    d.canvas.setPointerCapture(e.pointerId);
    d.canvas.style.cursor = "grabbing";
    d.start?.(h.object);
  }, { capture: true });
  d.canvas.addEventListener("pointermove", (e) => {
    if (!held) {
      if (e.buttons === 0) d.canvas.style.cursor = pick(e.clientX, e.clientY) ? "grab" : "";
      return;
    }
    if (e.pointerId !== held.id) return;
    pending = { x: e.clientX, y: e.clientY };
    if (!scheduled) { scheduled = true; requestAnimationFrame(apply); }
  });
  const end = (e: PointerEvent) => {
    if (!held || e.pointerId !== held.id) return;
    apply();
    held = null;
    d.controls.enabled = true;
    d.canvas.style.cursor = "";
  };
  d.canvas.addEventListener("pointerup", end);
  d.canvas.addEventListener("pointercancel", end);
  return (x, y) => pick(x, y)?.object ?? null;
}
