/* prtkit.h -- the real-time half of prtkit's SH bakes, for C and C++ engines (docs/runtime.md).
 *
 * C99, header-only: every function is `static inline` (define PRTKIT_API before the include to
 * change that, e.g. to nothing to export them from one translation unit), no allocation, nothing
 * beyond <math.h>, <stddef.h> and <stdint.h>.  Usable from C++ (extern "C").
 *
 * Conventions are prtkit's (docs/conventions.md): real orthonormal SH, flat index k = l(l+1)+m,
 * polar axis +Y, no Condon-Shortley phase; an SH of order n holds n*n coefficients; orders 1..10.
 *
 * Data layouts (all tightly packed, row-major, float32 unless said):
 *   light           L[k * 3 + c]                       (n*n, 3): radiance per colour c
 *   dense transfer  T[(v * C + c) * n*n + k]           (V, C, n*n), C = 1 or 3
 *   glossy matrix   M[((v * C + c) * n*n + i) * n*n + j]   (V, C, n*n, n*n)
 *   CPCA (Sloan et al. 2003): labels[v] (uint32), weights[v * P + j] (float, int8 or int16),
 *     cluster means[(q * C + c) * n*n + k] (K, C, n*n), bases[((q * P + j) * C + c) * n*n + k]
 *     (K, P, C, n*n), optional scales mean_scale[q], basis_scale[q], weight_scale[q * P + j]
 *     (prtkit's 8/16-bit quantisation: value = stored * scale).
 *   LDPRT (Sloan, Luna & Snyder 2005): frames[v * 9 + i * 3 + j] row-major, columns (tangent, normal,
 *     bitangent); axes[(v * N + i) * 3 + j] (V, N, 3); coeffs[((v * C + c) * N + i) * n + l] (V, C, N, n)
 *   engine SH: 27 floats, [k * 3 + c] (three.js, Filament) or [c * 9 + k] (Unity SphericalHarmonicsL2)
 *   exit radiance   out[v * 3 + c]
 *
 * Every function returns PRTKIT_OK (0) or a negative PRTKIT_ERR_* code and then writes nothing.
 */
#ifndef PRTKIT_H
#define PRTKIT_H

#include <math.h>
#include <stddef.h>
#include <stdint.h>

#ifndef PRTKIT_API
#define PRTKIT_API static inline
#endif

#ifdef __cplusplus
extern "C" {
#endif

#define PRTKIT_MAX_ORDER 10
#define PRTKIT_MAX_N2 (PRTKIT_MAX_ORDER * PRTKIT_MAX_ORDER)
/* The widest band of a rotation, 2 l + 1 for l = PRTKIT_MAX_ORDER - 1: the stride of its blocks. */
#define PRTKIT_BAND_ (2 * PRTKIT_MAX_ORDER - 1)

#define PRTKIT_OK 0
#define PRTKIT_ERR_ORDER (-1)    /* order outside 1..PRTKIT_MAX_ORDER */
#define PRTKIT_ERR_CHANNELS (-2) /* channels not 1 or 3 */
#define PRTKIT_ERR_SIZE (-3)     /* an output buffer too small, or a count out of range */
#define PRTKIT_ERR_NULL (-4)     /* a required pointer is NULL */
#define PRTKIT_ERR_VALUE (-5)    /* a bad value: zero or non-finite direction, non-rotation, label >= K, bits */

/* Evaluate the order*order SH functions at direction d (normalised here; need not be unit).
 * y must hold len >= order*order floats. */
PRTKIT_API int prtEvalSH(int order, const float d[3], float *y, size_t len) {
    double x, yy, z, r, xm, ym, zm, cm = 1.0, sm = 0.0, qmm = 0.28209479177387814;
    int m, l;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!d || !y) return PRTKIT_ERR_NULL;
    if (len < (size_t)(order * order)) return PRTKIT_ERR_SIZE;
    x = d[0], yy = d[1], z = d[2];
    r = sqrt(x * x + yy * yy + z * z);
    if (!(r > 0.0) || !(r < HUGE_VAL)) return PRTKIT_ERR_VALUE;
    /* The relabelled math frame (x_m, y_m, z_m) = (z, x, y), as prtkit.sh.eval_basis. */
    xm = z / r, ym = x / r, zm = yy / r;
    for (m = 0; m < order; ++m) {
        double q = 0.0, qPrev = qmm, qPrev2 = 0.0;
        if (m > 0) {
            double c2 = xm * cm - ym * sm;
            qmm *= sqrt((2.0 * m + 1.0) / (2.0 * m));
            sm = xm * sm + ym * cm;
            cm = c2;
            qPrev = qmm;
        }
        for (l = m; l < order; ++l) {
            int base = l * (l + 1);
            if (l == m) {
                q = qmm;
            } else if (l == m + 1) {
                q = sqrt(2.0 * m + 3.0) * zm * qmm;
            } else {
                double fl = l, fm = m;
                double a = sqrt((4.0 * fl * fl - 1.0) / (fl * fl - fm * fm));
                double b = sqrt(((fl - 1.0) * (fl - 1.0) - fm * fm) / (4.0 * (fl - 1.0) * (fl - 1.0) - 1.0));
                q = a * (zm * qPrev - b * qPrev2);
            }
            if (l > m) {
                qPrev2 = qPrev;
                qPrev = q;
            }
            if (m == 0) {
                y[base] = (float)q;
            } else {
                y[base + m] = (float)(q * 1.4142135623730951 * cm);
                y[base - m] = (float)(q * 1.4142135623730951 * sm);
            }
        }
    }
    return PRTKIT_OK;
}

