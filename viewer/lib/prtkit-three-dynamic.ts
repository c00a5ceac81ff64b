// A dynamic scene (docs/dynamic.md; `prtkit animate SCENE.glb -o scene.glb`) in a plain three.js scene: the .glb's
// meshes and node animation as three.js's GLTFLoader reads them (the viewer's dynamic page does the same,
// src/kinds/dynamic/dynamic_view.ts), posed at a time by `setTime` (an AnimationMixer on the file's clips, played
// once and clamped as prtkit animate), each vertex shaded on the main thread by the page's own DOM-free functions
// (src/kinds/dynamic/dynamic.js shadeScene: the other objects' blocker spheres by SH exponentiation, OL (Ren et al.
// 2006), or their shadow fields, dynamic_fields.js; the scene's point / spot lights by SH gradients) and drawn by
// vertex_color.vert + prt.frag.  The poses are the meshes' world matrices as three.js holds them when drawn, so the
// group may be moved or turned by the user (uniform scale only) and the light is in world space; the shading is
// redone at the next draw whenever a pose, a light node or the light changed.
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";
import { lightSourceLoader } from "../src/core/loaders";
import { boundingSphere, vertexColorMaterial } from "../src/core/view_common";
import { placeLights, readDynamicGlb, rigidParts, shadeScene, type DynamicInfo, type ShadeObject } from "../src/kinds/dynamic/dynamic.js";
import { fieldCoefficients, prepareField, type Field } from "../src/kinds/dynamic/dynamic_fields.js";
import { rotateSH } from "../src/math/sh_rotation.js";
import { IDENTITY, flatLight, rotationOf, type LightRotation, type ShLight } from "./light";

const FRAMING_POSES = 24; // as the page: the bounding sphere of the loop's poses

export type { DynamicInfo };

export interface PrtkitDynamic {
  /** The glTF scene (every mesh node, the light nodes): add it to a scene; move or turn it like any group. */
  object: THREE.Group;
  /** The scene's shaded meshes, in the file's object order (info.objects), each on a vertex-colour RawShaderMaterial. */
  meshes: THREE.Mesh[];
  /** The first of `meshes`. */
  mesh: THREE.Mesh;
  /** The file's extras.prtkit_dynamic block (order, channels, method, objects, lights, ...). */
  info: DynamicInfo;
  /** A mixer on `object` playing every clip of the file (setTime drives it). */
  mixer: THREE.AnimationMixer;
  clips: THREE.AnimationClip[];
  /** The loop's length in seconds (0 for a static scene). */
  duration: number;
  order: number;
  channels: number;
  /** "ol" (blocker spheres) or "fields" (shadow fields), as prtkit animate wrote the file. */
  method: string;
  vertices: number;
  kind(): "dynamic";
  /** The bounding sphere of every pose over the loop in `object`'s frame. */
  centre: THREE.Vector3;
  radius: number;
  /** Pose the scene at `t` seconds (clamped to the loop), as prtkit animate's frame at t. */
  setTime(t: number): void;
  /** The time last set. */
  time(): number;
  /** The distant SH light in world space (prtkit's basis, radiance), optionally turned by `rotation` first. */
  setLight(light: ShLight, rotation?: LightRotation): void;
  /** A prtkit light JSON read at the scene's order; pass it to setLight. */
  loadLight(url: string): Promise<Float64Array>;
  /** Exposure in EV: radiance x 2^EV before the tone map (prt.frag). */
  setExposure(ev: number): void;
  /** Re-shade now if a pose, a light node or the light changed (each draw calls it too); whether it did. */
  update(): boolean;
  /**
   * The shading of the current state (update first): radiance and world positions of every vertex, (sum V) x 3 in
   * object order, as prtkit.kinds.dynamic.scene.shade_frame returns them; and the time.
   */
  radiance(): { radiance: Float32Array; positions: Float32Array; time: number };
  /** The last shading's cost in milliseconds (null before the first). */
  shadeMs(): number | null;
  dispose(): void;
}

