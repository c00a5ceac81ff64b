// prtkit_probes.hlsl -- probe grids (docs/probes.md), after prtkit.hlsl (docs/runtime.md).
// prtkit.runtimes.engine.source("prtkit_probes.hlsl", order) gives the defines, prtkit.hlsl and this.
// The same names and layouts as prtkit_probes.h and prtkit_probes.wgsl; the arrays are the engine layout's:
//   t23  prtProbeSH[(p * n*n + k) * 3 + c]     incident radiance SH per probe ("sh")
//   t24  prtProbePositions[p * 3 + a]          where each probe was baked ("positions")
//   t25  prtProbeDepth[(p * S*S + t) * 2 + m]  mean, mean square hit distance per octahedral texel ("depth")
//   t26  prtProbeValid                         the "valid" bytes as they lie in the buffer, 4 per uint
//   b27  cbuffer PrtProbeGrid: prtProbeLo, prtProbeHi (xyz), prtProbeCounts (xyz; w: depth size S),
//        prtProbeLeak (x: 0 none, 1 validity, 2 Chebyshev), prtProbeFactors[2] (A_l of bands 0..7)
//   t28  prtProbeTransfer[(p * n*n + i) * n*n + j]  the bake's matrices (prtProbeRelightKernel)
//   t7, t8  prtNormals, prtPositions: the points prtProbeShadeKernel shades; u6 prtRadiance: the kernels' output

StructuredBuffer<float> prtProbeSH : register(t23);
StructuredBuffer<float> prtProbePositions : register(t24);
StructuredBuffer<float> prtProbeDepth : register(t25);
StructuredBuffer<uint> prtProbeValid : register(t26);
cbuffer PrtProbeGrid : register(b27) {
    float4 prtProbeLo;
    float4 prtProbeHi;
    uint4 prtProbeCounts;
    uint4 prtProbeLeak;
    float4 prtProbeFactors[2];
};
StructuredBuffer<float> prtProbeTransfer : register(t28);

bool prtProbeIsValid(uint p) {
    return ((prtProbeValid[p / 4u] >> (8u * (p % 4u))) & 0xffu) != 0u;
}

// The octahedral texel (row-major v * S + u) of unit direction d, about +Y.
uint prtProbeOctTexel(float3 d, uint size) {
    float a = abs(d.x) + abs(d.y) + abs(d.z);
    float2 uv = d.xz / a;
    if (d.y < 0.0) {
        uv = (1.0 - abs(uv.yx)) * (uv >= 0.0 ? 1.0 : -1.0);
    }
    int2 t = clamp(int2((uv + 1.0) * 0.5 * (float)size), 0, (int)size - 1);
    return (uint)t.y * size + (uint)t.x;
}

// The 8 probes around x and their normalised weights (leak-aware; the wrap term when useNormal).
void prtProbeWeights(float3 x, float3 normal, bool useNormal, out uint rows[8], out float w[8]) {
    uint3 counts = prtProbeCounts.xyz;
    float3 lo = prtProbeLo.xyz, cell = (prtProbeHi.xyz - lo) / (float3)counts;
    float3 g = clamp(cell > 0.0 ? (x - lo) / cell - 0.5 : 0.0, 0.0, (float3)counts - 1.0);
    uint3 i0 = min((uint3)floor(g), max(counts, 2u) - 2u);
    float3 f = g - (float3)i0;
    uint3 i1 = min(i0 + 1u, counts - 1u);
    uint size = prtProbeCounts.w;
    float total = 0.0;
    for (uint c = 0u; c < 8u; ++c) {
        bool3 bits = bool3((c & 1u) != 0u, (c & 2u) != 0u, (c & 4u) != 0u);
        uint3 ix = bits ? i1 : i0;
        float3 wf = bits ? f : 1.0 - f;
        float wc = wf.x * wf.y * wf.z;
        uint r = (ix.x * counts.y + ix.y) * counts.z + ix.z;
        if (prtProbeLeak.x != 0u && !prtProbeIsValid(r)) {
            wc = 0.0;
        }
        if (prtProbeLeak.x == 2u) {
            float3 d = x - float3(prtProbePositions[3u * r], prtProbePositions[3u * r + 1u], prtProbePositions[3u * r + 2u]);
            float dist = length(d);
            float3 unit = dist > 0.0 ? d / dist : float3(0.0, 1.0, 0.0);
            uint m = 2u * (r * size * size + prtProbeOctTexel(unit, size));
            float mu = prtProbeDepth[m];
            float variance = max(prtProbeDepth[m + 1u] - mu * mu, (mu / 50.0) * (mu / 50.0) + 1e-12);
            float cheb = dist > mu ? variance / (variance + (dist - mu) * (dist - mu)) : 1.0;
            wc *= cheb * cheb * cheb;
            if (useNormal) {
                float h = (1.0 - dot(unit, normal)) * 0.5;
                wc *= h * h + 0.2;
            }
        }
        rows[c] = r;
        w[c] = wc;
        total += wc;
    }
    for (uint k = 0u; k < 8u; ++k) {
        w[k] = total > 0.0 ? w[k] / total : 0.0;
    }
}

// L(x): the weighted sum of the 8 probes' incident SH.
void prtProbeInterpolate(uint rows[8], float w[8], out float3 l[PRT_N2]) {
    for (uint k = 0u; k < (uint)PRT_N2; ++k) {
        float3 s = 0.0;
        for (uint c = 0u; c < 8u; ++c) {
            uint e = 3u * (rows[c] * (uint)PRT_N2 + k);
            s += w[c] * float3(prtProbeSH[e], prtProbeSH[e + 1u], prtProbeSH[e + 2u]);
        }
        l[k] = s;
    }
}

// Irradiance E = sum_k A_l L_k y_k(n) (Ramamoorthi & Hanrahan 2001), n normalised here.
float3 prtProbeIrradiance(float3 l[PRT_N2], float3 normal) {
    float y[PRT_N2];
    prtEvalSH(normalize(normal), y);
    float3 e = 0.0;
    for (uint band = 0u; band < (uint)PRT_ORDER; ++band) {
        float a = prtProbeFactors[band / 4u][band % 4u];
        for (uint k = band * band; k < (band + 1u) * (band + 1u); ++k) {
            e += a * l[k] * y[k];
        }
    }
    return e;
}

// The irradiance at x with unit normal n from the grid.
float3 prtProbeShade(float3 x, float3 normal) {
    uint rows[8];
    float w[8];
    float3 l[PRT_N2];
    prtProbeWeights(x, normal, true, rows, w);
    prtProbeInterpolate(rows, w, l);
    return prtProbeIrradiance(l, normal);
}

#ifdef PRT_COMPUTE
// Relight: row i = p * n*n + k of the incident SH, (M_p L)_k.
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtProbeRelightKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        float3 b = 0.0;
        for (uint j = 0u; j < (uint)PRT_N2; ++j) {
            b += prtProbeTransfer[gid.x * (uint)PRT_N2 + j] * float3(prtLight[3u * j], prtLight[3u * j + 1u], prtLight[3u * j + 2u]);
        }
        prtStoreRadiance(gid.x, b);
    }
}

// Shading: the irradiance at point i (prtPositions, prtNormals).
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtProbeShadeKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        prtStoreRadiance(gid.x, prtProbeShade(prtVertexVec3(prtPositions, gid.x), prtVertexVec3(prtNormals, gid.x)));
    }
}
#endif
