// prtkit.glsl -- prtkit's real-time shading as a GLSL include (Vulkan, OpenGL, WebGL2), docs/runtime.md.
// The same functions, names and buffer layouts as prtkit.hlsl, prtkit.wgsl and prtkit.h.
//
// Two layers, one file:
//   * the shared functions (SH evaluation, the T.L dot product, CPCA decode, glossy M.L shading, LDPRT lobes
//     and frames, the engine SH conversions) take values and arrays and are written in the subset that
//     GLSL 3.30, GLSL ES 3.00 and GLSL 4.50 all compile.  `prtkit render` and the web viewer include this
//     file for them (the shaders of src/prtkit/runtimes/glsl include it), so each formula exists once;
//   * the storage-buffer layer (GLSL 4.30+): the buffers below, functions that fetch one vertex's data from
//     them and call the shared functions, and the compute kernels.  It is compiled when __VERSION__ >= 430
//     and the host does not define PRT_NO_BUFFERS.
//
// The host defines, before this file:
//   PRT_ORDER     SH order n, 1..10 (n*n coefficients per channel)
//   PRT_CHANNELS  1 (grey transfer shared by the three colours) or 3 (RGB transfer)
//   PRT_PCA       CPCA components per cluster (M >= 0); leave undefined to drop the CPCA functions
//   PRT_LOBES     LDPRT lobes per vertex (1..4); leave undefined (or 0) to drop the LDPRT functions
// and, to build one of the compute kernels below as this shader's main():
//   PRT_DENSE_KERNEL, PRT_CPCA_KERNEL, PRT_GLOSSY_KERNEL or PRT_LDPRT_KERNEL
//   (PRT_WORKGROUP threads per group, default 64)
// Without the buffer layer every define is optional: a shared function is there when the defines it needs
// are (the packed T.L alone needs only PRT_CHANNELS and PRT_QUADS = ceil(n*n / 4), derived from PRT_ORDER
// when not given).
//
// Storage buffers (std430, descriptor set 0), every array tightly packed float/uint:
//   binding 0  prtLight[k * 3 + c]                 SH light (n*n, 3), radiance per colour c
//   binding 1  prtTransfer[(v * C + c) * n*n + k]  dense diffuse transfer (V, C, n*n)
//   binding 2  prtLabels[v]                        CPCA cluster of each vertex
//   binding 3  prtWeights[v * M + j]               CPCA weights as floats (8/16-bit ones converted as stored)
//   binding 4  prtClusterMean[q * 3 + c]           per frame: cluster mean . light (prtClusterLight in prtkit.h)
//   binding 5  prtClusterBasis[(q * M + j) * 3 + c]  per frame: principal vector . light, scales folded in
//   binding 6  prtRadiance[v * 3 + c]              exit radiance, written by the compute kernels only
//   binding 7  prtNormals[v * 3 + i]               compute kernels: vertex normals (glossy, LDPRT; skinned)
//   binding 8  prtPositions[v * 3 + i]             compute kernels: vertex positions (glossy)
//   binding 9  prtTangents[v * 3 + i]              compute kernels: vertex tangents (LDPRT; skinned)
//   binding 10 prtLobeAxes[(v * N + i) * 3 + j]    LDPRT: lobe axes in the local frame (V, N, 3)
//   binding 11 prtLobeCoeffs[((v * C + c) * N + i) * n + l]  LDPRT: zonal coefficients (V, C, N, n)
//   binding 12 uniform PrtGlossy (std140): prtGlossyEye (xyz eye point, w Phong exponent),
//              prtGlossyDiffuse (rgb), prtGlossySpecular (rgb); glossy matrices in prtTransfer (V, C, n*n, n*n)

#ifdef PRT_ORDER
#define PRT_N2 (PRT_ORDER * PRT_ORDER)
#endif
#if __VERSION__ >= 430 && !defined(PRT_NO_BUFFERS)
#define PRT_BUFFERS 1
#endif

