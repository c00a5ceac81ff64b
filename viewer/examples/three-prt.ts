// The example of three-prt.html in TypeScript, against the module's types (npm run lint checks it): a
// prtkit bake in an existing three.js scene.  A bundler resolves the module from viewer/lib/index.ts (or
// the built src/prtkit/data/viewer/lib/prtkit-three.js with its types in lib/types/lib/index.d.ts).
import * as THREE from "three";
import { loadPrtkitBake, placeCamera, type PrtkitBake } from "../lib/index";

/** Add the bake at `modelUrl`, lit by the light JSON at `lightUrl` turning `spin` degrees a second, to `scene`. */
export async function addPrtBake(
  renderer: THREE.WebGLRenderer, scene: THREE.Scene, camera: THREE.PerspectiveCamera,
  modelUrl: string, lightUrl: string, spin = 20,
): Promise<PrtkitBake> {
  const prt = await loadPrtkitBake(modelUrl, { renderer });
  scene.add(prt.mesh);
  const light = await prt.loadLight(lightUrl);
  placeCamera(camera, prt, 30, 15);
  renderer.setAnimationLoop((ms) => {
    prt.setLight(light, [(spin * ms) / 1000, 0, 0]);
    renderer.render(scene, camera);
  });
  return prt;
}