/* Check that R (row-major 3x3) is a rotation within 1e-3: orthonormal, determinant +1. */
PRTKIT_API int prtCheckRotation(const float R[9]) {
    int i, j, k;
    double det;
    if (!R) return PRTKIT_ERR_NULL;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            double s = 0.0;
            for (k = 0; k < 3; ++k) s += (double)R[3 * i + k] * (double)R[3 * j + k];
            if (!(fabs(s - (i == j ? 1.0 : 0.0)) <= 1e-3)) return PRTKIT_ERR_VALUE;
        }
    }
    det = (double)R[0] * ((double)R[4] * (double)R[8] - (double)R[5] * (double)R[7]) -
          (double)R[1] * ((double)R[3] * (double)R[8] - (double)R[5] * (double)R[6]) +
          (double)R[2] * ((double)R[3] * (double)R[7] - (double)R[4] * (double)R[6]);
    return det > 0.0 ? PRTKIT_OK : PRTKIT_ERR_VALUE;
}

/* One step of the Ivanic & Ruedenberg recurrence (1996, corrected 1998), as prtkit.sh.rotation:
 * band l's block cur[(m+l) * PRTKIT_BAND_ + (n+l)] from band l-1's block prev (stride PRTKIT_BAND_) and R. */
static inline double prtkit_P_(const float R[9], const double *prev, int l, int i, int a, int b) {
    /* R1(i, j) = R[(i+1)*3 + (j+1)]; M(a, b) = prev[(a+l-1)*PRTKIT_BAND_ + (b+l-1)] */
#define PRTKIT_R1(ii, jj) ((double)R[((ii) + 1) * 3 + ((jj) + 1)])
#define PRTKIT_M(aa, bb) (prev[((aa) + l - 1) * PRTKIT_BAND_ + ((bb) + l - 1)])
    if (b == l) return PRTKIT_R1(i, 1) * PRTKIT_M(a, l - 1) - PRTKIT_R1(i, -1) * PRTKIT_M(a, -l + 1);
    if (b == -l) return PRTKIT_R1(i, 1) * PRTKIT_M(a, -l + 1) + PRTKIT_R1(i, -1) * PRTKIT_M(a, l - 1);
    return PRTKIT_R1(i, 0) * PRTKIT_M(a, b);
#undef PRTKIT_M
#undef PRTKIT_R1
}

static inline void prtkit_band_(const float R[9], const double *prev, int l, double *cur) {
    int m, n;
    for (m = -l; m <= l; ++m) {
        int am = m < 0 ? -m : m;
        double d = m == 0 ? 1.0 : 0.0;
        for (n = -l; n <= l; ++n) {
            int an = n < 0 ? -n : n;
            double denom = an == l ? (2.0 * l) * (2.0 * l - 1.0) : (double)(l + n) * (l - n);
            double u = sqrt((double)(l + m) * (l - m) / denom);
            double v = 0.5 * sqrt((1.0 + d) * (l + am - 1.0) * (l + am) / denom) * (1.0 - 2.0 * d);
            double wt = l - am - 1 > 0 ? (double)(l - am - 1) : 0.0;
            double w = -0.5 * sqrt(wt * (l - am) / denom) * (1.0 - d);
            double val = 0.0;
            if (u != 0.0) val += u * prtkit_P_(R, prev, l, 0, m, n);
            if (v != 0.0) {
                double V;
                if (m == 0) {
                    V = prtkit_P_(R, prev, l, 1, 1, n) + prtkit_P_(R, prev, l, -1, -1, n);
                } else if (m > 0) {
                    double d1 = m == 1 ? 1.0 : 0.0;
                    V = prtkit_P_(R, prev, l, 1, m - 1, n) * sqrt(1.0 + d1) -
                        prtkit_P_(R, prev, l, -1, -m + 1, n) * (1.0 - d1);
                } else {
                    double d1 = m == -1 ? 1.0 : 0.0;
                    V = prtkit_P_(R, prev, l, 1, m + 1, n) * (1.0 - d1) +
                        prtkit_P_(R, prev, l, -1, -m - 1, n) * sqrt(1.0 + d1);
                }
                val += v * V;
            }
            if (w != 0.0) {
                double W = m > 0 ? prtkit_P_(R, prev, l, 1, m + 1, n) + prtkit_P_(R, prev, l, -1, -m - 1, n)
                                 : prtkit_P_(R, prev, l, 1, m - 1, n) - prtkit_P_(R, prev, l, -1, -m + 1, n);
                val += w * W;
            }
            cur[(m + l) * PRTKIT_BAND_ + (n + l)] = val;
        }
    }
}

/* Walk the bands of the SH rotation of R: calls emit(ctx, l, block) with each band's block
 * (stride PRTKIT_BAND_, row m+l, column n+l), l = 0..order-1. */
static inline void prtkit_bands_(const float R[9], int order, void (*emit)(void *, int, const double *), void *ctx) {
    double a[PRTKIT_BAND_ * PRTKIT_BAND_], b[PRTKIT_BAND_ * PRTKIT_BAND_];
    double *prev = a, *cur = b, *t;
    int i, j, l;
    a[0] = 1.0;
    emit(ctx, 0, a);
    if (order < 2) return;
    for (i = 0; i < 3; ++i)
        for (j = 0; j < 3; ++j) a[i * PRTKIT_BAND_ + j] = R[3 * i + j]; /* band 1 is R itself */
    emit(ctx, 1, a);
    for (l = 2; l < order; ++l) {
        prtkit_band_(R, prev, l, cur);
        emit(ctx, l, cur);
        t = prev, prev = cur, cur = t;
    }
}

typedef struct {
    float *matrix;
    int n2;
} prtkit_matrix_ctx_;

static inline void prtkit_emit_matrix_(void *ctx, int l, const double *blk) {
    prtkit_matrix_ctx_ *c = (prtkit_matrix_ctx_ *)ctx;
    int s = l * l, i, j;
    for (i = 0; i < 2 * l + 1; ++i)
        for (j = 0; j < 2 * l + 1; ++j) c->matrix[(s + i) * c->n2 + s + j] = (float)blk[i * PRTKIT_BAND_ + j];
}