#ifdef PRT_BUFFERS
#ifndef PRT_ORDER
#error "prtkit.glsl: define PRT_ORDER (1..10) before including it"
#endif
#ifndef PRT_CHANNELS
#error "prtkit.glsl: define PRT_CHANNELS (1 or 3) before including it"
#endif
#ifndef PRT_WORKGROUP
#define PRT_WORKGROUP 64
#endif
#if defined(PRT_DENSE_KERNEL) || defined(PRT_CPCA_KERNEL) || defined(PRT_GLOSSY_KERNEL) || defined(PRT_LDPRT_KERNEL)
#define PRT_COMPUTE 1
#endif
#if defined(PRT_LOBES) && PRT_LOBES > 0
#define PRT_LDPRT 1
#endif
#if defined(PRT_LDPRT_KERNEL) && !defined(PRT_LDPRT)
#error "prtkit.glsl: PRT_LDPRT_KERNEL needs PRT_LOBES (1..4)"
#endif
#if defined(PRT_CPCA_KERNEL) && !defined(PRT_PCA)
#error "prtkit.glsl: PRT_CPCA_KERNEL needs PRT_PCA"
#endif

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
layout(std430, binding = 7) readonly buffer PrtNormals { float prtNormals[]; };
layout(std430, binding = 8) readonly buffer PrtPositions { float prtPositions[]; };
layout(std430, binding = 9) readonly buffer PrtTangents { float prtTangents[]; };
#endif
#ifdef PRT_LDPRT
layout(std430, binding = 10) readonly buffer PrtLobeAxes { float prtLobeAxes[]; };
layout(std430, binding = 11) readonly buffer PrtLobeCoeffs { float prtLobeCoeffs[]; };
#endif
layout(std140, binding = 12) uniform PrtGlossy {
    vec4 prtGlossyEye;       // xyz: the eye point (compute kernel); w: Phong exponent (Blinn x: x / 4)
    vec4 prtGlossyDiffuse;   // rgb: the material's diffuse colour
    vec4 prtGlossySpecular;  // rgb: its specular colour
};
#endif  // PRT_BUFFERS

// ------------------------------------------------------------------------------------------------------------
// The shared functions: values in, values out (GLSL 3.30, GLSL ES 3.00 and 4.50 alike).  Loops have constant
// bounds, so compilers unroll them fully and the arrays stay in registers.

