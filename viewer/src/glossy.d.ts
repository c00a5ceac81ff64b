// Types of glossy.js (a plain ES module so that `node --test` can load it unbuilt).
export const LOBES: string[];
export const MAX_EXPONENT: number;
export interface GlossyMaterial {
  lobe: string;
  exponent: number;
  phongExponent: number;
  diffuse: number[];
  specular: number[];
}
export function phongFactors(order: number, e: number): Float64Array;
export function clampedCosineFactors(order: number): Float64Array;
export function materialFromMeta(meta: unknown): GlossyMaterial;
export function lobeFactors(material: GlossyMaterial, order: number): Float64Array;
export function diffuseFactors(order: number): Float64Array;
