// prtkit_texture.glsl -- texture-space bakes (the lightmap a relight writes), after prtkit.glsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_texture.glsl", order, channels) gives #version, the defines,
// prtkit.glsl and this.  The same names and layouts as prtkit_texture.h and prtkit_texture.wgsl.
//
// The .glb's transfer textures (PRTKIT_texture_transfer): Q = ceil(n*n / 4) per colour channel, texture
// t = c * Q + q holding SH coefficients 4q .. 4q+3 of channel c in R, G, B, A; value = offset + scale * sample.
//   binding 13  prtTexScale[t * 4 + j]    per texture and RGBA component, from the extension's entries
//   binding 14  prtTexOffset[t * 4 + j]
//   binding 15  prtTransferTex            2D array texture, layer t = that 16-bit PNG (GL_RGBA16 / rgba16unorm)
//   binding 16  prtTransferSampler        (Vulkan: a separate sampler; OpenGL: binding 15 is a sampler2DArray)
//   binding 6   prtRadiance[(row * W + col) * 3 + c]   the compute kernel's lightmap
// To build the kernel as main(): define PRT_COMPUTE and PRT_TEXTURE_KERNEL.

#define PRT_TEX_Q ((PRT_N2 + 3) / 4)

layout(std430, binding = 13) readonly buffer PrtTexScale { float prtTexScale[]; };
layout(std430, binding = 14) readonly buffer PrtTexOffset { float prtTexOffset[]; };
#ifdef VULKAN
layout(binding = 15) uniform texture2DArray prtTransferTex;
layout(binding = 16) uniform sampler prtTransferSampler;
#define PRT_TRANSFER_SAMPLER sampler2DArray(prtTransferTex, prtTransferSampler)
#else
layout(binding = 15) uniform sampler2DArray prtTransferTex;
#define PRT_TRANSFER_SAMPLER prtTransferTex
#endif

// The exit radiance that texture t's sample s adds: sum over its coefficients k of (offset + scale * s) L[k].
vec3 prtTextureDecode(uint t, vec4 s) {
    uint ch = t / uint(PRT_TEX_Q);
    vec4 coef = vec4(prtTexOffset[4u * t], prtTexOffset[4u * t + 1u], prtTexOffset[4u * t + 2u], prtTexOffset[4u * t + 3u])
        + vec4(prtTexScale[4u * t], prtTexScale[4u * t + 1u], prtTexScale[4u * t + 2u], prtTexScale[4u * t + 3u]) * s;
    vec3 b = vec3(0.0);
    for (uint j = 0u; j < 4u; ++j) {
        uint k = 4u * (t % uint(PRT_TEX_Q)) + j;
        if (k < uint(PRT_N2)) {
            vec3 l = vec3(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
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
vec3 prtTextureTexel(ivec2 texel) {
    vec3 b = vec3(0.0);
    for (uint t = 0u; t < uint(PRT_CHANNELS * PRT_TEX_Q); ++t) {
        b += prtTextureDecode(t, texelFetch(PRT_TRANSFER_SAMPLER, ivec3(texel, int(t)), 0));
    }
    return b;
}

// Fragment form: T . L at uv (TEXCOORD_0), the transfer filtered by the sampler (the decode is affine).
vec3 prtTextureUV(vec2 uv) {
    vec3 b = vec3(0.0);
    for (uint t = 0u; t < uint(PRT_CHANNELS * PRT_TEX_Q); ++t) {
        b += prtTextureDecode(t, textureLod(PRT_TRANSFER_SAMPLER, vec3(uv, float(t)), 0.0));
    }
    return b;
}

#if defined(PRT_TEXTURE_KERNEL) && defined(PRT_COMPUTE)
// The lightmap: one invocation per texel, W x H from the textures.
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    ivec2 size = textureSize(PRT_TRANSFER_SAMPLER, 0).xy;
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(size.x * size.y)) {
        return;
    }
    vec3 b = prtTextureTexel(ivec2(int(i) % size.x, int(i) / size.x));
    prtRadiance[3u * i] = b.r;
    prtRadiance[3u * i + 1u] = b.g;
    prtRadiance[3u * i + 2u] = b.b;
}
#endif
