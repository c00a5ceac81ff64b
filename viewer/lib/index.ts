// The importable ES module of prtkit's three.js runtime (docs/runtime.md "three.js module"):
// `npm run build:lib` bundles it (three.js left external) to src/prtkit/data/viewer/lib/prtkit-three.js,
// with its type declarations under src/prtkit/data/viewer/lib/types/.
export {
  loadPrtkitBake,
  placeCamera,
  prtkitBakeFromBuffer,
  type Bake,
  type LightRotation,
  type PrtkitBake,
  type PrtkitBakeOptions,
  type ShLight,
} from "./prtkit-three";
