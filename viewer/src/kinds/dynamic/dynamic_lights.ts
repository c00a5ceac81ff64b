// Markers for a dynamic scene's local lights (docs/viewer.md, "Dynamic scenes"): a small sphere in the light's
// colour at each point / spot light node, following the node's animation, draggable with the blockers
// (DragControls).  A drag moves the light NODE itself (in its parent's frame), so the worker, which reads the
// light nodes' world matrices, shades the moved light; a spot keeps its direction.
import * as THREE from "three";
import type { LightDef } from "./dynamic.js";

export interface LightMarkers {
  markers: THREE.Mesh[];
  /** Put every marker on its light node (after the scene's world matrices are updated). */
  follow(): void;
  /** Move light `i`'s node so that its world position is `world`. */
  moveTo(i: number, world: THREE.Vector3): void;
}

/**
 * Markers of radius `size` (world units) for the lights `defs` on the three.js nodes `nodes` (same order).
 */
export function lightMarkers(defs: LightDef[], nodes: THREE.Object3D[], size: number): LightMarkers {
  const geometry = new THREE.SphereGeometry(size, 12, 8);
  const markers = defs.map((d) => {
    const top = Math.max(d.color[0], d.color[1], d.color[2], 1e-12); // the hue, at full brightness
    const color = new THREE.Color(d.color[0] / top, d.color[1] / top, d.color[2] / top);
    const m = new THREE.Mesh(geometry, new THREE.MeshBasicMaterial({ color }));
    m.name = `light of node ${d.node}`;
    return m;
  });
  const follow = () => markers.forEach((m, i) => {
    m.position.setFromMatrixPosition(nodes[i].matrixWorld);
    m.updateMatrixWorld();
  });
  const moveTo = (i: number, world: THREE.Vector3) => {
    const n = nodes[i], p = world.clone();
    n.parent?.updateMatrixWorld(true);
    n.position.copy(n.parent ? n.parent.worldToLocal(p) : p);
    n.updateMatrixWorld(true);
    markers[i].position.copy(world);
    markers[i].updateMatrixWorld();
  };
  return { markers, follow, moveTo };
}
