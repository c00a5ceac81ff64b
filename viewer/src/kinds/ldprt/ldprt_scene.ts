// What an LDPRT bake becomes in a three.js scene, DOM-free: the page (ldprt_view.ts) and the three.js module
// (viewer/lib/prtkit-three.ts) both build it here.  The .glb's skinned mesh and animation come from
// three.js's GLTFLoader (SkinnedMesh, Skeleton, AnimationMixer), the mesh is given prt_ldprt.vert + prt.frag
// (which skin the normal and tangent, turn each zonal lobe with the vertex's frame and dot it with the SH
// light), fed as prtkit.render.ldprt_gl.LdprtGpuMesh feeds them; the joint matrices are three's skeleton's
// (bone.matrixWorld * boneInverse, the glTF world(joint, t) * inverse bind of prtkit.render.ldprt_gl.joint_matrices).
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { ViewerError } from "../../core/errors.js";
import { shaderSource } from "../../core/shaders";
import { indexTexture } from "../../core/textures";
import { lobeTexels, type LdprtFile } from "./ldprt.js";

/** Poses over one loop that the camera frames (prtkit render's default --frames: a still at --time T matches). */
export const FRAMING_POSES = 48;
/** Joints prt_ldprt.vert takes (prtkit.render.ldprt_gl.MAX_JOINTS). */
const MAX_JOINTS = 64;

export interface LdprtScene {
  /** The glTF scene (its bones and the mesh): what is added to a three.js scene. */
  root: THREE.Group;
  /** The drawn mesh (a SkinnedMesh when the file has a skin), its material the LDPRT RawShaderMaterial. */
  mesh: THREE.Mesh;
  skinned: THREE.SkinnedMesh | null;
  material: THREE.RawShaderMaterial;
  /** The packed light (prt_ldprt.vert's uLight: 3 * quads vec4, packLight of ldprt.js). */
  lightUniform: Float32Array;
  /** The joint matrices uploaded (16 * joints floats). */
  joints: Float32Array;
  vertices: number;
  jointCount: number;
  mixer: THREE.AnimationMixer;
  clip: THREE.AnimationClip | undefined;
  /** The loop's length in seconds (0 for a static file). */
  duration: number;
  /** Pose the skeleton at `t` seconds (mixer.setTime when animated) and upload its joint matrices. */
  pose(t: number): void;
  /** Upload the skeleton's joint matrices as they stand (after a user's own mixer posed it). */
  uploadJoints(): void;
  /** Every vertex of FRAMING_POSES poses over the loop (one pose when static), skinned on the CPU, for framing. */
  framingPoints(each: (x: number, y: number, z: number) => void): void;
}

