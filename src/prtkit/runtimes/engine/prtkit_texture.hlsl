// prtkit_texture.hlsl -- texture-space bakes (the lightmap a relight writes), after prtkit.hlsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_texture.hlsl", order, channels) gives the defines, prtkit.hlsl and this.
// The same names and layouts as prtkit_texture.h and prtkit_texture.wgsl.
//
// The .glb's transfer textures (PRTKIT_texture_transfer): Q = ceil(n*n / 4) per colour channel, texture
// t = c * Q + q holding SH coefficients 4q .. 4q+3 of channel c in R, G, B, A; value = offset + scale * sample.
//   t13  prtTexScale[t * 4 + j]    per texture and RGBA component, from the extension's entries
//   t14  prtTexOffset[t * 4 + j]
//   t15  prtTransferTex            Texture2DArray<float4>, slice t = that 16-bit PNG (DXGI_FORMAT_R16G16B16A16_UNORM)
//   s16  prtTransferSampler        the fragment form's sampler (linear, clamp)
//   u6   prtRadiance[(row * W + col) * 3 + c]   the compute kernel prtTextureKernel's lightmap (PRT_COMPUTE)

#define PRT_TEX_Q ((PRT_N2 + 3) / 4)

StructuredBuffer<float> prtTexScale : register(t13);
StructuredBuffer<float> prtTexOffset : register(t14);
Texture2DArray<float4> prtTransferTex : register(t15);
SamplerState prtTransferSampler : register(s16);

// The exit radiance that texture t's sample s adds: sum over its coefficients k of (offset + scale * s) L[k].
float3 prtTextureDecode(uint t, float4 s) {
    uint ch = t / (uint)PRT_TEX_Q;
    float4 coef = float4(prtTexOffset[4u * t], prtTexOffset[4u * t + 1u], prtTexOffset[4u * t + 2u], prtTexOffset[4u * t + 3u])
        + float4(prtTexScale[4u * t], prtTexScale[4u * t + 1u], prtTexScale[4u * t + 2u], prtTexScale[4u * t + 3u]) * s;
    float3 b = 0.0;
    for (uint j = 0u; j < 4u; ++j) {
        uint k = 4u * (t % (uint)PRT_TEX_Q) + j;
        if (k < (uint)PRT_N2) {
            float3 l = float3(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
#if PRT_CHANNELS == 1
            b += coef[j] * l;
#else
            b[ch] += coef[j] * l[ch];
#endif
        }
    }
    return b;
}

// Compute form: T . L at texel (col, row) of the transfer textures.
float3 prtTextureTexel(int2 texel) {
    float3 b = 0.0;
    for (uint t = 0u; t < (uint)(PRT_CHANNELS * PRT_TEX_Q); ++t) {
        b += prtTextureDecode(t, prtTransferTex[uint3(texel, t)]);  // mip 0
    }
    return b;
}

// Fragment form: T . L at uv (TEXCOORD_0), the transfer filtered by prtTransferSampler (the decode is affine).
float3 prtTextureUV(float2 uv) {
    float3 b = 0.0;
    for (uint t = 0u; t < (uint)(PRT_CHANNELS * PRT_TEX_Q); ++t) {
        b += prtTextureDecode(t, prtTransferTex.SampleLevel(prtTransferSampler, float3(uv, (float)t), 0.0));
    }
    return b;
}

#ifdef PRT_COMPUTE
// The lightmap: one thread per texel, W x H from the textures.
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtTextureKernel(uint3 gid : SV_DispatchThreadID) {
    uint w, h, layers;
    prtTransferTex.GetDimensions(w, h, layers);
    if (gid.x < w * h) {
        prtStoreRadiance(gid.x, prtTextureTexel(int2(gid.x % w, gid.x / w)));
    }
}
#endif
