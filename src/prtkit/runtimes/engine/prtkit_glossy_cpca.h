/* prtkit_glossy_cpca.h -- CPCA-compressed glossy matrices (Sloan, Hall, Hart & Snyder 2003, section 4), part of
 * prtkit.h (docs/runtime.md), as prtkit.compress.matrix: in cluster q, M(x) ~ M_q0 + sum_j w_j(x) M_qj, so
 *   1. per frame and cluster: u_q0 = M_q0 L, u_qj = M_qj L          (prtClusterIncident)
 *   2. per vertex: Lin = u_q0 + sum_j w_j u_qj, then the glossy shading of prtGlossy (prtGlossyCPCA).
 * Layouts: means[((q * C + c) * n*n + i) * n*n + j] (K, C, n*n, n*n), bases (K, P, C, n*n, n*n), scales as
 * prtClusterLight's; cluster_mean[(q * 3 + c) * n*n + i] (K, 3, n*n), cluster_basis[((q * P + j) * 3 + c) * n*n
 * + i] (K, P, 3, n*n) (prtkit.compress.matrix.cluster_incident); labels and weights as prtRelightCPCA's.
 */
#ifndef PRTKIT_GLOSSY_CPCA_H
#define PRTKIT_GLOSSY_CPCA_H

#include "prtkit.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The per-cluster transferred-radiance vectors of a light (n*n, 3), scales folded in (a NULL scale means 1). */
PRTKIT_API int prtClusterIncident(int order, int channels, size_t clusters, size_t pca, const float *means,
                                  const float *mean_scale, const float *bases, const float *basis_scale,
                                  const float *weight_scale, const float *light, float *cluster_mean,
                                  float *cluster_basis) {
    size_t q, j, n2 = (size_t)order * (size_t)order, d = (size_t)channels * n2 * n2, i, k, c;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (clusters < 1) return PRTKIT_ERR_SIZE;
    if (!means || !light || !cluster_mean || (pca && (!bases || !cluster_basis))) return PRTKIT_ERR_NULL;
    for (q = 0; q < clusters; ++q) {
        for (j = 0; j <= pca; ++j) {
            const float *m = j == 0 ? means + q * d : bases + (q * pca + j - 1) * d;
            float s = j == 0 ? (mean_scale ? mean_scale[q] : 1.0f)
                             : (basis_scale ? basis_scale[q] : 1.0f) *
                                   (weight_scale ? weight_scale[q * pca + j - 1] : 1.0f);
            float *out = j == 0 ? cluster_mean + q * 3 * n2 : cluster_basis + (q * pca + j - 1) * 3 * n2;
            for (c = 0; c < 3; ++c)
                for (i = 0; i < n2; ++i) {
                    const float *row = m + ((channels == 3 ? c : 0) * n2 + i) * n2;
                    double acc = 0.0;
                    for (k = 0; k < n2; ++k) acc += (double)row[k] * (double)light[k * 3 + c];
                    out[c * n2 + i] = (float)(acc * s);
                }
        }
    }
    return PRTKIT_OK;
}

/* One vertex: Lin = cluster_mean[label] + sum_j w_j cluster_basis[label, j] (weights of `bits` 8, 16, 32), then
 * prtGlossy's shading of Lin (normal and view need not be unit; factors from prtGlossyFactors). */
PRTKIT_API int prtGlossyCPCA(int order, size_t clusters, size_t pca, uint32_t label, const void *weights, int bits,
                             const float *cluster_mean, const float *cluster_basis, const float normal[3],
                             const float view[3], const float *diffuse_factors, const float *lobe_factors,
                             const float diffuse[3], const float specular[3], float out[3]) {
    float lin[3 * PRTKIT_MAX_N2];
    size_t n2 = (size_t)order * (size_t)order, i, j;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (bits != 8 && bits != 16 && bits != 32) return PRTKIT_ERR_VALUE;
    if (!cluster_mean || (pca && (!weights || !cluster_basis))) return PRTKIT_ERR_NULL;
    if (label >= clusters) return PRTKIT_ERR_VALUE;
    for (i = 0; i < 3 * n2; ++i) lin[i] = cluster_mean[(size_t)label * 3 * n2 + i];
    for (j = 0; j < pca; ++j) {
        float w = bits == 32   ? ((const float *)weights)[j]
                  : bits == 16 ? (float)((const int16_t *)weights)[j]
                               : (float)((const int8_t *)weights)[j];
        const float *e = cluster_basis + ((size_t)label * pca + j) * 3 * n2;
        for (i = 0; i < 3 * n2; ++i) lin[i] += w * e[i];
    }
    return prtGlossyShadeIncident(order, lin, normal, view, diffuse_factors, lobe_factors, diffuse, specular, out);
}

#ifdef __cplusplus
}
#endif

#endif /* PRTKIT_GLOSSY_CPCA_H */
