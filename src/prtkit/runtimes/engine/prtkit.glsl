// prtkit.glsl -- prtkit's real-time shading as a GLSL 4.50 include (Vulkan, or OpenGL 4.3+), docs/runtime.md.
// The same functions, names and buffer layouts as prtkit.hlsl, prtkit.wgsl and prtkit.h.
//
// The host defines, before this file:
//   PRT_ORDER     SH order n, 1..8 (n*n coefficients per channel)
//   PRT_CHANNELS  1 (grey transfer shared by the three colours) or 3 (RGB transfer)
//   PRT_PCA       CPCA components per cluster (M >= 0); leave undefined to drop the CPCA functions
// and, to build one of the compute kernels below as this shader's main():
//   PRT_DENSE_KERNEL or PRT_CPCA_KERNEL  (PRT_WORKGROUP threads per group, default 64)
//
// Storage buffers (std430, descriptor set 0), every array tightly packed float/uint:
//   binding 0  prtLight[k * 3 + c]                 SH light (n*n, 3), radiance per colour c
//   binding 1  prtTransfer[(v * C + c) * n*n + k]  dense diffuse transfer (V, C, n*n)
//   binding 2  prtLabels[v]                        CPCA cluster of each vertex
//   binding 3  prtWeights[v * M + j]               CPCA weights as floats (8/16-bit ones converted as stored)
//   binding 4  prtClusterMean[q * 3 + c]           per frame: cluster mean . light (prtClusterLight in prtkit.h)
//   binding 5  prtClusterBasis[(q * M + j) * 3 + c]  per frame: principal vector . light, scales folded in
//   binding 6  prtRadiance[v * 3 + c]              exit radiance, written by the compute kernels only

#ifndef PRT_ORDER
#error "prtkit.glsl: define PRT_ORDER (1..8) before including it"
#endif
#ifndef PRT_CHANNELS
#error "prtkit.glsl: define PRT_CHANNELS (1 or 3) before including it"
#endif
#ifndef PRT_WORKGROUP
#define PRT_WORKGROUP 64
#endif
#if defined(PRT_DENSE_KERNEL) || defined(PRT_CPCA_KERNEL)
#define PRT_COMPUTE 1
#endif
#if defined(PRT_CPCA_KERNEL) && !defined(PRT_PCA)
#error "prtkit.glsl: PRT_CPCA_KERNEL needs PRT_PCA"
#endif

#define PRT_N2 (PRT_ORDER * PRT_ORDER)

layout(std430, binding = 0) readonly buffer PrtLight { float prtLight[]; };
layout(std430, binding = 1) readonly buffer PrtTransfer { float prtTransfer[]; };
#ifdef PRT_PCA
layout(std430, binding = 2) readonly buffer PrtLabels { uint prtLabels[]; };
layout(std430, binding = 3) readonly buffer PrtWeights { float prtWeights[]; };
layout(std430, binding = 4) readonly buffer PrtClusterMean { float prtClusterMean[]; };
layout(std430, binding = 5) readonly buffer PrtClusterBasis { float prtClusterBasis[]; };
#endif
#ifdef PRT_COMPUTE
layout(std430, binding = 6) writeonly buffer PrtRadiance { float prtRadiance[]; };
#endif

// Real orthonormal SH in prtkit's convention (docs/conventions.md): k = l(l+1)+m, no Condon-Shortley
// phase, +Y polar axis; d a unit vector.  The same recurrence as prtkit.sh.eval_basis and today's
// runtimes/glsl/sh_basis.glsl (same name and signature).
void prtEvalSH(vec3 d, out float y[PRT_N2]) {
    float xm = d.z, ym = d.x, zm = d.y;
    float cm = 1.0, sm = 0.0;
    float qmm = 0.28209479177387814;  // sqrt(1 / 4 pi)
    for (int m = 0; m < PRT_ORDER; ++m) {
        if (m > 0) {
            qmm *= sqrt(float(2 * m + 1) / float(2 * m));
            float c2 = xm * cm - ym * sm;
            sm = xm * sm + ym * cm;
            cm = c2;
        }
        float qPrev2 = 0.0, qPrev = qmm;
        for (int l = m; l < PRT_ORDER; ++l) {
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
vec3 prtLightCoeff(uint k) {
    return vec3(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
}

// Diffuse PRT of vertex v, dense transfer (Sloan, Kautz & Snyder 2002, eq. 2):
// B[c] = sum_k T[v, c', k] L[k, c], c' = c for 3 channels, 0 for 1.
vec3 prtDiffuseDense(uint v) {
    uint base = v * uint(PRT_CHANNELS * PRT_N2);
    vec3 b = vec3(0.0);
    for (uint k = 0u; k < uint(PRT_N2); ++k) {
#if PRT_CHANNELS == 1
        b += prtTransfer[base + k] * prtLightCoeff(k);
#else
        vec3 t = vec3(prtTransfer[base + k], prtTransfer[base + uint(PRT_N2) + k],
                      prtTransfer[base + uint(2 * PRT_N2) + k]);
        b += t * prtLightCoeff(k);
#endif
    }
    return b;
}

#ifdef PRT_PCA
// Diffuse PRT of vertex v straight from CPCA (Sloan, Hall, Hart & Snyder 2003, eq. 4):
// B = (m_q . L) + sum_j w_j (e_qj . L) with q = prtLabels[v].
vec3 prtDiffuseCPCA(uint v) {
    uint q = prtLabels[v];
    vec3 b = vec3(prtClusterMean[3u * q], prtClusterMean[3u * q + 1u], prtClusterMean[3u * q + 2u]);
    for (uint j = 0u; j < uint(PRT_PCA); ++j) {
        uint e = 3u * (q * uint(PRT_PCA) + j);
        b += prtWeights[v * uint(PRT_PCA) + j] * vec3(prtClusterBasis[e], prtClusterBasis[e + 1u], prtClusterBasis[e + 2u]);
    }
    return b;
}
#endif

#ifdef PRT_COMPUTE
void prtStoreRadiance(uint v, vec3 b) {
    prtRadiance[3u * v] = b.r;
    prtRadiance[3u * v + 1u] = b.g;
    prtRadiance[3u * v + 2u] = b.b;
}
#endif

#if defined(PRT_DENSE_KERNEL) || defined(PRT_CPCA_KERNEL)
// The compute kernels: one thread per vertex, prtRadiance.length() / 3 vertices.
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= uint(prtRadiance.length()) / 3u) {
        return;
    }
#ifdef PRT_DENSE_KERNEL
    prtStoreRadiance(v, prtDiffuseDense(v));
#else
    prtStoreRadiance(v, prtDiffuseCPCA(v));
#endif
}
#endif
