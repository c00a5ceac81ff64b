// prtkit.hlsl -- prtkit's real-time shading as an HLSL include (Shader Model 5+, D3D11/12, Vulkan via DXC
// or glslang), docs/runtime.md.  The same functions, names and buffer layouts as prtkit.glsl,
// prtkit.wgsl and prtkit.h.
//
// The host defines, before this file:
//   PRT_ORDER     SH order n, 1..10 (n*n coefficients per channel)
//   PRT_CHANNELS  1 (grey transfer shared by the three colours) or 3 (RGB transfer)
//   PRT_PCA       CPCA components per cluster (M >= 0); leave undefined to drop the CPCA functions
//   PRT_LOBES     LDPRT lobes per vertex (1..4); leave undefined (or 0) to drop the LDPRT functions
// The compute kernels prtDenseKernel / prtCpcaKernel / prtGlossyKernel / prtLdprtKernel are compiled only
// with PRT_COMPUTE defined (they write prtRadiance, a UAV); PRT_WORKGROUP threads per group, default 64.
//
// Buffers (StructuredBuffer<float|uint>, tightly packed), registers as below (space0):
//   t0  prtLight[k * 3 + c]                 SH light (n*n, 3), radiance per colour c
//   t1  prtTransfer[(v * C + c) * n*n + k]  dense diffuse transfer (V, C, n*n)
//   t2  prtLabels[v]                        CPCA cluster of each vertex
//   t3  prtWeights[v * M + j]               CPCA weights as floats (8/16-bit ones converted as stored)
//   t4  prtClusterMean[q * 3 + c]           per frame: cluster mean . light (prtClusterLight in prtkit.h)
//   t5  prtClusterBasis[(q * M + j) * 3 + c]  per frame: principal vector . light, scales folded in
//   u6  prtRadiance[v * 3 + c]              exit radiance, written by the compute kernels
//   t7  prtNormals[v * 3 + i]               compute kernels: vertex normals (glossy, LDPRT; skinned)
//   t8  prtPositions[v * 3 + i]             compute kernels: vertex positions (glossy)
//   t9  prtTangents[v * 3 + i]              compute kernels: vertex tangents (LDPRT; skinned)
//   t10 prtLobeAxes[(v * N + i) * 3 + j]    LDPRT: lobe axes in the local frame (V, N, 3)
//   t11 prtLobeCoeffs[((v * C + c) * N + i) * n + l]  LDPRT: zonal coefficients (V, C, N, n)
//   b12 cbuffer PrtGlossy: prtGlossyEye (xyz eye point, w Phong exponent), prtGlossyDiffuse, prtGlossySpecular;
//       glossy matrices in prtTransfer (V, C, n*n, n*n)
// (glslang and DXC's -fvk-*-shift defaults map register N of each class to Vulkan binding N.)

#ifndef PRT_ORDER
#error "prtkit.hlsl: define PRT_ORDER (1..10) before including it"
#endif
#ifndef PRT_CHANNELS
#error "prtkit.hlsl: define PRT_CHANNELS (1 or 3) before including it"
#endif
#ifndef PRT_WORKGROUP
#define PRT_WORKGROUP 64
#endif

#define PRT_N2 (PRT_ORDER * PRT_ORDER)

StructuredBuffer<float> prtLight : register(t0);
StructuredBuffer<float> prtTransfer : register(t1);
#ifdef PRT_PCA
StructuredBuffer<uint> prtLabels : register(t2);
StructuredBuffer<float> prtWeights : register(t3);
StructuredBuffer<float> prtClusterMean : register(t4);
StructuredBuffer<float> prtClusterBasis : register(t5);
#endif
#if defined(PRT_LOBES) && PRT_LOBES > 0
#define PRT_LDPRT 1
#endif
#ifdef PRT_COMPUTE
RWStructuredBuffer<float> prtRadiance : register(u6);
StructuredBuffer<float> prtNormals : register(t7);
StructuredBuffer<float> prtPositions : register(t8);
StructuredBuffer<float> prtTangents : register(t9);
#endif
#ifdef PRT_LDPRT
StructuredBuffer<float> prtLobeAxes : register(t10);
StructuredBuffer<float> prtLobeCoeffs : register(t11);
#endif
cbuffer PrtGlossy : register(b12) {
    float4 prtGlossyEye;       // xyz: the eye point (compute kernel); w: Phong exponent (Blinn x: x / 4)
    float4 prtGlossyDiffuse;   // rgb: the material's diffuse colour
    float4 prtGlossySpecular;  // rgb: its specular colour
};

