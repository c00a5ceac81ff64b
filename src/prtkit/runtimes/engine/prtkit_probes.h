/* prtkit_probes.h -- probe grids (docs/probes.md), part of prtkit.h (docs/runtime.md).
 *
 * The arrays of the engine layout (NAME.engine.json + NAME.engine.bin, prtkit.kinds.probes.export), P probes
 * of a NX x NY x NZ grid over [lo, hi], probe p = (i * NY + j) * NZ + k:
 *   transfer   M[(p * n*n + i) * n*n + j]   (P, n*n, n*n)  the bake's matrices (relight: incident = M L)
 *   sh         sh[(p * n*n + k) * 3 + c]    (P, n*n, 3)    incident radiance SH (the layout's "sh")
 *   positions  positions[p * 3 + a]         (P, 3)         where each probe was baked
 *   depth      depth[(p * S*S + t) * 2 + m] (P, S*S, 2)    mean, mean square hit distance per octahedral texel
 *   valid      valid[p]                     (P,) uint8
 *   factors    factors[l]                   (n,)           the layout's irradiance_factors (A_l, times a window)
 * Shading a point x with unit normal n is prtkit.kinds.probes.shade: the 8 probes around x with trilinear
 * weights, made leak-aware (validity, DDGI's Chebyshev test and wrap term), then E = sum factors[l] L_k y_k(n).
 */
#ifndef PRTKIT_PROBES_H
#define PRTKIT_PROBES_H

#include "prtkit.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PRTKIT_LEAK_NONE 0      /* plain trilinear */
#define PRTKIT_LEAK_VALIDITY 1  /* an invalid probe gets no weight */
#define PRTKIT_LEAK_CHEBYSHEV 2 /* and the Chebyshev visibility test, with the wrap term given a normal */

/* Incident SH of every probe under the light (n*n, 3): incident[p] = M_p L (prtkit.kinds.probes.relight_probes). */
PRTKIT_API int prtRelightProbes(int order, size_t probes, const float *transfer, const float *light, float *incident) {
    size_t p, n2 = (size_t)order * (size_t)order, i, j;
    int c;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!transfer || !light || !incident) return PRTKIT_ERR_NULL;
    for (p = 0; p < probes; ++p)
        for (i = 0; i < n2; ++i)
            for (c = 0; c < 3; ++c) {
                double s = 0.0;
                for (j = 0; j < n2; ++j) s += (double)transfer[(p * n2 + i) * n2 + j] * (double)light[j * 3 + c];
                incident[(p * n2 + i) * 3 + (size_t)c] = (float)s;
            }
    return PRTKIT_OK;
}

/* The octahedral texel (row-major v * S + u) of unit direction d, about +Y (prtkit.transfer.probes.oct_texel). */
static inline uint32_t prtkit_oct_texel_(const double d[3], uint32_t size) {
    double a = (fabs(d[0]) + fabs(d[1])) + fabs(d[2]), u = d[0] / a, v = d[2] / a, t[2];
    int i;
    uint32_t uv[2];
    if (d[1] < 0.0) {
        double uu = (1.0 - fabs(v)) * (u >= 0.0 ? 1.0 : -1.0), vv = (1.0 - fabs(u)) * (v >= 0.0 ? 1.0 : -1.0);
        u = uu, v = vv;
    }
    t[0] = (u + 1.0) * 0.5 * size, t[1] = (v + 1.0) * 0.5 * size;
    for (i = 0; i < 2; ++i) uv[i] = t[i] <= 0.0 ? 0u : t[i] >= (double)(size - 1) ? size - 1 : (uint32_t)t[i];
    return uv[1] * size + uv[0];
}

/* The 8 probes around x and their normalised weights (prtkit.kinds.probes.probe_weights): rows[8], weights[8]
 * (all 0 when every probe's weight is 0).  normal: NULL for none (no wrap term).  depth, positions: needed
 * for PRTKIT_LEAK_CHEBYSHEV only; valid for any leak but NONE. */
