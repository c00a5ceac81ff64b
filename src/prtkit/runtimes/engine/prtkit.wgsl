// prtkit.wgsl -- prtkit's real-time shading in WGSL (WebGPU), docs/runtime.md.
// The same functions, names and buffer layouts as prtkit.glsl, prtkit.hlsl and prtkit.h.
//
// WGSL has no preprocessor: the host puts these in front of this file
// (prtkit.runtimes.engine.source("prtkit.wgsl", order, channels, pca) does):
//   const PRT_ORDER: u32 = 3u;     SH order n, 1..10 (n*n coefficients per channel)
//   const PRT_CHANNELS: u32 = 3u;  1 (grey transfer shared by the three colours) or 3 (RGB transfer)
//   const PRT_PCA: u32 = 0u;       CPCA components per cluster (M >= 0; 0 when CPCA is unused)
//   const PRT_LOBES: u32 = 0u;     LDPRT lobes per vertex (0..4; 0 when LDPRT is unused)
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
//   binding 7  prtNormals[v * 3 + i]               compute kernels: vertex normals (glossy, LDPRT; skinned)
//   binding 8  prtPositions[v * 3 + i]             compute kernels: vertex positions (glossy)
//   binding 9  prtTangents[v * 3 + i]              compute kernels: vertex tangents (LDPRT; skinned)
//   binding 10 prtLobeAxes[(v * N + i) * 3 + j]    LDPRT: lobe axes in the local frame (V, N, 3)
//   binding 11 prtLobeCoeffs[((v * C + c) * N + i) * n + l]  LDPRT: zonal coefficients (V, C, N, n)
//   binding 12 uniform prtGlossyParams: eye (xyz eye point, w Phong exponent), diffuse, specular (rgb);
//              glossy matrices in prtTransfer (V, C, n*n, n*n)

const PRT_N2: u32 = PRT_ORDER * PRT_ORDER;

@group(0) @binding(0) var<storage, read> prtLight: array<f32>;
@group(0) @binding(1) var<storage, read> prtTransfer: array<f32>;
@group(0) @binding(2) var<storage, read> prtLabels: array<u32>;
@group(0) @binding(3) var<storage, read> prtWeights: array<f32>;
@group(0) @binding(4) var<storage, read> prtClusterMean: array<f32>;
@group(0) @binding(5) var<storage, read> prtClusterBasis: array<f32>;
@group(0) @binding(6) var<storage, read_write> prtRadiance: array<f32>;
@group(0) @binding(7) var<storage, read> prtNormals: array<f32>;
@group(0) @binding(8) var<storage, read> prtPositions: array<f32>;
@group(0) @binding(9) var<storage, read> prtTangents: array<f32>;
@group(0) @binding(10) var<storage, read> prtLobeAxes: array<f32>;
@group(0) @binding(11) var<storage, read> prtLobeCoeffs: array<f32>;
struct PrtGlossy {
    eye: vec4<f32>,       // xyz: the eye point (compute kernel); w: Phong exponent (Blinn x: x / 4)
    diffuse: vec4<f32>,   // rgb: the material's diffuse colour
    specular: vec4<f32>,  // rgb: its specular colour
};
@group(0) @binding(12) var<uniform> prtGlossyParams: PrtGlossy;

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

// Glossy PRT's view-dependent half (Sloan, Kautz & Snyder 2002, section 6) of a transferred radiance
// Lin = M L (n*n RGB): B = D sum_k (A_l/pi) Lin_k y_k(n) + S sum_k a_l Lin_k y_k(R), R = 2(n.w)n - w;
// prtGlossy and prtGlossyCPCA (prtkit_glossy_cpca.wgsl) shade with it.
fn prtGlossyShadeIncident(lin: array<vec3<f32>, PRT_N2>, normal: vec3<f32>, view: vec3<f32>) -> vec3<f32> {
    var diffuseFactor = array<f32, 10>(1.0, 2.0 / 3.0, 0.25, 0.0, -1.0 / 24.0, 0.0, 1.0 / 64.0, 0.0, -1.0 / 128.0, 0.0);
    let n = normalize(normal);
    let w = normalize(view);
    var r = 2.0 * dot(n, w) * n - w;
    let rr = length(r);
    if (rr > 0.0) {
        r = r / rr;
    } else {
        r = vec3<f32>(0.0, 1.0, 0.0);
    }
    var yn = prtEvalSH(n);
    var yr = prtEvalSH(r);
    let e = prtGlossyParams.eye.w;
    var aPrev2 = 1.0;
    var aPrev = 1.0;
    var dif = vec3<f32>(0.0);
    var spec = vec3<f32>(0.0);
    for (var l = 0u; l < PRT_ORDER; l++) {
        var a = 1.0;
        if (l == 1u) {
            a = (e + 1.0) / (e + 2.0);
        } else if (l > 1u) {
            a = aPrev2 * (e - f32(l) + 2.0) / (e + f32(l) + 1.0);
        }
        aPrev2 = aPrev;
        aPrev = a;
        for (var i = l * l; i < (l + 1u) * (l + 1u); i++) {
            dif += diffuseFactor[l] * yn[i] * lin[i];
            spec += a * yr[i] * lin[i];
        }
    }
    return prtGlossyParams.diffuse.rgb * dif + prtGlossyParams.specular.rgb * spec;
}

