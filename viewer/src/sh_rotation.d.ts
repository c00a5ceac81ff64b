// Types of sh_rotation.js (a plain ES module so that `node --test` can load it unbuilt).
export function eulerYXZ(yawDeg: number, pitchDeg?: number, rollDeg?: number): number[];
export function matMul3(a: ArrayLike<number>, b: ArrayLike<number>): number[];
export function bandBlocks(R: ArrayLike<number>, order: number): Float64Array[];
export function rotateSH(coeffs: ArrayLike<number>, channels: number, R: ArrayLike<number>,
                         blocks?: Float64Array[]): Float64Array;
export function rotationMatrix(R: ArrayLike<number>, order: number): Float64Array;