PRTKIT_API int prtProbeWeights(const float lo[3], const float hi[3], const uint32_t counts[3], const float *positions,
                               const uint8_t *valid, const float *depth, uint32_t depth_size, int leak,
                               const float x[3], const float *normal, uint32_t rows[8], float weights[8]) {
    double g[3], f[3], w[8], total = 0.0;
    uint32_t i0[3], i1[3], r[8];
    int a, c;
    if (!lo || !hi || !counts || !x || !rows || !weights) return PRTKIT_ERR_NULL;
    if (leak < PRTKIT_LEAK_NONE || leak > PRTKIT_LEAK_CHEBYSHEV) return PRTKIT_ERR_VALUE;
    if (leak != PRTKIT_LEAK_NONE && !valid) return PRTKIT_ERR_NULL;
    if (leak == PRTKIT_LEAK_CHEBYSHEV && (!positions || !depth)) return PRTKIT_ERR_NULL;
    if (leak == PRTKIT_LEAK_CHEBYSHEV && depth_size < 1) return PRTKIT_ERR_SIZE;
    for (a = 0; a < 3; ++a) {
        double cell = ((double)hi[a] - (double)lo[a]) / (double)counts[a], top = (double)counts[a] - 1.0, fl;
        if (counts[a] < 1) return PRTKIT_ERR_SIZE;
        if (!(x[a] - x[a] == 0.0f)) return PRTKIT_ERR_VALUE;
        g[a] = cell > 0.0 ? ((double)x[a] - (double)lo[a]) / cell - 0.5 : 0.0;
        g[a] = g[a] < 0.0 ? 0.0 : g[a] > top ? top : g[a];
        fl = floor(g[a]);
        i0[a] = (uint32_t)(fl < (double)(counts[a] >= 2 ? counts[a] - 2 : 0) ? fl : (counts[a] >= 2 ? counts[a] - 2 : 0));
        f[a] = g[a] - (double)i0[a];
        i1[a] = i0[a] + 1 < counts[a] ? i0[a] + 1 : counts[a] - 1;
    }
    for (c = 0; c < 8; ++c) {
        uint32_t ix[3];
        w[c] = 1.0;
        for (a = 0; a < 3; ++a) {
            int bit = (c >> a) & 1;
            ix[a] = bit ? i1[a] : i0[a];
            w[c] *= bit ? f[a] : 1.0 - f[a];
        }
        r[c] = (ix[0] * counts[1] + ix[1]) * counts[2] + ix[2];
        if (leak != PRTKIT_LEAK_NONE) w[c] *= valid[r[c]] ? 1.0 : 0.0;
        if (leak == PRTKIT_LEAK_CHEBYSHEV) {
            double d[3], rr = 0.0, mu, mu2, var, cheb = 1.0;
            const float *p = positions + 3 * (size_t)r[c];
            const float *m;
            for (a = 0; a < 3; ++a) d[a] = (double)x[a] - (double)p[a], rr += d[a] * d[a];
            rr = sqrt(rr);
            if (rr > 0.0) {
                for (a = 0; a < 3; ++a) d[a] /= rr;
            } else {
                d[0] = 0.0, d[1] = 1.0, d[2] = 0.0;
            }
            m = depth + 2 * ((size_t)r[c] * depth_size * depth_size + prtkit_oct_texel_(d, depth_size));
            mu = m[0], mu2 = m[1];
            var = mu2 - mu * mu;
            if (var < (mu / 50.0) * (mu / 50.0) + 1e-12) var = (mu / 50.0) * (mu / 50.0) + 1e-12;
            if (rr > mu) cheb = var / (var + (rr - mu) * (rr - mu));
            w[c] *= cheb * cheb * cheb;
            if (normal) {
                double cosv = -(d[0] * normal[0] + d[1] * normal[1] + d[2] * normal[2]), h = (1.0 + cosv) * 0.5;
                w[c] *= h * h + 0.2;
            }
        }
    }
    for (c = 0; c < 8; ++c) total += w[c];
    for (c = 0; c < 8; ++c) {
        rows[c] = r[c];
        weights[c] = total > 0.0 ? (float)(w[c] / total) : 0.0f;
    }
    return PRTKIT_OK;
}

/* L(x) = sum_c weights[c] sh[rows[c]]: the interpolated incident SH (n*n, 3) (prtkit.kinds.probes.interpolate). */
PRTKIT_API int prtProbeInterpolate(int order, const uint32_t rows[8], const float weights[8], const float *sh,
                                   float *out) {
    size_t n2 = (size_t)order * (size_t)order, k;
    int c, i;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!rows || !weights || !sh || !out) return PRTKIT_ERR_NULL;
    for (k = 0; k < n2; ++k)
        for (i = 0; i < 3; ++i) {
            double s = 0.0;
            for (c = 0; c < 8; ++c) s += (double)weights[c] * (double)sh[((size_t)rows[c] * n2 + k) * 3 + (size_t)i];
            out[k * 3 + (size_t)i] = (float)s;
        }
    return PRTKIT_OK;
}

/* Irradiance E = sum_k factors[l] L[k] y_k(n) (Ramamoorthi & Hanrahan 2001; n normalised here). */
PRTKIT_API int prtProbeIrradiance(int order, const float *incident, const float normal[3], const float *factors,
                                  float out[3]) {
    float y[PRTKIT_MAX_N2];
    double e[3] = {0.0, 0.0, 0.0};
    int l, k, c, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!incident || !normal || !factors || !out) return PRTKIT_ERR_NULL;
    if ((rc = prtEvalSH(order, normal, y, PRTKIT_MAX_N2)) != PRTKIT_OK) return rc;
    for (l = 0; l < order; ++l)
        for (k = l * l; k < (l + 1) * (l + 1); ++k)
            for (c = 0; c < 3; ++c) e[c] += (double)factors[l] * (double)incident[k * 3 + c] * (double)y[k];
    for (c = 0; c < 3; ++c) out[c] = (float)e[c];
    return PRTKIT_OK;
}

/* All three at once: the irradiance at x with unit normal n from the grid (prtkit.kinds.probes.probe_irradiance). */
PRTKIT_API int prtProbeShade(int order, const float lo[3], const float hi[3], const uint32_t counts[3],
                             const float *sh, const float *positions, const uint8_t *valid, const float *depth,
                             uint32_t depth_size, int leak, const float *factors, const float x[3],
                             const float normal[3], float out[3]) {
    uint32_t rows[8];
    float w[8], lx[PRTKIT_MAX_N2 * 3];
    int rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!normal) return PRTKIT_ERR_NULL;
    rc = prtProbeWeights(lo, hi, counts, positions, valid, depth, depth_size, leak, x, normal, rows, w);
    if (rc != PRTKIT_OK) return rc;
    if ((rc = prtProbeInterpolate(order, rows, w, sh, lx)) != PRTKIT_OK) return rc;
    return prtProbeIrradiance(order, lx, normal, factors, out);
}

#ifdef __cplusplus
}
#endif

#endif /* PRTKIT_PROBES_H */