typedef struct {
    const float *in;
    float *out;
    int channels;
} prtkit_rotate_ctx_;

static inline void prtkit_emit_rotate_(void *ctx, int l, const double *blk) {
    prtkit_rotate_ctx_ *c = (prtkit_rotate_ctx_ *)ctx;
    int s = l * l, i, j, ch, w = 2 * l + 1;
    double band[PRTKIT_BAND_ * 3];
    for (i = 0; i < w * c->channels; ++i) band[i] = c->in[s * c->channels + i]; /* in may equal out */
    for (i = 0; i < w; ++i)
        for (ch = 0; ch < c->channels; ++ch) {
            double acc = 0.0;
            for (j = 0; j < w; ++j) acc += blk[i * PRTKIT_BAND_ + j] * band[j * c->channels + ch];
            c->out[(s + i) * c->channels + ch] = (float)acc;
        }
}

/* The block-diagonal SH rotation matrix of R, row-major (order*order)^2 floats into matrix (len of
 * them): M * c is the rotated function f(R^T w), the same matrix as prtkit.sh.rotation_matrix. */
PRTKIT_API int prtRotationMatrixSH(int order, const float R[9], float *matrix, size_t len) {
    prtkit_matrix_ctx_ ctx;
    int n2 = order * order, rc, i;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!matrix) return PRTKIT_ERR_NULL;
    if (len < (size_t)n2 * (size_t)n2) return PRTKIT_ERR_SIZE;
    if ((rc = prtCheckRotation(R)) != PRTKIT_OK) return rc;
    for (i = 0; i < n2 * n2; ++i) matrix[i] = 0.0f;
    ctx.matrix = matrix, ctx.n2 = n2;
    prtkit_bands_(R, order, prtkit_emit_matrix_, &ctx);
    return PRTKIT_OK;
}

/* Rotate an SH light by R (prtkit.sh.rotate): in and out hold order*order*channels floats,
 * coefficient k of channel c at [k * channels + c]; out may be in. */
PRTKIT_API int prtRotateSH(int order, int channels, const float R[9], const float *in, float *out) {
    prtkit_rotate_ctx_ ctx;
    int rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!in || !out) return PRTKIT_ERR_NULL;
    if ((rc = prtCheckRotation(R)) != PRTKIT_OK) return rc;
    ctx.in = in, ctx.out = out, ctx.channels = channels;
    prtkit_bands_(R, order, prtkit_emit_rotate_, &ctx);
    return PRTKIT_OK;
}

/* Diffuse PRT of one vertex (Sloan, Kautz & Snyder 2002, eq. 2): out[c] = sum_k T[c', k] L[k, c],
 * c' = c for 3-channel transfer, 0 for 1-channel.  transfer: channels * order*order floats. */
PRTKIT_API int prtDiffuseDense(int order, int channels, const float *transfer, const float *light, float out[3]) {
    int n2 = order * order, k, c;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!transfer || !light || !out) return PRTKIT_ERR_NULL;
    for (c = 0; c < 3; ++c) {
        const float *t = transfer + (channels == 3 ? c * n2 : 0);
        float acc = 0.0f;
        for (k = 0; k < n2; ++k) acc += t[k] * light[k * 3 + c];
        out[c] = acc;
    }
    return PRTKIT_OK;
}

/* prtDiffuseDense for `vertices` vertices: transfer (V, C, n*n), out (V, 3). */
PRTKIT_API int prtRelightDense(int order, int channels, size_t vertices, const float *transfer, const float *light,
                               float *out) {
    size_t v, stride = (size_t)channels * (size_t)order * (size_t)order;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!transfer || !light || !out) return PRTKIT_ERR_NULL;
    for (v = 0; v < vertices; ++v) prtDiffuseDense(order, channels, transfer + v * stride, light, out + 3 * v);
    return PRTKIT_OK;
}

/* Per-frame CPCA work (Sloan, Hall, Hart & Snyder 2003, eq. 4): each cluster's mean and principal
 * vectors dotted with the light once, scales folded in, as prtkit's CompressedTransfer.cluster_light:
 *   cluster_mean[q * 3 + c]            = (m_q . L)_c * mean_scale[q]
 *   cluster_basis[(q * P + j) * 3 + c] = (e_qj . L)_c * basis_scale[q] * weight_scale[q * P + j]
 * means (K, C, n*n) and bases (K, P, C, n*n) hold floats (8/16-bit data converted to float as
 * stored); a NULL scale means 1. */
PRTKIT_API int prtClusterLight(int order, int channels, size_t clusters, size_t pca, const float *means,
                               const float *mean_scale, const float *bases, const float *basis_scale,
                               const float *weight_scale, const float *light, float *cluster_mean,
                               float *cluster_basis) {
    size_t q, j, n2 = (size_t)order * (size_t)order, d = (size_t)channels * n2;
    int rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (clusters < 1) return PRTKIT_ERR_SIZE;
    if (!means || !light || !cluster_mean || (pca && (!bases || !cluster_basis))) return PRTKIT_ERR_NULL;
    for (q = 0; q < clusters; ++q) {
        float s = mean_scale ? mean_scale[q] : 1.0f, dot[3];
        if ((rc = prtDiffuseDense(order, channels, means + q * d, light, dot)) != PRTKIT_OK) return rc;
        for (j = 0; j < 3; ++j) cluster_mean[q * 3 + j] = dot[j] * s;
        for (j = 0; j < pca; ++j) {
            float sb = (basis_scale ? basis_scale[q] : 1.0f) * (weight_scale ? weight_scale[q * pca + j] : 1.0f);
            size_t c;
            prtDiffuseDense(order, channels, bases + (q * pca + j) * d, light, dot);
            for (c = 0; c < 3; ++c) cluster_basis[(q * pca + j) * 3 + c] = dot[c] * sb;
        }
    }
    return PRTKIT_OK;
}

