// The per-frame wavelet relighting off the page's thread (docs/viewer.md, "Wavelet bakes"):
// resample the rotated environment on the cube, Haar-transform it, keep the K best terms,
// sparse product with the bake's transfer (wavelet_fast.js: the light's coefficients are reused
// while the map and its rotation stay; the resampling and the product in WebAssembly SIMD where it
// runs); the vertex colours go back (transferred, not copied).
import { serveRelighter } from "./relight_worker.js";

serveRelighter((bake) => bake, (f, relighter) => ({ colours: f.colours, wasmCube: relighter.wasmCube }));