/** A dynamic-scene .glb in memory (`prtkit animate SCENE.glb -o scene.glb`) as a PrtkitDynamic (posed at 0, unlit until setLight). */
export async function prtkitDynamicFromBuffer(buffer: ArrayBuffer, name = "scene.glb"): Promise<PrtkitDynamic> {
  const { info } = readDynamicGlb(buffer, name);
  const order = info.order, n2 = order * order;
  const gltf = await new GLTFLoader().parseAsync(buffer, "").catch((e: unknown) => {
    throw new Error(`${name} is not a readable glTF file: ${e instanceof Error ? e.message : String(e)}`);
  });
  const root = gltf.scene;
  const nodeOf = (i: number) => {
    let found: THREE.Object3D | null = null;
    root.traverse((o) => { if (!found && gltf.parser.associations.get(o)?.nodes === i) found = o; });
    return found as THREE.Object3D | null;
  };
  const lightNodes = (info.lights ?? []).map((l) => {
    const o = nodeOf(l.node);
    if (!o) throw new RangeError(`${name}: light node ${l.node} is not in the scene`);
    return o;
  });

  // Per object: the bake's data for shadeScene (as dynamic_view.ts hands it to the worker) and its drawn mesh.
  const objects: ShadeObject[] = [], meshes: THREE.Mesh[] = [], colours: THREE.BufferAttribute[] = [];
  const materials: ReturnType<typeof vertexColorMaterial>[] = [];
  let vertices = 0;
  for (const o of info.objects) {
    const node = nodeOf(o.node) as THREE.Mesh | null;
    if (!node || !node.isMesh) throw new RangeError(`${name}: node ${o.node} has no mesh`);
    const m = info.meshes[o.mesh];
    const g = node.geometry;
    const P = g.getAttribute("position");
    if (!P || P.count !== m.vertices || !g.index) throw new RangeError(`${name}: node ${o.node}: expected ${m.vertices} indexed vertices`);
    const V = P.count, stride = 4 * Math.ceil((info.channels * n2) / 4);
    const T = new Float32Array(V * stride);
    for (let j = 0; j < stride / 4; j++) {
      const a = g.getAttribute(`_prt${j}`) ?? g.getAttribute(`_PRT${j}`);
      if (!a) throw new RangeError(`${name}: node ${o.node}: no _PRT${j} attribute`);
      for (let v = 0; v < V; v++) for (let c = 0; c < 4; c++) T[v * stride + 4 * j + c] = a.getComponent(v, c);
    }
    const alb = m.albedo ? (g.getAttribute("_albedo") ?? g.getAttribute("_ALBEDO")) : null;
    if (m.albedo && !alb) throw new RangeError(`${name}: node ${o.node}: no _ALBEDO attribute`);
    const positions = new Float32Array(V * 3);
    for (let v = 0; v < V; v++) for (let a = 0; a < 3; a++) positions[3 * v + a] = P.getComponent(v, a);
    objects.push({
      positions, transfer: T, stride,
      albedo: alb ? Float32Array.from({ length: 3 * V }, (_, i) => alb.getComponent(Math.floor(i / 3), i % 3)) : null,
      centers: new Float64Array(m.centers), radii: new Float64Array(m.radii), center: m.center,
    });
    // vertex_color.vert's attributes beside three's own (raycasting and bounds keep `position`).
    const colour = new THREE.BufferAttribute(new Float32Array(3 * V), 3).setUsage(THREE.DynamicDrawUsage);
    g.setAttribute("aPosition", P);
    g.setAttribute("aColor", colour);
    const mat = vertexColorMaterial();
    node.material = mat.material;
    materials.push(mat);
    colours.push(colour);
    meshes.push(node);
    vertices += V;
  }
  const fields: (Field | null)[] | null = info.method === "fields"
    ? (() => {
      const defs = info.fields ?? [];
      const coeffs = fieldCoefficients(buffer, defs);
      const prepared = defs.map((d, j) => prepareField(coeffs[j], d));
      return info.objects.map((o) => { const j = info.meshes[o.mesh].field ?? -1; return j >= 0 ? prepared[j] : null; });
    })()
    : null;

  // Every clip, played once and clamped (t = duration is the last key, as prtkit animate).
  const mixer = new THREE.AnimationMixer(root);
  const actions = gltf.animations.map((clip) => mixer.clipAction(clip).setLoop(THREE.LoopOnce, 1));
  for (const a of actions) a.clampWhenFinished = true;
  const duration = Math.max(0, ...gltf.animations.map((c) => c.duration));
  let time = 0;
  const pose = (t: number) => {
    time = Number.isFinite(t) ? Math.max(0, Math.min(duration, t)) : 0;
    // A clamped action that reached its end pauses: reset (and replay) it so that every call poses from 0.
    for (const a of actions) a.reset().play();
    mixer.setTime(time);
    root.updateMatrixWorld(true);
  };
  // The framing sphere of the loop's poses in the group's own frame (the page's boundingSphere), then pose 0.
  const p = new THREE.Vector3(), inverseRoot = new THREE.Matrix4(), rel = new THREE.Matrix4();
  const { centre, radius } = boundingSphere((each) => {
    for (let f = 0; f < (duration > 0 ? FRAMING_POSES : 1); f++) {
      pose((duration * f) / FRAMING_POSES);
      inverseRoot.copy(root.matrixWorld).invert();
      meshes.forEach((n, o) => {
        rel.multiplyMatrices(inverseRoot, n.matrixWorld);
        const P = objects[o].positions;
        for (let i = 0; i < P.length; i += 3) { p.set(P[i], P[i + 1], P[i + 2]).applyMatrix4(rel); each(p.x, p.y, p.z); }
      });
    }
  }, 1e-24);
  pose(0);

  let worldLight = new Float64Array(n2 * 3), lightVersion = 0, shadedKey = "", ms: number | null = null;
  const out = { radiance: new Float32Array(3 * vertices), positions: new Float32Array(3 * vertices) };
  const update = () => {
    root.updateWorldMatrix(true, true);
    const key = `${lightVersion}|${[...meshes, ...lightNodes].map((n) => n.matrixWorld.elements.join(",")).join("|")}`;
    if (key === shadedKey) return false;
    const t0 = performance.now();
    const lights = placeLights(info.lights ?? [], lightNodes.map((o) => o.matrixWorld.elements));
    shadeScene(objects, meshes.map((n) => rigidParts(n.matrixWorld.elements)), worldLight, info, out, lights, fields);
    ms = performance.now() - t0;
    let base = 0;
    for (const c of colours) {
      (c.array as Float32Array).set(out.radiance.subarray(base, base + c.array.length));
      c.needsUpdate = true;
      base += c.array.length;
    }
    shadedKey = key;
    return true;
  };
  meshes.forEach((mesh, i) => {
    const { common } = materials[i];
    mesh.frustumCulled = false; // the bounds are the rest pose's; the shading moves nothing, but keep it drawn
    mesh.onBeforeRender = (_renderer, _scene, camera) => {
      common.uViewProj.value.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse).multiply(mesh.matrixWorld);
      update();
    };
  });

  const loadSource = lightSourceLoader(order);
  return {
    object: root, meshes, mesh: meshes[0], info, mixer, clips: gltf.animations, duration,
    order, channels: info.channels, method: info.method, vertices,
    kind: () => "dynamic",
    centre, radius,
    setTime: pose,
    time: () => time,
    setLight(light, rotation) {
      const L = flatLight(light, order);
      const R = rotationOf(rotation);
      const turned = R === IDENTITY ? L : (rotateSH(L, 3, R) as Float64Array);
      if (turned.some((x, i) => x !== worldLight[i])) { worldLight = Float64Array.from(turned); lightVersion++; }
    },
    async loadLight(url) {
      return Float64Array.from((await loadSource("light:" + url)).coeffs);
    },
    setExposure(ev) {
      for (const { common } of materials) common.uExposureScale.value = Math.pow(2, ev);
    },
    update,
    radiance() {
      update();
      return { radiance: out.radiance.slice(), positions: out.positions.slice(), time };
    },
    shadeMs: () => ms,
    dispose() {
      for (const m of meshes) m.geometry.dispose();
      for (const { material } of materials) material.dispose();
      mixer.stopAllAction();
    },
  };
}

/** Fetch a dynamic-scene .glb as a PrtkitDynamic. */
export async function loadPrtkitDynamic(url: string): Promise<PrtkitDynamic> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status} ${r.statusText}`);
  return prtkitDynamicFromBuffer(await r.arrayBuffer(), decodeURIComponent(url.split("/").pop() || url));
}
