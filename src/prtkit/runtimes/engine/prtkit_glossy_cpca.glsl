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
// The glossy shading of a transferred radiance Lin (n*n RGB), as prtGlossy's: prtkit.glsl's prtGlossyShade
// with the Phong exponent prtGlossyEye.w (one copy of the shading).
vec3 prtGlossyShadeIncident(vec3 lin[PRT_N2], vec3 normal, vec3 view) {
    float f[PRT_ORDER], lobe[PRT_ORDER];
    prtDiffuseFactors(f);
    prtPhongLobe(prtGlossyEye.w, lobe);
    return prtGlossyShade(lin, normal, view, f, lobe, prtGlossyDiffuse.rgb, prtGlossySpecular.rgb);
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