/* One vertex of CPCA diffuse PRT: out = cluster_mean[label] + sum_j w_j cluster_basis[label, j].
 * weights: pca values of type float (bits 32), int16_t (16) or int8_t (8), as prtkit stores them;
 * their scales are already in cluster_basis (prtClusterLight). */
PRTKIT_API int prtDiffuseCPCA(size_t clusters, size_t pca, uint32_t label, const void *weights, int bits,
                              const float *cluster_mean, const float *cluster_basis, float out[3]) {
    float b[3];
    size_t j;
    int c;
    if (bits != 8 && bits != 16 && bits != 32) return PRTKIT_ERR_VALUE;
    if (!cluster_mean || (pca && (!weights || !cluster_basis)) || !out) return PRTKIT_ERR_NULL;
    if (label >= clusters) return PRTKIT_ERR_VALUE;
    for (c = 0; c < 3; ++c) b[c] = cluster_mean[(size_t)label * 3 + (size_t)c];
    for (j = 0; j < pca; ++j) {
        float w = bits == 32   ? ((const float *)weights)[j]
                  : bits == 16 ? (float)((const int16_t *)weights)[j]
                               : (float)((const int8_t *)weights)[j];
        const float *e = cluster_basis + ((size_t)label * pca + j) * 3;
        for (c = 0; c < 3; ++c) b[c] += w * e[c];
    }
    for (c = 0; c < 3; ++c) out[c] = b[c];
    return PRTKIT_OK;
}

/* prtDiffuseCPCA for `vertices` vertices: labels (V,), weights (V, P) of `bits`, out (V, 3).
 * Checks every label first: on PRTKIT_ERR_VALUE nothing is written. */
PRTKIT_API int prtRelightCPCA(size_t vertices, size_t clusters, size_t pca, const uint32_t *labels,
                              const void *weights, int bits, const float *cluster_mean, const float *cluster_basis,
                              float *out) {
    size_t v, size = bits == 32 ? 4 : (size_t)(bits / 8);
    if (bits != 8 && bits != 16 && bits != 32) return PRTKIT_ERR_VALUE;
    if (!labels || !cluster_mean || (pca && (!weights || !cluster_basis)) || !out) return PRTKIT_ERR_NULL;
    for (v = 0; v < vertices; ++v)
        if (labels[v] >= clusters) return PRTKIT_ERR_VALUE;
    for (v = 0; v < vertices; ++v)
        prtDiffuseCPCA(clusters, pca, labels[v], (const char *)weights + v * pca * size, bits, cluster_mean,
                       cluster_basis, out + 3 * v);
    return PRTKIT_OK;
}

/* Per-band Funk-Hecke factors of a glossy material (prtkit.transfer.GlossyMaterial):
 * diffuse_factors[l] = A_l / pi of the clamped cosine (1, 2/3, 1/4, 0, -1/24, ...);
 * lobe_factors[l] = a_l of the normalised Phong lobe (e+1)/(2 pi) max(cos, 0)^e, a_0 = 1, by
 * a_l = a_{l-2} (e - l + 2) / (e + l + 1) (exact; prtkit's Blinn lobe of exponent x is Phong x/4).
 * Either output may be NULL. */
PRTKIT_API int prtGlossyFactors(int order, float exponent, float *diffuse_factors, float *lobe_factors) {
    double a[PRTKIT_MAX_ORDER], e = exponent;
    int l;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!(e >= 0.0) || !(e < HUGE_VAL)) return PRTKIT_ERR_VALUE;
    if (diffuse_factors) {
        /* A_l / pi = 2 (-1)^(l/2-1) / ((l+2)(l-1)) * l! / (2^l ((l/2)!)^2) for even l >= 2 */
        double ratio = 1.0; /* l! / (2^l ((l/2)!)^2), updated by 2 bands at a time */
        diffuse_factors[0] = 1.0f;
        if (order > 1) diffuse_factors[1] = (float)(2.0 / 3.0);
        for (l = 2; l < order; ++l) {
            if (l % 2) {
                diffuse_factors[l] = 0.0f;
                continue;
            }
            ratio *= (double)(l - 1) / (double)l;
            diffuse_factors[l] = (float)(((l / 2 - 1) % 2 ? -2.0 : 2.0) / ((l + 2.0) * (l - 1.0)) * ratio);
        }
    }
    if (lobe_factors) {
        a[0] = 1.0;
        if (order > 1) a[1] = (e + 1.0) / (e + 2.0);
        for (l = 2; l < order; ++l) a[l] = a[l - 2] * (e - l + 2.0) / (e + l + 1.0);
        for (l = 0; l < order; ++l) lobe_factors[l] = (float)a[l];
    }
    return PRTKIT_OK;
}

/* Glossy PRT of one vertex (Sloan, Kautz & Snyder 2002, section 6), as prtkit.relight.glossy.shade:
 *   Lin[c] = M[c'] L[:, c]                                   (transferred incident radiance)
 *   out[c] = D[c] sum_k (A_l/pi) Lin[c]_k y_k(n) + S[c] sum_k a_l Lin[c]_k y_k(R),  R = 2 (n.v) n - v
 * matrix: channels * n*n * n*n floats; normal and view (from the vertex toward the eye) need not be
 * unit; diffuse_factors, lobe_factors: order floats (prtGlossyFactors); diffuse, specular: RGB. */
/* The view-dependent half of glossy PRT (Sloan, Kautz & Snyder 2002, section 6), as prtkit.relight.glossy.shade:
 * from the transferred incident radiance lin (3 * n*n, channel-major: lin[c * n*n + k] = (M L)_k of channel c),
 * B = D sum_k f_l lin_k y_k(n) + S sum_k a_l lin_k y_k(R), R = 2(n.w)n - w.  prtGlossy and prtGlossyCPCA
 * (prtkit_glossy_cpca.h) shade with it. */