// Real orthonormal SH in prtkit's convention (docs/conventions.md): k = l(l+1)+m, no Condon-Shortley
// phase, +Y polar axis; d a unit vector.  The same recurrence as prtkit.sh.eval_basis.
void prtEvalSH(float3 d, out float y[PRT_N2]) {
    float xm = d.z, ym = d.x, zm = d.y;
    float cm = 1.0, sm = 0.0;
    float qmm = 0.28209479177387814;  // sqrt(1 / 4 pi)
    [unroll] for (int m = 0; m < PRT_ORDER; ++m) {
        if (m > 0) {
            qmm *= sqrt(float(2 * m + 1) / float(2 * m));
            float c2 = xm * cm - ym * sm;
            sm = xm * sm + ym * cm;
            cm = c2;
        }
        float qPrev2 = 0.0, qPrev = qmm;
        [unroll] for (int l = m; l < PRT_ORDER; ++l) {
            float q;
            if (l == m) {
                q = qmm;
            } else if (l == m + 1) {
                q = sqrt(float(2 * m + 3)) * zm * qmm;
            } else {
                float fl = float(l), fm = float(m);
                float a = sqrt((4.0 * fl * fl - 1.0) / (fl * fl - fm * fm));
                float b = sqrt(((fl - 1.0) * (fl - 1.0) - fm * fm) / (4.0 * (fl - 1.0) * (fl - 1.0) - 1.0));
                q = a * (zm * qPrev - b * qPrev2);
            }
            if (l > m) {
                qPrev2 = qPrev;
                qPrev = q;
            }
            int base = l * (l + 1);
            if (m == 0) {
                y[base] = q;
            } else {
                y[base + m] = q * 1.4142135623730951 * cm;
                y[base - m] = q * 1.4142135623730951 * sm;
            }
        }
    }
}