// Glossy PRT of vertex v, as prtGlossy in prtkit.h / prtkit.glsl: Lin = M[v, c'] L, then prtGlossyShadeIncident.
fn prtGlossy(v: u32, normal: vec3<f32>, view: vec3<f32>) -> vec3<f32> {
    let base = v * PRT_CHANNELS * PRT_N2 * PRT_N2;
    var lin: array<vec3<f32>, PRT_N2>;
    for (var i = 0u; i < PRT_N2; i++) {
        let row = base + i * PRT_N2;
        var acc = vec3<f32>(0.0);
        for (var j = 0u; j < PRT_N2; j++) {
            var t: vec3<f32>;
            if (PRT_CHANNELS == 1u) {
                t = vec3<f32>(prtTransfer[row + j]);
            } else {
                t = vec3<f32>(prtTransfer[row + j], prtTransfer[row + PRT_N2 * PRT_N2 + j],
                              prtTransfer[row + 2u * PRT_N2 * PRT_N2 + j]);
            }
            acc += t * prtLightCoeff(j);
        }
        lin[i] = acc;
    }
    return prtGlossyShadeIncident(lin, normal, view);
}

// A vertex's frame from its (skinned) normal and tangent, columns (t, n, t x n), as prtLdprtFrame in prtkit.h
// and prtkit.geometry.frames_from_tangents; a tangent along n (or none) falls back to the least aligned axis.
fn prtLdprtFrame(normal: vec3<f32>, tangent: vec3<f32>) -> mat3x3<f32> {
    let n = normalize(normal);
    var t = tangent - dot(tangent, n) * n;
    var len = length(t);
    if (len <= 1e-6 * length(tangent) || len == 0.0) {
        let an = abs(n);
        var axis = vec3<f32>(0.0, 0.0, 1.0);
        if (an.x <= an.y && an.x <= an.z) {
            axis = vec3<f32>(1.0, 0.0, 0.0);
        } else if (an.y <= an.z) {
            axis = vec3<f32>(0.0, 1.0, 0.0);
        }
        t = axis - dot(axis, n) * n;
        len = length(t);
    }
    t = t / len;
    return mat3x3<f32>(t, n, cross(t, n));
}

// LDPRT of vertex v (Sloan, Luna & Snyder 2005, eq. 6), as prtLdprt in prtkit.h / prtkit.glsl:
// B[c] = sum_i sum_l sqrt(4 pi / (2l+1)) z[v, c', i, l] sum_m Y_lm(F a_i) L[lm, c].
fn prtLdprt(v: u32, frame: mat3x3<f32>) -> vec3<f32> {
    var b = vec3<f32>(0.0);
    for (var i = 0u; i < PRT_LOBES; i++) {
        let ax = 3u * (v * PRT_LOBES + i);
        var y = prtEvalSH(normalize(frame * vec3<f32>(prtLobeAxes[ax], prtLobeAxes[ax + 1u], prtLobeAxes[ax + 2u])));
        for (var l = 0u; l < PRT_ORDER; l++) {
            var s = vec3<f32>(0.0);  // band l of the light seen along the lobe's axis
            for (var k = l * l; k < (l + 1u) * (l + 1u); k++) {
                s += y[k] * prtLightCoeff(k);
            }
            let scale = sqrt(12.566370614359172 / f32(2u * l + 1u));
            let z = (v * PRT_CHANNELS * PRT_LOBES + i) * PRT_ORDER + l;
            let cs = PRT_LOBES * PRT_ORDER;  // the stride of a channel
            var zc: vec3<f32>;
            if (PRT_CHANNELS == 1u) {
                zc = vec3<f32>(prtLobeCoeffs[z]);
            } else {
                zc = vec3<f32>(prtLobeCoeffs[z], prtLobeCoeffs[z + cs], prtLobeCoeffs[z + 2u * cs]);
            }
            b += scale * zc * s;
        }
    }
    return b;
}

// Engine SH bases (order 3, c[k] the RGB of coefficient k), as prtToEngineSH / prtFromEngineSH in prtkit.h:
// three.js SphericalHarmonics3, Filament iblSH (pre-scaled irradiance) and its radiance SH, Unity
// SphericalHarmonicsL2 (its sh[rgb, k] is c[k][rgb]; Unity's frame, x negated).
const PRT_ENGINE_THREE: u32 = 0u;
const PRT_ENGINE_FILAMENT: u32 = 1u;
const PRT_ENGINE_FILAMENT_RADIANCE: u32 = 2u;
const PRT_ENGINE_UNITY: u32 = 3u;

// An engine sums e_i b_i P_i(u) (+ beta in three's function 6), P = (1, y, z, x, xy, yz, 3z^2-1, xz, x^2-y^2):
// s the per-band kernel (radiance 1, irradiance A_l, exit A_l/pi), sx the sign of the frame's x.
struct PrtEngineBasis {
    s: vec3<f32>,
    sx: f32,
    beta: f32,
    b: array<f32, 9>,
};