#ifdef PRT_ORDER
// Real orthonormal SH in prtkit's convention (docs/conventions.md): k = l(l+1)+m, no Condon-Shortley
// phase, +Y polar axis; d a unit vector.  The recurrence of prtkit.sh.eval_basis in the relabelled math
// frame (x_m, y_m, z_m) = (z, x, y), azimuth kept as Re/Im (x_m + i y_m)^m.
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
        for (int l = 0; l < PRT_ORDER; ++l) {  // constant bounds (l >= m inside): compilers unroll it fully
            if (l >= m) {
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
}
#endif

// Coefficients packed four to a vec4, zero padded past n*n: PRT_QUADS = ceil(n*n / 4) vec4s per channel.
#if defined(PRT_N2) && !defined(PRT_QUADS)
#define PRT_QUADS ((PRT_N2 + 3) / 4)
#endif

#if defined(PRT_QUADS) && defined(PRT_CHANNELS)
// The T.L dot product of order n (Sloan, Kautz & Snyder 2002, eq. 2): B[c] = sum_k T[c', k] L[k, c], c' = c for
// 3 channels, 0 for 1, on packed coefficients: t[c' * PRT_QUADS + j] = T[c', 4j .. 4j+3] (one vertex),
// light[c * PRT_QUADS + j] = L[4j .. 4j+3, c].  The glossy M.L is the same product, row by row.  Packed, each
// vec4 of transfer meets its light in one dot(), also where a compiler keeps the loop (SwiftShader).
vec3 prtTransferDot(vec4 t[PRT_CHANNELS * PRT_QUADS], vec4 light[3 * PRT_QUADS]) {
    vec3 b = vec3(0.0);
    for (int j = 0; j < PRT_QUADS; ++j) {
#if PRT_CHANNELS == 1
        b += vec3(dot(t[j], light[j]), dot(t[j], light[PRT_QUADS + j]), dot(t[j], light[2 * PRT_QUADS + j]));
#else
        b += vec3(dot(t[j], light[j]), dot(t[PRT_QUADS + j], light[PRT_QUADS + j]),
                  dot(t[2 * PRT_QUADS + j], light[2 * PRT_QUADS + j]));
#endif
    }
    return b;
}
#endif

#ifdef PRT_PCA
// Arrays of CPCA components are sized PRT_PCA_SLOTS (GLSL has no empty arrays: 1 when PRT_PCA is 0).
#if PRT_PCA > 0
#define PRT_PCA_SLOTS PRT_PCA
#else
#define PRT_PCA_SLOTS 1
#endif
// Diffuse PRT from CPCA (Sloan, Hall, Hart & Snyder 2003, eq. 4): B = (m_q . L) + sum_j w_j (e_qj . L), from the
// vertex's weights w and its cluster's per-frame products meanLight = m_q . L, basisLight[j] = e_qj . L.
vec3 prtCpcaDecode(vec3 meanLight, float w[PRT_PCA_SLOTS], vec3 basisLight[PRT_PCA_SLOTS]) {
    vec3 b = meanLight;
    for (int j = 0; j < PRT_PCA; ++j) {
        b += w[j] * basisLight[j];
    }
    return b;
}
#endif

#ifdef PRT_ORDER
// A_l / pi per band (the clamped cosine's factors over pi, Ramamoorthi & Hanrahan 2001), orders up to 10.
void prtDiffuseFactors(out float f[PRT_ORDER]) {
    const float table[10] = float[10](1.0, 2.0 / 3.0, 0.25, 0.0, -1.0 / 24.0, 0.0, 1.0 / 64.0, 0.0, -1.0 / 128.0, 0.0);
    for (int l = 0; l < PRT_ORDER; ++l) {
        f[l] = table[l];
    }
}

// The normalised Phong lobe's factors a_l per band for exponent e (a_0 = 1), as prtkit.relight.glossy.
void prtPhongLobe(float e, out float lobe[PRT_ORDER]) {
    lobe[0] = 1.0;
    for (int l = 1; l < PRT_ORDER; ++l) {
        lobe[l] = l == 1 ? (e + 1.0) / (e + 2.0) : lobe[max(l - 2, 0)] * (e - float(l) + 2.0) / (e + float(l) + 1.0);
    }
}

// Glossy PRT's view-dependent half (Sloan, Kautz & Snyder 2002, section 6), as prtkit.relight.glossy.shade:
// lin[k] = (M L)_k the transferred incident radiance (RGB per coefficient), then
// B = D sum_k f_l lin_k y_k(n) + S sum_k a_l lin_k y_k(R), R = 2(n.w)n - w, f = diffuseFactor (A_l/pi),
// a = lobe.  normal and view (toward the eye) need not be unit.
vec3 prtGlossyShade(vec3 lin[PRT_N2], vec3 normal, vec3 view, float diffuseFactor[PRT_ORDER], float lobe[PRT_ORDER],
                    vec3 diffuse, vec3 specular) {
    vec3 n = normalize(normal), w = normalize(view);
    vec3 r = 2.0 * dot(n, w) * n - w;
    float rr = length(r);
    r = rr > 0.0 ? r / rr : vec3(0.0, 1.0, 0.0);
    float yn[PRT_N2], yr[PRT_N2];
    prtEvalSH(n, yn);
    prtEvalSH(r, yr);
    vec3 dif = vec3(0.0), spec = vec3(0.0);
    int l = 0;  // the band of coefficient i
    for (int i = 0; i < PRT_N2; ++i) {
        if (i == (l + 1) * (l + 1)) {
            ++l;
        }
        dif += diffuseFactor[l] * yn[i] * lin[i];
        spec += lobe[l] * yr[i] * lin[i];
    }
    return diffuse * dif + specular * spec;
}
#endif

// A vertex's frame from its (skinned) normal and tangent, columns (t, n, t x n), as prtLdprtFrame in prtkit.h
// and prtkit.geometry.frames_from_tangents: t orthogonalised against n; a tangent along n (or none) falls back
// to the world axis least aligned with n.
mat3 prtLdprtFrame(vec3 normal, vec3 tangent) {
    vec3 n = normalize(normal);
    vec3 t = tangent - dot(tangent, n) * n;
    float len = length(t);
    if (len <= 1e-6 * length(tangent) || len == 0.0) {
        vec3 an = abs(n);
        vec3 axis = (an.x <= an.y && an.x <= an.z) ? vec3(1.0, 0.0, 0.0) : (an.y <= an.z ? vec3(0.0, 1.0, 0.0) : vec3(0.0, 0.0, 1.0));
        t = axis - dot(axis, n) * n;
        len = length(t);
    }
    t /= len;
    return mat3(t, n, cross(t, n));
}

#if defined(PRT_ORDER) && defined(PRT_CHANNELS)
// One LDPRT lobe (Sloan, Luna & Snyder 2005, eq. 6), as prtkit.relight.ldprt.relight_ldprt: Y_lm evaluated
// along the lobe's turned axis (F a_i, need not be unit; O(n^2)) and dotted with the light band by band:
// sum_l sqrt(4 pi / (2l+1)) z[c' n + l] sum_m Y_lm(axis) L[lm, c], z the lobe's zonal coefficients (C, n).
vec3 prtLdprtLobe(vec3 axis, float z[PRT_CHANNELS * PRT_ORDER], vec3 light[PRT_N2]) {
    float y[PRT_N2];
    prtEvalSH(normalize(axis), y);
    vec3 b = vec3(0.0), s = vec3(0.0);  // s: band l of the light seen along the axis
    int l = 0;
    for (int k = 0; k < PRT_N2; ++k) {
        s += y[k] * light[k];
        if (k == (l + 1) * (l + 1) - 1) {  // the last coefficient of band l
            float scale = sqrt(12.566370614359172 / float(2 * l + 1));
#if PRT_CHANNELS == 1
            b += scale * z[l] * s;
#else
            b += scale * vec3(z[l], z[PRT_ORDER + l], z[2 * PRT_ORDER + l]) * s;
#endif
            s = vec3(0.0);
            ++l;
        }
    }
    return b;
}
#endif

// Engine SH bases (order 3, c[k] the RGB of coefficient k), as prtToEngineSH / prtFromEngineSH in prtkit.h and
// prtkit.runtimes.engines: three.js SphericalHarmonics3, Filament iblSH (pre-scaled irradiance) and its
// radiance SH, Unity SphericalHarmonicsL2 (its sh[rgb, k] is c[k][rgb]; Unity's frame, x negated).
#define PRT_ENGINE_THREE 0
#define PRT_ENGINE_FILAMENT 1
#define PRT_ENGINE_FILAMENT_RADIANCE 2
#define PRT_ENGINE_UNITY 3

// An engine sums e_i b_i P_i(u) (+ beta in three's function 6), P = (1, y, z, x, xy, yz, 3z^2-1, xz, x^2-y^2):
// s the per-band kernel (radiance 1, irradiance A_l, exit A_l/pi), sx the sign of the frame's x.
void prtEngineBasis(int format, out vec3 s, out float sx, out float beta, out float b[9]) {
    s = vec3(1.0, 2.0 / 3.0, 0.25);
    sx = 1.0;
    beta = 0.0;
    b = float[9](1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0);
    if (format == PRT_ENGINE_THREE) {
        s = vec3(3.141592653589793, 2.0943951023931953, 0.7853981633974483);
        b = float[9](0.886227, 1.023328, 1.023328, 1.023328, 0.858086, 0.858086, 0.24770833333333334, 0.858086, 0.429043);
        beta = 3.3333333333e-7;  // 0.743125 z^2 - 0.247708 = b6 (3z^2 - 1) + beta
    } else if (format == PRT_ENGINE_FILAMENT_RADIANCE) {
        s = vec3(1.0);
        b = float[9](0.28209479177387814, -0.4886025119029199, 0.4886025119029199, -0.4886025119029199,
                     1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                     0.5462742152960396);
    } else if (format == PRT_ENGINE_UNITY) {
        sx = -1.0;
    }
}

// A prtkit light's bands 0..2 to an engine's 9 RGB coefficients.
void prtToEngineSH(int format, vec3 c[9], out vec3 e[9]) {
    const float k0 = 0.28209479177387814, k1 = 0.4886025119029199, k2 = 1.0925484305920792, k20 = 0.31539156525252005;
    vec3 s;
    float sx, beta, b[9];
    prtEngineBasis(format, s, sx, beta, b);
    e[1] = s.y * k1 * c[2] / b[1];
    e[2] = s.y * k1 * c[3] / b[2];
    e[3] = sx * s.y * k1 * c[1] / b[3];
    e[4] = sx * s.z * k2 * c[5] / b[4];
    e[5] = s.z * k2 * c[7] / b[5];
    e[6] = s.z * (-0.5 * k20 * c[6] + 0.25 * k2 * c[8]) / b[6];
    e[7] = sx * s.z * k2 * c[4] / b[7];
    e[8] = s.z * (-1.5 * k20 * c[6] - 0.25 * k2 * c[8]) / b[8];
    e[0] = (s.x * k0 * c[0] - beta * e[6]) / b[0];
}

// An engine's 9 RGB coefficients to a prtkit light's bands 0..2 (higher bands: zero).
void prtFromEngineSH(int format, vec3 e[9], out vec3 c[9]) {
    const float k0 = 0.28209479177387814, k1 = 0.4886025119029199, k2 = 1.0925484305920792, k20 = 0.31539156525252005;
    vec3 s;
    float sx, beta, b[9];
    prtEngineBasis(format, s, sx, beta, b);
    vec3 p6 = b[6] * e[6], p8 = b[8] * e[8];
    c[0] = (b[0] * e[0] + beta * e[6]) / (s.x * k0);
    c[2] = b[1] * e[1] / (s.y * k1);
    c[3] = b[2] * e[2] / (s.y * k1);
    c[1] = sx * b[3] * e[3] / (s.y * k1);
    c[5] = sx * b[4] * e[4] / (s.z * k2);
    c[7] = b[5] * e[5] / (s.z * k2);
    c[4] = sx * b[7] * e[7] / (s.z * k2);
    c[6] = -(p6 + p8) / (2.0 * s.z * k20);
    c[8] = (3.0 * p6 - p8) / (s.z * k2);
}

// ------------------------------------------------------------------------------------------------------------
// The storage-buffer layer: fetch one vertex's data, call the shared functions above.

#ifdef PRT_BUFFERS
// Light coefficient k of every colour.
vec3 prtLightCoeff(uint k) {
    return vec3(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
}

// The whole light, read once by a vertex: as RGB per coefficient, and packed as prtTransferDot takes it.
void prtBufferLight(out vec3 light[PRT_N2]) {
    for (int k = 0; k < PRT_N2; ++k) {
        light[k] = prtLightCoeff(uint(k));
    }
}

float prtLightAt(int k, int c) {  // zero past n*n (a constant once the loops are unrolled)
    return k < PRT_N2 ? prtLight[3 * k + c] : 0.0;
}

void prtBufferLightPacked(out vec4 light[3 * PRT_QUADS]) {
    for (int c = 0; c < 3; ++c) {
        for (int j = 0; j < PRT_QUADS; ++j) {
            int k = 4 * j;
            light[c * PRT_QUADS + j] = vec4(prtLightAt(k, c), prtLightAt(k + 1, c), prtLightAt(k + 2, c), prtLightAt(k + 3, c));
        }
    }
}

// Quad j of the n*n floats of prtTransfer from `first` on (coefficients 4j .. 4j+3, zero past n*n).
float prtTransferAt(uint first, int k) {
    return k < PRT_N2 ? prtTransfer[first + uint(k)] : 0.0;
}

vec4 prtTransferQuad(uint first, int j) {
    return vec4(prtTransferAt(first, 4 * j), prtTransferAt(first, 4 * j + 1), prtTransferAt(first, 4 * j + 2),
                prtTransferAt(first, 4 * j + 3));
}

// Diffuse PRT of vertex v, dense transfer: prtTransferDot of its (C, n*n) transfer.
vec3 prtDiffuseDense(uint v) {
    uint base = v * uint(PRT_CHANNELS * PRT_N2);
    vec4 t[PRT_CHANNELS * PRT_QUADS], light[3 * PRT_QUADS];
    for (int c = 0; c < PRT_CHANNELS; ++c) {
        for (int j = 0; j < PRT_QUADS; ++j) {
            t[c * PRT_QUADS + j] = prtTransferQuad(base + uint(c * PRT_N2), j);
        }
    }
    prtBufferLightPacked(light);
    return prtTransferDot(t, light);
}

#ifdef PRT_PCA
// Diffuse PRT of vertex v straight from CPCA: prtCpcaDecode with q = prtLabels[v].
vec3 prtDiffuseCPCA(uint v) {
    uint q = prtLabels[v];
    float w[PRT_PCA_SLOTS];
    vec3 e[PRT_PCA_SLOTS];
    w[0] = 0.0;
    e[0] = vec3(0.0);
    for (int j = 0; j < PRT_PCA; ++j) {
        uint b = 3u * (q * uint(PRT_PCA) + uint(j));
        w[j] = prtWeights[v * uint(PRT_PCA) + uint(j)];
        e[j] = vec3(prtClusterBasis[b], prtClusterBasis[b + 1u], prtClusterBasis[b + 2u]);
    }
    return prtCpcaDecode(vec3(prtClusterMean[3u * q], prtClusterMean[3u * q + 1u], prtClusterMean[3u * q + 2u]), w, e);
}
#endif

// Glossy PRT of vertex v, as prtGlossy in prtkit.h: Lin = M[v, c'] L row by row (prtTransferDot), then
// prtGlossyShade with the Phong exponent prtGlossyEye.w.  normal and view (toward the eye) need not be unit;
// the matrices are in prtTransfer, (V, C, n*n, n*n).
vec3 prtGlossy(uint v, vec3 normal, vec3 view) {
    vec4 light[3 * PRT_QUADS], row[PRT_CHANNELS * PRT_QUADS];  // the light read once, used by every row of M
    prtBufferLightPacked(light);
    uint base = v * uint(PRT_CHANNELS * PRT_N2 * PRT_N2);
    vec3 lin[PRT_N2];
    for (int i = 0; i < PRT_N2; ++i) {
        for (int c = 0; c < PRT_CHANNELS; ++c) {
            for (int j = 0; j < PRT_QUADS; ++j) {
                row[c * PRT_QUADS + j] = prtTransferQuad(base + uint((c * PRT_N2 + i) * PRT_N2), j);
            }
        }
        lin[i] = prtTransferDot(row, light);
    }
    float f[PRT_ORDER], lobe[PRT_ORDER];
    prtDiffuseFactors(f);
    prtPhongLobe(prtGlossyEye.w, lobe);
    return prtGlossyShade(lin, normal, view, f, lobe, prtGlossyDiffuse.rgb, prtGlossySpecular.rgb);
}

#ifdef PRT_LDPRT
// LDPRT of vertex v: the sum over its lobes of prtLdprtLobe, each lobe's local axis turned by the frame.
vec3 prtLdprt(uint v, mat3 frame) {
    vec3 b = vec3(0.0), light[PRT_N2];  // the light read once, used by every lobe
    prtBufferLight(light);
    float z[PRT_CHANNELS * PRT_ORDER];
    for (uint i = 0u; i < uint(PRT_LOBES); ++i) {
        uint ax = 3u * (v * uint(PRT_LOBES) + i);
        for (int c = 0; c < PRT_CHANNELS; ++c) {
            for (int l = 0; l < PRT_ORDER; ++l) {
                z[c * PRT_ORDER + l] = prtLobeCoeffs[((v * uint(PRT_CHANNELS) + uint(c)) * uint(PRT_LOBES) + i) * uint(PRT_ORDER) + uint(l)];
            }
        }
        b += prtLdprtLobe(frame * vec3(prtLobeAxes[ax], prtLobeAxes[ax + 1u], prtLobeAxes[ax + 2u]), z, light);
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

// Vertex v of one of the vec3 arrays of the compute kernels (prtNormals, prtPositions, prtTangents).
#define PRT_VERTEX_VEC3(array, v) vec3(array[3u * (v)], array[3u * (v) + 1u], array[3u * (v) + 2u])
#endif
#endif  // PRT_BUFFERS

#if defined(PRT_DENSE_KERNEL) || defined(PRT_CPCA_KERNEL) || defined(PRT_GLOSSY_KERNEL) || defined(PRT_LDPRT_KERNEL)
// The compute kernels: one thread per vertex, prtRadiance.length() / 3 vertices.
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= uint(prtRadiance.length()) / 3u) {
        return;
    }
#if defined(PRT_DENSE_KERNEL)
    prtStoreRadiance(v, prtDiffuseDense(v));
#elif defined(PRT_CPCA_KERNEL)
    prtStoreRadiance(v, prtDiffuseCPCA(v));
#elif defined(PRT_GLOSSY_KERNEL)
    prtStoreRadiance(v, prtGlossy(v, PRT_VERTEX_VEC3(prtNormals, v), prtGlossyEye.xyz - PRT_VERTEX_VEC3(prtPositions, v)));
#else
    prtStoreRadiance(v, prtLdprt(v, prtLdprtFrame(PRT_VERTEX_VEC3(prtNormals, v), PRT_VERTEX_VEC3(prtTangents, v))));
#endif
}
#endif