PRTKIT_API int prtGlossyShadeIncident(int order, const float *lin, const float normal[3], const float view[3],
                                      const float *diffuse_factors, const float *lobe_factors,
                                      const float diffuse[3], const float specular[3], float out[3]) {
    float yn[PRTKIT_MAX_N2], yr[PRTKIT_MAX_N2], r[3], n[3], v[3], nv = 0.0f, nn = 0.0f, vv = 0.0f, rr;
    float dif[3] = {0.0f, 0.0f, 0.0f}, spec[3] = {0.0f, 0.0f, 0.0f};
    int n2 = order * order, i, c, l, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!lin || !normal || !view || !diffuse_factors || !lobe_factors || !diffuse || !specular || !out)
        return PRTKIT_ERR_NULL;
    for (i = 0; i < 3; ++i) nn += normal[i] * normal[i], vv += view[i] * view[i];
    if (!(nn > 0.0f) || !(vv > 0.0f)) return PRTKIT_ERR_VALUE;
    for (i = 0; i < 3; ++i) {
        n[i] = normal[i] / sqrtf(nn);
        v[i] = view[i] / sqrtf(vv);
        nv += n[i] * v[i];
    }
    for (i = 0; i < 3; ++i) r[i] = 2.0f * nv * n[i] - v[i];
    rr = sqrtf(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
    if (!(rr > 0.0f)) r[1] = 1.0f; /* degenerate only for non-unit input; any direction then */
    if ((rc = prtEvalSH(order, n, yn, PRTKIT_MAX_N2)) != PRTKIT_OK) return rc;
    if ((rc = prtEvalSH(order, r, yr, PRTKIT_MAX_N2)) != PRTKIT_OK) return rc;
    for (l = 0; l < order; ++l) {
        for (i = l * l; i < (l + 1) * (l + 1); ++i) {
            float bd = diffuse_factors[l] * yn[i], bs = lobe_factors[l] * yr[i];
            for (c = 0; c < 3; ++c) {
                dif[c] += bd * lin[c * n2 + i];
                spec[c] += bs * lin[c * n2 + i];
            }
        }
    }
    for (c = 0; c < 3; ++c) out[c] = diffuse[c] * dif[c] + specular[c] * spec[c];
    return PRTKIT_OK;
}

PRTKIT_API int prtGlossy(int order, int channels, const float *matrix, const float *light, const float normal[3],
                         const float view[3], const float *diffuse_factors, const float *lobe_factors,
                         const float diffuse[3], const float specular[3], float out[3]) {
    float lin[3 * PRTKIT_MAX_N2];
    int n2 = order * order, i, j, c;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!matrix || !light) return PRTKIT_ERR_NULL;
    for (i = 0; i < n2; ++i) {
        for (c = 0; c < 3; ++c) {
            const float *row = matrix + (size_t)(((channels == 3 ? c : 0) * n2 + i) * n2);
            float acc = 0.0f;
            for (j = 0; j < n2; ++j) acc += row[j] * light[j * 3 + c];
            lin[c * n2 + i] = acc;
        }
    }
    return prtGlossyShadeIncident(order, lin, normal, view, diffuse_factors, lobe_factors, diffuse, specular, out);
}

/* prtGlossy for `vertices` vertices toward the eye point (prtkit.relight.relight_glossy): matrices
 * (V, C, n*n, n*n), normals and positions (V, 3).  PRTKIT_ERR_VALUE if the eye lies on a vertex. */
PRTKIT_API int prtRelightGlossy(int order, int channels, size_t vertices, const float *matrices, const float *light,
                                const float *normals, const float *positions, const float eye[3],
                                const float *diffuse_factors, const float *lobe_factors, const float diffuse[3],
                                const float specular[3], float *out) {
    size_t v, stride = (size_t)channels * (size_t)order * (size_t)order * (size_t)order * (size_t)order;
    int rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!matrices || !normals || !positions || !eye || !out) return PRTKIT_ERR_NULL;
    for (v = 0; v < vertices; ++v) { /* check first, so that an error writes nothing */
        const float *p = positions + 3 * v, *nrm = normals + 3 * v;
        if (p[0] == eye[0] && p[1] == eye[1] && p[2] == eye[2]) return PRTKIT_ERR_VALUE;
        if (!(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2] > 0.0f)) return PRTKIT_ERR_VALUE;
    }
    for (v = 0; v < vertices; ++v) {
        const float *p = positions + 3 * v;
        float view[3];
        int k;
        for (k = 0; k < 3; ++k) view[k] = eye[k] - p[k];
        rc = prtGlossy(order, channels, matrices + v * stride, light, normals + 3 * v, view, diffuse_factors,
                       lobe_factors, diffuse, specular, out + 3 * v);
        if (rc != PRTKIT_OK) return rc;
    }
    return PRTKIT_OK;
}

/* ---- zonal harmonics: rotation and convolution (Sloan, Luna & Snyder 2005; prtkit.sh.zonal) ---- */

/* sqrt(4 pi / (2l + 1)), the factor between a zonal coefficient z_l and its Funk-Hecke factor a_l. */
static inline double prtkit_band_scale_(int l) { return sqrt(12.566370614359172 / (2.0 * l + 1.0)); }

/* Rotate a zonal harmonic (order coefficients z_l about +Y) to point along axis (need not be unit):
 * out[l(l+1)+m] = sqrt(4 pi / (2l+1)) z_l Y_lm(axis), len >= order*order (prtkit.sh.rotate_zonal). */
