// prtkit_glossy_cpca.wgsl -- CPCA-compressed glossy matrices (Sloan, Hall, Hart & Snyder 2003, section 4), after
// prtkit.wgsl (docs/runtime.md); source("prtkit_glossy_cpca.wgsl", order, channels, pca) puts them together.
// The same names and layouts as prtkit_glossy_cpca.h.  prtkit.wgsl's CPCA bindings, with the per-frame cluster
// products now whole transferred-radiance vectors (prtClusterIncident in prtkit.h):
//   binding 2   prtLabels[v], binding 3 prtWeights[v * M + j]   as for diffuse CPCA
//   binding 4   prtClusterMean[(q * 3 + c) * n*n + i]           M_q0 L, scales folded in
//   binding 5   prtClusterBasis[((q * M + j) * 3 + c) * n*n + i]  M_qj L, scales folded in
//   binding 7, 8, 12  normals, positions, prtGlossyParams (eye, Phong exponent, diffuse, specular); binding 6 out

// Glossy PRT of vertex v from CPCA: Lin = M_q0 L + sum_j w_j M_qj L (q = prtLabels[v]), then the shading.
fn prtGlossyCPCA(v: u32, normal: vec3<f32>, view: vec3<f32>) -> vec3<f32> {
    let q = prtLabels[v];
    var lin: array<vec3<f32>, PRT_N2>;
    for (var i = 0u; i < PRT_N2; i++) {
        let m = 3u * q * PRT_N2 + i;
        lin[i] = vec3<f32>(prtClusterMean[m], prtClusterMean[m + PRT_N2], prtClusterMean[m + 2u * PRT_N2]);
    }
    for (var j = 0u; j < PRT_PCA; j++) {
        let wj = prtWeights[v * PRT_PCA + j];
        let base = 3u * (q * PRT_PCA + j) * PRT_N2;
        for (var i = 0u; i < PRT_N2; i++) {
            let m = base + i;
            lin[i] += wj * vec3<f32>(prtClusterBasis[m], prtClusterBasis[m + PRT_N2], prtClusterBasis[m + 2u * PRT_N2]);
        }
    }
    return prtGlossyShadeIncident(lin, normal, view);
}

@compute @workgroup_size(64)
fn prtGlossyCpcaKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    let n = vec3<f32>(prtNormals[3u * gid.x], prtNormals[3u * gid.x + 1u], prtNormals[3u * gid.x + 2u]);
    let p = vec3<f32>(prtPositions[3u * gid.x], prtPositions[3u * gid.x + 1u], prtPositions[3u * gid.x + 2u]);
    prtStoreRadiance(gid.x, prtGlossyCPCA(gid.x, n, prtGlossyParams.eye.xyz - p));
}
