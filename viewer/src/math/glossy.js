// The glossy material of a prtkit bake (docs/glossy.md) and the per-band
// factors prt_glossy.vert needs: a JavaScript port of
// prtkit.transfer.glossy.GlossyMaterial (from_meta, phong_exponent,
// lobe_factors, diffuse_factors) with prtkit.sh.phong / clamped_cosine.
//
// Python integrates the Phong lobe numerically (Gauss-Legendre); here the
// same Funk-Hecke factors come from their closed-form recurrence, exact for
// any real exponent e >= 0:
//
//     a_l = (e + 1) * int_0^1 t^e P_l(t) dt,   a_0 = 1,  a_1 = (e + 1) / (e + 2),
//     a_l = a_{l-2} * (e - l + 2) / (e + l + 1)
//
// (the moments of t^e against Legendre polynomials on [0, 1]).  They agree
// with Python to 1e-11 or better (2e-9 for t^0.125, where Python's quadrature
// is the less exact side; viewer/tests/glossy.test.mjs).  Plain ES module so
// that `node --test` loads the very file the viewer bundles.

/** Lobes prtkit bakes (prtkit.transfer.glossy.LOBES). */
export const LOBES = ["phong", "blinn"];
/** prtkit.transfer.glossy.MAX_EXPONENT */
export const MAX_EXPONENT = 1e6;

/**
 * Funk-Hecke factors (order,) of the normalised Phong lobe (e+1)/(2 pi) max(cos, 0)^e:
 * prtkit.sh.phong(order, e); a_0 = 1.
 * @param {number} order
 * @param {number} e
 * @returns {Float64Array}
 */
export function phongFactors(order, e) {
  const a = new Float64Array(order);
  if (order > 0) a[0] = 1;
  if (order > 1) a[1] = (e + 1) / (e + 2);
  for (let l = 2; l < order; l++) a[l] = (a[l - 2] * (e - l + 2)) / (e + l + 1);
  return a;
}

/**
 * Funk-Hecke factors A_l (order,) of max(cos, 0): prtkit.sh.clamped_cosine
 * (Ramamoorthi & Hanrahan 2001, eq. 8; odd l > 1 are 0).
 * @param {number} order
 * @returns {Float64Array}
 */
export function clampedCosineFactors(order) {
  const a = new Float64Array(order);
  if (order > 0) a[0] = Math.PI;
  if (order > 1) a[1] = (2 * Math.PI) / 3;
  // A_l = 2 pi (-1)^(l/2-1) / ((l+2)(l-1)) * l! / (2^l ((l/2)!)^2), the ratio built up term by term.
  let ratio = 1; // l! / (2^l ((l/2)!)^2) for l = 0
  for (let l = 2; l < order; l += 2) {
    ratio *= ((l - 1) * l) / (4 * (l / 2) * (l / 2));
    const sign = (l / 2 - 1) % 2 ? -1 : 1;
    a[l] = (sign * 2 * Math.PI) / ((l + 2) * (l - 1)) * ratio;
  }
  return a;
}

/**
 * @typedef {{lobe: string, exponent: number, phongExponent: number,
 *            diffuse: number[], specular: number[]}} GlossyMaterial
 */

/**
 * @param {unknown} value
 * @param {string} name
 * @returns {number[]}
 */
function colour(value, name) {
  const a = Array.isArray(value) ? value.map(Number) : [Number(value)];
  const c = a.length === 1 ? [a[0], a[0], a[0]] : a;
  if (c.length !== 3 || c.some((x) => !Number.isFinite(x) || x < 0 || x > 1)) {
    throw new Error(`${name}: expected 1 or 3 values in 0..1, got ${JSON.stringify(value)}`);
  }
  return c;
}

/**
 * The material block of a glossy bake (meta.material), checked as
 * GlossyMaterial.from_meta does; throws Error with the reason.
 * @param {unknown} meta
 * @returns {GlossyMaterial}
 */
export function materialFromMeta(meta) {
  if (!meta || typeof meta !== "object" || /** @type {any} */ (meta).type !== "glossy") {
    throw new Error(`expected a glossy material block, got ${JSON.stringify(meta)}`);
  }
  const m = /** @type {Record<string, unknown>} */ (meta);
  for (const k of ["lobe", "exponent", "diffuse", "specular"]) {
    if (!(k in m)) throw new Error(`incomplete glossy material (no ${k})`);
  }
  const lobe = String(m.lobe);
  if (!LOBES.includes(lobe)) throw new Error(`lobe: expected one of ${LOBES.join(", ")}, got ${JSON.stringify(m.lobe)}`);
  const exponent = Number(m.exponent);
  if (!(exponent >= 0 && exponent <= MAX_EXPONENT)) throw new Error(`exponent: must be in 0..${MAX_EXPONENT}, got ${JSON.stringify(m.exponent)}`);
  return {
    lobe, exponent, phongExponent: lobe === "phong" ? exponent : exponent / 4,
    diffuse: colour(m.diffuse, "diffuse"), specular: colour(m.specular, "specular"),
  };
}

/**
 * uLobeFactors of prt_glossy.vert: GlossyMaterial.lobe_factors(order) (a_l, a_0 = 1).
 * @param {GlossyMaterial} material
 * @param {number} order
 */
export function lobeFactors(material, order) {
  return phongFactors(order, material.phongExponent);
}

/**
 * uDiffuseFactors of prt_glossy.vert: GlossyMaterial.diffuse_factors(order) = A_l / pi.
 * @param {number} order
 */
export function diffuseFactors(order) {
  return clampedCosineFactors(order).map((x) => x / Math.PI);
}