PRTKIT_API int prtRotateZH(int order, const float *zonal, const float axis[3], float *out, size_t len) {
    float y[PRTKIT_MAX_N2];
    int l, k, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!zonal || !axis || !out) return PRTKIT_ERR_NULL;
    if (len < (size_t)(order * order)) return PRTKIT_ERR_SIZE;
    if ((rc = prtEvalSH(order, axis, y, PRTKIT_MAX_N2)) != PRTKIT_OK) return rc;
    for (l = 0; l < order; ++l)
        for (k = l * l; k < (l + 1) * (l + 1); ++k) out[k] = (float)(prtkit_band_scale_(l) * zonal[l] * y[k]);
    return PRTKIT_OK;
}

/* Zonal convolution (Funk-Hecke): out[k * channels + c] = factors[l] in[k * channels + c], l the band of k
 * (prtkit.sh.convolve); in may be out.  With factors = prtGlossyFactors' A_l/pi this turns radiance into
 * the exit radiance of a white diffuse surface. */
PRTKIT_API int prtConvolveSH(int order, int channels, const float *factors, const float *in, float *out) {
    int l, k, c;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels < 1) return PRTKIT_ERR_CHANNELS;
    if (!factors || !in || !out) return PRTKIT_ERR_NULL;
    for (l = 0; l < order; ++l)
        for (k = l * l; k < (l + 1) * (l + 1); ++k)
            for (c = 0; c < channels; ++c) out[k * channels + c] = factors[l] * in[k * channels + c];
    return PRTKIT_OK;
}

/* The convolution by a zonal kernel given by its own zonal coefficients z_l (not its factors):
 * a_l = sqrt(4 pi / (2l+1)) z_l (prtkit.sh.factors_from_zonal), then prtConvolveSH. */
PRTKIT_API int prtConvolveZH(int order, int channels, const float *zonal, const float *in, float *out) {
    float a[PRTKIT_MAX_ORDER];
    int l;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!zonal) return PRTKIT_ERR_NULL;
    for (l = 0; l < order; ++l) a[l] = (float)(prtkit_band_scale_(l) * zonal[l]);
    return prtConvolveSH(order, channels, a, in, out);
}

/* ---- LDPRT: zonal lobes in local frames (Sloan, Luna & Snyder 2005; prtkit.relight.ldprt) ---- */

#define PRTKIT_MAX_LOBES 4

/* A vertex's frame from its (skinned) normal and tangent, as prtkit.geometry.frames_from_tangents:
 * frame[i * 3 + j], row-major, columns (t, n, t x n) with n normalised and t Gram-Schmidt orthogonalised
 * against it; a tangent (nearly) along the normal falls back to the world axis least aligned with n. */
PRTKIT_API int prtLdprtFrame(const float normal[3], const float tangent[3], float frame[9]) {
    double n[3], t[3], b[3], nn = 0.0, tn = 0.0, tt = 0.0, raw = 0.0, len;
    int i;
    if (!normal || !tangent || !frame) return PRTKIT_ERR_NULL;
    for (i = 0; i < 3; ++i) nn += (double)normal[i] * normal[i], raw += (double)tangent[i] * tangent[i];
    if (!(nn > 0.0) || !(nn < HUGE_VAL) || !(raw < HUGE_VAL)) return PRTKIT_ERR_VALUE;
    for (i = 0; i < 3; ++i) n[i] = normal[i] / sqrt(nn), tn += tangent[i] * n[i];
    for (i = 0; i < 3; ++i) t[i] = tangent[i] - tn * n[i], tt += t[i] * t[i];
    len = sqrt(tt);
    if (len <= 1e-6 * (raw > 0.0 ? sqrt(raw) : 1e-300) || len == 0.0) {
        int a = 0; /* the first axis of least |n_i| */
        double an;
        for (i = 1; i < 3; ++i)
            if (fabs(n[i]) < fabs(n[a])) a = i;
        an = n[a];
        for (i = 0; i < 3; ++i) t[i] = (i == a ? 1.0 : 0.0) - an * n[i];
        len = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    }
    for (i = 0; i < 3; ++i) t[i] /= len;
    b[0] = t[1] * n[2] - t[2] * n[1], b[1] = t[2] * n[0] - t[0] * n[2], b[2] = t[0] * n[1] - t[1] * n[0];
    for (i = 0; i < 3; ++i) frame[3 * i] = (float)t[i], frame[3 * i + 1] = (float)n[i], frame[3 * i + 2] = (float)b[i];
    return PRTKIT_OK;
}

/* Linear blend skinning of one vertex, as prtkit's skinned_pose and prt_ldprt.vert: S = sum_i w_i J[idx_i]
 * with J (joints, 16) row-major 4x4 (world(joint) x inverse bind; glTF stores them column-major: transpose);
 * out_position = S p (NULL position: skipped), out_normal and out_tangent = S's 3x3 applied, normalised. */
PRTKIT_API int prtSkinVertex(size_t joints, const float *matrices, const uint32_t idx[4], const float w[4],
                             const float position[3], const float normal[3], const float tangent[3],
                             float out_position[3], float out_normal[3], float out_tangent[3]) {
    double s[12] = {0.0}, n[3], t[3], nn = 0.0, tt = 0.0;
    int i, j;
    if (!matrices || !idx || !w || !normal || !tangent || !out_normal || !out_tangent) return PRTKIT_ERR_NULL;
    if (position && !out_position) return PRTKIT_ERR_NULL;
    for (j = 0; j < 4; ++j)
        if (idx[j] >= joints) return PRTKIT_ERR_VALUE;
    for (j = 0; j < 4; ++j)
        for (i = 0; i < 12; ++i) s[i] += (double)w[j] * matrices[(size_t)idx[j] * 16 + (size_t)i];
    for (i = 0; i < 3; ++i) {
        n[i] = s[4 * i] * normal[0] + s[4 * i + 1] * normal[1] + s[4 * i + 2] * normal[2];
        t[i] = s[4 * i] * tangent[0] + s[4 * i + 1] * tangent[1] + s[4 * i + 2] * tangent[2];
        nn += n[i] * n[i], tt += t[i] * t[i];
    }
    if (!(nn > 0.0) || !(tt > 0.0)) return PRTKIT_ERR_VALUE;
    if (position) {
        double p[3];
        for (i = 0; i < 3; ++i)
            p[i] = s[4 * i] * position[0] + s[4 * i + 1] * position[1] + s[4 * i + 2] * position[2] + s[4 * i + 3];
        for (i = 0; i < 3; ++i) out_position[i] = (float)p[i];
    }
    for (i = 0; i < 3; ++i) out_normal[i] = (float)(n[i] / sqrt(nn)), out_tangent[i] = (float)(t[i] / sqrt(tt));
    return PRTKIT_OK;
}

