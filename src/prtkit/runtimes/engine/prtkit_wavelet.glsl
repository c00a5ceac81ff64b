// prtkit_wavelet.glsl -- Haar-wavelet bakes (Ng, Ramamoorthi & Hanrahan 2003), after prtkit.glsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_wavelet.glsl", 1, channels) gives #version, the defines (PRT_ORDER
// unused), prtkit.glsl and this.  The same names and layouts as prtkit_wavelet.h (its engine form, by row):
//   binding 17  prtWaveletRowPtr[r]     (V*C + 1) uint: row r = v * C + c holds entries rowptr[r] .. rowptr[r+1]
//   binding 18  prtWaveletCols[e]       uint, the entry's Haar coefficient, ascending in each row
//   binding 19  prtWaveletQ[e]          float, the quantised value q (int8/int16 ones converted as stored)
//   binding 20  prtWaveletStep[r]       float, the row's quantisation step
//   binding 21  prtWaveletLightIndex[j] uint, the light's K terms, ascending (prtWaveletTopK in prtkit.h)
//   binding 22  prtWaveletLightValue[j * 3 + c]  float, their radiance coefficients
//   binding 6   prtRadiance[v * 3 + c]  the kernel's exit radiance
// To build the kernel as main(): define PRT_COMPUTE and PRT_WAVELET_KERNEL.

layout(std430, binding = 17) readonly buffer PrtWaveletRowPtr { uint prtWaveletRowPtr[]; };
layout(std430, binding = 18) readonly buffer PrtWaveletCols { uint prtWaveletCols[]; };
layout(std430, binding = 19) readonly buffer PrtWaveletQ { float prtWaveletQ[]; };
layout(std430, binding = 20) readonly buffer PrtWaveletStep { float prtWaveletStep[]; };
layout(std430, binding = 21) readonly buffer PrtWaveletLightIndex { uint prtWaveletLightIndex[]; };
layout(std430, binding = 22) readonly buffer PrtWaveletLightValue { float prtWaveletLightValue[]; };

// Row r times the K-term light: the row's columns merged with the light's indices (both ascending).
vec3 prtWaveletRow(uint r) {
    uint e = prtWaveletRowPtr[r], end = prtWaveletRowPtr[r + 1u], k = uint(prtWaveletLightIndex.length()), j = 0u;
    vec3 s = vec3(0.0);
    while (e < end && j < k) {
        uint col = prtWaveletCols[e], idx = prtWaveletLightIndex[j];
        if (col < idx) {
            ++e;
        } else if (col > idx) {
            ++j;
        } else {
            s += prtWaveletQ[e] * vec3(prtWaveletLightValue[3u * j], prtWaveletLightValue[3u * j + 1u],
                                       prtWaveletLightValue[3u * j + 2u]);
            ++e;
            ++j;
        }
    }
    return prtWaveletStep[r] * s;
}

// The exit radiance of vertex v.
vec3 prtWavelet(uint v) {
#if PRT_CHANNELS == 1
    return prtWaveletRow(v);
#else
    return vec3(prtWaveletRow(3u * v).x, prtWaveletRow(3u * v + 1u).y, prtWaveletRow(3u * v + 2u).z);
#endif
}

#if defined(PRT_WAVELET_KERNEL) && defined(PRT_COMPUTE)
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= uint(prtRadiance.length()) / 3u) {
        return;
    }
    vec3 b = prtWavelet(v);
    prtRadiance[3u * v] = b.r;
    prtRadiance[3u * v + 1u] = b.g;
    prtRadiance[3u * v + 2u] = b.b;
}
#endif