// Light coefficient k of every colour.
float3 prtLightCoeff(uint k) {
    return float3(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
}

// Diffuse PRT of vertex v, dense transfer (Sloan, Kautz & Snyder 2002, eq. 2):
// B[c] = sum_k T[v, c', k] L[k, c], c' = c for 3 channels, 0 for 1.
float3 prtDiffuseDense(uint v) {
    uint base = v * (uint)(PRT_CHANNELS * PRT_N2);
    float3 b = float3(0.0, 0.0, 0.0);
    for (uint k = 0u; k < (uint)PRT_N2; ++k) {
#if PRT_CHANNELS == 1
        b += prtTransfer[base + k] * prtLightCoeff(k);
#else
        float3 t = float3(prtTransfer[base + k], prtTransfer[base + (uint)PRT_N2 + k],
                          prtTransfer[base + (uint)(2 * PRT_N2) + k]);
        b += t * prtLightCoeff(k);
#endif
    }
    return b;
}

#ifdef PRT_PCA
// Diffuse PRT of vertex v straight from CPCA (Sloan, Hall, Hart & Snyder 2003, eq. 4):
// B = (m_q . L) + sum_j w_j (e_qj . L) with q = prtLabels[v].
float3 prtDiffuseCPCA(uint v) {
    uint q = prtLabels[v];
    float3 b = float3(prtClusterMean[3u * q], prtClusterMean[3u * q + 1u], prtClusterMean[3u * q + 2u]);
    for (uint j = 0u; j < (uint)PRT_PCA; ++j) {
        uint e = 3u * (q * (uint)PRT_PCA + j);
        b += prtWeights[v * (uint)PRT_PCA + j] * float3(prtClusterBasis[e], prtClusterBasis[e + 1u], prtClusterBasis[e + 2u]);
    }
    return b;
}
#endif

// Glossy PRT of vertex v (Sloan, Kautz & Snyder 2002, section 6), as prtGlossy in prtkit.h / prtkit.glsl:
// Lin = M[v, c'] L, B = D sum_k (A_l/pi) Lin_k y_k(n) + S sum_k a_l Lin_k y_k(R), R = 2(n.w)n - w.
static const float prtDiffuseFactor[10] = {1.0, 2.0 / 3.0, 0.25, 0.0, -1.0 / 24.0, 0.0, 1.0 / 64.0, 0.0, -1.0 / 128.0, 0.0};

// Glossy PRT's view-dependent half (Sloan, Kautz & Snyder 2002, section 6) of a transferred radiance
// Lin = M L (n*n RGB): B = D sum_k (A_l/pi) Lin_k y_k(n) + S sum_k a_l Lin_k y_k(R), R = 2(n.w)n - w;
// prtGlossy and prtGlossyCPCA (prtkit_glossy_cpca.hlsl) shade with it.
float3 prtGlossyShadeIncident(float3 lin[PRT_N2], float3 normal, float3 view) {
    float3 n = normalize(normal), w = normalize(view);
    float3 r = 2.0 * dot(n, w) * n - w;
    float rr = length(r);
    r = rr > 0.0 ? r / rr : float3(0.0, 1.0, 0.0);
    float yn[PRT_N2], yr[PRT_N2];
    prtEvalSH(n, yn);
    prtEvalSH(r, yr);
    float e = prtGlossyEye.w, aPrev2 = 1.0, aPrev = 1.0;
    float3 dif = 0.0, spec = 0.0;
    for (int l = 0; l < PRT_ORDER; ++l) {
        float a = l == 0 ? 1.0 : (l == 1 ? (e + 1.0) / (e + 2.0) : aPrev2 * (e - float(l) + 2.0) / (e + float(l) + 1.0));
        aPrev2 = aPrev;
        aPrev = a;
        for (int i = l * l; i < (l + 1) * (l + 1); ++i) {
            dif += prtDiffuseFactor[l] * yn[i] * lin[i];
            spec += a * yr[i] * lin[i];
        }
    }
    return prtGlossyDiffuse.rgb * dif + prtGlossySpecular.rgb * spec;
}

// Glossy PRT of vertex v: Lin = M[v, c'] L, then prtGlossyShadeIncident.
float3 prtGlossy(uint v, float3 normal, float3 view) {
    uint base = v * (uint)(PRT_CHANNELS * PRT_N2 * PRT_N2);
    float3 lin[PRT_N2];
    for (int i = 0; i < PRT_N2; ++i) {
        uint row = base + (uint)(i * PRT_N2);
        float3 acc = float3(0.0, 0.0, 0.0);
        for (uint j = 0u; j < (uint)PRT_N2; ++j) {
#if PRT_CHANNELS == 1
            acc += prtTransfer[row + j] * prtLightCoeff(j);
#else
            acc += float3(prtTransfer[row + j], prtTransfer[row + (uint)(PRT_N2 * PRT_N2) + j],
                          prtTransfer[row + (uint)(2 * PRT_N2 * PRT_N2) + j]) * prtLightCoeff(j);
#endif
        }
        lin[i] = acc;
    }
    return prtGlossyShadeIncident(lin, normal, view);
}

// A vertex's frame from its (skinned) normal and tangent, columns (t, n, t x n) so that mul(frame, a) is the
// world axis of a local one (as prtLdprtFrame in prtkit.h and prtkit.geometry.frames_from_tangents).
float3x3 prtLdprtFrame(float3 normal, float3 tangent) {
    float3 n = normalize(normal);
    float3 t = tangent - dot(tangent, n) * n;
    float len = length(t);
    if (len <= 1e-6 * length(tangent) || len == 0.0) {
        float3 an = abs(n);
        float3 axis = (an.x <= an.y && an.x <= an.z) ? float3(1.0, 0.0, 0.0) : (an.y <= an.z ? float3(0.0, 1.0, 0.0) : float3(0.0, 0.0, 1.0));
        t = axis - dot(axis, n) * n;
        len = length(t);
    }
    t /= len;
    return transpose(float3x3(t, n, cross(t, n)));  // float3x3(...) takes rows
}

#ifdef PRT_LDPRT
// LDPRT of vertex v (Sloan, Luna & Snyder 2005, eq. 6), as prtLdprt in prtkit.h / prtkit.glsl:
// B[c] = sum_i sum_l sqrt(4 pi / (2l+1)) z[v, c', i, l] sum_m Y_lm(F a_i) L[lm, c].
float3 prtLdprt(uint v, float3x3 frame) {
    float3 b = float3(0.0, 0.0, 0.0);
    float y[PRT_N2];
    for (uint i = 0u; i < (uint)PRT_LOBES; ++i) {
        uint ax = 3u * (v * (uint)PRT_LOBES + i);
        prtEvalSH(normalize(mul(frame, float3(prtLobeAxes[ax], prtLobeAxes[ax + 1u], prtLobeAxes[ax + 2u]))), y);
        for (int l = 0; l < PRT_ORDER; ++l) {
            float3 s = float3(0.0, 0.0, 0.0);  // band l of the light seen along the lobe's axis
            for (int k = l * l; k < (l + 1) * (l + 1); ++k) {
                s += y[k] * prtLightCoeff((uint)k);
            }
            float scale = sqrt(12.566370614359172 / float(2 * l + 1));
            uint z = (v * (uint)(PRT_CHANNELS * PRT_LOBES) + i) * (uint)PRT_ORDER + (uint)l;
#if PRT_CHANNELS == 1
            b += scale * prtLobeCoeffs[z] * s;
#else
            uint cs = (uint)(PRT_LOBES * PRT_ORDER);  // the stride of a channel
            b += scale * float3(prtLobeCoeffs[z], prtLobeCoeffs[z + cs], prtLobeCoeffs[z + 2u * cs]) * s;
#endif
        }
    }
    return b;
}
#endif

// Engine SH bases (order 3, c[k] the RGB of coefficient k), as prtToEngineSH / prtFromEngineSH in prtkit.h:
// three.js SphericalHarmonics3, Filament iblSH (pre-scaled irradiance) and its radiance SH, Unity
// SphericalHarmonicsL2 (its sh[rgb, k] is c[k][rgb]; Unity's frame, x negated).
#define PRT_ENGINE_THREE 0
#define PRT_ENGINE_FILAMENT 1
#define PRT_ENGINE_FILAMENT_RADIANCE 2
#define PRT_ENGINE_UNITY 3

static const float prtEngineThreeB[9] = {0.886227, 1.023328, 1.023328, 1.023328, 0.858086, 0.858086,
                                         0.24770833333333334, 0.858086, 0.429043};
static const float prtEngineFilamentB[9] = {0.28209479177387814, -0.4886025119029199, 0.4886025119029199,
                                            -0.4886025119029199, 1.0925484305920792, -1.0925484305920792,
                                            0.31539156525252005, -1.0925484305920792, 0.5462742152960396};

// An engine sums e_i b_i P_i(u) (+ beta in three's function 6), P = (1, y, z, x, xy, yz, 3z^2-1, xz, x^2-y^2):
// s the per-band kernel (radiance 1, irradiance A_l, exit A_l/pi), sx the sign of the frame's x.
void prtEngineBasis(int format, out float3 s, out float sx, out float beta, out float b[9]) {
    s = format == PRT_ENGINE_THREE ? float3(3.141592653589793, 2.0943951023931953, 0.7853981633974483)
        : (format == PRT_ENGINE_FILAMENT_RADIANCE ? float3(1.0, 1.0, 1.0) : float3(1.0, 2.0 / 3.0, 0.25));
    sx = format == PRT_ENGINE_UNITY ? -1.0 : 1.0;
    beta = format == PRT_ENGINE_THREE ? 3.3333333333e-7 : 0.0;  // 0.743125 z^2 - 0.247708 = b6 (3z^2 - 1) + beta
    [unroll] for (int i = 0; i < 9; ++i) {
        b[i] = format == PRT_ENGINE_THREE ? prtEngineThreeB[i]
               : (format == PRT_ENGINE_FILAMENT_RADIANCE ? prtEngineFilamentB[i] : 1.0);
    }
}

static const float prtK0 = 0.28209479177387814, prtK1 = 0.4886025119029199, prtK2 = 1.0925484305920792,
                   prtK20 = 0.31539156525252005;

// A prtkit light's bands 0..2 to an engine's 9 RGB coefficients.
void prtToEngineSH(int format, float3 c[9], out float3 e[9]) {
    float3 s;
    float sx, beta, b[9];
    prtEngineBasis(format, s, sx, beta, b);
    e[1] = s.y * prtK1 * c[2] / b[1];
    e[2] = s.y * prtK1 * c[3] / b[2];
    e[3] = sx * s.y * prtK1 * c[1] / b[3];
    e[4] = sx * s.z * prtK2 * c[5] / b[4];
    e[5] = s.z * prtK2 * c[7] / b[5];
    e[6] = s.z * (-0.5 * prtK20 * c[6] + 0.25 * prtK2 * c[8]) / b[6];
    e[7] = sx * s.z * prtK2 * c[4] / b[7];
    e[8] = s.z * (-1.5 * prtK20 * c[6] - 0.25 * prtK2 * c[8]) / b[8];
    e[0] = (s.x * prtK0 * c[0] - beta * e[6]) / b[0];
}

// An engine's 9 RGB coefficients to a prtkit light's bands 0..2 (higher bands: zero).
void prtFromEngineSH(int format, float3 e[9], out float3 c[9]) {
    float3 s;
    float sx, beta, b[9];
    prtEngineBasis(format, s, sx, beta, b);
    float3 p6 = b[6] * e[6], p8 = b[8] * e[8];
    c[0] = (b[0] * e[0] + beta * e[6]) / (s.x * prtK0);
    c[2] = b[1] * e[1] / (s.y * prtK1);
    c[3] = b[2] * e[2] / (s.y * prtK1);
    c[1] = sx * b[3] * e[3] / (s.y * prtK1);
    c[5] = sx * b[4] * e[4] / (s.z * prtK2);
    c[7] = b[5] * e[5] / (s.z * prtK2);
    c[4] = sx * b[7] * e[7] / (s.z * prtK2);
    c[6] = -(p6 + p8) / (2.0 * s.z * prtK20);
    c[8] = (3.0 * p6 - p8) / (s.z * prtK2);
}

#ifdef PRT_COMPUTE
void prtStoreRadiance(uint v, float3 b) {
    prtRadiance[3u * v] = b.r;
    prtRadiance[3u * v + 1u] = b.g;
    prtRadiance[3u * v + 2u] = b.b;
}

uint prtVertexCount() {
    uint count, stride;
    prtRadiance.GetDimensions(count, stride);
    return count / 3u;
}

// The compute kernels: one thread per vertex.
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtDenseKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        prtStoreRadiance(gid.x, prtDiffuseDense(gid.x));
    }
}

#ifdef PRT_PCA
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtCpcaKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        prtStoreRadiance(gid.x, prtDiffuseCPCA(gid.x));
    }
}
#endif

float3 prtVertexVec3(StructuredBuffer<float> b, uint v) {
    return float3(b[3u * v], b[3u * v + 1u], b[3u * v + 2u]);
}

[numthreads(PRT_WORKGROUP, 1, 1)]
void prtGlossyKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        float3 view = prtGlossyEye.xyz - prtVertexVec3(prtPositions, gid.x);
        prtStoreRadiance(gid.x, prtGlossy(gid.x, prtVertexVec3(prtNormals, gid.x), view));
    }
}

#ifdef PRT_LDPRT
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtLdprtKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        float3x3 frame = prtLdprtFrame(prtVertexVec3(prtNormals, gid.x), prtVertexVec3(prtTangents, gid.x));
        prtStoreRadiance(gid.x, prtLdprt(gid.x, frame));
    }
}
#endif
#endif
