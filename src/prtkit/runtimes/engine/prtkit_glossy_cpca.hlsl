// prtkit_glossy_cpca.hlsl -- CPCA-compressed glossy matrices (Sloan, Hall, Hart & Snyder 2003, section 4), after
// prtkit.hlsl (docs/runtime.md); source("prtkit_glossy_cpca.hlsl", order, channels, pca) puts them together.
// The same names and layouts as prtkit_glossy_cpca.h.  prtkit.hlsl's CPCA registers, with the per-frame cluster
// products now whole transferred-radiance vectors (prtClusterIncident in prtkit.h):
//   t2  prtLabels[v], t3 prtWeights[v * M + j]   as for diffuse CPCA
//   t4  prtClusterMean[(q * 3 + c) * n*n + i]    M_q0 L, scales folded in
//   t5  prtClusterBasis[((q * M + j) * 3 + c) * n*n + i]  M_qj L, scales folded in
//   t7, t8, b12  normals, positions, PrtGlossy (eye, Phong exponent, diffuse, specular); u6 out (PRT_COMPUTE)

#ifdef PRT_PCA
// The glossy shading of a transferred radiance Lin (n*n RGB), as prtGlossy's.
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

// Glossy PRT of vertex v from CPCA: Lin = M_q0 L + sum_j w_j M_qj L (q = prtLabels[v]), then the shading.
float3 prtGlossyCPCA(uint v, float3 normal, float3 view) {
    uint q = prtLabels[v], n2 = (uint)PRT_N2;
    float3 lin[PRT_N2];
    for (uint i = 0u; i < n2; ++i) {
        uint m = 3u * q * n2 + i;
        lin[i] = float3(prtClusterMean[m], prtClusterMean[m + n2], prtClusterMean[m + 2u * n2]);
    }
    for (uint j = 0u; j < (uint)PRT_PCA; ++j) {
        float wj = prtWeights[v * (uint)PRT_PCA + j];
        uint base = 3u * (q * (uint)PRT_PCA + j) * n2;
        for (uint k = 0u; k < n2; ++k) {
            uint m = base + k;
            lin[k] += wj * float3(prtClusterBasis[m], prtClusterBasis[m + n2], prtClusterBasis[m + 2u * n2]);
        }
    }
    return prtGlossyShadeIncident(lin, normal, view);
}

#ifdef PRT_COMPUTE
[numthreads(PRT_WORKGROUP, 1, 1)]
void prtGlossyCpcaKernel(uint3 gid : SV_DispatchThreadID) {
    if (gid.x < prtVertexCount()) {
        float3 view = prtGlossyEye.xyz - prtVertexVec3(prtPositions, gid.x);
        prtStoreRadiance(gid.x, prtGlossyCPCA(gid.x, prtVertexVec3(prtNormals, gid.x), view));
    }
}
#endif
#endif
