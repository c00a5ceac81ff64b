// prtkit_wavelet.hlsl -- Haar-wavelet bakes (Ng, Ramamoorthi & Hanrahan 2003), after prtkit.hlsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_wavelet.hlsl", 1, channels) gives the defines (PRT_ORDER unused),
// prtkit.hlsl and this.  The same names and layouts as prtkit_wavelet.h (its engine form, by row):
//   t17  prtWaveletRowPtr[r]     (V*C + 1) uint: row r = v * C + c holds entries rowptr[r] .. rowptr[r+1]
//   t18  prtWaveletCols[e]       uint, the entry's Haar coefficient, ascending in each row
//   t19  prtWaveletQ[e]          float, the quantised value q (int8/int16 ones converted as stored)
//   t20  prtWaveletStep[r]       float, the row's quantisation step
//   t21  prtWaveletLightIndex[j] uint, the light's K terms, ascending (prtWaveletTopK in prtkit.h)
//   t22  prtWaveletLightValue[j * 3 + c]  float, their radiance coefficients
//   u6   prtRadiance[v * 3 + c]  the kernel prtWaveletKernel's exit radiance (PRT_COMPUTE)

StructuredBuffer<uint> prtWaveletRowPtr : register(t17);
StructuredBuffer<uint> prtWaveletCols : register(t18);
StructuredBuffer<float> prtWaveletQ : register(t19);
StructuredBuffer<float> prtWaveletStep : register(t20);
StructuredBuffer<uint> prtWaveletLightIndex : register(t21);
StructuredBuffer<float> prtWaveletLightValue : register(t22);

// Row r times the K-term light: the row's columns merged with the light's indices (both ascending).
float3 prtWaveletRow(uint r) {
    uint e = prtWaveletRowPtr[r], end = prtWaveletRowPtr[r + 1u], k, stride, j = 0u;
    prtWaveletLightIndex.GetDimensions(k, stride);
    float3 s = 0.0;
    while (e < end && j < k) {
        uint col = prtWaveletCols[e], idx = prtWaveletLightIndex[j];
        if (col < idx) {
            ++e;
        } else if (col > idx) {
            ++j;
        } else {
            s += prtWaveletQ[e] * float3(prtWaveletLightValue[3u * j], prtWaveletLightValue[3u * j + 1u],
                                         prtWaveletLightValue[3u * j + 2u]);
            ++e;
            ++j;
        }
    }
    return prtWaveletStep[r] * s;
}

// The exit radiance of vertex v.
float3 prtWavelet(uint v) {
#if PRT_CHANNELS == 1
    return prtWaveletRow(v);
#else
    return float3(prtWaveletRow(3u * v).x, prtWaveletRow(3u * v + 1u).y, prtWaveletRow(3u * v + 2u).z);
#endif
}

#ifdef PRT_COMPUTE
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtWaveletKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        prtStoreRadiance(gid.x, prtWavelet(gid.x));
    }
}
#endif
