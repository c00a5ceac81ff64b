/* prtkit_texture.h -- texture-space bakes (the lightmap a relight writes), part of prtkit.h (docs/runtime.md).
 *
 * A texture bake's .glb stores the transfer as RGBA 16-bit PNGs (PRTKIT_texture_transfer, docs/format-bake.md):
 * Q = ceil(n*n / 4) textures per colour channel, texture t = c * Q + q holding SH coefficients 4q .. 4q+3 of
 * channel c in R, G, B, A, each with a per-RGBA scale and offset: value = offset + scale * sample, the sample
 * normalised to [0, 1] (n / 65535).  Layouts:
 *   samples of one texel   s[t * 4 + j]             (C*Q, 4), normalised to [0, 1]
 *   scale, offset          scale[t * 4 + j]         (C*Q, 4), from the extension's entries in their order
 *   textures               textures[t][(row * W + col) * 4 + j]  uint16, row 0 the PNG's first row (glTF v = 0)
 *   lightmap               out[(row * W + col) * 3 + c]
 * Coefficients past n*n (a texture's unused components) are not read.
 */
#ifndef PRTKIT_TEXTURE_H
#define PRTKIT_TEXTURE_H

#include "prtkit.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Textures per channel: Q = ceil(order*order / 4). */
#define PRTKIT_TEXTURE_Q(order) (((order) * (order) + 3) / 4)

/* Exit radiance of one texel, T . L per colour: out[c] = sum_k (offset + scale * s)[k of channel c'] L[k * 3 + c]
 * (c' = c for 3-channel transfer, 0 for 1-channel); prtkit.kinds.texture.relight_texture_bake. */
PRTKIT_API int prtTextureTexel(int order, int channels, const float *samples, const float *scale,
                               const float *offset, const float *light, float out[3]) {
    int n2 = order * order, q = PRTKIT_TEXTURE_Q(order), c, k;
    double acc[3] = {0.0, 0.0, 0.0};
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!samples || !scale || !offset || !light || !out) return PRTKIT_ERR_NULL;
    for (c = 0; c < 3; ++c) {
        int base = (channels == 3 ? c : 0) * q * 4;
        for (k = 0; k < n2; ++k) {
            int i = base + k; /* texture base/4 + k/4, component k%4: 4 coefficients per texture */
            double t = (double)offset[i] + (double)scale[i] * (double)samples[i];
            acc[c] += t * (double)light[k * 3 + c];
        }
    }
    for (c = 0; c < 3; ++c) out[c] = (float)acc[c];
    return PRTKIT_OK;
}

/* The lightmap: prtTextureTexel at every texel of the W x H textures (gutters included, so a bilinear fetch
 * of the lightmap is as good as one of the transfer).  textures: C*Q pointers (textures shared by channels
 * may repeat a pointer), each W*H*4 uint16 samples. */
PRTKIT_API int prtRelightTexture(int order, int channels, size_t width, size_t height, const uint16_t *const *textures,
                                 const float *scale, const float *offset, const float *light, float *out) {
    float s[4 * 3 * PRTKIT_TEXTURE_Q(PRTKIT_MAX_ORDER)];
    size_t p, t, nt;
    int j, rc;
    if (order < 1 || order > PRTKIT_MAX_ORDER) return PRTKIT_ERR_ORDER;
    if (channels != 1 && channels != 3) return PRTKIT_ERR_CHANNELS;
    if (!textures || !scale || !offset || !light || !out) return PRTKIT_ERR_NULL;
    nt = (size_t)channels * (size_t)PRTKIT_TEXTURE_Q(order);
    for (t = 0; t < nt; ++t)
        if (!textures[t]) return PRTKIT_ERR_NULL;
    if (width == 0 || height == 0) return PRTKIT_ERR_SIZE;
    for (p = 0; p < width * height; ++p) {
        for (t = 0; t < nt; ++t)
            for (j = 0; j < 4; ++j) s[t * 4 + (size_t)j] = (float)textures[t][p * 4 + (size_t)j] / 65535.0f;
        if ((rc = prtTextureTexel(order, channels, s, scale, offset, light, out + 3 * p)) != PRTKIT_OK) return rc;
    }
    return PRTKIT_OK;
}

#ifdef __cplusplus
}
#endif

#endif /* PRTKIT_TEXTURE_H */
