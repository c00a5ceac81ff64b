// An LDPRT bake (docs/ldprt.md; Sloan, Luna & Snyder 2005) in a plain three.js scene: the .glb's skinned mesh,
// bones and animation as the viewer's page builds them (src/kinds/ldprt/ldprt_scene.ts: three.js's GLTFLoader,
// prt_ldprt.vert + prt.frag, the lobes from src/kinds/ldprt/ldprt.js), added to the user's scene as one group.
// Each draw takes the joint matrices from three's skeleton as it stands (posed by `setTime`, or by the user's
// own AnimationMixer on `clips`), so the lobes turn with the skinned frame: the joints carry the group's world
// transform, hence the light is in world space and the camera is three.js's (projection x view).
import * as THREE from "three";
import { lightSourceLoader } from "../src/core/loaders";
import { boundingSphere } from "../src/core/view_common";
import { readLdprtGlb, packLight } from "../src/kinds/ldprt/ldprt.js";
import { buildLdprtScene } from "../src/kinds/ldprt/ldprt_scene";
import { rotateSH } from "../src/math/sh_rotation.js";
import { IDENTITY, flatLight, rotationOf, type LightRotation, type ShLight } from "./light";

export interface PrtkitLdprtOptions {
  /** The renderer the mesh will be drawn by: its texture size is checked (else WebGL2's minimum, 2048). */
  renderer?: THREE.WebGLRenderer;
}

export interface PrtkitLdprt {
  /** The glTF scene (the bones and the skinned mesh): add it to a scene; move, turn or scale it like any group. */
  object: THREE.Group;
  /** The drawn mesh (a THREE.SkinnedMesh when the file has a skin) on a RawShaderMaterial of prtkit's GLSL. */
  mesh: THREE.Mesh;
  /** A mixer on `object` playing the file's first clip (setTime drives it; the user may drive their own instead). */
  mixer: THREE.AnimationMixer;
  /** The file's animation clips, for the user's own AnimationMixer on `object`. */
  clips: THREE.AnimationClip[];
  /** The loop's length in seconds (0 for a static file). */
  duration: number;
  order: number;
  channels: number;
  lobes: number;
  /** The joints of the skin (0 for a static file). */
  joints: number;
  kind(): "ldprt";
  /** The bounding sphere of every pose over the loop in `object`'s frame (as prtkit render frames an LDPRT bake). */
  centre: THREE.Vector3;
  radius: number;
  /** Pose the mesh at `t` seconds of the loop (prtkit render --time T). */
  setTime(t: number): void;
  /** The SH light in world space (prtkit's basis, radiance), optionally turned by `rotation` first: the per-frame call. */
  setLight(light: ShLight, rotation?: LightRotation): void;
  /** A prtkit light JSON read at the bake's order; pass it to setLight. */
  loadLight(url: string): Promise<Float64Array>;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  dispose(): void;
}

/** An LDPRT .glb in memory (`prtkit ldprt ... -o tube.glb`) as a PrtkitLdprt. */
export async function prtkitLdprtFromBuffer(buffer: ArrayBuffer, name = "model.glb", options: PrtkitLdprtOptions = {}): Promise<PrtkitLdprt> {
  const file = readLdprtGlb(buffer, name);
  const gl = options.renderer?.getContext();
  const maxTex = gl ? (gl.getParameter(gl.MAX_TEXTURE_SIZE) as number) : 2048;
  const ld = await buildLdprtScene(file, maxTex);
  const { order, channels, lobes } = file.info;
  // The framing sphere of every pose (prtkit.runtimes.gl.camera.bounding_sphere, the page's own), then pose 0.
  const { centre, radius } = boundingSphere(ld.framingPoints);
  ld.pose(0);

  const viewProj = ld.material.uniforms.uViewProj.value as THREE.Matrix4;
  ld.mesh.onBeforeRender = (_renderer, _scene, camera) => {
    viewProj.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
    ld.uploadJoints(); // the skeleton as three.js updated it for this frame
  };
  const loadSource = lightSourceLoader(order);
  return {
    object: ld.root, mesh: ld.mesh, mixer: ld.mixer, clips: ld.clip ? [ld.clip] : [], duration: ld.duration,
    order, channels, lobes, joints: ld.skinned ? ld.jointCount : 0,
    kind: () => "ldprt",
    centre, radius,
    setTime(t) {
      ld.pose(Number.isFinite(t) ? Math.max(0, Math.min(ld.duration, t)) : 0); // a static file: duration 0
    },
    setLight(light, rotation) {
      const L = flatLight(light, order);
      const R = rotationOf(rotation);
      packLight(R === IDENTITY ? L : rotateSH(L, 3, R), order, ld.lightUniform);
    },
    async loadLight(url) {
      return Float64Array.from((await loadSource("light:" + url)).coeffs);
    },
    setExposure(ev) {
      ld.material.uniforms.uExposureScale.value = Math.pow(2, ev);
    },
    dispose() {
      ld.mesh.geometry.dispose();
      (ld.material.uniforms.uLobes.value as THREE.Texture).dispose();
      ld.material.dispose();
      ld.mixer.stopAllAction();
    },
  };
}