fn prtEngineBasis(format: u32) -> PrtEngineBasis {
    var e = PrtEngineBasis(vec3<f32>(1.0, 2.0 / 3.0, 0.25), 1.0, 0.0, array<f32, 9>(1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0));
    if (format == PRT_ENGINE_THREE) {
        e.s = vec3<f32>(3.141592653589793, 2.0943951023931953, 0.7853981633974483);
        e.b = array<f32, 9>(0.886227, 1.023328, 1.023328, 1.023328, 0.858086, 0.858086, 0.24770833333333334, 0.858086, 0.429043);
        e.beta = 3.3333333333e-7;  // 0.743125 z^2 - 0.247708 = b6 (3z^2 - 1) + beta
    } else if (format == PRT_ENGINE_FILAMENT_RADIANCE) {
        e.s = vec3<f32>(1.0);
        e.b = array<f32, 9>(0.28209479177387814, -0.4886025119029199, 0.4886025119029199, -0.4886025119029199,
                            1.0925484305920792, -1.0925484305920792, 0.31539156525252005, -1.0925484305920792,
                            0.5462742152960396);
    } else if (format == PRT_ENGINE_UNITY) {
        e.sx = -1.0;
    }
    return e;
}

const PRT_K0: f32 = 0.28209479177387814;
const PRT_K1: f32 = 0.4886025119029199;
const PRT_K2: f32 = 1.0925484305920792;
const PRT_K20: f32 = 0.31539156525252005;

// A prtkit light's bands 0..2 to an engine's 9 RGB coefficients.
fn prtToEngineSH(format: u32, c: array<vec3<f32>, 9>) -> array<vec3<f32>, 9> {
    let q = prtEngineBasis(format);
    let s = q.s;
    var e: array<vec3<f32>, 9>;
    e[1] = s.y * PRT_K1 * c[2] / q.b[1];
    e[2] = s.y * PRT_K1 * c[3] / q.b[2];
    e[3] = q.sx * s.y * PRT_K1 * c[1] / q.b[3];
    e[4] = q.sx * s.z * PRT_K2 * c[5] / q.b[4];
    e[5] = s.z * PRT_K2 * c[7] / q.b[5];
    e[6] = s.z * (-0.5 * PRT_K20 * c[6] + 0.25 * PRT_K2 * c[8]) / q.b[6];
    e[7] = q.sx * s.z * PRT_K2 * c[4] / q.b[7];
    e[8] = s.z * (-1.5 * PRT_K20 * c[6] - 0.25 * PRT_K2 * c[8]) / q.b[8];
    e[0] = (s.x * PRT_K0 * c[0] - q.beta * e[6]) / q.b[0];
    return e;
}

// An engine's 9 RGB coefficients to a prtkit light's bands 0..2 (higher bands: zero).
fn prtFromEngineSH(format: u32, e: array<vec3<f32>, 9>) -> array<vec3<f32>, 9> {
    let q = prtEngineBasis(format);
    let s = q.s;
    var c: array<vec3<f32>, 9>;
    let p6 = q.b[6] * e[6];
    let p8 = q.b[8] * e[8];
    c[0] = (q.b[0] * e[0] + q.beta * e[6]) / (s.x * PRT_K0);
    c[2] = q.b[1] * e[1] / (s.y * PRT_K1);
    c[3] = q.b[2] * e[2] / (s.y * PRT_K1);
    c[1] = q.sx * q.b[3] * e[3] / (s.y * PRT_K1);
    c[5] = q.sx * q.b[4] * e[4] / (s.z * PRT_K2);
    c[7] = q.b[5] * e[5] / (s.z * PRT_K2);
    c[4] = q.sx * q.b[7] * e[7] / (s.z * PRT_K2);
    c[6] = -(p6 + p8) / (2.0 * s.z * PRT_K20);
    c[8] = (3.0 * p6 - p8) / (s.z * PRT_K2);
    return c;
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

@compute @workgroup_size(64)
fn prtGlossyKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    let n = vec3<f32>(prtNormals[3u * gid.x], prtNormals[3u * gid.x + 1u], prtNormals[3u * gid.x + 2u]);
    let p = vec3<f32>(prtPositions[3u * gid.x], prtPositions[3u * gid.x + 1u], prtPositions[3u * gid.x + 2u]);
    prtStoreRadiance(gid.x, prtGlossy(gid.x, n, prtGlossyParams.eye.xyz - p));
}

@compute @workgroup_size(64)
fn prtLdprtKernel(@builtin(global_invocation_id) gid: vec3<u32>) {
    if (gid.x >= arrayLength(&prtRadiance) / 3u) {
        return;
    }
    let n = vec3<f32>(prtNormals[3u * gid.x], prtNormals[3u * gid.x + 1u], prtNormals[3u * gid.x + 2u]);
    let t = vec3<f32>(prtTangents[3u * gid.x], prtTangents[3u * gid.x + 1u], prtTangents[3u * gid.x + 2u]);
    prtStoreRadiance(gid.x, prtLdprt(gid.x, prtLdprtFrame(n, t)));
}
