// The importable ES module of prtkit's three.js runtime (docs/runtime.md "three.js module"):
// `npm run build:lib` bundles it (three.js left external) to src/prtkit/data/viewer/lib/prtkit-three.js,
// with its type declarations under src/prtkit/data/viewer/lib/types/.
export {
  isPrtkitDynamic,
  isPrtkitLdprt,
  isPrtkitWavelet,
  loadPrtkit,
  loadPrtkitBake,
  placeCamera,
  prtkitBakeFromBuffer,
  prtkitFromBuffer,
  type Bake,
  type LightRotation,
  type PrtkitBake,
  type PrtkitBakeOptions,
  type PrtkitObject,
  type ShLight,
  type TextureBake,
} from "./prtkit-three";
export { loadPrtkitDynamic, prtkitDynamicFromBuffer, type DynamicInfo, type PrtkitDynamic } from "./prtkit-three-dynamic";
export { prtkitLdprtFromBuffer, type PrtkitLdprt, type PrtkitLdprtOptions } from "./prtkit-three-ldprt";
export {
  prtkitWaveletFromBuffer,
  type PrtkitWavelet,
  type WaveletBake,
  type WaveletMap,
  type WaveletTerms,
  type WaveletWeighting,
} from "./prtkit-three-wavelet";
export {
  prtkitWaveletGlossyFromBuffer,
  type PrtkitWaveletGlossy,
  type WaveletGlossyBake,
} from "./prtkit-three-wavelet-glossy";
export {
  loadPrtkitProbeGrid,
  prtkitProbeGridFromBuffer,
  type PrtkitProbeGrid,
  type PrtkitProbeShaded,
  type ProbeGrid,
} from "./prtkit-three-probes";
