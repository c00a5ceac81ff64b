// The camera: prtkit.render.gl.orbit_camera's placement around the shown
// file's bounding sphere (yaw, pitch, distance in radii, or auto-fit), three.js
// OrbitControls for dragging it, and near/far planes around the sphere.
import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import type { Params } from "./params";

const AUTO_MARGIN = 1.08;

/** What the camera frames: a bounding sphere (prtkit.render.camera.bounding_sphere; view_common.boundingSphere). */
export interface Framing {
  centre: THREE.Vector3;
  radius: number;
}

export interface OrbitCamera {
  camera: THREE.PerspectiveCamera;
  controls: OrbitControls;
  /** The canvas size in CSS pixels: ?size=WxH or the window. */
  size(): { w: number; h: number };
  /** Place the camera as orbit_camera(yaw, pitch, dist) does (dist null: fit the bounding sphere). */
  place(yaw: number, pitch: number, dist: number | null): void;
  /** The camera as camera=YAW,PITCH,DIST would place it (degrees, distance in bounding radii). */
  pose(): { yaw: number; pitch: number; dist: number };
  /** Back to the view of the URL parameters. */
  reset(): void;
  /** Update matrices and near/far for this frame; returns projection * view. */
  update(): THREE.Matrix4;
}

export function orbitCamera(canvas: HTMLCanvasElement, bake: Framing, params: Params): OrbitCamera {
  const camera = new THREE.PerspectiveCamera(params.fov, 1, 0.01, 100);
  const controls = new OrbitControls(camera, canvas);
  controls.enablePan = false; // shift/right drag rotate the light instead
  controls.enableDamping = false;
  controls.target.copy(bake.centre);
  controls.minDistance = bake.radius * 1.05;
  controls.maxDistance = bake.radius * 50;

  const size = () => (params.size ? { w: params.size[0], h: params.size[1] } : { w: window.innerWidth, h: window.innerHeight });
  const autoDist = () => {
    const { w, h } = size();
    const halfY = (params.fov * Math.PI) / 360;
    const halfX = Math.atan((Math.tan(halfY) * w) / h);
    return AUTO_MARGIN / Math.sin(Math.min(halfX, halfY));
  };
  const place = (yaw: number, pitch: number, dist: number | null) => {
    const d = dist ?? autoDist();
    const y = (yaw * Math.PI) / 180, p = (pitch * Math.PI) / 180;
    const dir = new THREE.Vector3(Math.sin(y) * Math.cos(p), Math.sin(p), Math.cos(y) * Math.cos(p));
    camera.position.copy(bake.centre).addScaledVector(dir, d * bake.radius);
    camera.up.set(0, 1, 0);
    camera.lookAt(bake.centre);
  };
  place(params.yaw, params.pitch, params.dist);

  const viewProj = new THREE.Matrix4();
  return {
    camera,
    controls,
    size,
    place,
    reset: () => place(params.yaw, params.pitch, params.dist),
    pose() {
      const d = camera.position.clone().sub(bake.centre);
      const r = d.length();
      return { yaw: (Math.atan2(d.x, d.z) * 180) / Math.PI, pitch: (Math.asin(Math.max(-1, Math.min(1, d.y / r))) * 180) / Math.PI, dist: r / bake.radius };
    },
    update() {
      camera.updateMatrixWorld();
      const dist = camera.position.distanceTo(bake.centre) / bake.radius;
      camera.near = Math.max((dist - 1) * bake.radius * 0.9, dist * bake.radius * 1e-3);
      camera.far = (dist + 1) * bake.radius * 1.1;
      camera.updateProjectionMatrix();
      return viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
    },
  };
}
