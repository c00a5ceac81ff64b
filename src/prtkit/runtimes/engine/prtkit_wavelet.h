/* prtkit_wavelet.h -- Haar-wavelet bakes (Ng, Ramamoorthi & Hanrahan 2003), part of prtkit.h (docs/runtime.md).
 *
 * A wavelet bake's transfer is quantised and sparse (prtkit.wavelet.SparseTransfer): row r = v * C + c of
 * M = 6 N^2 Haar coefficients, entry value q * step[r].  prtkit's files store it by coefficient (CSC):
 *   indptr[i] (M + 1, int64), rows[e] (int32), values[e] (int8 up to 8 bits, int16 for 16, float32 for 32),
 *   step[r] (V*C, float32).
 * The engine form, which the shaders read too, is by row (CSR), made once by prtWaveletRows:
 *   rowptr[r] (V*C + 1, uint32), cols[e] (uint32, ascending in each row), q[e] (float32), step[r].
 * A K-term light: indices[j] (K, uint32, ascending) and values[j * 3 + c] (K, 3) radiance coefficients.
 *   B[v, c] = step[v C + c'] sum_{i in K} q[v C + c', i] Lhat[i, c]    (c' = c, or 0 for 1-channel transfer)
 */
#ifndef PRTKIT_WAVELET_H
#define PRTKIT_WAVELET_H

#include "prtkit.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The K best terms of a light (prtkit.wavelet.top_k): coeffs[i * 3 + c] (M, 3), weights[i] (M,) the
 * ranking weights (prtkit.wavelet.selection_weights: support solid angles for "area", 1 for "none").
 * Rank of i: ||coeffs[i]||_2 * weights[i], in double; ties go to the lower index.  Writes the K indices
 * in ascending order and their values (K, 3).  O(M K), no allocation. */
PRTKIT_API int prtWaveletTopK(size_t m, size_t k, const float *coeffs, const float *weights, uint32_t *indices,
                              float *values) {
    size_t i, j, n = 0;
    if (!coeffs || !weights || !indices || !values) return PRTKIT_ERR_NULL;
    if (k < 1 || k > m || m > 0xffffffffu) return PRTKIT_ERR_SIZE;
    for (i = 0; i < m; ++i)
        if (!(weights[i] >= 0.0f) || !(coeffs[3 * i] - coeffs[3 * i] == 0.0f) ||
            !(coeffs[3 * i + 1] - coeffs[3 * i + 1] == 0.0f) || !(coeffs[3 * i + 2] - coeffs[3 * i + 2] == 0.0f))
            return PRTKIT_ERR_VALUE;
    /* indices[0..n) holds the best so far, best first; a later index wins only on a strictly larger score. */
    for (i = 0; i < m; ++i) {
        const float *c = coeffs + 3 * i;
        double a = c[0], b = c[1], d = c[2];
        double s = sqrt((a * a + b * b) + d * d) * (double)weights[i];
        size_t pos = n;
        while (pos > 0) {
            const float *o = coeffs + 3 * (size_t)indices[pos - 1];
            double oa = o[0], ob = o[1], od = o[2];
            if (sqrt((oa * oa + ob * ob) + od * od) * (double)weights[indices[pos - 1]] >= s) break;
            --pos;
        }
        if (pos >= k) continue;
        if (n < k) ++n;
        for (j = n - 1; j > pos; --j) indices[j] = indices[j - 1];
        indices[pos] = (uint32_t)i;
    }
    for (i = 1; i < k; ++i) { /* ascending index order, as prtkit stores a sparse light */
        uint32_t x = indices[i];
        for (j = i; j > 0 && indices[j - 1] > x; --j) indices[j] = indices[j - 1];
        indices[j] = x;
    }
    for (i = 0; i < k; ++i)
        for (j = 0; j < 3; ++j) values[3 * i + j] = coeffs[3 * (size_t)indices[i] + j];
    return PRTKIT_OK;
}

/* prtkit's stored form (CSC, values of `bits` 6/7/8, 16 or 32) to the engine form (CSR, float q): rowptr
 * (rows + 1), cols and q (nnz = indptr[m]).  Counting sort: rows stay grouped, columns ascending. */
