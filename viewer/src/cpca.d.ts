// Types of cpca.js (a plain ES module so that `node --test` can load it unbuilt).
export interface Cpca {
  clusters: number;
  pca: number;
  channels: number;
  n2: number;
  means: ArrayLike<number>;
  bases: ArrayLike<number>;
  weightScale: ArrayLike<number> | null;
  meanScale: ArrayLike<number> | null;
  basisScale: ArrayLike<number> | null;
}
export interface CpcaTables {
  means: Float64Array;
  bases: Float64Array;
}
export function clusterTables(ct: Cpca): CpcaTables;
export function clusterLight(ct: Cpca, light: ArrayLike<number>, tables?: CpcaTables): { mean: Float32Array; basis: Float32Array };
export function clusterLightTexels(ct: Cpca, light: ArrayLike<number>, out: Float32Array, tables?: CpcaTables): Float32Array;
export function vertexTexels(nVertices: number, M: number, label: (v: number) => number,
                             weight: (v: number, j: number) => number, out?: Float32Array): Float32Array;
