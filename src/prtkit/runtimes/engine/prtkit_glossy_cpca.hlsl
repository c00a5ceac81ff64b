// prtkit_glossy_cpca.hlsl -- CPCA-compressed glossy matrices (Sloan, Hall, Hart & Snyder 2003, section 4), after
// prtkit.hlsl (docs/runtime.md); source("prtkit_glossy_cpca.hlsl", order, channels, pca) puts them together.
// The same names and layouts as prtkit_glossy_cpca.h.  prtkit.hlsl's CPCA registers, with the per-frame cluster
// products now whole transferred-radiance vectors (prtClusterIncident in prtkit.h):
//   t2  prtLabels[v], t3 prtWeights[v * M + j]   as for diffuse CPCA
//   t4  prtClusterMean[(q * 3 + c) * n*n + i]    M_q0 L, scales folded in
//   t5  prtClusterBasis[((q * M + j) * 3 + c) * n*n + i]  M_qj L, scales folded in
//   t7, t8, b12  normals, positions, PrtGlossy (eye, Phong exponent, diffuse, specular); u6 out (PRT_COMPUTE)

#ifdef PRT_PCA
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
