// prtkit_glossy_cpca.glsl -- CPCA-compressed glossy matrices (Sloan, Hall, Hart & Snyder 2003, section 4), after
// prtkit.glsl (docs/runtime.md); source("prtkit_glossy_cpca.glsl", order, channels, pca) puts them together.
// The same names and layouts as prtkit_glossy_cpca.h.  prtkit.glsl's CPCA bindings, with the per-frame cluster
// products now whole transferred-radiance vectors (prtClusterIncident in prtkit.h):
//   binding 2   prtLabels[v], binding 3 prtWeights[v * M + j]   as for diffuse CPCA
//   binding 4   prtClusterMean[(q * 3 + c) * n*n + i]           M_q0 L, scales folded in
//   binding 5   prtClusterBasis[((q * M + j) * 3 + c) * n*n + i]  M_qj L, scales folded in
//   binding 7, 8, 12  normals, positions, PrtGlossy (eye, Phong exponent, diffuse, specular); binding 6 out
// To build the kernel as main(): define PRT_COMPUTE and PRT_GLOSSY_CPCA_KERNEL (PRT_PCA must be defined).

#ifdef PRT_PCA
// The glossy shading of a transferred radiance Lin (n*n RGB), as prtGlossy's.
vec3 prtGlossyShadeIncident(vec3 lin[PRT_N2], vec3 normal, vec3 view) {
    const float diffuseFactor[8] = float[8](1.0, 2.0 / 3.0, 0.25, 0.0, -1.0 / 24.0, 0.0, 1.0 / 64.0, 0.0);
    vec3 n = normalize(normal), w = normalize(view);
    vec3 r = 2.0 * dot(n, w) * n - w;
    float rr = length(r);
    r = rr > 0.0 ? r / rr : vec3(0.0, 1.0, 0.0);
    float yn[PRT_N2], yr[PRT_N2];
    prtEvalSH(n, yn);
    prtEvalSH(r, yr);
    float e = prtGlossyEye.w, aPrev2 = 1.0, aPrev = 1.0;
    vec3 dif = vec3(0.0), spec = vec3(0.0);
    for (int l = 0; l < PRT_ORDER; ++l) {
        float a = l == 0 ? 1.0 : (l == 1 ? (e + 1.0) / (e + 2.0) : aPrev2 * (e - float(l) + 2.0) / (e + float(l) + 1.0));
        aPrev2 = aPrev;
        aPrev = a;
        for (int i = l * l; i < (l + 1) * (l + 1); ++i) {
            dif += diffuseFactor[l] * yn[i] * lin[i];
            spec += a * yr[i] * lin[i];
        }
    }
    return prtGlossyDiffuse.rgb * dif + prtGlossySpecular.rgb * spec;
}

// Glossy PRT of vertex v from CPCA: Lin = M_q0 L + sum_j w_j M_qj L (q = prtLabels[v]), then the shading.
vec3 prtGlossyCPCA(uint v, vec3 normal, vec3 view) {
    uint q = prtLabels[v], n2 = uint(PRT_N2);
    vec3 lin[PRT_N2];
    for (uint i = 0u; i < n2; ++i) {
        uint m = 3u * q * n2 + i;
        lin[i] = vec3(prtClusterMean[m], prtClusterMean[m + n2], prtClusterMean[m + 2u * n2]);
    }
    for (uint j = 0u; j < uint(PRT_PCA); ++j) {
        float wj = prtWeights[v * uint(PRT_PCA) + j];
        uint base = 3u * (q * uint(PRT_PCA) + j) * n2;
        for (uint i = 0u; i < n2; ++i) {
            uint m = base + i;
            lin[i] += wj * vec3(prtClusterBasis[m], prtClusterBasis[m + n2], prtClusterBasis[m + 2u * n2]);
        }
    }
    return prtGlossyShadeIncident(lin, normal, view);
}

#if defined(PRT_GLOSSY_CPCA_KERNEL) && defined(PRT_COMPUTE)
layout(local_size_x = PRT_WORKGROUP) in;
void main() {
    uint v = gl_GlobalInvocationID.x;
    if (v >= uint(prtRadiance.length()) / 3u) {
        return;
    }
    vec3 n = vec3(prtNormals[3u * v], prtNormals[3u * v + 1u], prtNormals[3u * v + 2u]);
    vec3 p = vec3(prtPositions[3u * v], prtPositions[3u * v + 1u], prtPositions[3u * v + 2u]);
    vec3 b = prtGlossyCPCA(v, n, prtGlossyEye.xyz - p);
    prtRadiance[3u * v] = b.r;
    prtRadiance[3u * v + 1u] = b.g;
    prtRadiance[3u * v + 2u] = b.b;
}
#endif
#endif