/* LDPRT of one vertex (Sloan, Luna & Snyder 2005, eq. 6), as prtkit.relight.ldprt.relight_ldprt:
 *   out[c] = sum_i sum_l sqrt(4 pi / (2l+1)) z[c', i, l] sum_m Y_lm(F a_i) L[lm, c]
 * frame F row-major (prtLdprtFrame), axes (lobes, 3) local lobe axes, coeffs (channels, lobes, order)
 * z_l (an LdprtBake's axes[v] and coeffs[v]); lobes 1..PRTKIT_MAX_LOBES. */
PRTKIT_API int prtLdprt(int order, int channels, int lobes, const float frame[9], const float *axes,
                        const float *coeffs, const float *light, float out[3]) {
    float y[PRTKIT_MAX_N2], a[3];
    double acc[3] = {0.0, 0.0, 0.0};
    int i, l, k, c, r, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (lobes < 1 || lobes > PRTKIT_MAX_LOBES) return PRTKIT_ERR_SIZE;
    if (!frame || !axes || !coeffs || !light || !out) return PRTKIT_ERR_NULL;
    for (i = 0; i < lobes; ++i) {
        for (r = 0; r < 3; ++r)
            a[r] = frame[3 * r] * axes[3 * i] + frame[3 * r + 1] * axes[3 * i + 1] + frame[3 * r + 2] * axes[3 * i + 2];
        if ((rc = prtEvalSH(order, a, y, PRTKIT_MAX_N2)) != PRTKIT_OK) return rc; /* normalises F a */
        for (l = 0; l < order; ++l) {
            double s[3] = {0.0, 0.0, 0.0}, scale = prtkit_band_scale_(l);
            for (k = l * l; k < (l + 1) * (l + 1); ++k)
                for (c = 0; c < 3; ++c) s[c] += (double)y[k] * light[k * 3 + c];
            for (c = 0; c < 3; ++c) acc[c] += scale * coeffs[((channels == 3 ? c : 0) * lobes + i) * order + l] * s[c];
        }
    }
    for (c = 0; c < 3; ++c) out[c] = (float)acc[c];
    return PRTKIT_OK;
}

/* prtLdprt for `vertices` vertices: frames (V, 9), axes (V, lobes, 3), coeffs (V, channels, lobes, order),
 * out (V, 3).  Checks every frame's lobe axes first: on an error nothing is written. */
PRTKIT_API int prtRelightLdprt(int order, int channels, int lobes, size_t vertices, const float *frames,
                               const float *axes, const float *coeffs, const float *light, float *out) {
    size_t v, sa = (size_t)lobes * 3, sc = (size_t)channels * (size_t)lobes * (size_t)order;
    int i, r;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (lobes < 1 || lobes > PRTKIT_MAX_LOBES) return PRTKIT_ERR_SIZE;
    if (!frames || !axes || !coeffs || !light || !out) return PRTKIT_ERR_NULL;
    for (v = 0; v < vertices; ++v)
        for (i = 0; i < lobes; ++i) {
            const float *f = frames + 9 * v, *a = axes + v * sa + 3 * (size_t)i;
            double w[3], ww = 0.0;
            for (r = 0; r < 3; ++r) {
                w[r] = f[3 * r] * a[0] + f[3 * r + 1] * a[1] + f[3 * r + 2] * a[2];
                ww += w[r] * w[r];
            }
            if (!(ww > 0.0) || !(ww < HUGE_VAL)) return PRTKIT_ERR_VALUE;
        }
    for (v = 0; v < vertices; ++v)
        prtLdprt(order, channels, lobes, frames + 9 * v, axes + v * sa, coeffs + v * sc, light, out + 3 * v);
    return PRTKIT_OK;
}

/* ---- engine SH bases: three.js, Filament, Unity (prtkit.runtimes.engines, docs/engine-exports.md) ---- */

#define PRTKIT_ENGINE_THREE 0             /* three.js SphericalHarmonics3.coefficients (prtkit light --format three) */
#define PRTKIT_ENGINE_FILAMENT 1          /* Filament iblSH, pre-scaled irradiance / pi (--format filament) */
#define PRTKIT_ENGINE_FILAMENT_RADIANCE 2 /* Filament's orthonormal SH, radiance (--format filament-radiance) */
#define PRTKIT_ENGINE_UNITY 3             /* Unity SphericalHarmonicsL2 sh[rgb * 9 + k], Unity's frame (--format unity) */

/* Every engine evaluates sum_i e_i b_i P_i(u) (+ three's constant beta in its function 6) with
 * P = (1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2) of an engine-frame direction u, and that sum is
 * prtkit's sum_k s_l c_k Y_k(F u): s_l the kernel (1 radiance, A_l irradiance, A_l/pi exit), F the frame
 * (Unity: x negated).  prtkit's Y_k are these polynomials too (docs/runtime.md), so the maps are closed forms. */
typedef struct {
    double s[3], b[9], sx, beta;
} prtkit_engine_;

