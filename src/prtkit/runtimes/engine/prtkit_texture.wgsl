// prtkit_texture.wgsl -- texture-space bakes (the lightmap a relight writes), after prtkit.wgsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_texture.wgsl", order, channels) gives the constants, prtkit.wgsl and this.
// The same names and layouts as prtkit_texture.h, prtkit.glsl's and prtkit.hlsl's texture sections.
//
// The .glb's transfer textures (PRTKIT_texture_transfer): Q = ceil(n*n / 4) per colour channel, texture
// t = c * Q + q holding SH coefficients 4q .. 4q+3 of channel c in R, G, B, A; value = offset + scale * sample.
//   binding 13  prtTexScale[t * 4 + j]    per texture and RGBA component, from the extension's entries
//   binding 14  prtTexOffset[t * 4 + j]
//   binding 15  prtTransferTex            texture_2d_array<f32>, layer t = that 16-bit PNG (rgba16unorm)
//   binding 16  prtTransferSampler        the fragment form's sampler (linear, clamp to edge)
//   binding 6   prtRadiance[(row * W + col) * 3 + c]   the compute kernel's lightmap

const PRT_TEX_Q: u32 = (PRT_N2 + 3u) / 4u;

@group(0) @binding(13) var<storage, read> prtTexScale: array<f32>;
@group(0) @binding(14) var<storage, read> prtTexOffset: array<f32>;
@group(0) @binding(15) var prtTransferTex: texture_2d_array<f32>;
@group(0) @binding(16) var prtTransferSampler: sampler;

// The exit radiance that texture t's sample s adds: sum over its coefficients k of (offset + scale * s) L[k].
fn prtTextureDecode(t: u32, s: vec4<f32>) -> vec3<f32> {
    let ch = t / PRT_TEX_Q;
    let coef = vec4<f32>(prtTexOffset[4u * t], prtTexOffset[4u * t + 1u], prtTexOffset[4u * t + 2u],
                         prtTexOffset[4u * t + 3u])
        + vec4<f32>(prtTexScale[4u * t], prtTexScale[4u * t + 1u], prtTexScale[4u * t + 2u], prtTexScale[4u * t + 3u]) * s;
    var b = vec3<f32>(0.0);
    for (var j = 0u; j < 4u; j++) {
        let k = 4u * (t % PRT_TEX_Q) + j;
        if (k < PRT_N2) {
            let l = vec3<f32>(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
            if (PRT_CHANNELS == 1u) {
                b += coef[j] * l;
            } else {
                b[ch] += coef[j] * l[ch];
            }
        }
    }
    return b;
}

// Compute form: T . L at texel (col, row) of the transfer textures.
fn prtTextureTexel(texel: vec2<i32>) -> vec3<f32> {
    var b = vec3<f32>(0.0);
    for (var t = 0u; t < PRT_CHANNELS * PRT_TEX_Q; t++) {
        b += prtTextureDecode(t, textureLoad(prtTransferTex, texel, i32(t), 0));
    }
    return b;
}

// Fragment form: T . L at uv (TEXCOORD_0), the transfer filtered by prtTransferSampler (the decode is affine,
// so filtering the samples is filtering the transfer).
fn prtTextureUV(uv: vec2<f32>) -> vec3<f32> {
    var b = vec3<f32>(0.0);
    for (var t = 0u; t < PRT_CHANNELS * PRT_TEX_Q; t++) {
        b += prtTextureDecode(t, textureSampleLevel(prtTransferTex, prtTransferSampler, uv, i32(t), 0.0));
    }
    return b;
}

// The lightmap: one invocation per texel, W x H from the textures.
@compute @workgroup_size(64)
fn prtTextureKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    let size = textureDimensions(prtTransferTex);
    if (gid.x >= size.x * size.y) {
        return;
    }
    prtStoreRadiance(gid.x, prtTextureTexel(vec2<i32>(i32(gid.x % size.x), i32(gid.x / size.x))));
}