/** The LDPRT file's glTF read by three.js's GLTFLoader and made ready to draw (`maxTex`: the GPU's texture size). */
export async function buildLdprtScene(file: LdprtFile, maxTex: number): Promise<LdprtScene> {
  const { info, name } = file;
  const { order, lobes, channels } = info;
  const quads = Math.ceil((order * order) / 4);
  const gltf = await new GLTFLoader().parseAsync(file.buf, "").catch((e: unknown) => {
    throw new ViewerError(`${name} is not a readable glTF file`, e instanceof Error ? e.message : String(e));
  });
  let found: THREE.Mesh | null = null;
  gltf.scene.traverse((o) => { if (!found && (o as THREE.Mesh).isMesh) found = o as THREE.Mesh; });
  if (!found) throw new ViewerError("Unusable prtkit metadata", `${name}: no mesh`);
  const mesh: THREE.Mesh = found;
  const geometry = mesh.geometry;
  const skinned = (mesh as THREE.SkinnedMesh).isSkinnedMesh ? (mesh as THREE.SkinnedMesh) : null;
  const V = geometry.getAttribute("position").count;
  for (const a of ["position", "normal", "tangent"]) {
    if (!geometry.getAttribute(a)) throw new ViewerError("Unusable prtkit metadata", `${name}: the LDPRT mesh has no ${a.toUpperCase()}`);
  }
  if (!geometry.index) throw new ViewerError("Unusable prtkit metadata", `${name}: the mesh has no indices`);

  // Attributes under prt_ldprt.vert's names (the static mesh: joint 0 = identity, weight 1, as LdprtGpuMesh).
  const J = skinned ? skinned.skeleton.bones.length : 1;
  if (J < 1 || J > MAX_JOINTS) throw new ViewerError("Unusable prtkit metadata", `${name}: ${J} joints (the shader takes 1..${MAX_JOINTS})`);
  geometry.setAttribute("aPosition", geometry.getAttribute("position"));
  geometry.setAttribute("aNormal", geometry.getAttribute("normal"));
  geometry.setAttribute("aTangent", geometry.getAttribute("tangent"));
  if (skinned) {
    geometry.setAttribute("aJoints", geometry.getAttribute("skinIndex"));
    geometry.setAttribute("aWeights", geometry.getAttribute("skinWeight"));
  } else {
    const w = new Float32Array(4 * V);
    for (let v = 0; v < V; v++) w[4 * v] = 1;
    geometry.setAttribute("aJoints", new THREE.BufferAttribute(new Float32Array(4 * V), 4));
    geometry.setAttribute("aWeights", new THREE.BufferAttribute(w, 4));
  }
  const lobeTex = indexTexture(lobeTexels(info, V, (n) => geometry.getAttribute(n) as never, name), maxTex, `the lobes of ${V} vertices`);

  const lightUniform = new Float32Array(3 * quads * 4);
  const joints = new Float32Array(16 * J);
  const defines = { PRT_ORDER: order, PRT_QUADS: quads, PRT_CHANNELS: channels, LDPRT_LOBES: lobes, LDPRT_CHUNKS: Math.ceil(order / 4), LDPRT_JOINTS: J };
  const material = new THREE.RawShaderMaterial({
    glslVersion: THREE.GLSL3,
    vertexShader: shaderSource("prt_ldprt.vert", defines),
    fragmentShader: shaderSource("prt.frag", defines),
    uniforms: {
      uViewProj: { value: new THREE.Matrix4() },
      uJoints: { value: joints },
      uLobes: { value: lobeTex.tex },
      uTexWidth: { value: lobeTex.width },
      uLight: { value: lightUniform },
      uExposureScale: { value: 1 },
      uOutputLinear: { value: 0 },
    },
    side: THREE.DoubleSide, // prtkit render draws without face culling
  });
  mesh.material = material;
  mesh.frustumCulled = false; // the shader skins: three's bounds are the rest pose's

  // The animation: the first clip, looped.
  const mixer = new THREE.AnimationMixer(gltf.scene);
  const clip = skinned ? gltf.animations[0] : undefined;
  if (clip) mixer.clipAction(clip).play();
  const duration = clip ? clip.duration : 0;
  const uploadJoints = () => {
    if (skinned) {
      skinned.skeleton.update(); // boneMatrices[j] = bone.matrixWorld * boneInverse[j]
      joints.set((skinned.skeleton.boneMatrices as Float32Array).subarray(0, 16 * J));
    } else {
      joints.set(mesh.matrixWorld.elements); // a static mesh goes where the scene puts it
    }
  };
  const pose = (t: number) => {
    // t = duration is the last key, as prtkit render --time and animate_raster.skin_frames pose it: the looping
    // action would wrap it to the first (the page loops the time itself).
    if (clip) mixer.setTime(Math.min(t, duration * (1 - 1e-9)));
    gltf.scene.updateMatrixWorld(true);
    uploadJoints();
  };

  // The vertices of every pose of the loop (prtkit render frames the same poses, so the camera holds still
  // while the mesh moves), skinned as the shader skins them.
  let posed: Float32Array[] | null = null;
  const framingPoints = (each: (x: number, y: number, z: number) => void) => {
    if (!posed) posed = skinPoses();
    for (const q of posed) for (let i = 0; i < q.length; i += 3) each(q[i], q[i + 1], q[i + 2]);
  };
  const skinPoses = () => {
    const P = geometry.getAttribute("position"), JI = geometry.getAttribute("aJoints"), WT = geometry.getAttribute("aWeights");
    const out: Float32Array[] = [];
    for (let f = 0; f < (clip ? FRAMING_POSES : 1); f++) {
      pose((duration * f) / FRAMING_POSES);
      const q = new Float32Array(3 * V);
      for (let v = 0; v < V; v++) {
        const x = P.getX(v), y = P.getY(v), z = P.getZ(v);
        for (let k = 0; k < 4; k++) {
          const w = WT.getComponent(v, k);
          if (w === 0) continue;
          const m = 16 * JI.getComponent(v, k);
          q[3 * v] += w * (joints[m] * x + joints[m + 4] * y + joints[m + 8] * z + joints[m + 12]);
          q[3 * v + 1] += w * (joints[m + 1] * x + joints[m + 5] * y + joints[m + 9] * z + joints[m + 13]);
          q[3 * v + 2] += w * (joints[m + 2] * x + joints[m + 6] * y + joints[m + 10] * z + joints[m + 14]);
        }
      }
      out.push(q);
    }
    return out;
  };

  return {
    root: gltf.scene, mesh, skinned, material, lightUniform, joints, vertices: V, jointCount: J,
    mixer, clip, duration, pose, uploadJoints, framingPoints,
  };
}