static inline int prtkit_engine_of_(int format, prtkit_engine_ *e) {
    static const double k0 = 0.28209479177387814, k1 = 0.4886025119029199, k2 = 1.0925484305920792,
                        k20 = 0.31539156525252005, pi = 3.141592653589793;
    int i;
    for (i = 0; i < 9; ++i) e->b[i] = 1.0;
    e->s[0] = 1.0, e->s[1] = 2.0 / 3.0, e->s[2] = 0.25, e->sx = 1.0, e->beta = 0.0;
    if (format == PRTKIT_ENGINE_THREE) { /* getIrradianceAt's constants: the coefficients are radiance */
        static const double b[9] = {0.886227, 1.023328, 1.023328, 1.023328, 0.858086,
                                    0.858086, 0.743125 / 3.0, 0.858086, 0.429043};
        for (i = 0; i < 9; ++i) e->b[i] = b[i];
        e->beta = 0.743125 / 3.0 - 0.247708; /* 0.743125 z^2 - 0.247708 = b6 (3z^2 - 1) + beta */
        e->s[0] = pi, e->s[1] = 2.0 * pi / 3.0, e->s[2] = pi / 4.0;
    } else if (format == PRTKIT_ENGINE_FILAMENT_RADIANCE) { /* Condon-Shortley phase, z polar axis */
        const double b[9] = {k0, -k1, k1, -k1, k2, -k2, k20, -k2, k2 / 2.0};
        for (i = 0; i < 9; ++i) e->b[i] = b[i];
        e->s[0] = e->s[1] = e->s[2] = 1.0;
    } else if (format == PRTKIT_ENGINE_UNITY) {
        e->sx = -1.0;
    } else if (format != PRTKIT_ENGINE_FILAMENT) {
        return PRTKIT_ERR_VALUE;
    }
    return PRTKIT_OK;
}

/* A prtkit light (order*order, 3), L[k * 3 + c], to an engine's 27 floats: out[k * 3 + c] (Unity:
 * out[c * 9 + k]).  Orders 1..2 are zero-padded, bands past 2 dropped, as prtkit light --format does. */
PRTKIT_API int prtToEngineSH(int format, int order, const float *light, float out[27]) {
    static const double k0 = 0.28209479177387814, k1 = 0.4886025119029199, k2 = 1.0925484305920792,
                        k20 = 0.31539156525252005;
    prtkit_engine_ e;
    double c[9], p[9], r[9];
    int ch, k, n2 = order * order, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!light || !out) return PRTKIT_ERR_NULL;
    if ((rc = prtkit_engine_of_(format, &e)) != PRTKIT_OK) return rc;
    for (ch = 0; ch < 3; ++ch) {
        for (k = 0; k < 9; ++k) c[k] = k < n2 ? light[k * 3 + ch] : 0.0;
        p[0] = e.s[0] * k0 * c[0];
        p[1] = e.s[1] * k1 * c[2];
        p[2] = e.s[1] * k1 * c[3];
        p[3] = e.sx * e.s[1] * k1 * c[1];
        p[4] = e.sx * e.s[2] * k2 * c[5];
        p[5] = e.s[2] * k2 * c[7];
        p[6] = e.s[2] * (-0.5 * k20 * c[6] + 0.25 * k2 * c[8]);
        p[7] = e.sx * e.s[2] * k2 * c[4];
        p[8] = e.s[2] * (-1.5 * k20 * c[6] - 0.25 * k2 * c[8]);
        for (k = 1; k < 9; ++k) r[k] = p[k] / e.b[k];
        r[0] = (p[0] - e.beta * r[6]) / e.b[0];
        for (k = 0; k < 9; ++k) out[format == PRTKIT_ENGINE_UNITY ? ch * 9 + k : k * 3 + ch] = (float)r[k];
    }
    return PRTKIT_OK;
}

/* An engine's 27 floats (layout as prtToEngineSH writes) to a prtkit light of `order` (order*order, 3):
 * bands 0..2 from the engine, higher bands zero. */
PRTKIT_API int prtFromEngineSH(int format, const float in[27], int order, float *light) {
    static const double k0 = 0.28209479177387814, k1 = 0.4886025119029199, k2 = 1.0925484305920792,
                        k20 = 0.31539156525252005;
    prtkit_engine_ e;
    double c[9], p[9];
    int ch, k, n2 = order * order, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (!light || !in) return PRTKIT_ERR_NULL;
    if ((rc = prtkit_engine_of_(format, &e)) != PRTKIT_OK) return rc;
    for (ch = 0; ch < 3; ++ch) {
        for (k = 0; k < 9; ++k) p[k] = e.b[k] * in[format == PRTKIT_ENGINE_UNITY ? ch * 9 + k : k * 3 + ch];
        p[0] += e.beta * in[format == PRTKIT_ENGINE_UNITY ? ch * 9 + 6 : 6 * 3 + ch];
        c[0] = p[0] / (e.s[0] * k0);
        c[2] = p[1] / (e.s[1] * k1);
        c[3] = p[2] / (e.s[1] * k1);
        c[1] = e.sx * p[3] / (e.s[1] * k1);
        c[5] = e.sx * p[4] / (e.s[2] * k2);
        c[7] = p[5] / (e.s[2] * k2);
        c[4] = e.sx * p[7] / (e.s[2] * k2);
        c[6] = -(p[6] + p[8]) / (2.0 * e.s[2] * k20);
        c[8] = (3.0 * p[6] - p[8]) / (e.s[2] * k2);
        for (k = 0; k < n2; ++k) light[k * 3 + ch] = k < 9 ? (float)c[k] : 0.0f;
    }
    return PRTKIT_OK;
}

#ifdef __cplusplus
}
#endif

/* The other kinds, one header each (they include this one; usable alone too). */
#include "prtkit_texture.h"
#include "prtkit_wavelet.h"
#include "prtkit_probes.h"
#include "prtkit_glossy_cpca.h"

#endif /* PRTKIT_H */
