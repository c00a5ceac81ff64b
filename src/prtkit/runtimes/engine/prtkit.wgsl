// prtkit.wgsl -- prtkit's real-time shading in WGSL (WebGPU), docs/runtime.md.
// The same functions, names and buffer layouts as prtkit.glsl, prtkit.hlsl and prtkit.h.
//
// WGSL has no preprocessor: the host puts these in front of this file
// (prtkit.runtimes.engine.source("prtkit.wgsl", order, channels, pca) does):
//   const PRT_ORDER: u32 = 3u;     SH order n, 1..8 (n*n coefficients per channel)
//   const PRT_CHANNELS: u32 = 3u;  1 (grey transfer shared by the three colours) or 3 (RGB transfer)
//   const PRT_PCA: u32 = 0u;       CPCA components per cluster (M >= 0; 0 when CPCA is unused)
//
// Storage buffers (group 0), every array tightly packed f32/u32; a pipeline binds only what its
// entry point uses (read-only storage is allowed in vertex shaders):
//   binding 0  prtLight[k * 3 + c]                 SH light (n*n, 3), radiance per colour c
//   binding 1  prtTransfer[(v * C + c) * n*n + k]  dense diffuse transfer (V, C, n*n)
//   binding 2  prtLabels[v]                        CPCA cluster of each vertex
//   binding 3  prtWeights[v * M + j]               CPCA weights as f32 (8/16-bit ones converted as stored)
//   binding 4  prtClusterMean[q * 3 + c]           per frame: cluster mean . light (prtClusterLight in prtkit.h)
//   binding 5  prtClusterBasis[(q * M + j) * 3 + c]  per frame: principal vector . light, scales folded in
//   binding 6  prtRadiance[v * 3 + c]              exit radiance, written by the compute kernels

const PRT_N2: u32 = PRT_ORDER * PRT_ORDER;

@group(0) @binding(0) var<storage, read> prtLight: array<f32>;
@group(0) @binding(1) var<storage, read> prtTransfer: array<f32>;
@group(0) @binding(2) var<storage, read> prtLabels: array<u32>;
@group(0) @binding(3) var<storage, read> prtWeights: array<f32>;
@group(0) @binding(4) var<storage, read> prtClusterMean: array<f32>;
@group(0) @binding(5) var<storage, read> prtClusterBasis: array<f32>;
@group(0) @binding(6) var<storage, read_write> prtRadiance: array<f32>;

// Real orthonormal SH in prtkit's convention (docs/conventions.md): k = l(l+1)+m, no Condon-Shortley
// phase, +Y polar axis; d a unit vector.  The same recurrence as prtkit.sh.eval_basis.
fn prtEvalSH(d: vec3<f32>) -> array<f32, PRT_N2> {
    var y: array<f32, PRT_N2>;
    let xm = d.z;
    let ym = d.x;
    let zm = d.y;
    var cm = 1.0;
    var sm = 0.0;
    var qmm = 0.28209479177387814;  // sqrt(1 / 4 pi)
    for (var m = 0u; m < PRT_ORDER; m++) {
        if (m > 0u) {
            qmm *= sqrt(f32(2u * m + 1u) / f32(2u * m));
            let c2 = xm * cm - ym * sm;
            sm = xm * sm + ym * cm;
            cm = c2;
        }
        var qPrev2 = 0.0;
        var qPrev = qmm;
        for (var l = m; l < PRT_ORDER; l++) {
            var q: f32;
            if (l == m) {
                q = qmm;
            } else if (l == m + 1u) {
                q = sqrt(f32(2u * m + 3u)) * zm * qmm;
            } else {
                let fl = f32(l);
                let fm = f32(m);
                let a = sqrt((4.0 * fl * fl - 1.0) / (fl * fl - fm * fm));
                let b = sqrt(((fl - 1.0) * (fl - 1.0) - fm * fm) / (4.0 * (fl - 1.0) * (fl - 1.0) - 1.0));
                q = a * (zm * qPrev - b * qPrev2);
            }
            if (l > m) {
                qPrev2 = qPrev;
                qPrev = q;
            }
            let base = l * (l + 1u);
            if (m == 0u) {
                y[base] = q;
            } else {
                y[base + m] = q * 1.4142135623730951 * cm;
                y[base - m] = q * 1.4142135623730951 * sm;
            }
        }
    }
    return y;
}

// Light coefficient k of every colour.
fn prtLightCoeff(k: u32) -> vec3<f32> {
    return vec3<f32>(prtLight[3u * k], prtLight[3u * k + 1u], prtLight[3u * k + 2u]);
}

// Diffuse PRT of vertex v, dense transfer (Sloan, Kautz & Snyder 2002, eq. 2):
// B[c] = sum_k T[v, c', k] L[k, c], c' = c for 3 channels, 0 for 1.
fn prtDiffuseDense(v: u32) -> vec3<f32> {
    let base = v * PRT_CHANNELS * PRT_N2;
    var b = vec3<f32>(0.0);
    for (var k = 0u; k < PRT_N2; k++) {
        var t: vec3<f32>;
        if (PRT_CHANNELS == 1u) {
            t = vec3<f32>(prtTransfer[base + k]);
        } else {
            t = vec3<f32>(prtTransfer[base + k], prtTransfer[base + PRT_N2 + k], prtTransfer[base + 2u * PRT_N2 + k]);
        }
        b += t * prtLightCoeff(k);
    }
    return b;
}

// Diffuse PRT of vertex v straight from CPCA (Sloan, Hall, Hart & Snyder 2003, eq. 4):
// B = (m_q . L) + sum_j w_j (e_qj . L) with q = prtLabels[v].
fn prtDiffuseCPCA(v: u32) -> vec3<f32> {
    let q = prtLabels[v];
    var b = vec3<f32>(prtClusterMean[3u * q], prtClusterMean[3u * q + 1u], prtClusterMean[3u * q + 2u]);
    for (var j = 0u; j < PRT_PCA; j++) {
        let e = 3u * (q * PRT_PCA + j);
        b += prtWeights[v * PRT_PCA + j] * vec3<f32>(prtClusterBasis[e], prtClusterBasis[e + 1u], prtClusterBasis[e + 2u]);
    }
    return b;
}

fn prtStoreRadiance(v: u32, b: vec3<f32>) {
    prtRadiance[3u * v] = b.x;
    prtRadiance[3u * v + 1u] = b.y;
    prtRadiance[3u * v + 2u] = b.z;
}

// The compute kernels: one invocation per vertex, arrayLength(&prtRadiance) / 3 vertices.
@compute @workgroup_size(64)
fn prtDenseKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    prtStoreRadiance(gid.x, prtDiffuseDense(gid.x));
}

@compute @workgroup_size(64)
fn prtCpcaKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    prtStoreRadiance(gid.x, prtDiffuseCPCA(gid.x));
}