PRTKIT_API int prtWaveletRows(size_t rows, size_t m, const int64_t *indptr, const int32_t *row, const void *values,
                              int bits, uint32_t *rowptr, uint32_t *cols, float *q) {
    size_t i, r;
    int64_t e, nnz;
    if (!indptr || !rowptr || !cols || !q || ((!row || !values) && m && indptr[m] > 0)) return PRTKIT_ERR_NULL;
    if (bits != 6 && bits != 7 && bits != 8 && bits != 16 && bits != 32) return PRTKIT_ERR_VALUE;
    nnz = indptr[m];
    if (indptr[0] != 0 || nnz < 0 || (uint64_t)nnz > 0xffffffffu || rows >= 0xffffffffu) return PRTKIT_ERR_VALUE;
    for (i = 0; i < m; ++i)
        if (indptr[i + 1] < indptr[i]) return PRTKIT_ERR_VALUE;
    for (e = 0; e < nnz; ++e)
        if (row[e] < 0 || (size_t)row[e] >= rows) return PRTKIT_ERR_VALUE;
    for (r = 0; r <= rows; ++r) rowptr[r] = 0;
    for (e = 0; e < nnz; ++e) ++rowptr[row[e] + 1];
    for (r = 0; r < rows; ++r) rowptr[r + 1] += rowptr[r];
    for (i = 0; i < m; ++i) { /* columns in ascending order: each row's entries come out ascending */
        for (e = indptr[i]; e < indptr[i + 1]; ++e) {
            uint32_t at = rowptr[row[e]]++;
            cols[at] = (uint32_t)i;
            q[at] = bits <= 8 ? (float)((const int8_t *)values)[e]
                    : bits == 16 ? (float)((const int16_t *)values)[e]
                                 : ((const float *)values)[e];
        }
    }
    for (r = rows; r > 0; --r) rowptr[r] = rowptr[r - 1]; /* the cursors ended at the next row's start */
    rowptr[0] = 0;
    return PRTKIT_OK;
}

/* One vertex v: B[v, c] (above) by merging the row's columns with the light's indices, both ascending. */
PRTKIT_API int prtWaveletVertex(int channels, size_t v, const uint32_t *rowptr, const uint32_t *cols, const float *q,
                                const float *step, size_t k, const uint32_t *indices, const float *values,
                                float out[3]) {
    int c, rc;
    float acc[3] = {0.0f, 0.0f, 0.0f};
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!rowptr || !cols || !q || !step || !indices || !values || !out) return PRTKIT_ERR_NULL;
    for (rc = 0; rc < channels; ++rc) {
        size_t r = v * (size_t)channels + (size_t)rc, e = rowptr[r], end = rowptr[r + 1], j = 0;
        float s[3] = {0.0f, 0.0f, 0.0f};
        while (e < end && j < k) {
            if (cols[e] < indices[j]) {
                ++e;
            } else if (cols[e] > indices[j]) {
                ++j;
            } else {
                for (c = 0; c < 3; ++c) s[c] += q[e] * values[3 * j + (size_t)c];
                ++e, ++j;
            }
        }
        for (c = 0; c < 3; ++c)
            if (channels == 1 || c == rc) acc[c] = step[r] * s[c];
    }
    for (c = 0; c < 3; ++c) out[c] = acc[c];
    return PRTKIT_OK;
}

/* prtWaveletVertex for every vertex: out (V, 3) (prtkit.relight.relight_wavelet). */
PRTKIT_API int prtRelightWavelet(int channels, size_t vertices, const uint32_t *rowptr, const uint32_t *cols,
                                 const float *q, const float *step, size_t k, const uint32_t *indices,
                                 const float *values, float *out) {
    size_t v;
    int rc;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!rowptr || !out || !indices) return PRTKIT_ERR_NULL;
    for (v = 1; v < k; ++v)
        if (indices[v] <= indices[v - 1]) return PRTKIT_ERR_VALUE; /* the merge needs them ascending */
    for (v = 0; v < vertices; ++v)
        if ((rc = prtWaveletVertex(channels, v, rowptr, cols, q, step, k, indices, values, out + 3 * v)) != PRTKIT_OK)
            return rc;
    return PRTKIT_OK;
}

#ifdef __cplusplus
}
#endif

#endif /* PRTKIT_WAVELET_H */
