// The view-independent half of the glossy wavelet relight off the page's thread (docs/viewer.md, "Glossy
// wavelet bakes"): when the light turns (or K, the map or the weighting change), the wavelet kind's chain
// (wavelet_fast.js: resample the rotated map on the cube, Haar, top K, the sparse product, WebAssembly when
// it can) on the bake's V R rows, giving the row radiances y_r = T_r . L; y goes back (transferred, not
// copied) and the page turns it toward the eye per camera move (wavelet_glossy.js glossyShader).
import { serveRelighter } from "../wavelet/relight_worker.js";
import { rowsAsBake } from "./wavelet_glossy.js";

serveRelighter(rowsAsBake, (f) => ({ rows: f.colours }));
