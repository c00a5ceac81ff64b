// The example of three-prt.html in TypeScript, against the module's types (npm run lint checks it): a
// prtkit bake in an existing three.js scene.  A bundler resolves the module from viewer/lib/index.ts (or
// the built src/prtkit/data/viewer/lib/prtkit-three.js with its types in lib/types/lib/index.d.ts).
import * as THREE from "three";
import { isPrtkitDynamic, isPrtkitLdprt, isPrtkitWavelet, loadPrtkit, placeCamera, type PrtkitObject } from "../lib/index";

/** Add the bake at `modelUrl`, lit by the light JSON at `lightUrl` turning `spin` degrees a second, to `scene`. */
export async function addPrtBake(
  renderer: THREE.WebGLRenderer, scene: THREE.Scene, camera: THREE.PerspectiveCamera,
  modelUrl: string, lightUrl: string, spin = 20,
): Promise<PrtkitObject> {
  const prt = await loadPrtkit(modelUrl, { renderer });
  scene.add(prt.object);
  placeCamera(camera, prt, 30, 15);
  // A wavelet bake is lit by an environment map (.hdr / .exr), the others by an SH light JSON.
  const turn = (ms: number): [number, number, number] => [(spin * ms) / 1000, 0, 0];
  let draw: (ms: number) => void;
  if (isPrtkitWavelet(prt)) {
    const map = await prt.loadLight(lightUrl);
    draw = (ms) => prt.setLight(map, turn(ms)); // relit on the CPU when the turn (or the mesh) changed
  } else {
    const light = await prt.loadLight(lightUrl);
    draw = (ms) => prt.setLight(light, turn(ms));
  }
  renderer.setAnimationLoop((ms) => {
    draw(ms);
    if (isPrtkitLdprt(prt) || isPrtkitDynamic(prt)) prt.setTime((ms / 1000) % prt.duration); // LDPRT, dynamic: the loop plays
    renderer.render(scene, camera);
  });
  return prt;
}
